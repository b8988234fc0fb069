"""The MAVLink vehicle link on loopback sockets, fed by the synthetic step stream."""

import math
import os
import random
import socket

import numpy as np
import pytest

from aftc_flight.telemetry import SyntheticFlight, TelemetryError
from aftc_flight.telemetry.mavlink_link import MavlinkSink

from .helpers import InjectionLog, PumpSink, RawClient, ScriptSink, mavlink2

os.environ.setdefault("MAVLINK20", "1")
KEY = bytes(range(1, 33))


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


def at(result, t_s):
    i = int(np.argmin(np.abs(result.time_s - t_s)))
    assert abs(result.time_s[i] - t_s) < 0.6e-3  # time_boot_ms is rounded to the ms
    return {k: v[i] for k, v in result.signals.items()}


def test_streams_rates_and_values_in_sim_time(client):
    sink = MavlinkSink(f"udpout:127.0.0.1:{client.port}")
    res = SyntheticFlight(10.0).run([sink, PumpSink(client)])
    got = by_type(client.receive(0.3))
    hb = got["HEARTBEAT"]
    assert len(hb) == 12  # t = 0..10 s at 1 Hz + the STANDBY one at finish
    assert all(m.type == mavlink2.MAV_TYPE_FIXED_WING and m.autopilot == mavlink2.MAV_AUTOPILOT_GENERIC for m in hb)
    assert all(m.get_srcSystem() == 1 and m.get_srcComponent() == 1 for m in hb)
    for name, hz in (("ATTITUDE", 15.0), ("GLOBAL_POSITION_INT", 5.0)):
        ms = [m.time_boot_ms for m in got[name]]
        rate = (len(ms) - 1) / ((ms[-1] - ms[0]) / 1000.0)
        assert rate == pytest.approx(hz, rel=0.02), name
    assert len(got["VFR_HUD"]) == 41 and len(got["SYS_STATUS"]) == 11 and len(got["SERVO_OUTPUT_RAW"]) == 51
    for m in got["ATTITUDE"][::10]:
        v = at(res, m.time_boot_ms / 1000.0)
        assert m.roll == pytest.approx(math.radians(v["phi_deg"]), abs=1e-6)
        assert m.pitch == pytest.approx(math.radians(v["theta_deg"]), abs=1e-6)
        assert m.yawspeed == pytest.approx(math.radians(v["r_dps"]), abs=1e-6)
    for m in got["GLOBAL_POSITION_INT"][1::5]:
        v = at(res, m.time_boot_ms / 1000.0)
        assert m.lat == round(v["lat_deg"] * 1e7) and m.lon == round(v["lon_deg"] * 1e7)
        assert m.alt == round(v["alt_m"] * 1000)
        assert m.relative_alt == round((v["alt_m"] - res.signals["alt_m"][0]) * 1000)
        speed = math.hypot(m.vx, m.vy) / 100.0
        assert speed == pytest.approx(41.0 * math.cos(math.radians(v["gamma_deg"])), rel=0.02)
    fe = [m for m in got["NAMED_VALUE_FLOAT"] if m.name == "fe_ail"]
    assert len(fe) == 51
    v = at(res, fe[25].time_boot_ms / 1000.0)
    assert fe[25].value == pytest.approx(v["fault_est_aileron_deg"], rel=1e-6)
    assert sink.stats["sent"]["ATTITUDE"] == len(got["ATTITUDE"])


def test_heartbeat_state_and_statustext_follow_the_alarm(client):
    sink = MavlinkSink(f"udpout:127.0.0.1:{client.port}")
    res = SyntheticFlight(9.0).run([sink, PumpSink(client)])
    got = by_type(client.receive(0.3))
    alarm = res.signals["alarm_aileron"]
    states = [m.system_status for m in got["HEARTBEAT"]]
    for k, s in enumerate(states[:-1]):  # heartbeats at t = k s
        assert s == (mavlink2.MAV_STATE_CRITICAL if alarm[k * 120] > 0.5 else mavlink2.MAV_STATE_ACTIVE), k
    assert mavlink2.MAV_STATE_CRITICAL in states and states[-1] == mavlink2.MAV_STATE_STANDBY
    texts = [(m.severity, m.text) for m in got["STATUSTEXT"]]
    assert any("aileron fault detected" in t and sev <= mavlink2.MAV_SEVERITY_WARNING for sev, t in texts)
    health = [m.onboard_control_sensors_health & mavlink2.MAV_SYS_STATUS_SENSOR_MOTOR_OUTPUTS
              for m in got["SYS_STATUS"]]
    assert 0 in health and health[0] != 0


def _session(client, sink, actions, duration_s=3.0):
    log = InjectionLog(sink)
    res = SyntheticFlight(duration_s).run([ScriptSink(actions), log, PumpSink(client)])
    return res, log, by_type(client.receive(0.2))


def test_ground_station_handshake_params_missions_and_injection(client):
    sink = MavlinkSink("udpin:127.0.0.1:0")
    client.target = sink.local_address
    e = client.enc

    def hello(t):
        client.send(e.heartbeat_encode(6, 8, 0, 0, 4, 3))
        client.send(client.command_long(mavlink2.MAV_CMD_REQUEST_MESSAGE, 148))
        client.send(client.command_long(mavlink2.MAV_CMD_REQUEST_MESSAGE, 242))
        client.send(e.param_request_list_encode(1, 1))
        client.send(e.param_request_read_encode(1, 1, b"SYS_FAILURE_EN", -1))
        client.send(e.mission_request_list_encode(1, 1, 0))
        client.send(client.command_long(mavlink2.MAV_CMD_REQUEST_PROTOCOL_VERSION, 1))
        client.send(client.command_long(mavlink2.MAV_CMD_COMPONENT_ARM_DISARM, 1))
        client.send(client.command_long(mavlink2.MAV_CMD_REQUEST_MESSAGE, 148, target_system=42))  # not us
        client.send(client.command_long(mavlink2.MAV_CMD_SET_MESSAGE_INTERVAL, 30, 500000))

    def denied(t):
        client.send(e.param_set_encode(1, 1, b"SYS_FAILURE_EN", 0.0, mavlink2.MAV_PARAM_TYPE_INT32))
        client.send(client.command_long(mavlink2.MAV_CMD_INJECT_FAILURE, 102, 4, 1))

    def accepted(t):
        client.send(e.param_set_encode(1, 1, b"SYS_FAILURE_EN", 1.0, mavlink2.MAV_PARAM_TYPE_INT32))
        client.send(e.param_set_encode(1, 1, b"FI_SRV_BIAS_DEG", 8.0, mavlink2.MAV_PARAM_TYPE_REAL32))
        client.send(client.command_long(mavlink2.MAV_CMD_INJECT_FAILURE, 102, 4, 1))

    res, log, got = _session(client, sink, {0.5: hello, 1.0: denied, 2.0: accepted})
    assert len(got["AUTOPILOT_VERSION"]) == 1
    assert got["AUTOPILOT_VERSION"][0].capabilities & mavlink2.MAV_PROTOCOL_CAPABILITY_MAVLINK2
    assert len(got["HOME_POSITION"]) == 1
    acks = [(m.command, m.result) for m in got["COMMAND_ACK"]]
    # PROTOCOL_VERSION is not in pymavlink 2.4.50's common dialect: UNSUPPORTED (QGC then keeps MAVLink 2)
    assert acks == [(512, 0), (512, 0), (519, 3), (400, 3), (511, 0), (420, 2), (420, 0)]
    assert sink.stats["handler_errors"] == 0
    assert all(m.target_system == 255 and m.target_component == 190 for m in got["COMMAND_ACK"])
    params = got["PARAM_VALUE"]
    assert {p.param_id for p in params[:10]} >= {"SYS_FAILURE_EN", "MAV_SYS_ID", "FI_SRV_BIAS_DEG",
                                                  "FI_LNK_DELAY_S", "FI_LNK_DROP_P"}
    assert all(p.param_count == 10 for p in params)
    assert [p.param_value for p in params if p.param_id == "SYS_FAILURE_EN"] == [1.0, 1.0, 0.0, 1.0]
    assert [m.count for m in got["MISSION_COUNT"]] == [0]
    # ATTITUDE slowed to 2 Hz from t = 0.5 s
    att = [m.time_boot_ms for m in got["ATTITUDE"] if m.time_boot_ms > 500]
    assert len(att) >= 4 and att[0] <= 550 and set(np.diff(att)) == {500}
    # only the accepted injection reached the run, with the new bias
    assert len(log.got) == 1
    t_inj, f = log.got[0]
    assert 2.0 <= t_inj <= 2.05 and f.channel == "aileron_left" and f.mode == "bias"
    assert f.magnitude == pytest.approx(math.radians(8.0))
    assert res.signals["fault_true_aileron_deg"][int(1.9 * 120)] == 0.0
    assert res.signals["fault_true_aileron_deg"][int(2.5 * 120)] > 0.0
    texts = [m.text for m in got["STATUSTEXT"]]
    assert any("SYS_FAILURE_EN=0" in t for t in texts) and any("servo 1" in t for t in texts)
    assert sink.stats["ignored_other_target"] == 1


def test_signing_rejects_unsigned_wrong_key_and_replayed(client):
    sink = MavlinkSink("udpin:127.0.0.1:0", key=KEY)
    target = sink.local_address
    good = RawClient(key=KEY)
    wrong = RawClient(key=b"\x55" * 32, system_id=254)
    good.target = wrong.target = client.target = target
    n = 100

    def unsigned(t):
        for _ in range(n):
            client.send(client.command_long(420, 102, 4, 1))

    def wrong_key(t):
        for _ in range(n):
            wrong.send(wrong.command_long(420, 102, 4, 2))

    def replayed(t):
        first = good.send(good.command_long(420, 102, 4, 3))          # signed: acted on
        for _ in range(n):
            good.send_bytes(first)

    def signed(t):
        for _ in range(n):
            good.send(good.command_long(420, 102, 0, 3))              # signed, distinct: acted on

    try:
        log = InjectionLog(sink)
        SyntheticFlight(2.0).run([ScriptSink({0.2: unsigned, 0.4: wrong_key, 0.6: replayed, 1.0: signed}), log, PumpSink(good, wrong, client)])
        got_good = by_type(good.receive(0.2))
        got_wrong = by_type(wrong.receive(0.05))
        got_unsigned = by_type(client.receive(0.05))
    finally:
        good.close()
        wrong.close()
    st = sink.stats
    assert st["rejected_unsigned"] == n and st["rejected_bad_signature"] == n and st["rejected_replayed"] == n
    assert [f.channel for _, f in log.got] == ["stabilator_left"] + ["stabilator_left"] * n
    assert [f.clear for _, f in log.got].count(True) == n
    acks = got_good["COMMAND_ACK"]
    assert len(acks) == n + 1 and all(a.result == 0 for a in acks)
    assert all(m._signed for ms in got_good.values() for m in ms)  # noqa: SLF001 - pymavlink flag
    assert "COMMAND_ACK" not in got_wrong and "COMMAND_ACK" not in got_unsigned


def test_garbage_on_the_inbound_port_never_crashes(client):
    sink = MavlinkSink("udpin:127.0.0.1:0")
    client.target = sink.local_address
    rng = random.Random(1234)
    valid = client.frame(client.command_long(420, 102, 4, 1))
    hb = client.frame(client.enc.heartbeat_encode(6, 8, 0, 0, 4, 3))
    meta = SyntheticFlight(1.0).meta
    sink.start(meta)
    row = {n: 0.0 for n in meta.signal_names}
    sent = 0
    for batch in range(20):
        for _ in range(500):
            kind = rng.random()
            if kind < 0.4:
                data = bytes(rng.getrandbits(8) for _ in range(rng.randint(0, 280)))
            elif kind < 0.6:
                data = valid[: rng.randint(0, len(valid) - 1)]
            elif kind < 0.8:
                b = bytearray(rng.choice((valid, hb)))
                for _ in range(rng.randint(1, 4)):
                    b[rng.randrange(len(b))] = rng.getrandbits(8)
                data = bytes(b)
            else:
                data = bytes([0xFD, rng.randint(0, 255), rng.choice((0, 1, 2, 255))]) + bytes(
                    rng.getrandbits(8) for _ in range(rng.randint(0, 300)))
            if data:
                client.send_bytes(data)
                sent += 1
        t = batch * 0.05
        sink.step(t, row)
        while sink.service():
            pass
        sink.poll_injections(t)
    assert sent >= 9_900
    assert sink.stats["bad_data"] > 1000
    client.receive(0.05)
    client.send(client.command_long(420, 102, 4, 1))  # the link still answers
    sink.poll_injections(1.0)
    acks = by_type(client.receive(0.2)).get("COMMAND_ACK", [])
    assert any(a.command == 420 for a in acks)
    sink.close()


def test_tlog_parses_and_holds_what_was_sent_and_received(client, tmp_path):
    from pymavlink import mavutil

    sink = MavlinkSink("udpin:127.0.0.1:0", tlog_path=tmp_path / "t.tlog", key=KEY)
    signed = RawClient(key=KEY)
    signed.target = sink.local_address

    def hello(t):
        signed.send(signed.enc.heartbeat_encode(6, 8, 0, 0, 4, 3))
        signed.send(signed.enc.param_request_list_encode(1, 1))

    try:
        SyntheticFlight(4.0).run([ScriptSink({0.5: hello}), sink])
    finally:
        signed.close()
    expected = dict(sink.stats["sent"])
    for k, v in sink.stats["received"].items():
        expected[k] = expected.get(k, 0) + v
    log = mavutil.mavlink_connection(str(tmp_path / "t.tlog"), dialect="common")
    counts, stamps = {}, []
    while True:
        m = log.recv_match()
        if m is None:
            break
        counts[m.get_type()] = counts.get(m.get_type(), 0) + 1
        stamps.append(m._timestamp)  # noqa: SLF001 - the tlog record time
    assert counts == expected
    assert counts["PARAM_VALUE"] == len(sink.params) == 10 and counts["HEARTBEAT"] == 5 + 1 + 1
    assert all(b >= a for a, b in zip(stamps, stamps[1:]))
    assert stamps[-1] - stamps[0] == pytest.approx(4.0, abs=0.01)  # stamped epoch + sim time


def test_tcpin_link_serves_a_client():
    sink = MavlinkSink("tcpin:127.0.0.1:0")
    host, port = sink.local_address
    s = socket.create_connection((host, port), timeout=2)
    s.settimeout(1.0)
    try:
        meta = SyntheticFlight(1.0).meta
        sink.start(meta)
        row = {n: 1.0 for n in meta.signal_names}
        sink.service()  # accept
        sink.step(0.0, row)
        data = s.recv(65535)
        dec = mavlink2.MAVLink(None)
        msgs = dec.parse_buffer(data) or []
        assert "HEARTBEAT" in {m.get_type() for m in msgs}
    finally:
        s.close()
        sink.close()


@pytest.mark.parametrize("url,match", [
    ("udpout:8.8.8.8:14550", "not a loopback"),
    ("udpin:0.0.0.0:14550", "not a loopback"),
    ("serial:/dev/ttyS0:57600", "scheme"),
    ("udpout:127.0.0.1:0", "port"),
    ("udpout:127.0.0.1:x", "not a number"),
    ("udpin:127.0.0.1", "expected"),
    ("udpin:no-such-host.invalid:14550", "resolve"),
])
def test_bad_urls_are_one_line_errors(url, match):
    with pytest.raises(TelemetryError, match=match) as ei:
        MavlinkSink(url)
    assert "\n" not in str(ei.value)


def test_port_in_use_is_a_clear_error():
    a = MavlinkSink("udpin:127.0.0.1:0")
    try:
        with pytest.raises(TelemetryError, match="cannot open"):
            MavlinkSink(f"udpin:127.0.0.1:{a.local_address[1]}")
    finally:
        a.close()


def test_a_dropped_sink_frees_its_port():
    import gc

    a = MavlinkSink("udpin:127.0.0.1:0")
    port = a.local_address[1]
    del a  # never started nor finished (a runner that failed early)
    gc.collect()
    b = MavlinkSink(f"udpin:127.0.0.1:{port}")
    b.close()
    b.close()  # idempotent


def test_a_plant_without_aircraft_signals_gets_only_what_applies(client):
    from aftc_flight.runtime import RunMeta, RunResult

    names = ("x1_pu", "fault_true_x1_pu", "fault_est_x1_pu", "alarm_x1", "failed_x1")
    meta = RunMeta("grid", "lfc", "resilient", 0.01, 2.0, names, fdi_channels=("x1",))
    sink = MavlinkSink(f"udpout:127.0.0.1:{client.port}")
    sink.start(meta)
    for k in range(201):
        sink.step(k * 0.01, {"x1_pu": 0.1, "fault_true_x1_pu": 0.2, "fault_est_x1_pu": 0.19,
                             "alarm_x1": float(k > 100), "failed_x1": 0.0})
    sink.finish(RunResult("grid", "lfc", "resilient", "ok", None, "", 2.0, 0.1, np.zeros(0), {}, [], {}))
    got = by_type(client.receive(0.2))
    assert set(got) == {"HEARTBEAT", "SYS_STATUS", "NAMED_VALUE_FLOAT", "STATUSTEXT"}
    assert all(m.type == mavlink2.MAV_TYPE_GENERIC for m in got["HEARTBEAT"])
    assert [m.system_status for m in got["HEARTBEAT"]] == [4, 4, 5, 3]
    assert {m.name for m in got["NAMED_VALUE_FLOAT"]} == {"fe_x1", "fi_x1"}
    assert got["NAMED_VALUE_FLOAT"][0].value == pytest.approx(0.19)


@pytest.mark.parametrize("sensor_faults,result,channels", [(False, 3, []), (True, 0, ["q"])])
def test_sensor_units_follow_what_the_runner_supports(client, sensor_faults, result, channels):
    sink = MavlinkSink("udpin:127.0.0.1:0", sensor_faults=sensor_faults)
    client.target = sink.local_address
    res, log, got = _session(client, sink, {
        0.5: lambda t: client.send(client.command_long(420, 0, 4, 2)),  # gyro WRONG, instance 2 = q
    }, duration_s=1.0)
    assert [(a.command, a.result) for a in got["COMMAND_ACK"]] == [(420, result)]
    assert [f.channel for _, f in log.got] == channels


def test_a_retransmitted_command_is_acknowledged_but_applied_once(client):
    sink = MavlinkSink("udpin:127.0.0.1:0")
    client.target = sink.local_address

    def send(t):
        client.send(client.command_long(420, 102, 4, 5))
        client.send(client.command_long(420, 102, 4, 5, confirmation=1))  # GCS retry: same command

    res, log, got = _session(client, sink, {0.5: send}, duration_s=1.0)
    assert [(a.command, a.result) for a in got["COMMAND_ACK"]] == [(420, 0), (420, 0)]
    assert [(f.channel, f.mode) for _, f in log.got] == [("rudder_left", "bias")]
