"""INDI and the adaptive FTC (one implementation each: aftc_flight.controllers.indi_kernel,
adaptive_kernel) against the slow references NaiveINDI and NaiveAdaptive of tests/naive_control.py.

Closed loop (the compiled loop against the references flown as Python controllers) on the cases that
exercise each branch: ideal angular accelerations (paper, no synchronized filter), the filtered gyro
(realistic, synchronized filter on u0), a rudder at its stop (a saturated channel: the redistributing
solver); and step by step on random states, compiled and uncompiled.
"""

from __future__ import annotations

import inspect
from pathlib import Path

import numpy as np
import pytest

from aftc_flight.fast import loop
from aftc_flight.controllers.adaptive_kernel import pack_adaptive
from aftc_flight.controllers.indi_kernel import pack_indi
from aftc_flight.flight import runner
from aftc_flight.flight import setup as flight_setup
from aftc_flight.scenario import load_scenario

ROOT = Path(__file__).resolve().parents[2]
pytestmark = pytest.mark.jsbsim
_REF_KW = {"engine": "python"} if "engine" in inspect.signature(runner.run).parameters else {}


def _naive_twin(c):
    """The reference controller with the configuration of the package's controller ``c``."""
    from naive_control import NaiveAdaptive, NaiveINDI

    if c.name == "indi":
        return NaiveINDI(c.model, c.allocator.config, c.dt_s, c.gains, accel_filter=c.accel_filter,
                         actuator=c.actuator)
    return NaiveAdaptive(c.model, c.allocator.config, c.dt_s, c.gains, c.ad)


def _fly_reference(sc, controller):
    """The flight of the reference controller (flown by the loop as a Python controller)."""
    build = flight_setup.build_controller
    flight_setup.build_controller = lambda *a, **k: _naive_twin(build(*a, **k))
    try:
        return runner.run(sc, controller)
    finally:
        flight_setup.build_controller = build


def _sc(rel: str, duration_s: float):
    sc = load_scenario(ROOT / "scenarios" / rel)
    return sc.model_copy(update={"duration_s": duration_s})


@pytest.mark.parametrize("controller,rel,duration_s", [
    ("indi", "paper/rudder_triangle.yaml", 14.0),          # ideal accelerations: no sync filter
    ("indi", "realistic/aileron_bias_step.yaml", 14.0),    # filtered gyro: sync filter on u0
    ("indi", "realistic/rudder_hardover_stop.yaml", 16.0),  # a saturated channel: the redistribution
    ("adaptive-ftc", "paper/aileron_triangle.yaml", 20.0),  # the alarm is raised, the weights adapt
    ("adaptive-ftc", "realistic/rudder_hardover.yaml", 16.0)])
def test_compiled_baselines_fly_the_reference_flight(controller, rel, duration_s):
    """INDI and the adaptive FTC through their kernels against the references, to 1e-6 in record units
    (the adaptive FTC's RBF exp is numba's: numpy's can differ in the last bit); the uncompiled engine
    gives the compiled flight."""
    sc = _sc(rel, duration_s)
    assert loop.covers(sc, controller) is None
    ref = _fly_reference(sc, controller)
    fast = runner.run(sc, controller)
    assert fast.engine == "compiled"
    assert (fast.status, fast.status_time_s) == (ref.status, ref.status_time_s)
    worst = max(float(np.max(np.abs(fast.signals[k] - ref.signals[k]))) for k in ref.signals)
    assert worst <= 1e-6, worst
    assert fast.metrics["tracking_rmse"] == pytest.approx(ref.metrics["tracking_rmse"], rel=1e-7)
    if "hardover_stop" in rel:  # the saturated (redistributing) path was flown
        assert np.max(np.abs(ref.signals["surf_cmd_rudder_right_deg"])) == pytest.approx(30.0)
    slow = runner.run(sc, controller, **_REF_KW)
    assert slow.engine == "python" and slow.events == fast.events
    assert max(float(np.max(np.abs(fast.signals[k] - slow.signals[k]))) for k in fast.signals) <= 1e-9


def test_runner_flies_indi_in_its_kernel():
    sc = _sc("realistic/aileron_bias_step.yaml", 2.0)
    r = runner.run(sc, "indi")
    assert r.engine == "compiled"


@pytest.mark.parametrize("engine", ["compiled", "python"])
def test_indi_matches_the_reference_step_by_step(engine):
    from aftc_flight.controllers.indi import INDIController
    from aftc_flight.flight.runner import set_up_run

    sc = _sc("realistic/aileron_bias_step.yaml", 1.0)
    dt = float(sc.dt_s)
    _, _, _, _, _, _, sensors, ref, _ = set_up_run(sc, "indi", 1, dt, 120)
    assert isinstance(ref, INDIController)
    from aftc_flight.controllers.interface import FlightCommand, Measured

    rng = np.random.default_rng(3)
    trim = np.array([0.0, 0.0, -0.026, -0.026, 0.0, 0.0])

    def meas(t):
        return Measured(t_s=t, omega_radps=rng.normal(0, 0.2, 3), omega_dot_radps2=rng.normal(0, 2.0, 3),
                        x_out_rad=np.array([rng.normal(0, 0.03), 0.045 + rng.normal(0, 0.02), rng.normal(0, 0.3)]),
                        phi_rad=rng.normal(0, 0.3), theta_rad=0.05, psi_rad=0.0, gamma_rad=0.0,
                        vt_mps=41.0 + rng.normal(0, 1), alt_m=300.0, qbar_pa=1000.0,
                        surf_pos_rad=rng.normal(0, 0.05, 6), throttle=0.4)

    m0 = meas(0.0)
    comp = INDIController(ref.model, ref.allocator.config, dt, accel_filter=ref.accel_filter,
                          actuator=ref.actuator, engine=engine)
    comp.reset(m0, trim, 0.4)
    ref2 = _naive_twin(comp)
    ref2.reset(m0, trim, 0.4)
    for k in range(1, 300):
        m = meas(k * dt)
        big = 40.0 if k % 7 == 0 else 1.0  # saturating demands now and then
        cmd = FlightCommand(x_out_cmd_rad=rng.normal(0, 0.1, 3) * big, x_out_cmd_dot_radps=rng.normal(0, 0.1, 3),
                            vt_cmd_mps=41.0)
        a, b = ref2.step(m, cmd), comp.step(m, cmd)
        np.testing.assert_allclose(b.surf_cmd_rad, a.surf_cmd_rad, rtol=0, atol=1e-12)
        assert b.throttle_cmd == pytest.approx(a.throttle_cmd, abs=1e-12)
        for key in ("p_cmd_dps", "q_cmd_dps", "r_cmd_dps"):
            assert b.diagnostics[key] == pytest.approx(a.diagnostics[key], abs=1e-9)


def test_pack_refuses_what_it_does_not_cover():
    from aftc_flight.controllers.indi import INDIController
    from aftc_flight.flight.runner import set_up_run

    sc = _sc("realistic/aileron_bias_step.yaml", 1.0)
    _, _, _, _, _, _, _, ndi, _ = set_up_run(sc, "ndi", 1, float(sc.dt_s), 120)
    with pytest.raises(TypeError, match="INDIController"):
        pack_indi(ndi)
    fresh = INDIController(ndi.model, ndi.allocator.config, float(sc.dt_s))
    pn, sn, pi, si = pack_indi(fresh)
    assert si is not fresh.Si and np.array_equal(si, fresh.Si)


def test_the_alarm_and_the_weights_are_those_of_the_reference():
    """After a paper flight with the fault, the controller's alarm has latched and its weights are those
    of the reference flown on the same flight (the weights are the adaptive law's whole state)."""
    from aftc_flight.flight.runner import set_up_run

    sc = _sc("paper/aileron_triangle.yaml", 16.0)
    captured = {}
    build = flight_setup.build_controller

    def keep(name, *a, **k):
        c = build(name, *a, **k)
        captured["ctrl"] = c
        return c

    try:
        flight_setup.build_controller = keep
        runner.run(sc, "adaptive-ftc", **_REF_KW)
    finally:
        flight_setup.build_controller = build
    ctrl = captured["ctrl"]
    assert ctrl.alarm and np.any(ctrl.w != 0.0)
    _, _, pa, sa = pack_adaptive(ctrl)
    assert sa[1] == 1.0 and np.array_equal(sa[2:2 + ctrl.w.size], ctrl.w.ravel())
    try:
        flight_setup.build_controller = lambda *a, **k: captured.__setitem__("ref", _naive_twin(build(*a, **k))) \
            or captured["ref"]
        runner.run(sc, "adaptive-ftc")
    finally:
        flight_setup.build_controller = build
    ref = captured["ref"]
    assert ref.alarm
    np.testing.assert_allclose(ctrl.w, ref.w, rtol=1e-7, atol=1e-9)
    with pytest.raises(TypeError, match="AdaptiveFTCController"):
        _, _, _, _, _, _, _, ndi, _ = set_up_run(sc, "ndi", 1, float(sc.dt_s), 10)
        pack_adaptive(ndi)
