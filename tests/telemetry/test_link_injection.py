"""MAV_CMD_INJECT_FAILURE DELAYED / INTERMITTENT -> link faults (``delay`` s, ``dropout`` probability).

The pure mapping, the sink (FI_LNK_* parameters, which runs accept link faults, STATUSTEXT with the
reason of every refusal), and a pymavlink client end to end on the YF-22 in JSBSim: DELAYED on servo 5
lags the rudder_left surface by exactly round(delay/dt) steps, INTERMITTENT on the gyro holds lost
rate samples, OK clears both, SYS_FAILURE_EN=0 still denies."""

import inspect
import math
import os
from pathlib import Path

import numpy as np
import pytest

from aftc_flight.runtime import RunMeta
from aftc_flight.telemetry import InjectionSettings, SyntheticFlight, map_inject_failure
from aftc_flight.telemetry.mavlink_inject import (
    MAV_RESULT_ACCEPTED, MAV_RESULT_DENIED, MAV_RESULT_TEMPORARILY_REJECTED, MAV_RESULT_UNSUPPORTED,
)
from aftc_flight.telemetry.mavlink_link import MavlinkSink, runtime_link_faults

from .helpers import InjectionLog, PumpSink, RawClient, ScriptSink, mavlink2

os.environ.setdefault("MAVLINK20", "1")

SERVOS = ("aileron_left", "aileron_right", "stabilator_left", "stabilator_right", "rudder_left", "rudder_right")
SENSORS = ("p", "q", "r", "alpha", "beta", "phi", "theta", "psi", "vt")
DT = 1.0 / 120.0
ROOT = Path(__file__).resolve().parents[2]
DELAYED, INTERMITTENT = 6, 7
SERVO, GYRO, MAG, AIRSPEED = 102, 0, 2, 8


def inject(unit, ftype, inst, *, link=True, delay_s=0.1, drop_p=0.5, dt_s=DT):
    s = InjectionSettings(link_delay_s=delay_s, link_drop_p=drop_p)
    return map_inject_failure(unit, ftype, inst, servo_channels=SERVOS, sensor_channels=SENSORS, settings=s,
                              link_faults=link, dt_s=dt_s)


def faults(d):
    return [(f.channel, f.mode, f.magnitude, f.clear, f.source) for f in d.faults]


# ---------------------------------------------------------------- the pure mapping

def test_delayed_on_a_servo_is_a_command_link_delay_of_fi_lnk_delay_s():
    d = inject(SERVO, DELAYED, 5, delay_s=0.15)
    assert d.result == MAV_RESULT_ACCEPTED
    assert faults(d) == [("rudder_left", "delay", 0.15, False, "mavlink")]
    assert "delayed" in d.text and "rudder_left" in d.text and "0.15 s" in d.text
    d = inject(SERVO, DELAYED, 0)  # all servos: one link fault per surface
    assert [(c, m, v) for c, m, v, _, _ in faults(d)] == [(c, "delay", 0.1) for c in SERVOS]


def test_intermittent_on_sensors_is_a_measurement_link_dropout_of_fi_lnk_drop_p():
    d = inject(GYRO, INTERMITTENT, 0, drop_p=0.3)
    assert d.result == MAV_RESULT_ACCEPTED
    assert faults(d) == [(c, "dropout", 0.3, False, "mavlink") for c in ("p", "q", "r")]
    assert faults(inject(GYRO, INTERMITTENT, 2)) == [("q", "dropout", 0.5, False, "mavlink")]
    assert faults(inject(AIRSPEED, DELAYED, 1)) == [("vt", "delay", 0.1, False, "mavlink")]  # s: no unit factor
    assert faults(inject(MAG, INTERMITTENT, 0)) == [("psi", "dropout", 0.5, False, "mavlink")]
    d = inject(SERVO, INTERMITTENT, 1, drop_p=1.0)  # p = 1: the surface holds its last command
    assert faults(d) == [("aileron_left", "dropout", 1.0, False, "mavlink")]


def test_ok_clears_the_link_faults_of_the_addressed_channels():
    assert faults(inject(SERVO, 0, 5)) == [("rudder_left", "clear", 0.0, True, "mavlink")]
    assert [c for c, _, _, clear, _ in faults(inject(GYRO, 0, 0)) if clear] == ["p", "q", "r"]


@pytest.mark.parametrize("unit,ftype,inst,kw,result,reason", [
    (SERVO, DELAYED, 5, {"link": False}, MAV_RESULT_UNSUPPORTED, "unsupported, no link faults"),
    (GYRO, INTERMITTENT, 1, {"link": False}, MAV_RESULT_UNSUPPORTED, "unsupported, no link faults"),
    (SERVO, DELAYED, 5, {"delay_s": 0.004}, MAV_RESULT_DENIED, "0.004 < dt/2"),  # round(0.004 * 120) = 0
    (SERVO, DELAYED, 5, {"delay_s": 0.0}, MAV_RESULT_DENIED, "no delay"),
    (GYRO, INTERMITTENT, 1, {"drop_p": 0.0}, MAV_RESULT_DENIED, "FI_LNK_DROP_P=0, no loss"),
    (GYRO, INTERMITTENT, 1, {"drop_p": 1.5}, MAV_RESULT_DENIED, "1.5 not in 0..1"),
    (SERVO, DELAYED, 7, {}, MAV_RESULT_DENIED, "no servo 7"),
    (GYRO, DELAYED, 4, {}, MAV_RESULT_DENIED, "no instance 4"),
    (100, DELAYED, 0, {}, MAV_RESULT_UNSUPPORTED, "unit 100 unsupported"),  # battery
    (SERVO, 9, 1, {}, MAV_RESULT_UNSUPPORTED, "unknown type 9"),
    (SERVO, DELAYED, 1.5, {}, MAV_RESULT_DENIED, "non-integer"),
])
def test_refusals_say_why_in_one_line(unit, ftype, inst, kw, result, reason):
    d = inject(unit, ftype, inst, **kw)
    assert d.result == result and d.faults == ()
    assert reason in d.text and "\n" not in d.text and len(d.text) <= 50, d.text  # one STATUSTEXT


def test_delay_of_exactly_half_a_step_or_more_is_accepted():
    assert inject(SERVO, DELAYED, 1, delay_s=0.5 * DT * 1.01).result == MAV_RESULT_ACCEPTED
    assert inject(SERVO, DELAYED, 1, delay_s=0.004, dt_s=None).result == MAV_RESULT_ACCEPTED  # dt unknown


def test_a_bad_step_is_a_programming_error_not_a_decision():
    for bad in (0.0, -DT, float("nan"), float("inf")):
        with pytest.raises(ValueError, match="dt_s must be a finite step > 0 s"):
            inject(SERVO, DELAYED, 5, dt_s=bad)


def test_which_runs_fly_link_faults():
    names = ("phi_deg",)
    assert runtime_link_faults(RunMeta("s", "yf22", "ndi", DT, 1.0, names))
    assert not runtime_link_faults(RunMeta("s", "pemfc", "active-ftc", 1e-3, 1.0, names))
    assert not runtime_link_faults(RunMeta("s", "lfc", "active-ftc", 1e-2, 1.0, names))
    said = RunMeta("s", "pemfc", "active-ftc", 1e-3, 1.0, names, extra={"runtime_link_modes": ("delay", "dropout")})
    assert runtime_link_faults(said)
    assert not runtime_link_faults(RunMeta("s", "yf22", "ndi", DT, 1.0, names, extra={"runtime_link_modes": ()}))
    assert not runtime_link_faults(RunMeta("s", "yf22", "ndi", DT, 1.0, names), override=False)


# ---------------------------------------------------------------- the sink on a loopback socket

@pytest.fixture
def client():
    c = RawClient()
    yield c
    c.close()


def by_type(msgs):
    out = {}
    for m in msgs:
        out.setdefault(m.get_type(), []).append(m)
    return out


def statustexts(got):
    """STATUSTEXT texts in order, chunks (same non-zero id) joined."""
    out, open_id = [], {}
    for m in got.get("STATUSTEXT", []):
        if m.id == 0:
            out.append(m.text)
        elif m.id in open_id:
            out[open_id[m.id]] += m.text
        else:
            open_id[m.id] = len(out)
            out.append(m.text)
    return out


def test_sink_params_set_the_link_magnitudes_and_every_refusal_has_a_statustext(client):
    sink = MavlinkSink("udpin:127.0.0.1:0")
    client.target = sink.local_address
    e = client.enc
    real = mavlink2.MAV_PARAM_TYPE_REAL32

    def params(t):
        client.send(e.param_set_encode(1, 1, b"FI_LNK_DELAY_S", 0.25, real))
        client.send(e.param_set_encode(1, 1, b"FI_LNK_DROP_P", 0.2, real))
        client.send(e.param_set_encode(1, 1, b"FI_LNK_DROP_P", 1.5, real))  # out of range: rejected, kept 0.2

    def injections(t):
        client.send(client.command_long(420, SERVO, DELAYED, 5))
        client.send(client.command_long(420, SERVO, INTERMITTENT, 2))
        client.send(client.command_long(420, 100, DELAYED, 0))  # battery: no such unit here
        client.send(client.command_long(420, SERVO, DELAYED, 9))  # no servo 9
        client.send(client.command_long(420, GYRO, DELAYED, 1))  # no runtime sensor channels on this run

    def locked(t):
        client.send(e.param_set_encode(1, 1, b"SYS_FAILURE_EN", 0.0, mavlink2.MAV_PARAM_TYPE_INT32))
        client.send(client.command_long(420, SERVO, INTERMITTENT, 1))

    log = InjectionLog(sink)
    SyntheticFlight(2.0).run([ScriptSink({0.3: params, 0.6: injections, 1.2: locked}), log, PumpSink(client)])
    got = by_type(client.receive(0.2))
    acks = [(m.command, m.result) for m in got["COMMAND_ACK"]]
    assert acks == [(420, MAV_RESULT_ACCEPTED), (420, MAV_RESULT_ACCEPTED), (420, MAV_RESULT_UNSUPPORTED),
                    (420, MAV_RESULT_DENIED), (420, MAV_RESULT_UNSUPPORTED), (420, MAV_RESULT_DENIED)]
    assert [(f.channel, f.mode, f.magnitude) for _, f in log.got] == [
        ("rudder_left", "delay", pytest.approx(0.25)), ("aileron_right", "dropout", pytest.approx(0.2))]
    texts = [t for t in statustexts(got)  # (not the synthetic run's own events)
             if t.startswith(("param ", "inject ", "inject:", "failure injection"))]
    expected = ["param FI_LNK_DROP_P rejected", "inject delayed 0.25 s: servo 5 (rudder_left)",
                "inject intermittent p=0.2: servo 2 (aileron_right)", "inject failure: unit 100 unsupported",
                "inject failure: no servo 9 (1..6, 0 = all)", "inject failure: unit 0 not on this plant",
                "failure injection disabled (SYS_FAILURE_EN=0)"]
    assert texts == expected
    assert sink.stats["injections_accepted"] == 2 and sink.stats["injections_denied"] == 4


def test_sink_on_a_plant_without_link_faults_refuses_with_the_reason(client):
    sink = MavlinkSink("udpin:127.0.0.1:0", link_faults=False)
    client.target = sink.local_address
    log = InjectionLog(sink)
    send = lambda t: client.send(client.command_long(420, SERVO, DELAYED, 5))  # noqa: E731
    SyntheticFlight(1.0).run([ScriptSink({0.3: send}), log, PumpSink(client)])
    got = by_type(client.receive(0.2))
    assert [m.result for m in got["COMMAND_ACK"]] == [MAV_RESULT_UNSUPPORTED] and log.got == []
    assert statustexts(got)[0] == "inject: delayed unsupported, no link faults"


def test_injection_before_the_run_starts_is_temporarily_rejected_with_a_statustext(client):
    sink = MavlinkSink("udpin:127.0.0.1:0")
    client.target = sink.local_address
    try:
        client.send(client.command_long(420, SERVO, DELAYED, 5))
        for _ in range(50):
            if sink.service():
                break
        got = by_type(client.receive(0.2))
    finally:
        sink.close()
    assert [m.result for m in got["COMMAND_ACK"]] == [MAV_RESULT_TEMPORARILY_REJECTED]
    assert statustexts(got) == ["inject failure: no run yet (vehicle not started)"]


# ---------------------------------------------------------------- end to end on the YF-22 (JSBSim)

def _model_positions(rx_rad, pos0_rad, lim_rad):
    """Surface positions JSBSim's actuator gives for received commands ``rx`` (the onboard actuator
    model reproduces aircraft/wvu_yf22 to 1e-9): position at step k after rx[0..k-1]."""
    from aftc_flight.airframe.data import load_airframe_data
    from aftc_flight.controllers.filters import ActuatorModel

    data = load_airframe_data()
    act = ActuatorModel(data.actuator_tau_s, data.actuator_delay_s, DT, 6, -lim_rad, lim_rad, pos0_rad,
                        math.radians(250.0))
    return np.array([pos0_rad] + [act.step(u) for u in rx_rad[:-1]])


def _received(cmd, col, k0, k1, n):
    """Commands the surfaces receive under a delay of n steps on column ``col`` from step k0, cleared
    at k1 (aftc_flight.flight.links: held until the first delayed sample arrives, the newest at clear)."""
    rx = cmd.copy()
    for k in range(k0, k1):
        rx[k, col] = cmd[max(k0 - 1, k - n), col]
    return rx


@pytest.mark.jsbsim
@pytest.mark.parametrize("engine", ["python", "auto"])  # auto: the compiled loop where it takes the sinks
def test_ground_station_delayed_servo_and_intermittent_gyro_fly_on_the_yf22(client, engine):
    pytest.importorskip("jsbsim")
    from aftc_flight.flight import runner
    from aftc_flight.scenario.model import validate_scenario

    sc = validate_scenario({
        "name": "mavlink-link-faults", "plant": "yf22", "duration_s": 3.0, "seed": 2, "controllers": ["ndi"],
        "limits": {"aileron_deg": 25, "stabilator_deg": 25, "rudder_deg": 30, "rate_dps": 250},
        "sensors": {"angular_accel": "ideal"},
        "commands": {"mu_deg": [{"type": "doublet", "start_s": 0.5, "amplitude": 15, "width_s": 2}],
                     "beta_deg": [{"type": "doublet", "start_s": 1.1, "amplitude": 3, "width_s": 1.2}]}})
    sink = MavlinkSink("udpin:127.0.0.1:0")
    client.target = sink.local_address
    e = client.enc
    delay_s = 0.15

    def denied(t):  # locked: DELAYED is denied like every other type
        client.send(e.param_set_encode(1, 1, b"SYS_FAILURE_EN", 0.0, mavlink2.MAV_PARAM_TYPE_INT32))
        client.send(client.command_long(420, SERVO, DELAYED, 5))

    def delayed(t):
        client.send(e.param_set_encode(1, 1, b"SYS_FAILURE_EN", 1.0, mavlink2.MAV_PARAM_TYPE_INT32))
        client.send(e.param_set_encode(1, 1, b"FI_LNK_DELAY_S", delay_s, mavlink2.MAV_PARAM_TYPE_REAL32))
        client.send(client.command_long(420, SERVO, DELAYED, 5))  # servo 5 = rudder_left

    def intermittent(t):
        client.send(client.command_long(420, GYRO, INTERMITTENT, 0))  # p, q, r at FI_LNK_DROP_P = 0.5
        client.send(client.command_long(420, 100, INTERMITTENT, 0))  # battery: refused with a reason
        client.send(client.command_long(420, AIRSPEED, DELAYED, 1))  # vt measurement link, FI_LNK_DELAY_S

    def ok(t):
        client.send(client.command_long(420, SERVO, 0, 5))
        client.send(client.command_long(420, GYRO, 0, 0))
        client.send(client.command_long(420, AIRSPEED, 0, 1))

    log = InjectionLog(sink)
    kw = {"engine": engine} if "engine" in inspect.signature(runner.run).parameters else {}
    res = runner.run(sc, "ndi", sinks=[ScriptSink({0.5: denied, 1.0: delayed, 1.3: intermittent, 2.4: ok}),
                                       log, PumpSink(client)], **kw)
    assert res.status == "ok", res.message
    assert res.engine in (("python",) if engine == "python" else ("python", "compiled"))
    got = by_type(client.receive(0.2))
    assert [m.result for m in got["COMMAND_ACK"]] == [MAV_RESULT_DENIED, MAV_RESULT_ACCEPTED, MAV_RESULT_ACCEPTED,
                                                      MAV_RESULT_UNSUPPORTED, MAV_RESULT_ACCEPTED] + [MAV_RESULT_ACCEPTED] * 3
    texts = statustexts(got)
    assert "failure injection disabled (SYS_FAILURE_EN=0)" in texts
    assert "inject delayed 0.15 s: servo 5 (rudder_left)" in texts
    assert "inject intermittent p=0.5: sensor p, q, r" in texts
    assert "inject failure: unit 100 unsupported" in texts
    steps = {(f.channel, f.mode): round(t / DT) for t, f in log.got}
    k0, kg = steps[("rudder_left", "delay")], steps[("q", "dropout")]
    k1 = steps[("rudder_left", "clear")]
    kv = steps[("vt", "delay")]
    assert steps[("q", "clear")] == steps[("vt", "clear")] == k1 and kv == kg and round(1.0 / DT) <= k0 <= round(1.0 / DT) + 3 and k0 < kg < k1

    # DELAYED: the rudder_left surface follows its command round(delay/dt) steps late, exactly
    n = round(delay_s / DT)
    cmd = np.stack([res.signals[f"surf_cmd_{s}_deg"] for s in SERVOS], 1) * (math.pi / 180)
    pos = np.stack([res.signals[f"surf_pos_{s}_deg"] for s in SERVOS], 1) * (math.pi / 180)
    lim = np.radians([25, 25, 25, 25, 30, 30])
    err = {m: np.max(np.abs(_model_positions(_received(cmd, 4, k0, k1, m), pos[0], lim) - pos)[:, 4])
           for m in (n - 1, n, n + 1)}
    print(f"{res.engine}: injected at steps k0={k0} (delay), kg={kg} (gyro), cleared k1={k1}; n={n}; "
          f"max |model(received) - surf_pos| rad for lag n-1, n, n+1: {err[n - 1]:.3g}, {err[n]:.3g}, {err[n + 1]:.3g}")
    assert err[n] < 1e-9 and err[n - 1] > 1e-4 and err[n + 1] > 1e-4, err
    others = [0, 1, 2, 3, 5]  # the other surfaces get the command as sent, before, during and after
    assert np.max(np.abs(_model_positions(cmd, pos[0], lim) - pos)[:, others]) < 1e-9
    assert np.max(np.abs(res.signals["fault_true_rudder_deg"][k0:k1])) > 0.05

    # INTERMITTENT: lost gyro samples are held (from the next measurement on), the truth is untouched
    for ax in ("p", "q", "r"):
        meas, true = res.signals[f"{ax}_dps"], res.signals[f"true_{ax}_dps"]
        assert np.array_equal(meas[:kg + 1], true[:kg + 1]) and np.array_equal(meas[k1 + 1:], true[k1 + 1:])
        win = slice(kg + 1, k1 + 1)
        held = meas[win] != true[win]
        print(f"{ax}: {held.mean():.3f} of the samples held while intermittent")
        assert 0.3 < held.mean() < 0.7, (ax, held.mean())
        assert np.all(np.isin(meas[win], true[kg:k1 + 1]))  # every reading is a true sample, maybe an old one
    # DELAYED airspeed: the controller's vt is the clean vt of round(delay/dt) steps earlier (held until
    # the first delayed sample arrives; the measurement link starts with the next measurement)
    vt = res.signals["vt_mps"]
    clean = vt - res.signals["sensor_fault_vt_mps"]  # the sensor's own output (no noise here: the truth)
    k = np.arange(kv + 1, k1 + 1)
    assert np.array_equal(vt[k], clean[np.maximum(kv, k - n)])
    assert not np.array_equal(vt[k], clean[np.maximum(kv, k - n - 1)])  # not n + 1 steps
    assert not np.array_equal(vt[k], clean[np.maximum(kv, k - n + 1)])  # nor n - 1
    assert np.array_equal(vt[:kv + 1], clean[:kv + 1]) and np.array_equal(vt[k1 + 1:], clean[k1 + 1:])
    assert np.max(np.abs(vt[k] - clean[k])) > 1e-3  # the aircraft's speed changed meanwhile
    kinds = [(ev.kind, ev.channel) for ev in res.events]
    assert ("fault_onset", "rudder_left") in kinds and ("fault_end", "rudder_left") in kinds
    assert ("fault_onset", "q") in kinds and ("fault_end", "q") in kinds
    assert sink.stats["injections_accepted"] == 6 and sink.stats["injections_denied"] == 2


def test_fuel_cell_run_refuses_delayed_with_the_reason_and_still_takes_other_types(client):
    """A plant whose runner flies no link faults (PEMFC): DELAYED is UNSUPPORTED with its STATUSTEXT and
    nothing reaches the run; WRONG (a bias in degrees, FI_SRV_BIAS_DEG) does not apply to a valve and
    is UNSUPPORTED with its reason too; a SLOW (fraction of effectiveness lost) on the same servo in the
    same breath is accepted and flown."""
    from aftc_flight.plants import load_runner
    from aftc_flight.scenario import load_scenario

    sc = load_scenario(ROOT / "scenarios/pemfc/valve_faults_h2_failure.yaml").model_copy(update={"duration_s": 1.0})
    sink = MavlinkSink("udpin:127.0.0.1:0")
    client.target = sink.local_address

    def both(t):
        client.send(client.command_long(420, SERVO, DELAYED, 1))
        client.send(client.command_long(420, SERVO, 4, 1))
        client.send(client.command_long(420, SERVO, 5, 1))

    log = InjectionLog(sink)
    res = load_runner("pemfc").run(sc, "active-ftc", seed=1, sinks=[ScriptSink({0.3: both}), log, PumpSink(client)])
    assert res.status == "ok", res.message
    got = by_type(client.receive(0.2))
    assert [m.result for m in got["COMMAND_ACK"]] == [MAV_RESULT_UNSUPPORTED, MAV_RESULT_UNSUPPORTED,
                                                      MAV_RESULT_ACCEPTED]
    texts = statustexts(got)
    assert texts[:3] == ["inject: delayed unsupported, no link faults",
                         "inject wrong: servo is a valve, not an angle", "inject slow: servo 1 (u_h2)"]
    assert all(len(t) <= 50 for t in texts[:3])
    assert [(f.channel, f.mode) for _, f in log.got] == [("u_h2", "loss_of_effectiveness")]
    assert not sink.link_faults
