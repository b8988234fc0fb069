"""Closed-loop tests on the JSBSim YF-22 (short scenarios, seeded, deterministic)."""

import math

import numpy as np
import pytest

jsbsim = pytest.importorskip("jsbsim")

from aftc_flight.flight import runner  # noqa: E402
from aftc_flight.flight.onboard import AirframeOnboard  # noqa: E402
from aftc_flight.flight.plant import AIRCRAFT_DIR  # noqa: E402
from aftc_flight.flight.plant import JSBSimIO  # noqa: E402
from aftc_flight.flight.sensors import SensorModel  # noqa: E402
from aftc_flight.scenario.model import validate_scenario  # noqa: E402

pytestmark = pytest.mark.jsbsim


def scen(duration=8.0, faults=(), **kw):
    d = {"name": "t", "plant": "yf22", "duration_s": duration, "seed": 3,
         "limits": {"aileron_deg": 90, "stabilator_deg": 90, "rudder_deg": 90},
         "commands": {"alpha_deg": [{"type": "constant", "value": "trim"}],
                      "mu_deg": [{"type": "doublet", "start_s": 1.0, "amplitude": 15, "width_s": 2.5}]},
         "faults": list(faults)}
    d.update(kw)
    return validate_scenario(d)


AIL = {"channel": "aileron", "mode": "bias",
       "shape": {"type": "triangle", "start_s": 1.0, "rise_s": 3.0, "fall_s": 3.0, "amplitude_deg": 40}}


def test_onboard_model_matches_jsbsim_accelerations():
    io = JSBSimIO.create(1 / 120)
    io.start(41.0, 300.0, 0.0, 0.7, -1.4, True)
    model = AirframeOnboard()
    sens = SensorModel(1 / 120, {}, {}, "ideal", np.random.default_rng(0))
    rng = np.random.default_rng(1)
    errs = []
    u0 = io.surf_pos()
    for k in range(240):
        io.set_surfaces(u0 + 0.05 * np.sin(0.05 * k + np.arange(6)) + 0.01 * rng.standard_normal(6))
        io.run()
        tr = io.truth()
        f, b = model.inner(sens.measure(tr))
        errs.append(tr.omega_dot_radps2 - (f + b @ tr.surf_pos_rad))
    err = np.max(np.abs(errs), axis=0)
    assert np.all(err < 0.02), err  # rad/s^2, against accelerations of ~1-5 rad/s^2


@pytest.mark.parametrize("ctrl", ["ndi", "indi", "adaptive-ftc", "active-ftc"])
def test_each_controller_flies_a_bank_doublet(ctrl):
    r = runner.run(scen(), ctrl, seed=3)
    assert r.status == "ok", r.message
    assert r.metrics["tracking_rmse"]["mu_deg"] < 1.0
    assert r.metrics["tracking_rmse"]["alpha_deg"] < 0.5
    assert set(runner.signal_names()) <= set(r.signals)
    assert np.all(np.isfinite(r.signals["alpha_deg"]))


def test_active_ftc_cancels_aileron_fault_ndi_does_not():
    sc = scen(duration=8.0, faults=[AIL])
    ndi = runner.run(sc, "ndi", seed=3)
    ftc = runner.run(sc, "active-ftc", seed=3)
    assert ftc.status == "ok"
    mu_ftc = ftc.metrics["tracking_rmse"]["mu_deg"]
    assert ndi.status != "ok" or ndi.metrics["tracking_rmse"]["mu_deg"] > 10 * mu_ftc
    det = ftc.metrics["detection"]["aileron"]
    assert det["delay_s"] is not None and det["delay_s"] <= 0.5
    assert ftc.metrics["false_alarms"]["count"] == 0
    assert ftc.metrics["isolation"]["correct"]
    assert any(e.kind == "detection" and e.channel == "aileron" for e in ftc.events)


def test_determinism_with_noise_and_turbulence():
    sc = scen(duration=4.0, environment={"turbulence": "moderate"},
              sensors={"noise": {"p_dps": 0.2, "q_dps": 0.2, "r_dps": 0.2, "alpha_deg": 0.1},
                       "angular_accel": "filtered_gyro"})
    a = runner.run(sc, "active-ftc", seed=11)
    b = runner.run(sc, "active-ftc", seed=11)
    c = runner.run(sc, "active-ftc", seed=12)
    for n in ("alpha_deg", "p_dps", "fault_est_aileron_deg", "surf_cmd_rudder_left_deg", "surf_cmd_rudder_right_deg"):
        np.testing.assert_array_equal(a.signals[n], b.signals[n])
    assert not np.array_equal(a.signals["p_dps"], c.signals["p_dps"])


def test_divergence_is_a_status_not_an_exception(monkeypatch):
    from aftc_flight.controllers import ndi as ndi_mod

    real = ndi_mod.NDIController.step

    def bad(self, m, cmd):
        out = real(self, m, cmd)
        if m.t_s > 1.0:
            return type(out)(np.full_like(out.surf_cmd_rad, np.nan), out.throttle_cmd, out.diagnostics)
        return out

    monkeypatch.setattr(ndi_mod.NDIController, "step", bad)
    r = runner.run(scen(duration=3.0), "ndi", seed=3)
    assert r.status == "diverged"
    assert 1.0 < r.status_time_s < 1.1
    assert r.time_s[-1] <= r.status_time_s + 1e-9
    assert np.all(np.isfinite(r.signals["alpha_deg"]))


def test_bad_controller_name_is_an_error_result():
    r = runner.run(scen(duration=1.0), "pid", seed=0)
    assert r.status == "error" and "unknown controller" in r.message


def test_plug_in_on_a_users_fgfdmexec():
    # the user's own FGFDMExec, loaded and set up by their script
    fdm = jsbsim.FGFDMExec(None)
    fdm.set_debug_level(0)
    fdm.set_aircraft_path(str(AIRCRAFT_DIR))
    fdm.set_dt(1 / 120)
    assert fdm.load_model("wvu_yf22")
    r = runner.run(scen(duration=4.0, faults=[AIL]), "active-ftc", seed=3, fdm=fdm)
    assert r.status == "ok"
    assert fdm["simulation/sim-time-sec"] == pytest.approx(4.0, abs=0.02)
    assert r.metrics["detection"]["aileron"]["delay_s"] is not None


def test_onboard_actuator_model_reproduces_jsbsim_actuator():
    from aftc_flight.controllers.filters import ActuatorModel

    io = JSBSimIO.create(1 / 120)
    io.start(41.0, 300.0, 0.0, 0.7, -1.4, True)
    u0 = io.surf_pos()
    lim = np.full(6, 25 * math.pi / 180)
    io.set_limits(-lim, lim, 250 * math.pi / 180)
    act = ActuatorModel(0.0424, 0.02, 1 / 120, 6, -lim, lim, u0, 250 * math.pi / 180)
    err = 0.0
    for k in range(120):
        cmd = u0 + (0.6 if (k // 30) % 2 else -0.6) * np.array([1, -1, 0.5, 0.5, 1, 1])  # saturating, rate-limited
        io.set_surfaces(cmd)
        io.run()
        err = max(err, float(np.max(np.abs(io.surf_pos() - act.step(cmd)))))
    assert err < 1e-9


def test_rudder_hardover_is_declared_and_reallocated_without_loss_of_control():
    hard = {"channel": "rudder", "mode": "hardover",
            "shape": {"type": "step", "start_s": 2.0, "amplitude_deg": 10}}
    sc = scen(duration=10.0, faults=[hard], limits={"aileron_deg": 25, "stabilator_deg": 25, "rudder_deg": 30})
    r = runner.run(sc, "active-ftc", seed=3)
    # the hardover's sideslip transient goes beyond the data's 10 deg: flown on, not lost
    assert r.status in ("ok", "left_envelope"), r.message
    kinds = [(e.kind, e.channel) for e in r.events]
    assert ("failure_declared", "rudder") in kinds and ("reconfiguration", "rudder") in kinds
    assert r.signals["failed_rudder"][-1] == 1.0
    late = r.time_s > 7.0  # after the transient: back on the bank command, no loss of control
    assert np.max(np.abs(r.signals["true_mu_deg"] - r.signals["mu_cmd_deg"])[late]) < 3.0
    assert np.max(np.abs(r.signals["true_alpha_deg"])) < 15.0


def test_one_rudder_hardover_is_declared_and_the_other_rudder_takes_over():
    hard = {"channel": "rudder_left", "mode": "hardover",
            "shape": {"type": "step", "start_s": 2.0, "amplitude_deg": 10}}
    sc = scen(duration=8.0, faults=[hard], limits={"aileron_deg": 25, "stabilator_deg": 25, "rudder_deg": 30})
    r = runner.run(sc, "active-ftc", seed=3)
    assert r.status == "ok", r.message
    declared = [e for e in r.events if e.kind == "failure_declared"]
    assert declared and all(e.text.startswith("rudder_left declared failed") for e in declared)
    assert declared[0].t_s - 2.0 < 1.0
    assert r.signals["failed_rudder"][-1] == 1.0
    late = r.time_s > 4.0
    # the right rudder cancels the left one's yaw: it sits on the other side, about -10 deg
    assert np.mean(r.signals["surf_cmd_rudder_right_deg"][late]) < -7.0
    assert np.max(np.abs(r.signals["true_beta_deg"][late])) < 1.5
    assert np.max(np.abs(r.signals["true_mu_deg"] - r.signals["mu_cmd_deg"])[late]) < 3.0


def test_a_declared_surface_that_still_responds_is_frozen_not_chased():
    # a 15 deg bias on one aileron: the compensation spreads over both ailerons, so this aileron
    # departs from both its command and the uncompensated one and is declared failed; it still
    # responds, so it must get a frozen command (commanding it to its measured position would walk
    # it 15 deg further every actuator time constant, to the limit)
    bias = {"channel": "aileron_left", "mode": "bias", "shape": {"type": "step", "start_s": 1.5, "amplitude_deg": 15}}
    r = runner.run(scen(duration=6.0, faults=[bias]), "active-ftc", seed=3)
    assert r.status == "ok", r.message
    assert any(e.kind == "failure_declared" and e.text.startswith("aileron_left") for e in r.events)
    late = r.time_s > 3.0
    assert np.ptp(r.signals["surf_pos_aileron_left_deg"][late]) < 0.5  # frozen, not running away
    assert np.max(np.abs(r.signals["true_beta_deg"])) < 3.0


def test_plug_in_autopilot_on_a_user_loop_cancels_a_fault():
    from aftc_flight.flight.plugin import FTCAutopilot

    fdm = jsbsim.FGFDMExec(None)
    fdm.set_debug_level(0)
    fdm.set_aircraft_path(str(AIRCRAFT_DIR))
    fdm.set_dt(1 / 120)
    assert fdm.load_model("wvu_yf22")
    # the user's own set-up: IC and trim
    fdm["ic/h-sl-ft"], fdm["ic/vt-kts"] = 1000.0, 80.0
    fdm.run_ic()
    fdm["propulsion/set-running"] = -1
    fdm["fcs/throttle-cmd-norm"] = 0.5
    fdm["simulation/do_simple_trim"] = 1
    ap = FTCAutopilot(fdm)
    for k in range(600):
        if k == 120:  # the user injects a 10 deg aileron bias (left -, right +)
            fdm["fcs/aileron_left/bias-rad"], fdm["fcs/aileron_right/bias-rad"] = -0.1745, 0.1745
        ap.set_command(mu_deg=10.0 if k > 240 else 0.0)
        ap.step()
        fdm.run()
    assert abs(math.degrees(fdm["velocities/p-rad_sec"])) < 5.0
    assert any(e.kind == "detection" and e.channel == "aileron" for e in ap.events)
    assert ap.last.diagnostics["fault_est_aileron_deg"] == pytest.approx(10.0, abs=1.0)


def test_sensor_fault_and_run_time_injection():
    from aftc_flight.runtime import InjectedFault

    class Injector:
        def __init__(self):
            self.done = False

        def start(self, meta): pass

        def step(self, t_s, values): pass

        def event(self, e): pass

        def finish(self, r): self.result = r

        def poll_injections(self, t_s):
            if t_s >= 2.0 and not self.done:
                self.done = True
                return [InjectedFault("aileron", "bias", math.radians(8.0))]
            return []

    gyro = {"channel": "q", "mode": "bias", "shape": {"type": "step", "start_s": 1.0, "amplitude_dps": 2.0}}
    sink = Injector()
    r = runner.run(scen(duration=4.0, faults=[gyro]), "active-ftc", seed=3, sinks=[sink])
    assert r.status == "ok" and sink.result is r
    late = r.time_s > 1.5
    # the measured q carries the 2 deg/s bias the truth does not have
    assert np.mean((r.signals["q_dps"] - r.signals["true_q_dps"])[late]) == pytest.approx(2.0, abs=0.05)
    assert any(e.kind == "detection" and e.channel == "aileron" and e.t_s > 2.0 for e in r.events)
    assert r.signals["fault_true_aileron_deg"][-1] == pytest.approx(8.0, abs=0.5)


def test_scenario_clip_limits_reach_jsbsim():
    # the paper's +-90 deg clip must be what JSBSim applies (IC/trim must not restore the XML's 25 deg)
    big = {"channel": "aileron", "mode": "bias", "shape": {"type": "step", "start_s": 0.5, "amplitude_deg": 40}}
    r = runner.run(scen(duration=1.5, faults=[big]), "ndi", seed=3)
    assert np.max(np.abs(r.signals["surf_pos_aileron_right_deg"])) > 30.0
    sc = scen(duration=1.5, faults=[big], limits={"aileron_deg": 20, "stabilator_deg": 20, "rudder_deg": 20})
    r2 = runner.run(sc, "ndi", seed=3)
    assert np.max(np.abs(r2.signals["surf_pos_aileron_right_deg"])) <= 20.0 + 1e-6
