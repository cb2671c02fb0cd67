"""freeplay_app.animation_export and ``freeplay lco --animation``: the GIF has the planned frames."""
from __future__ import annotations

import json
import math
import subprocess
import sys

import pytest
from PIL import Image

from freeplay_app import animation_export
from freeplay_app.animation_export import MIN_FRAME_MS, check_animation_args, gif_plan, write_gif
from freeplay_app.core.case import Case
from freeplay_app.core.jobs import lco as lco_job
from freeplay_app.core.motion import motion_of

CLI = [sys.executable, "-m", "freeplay_app.cli"]


@pytest.fixture(scope="module")
def airfoil_run():
    return lco_job(Case(model="airfoil", speed_m_s=17.447, freeplay_deg=2.12, duration_s=3.0)).study


def _frames(path):
    with Image.open(path) as im:
        durations = []
        for k in range(im.n_frames):
            im.seek(k)
            durations.append(im.info["duration"])
        return im.n_frames, durations, im.size


def test_gif_has_one_image_per_frame_at_the_frame_interval(airfoil_run, tmp_path):
    m = motion_of(airfoil_run, slow_motion=10.0)
    assert m.plan.interval_ms >= MIN_FRAME_MS
    n = write_gif(m, tmp_path / "a.gif", width=400)
    count, durations, size = _frames(tmp_path / "a.gif")
    assert n == count == m.n_frames
    assert set(durations) == {round(m.plan.interval_ms / 10) * 10}
    assert size[0] == 400


def test_gif_is_thinned_to_its_limit_keeping_the_speed(airfoil_run, tmp_path):
    m = motion_of(airfoil_run, slow_motion=10.0)
    frames, duration = gif_plan(m, max_frames=50)
    k = math.ceil(m.n_frames / 50)
    assert len(frames) == len(range(0, m.n_frames, k)) <= 50
    assert duration == round(k * m.plan.interval_ms / 10) * 10
    n = write_gif(m, tmp_path / "b.gif", width=300, max_frames=50)
    assert _frames(tmp_path / "b.gif")[0] == n == len(frames)


def test_gif_frames_show_the_motion(airfoil_run, tmp_path):
    """Frames differ (the section moves)."""
    m = motion_of(airfoil_run, slow_motion=10.0)
    write_gif(m, tmp_path / "c.gif", width=300, max_frames=20)
    with Image.open(tmp_path / "c.gif") as im:
        a = im.convert("RGB").tobytes()
        im.seek(5)
        b = im.convert("RGB").tobytes()
    assert a != b


def test_bad_targets_are_refused_before_any_work(tmp_path, monkeypatch):
    with pytest.raises(ValueError, match="ending in .gif"):
        check_animation_args(tmp_path / "a.mp4", 10.0, None)
    with pytest.raises(ValueError, match="does not exist"):
        check_animation_args(tmp_path / "nope" / "a.gif", 10.0, None)
    with pytest.raises(ValueError, match="--slow-motion"):
        check_animation_args(tmp_path / "a.gif", 5000.0, None)
    with pytest.raises(ValueError, match="--deflection-scale"):
        check_animation_args(tmp_path / "a.gif", 10.0, -1.0)
    with pytest.raises(ValueError, match="width"):
        write_gif(None, tmp_path / "a.gif", width=10)
    monkeypatch.setitem(sys.modules, "PIL", None)          # Pillow not installed
    with pytest.raises(ValueError, match="Pillow"):
        check_animation_args(tmp_path / "a.gif", 10.0, None)


def test_cli_lco_writes_the_animation(tmp_path):
    out = tmp_path / "lco.gif"
    p = subprocess.run(CLI + ["lco", "--model", "airfoil", "--speed", "17.447", "--duration", "2",
                              "--animation", str(out), "--slow-motion", "20", "--json"],
                       capture_output=True, text=True, timeout=300)
    assert p.returncode == 0, p.stderr
    d = json.loads(p.stdout)["animation"]
    count, durations, _ = _frames(out)
    assert d["frames"] == count and d["slow_motion"] == 20.0 and d["kind"] == "airfoil"
    assert set(durations) == {d["frame_duration_ms"]}
    # the frames span the converged window at 20 × slow motion: (end - start) / 20 s of wall clock
    assert count * d["frame_duration_ms"] / 1e3 == pytest.approx((d["end_s"] - d["start_s"]) * 20, rel=0.05)


def test_cli_refuses_an_mp4_before_running(tmp_path):
    p = subprocess.run(CLI + ["lco", "--model", "airfoil", "--speed", "17.447", "--animation",
                              str(tmp_path / "x.mp4")], capture_output=True, text=True, timeout=120)
    assert p.returncode == 2
    assert p.stderr.strip().count("\n") == 0 and "--animation" in p.stderr and "run time" not in p.stdout


@pytest.mark.slow
def test_aircraft_gif(tmp_path):
    st = lco_job(Case(model="vla-bush", surface="elevator", mach=0.5, altitude_ft=13075.0, freeplay_deg=0.4,
                      duration_s=1.0)).study
    doc = animation_export.export_run(st, tmp_path / "vla.gif", slow_motion=10.0)
    count, _, size = _frames(tmp_path / "vla.gif")
    assert doc["frames"] == count and doc["highlighted"] == ["elevator"] and doc["deflection_scale"] > 0
    assert size[1] > size[0] / 3                # two rows of views
