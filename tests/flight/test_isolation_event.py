"""The isolation Event names the alarmed channel whichever detector raised the alarm (both engines)."""

from __future__ import annotations

from pathlib import Path

import pytest

from aftc_flight.flight import runner
from aftc_flight.scenario import load_scenario

REPO = Path(__file__).resolve().parents[2]


@pytest.mark.jsbsim
@pytest.mark.parametrize("engine", ["compiled", "python"])
def test_isolation_event_lists_the_alarmed_channel(engine):
    sc = load_scenario(REPO / "scenarios" / "paper" / "aileron_triangle.yaml").model_copy(update={"duration_s": 11.0})
    res = runner.run(sc, "active-ftc", engine=engine)
    assert res.engine == engine
    iso = [e for e in res.events if e.kind == "isolation"]
    det = [e for e in res.events if e.kind == "detection"]
    assert det and iso, "the 10 s aileron fault must be detected and isolated by 11 s"
    assert iso[0].t_s == det[0].t_s and iso[0].text == "isolated: aileron"
