"""The app on the gated RFA (issue 15): a run whose fit fails its check against p-k is not shown (the message
says why, no LCO from other inputs stays on the page); a checked run carries the badge with its detail."""
from __future__ import annotations

import dataclasses

import numpy as np

import models
from freeplay_app.importer import SessionRegistry
from freeplay_app.study import Study
from solver.model import GafTable


def _delayed(m):
    k = m.gaf.k
    q = m.gaf.q[0].copy()
    q[:, 1, 0] += np.abs(q[:, 1, 0]).max() * np.exp(-1j * k * 20.0)
    return dataclasses.replace(m, name="delayed", description="airfoil with a long GAF delay",
                               gaf=GafTable([0.0], k, q[None], m.gaf.ref_chord_m))


def test_a_refused_run_shows_the_message_and_no_result():
    from freeplay_app.app import _card_html
    from freeplay_app.cards import result_card
    reg = SessionRegistry()
    name = reg.add(_delayed(models.build("airfoil")))
    s = Study(registry=reg, run_sweep=False, duration_s=1.0)
    assert s.lco is not None and s.lco.rfa_check["passed"]          # the airfoil: checked
    card = _card_html(result_card(s.lco))
    assert 'data-rfa="passed"' in card and "RFA checked" in card and "<details" in card
    s.model = name
    assert s.lco is None
    assert s.error.startswith("time-domain run: RFA gate failed at Mach 0") and "--accept-rfa" in s.error
    assert "showing the last good result" not in s.error
    s.model = "airfoil"
    assert s.lco is not None and s.lco.rfa_check["passed"] and not s.error
