"""Link faults (delay, dropout) on the YF-22: the pure source-index functions against the core's
LinkFault, the command links to the surfaces and the measurement links to the controller in JSBSim
flights, run-time injection, determinism, and bit-identity with the link path on but idle."""

from __future__ import annotations

import inspect
import math
from pathlib import Path

import numpy as np
import pytest

from aftc_flight.airframe.data import SURFACES, load_airframe_data
from aftc_flight.controllers.filters import ActuatorModel
from aftc_flight.core.modes import LinkFault
from aftc_flight.core.shapes import Step
from aftc_flight.flight.links import LinkBank, compose_sources, delay_source, dropout_source
from aftc_flight.runtime import InjectedFault
from aftc_flight.scenario import validate_scenario

D2R = math.pi / 180.0
DT = 1.0 / 120.0
ROOT = Path(__file__).resolve().parents[2]


# ---------------------------------------------------------------- pure functions (no JSBSim)

def _core_out(lf: LinkFault, x: np.ndarray) -> np.ndarray:
    return np.array([lf.transmit(v, k * DT) for k, v in enumerate(x)])


def test_constant_delay_equals_core_linkfault_once_the_line_has_filled():
    n_tot, k0, n = 400, 100, 24
    x = np.random.default_rng(0).normal(size=n_tot)
    v = np.where(np.arange(n_tot) >= k0, n * DT, 0.0)
    src = delay_source(v, DT)
    core = _core_out(LinkFault("delay", Step(k0 * DT - 1e-9, 1.0), DT, delay_s=n * DT), x)
    assert np.array_equal(src[:k0], np.arange(k0))                      # healthy before the onset
    assert np.all(src[k0:k0 + n] == k0 - 1)                             # nothing new has arrived yet: hold
    assert np.array_equal(x[src[k0 + n:]], core[k0 + n:])               # then the core's delay exactly
    assert np.array_equal(src[k0 + n:], np.arange(k0 + n, n_tot) - n)
    # from t = 0: the first sample until the line fills, exactly as the core class
    src0 = delay_source(np.full(n_tot, n * DT), DT)
    core0 = _core_out(LinkFault("delay", Step(0.0, 1.0), DT, delay_s=n * DT), x)
    assert np.array_equal(x[src0], core0)


def test_delay_end_delivers_the_newest_sample_and_drops_those_in_flight():
    v = np.zeros(200)
    v[50:120] = 10 * DT
    src = delay_source(v, DT)
    assert src[119] == 109 and np.array_equal(src[120:], np.arange(120, 200))
    assert np.all(np.diff(src) >= 0)  # never goes back to an older sample


def test_dropout_equals_core_linkfault_draw_for_draw():
    n_tot, p = 600, 0.4
    x = np.random.default_rng(1).normal(size=n_tot)
    win = (np.arange(n_tot) >= 120) & (np.arange(n_tot) < 480)
    src = dropout_source(np.where(win, p, 0.0), np.random.default_rng(77).random(n_tot))
    core = LinkFault("dropout", Step(120 * DT - 1e-9, 1.0, end_s=480 * DT - 1e-9), DT, probability=p, seed=77)
    assert np.array_equal(x[src], _core_out(core, x))
    held = src != np.arange(n_tot)
    assert 0.3 < held[win].mean() < 0.5 and not held[~win].any()


def test_dropout_probability_one_holds_and_zero_passes():
    u = np.random.default_rng(2).random(100)
    assert np.all(dropout_source(np.where(np.arange(100) >= 30, 1.0, 0.0), u)[30:] == 29)
    assert np.array_equal(dropout_source(np.ones(100), u), np.zeros(100, dtype=int))  # the first gets through
    assert np.array_equal(dropout_source(np.zeros(100), u), np.arange(100))


def test_links_in_series_compose_and_clearing_keeps_the_past():
    d = delay_source(np.where(np.arange(300) >= 40, 5 * DT, 0.0), DT)
    q = dropout_source(np.where(np.arange(300) >= 60, 0.5, 0.0), np.random.default_rng(3).random(300))
    both = compose_sources(d, q)
    assert np.array_equal(both, d[q]) and np.all(both <= np.arange(300))
    bank = LinkBank(("a", "b"), 299, DT)
    bank.add("a", "delay", [0], np.where(np.arange(300) >= 40, 5 * DT, 0.0), np.random.default_rng(0),
             label="x", runtime=True)
    before = bank.source()
    assert bank.clear_runtime(100, "a") == ["a"]
    after = bank.source()
    assert np.array_equal(after[:100], before[:100]) and np.array_equal(after[100:, 0], np.arange(100, 300))
    assert np.array_equal(after[:, 1], np.arange(300))  # the other link untouched
    with pytest.raises(ValueError, match="delay must be >= 0"):
        bank.add("b", "delay", [1], np.full(300, -0.1), np.random.default_rng(0), label="y")


# ---------------------------------------------------------------- JSBSim flights

def _run(sc, controller, **kw):
    """The Python reference loop (``engine="python"`` where the runner dispatches to a compiled one)."""
    from aftc_flight.flight import runner

    if "engine" in inspect.signature(runner.run).parameters:
        kw.setdefault("engine", "python")
    return runner.run(sc, controller, **kw)


def _scen(faults, duration=5.0, seed=3, noise=None, accel="ideal"):
    sensors = {"angular_accel": accel}
    if noise:
        sensors["noise"] = noise
    return validate_scenario({
        "name": "link", "plant": "yf22", "duration_s": duration, "seed": seed, "controllers": ["ndi"],
        "limits": {"aileron_deg": 25, "stabilator_deg": 25, "rudder_deg": 30, "rate_dps": 250},
        "sensors": sensors,
        "commands": {"mu_deg": [{"type": "doublet", "start_s": 0.5, "amplitude": 15, "width_s": 2}],
                     "beta_deg": [{"type": "doublet", "start_s": 1.5, "amplitude": 2, "width_s": 2}]},
        "faults": list(faults)})


def _arrays(r, fmt):
    return np.stack([r.signals[fmt.format(s)] for s in SURFACES], 1) * D2R


def _model_positions(rx, pos0, lim):
    """The surface positions JSBSim's actuator gives for the commands ``rx`` (the onboard model
    reproduces it to 1e-9, tests/flight/test_jsbsim_loop.py): position at step k after rx[0..k-1]."""
    data = load_airframe_data()
    act = ActuatorModel(data.actuator_tau_s, data.actuator_delay_s, DT, 6, -lim, lim, pos0, 250 * D2R)
    return np.array([pos0] + [act.step(u) for u in rx[:-1]])


LIM = np.array([25, 25, 25, 25, 30, 30]) * D2R


def _delayed(cmd, cols, k0, n):
    rx = cmd.copy()
    for k in range(k0, len(cmd)):
        rx[k, cols] = cmd[k0 - 1, cols] if k < k0 + n else cmd[k - n, cols]
    return rx


@pytest.mark.jsbsim
def test_rudder_command_delay_lags_the_surfaces_by_exactly_round_delay_over_dt():
    sc = _scen([{"channel": "rudder", "mode": "delay", "shape": {"type": "step", "start_s": 1.0, "amplitude_s": 0.2}}])
    r = _run(sc, "ndi")
    assert r.status == "ok", r.message
    n, k0 = round(0.2 / DT), round(1.0 / DT)
    cmd, pos = _arrays(r, "surf_cmd_{}_deg"), _arrays(r, "surf_pos_{}_deg")
    err = {m: np.max(np.abs(_model_positions(_delayed(cmd, [4, 5], k0, m), pos[0], LIM) - pos)[:, 4:])
           for m in (n - 1, n, n + 1)}
    assert err[n] < 1e-9 and err[n - 1] > 1e-3 and err[n + 1] > 1e-3, err
    healthy = _model_positions(cmd, pos[0], LIM)  # the other surfaces get the command as sent
    assert np.max(np.abs(healthy - pos)[:, :4]) < 1e-9
    ft = r.signals["fault_true_rudder_deg"]
    assert np.all(ft[:k0] == 0.0) and np.max(np.abs(ft[k0:])) > 0.5
    assert np.all(r.signals["fault_true_aileron_deg"] == 0.0) and np.all(r.signals["fault_true_elevator_deg"] == 0.0)
    assert [(e.kind, e.channel) for e in r.events] == [("fault_onset", "rudder")]


@pytest.mark.jsbsim
def test_aileron_command_dropout_p1_holds_the_last_command_and_p0_is_no_fault():
    k0 = round(1.0 / DT)
    sc1 = _scen([{"channel": "aileron", "mode": "dropout",
                  "shape": {"type": "step", "start_s": 1.0, "amplitude": 1.0, "end_s": 2.0}}], duration=3.0)
    r = _run(sc1, "ndi")
    assert r.status == "ok", r.message
    cmd, pos = _arrays(r, "surf_cmd_{}_deg"), _arrays(r, "surf_pos_{}_deg")
    rx = cmd.copy()
    k1 = round(2.0 / DT)
    rx[k0:k1, :2] = cmd[k0 - 1, :2]  # both ailerons hold the last command received
    assert np.max(np.abs(_model_positions(rx, pos[0], LIM) - pos)) < 1e-9
    assert np.ptp(cmd[k0:k1, 0]) > 1e-3  # the controller kept commanding
    # p = 0 over the whole run: the link path is on (history, transmit) and changes nothing, bit for bit
    ref = _run(_scen([], duration=3.0), "ndi")
    for mode, ch in (("dropout", "aileron"), ("dropout", "q")):
        r0 = _run(_scen([{"channel": ch, "mode": mode, "shape": {"type": "step", "start_s": 0.0,
                                                                          "amplitude": 0.0}}], duration=3.0), "ndi")
        assert set(r0.signals) == set(ref.signals)
        for name, v in ref.signals.items():
            assert np.array_equal(v, r0.signals[name], equal_nan=True), (ch, name)


@pytest.mark.jsbsim
def test_q_measurement_delay_shifts_the_measured_q_by_the_delay_and_leaves_the_truth():
    sc = _scen([{"channel": "q", "mode": "delay", "shape": {"type": "step", "start_s": 1.0, "amplitude_s": 0.1}}],
               duration=3.0)
    r = _run(sc, "ndi")
    assert r.status == "ok", r.message
    n, k0 = round(0.1 / DT), round(1.0 / DT)
    q, tq = r.signals["q_dps"], r.signals["true_q_dps"]
    assert np.array_equal(q[:k0], tq[:k0])                  # noise-free sensors: measured = truth before
    assert np.all(q[k0:k0 + n] == tq[k0 - 1])               # held until the first delayed sample arrives
    assert np.array_equal(q[k0 + n:], tq[k0:-n])            # then exactly n steps late
    assert np.allclose(r.signals["sensor_fault_q_dps"], q - tq, atol=1e-9)
    assert np.max(np.abs(r.signals["sensor_fault_q_dps"])) > 0.1
    assert np.array_equal(r.signals["p_dps"], r.signals["true_p_dps"])  # other channels untouched
    assert np.all(r.signals["sensor_fault_p_dps"] == 0.0)


@pytest.mark.jsbsim
def test_measurement_dropout_is_deterministic_for_a_seed_and_reaches_the_filtered_acceleration():
    f = [{"channel": "q", "mode": "dropout", "shape": {"type": "step", "start_s": 0.5, "amplitude": 0.5}}]
    noise = {"q_dps": 0.3}
    a = _run(_scen(f, duration=2.0, noise=noise, accel="filtered_gyro"), "ndi")
    b = _run(_scen(f, duration=2.0, noise=noise, accel="filtered_gyro"), "ndi")
    c = _run(_scen(f, duration=2.0, noise=noise, accel="filtered_gyro", seed=4), "ndi")
    for name in a.signals:
        assert np.array_equal(a.signals[name], b.signals[name], equal_nan=True), name
    held = lambda r: np.diff(r.signals["q_dps"]) == 0.0  # noisy q: repeats only when a sample is lost
    k0 = round(0.5 / DT)
    assert not held(a)[:k0 - 1].any() and 0.35 < held(a)[k0:].mean() < 0.65
    assert not np.array_equal(held(a), held(c))
    ref = _run(_scen([], duration=2.0, noise=noise, accel="filtered_gyro"), "ndi")
    assert np.array_equal(a.signals["qdot_dps2"][:k0], ref.signals["qdot_dps2"][:k0])
    assert not np.array_equal(a.signals["qdot_dps2"], ref.signals["qdot_dps2"])


class _Injector:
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
        out = []
        while self.plan and self.plan[0][0] <= t_s + 1e-9:
            out.append(self.plan.pop(0)[1])
        return out


@pytest.mark.jsbsim
def test_runtime_link_injections_fly_and_clear():
    t0, t1 = 1.0, 2.0
    k0, k1, n = round(t0 / DT), round(t1 / DT), round(0.2 / DT)
    inj = _Injector([(t0, InjectedFault("rudder", "delay", 0.2)), (t0, InjectedFault("q", "dropout", 1.0)),
                     (t1, InjectedFault(None, "clear", clear=True)),
                     (t1, InjectedFault("aileron", "delay", 0.001))])
    r = _run(_scen([], duration=3.0), "ndi", sinks=[inj])
    assert r.status == "ok", r.message
    cmd, pos = _arrays(r, "surf_cmd_{}_deg"), _arrays(r, "surf_pos_{}_deg")
    rx = _delayed(cmd, [4, 5], k0, n)
    rx[k1:, 4:] = cmd[k1:, 4:]  # cleared: the newest command at once
    assert np.max(np.abs(_model_positions(rx, pos[0], LIM) - pos)) < 1e-9
    q, tq = r.signals["q_dps"], r.signals["true_q_dps"]
    # the measurement at the injection step was taken before it arrived: held from the next one
    assert np.array_equal(q[:k0 + 1], tq[:k0 + 1]) and np.all(q[k0 + 1:k1 + 1] == tq[k0])
    assert np.array_equal(q[k1 + 1:], tq[k1 + 1:])
    kinds = [(e.kind, e.channel) for e in r.events]
    assert ("fault_onset", "rudder") in kinds and ("fault_onset", "q") in kinds
    assert kinds.count(("fault_end", "rudder")) == 1 and kinds.count(("fault_end", "q")) == 1
    assert kinds.count(("fault_onset", "rudder")) == 1 and kinds.count(("fault_onset", "q")) == 1
    assert any(e.kind == "status" and "shorter than half a step" in e.text for e in r.events)


def test_mavlink_delayed_and_intermittent_map_onto_the_runner_link_modes():
    """MAV_CMD_INJECT_FAILURE DELAYED/INTERMITTENT become the link modes this runner flies (servo: command
    link, gyro: measurement link) when the sink says the run flies link faults; otherwise UNSUPPORTED
    with the reason and nothing injected."""
    from aftc_flight.telemetry.mavlink_inject import (FAILURE_UNIT_SENSOR_GYRO, FAILURE_UNIT_SYSTEM_SERVO,
                                                      MAV_RESULT_ACCEPTED, MAV_RESULT_UNSUPPORTED,
                                                      InjectionSettings, map_inject_failure)

    for unit, ft in ((FAILURE_UNIT_SYSTEM_SERVO, 6), (FAILURE_UNIT_SYSTEM_SERVO, 7), (FAILURE_UNIT_SENSOR_GYRO, 6),
                     (FAILURE_UNIT_SENSOR_GYRO, 7)):
        kw = dict(servo_channels=SURFACES, sensor_channels=("p", "q", "r"), settings=InjectionSettings(),
                  dt_s=1.0 / 120.0)
        d = map_inject_failure(unit, ft, 1, **kw)
        assert d.result == MAV_RESULT_UNSUPPORTED and d.faults == ()
        assert ("delayed" if ft == 6 else "intermittent") in d.text and "unsupported" in d.text
        d = map_inject_failure(unit, ft, 1, link_faults=True, **kw)
        assert d.result == MAV_RESULT_ACCEPTED
        channel = SURFACES[0] if unit == FAILURE_UNIT_SYSTEM_SERVO else "p"
        assert [(f.channel, f.mode) for f in d.faults] == [(channel, "delay" if ft == 6 else "dropout")]


def test_shipped_link_scenarios_validate_and_pass_the_preflight_hook():
    from aftc_flight import cli
    from aftc_flight.flight import runner
    from aftc_flight.scenario import load_scenario

    paths = [ROOT / "scenarios/realistic" / f for f in
             ("rudder_command_delay.yaml", "q_sensor_dropout.yaml", "aileron_command_dropout.yaml")]
    assert cli.main(["validate", *map(str, paths)]) == 0
    for p in paths:
        sc = load_scenario(str(p))
        assert runner.check_scenario(sc) == [] and any(f.kind == "link" for f in sc.faults)


def _truth(k, q):
    from aftc_flight.flight.sensors import Truth

    return Truth(t_s=k * DT, omega_radps=np.array([0.1, q, 0.02]), omega_dot_radps2=np.zeros(3),
                 x_out_rad=np.array([0.01, 0.09, 0.2]), phi_rad=0.2, theta_rad=0.08, psi_rad=1.0, gamma_rad=0.0,
                 vt_mps=41.0 + k, alt_m=300.0, qbar_pa=1000.0, surf_pos_rad=np.zeros(6), throttle=0.5)


def test_measurement_link_carries_the_faulted_sensor_output_and_records_its_error():
    """The link acts after the sensor faults (it carries the sensor's output); fault_error = received -
    clean; two links on one channel in list order; other channels pass through."""
    from aftc_flight.core.modes import SensorFault
    from aftc_flight.flight.sensors import FAULT_CHANNELS, SensorModel

    n_steps, n = 60, 5
    bank = LinkBank(FAULT_CHANNELS, n_steps, DT)
    on = np.where(np.arange(n_steps + 1) >= 10, 1.0, 0.0)
    bank.add("q", "delay", [1], on * n * DT, np.random.default_rng(0), label="d")
    bank.add("vt", "dropout", [8], on, np.random.default_rng(0), label="p1")  # p = 1: holds
    bank.add("vt", "delay", [8], on * n * DT, np.random.default_rng(0), label="d2")  # then delayed: still held
    sm = SensorModel(DT, {}, {}, "ideal", np.random.default_rng(0), links=bank,
                     faults=[("q", SensorFault("bias", Step(0.0, 0.5)))])
    qs = 0.01 * np.arange(n_steps + 1)
    sm.reset(_truth(0, qs[0]))
    got, err, vt = [], [], []
    for k in range(n_steps + 1):
        m = sm.measure(_truth(k, qs[k]), k * DT)
        got.append(m.omega_radps[1])
        err.append(sm.fault_error()["q"])
        vt.append(m.vt_mps)
        assert m.omega_radps[0] == 0.1 and m.phi_rad == 0.2
    got, err = np.array(got), np.array(err)
    src = delay_source(on * n * DT, DT)
    assert np.allclose(got, qs[src] + 0.5, rtol=0, atol=1e-15)           # delayed *biased* rate
    assert np.allclose(err, got - qs, rtol=0, atol=1e-15)                # bias + the delay's error
    assert vt[:10] == [41.0 + k for k in range(10)] and set(vt[10:]) == {50.0}
    with pytest.raises(ValueError, match="columns"):
        LinkBank(FAULT_CHANNELS, 10, DT).add("x", "delay", [9], np.zeros(11), np.random.default_rng(0), label="x")


@pytest.mark.jsbsim
def test_overlapping_command_links_act_in_list_order_per_surface():
    k0, k1, n = round(1.0 / DT), round(1.5 / DT), round(0.1 / DT)
    sc = _scen([{"channel": "rudder", "mode": "delay", "shape": {"type": "step", "start_s": 1.0, "amplitude_s": 0.1}},
                {"channel": "rudder_left", "mode": "dropout", "shape": {"type": "step", "start_s": 1.5, "amplitude": 1.0}}],
               duration=3.0)
    r = _run(sc, "ndi")
    assert r.status == "ok", r.message
    cmd, pos = _arrays(r, "surf_cmd_{}_deg"), _arrays(r, "surf_pos_{}_deg")
    rx = _delayed(cmd, [4, 5], k0, n)
    rx[k1:, 4] = rx[k1 - 1, 4]  # the left rudder then holds the last delayed command it received
    assert np.max(np.abs(_model_positions(rx, pos[0], LIM) - pos)) < 1e-9


@pytest.mark.jsbsim
def test_shipped_rudder_command_delay_is_detected_by_the_active_ftc_nnas():
    """The NNAS sees the residual of a surface that no longer follows its onboard actuator model: the
    0.2 s rudder command delay raises the rudder alarm (the compensation of it is not stabilising:
    see the scenario's comment)."""
    from aftc_flight.scenario import load_scenario

    sc = load_scenario(str(ROOT / "scenarios/realistic/rudder_command_delay.yaml"))
    r = _run(sc.model_copy(update={"duration_s": 12.0}), "active-ftc")
    det = r.metrics["detection"]["rudder"]
    assert det["delay_s"] is not None and 0.0 <= det["delay_s"] <= 0.5, det
    t = r.time_s
    assert np.all(r.signals["fault_true_rudder_deg"][t < 10.0] == 0.0)
    assert np.all(r.signals["alarm_rudder"][t < 10.0] == 0.0) and r.signals["alarm_rudder"][t > 11.0].max() == 1.0


def test_time_varying_delay_follows_the_shape_and_only_all_short_delays_are_refused():
    from aftc_flight.flight import runner
    from aftc_flight.flight.faults import link_magnitude_issue

    v = np.clip((np.arange(600) - 100) * DT / 2.0, 0.0, 0.3) * (np.arange(600) >= 100)  # ramp 0 -> 0.3 s
    src = delay_source(v, DT)
    lag = np.arange(600) - src
    assert lag[-1] == round(0.3 / DT) and np.all(np.diff(src) >= 0) and lag.max() <= round(0.3 / DT)
    assert link_magnitude_issue("delay", v, DT) is None                      # passes through short delays
    assert "half a step" in link_magnitude_issue("delay", np.where(v > 0, 0.004, 0.0), DT)
    assert "probability" in link_magnitude_issue("dropout", np.full(5, 1.5), DT)
    ramp = _scen([{"channel": "rudder", "mode": "delay",
                   "shape": {"type": "ramp", "start_s": 1.0, "duration_s": 2.0, "amplitude_s": 0.3}}])
    assert runner.check_scenario(ramp) == []


@pytest.mark.jsbsim
@pytest.mark.parametrize("fault", [
    {"channel": "rudder", "mode": "delay", "shape": {"type": "step", "start_s": 1.0, "amplitude_s": 0.1}},
    {"channel": "q", "mode": "dropout", "shape": {"type": "step", "start_s": 1.0, "amplitude": 0.7}}])
def test_compiled_loop_flies_link_faults_like_the_python_runner_or_declines_them(fault):
    """Guard for the engine dispatch: the compiled loop (aftc_flight.fast) must either decline a
    link-fault scenario (covers() gives a reason) or give the reference's numbers."""
    loop = pytest.importorskip("aftc_flight.fast.loop")
    sc = _scen([fault], duration=2.5)
    if loop.covers(sc, "ndi") is not None:
        return
    ref, fast = _run(sc, "ndi"), loop.run(sc, "ndi")
    assert (fast.status, fast.time_s.size) == (ref.status, ref.time_s.size)
    for name, v in ref.signals.items():
        assert np.allclose(fast.signals[name], v, rtol=0, atol=1e-6, equal_nan=True), name


# ---------------------------------------------------------------- stale gyro samples (active FTC step 10)

def test_link_bank_age_is_the_steps_since_the_held_sample_was_sent():
    bank = LinkBank(("p", "q", "r"), 40, DT)
    n = bank.n  # the 41 step times of a 40-step run
    v = np.where(np.arange(n) >= 10, 0.25, 0.0)  # delay 0.25 s = 30 steps from step 10
    bank.add("q", "delay", [1], v, np.random.default_rng(0), label="q delay")
    ages = [bank.age_steps(k, 1) for k in range(n)]
    assert ages[:10] == [0] * 10
    # held: the sample of step 9 until the first delayed one arrives (step 40), then 30 steps old
    assert ages[10:] == [min(k - 9, 30) for k in range(10, n)]
    assert all(bank.age_steps(k, 0) == 0 for k in range(n))  # a column without links is always fresh


@pytest.mark.jsbsim
def test_sensor_model_reports_the_age_of_held_gyro_samples():
    f = [{"channel": "q", "mode": "dropout", "shape": {"type": "step", "start_s": 0.5, "amplitude": 0.9}}]
    sc = _scen(f, duration=1.5, noise={"q_dps": 0.3}, accel="filtered_gyro")
    seen = []
    from aftc_flight.flight import runner
    from aftc_flight.flight.sensors import SensorModel

    measure = SensorModel.measure

    def spy(self, truth, t_s=None):
        m = measure(self, truth, t_s)
        seen.append((t_s, m.omega_age_s.copy(), m.omega_radps.copy()))
        return m

    try:
        SensorModel.measure = spy
        r = runner.run(sc, "ndi", engine="python")
    finally:
        SensorModel.measure = measure
    assert r.status == "ok"
    ages = np.array([a for _, a, _ in seen])
    q = np.array([w[1] for _, _, w in seen])
    assert np.all(ages[:, [0, 2]] == 0.0)
    held = np.concatenate([[False], np.diff(q) == 0.0])  # noisy q repeats only when a sample is lost
    assert np.array_equal(ages[:, 1] > 0.0, held)
    # the age grows by one step per held sample
    k = np.flatnonzero(held)
    assert np.allclose(ages[k, 1] - ages[k - 1, 1], DT)


@pytest.mark.jsbsim
def test_active_ftc_holds_its_fdi_on_stale_q_and_flies_like_ndi(active_ftc_with):
    """90 % q-measurement dropout (10–30 s): the elevator channel's NNAS and analyzer updates are held
    while q is stale (step 10 of aftc_flight.controllers.active_ftc): α RMSE 0.48° (NDI 0.44°, INDI
    0.63°) and no false alarm; without it (stale_settle_s = 0) the held q reads as an elevator fault,
    α 3.84° with 2 false alarms."""
    from aftc_flight.flight import runner
    from aftc_flight.scenario import load_scenario

    sc = load_scenario(ROOT / "scenarios" / "realistic" / "q_sensor_dropout.yaml")
    on, ndi = runner.run(sc, "active-ftc"), runner.run(sc, "ndi")
    a, n = on.metrics["tracking_rmse"]["alpha_deg"], ndi.metrics["tracking_rmse"]["alpha_deg"]
    assert on.status == "ok" and a <= 1.25 * n, (a, n)
    assert on.metrics["false_alarms"]["count"] == 0
    active_ftc_with(stale_settle_s=0.0)
    off = runner.run(sc, "active-ftc")
    assert off.metrics["tracking_rmse"]["alpha_deg"] > 3.0 * a


# ---------------------------------------------------------------- command-path delay (active FTC step 11)

@pytest.mark.jsbsim
def test_active_ftc_identifies_a_rudder_command_delay_and_flies_like_ndi(active_ftc_with):
    """50 ms rudder command delay from 10 s (realistic case, 40 s): the active FTC identifies the delay
    from the rudder position feedback (step 11 of aftc_flight.controllers.active_ftc) about a second
    after the onset (0.050 s at 11.0 s) and then compares the response with the delayed actuator
    model: β RMSE 1.05° (NDI 0.88°, no false alarm). Without the identification (delay_max_s = 0) its
    compensation of the apparent rudder fault destabilises the yaw loop (β 5.1°)."""
    from aftc_flight.flight import runner
    from aftc_flight.scenario import load_scenario

    sc = load_scenario(ROOT / "scenarios" / "realistic" / "rudder_command_delay.yaml")
    f = sc.faults[0]
    sc = sc.model_copy(update={"faults": [f.model_copy(update={"shape": f.shape.model_copy(update={"amplitude": 0.05})})]})
    on, ndi = runner.run(sc, "active-ftc"), runner.run(sc, "ndi")
    a, n = on.metrics["tracking_rmse"]["beta_deg"], ndi.metrics["tracking_rmse"]["beta_deg"]
    assert on.status == "ok" and a <= 1.25 * n, (a, n)
    assert on.metrics["false_alarms"]["count"] == 0
    found = [e for e in on.events if "command path delayed" in e.text]
    assert {e.text.split()[0] for e in found} == {"rudder_left", "rudder_right"}
    assert all(10.0 < e.t_s < 11.5 for e in found)
    assert all(0.04 <= float(e.text.split("by ")[1].split(" s")[0]) <= 0.06 for e in found)
    active_ftc_with(delay_max_s=0.0)
    off = runner.run(sc, "active-ftc")
    assert off.metrics["tracking_rmse"]["beta_deg"] > 3.0 * a
    assert not any("command path delayed" in e.text for e in off.events)


@pytest.mark.jsbsim
@pytest.mark.parametrize("name", ["aileron_bias_step", "aileron_right_stuck", "rudder_hardover_stop",
                                  "aileron_intermittent", "fault_free_120s"])
def test_no_command_delay_is_identified_without_one(name):
    """A bias, a stuck or hardover surface, an intermittent fault or none: the frame-to-frame
    position changes shift every lag alike, so no delay is identified (and the flight is unchanged)."""
    from aftc_flight.flight import runner
    from aftc_flight.scenario import load_scenario

    sc = load_scenario(ROOT / "scenarios" / "realistic" / f"{name}.yaml")
    r = runner.run(sc.model_copy(update={"duration_s": min(sc.duration_s, 40.0)}), "active-ftc")
    assert r.status == "ok"
    assert not any("command path" in e.text for e in r.events), [e.text for e in r.events]
