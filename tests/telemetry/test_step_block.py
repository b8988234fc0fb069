"""Sink.step_block (k steps at once, the compiled loop's delivery) publishes what per-step delivery does."""

import math
import socket

import numpy as np
import pytest

from aftc_flight.telemetry import Pacer, SyntheticFlight, TelemetryError
from aftc_flight.telemetry.blocks import check_block, schedule_picks
from aftc_flight.telemetry.mavlink_link import MavlinkSink
from aftc_flight.telemetry.rerun_sink import RerunSink

from .helpers import RawClient, mavlink2

pytest.importorskip("rerun.chunk")
from .test_rerun_sink import read_rrd  # noqa: E402


class _Capture:
    """Records a stream: step times, rows (signal order), events and the result."""

    def start(self, meta):
        self.meta, self.t, self.rows, self.events = meta, [], [], []

    def step(self, t_s, values):
        self.t.append(t_s)
        self.rows.append([values[n] for n in self.meta.signal_names])

    def event(self, event):
        self.events.append(event)

    def finish(self, result):
        self.result = result
        self.t = np.array(self.t)
        self.rows = np.array(self.rows)


@pytest.fixture(scope="module")
def flight():
    cap = _Capture()
    SyntheticFlight(6.0, fault_start_s=1.0).run([cap])  # aileron detection and clear at 1-5 s
    assert len(cap.events) >= 2
    return cap


def per_step(cap, sink, *, events=True):
    """Rows one by one (a reused row, as the runner does), each event right before its step."""
    sink.start(cap.meta)
    row = [0.0] * cap.rows.shape[1]
    j = 0
    for t, r in zip(cap.t.tolist(), cap.rows):
        while events and j < len(cap.events) and cap.events[j].t_s <= t:
            sink.event(cap.events[j])
            j += 1
        row[:] = r.tolist()
        sink.step_row(t, row)
    sink.finish(cap.result)


def blocks(cap, sink, sizes, *, events=True):
    """The same stream as blocks of ``sizes`` steps (cycled); a block's events right after it."""
    sink.start(cap.meta)
    buf_t = np.empty_like(cap.t)
    buf = np.empty_like(cap.rows)  # the runner's buffer: overwritten after each call
    i = j = b = 0
    n = len(cap.t)
    while i < n:
        k = min(sizes[b % len(sizes)], n - i)
        b += 1
        buf_t[:k], buf[:k] = cap.t[i:i + k], cap.rows[i:i + k]
        sink.step_block(buf_t[:k], buf[:k])
        buf_t[:k], buf[:k] = np.nan, np.nan  # a sink that kept a view would now see garbage
        while events and j < len(cap.events) and cap.events[j].t_s <= cap.t[i + k - 1]:
            sink.event(cap.events[j])
            j += 1
        i += k
    sink.finish(cap.result)


SIZES = {"0.1 s": [12], "irregular": [1, 7, 12, 3, 40, 2, 12, 61], "one block": [10**6]}


@pytest.mark.parametrize("sizes", list(SIZES), ids=list(SIZES))
def test_rerun_blocks_write_the_same_recording(flight, tmp_path, sizes):
    out = []
    for kind in ("step", "block"):
        path = tmp_path / f"{kind}.rrd"
        sink = RerunSink("save", path=path, flush_every_s=0.5, recording_id="r")
        if kind == "step":
            per_step(flight, sink)
        else:
            blocks(flight, sink, SIZES[sizes])
        out.append((read_rrd(path), sink.flushes, sink.rows_logged))
    ((a, sa), fa, na), ((b, sb), fb, nb) = out
    assert sa == sb and set(a) == set(b) and len(a) > 10
    assert na == nb == len(flight.t) and fa == fb
    for entity in a:  # sample counts, times and values, entity by entity (events and trajectory too)
        assert {k: repr(v) for k, v in a[entity].items()} == {k: repr(v) for k, v in b[entity].items()}, entity
    assert len(b["/world/active-ftc/aircraft"]["t"]) == 181
    fdi = np.array(b["/active-ftc/fdi/aileron"]["Scalars:scalars"])
    assert np.array_equal(fdi[:, 1], flight.result.signals["fault_est_aileron_deg"])


def test_rerun_block_larger_than_the_batch_capacity(flight, tmp_path):
    """flush_every_s = 0.25 s: a 6 s block is cut at every flush point (and the batch never overflows)."""
    path = tmp_path / "b.rrd"
    sink = RerunSink("save", path=path, flush_every_s=0.25)
    blocks(flight, sink, [10**6])
    data, _ = read_rrd(path)
    assert sink.flushes == 25 and len(data["/active-ftc/tracking/alpha"]["t"]) == len(flight.t)


def _tlog_messages(path):
    from pymavlink import mavutil

    log = mavutil.mavlink_connection(str(path), dialect="common")
    out = []
    while (m := log.recv_msg()) is not None:
        out.append(m)
    log.close()
    return out


@pytest.fixture
def gcs():
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.bind(("127.0.0.1", 0))
    s.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 1 << 22)
    yield f"udpout:127.0.0.1:{s.getsockname()[1]}"
    s.close()


def _mav_run(url, path, cap, sizes, events, key=None):
    sink = MavlinkSink(url, tlog_path=path, wall_clock=lambda: 1.7e9, key=key)
    if sizes is None:
        per_step(cap, sink, events=events)
    else:
        blocks(cap, sink, sizes, events=events)
    return sink, _tlog_messages(path)


@pytest.mark.parametrize("sizes", list(SIZES), ids=list(SIZES))
def test_mavlink_blocks_send_the_same_frames(flight, tmp_path, gcs, sizes):
    """Without events the tlog is byte-identical: messages, order, values, sim-time stamps."""
    a_sink, a = _mav_run(gcs, tmp_path / "a.tlog", flight, None, False)
    b_sink, b = _mav_run(gcs, tmp_path / "b.tlog", flight, SIZES[sizes], False)
    assert len(a) > 300 and [bytes(m.get_msgbuf()) for m in a] == [bytes(m.get_msgbuf()) for m in b]
    assert [m._timestamp for m in a] == [m._timestamp for m in b]  # tlog stamps (sim time + epoch)
    assert a_sink.stats["sent"] == b_sink.stats["sent"]


def test_signed_link_blocks_send_the_same_signed_frames(flight, tmp_path, gcs):
    """Signing is unchanged by blocks: the same signed frames (signature, link id, timestamps)."""
    key = bytes(range(32))
    _, a = _mav_run(gcs, tmp_path / "a.tlog", flight, None, False, key)
    _, b = _mav_run(gcs, tmp_path / "b.tlog", flight, [12], False, key)
    assert len(a) > 300 and all(len(m.get_msgbuf()) > 13 + 12 for m in b)
    assert all(m.get_msgbuf()[2] & mavlink2.MAVLINK_IFLAG_SIGNED for m in b)
    assert [bytes(m.get_msgbuf()) for m in a] == [bytes(m.get_msgbuf()) for m in b]


def test_a_rate_change_between_blocks_applies_from_the_next_block(flight):
    """SET_MESSAGE_INTERVAL read at a block's end: the next blocks send ATTITUDE at the new rate."""
    sink = MavlinkSink("udpin:127.0.0.1:0")
    client = RawClient()
    try:
        client.target = sink.local_address
        sink.start(flight.meta)
        n = len(flight.t)
        sink.step_block(flight.t[:120], flight.rows[:120])  # 0 .. 0.99 s at 15 Hz
        client.send(client.command_long(mavlink2.MAV_CMD_SET_MESSAGE_INTERVAL, 30, 500000))  # 2 Hz
        import time
        time.sleep(0.05)
        for i in range(120, n, 12):
            sink.step_block(flight.t[i:i + 12], flight.rows[i:i + 12])
        got = [m for m in client.receive(0.3) if m.get_type() == "ATTITUDE"]
        ms = [m.time_boot_ms for m in got]
        # 15 Hz in the first block and in the next one (1.0, 1.067 s) until its end reads the command;
        # the client is the peer from then on and gets 2 Hz from the next block's first step (1.1 s)
        assert sink.stats["sent"]["ATTITUDE"] == 15 + 2 + len(ms)
        assert ms[0] == round(flight.t[132] * 1000) == 1100
        assert np.allclose(np.diff(ms), 500, atol=9) and len(ms) == 10  # 1.1 .. 5.6 s
    finally:
        sink.close()
        client.close()


def _by_type(msgs):
    out = {}
    for m in msgs:
        d = m.to_dict()
        out.setdefault(d.pop("mavpackettype"), []).append(d)
    return out


@pytest.mark.parametrize("sizes", [[12], [10**6]], ids=["0.1 s", "one block"])
def test_mavlink_blocks_with_events(flight, tmp_path, gcs, sizes):
    """With events: each type's messages equal; a block's STATUSTEXT come after its stream messages."""
    _, a = _mav_run(gcs, tmp_path / "a.tlog", flight, None, True)
    _, b = _mav_run(gcs, tmp_path / "b.tlog", flight, sizes, True)
    ta, tb = _by_type(a), _by_type(b)
    assert set(ta) == set(tb) and ta == tb
    assert len(tb["STATUSTEXT"]) >= len(flight.events) + 1
    # in time order: the k-th event's STATUSTEXT follows the stream message of the last step of its block
    k = sizes[0]
    texts = [i for i, m in enumerate(b) if m.get_type() == "STATUSTEXT"]
    for ev, i in zip(flight.events, texts):
        block_end = flight.t[min(len(flight.t) - 1, (int(np.searchsorted(flight.t, ev.t_s - 1e-9)) // k + 1) * k - 1)]
        before = [m.time_boot_ms for m in b[:i] if m.get_type() == "ATTITUDE"]
        after = [m.time_boot_ms for m in b[i:] if m.get_type() == "ATTITUDE"]
        assert before[-1] <= round(block_end * 1000) and (not after or after[0] > round(block_end * 1000))
        assert ev.text.split(",")[0] in m_text(b[i])


def m_text(m):
    return m.text if isinstance(m.text, str) else m.text.decode()


def test_a_block_longer_than_every_period_emits_each_message(flight, tmp_path, gcs):
    """One 6 s block: every stream at its rate, stamps at the steps per-step delivery would use."""
    _, b = _mav_run(gcs, tmp_path / "b.tlog", flight, [10**6], False)
    got = _by_type(b)
    assert len(got["ATTITUDE"]) == 91 and len(got["GLOBAL_POSITION_INT"]) == 31  # 6 s at 15 and 5 Hz, + t=0
    assert len(got["HEARTBEAT"]) == 8  # t = 0..6 s at 1 Hz + STANDBY at finish
    assert len(got["NAMED_VALUE_FLOAT"]) == 31 * 6 and len(got["VFR_HUD"]) == 25
    ms = np.array([m["time_boot_ms"] for m in got["ATTITUDE"]])
    assert set(np.diff(ms).tolist()) <= {66, 67, 75}  # 1/15 s on a 1/120 s grid: 8 steps = 66.7 ms
    assert np.mean(np.diff(ms)) == pytest.approx(1000 / 15, rel=0.01)
    i = 45  # values taken from the row of the step it is stamped with
    k = int(round(ms[i] / 1000 * 120))
    assert got["ATTITUDE"][i]["roll"] == pytest.approx(math.radians(flight.rows[k, flight.meta.signal_names.index("phi_deg")]), abs=1e-6)


def test_inbound_commands_are_serviced_once_per_block(flight):
    """An injection sent between blocks is answered and returned by poll_injections after the next block."""
    sink = MavlinkSink("udpin:127.0.0.1:0")
    client = RawClient()
    try:
        client.target = sink.local_address
        sink.start(flight.meta)
        sink.step_block(flight.t[:12], flight.rows[:12])
        client.send(client.command_long(mavlink2.MAV_CMD_INJECT_FAILURE, 102, 4, 1))
        import time
        time.sleep(0.05)
        assert sink.stats["injections_accepted"] == 0  # nothing read between blocks by step_block itself
        sink.step_block(flight.t[12:24], flight.rows[12:24])
        assert sink.stats["injections_accepted"] == 1
        (f,) = sink.poll_injections(float(flight.t[23]))
        assert f.channel == "aileron_left" and f.mode == "bias"
        acks = [m for m in client.receive(0.3) if m.get_type() == "COMMAND_ACK"]
        assert [(a.command, a.result) for a in acks] == [(420, mavlink2.MAV_RESULT_ACCEPTED)]
        sink.finish(flight.result)
    finally:
        sink.close()
        client.close()


def test_pacer_sleeps_once_per_block_to_its_last_step():
    clock = [0.0]
    slept = []

    def sleep(s):
        slept.append(s)
        clock[0] += s

    p = Pacer(2.0, clock=lambda: clock[0], sleep=sleep)
    p.start(None)
    t = np.arange(36) / 120.0
    for i in range(0, 36, 12):
        p.step_block(t[i:i + 12], None)
    assert len(slept) == 3 and sum(slept) == pytest.approx(t[-1] / 2.0)
    assert slept[0] == pytest.approx(t[11] / 2.0) and slept[1] == pytest.approx(0.05)
    p.step_block(t[:0], None)  # an empty block is a no-op
    assert len(slept) == 3


def test_bad_blocks_are_one_line_errors(flight, tmp_path):
    n = flight.rows.shape[1]
    with pytest.raises(TelemetryError, match=r"rows \(k, %d\)" % n) as ei:
        check_block(np.zeros(3), np.zeros((3, n - 1)), n, -math.inf)
    assert "\n" not in str(ei.value)
    with pytest.raises(TelemetryError, match="non-decreasing"):
        check_block(np.array([0.0, 0.2, 0.1]), np.zeros((3, n)), n, -math.inf)
    with pytest.raises(TelemetryError, match="non-decreasing"):
        check_block(np.array([0.1]), np.zeros((1, n)), n, 0.5)
    sink = RerunSink("save", path=tmp_path / "x.rrd")
    sink.start(flight.meta)
    sink.step_block(flight.t[:12], flight.rows[:12])
    with pytest.raises(TelemetryError, match="non-decreasing"):
        sink.step_block(flight.t[:12], flight.rows[:12])  # the same block again
    sink.close()
    with pytest.raises(TelemetryError, match="after finish"):
        sink.step_block(flight.t[12:24], flight.rows[12:24])
    with pytest.raises(TelemetryError, match="before start"):
        RerunSink("save", path=tmp_path / "y.rrd").step_block(flight.t[:1], flight.rows[:1])
    link = MavlinkSink("udpin:127.0.0.1:0")
    with pytest.raises(TelemetryError, match="before start"):
        link.step_block(flight.t[:1], flight.rows[:1])
    link.close()


def _per_step_rule(t, nxt, period):
    want = []
    for i, ti in enumerate(t.tolist()):
        if ti >= nxt - 1e-9:
            want.append(i)
            nxt = max(nxt + period, ti)
    return want, nxt


@pytest.mark.parametrize("grid", ["random gaps", "120 Hz", "120 Hz from 7 s"])
def test_schedule_picks_is_the_per_step_rule(grid):
    from aftc_flight.telemetry.blocks import _periodic_picks

    rng = np.random.default_rng(3)
    t = {"random gaps": np.cumsum(rng.uniform(0.0, 0.03, 400)), "120 Hz": np.arange(2400) * (1 / 120),
         "120 Hz from 7 s": 7.0 + np.arange(700) * (1 / 120)}[grid]
    for nxt0 in (0.0, 0.05, 7.0 + 1 / 30, 100.0):
        for period in (0.0, 0.005, 0.01, 1 / 30, 0.1, 0.5, 2.0, math.inf):
            want, nxt = _per_step_rule(t, nxt0, period)
            got, nxt_b = schedule_picks(t, nxt0, period, 1e-9)
            assert got == want and nxt_b == nxt, (nxt0, period)
            assert schedule_picks(t.tolist(), nxt0, period, 1e-9) == (want, nxt)  # the loop itself
    if grid != "random gaps":  # the vectorised path takes the regular grids (and agrees, above)
        assert _periodic_picks(t, float(t[0]), 1 / 30, 1e-9) is not None
        assert _periodic_picks(t, float(t[0]), 0.005, 1e-9) is None  # two due times per step: the loop
        assert _periodic_picks(t, float(t[0]) - 1.0, 1 / 30, 1e-9) is None  # re-anchors: the loop


@pytest.mark.parametrize("sizes", [None, [12]], ids=["per step", "0.1 s blocks"])
def test_udp_datagrams_carry_the_tlog_frames_in_order(flight, tmp_path, sizes):
    """A step's (or block's) frames go out concatenated in datagrams of <= 1400 bytes, in tlog order."""
    rx = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    rx.bind(("127.0.0.1", 0))
    rx.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 1 << 22)
    rx.setblocking(False)
    grams = []

    class Drain:  # reads the socket between steps/blocks so its buffer never overflows
        def start(self, meta): pass
        def step_row(self, t, r): self.drain()
        def step_block(self, t, r): self.drain()
        def event(self, e): pass
        def finish(self, r): self.drain()
        def drain(self):
            while True:
                try:
                    grams.append(rx.recv(65535))
                except BlockingIOError:
                    return

    try:
        sink = MavlinkSink(f"udpout:127.0.0.1:{rx.getsockname()[1]}", tlog_path=tmp_path / "a.tlog")
        drain = Drain()
        fan = _Fan(sink, drain)
        if sizes is None:
            per_step(flight, fan, events=False)
        else:
            blocks(flight, fan, sizes, events=False)
        drain.drain()
    finally:
        rx.close()
    tlog = [bytes(m.get_msgbuf()) for m in _tlog_messages(tmp_path / "a.tlog")]
    assert max(len(g) for g in grams) <= 1400 and len(grams) < len(tlog) / 2
    assert b"".join(grams) == b"".join(tlog)


class _Fan:
    def __init__(self, *sinks):
        self.sinks = sinks

    def __getattr__(self, name):
        def call(*a):
            for s in self.sinks:
                getattr(s, name)(*a)
        return call
