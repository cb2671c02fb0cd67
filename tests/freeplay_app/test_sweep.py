"""Sweep definitions (freeplay_app.core.sweep): TOML files, validation messages, points and their ids."""
from __future__ import annotations

import pytest

from freeplay_app.core import sweep
from freeplay_app.core.rules import MAX_SWEEP_POINTS
from freeplay_app.core.sweep import SweepDefinition

GOOD = """
model = "airfoil"
analyses = ["lco", "flutter_margin"]
outputs = ["hinge_amplitude_deg", "flutter_margin"]
batch_size = 3

[base]
duration_s = 1.0
freeplay_deg = 2.0

[grid]
speed_m_s = [10, 12.5, 15]

[[cases]]
disturbance = "plunge"
[[cases]]
disturbance = "hinge"
disturbance_amplitude = 3.0
"""


def write(tmp_path, text, name="s.toml"):
    p = tmp_path / name
    p.write_text(text)
    return p


def test_toml_round_trip_and_points(tmp_path):
    d = sweep.load(write(tmp_path, GOOD))
    assert d.model == "airfoil" and d.analyses == ("lco", "flutter_margin") and d.batch_size == 3
    assert SweepDefinition.from_dict(d.to_dict()) == d
    pts = sweep.points(d)
    assert len(pts) == 6                               # 3 speeds x 2 cases, cases fastest
    assert [p["speed_m_s"] for p in pts] == [10.0, 10.0, 12.5, 12.5, 15.0, 15.0]
    assert [p["disturbance"] for p in pts[:2]] == ["plunge", "hinge"]
    assert all(isinstance(p["speed_m_s"], float) for p in pts)
    assert len({p["point_id"] for p in pts}) == 6
    # the id depends on the case fields only: same point, same id, whatever the order or int/float spelling
    again = sweep.points(SweepDefinition.from_dict({**d.to_dict(), "grid": {"speed_m_s": [15.0, 12.5, 10.0]},
                                                    "batch_size": 1}))
    assert {p["point_id"] for p in again} == {p["point_id"] for p in pts}
    assert sweep.definition_hash(d) != sweep.definition_hash(SweepDefinition.from_dict(
        {**d.to_dict(), "grid": {"speed_m_s": [10, 12.5]}}))
    assert sweep.case_of(pts[1]).disturbance_amplitude == 3.0


def test_default_outputs_are_every_output_of_the_analyses():
    d = SweepDefinition(model="airfoil", analyses=("df",), grid={"speed_m_s": [10.0]})
    assert d.kept_outputs == sweep.COMMON_OUTPUTS + sweep.OUTPUTS["df"]


@pytest.mark.parametrize("text, words", [
    ('model = "airfoil"\n[grid]\nfreeplay_deg = [1.0, -1.0]\n', ["grid.freeplay_deg[1]", ">= 1e-06"]),
    ('model = "airfoil"\nanalyses = ["lco", "flutter"]\n', ["analyses", "'flutter'", "flutter_margin"]),
    ('model = "airfoil"\noutputs = ["df_amplitude_deg"]\n', ["outputs", "df_amplitude_deg", "hinge_rms_deg"]),
    ('model = "airfoil"\n[base]\nspeed = 10\n', ["base.speed", "unknown case field", "speed_m_s"]),
    ('model = "airfoil"\ngrids = {}\n', ["grids", "unknown key", "grid"]),
    ('analyses = ["lco"]\n', ["model is required"]),
    ('model = "airfoil"\n[base]\ndisturbance = "kick"\n', ["base.disturbance", "plunge"]),
    ('model = "airfoil"\n[base]\nintegrator = "euler"\n', ["base.integrator", "exact"]),
    ('model = "airfoil"\n[grid]\nspeed_m_s = 10\n', ["grid.speed_m_s", "non-empty list"]),
    ('model = "airfoil"\n[grid]\nmodel = ["agard"]\n', ["grid.model", "set once"]),
    ('model = "airfoil"\nbatch_size = 0\n', ["batch_size", "1-1000"]),
    ('model = "airfoil"\n[base]\nduration_s = "long"\n', ["base.duration_s", "number"]),
    ('model = "airfoil\n', ["not valid TOML"]),
    ('model = "airfoil"\n[envelope]\naltitude_step = 500\n', ["envelope.altitude_step", "altitude_step_ft"]),
])
def test_load_errors_name_the_field(tmp_path, text, words):
    with pytest.raises(ValueError) as e:
        sweep.load(write(tmp_path, text))
    msg = str(e.value)
    assert "\n" not in msg and "s.toml" in msg
    for w in words:
        assert w in msg, (w, msg)


def test_missing_file_is_one_line(tmp_path):
    with pytest.raises(ValueError, match="cannot read"):
        sweep.load(tmp_path / "none.toml")


def test_point_count_is_bounded_before_any_work():
    n = int(MAX_SWEEP_POINTS ** 0.5) + 1
    with pytest.raises(ValueError, match="sweep points exceed the limit of 20,000"):
        SweepDefinition(model="airfoil", grid={"speed_m_s": [1.0 + i * 1e-3 for i in range(n)],
                                               "freeplay_deg": [0.1 + i * 1e-3 for i in range(n)]})


def test_repeated_point_is_refused():
    with pytest.raises(ValueError, match="repeats point 0"):
        sweep.points(SweepDefinition(model="airfoil", grid={"speed_m_s": [10, 10.0]}))


def test_envelope_points_are_inside_the_polygon():
    from freeplay_app.core import case, envelope
    d = SweepDefinition(model="vla-bush", analyses=("flutter_margin",), envelope={"altitude_step_ft": 5000.0},
                        base={"surface": "rudder"})
    pts = sweep.points(d)
    m = case.load("vla-bush")
    boundary = m.meta["envelope"]["boundary"]
    assert len(pts) > 5 and all(envelope.inside_boundary(p["mach"], p["altitude_ft"], boundary) for p in pts)
    with pytest.raises(ValueError, match="the envelope sets the flight point"):
        SweepDefinition(model="vla-bush", envelope={}, grid={"mach": [0.5]})
