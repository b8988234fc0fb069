"""Sensor faults on the YF-22: scenario and run-time, through the sensor model (the controller sees the
corrupted measurement, the truth is untouched), recorded as ``sensor_fault_<ch>_<unit>``; link-fault
shapes that would fly silently wrong refused before flying."""

import math

import numpy as np
import pytest

from aftc_flight.core.modes import SensorFault
from aftc_flight.core.shapes import Step
from aftc_flight.flight.sensors import SensorModel, Truth
from aftc_flight.runtime import InjectedFault
from aftc_flight.scenario.model import validate_scenario

D2R = math.pi / 180.0


def _truth(t_s=1.0):
    return Truth(t_s=t_s, omega_radps=np.array([0.1, -0.05, 0.02]), omega_dot_radps2=np.array([0.5, 0.2, -0.1]),
                 x_out_rad=np.array([0.01, 0.09, 0.2]), phi_rad=0.2, theta_rad=0.08, psi_rad=1.0,
                 gamma_rad=0.0, vt_mps=41.0, alt_m=300.0, qbar_pa=1000.0, surf_pos_rad=np.zeros(6), throttle=0.5)


def test_sensor_model_corrupts_the_measurement_not_the_truth():
    faults = [("p", SensorFault("bias", Step(0.5, 2 * D2R))), ("alpha", SensorFault("scale", Step(0.5, 0.5))),
              ("vt", SensorFault("bias", Step(0.5, 3.0))), ("vt", SensorFault("scale", Step(0.5, -0.1))),
              ("phi", SensorFault("stuck", Step(0.5, 1.0)))]
    sm = SensorModel(1 / 120, {}, {}, "filtered_gyro", np.random.default_rng(0), faults=faults)
    tr = _truth()
    sm.reset(tr)
    before = (tr.omega_radps.copy(), tr.x_out_rad.copy())
    m = sm.measure(tr)
    assert np.array_equal(tr.omega_radps, before[0]) and np.array_equal(tr.x_out_rad, before[1])
    assert m.omega_radps[0] == pytest.approx(0.1 + 2 * D2R) and m.omega_radps[1] == pytest.approx(-0.05)
    assert m.x_out_rad[1] == pytest.approx(1.5 * 0.09) and m.x_out_rad[0] == pytest.approx(0.01)
    assert m.vt_mps == pytest.approx(0.9 * (41.0 + 3.0))  # two faults on one channel act in list order
    assert m.phi_rad == pytest.approx(0.2)  # stuck at the onset reading...
    m2 = sm.measure(Truth(**{**tr.__dict__, "t_s": 1.01, "phi_rad": 0.5}))
    assert m2.phi_rad == pytest.approx(0.2)  # ...and stays there
    err = sm.fault_error()
    assert err["p"] == pytest.approx(2 * D2R) and err["vt"] == pytest.approx(0.9 * 44.0 - 41.0)
    assert err["phi"] == pytest.approx(0.2 - 0.5) and err["q"] == 0.0
    # the gyro fault reaches the filtered-gyro angular acceleration (a step in p: a derivative kick)
    sm0 = SensorModel(1 / 120, {}, {}, "filtered_gyro", np.random.default_rng(0))
    sm0.reset(tr)
    d = m.omega_dot_radps2 - sm0.measure(tr).omega_dot_radps2
    assert d[0] > 0.05 and d[1] == 0.0 and d[2] == 0.0


def test_runtime_faults_clear_but_scenario_faults_stay():
    sm = SensorModel(1 / 120, {}, {}, "ideal", np.random.default_rng(0),
                     faults=[("q", SensorFault("bias", Step(0.0, 0.01)))])
    sm.add_fault("q", SensorFault("bias", Step(0.0, 0.02)), runtime=True)
    sm.add_fault("r", SensorFault("bias", Step(0.0, 0.03)), runtime=True)
    assert sm.clear_runtime("q") == ["q"]
    assert [c for c, _ in sm.faults] == ["q", "r"]
    assert sm.clear_runtime() == ["r"] and [c for c, _ in sm.faults] == ["q"]
    with pytest.raises(ValueError, match="not a measured channel"):
        sm.add_fault("mu", SensorFault("bias", Step(0.0, 0.01)))


def _scen(faults, duration=1.5):
    return validate_scenario({
        "name": "sf", "plant": "yf22", "duration_s": duration, "seed": 2, "controllers": ["ndi"],
        "limits": {"aileron_deg": 90, "stabilator_deg": 90, "rudder_deg": 90},
        "sensors": {"angular_accel": "ideal"}, "faults": list(faults)})


def test_check_scenario_flies_link_faults_and_refuses_only_silently_wrong_shapes():
    from aftc_flight.flight import runner

    sc = _scen([{"channel": "p", "mode": "bias", "shape": {"type": "step", "start_s": 0.5, "amplitude_dps": 2}},
                {"channel": "aileron", "mode": "delay", "shape": {"type": "step", "start_s": 0.5, "amplitude_s": 0.1}},
                {"channel": "vt", "mode": "dropout", "shape": {"type": "step", "start_s": 0.5, "amplitude": 0.3}}])
    assert runner.check_scenario(sc) == []  # link faults are flown now (tests/flight/test_link_faults.py)
    bad = _scen(list(sc.faults[:1]) + [
        {"channel": "rudder", "mode": "delay", "shape": {"type": "step", "start_s": 0.5, "amplitude_s": 0.001}},
        {"channel": "q", "mode": "dropout", "shape": {"type": "sine", "start_s": 0.5, "amplitude": 0.5,
                                                      "frequency_hz": 1.0}}])
    issues = runner.check_scenario(bad)
    assert [loc for loc, _ in issues] == [("faults", 1, "shape"), ("faults", 2, "shape")]
    assert "shorter than half a step" in issues[0][1] and "it is a probability" in issues[1][1]
    r = runner.run(bad, "ndi")  # called without the CLI: an error result, never a flight
    assert r.status == "error" and "delay on rudder" in r.message and r.time_s.size == 0


class _Injector:
    """A sink that hands the runner run-time faults at given times."""

    def __init__(self, plan):
        self.plan = sorted(plan, key=lambda x: x[0])

    def start(self, meta):
        self.meta = meta

    def step(self, t_s, values):
        pass

    def event(self, ev):
        pass

    def finish(self, res):
        pass

    def poll_injections(self, t_s):
        out = [f for t, f in self.plan if t <= t_s + 1e-9]
        self.plan = [(t, f) for t, f in self.plan if t > t_s + 1e-9]
        return out


@pytest.mark.jsbsim
def test_scenario_and_runtime_sensor_faults_in_a_flight():
    pytest.importorskip("jsbsim")
    from aftc_flight.flight import runner

    sc = _scen([{"channel": "p", "mode": "bias", "shape": {"type": "step", "start_s": 0.5, "amplitude_dps": 2}},
                {"channel": "alpha", "mode": "bias", "shape": {"type": "step", "start_s": 0.25, "end_s": 0.75,
                                                               "amplitude_deg": -1}}])
    sink = _Injector([(0.5, InjectedFault("q", "bias", 1.5 * D2R)), (0.5, InjectedFault("r", "drift", 1.0 * D2R)),
                      (1.0, InjectedFault(None, "clear", clear=True))])
    r = runner.run(sc, "ndi", sinks=[sink])
    assert r.status == "ok", r.message
    assert sink.meta.extra["runtime_sensor_channels"] == ("p", "q", "r", "alpha", "beta", "phi", "theta",
                                                          "psi", "vt")
    t, s = r.time_s, r.signals
    dt = sc.dt_s
    on, off = (t >= 0.5 - 1e-9), (t < 0.5 - 1e-9)
    # scenario p bias: what the controller sees minus the truth, exactly (noise-free)
    np.testing.assert_allclose((s["p_dps"] - s["true_p_dps"])[on], 2.0, atol=1e-9)
    np.testing.assert_allclose((s["p_dps"] - s["true_p_dps"])[off], 0.0, atol=1e-12)
    np.testing.assert_allclose(s["sensor_fault_p_dps"], np.where(on, 2.0, 0.0), atol=1e-9)
    a_on = (t >= 0.25 - 1e-9) & (t < 0.75 - 1e-9)
    np.testing.assert_allclose(s["sensor_fault_alpha_deg"], np.where(a_on, -1.0, 0.0), atol=1e-9)
    np.testing.assert_allclose(s["alpha_deg"] - s["true_alpha_deg"], s["sensor_fault_alpha_deg"], atol=1e-9)
    # run-time: from the step after the injection until the clear at 1.0 s (scenario faults stay)
    rt = (t > 0.5 + dt / 2) & (t <= 1.0 + dt / 2)
    np.testing.assert_allclose(s["sensor_fault_q_dps"], np.where(rt, 1.5, 0.0), atol=1e-9)
    np.testing.assert_allclose(s["q_dps"] - s["true_q_dps"], s["sensor_fault_q_dps"], atol=1e-9)
    drift = s["sensor_fault_r_dps"][rt]
    np.testing.assert_allclose(np.diff(drift), 1.0 * dt, rtol=1e-6)  # 1 deg/s per second
    assert s["sensor_fault_r_dps"][~rt].max() == 0.0
    assert s["sensor_fault_p_dps"][-1] == pytest.approx(2.0)
    kinds = [(e.kind, e.channel) for e in r.events if e.channel in ("q", "r")]
    assert ("fault_onset", "q") in kinds and ("fault_end", "q") in kinds and ("fault_end", "r") in kinds
    # the fault is felt: the rate loops act on the corrupted gyro, so the truth moves away from the
    # fault-free flight (while each step's truth is never written by the sensor model)
    r0 = runner.run(_scen([]), "ndi")
    assert np.max(np.abs(r0.signals["true_p_dps"] - s["true_p_dps"])) > 0.1
