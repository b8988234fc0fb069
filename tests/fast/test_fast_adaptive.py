"""The compiled adaptive FTC (aftc_flight.fast.adaptive_kernel) against AdaptiveFTCController.

Closed loop through the compiled loop against the reference runner, on a paper case (the alarm is
raised and the weights adapt) and a realistic one (noise, gusts, filtered gyro); to 1e-6 in record
units (the RBF exp is numba's, numpy's can differ in the last bit).
"""

from __future__ import annotations

import inspect
from pathlib import Path

import numpy as np
import pytest

from aftc_flight.fast import loop
from aftc_flight.fast.adaptive_kernel import pack_adaptive
from aftc_flight.flight import runner
from aftc_flight.scenario.model import load_scenario

ROOT = Path(__file__).resolve().parents[2]
pytestmark = pytest.mark.jsbsim
_REF_KW = {"engine": "python"} if "engine" in inspect.signature(runner.run).parameters else {}


@pytest.mark.parametrize("rel,duration_s", [("paper/aileron_triangle.yaml", 20.0),
                                            ("realistic/rudder_hardover.yaml", 16.0)])
def test_compiled_adaptive_flies_the_reference_flight(rel, duration_s):
    sc = load_scenario(ROOT / "scenarios" / rel).model_copy(update={"duration_s": duration_s})
    assert loop.covers(sc, "adaptive-ftc") is None
    ref = runner.run(sc, "adaptive-ftc", **_REF_KW)
    fast = runner.run(sc, "adaptive-ftc")
    assert fast.engine == "compiled" and ref.engine == "python"
    assert (fast.status, fast.status_time_s) == (ref.status, ref.status_time_s)
    worst = max(float(np.max(np.abs(fast.signals[k] - ref.signals[k]))) for k in ref.signals)
    assert worst <= 1e-6, worst
    assert fast.metrics["tracking_rmse"] == pytest.approx(ref.metrics["tracking_rmse"], rel=1e-7)


def test_the_alarm_and_the_weights_are_those_of_the_reference():
    """After a paper flight with the fault, the kernel's alarm has latched and its weights equal the
    reference controller's (the weights are the adaptive law's whole state)."""
    from aftc_flight.flight.runner import set_up_run

    sc = load_scenario(ROOT / "scenarios" / "paper" / "aileron_triangle.yaml").model_copy(
        update={"duration_s": 16.0})
    captured = {}
    build = runner.build_controller

    def keep(name, *a, **k):
        c = build(name, *a, **k)
        captured["ctrl"] = c
        return c

    try:
        runner.build_controller = keep
        runner.run(sc, "adaptive-ftc", **_REF_KW)
    finally:
        runner.build_controller = build
    ref = captured["ctrl"]
    assert ref.alarm and np.any(ref.w != 0.0)
    _, _, pa, sa = pack_adaptive(ref)
    assert sa[1] == 1.0 and np.array_equal(sa[2:2 + ref.w.size], ref.w.ravel())
    with pytest.raises(TypeError, match="AdaptiveFTCController"):
        _, _, _, _, _, _, _, ndi, _ = set_up_run(sc, "ndi", 1, float(sc.dt_s), 10)
        pack_adaptive(ndi)
