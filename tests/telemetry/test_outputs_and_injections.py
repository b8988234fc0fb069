"""What the sinks report after a run (issue 15, items 4 and 5): the files they wrote, and the faults a
ground station injected, in scenario terms, with the time the runner took them and cleared them."""

from __future__ import annotations

import math
import os
from pathlib import Path

import pytest

from aftc_flight.runtime import Event, InjectedFault
from aftc_flight.telemetry import SyntheticFlight, build_sinks
from aftc_flight.telemetry.factory import injected_faults, written_files
from aftc_flight.telemetry.mavlink_inject import InjectionRecord, injection_record, magnitude_unit
from aftc_flight.telemetry.mavlink_link import MavlinkSink

from .helpers import InjectionLog, PumpSink, RawClient, ScriptSink, mavlink2

os.environ.setdefault("MAVLINK20", "1")
ROOT = Path(__file__).resolve().parents[2]
SERVO, GYRO = mavlink2.FAILURE_UNIT_SYSTEM_SERVO, mavlink2.FAILURE_UNIT_SENSOR_GYRO
WRONG, OK, DELAYED = mavlink2.FAILURE_TYPE_WRONG, mavlink2.FAILURE_TYPE_OK, mavlink2.FAILURE_TYPE_DELAYED


# ------------------------------------------------------------------ item 4: written files
def test_sinks_list_the_files_they_wrote(tmp_path):
    sinks = build_sinks("save", "udpin:127.0.0.1:0", None, 1000.0, tmp_path, "ndi")
    SyntheticFlight(1.0).run(sinks)
    assert written_files(sinks) == [tmp_path / "telemetry.rrd", tmp_path / "telemetry.tlog"]
    assert all(p.stat().st_size > 0 for p in written_files(sinks))
    assert sinks[0].written_files() == (tmp_path / "telemetry.rrd",)
    assert sinks[1].written_files() == (tmp_path / "telemetry.tlog",)
    assert written_files([sinks[2]]) == []  # the Pacer writes nothing
    link = MavlinkSink("udpin:127.0.0.1:0")  # no tlog asked for
    try:
        assert link.written_files() == ()
    finally:
        link.close()


def test_a_viewer_sink_wrote_no_file(tmp_path):
    import socket

    import rerun as rr

    probe = socket.socket()
    probe.bind(("127.0.0.1", 0))
    port = probe.getsockname()[1]
    probe.close()
    server = rr.RecordingStream("probe")
    url = server.serve_grpc(grpc_port=port)
    try:
        (s,) = build_sinks(f"connect {url}", None, None, 1000.0, tmp_path, "ndi")[:1]
        s.close()
        assert s.written_files() == () and written_files([s]) == []
    finally:
        server.disconnect()


# ------------------------------------------------------------------ item 5: injected faults
@pytest.mark.parametrize("channel,mode,unit", [
    ("aileron_left", "bias", "rad"), ("aileron_left", "hardover", "rad"), ("aileron_left", "stuck", "rad"),
    ("rudder_right", "float", ""), ("elevator", "loss_of_effectiveness", ""), ("q", "bias", "radps"),
    ("psi", "stuck", "rad"), ("vt", "noise", "mps"), ("p", "scale", ""), ("rudder_left", "delay", "s"),
    ("vt", "dropout", ""),
])
def test_magnitude_units_are_the_scenario_schemas(channel, mode, unit):
    from aftc_flight.scenario.model import _magnitude_unit

    assert magnitude_unit(channel, mode) == unit == _magnitude_unit("yf22", channel, mode)


def test_fault_entry_reads_as_a_scenario_fault():
    rec = injection_record(InjectedFault("aileron_left", "bias", math.radians(5.0), source="mavlink"), 1.25,
                           servo_channels=("aileron_left",), failure_unit=SERVO, failure_type=WRONG, instance=1,
                           text="inject wrong: servo 1 (aileron_left)")
    rec.end_s = 2.5
    e = rec.fault_entry()
    assert e["source"] == "mavlink" and e["channel"] == "aileron_left" and e["mode"] == "bias"
    assert e["kind"] == "actuator" and e["unit"] == "rad" and e["magnitude"] == pytest.approx(math.radians(5))
    assert e["shape"] == {"type": "step", "start_s": 1.25, "amplitude_rad": pytest.approx(math.radians(5)),
                          "end_s": 2.5}
    assert (e["start_s"], e["end_s"]) == (1.25, 2.5) and e["label"] == "bias 5 deg on aileron_left"
    assert e["mavlink"] == {"command": "MAV_CMD_INJECT_FAILURE", "failure_unit": "FAILURE_UNIT_SYSTEM_SERVO",
                            "failure_type": "FAILURE_TYPE_WRONG", "instance": 1}
    # the shape validates as a scenario fault of the YF-22 (same keys, same SI amplitude)
    from aftc_flight.scenario.model import Fault

    class YF22Fault(Fault):
        plant_name = "yf22"

    f = YF22Fault.model_validate({k: e[k] for k in ("channel", "mode", "kind", "shape")})
    assert f.shape.amplitude == pytest.approx(math.radians(5)) and f.shape.end_s == 2.5
    link = injection_record(InjectedFault("rudder_left", "delay", 0.1), 3.0, servo_channels=("rudder_left",))
    assert link.fault_entry()["kind"] == "link" and link.fault_entry()["shape"]["amplitude"] == 0.1
    assert isinstance(link, InjectionRecord) and link.fault_entry()["end_s"] is None


def _inject_session(actions, duration_s=3.0, **sink_kw):
    client = RawClient()
    sink = MavlinkSink("udpin:127.0.0.1:0", **sink_kw)
    client.target = sink.local_address
    log = InjectionLog(sink)
    try:
        SyntheticFlight(duration_s).run([ScriptSink({t: (lambda _t, a=a: [client.send(client.command_long(
            mavlink2.MAV_CMD_INJECT_FAILURE, *p)) for p in a]) for t, a in actions.items()}), log,
            PumpSink(client)])
    finally:
        client.close()
    return sink, log


def test_the_link_records_injections_with_their_start_and_clear_times():
    sink, log = _inject_session({0.5: [(SERVO, WRONG, 1)], 1.0: [(SERVO, DELAYED, 5)],
                                 1.5: [(GYRO, WRONG, 2)], 2.0: [(SERVO, OK, 1)]}, sensor_faults=True)
    taken = [(t, f) for t, f in log.got]
    assert [f.clear for _, f in taken] == [False, False, False, True]
    entries = injected_faults([sink])
    assert [(e["channel"], e["mode"], e["kind"], e["unit"]) for e in entries] == [
        ("aileron_left", "bias", "actuator", "rad"), ("rudder_left", "delay", "link", "s"),
        ("q", "bias", "sensor", "radps")]
    assert [e["start_s"] for e in entries] == [t for t, f in taken[:3]]  # when the runner took them
    assert entries[0]["end_s"] == taken[3][0] and entries[1]["end_s"] is None and entries[2]["end_s"] is None
    assert entries[0]["magnitude"] == pytest.approx(math.radians(5.0))  # FI_SRV_BIAS_DEG default
    assert entries[1]["magnitude"] == pytest.approx(0.1) and entries[2]["magnitude"] == pytest.approx(math.radians(2))
    assert all(e["source"] == "mavlink" for e in entries)
    assert entries[2]["mavlink"]["failure_unit"] == "FAILURE_UNIT_SENSOR_GYRO" and entries[2]["mavlink"]["instance"] == 2
    assert entries[0]["text"] == "inject wrong: servo 1 (aileron_left)"


def test_a_fault_the_runner_refused_is_left_out():
    sink, log = _inject_session({0.5: [(SERVO, WRONG, 2)]}, duration_s=1.0)
    (t, _), = log.got
    assert len(sink.injected_faults()) == 1
    sink.event(Event(t + 0.5, "status", "unrelated, later", "aileron_right", "warning"))
    assert len(sink.injected_faults()) == 1
    sink.event(Event(t, "status", "run-time bias on aileron_right not supported", "aileron_right", "warning"))
    assert sink.injected_faults() == [] and sink.injections[0].refused


@pytest.mark.jsbsim
def test_real_runner_flies_them_at_the_recorded_times():
    """The YF-22 runner's fault_onset / fault_end events fall at the recorded start / clear times."""
    pytest.importorskip("jsbsim")
    from aftc_flight.flight import runner
    from aftc_flight.scenario import load_scenario

    sc = load_scenario(ROOT / "scenarios/paper/aileron_triangle.yaml").model_copy(update={"duration_s": 2.0})
    client = RawClient()
    sink = MavlinkSink("udpin:127.0.0.1:0")
    client.target = sink.local_address

    def send(*p):
        return lambda _t: client.send(client.command_long(mavlink2.MAV_CMD_INJECT_FAILURE, *p))

    script = ScriptSink({0.4: send(SERVO, WRONG, 1), 0.8: send(GYRO, WRONG, 3), 1.2: send(SERVO, OK, 1)})
    try:
        res = runner.run(sc, "active-ftc", sinks=[script, sink, PumpSink(client)])
    finally:
        client.close()
    entries = sink.injected_faults()
    assert [(e["channel"], e["mode"], e["kind"]) for e in entries] == [("aileron_left", "bias", "actuator"),
                                                                        ("r", "bias", "sensor")]
    onsets = {e.channel: e.t_s for e in res.events if e.kind == "fault_onset"}
    ends = {e.channel: e.t_s for e in res.events if e.kind == "fault_end"}
    assert entries[0]["start_s"] == pytest.approx(onsets["aileron_left"], abs=1e-9)
    assert entries[1]["start_s"] == pytest.approx(onsets["r"], abs=1e-9)
    assert entries[0]["end_s"] == pytest.approx(ends["aileron_left"], abs=1e-9)
    assert entries[1]["end_s"] is None
