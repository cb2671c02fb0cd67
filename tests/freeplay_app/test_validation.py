"""Validation rows against their published references (the numbers of docs/validation.md).

Rows of resolved work must pass. Rows that measure a known, documented gap
(listed in KNOWN_GAPS with the reason) are computed and must be finite; they
become gated when the gap is closed.
"""
import numpy as np
import pytest

from freeplay_app.validation import ROWS, run_rows

ISSUE_ROWS = ["airfoil-flutter-speed", "airfoil-flutter-speed-free", "airfoil-lco-6.453", "airfoil-lco-10.3",
              "airfoil-lco-17.447", "method-identity", "homogeneity", "df-vs-time-domain"]
KNOWN_GAPS = {
    # with the box lattice converged in span (55 strips per half) the FSI is +6.4 % / +8.8 % at M 0.499 / 0.678
    # (the coarser 14-strip lattice gave +4.7 % / +6.9 %, favouring us). A model with the test wing's mass and
    # torsion frequency is +5.7 % / +8.3 %. Our plate's torsional stiffness equals the test wing's; its 4 % torsion-
    # frequency excess is the 8 % mass deficit of the published density, and models that match the experiment carry
    # that density with the measured torsion frequency, i.e. are 8-10 % soft in torsion: docs/agard.md.
    "agard-fsi-0.499", "agard-fsi-0.678",
    # transonic: a linear panel method is expected to miss the dip (facts §2)
    "agard-fsi-0.901", "agard-fsi-0.954",
    # the structure updated to the FE frequencies: informative at the transonic points (issue 15: gated at M 0.499
    # and 0.678 only)
    "agard-fsi-updated-0.901", "agard-fsi-updated-0.954",
    # the RFA gate (issue 15) on the fit the time domain integrates (the gated choice): the BAH import's Mach 0.2
    # (no time domain: hinge-less) compares a 0.87 mHz p-k divergence "frequency" with the state space's 0 Hz
    # against the 1 mHz absolute floor (solver.rfa_gate.FREQUENCY_FLOOR_HZ)
    "rfa-gate-bah-0.2",
    # the actuator's Mach 0.7 table: no fit passes since the gate checks roots above the band too (issue 15: the
    # flutter-band Roger fit that passed in band had a 2 kHz root unstable from 129 m/s); its runs are refused
    "rfa-gate-vla-actuator-0.7",
    # on the gated fit (run_lco's default since issue 15; minimum-state, 8 states) the 12 m/s point of the
    # high-frequency branch is an aperiodic LCO (as it was on the 4-lag Roger fit), whose max amplitude over the
    # window is 4.03 deg against the describing function's 3.43 deg (row value 0.149; the Roger fit's aperiodic run gave
    # 3.44 deg by chance); 14-21 m/s agree within 4 %. The row's tolerance is unchanged: an open gap for the lead.
    "df-vs-time-domain",
}


def test_issue_rows_exist():
    assert set(ISSUE_ROWS) <= set(ROWS)
    assert {"agard-modes", "agard-fsi-0.499", "agard-fsi-0.678", "agard-fm", "agard-method-identity"} <= set(ROWS)
    assert {f"agard-fsi-updated-{m:g}" for m in (0.499, 0.678, 0.901, 0.954)} <= set(ROWS)


@pytest.mark.slow
def test_agard_fsi_rows_carry_zona6_and_the_updated_structure_passes():
    # issue 15: ZONA6 (0.4259 at M 0.678, 0.3689 at 0.901) beside the experiment in every FSI row where it has a
    # value; the structure updated to Yates's first bending/torsion frequencies within 5 % at M 0.499 and 0.678
    from freeplay_app.validation_agard import UPDATED_GATED_MACH, ZONA6_FSI
    rows = {r.name: r for r in ROWS["agard-fsi-updated-0.678"]() + ROWS["agard-fsi-0.678"]()}   # 2 × 4 rows
    for mach, z in ZONA6_FSI.items():
        for name in (f"agard-fsi-{mach:g}", f"agard-fsi-updated-{mach:g}"):
            d = rows[name].details
            assert d["zona6_fsi"] == z
            assert d["difference_from_zona6_percent"] == pytest.approx(100 * (rows[name].value / z - 1))
            assert "ZONA6" in rows[name].source
            assert ("ZONA6 (ZAERO Applications Manual, ZONA Technology), FSI 0.4259 at Mach 0.678 and 0.3689 at "
                    "0.901, with the FE modes (ZAERO's AGARD example, 20 x 11 boxes)") in rows[name].source
    assert rows["agard-fsi-updated-0.499"].details["zona6_fsi"] is None
    assert rows["agard-fsi-0.954"].details["difference_from_zona6_percent"] is None
    for mach in UPDATED_GATED_MACH:
        r = rows[f"agard-fsi-updated-{mach:g}"]
        assert r.passed, (r.name, r.value, r.reference)
        np.testing.assert_allclose(r.details["updated_modes_hz"][:2], (9.566, 38.165), rtol=1e-3)
    # the updated structure is a different model: the unmodified plate's row is unchanged by it
    assert rows["agard-fsi-0.678"].value != rows["agard-fsi-updated-0.678"].value


@pytest.mark.slow
def test_all_rows_pass_except_documented_gaps():
    rows = run_rows()
    failed = [(r.name, r.value, r.reference) for r in rows if not r.passed and r.name not in KNOWN_GAPS]
    assert not failed
    assert all(np.isfinite(r.value) for r in rows)
    assert {r.name for r in rows} >= set(ISSUE_ROWS)
