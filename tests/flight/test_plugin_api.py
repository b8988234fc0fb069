"""The plug-in's public face: a trimmed FDM in one call, documented parameters, reset()."""

from __future__ import annotations

import inspect
import math
import re

import pytest

jsbsim = pytest.importorskip("jsbsim")

from aftc_flight.flight.plugin import FTCAutopilot, yf22_fdm  # noqa: E402

pytestmark = pytest.mark.jsbsim


def _documented_parameters(doc: str) -> set[str]:
    section = doc.split("Parameters\n    ----------\n", 1)[1].split("\n\n", 1)[0]
    return set(re.findall(r"^    (\w+) :", section, flags=re.M))


def test_docstring_documents_exactly_the_parameters():
    sig = set(inspect.signature(FTCAutopilot.__init__).parameters) - {"self"}
    assert _documented_parameters(FTCAutopilot.__doc__) == sig  # no limit_deg, seed documented


def test_yf22_fdm_is_trimmed_level_flight():
    fdm = yf22_fdm(airspeed_mps=41.0, altitude_m=300.0)
    assert isinstance(fdm, jsbsim.FGFDMExec)
    assert fdm["velocities/vt-fps"] * 0.3048 == pytest.approx(41.0, abs=0.5)
    ap = FTCAutopilot(fdm)
    for _ in range(240):
        ap.step()
        fdm.run()
    assert abs(math.degrees(fdm["velocities/q-rad_sec"])) < 1.0
    assert fdm["position/h-sl-meters"] == pytest.approx(300.0, abs=10.0)
    with pytest.raises(ValueError, match="trim"):
        yf22_fdm(airspeed_mps=300.0)


def _fly(ap, fdm, n=360):
    est = []
    for k in range(n):
        if k == 60:
            fdm["fcs/aileron_left/bias-rad"], fdm["fcs/aileron_right/bias-rad"] = -0.1745, 0.1745
        ap.set_command(mu_deg=5.0 if k > 120 else 0.0)
        out = ap.step()
        fdm.run()
        est.append(out.diagnostics["fault_est_aileron_deg"])
    return est


def test_reset_starts_afresh_from_the_fdm_state():
    fdm = yf22_fdm()
    ap = FTCAutopilot(fdm)
    first = _fly(ap, fdm)
    assert first[-1] == pytest.approx(10.0, abs=1.5) and any(e.kind == "detection" for e in ap.events)
    fdm["fcs/aileron_left/bias-rad"], fdm["fcs/aileron_right/bias-rad"] = 0.0, 0.0
    fdm.reset_to_initial_conditions(0)
    fdm["propulsion/set-running"] = -1
    fdm["simulation/do_simple_trim"] = 1
    ap.reset()
    assert ap.events == [] and ap.last is None
    again = _fly(ap, fdm)
    assert again[:50] == pytest.approx([0.0] * 50, abs=0.05)  # nothing of the first flight is remembered
    assert again[-1] == pytest.approx(first[-1], abs=0.3)
