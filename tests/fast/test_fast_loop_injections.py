"""Run-time injections (sinks with ``poll_injections``) in the compiled YF-22 loop.

A scripted poller sink injects actuator faults, sensor faults, links and clears at given times; the
compiled loop (``aftc_flight.fast.loop.run``, polling every step by default) must give the reference
runner's result with the same poller: signals to 1e-9, the same Events, the same rows and event
sequence at the sink. The real MavlinkSink is driven end to end by a raw pymavlink client.
"""

from __future__ import annotations

import inspect
import math
import os
from pathlib import Path

import numpy as np
import pytest

os.environ.setdefault("MAVLINK20", "1")

from aftc_flight.fast import loop  # noqa: E402
from aftc_flight.flight import runner  # noqa: E402
from aftc_flight.runtime import InjectedFault  # noqa: E402
from aftc_flight.scenario.model import validate_scenario  # noqa: E402
from aftc_flight.scenario import load_scenario  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]
pytestmark = pytest.mark.jsbsim
_REF_KW = {"engine": "python"} if "engine" in inspect.signature(runner.run).parameters else {}
D2R = math.pi / 180.0


class _Poller:
    """A per-step sink (``step_row``) that returns the scripted faults at the first poll at or after
    their time and records everything it saw (rows, events, polls)."""

    def __init__(self, plan):
        self.plan = sorted(plan, key=lambda x: x[0])
        self.rows, self.events, self.polls, self.result = [], [], [], None

    def start(self, meta):
        self.meta = meta

    def step_row(self, t_s, row):
        self.rows.append((t_s, list(row)))

    def step(self, t_s, values):  # pragma: no cover - step_row is used
        raise AssertionError("step_row expected")

    def event(self, ev):
        self.events.append((ev.t_s, ev.kind, ev.text, ev.channel, ev.severity))

    def finish(self, res):
        self.result = res

    def poll_injections(self, t_s):
        self.polls.append(t_s)
        out = []
        while self.plan and self.plan[0][0] <= t_s + 1e-9:
            out.append(self.plan.pop(0)[1])
        return out


def _scenario(duration_s, scripted_sensor=True):
    sc = load_scenario(ROOT / "scenarios/realistic/aileron_bias_step.yaml")  # noise, gusts, model error
    data = sc.model_dump(by_alias=True)
    faults = []
    if scripted_sensor:  # a scenario sensor fault before the injections: its kernel state is carried over
        faults.append({"channel": "r", "mode": "noise",
                       "shape": {"type": "step", "start_s": 0.4, "amplitude_dps": 0.5}})
    return validate_scenario(dict(data, duration_s=duration_s, faults=faults))


def _events(r):
    return [(e.t_s, e.kind, e.text, e.channel, e.severity) for e in r.events]


def _fly(sc, controller, plan, **kw):
    p_ref, p_fast = _Poller(plan), _Poller(plan)
    ref = runner.run(sc, controller, sinks=[p_ref], **_REF_KW)
    fast = loop.run(sc, controller, sinks=[p_fast], **kw)
    return ref, fast, p_ref, p_fast


def _assert_same(ref, fast, p_ref, p_fast, tol=1e-9):
    assert ref.engine == "python" and fast.engine == "compiled"
    assert (fast.status, fast.status_time_s, fast.message) == (ref.status, ref.status_time_s, ref.message)
    assert np.array_equal(fast.time_s, ref.time_s)
    worst = max(float(np.max(np.abs(fast.signals[k] - ref.signals[k]), initial=0.0)) for k in ref.signals)
    assert worst <= tol, worst
    assert _events(fast) == _events(ref)
    assert p_fast.events == p_ref.events  # the sink's event sequence
    assert p_fast.polls == p_ref.polls
    assert [t for t, _ in p_fast.rows] == [t for t, _ in p_ref.rows]
    assert np.max(np.abs(np.array([r for _, r in p_fast.rows]) - np.array([r for _, r in p_ref.rows]))) <= tol
    return worst


MIXED = [
    (1.5, InjectedFault("aileron_left", "bias", 15.0 * D2R, source="test")),    # (a) servo bias
    (1.0, InjectedFault("q", "bias", 2.0 * D2R, source="test")),                # (b) gyro faults
    (1.2, InjectedFault("p", "noise", 2.0 * D2R, source="test")),
    (1.3, InjectedFault("vt", "stuck", 41.0, source="test")),
    (1.6, InjectedFault("rudder_right", "stuck", 3.0 * D2R, source="test")),
    (2.2, InjectedFault("q", "clear", 0.0, clear=True, source="test")),         # (c) clears
    (2.5, InjectedFault(None, "clear", 0.0, clear=True, source="test")),
    (2.7, InjectedFault("elevator", "loss_of_effectiveness", 0.4, source="test")),
]


@pytest.mark.parametrize("controller", ["active-ftc", "ndi"])
def test_injections_equal_the_reference(controller):
    sc = _scenario(3.2)
    ref, fast, p_ref, p_fast = _fly(sc, controller, MIXED)
    worst = _assert_same(ref, fast, p_ref, p_fast)
    assert ref.status == "ok", ref.message
    t = ref.time_s
    # the faults were flown (the test would pass vacuously otherwise)
    q_err = ref.signals["sensor_fault_q_dps"]
    assert np.all(q_err[t < 1.0 + 1e-9] == 0.0) and np.allclose(q_err[(t > 1.05) & (t < 2.2)], 2.0)
    assert np.max(np.abs(ref.signals["fault_true_aileron_deg"][(t > 1.6) & (t < 2.5)])) > 3.0
    kinds = [(e.kind, e.channel) for e in ref.events]
    assert ("fault_onset", "aileron_left") in kinds and ("fault_end", "aileron_left") in kinds
    assert ("fault_onset", "q") in kinds and ("fault_end", "q") in kinds
    assert ("fault_onset", "elevator") in kinds
    if controller == "active-ftc":
        assert any(e.kind == "detection" and e.channel == "aileron" and 1.5 < e.t_s < 2.5 for e in ref.events)
    print(f"{controller}: worst signal difference {worst:.2e}")


def test_runtime_links_equal_the_reference():
    plan = [(0.8, InjectedFault("rudder", "delay", 0.1, source="test")),
            (1.0, InjectedFault("q", "dropout", 0.7, source="test")),
            (1.1, InjectedFault("aileron_right", "dropout", 0.5, source="test")),
            (1.9, InjectedFault("rudder", "clear", 0.0, clear=True, source="test")),
            (2.2, InjectedFault(None, "clear", 0.0, clear=True, source="test"))]
    sc = _scenario(2.6, scripted_sensor=False)
    ref, fast, p_ref, p_fast = _fly(sc, "active-ftc", plan)
    _assert_same(ref, fast, p_ref, p_fast)
    kinds = [(e.kind, e.channel) for e in ref.events]
    for ch in ("rudder", "q", "aileron_right"):
        assert ("fault_onset", ch) in kinds and ("fault_end", ch) in kinds, (ch, kinds)
    t = ref.time_s
    q, tq = ref.signals["q_dps"], ref.signals["true_q_dps"]
    held = (t > 1.05) & (t < 2.2)
    assert np.mean(np.diff(q[held]) == 0.0) > 0.5  # dropped samples are held


def test_runtime_links_on_top_of_scripted_links_equal_the_reference():
    """Scenario links (rudder command delay, q measurement dropout) already in the kernel's tables when
    run-time links join them, on the same and on new columns; a scripted actuator fault too."""
    sc = load_scenario(ROOT / "scenarios/realistic/aileron_bias_step.yaml")
    data = sc.model_dump(by_alias=True)
    faults = [{"channel": "rudder", "mode": "delay", "shape": {"type": "step", "start_s": 0.5, "amplitude_s": 0.05}},
              {"channel": "q", "mode": "dropout", "shape": {"type": "step", "start_s": 0.6, "amplitude": 0.5,
                                                            "end_s": 2.0}},
              {"channel": "aileron", "mode": "bias", "shape": {"type": "step", "start_s": 0.7,
                                                               "amplitude_deg": 3.0}}]
    sc = validate_scenario(dict(data, duration_s=2.4, faults=faults))
    plan = [(0.9, InjectedFault("rudder_left", "dropout", 0.6, source="test")),   # a linked column
            (1.0, InjectedFault("stabilator_left", "delay", 0.1, source="test")),  # a new column
            (1.1, InjectedFault("q", "delay", 0.05, source="test")),                # a linked sensor
            (1.2, InjectedFault("r", "dropout", 0.8, source="test")),               # a new sensor
            (1.3, InjectedFault("r", "bias", 1.0 * D2R, source="test")),
            (1.8, InjectedFault(None, "clear", 0.0, clear=True, source="test"))]
    ref, fast, p_ref, p_fast = _fly(sc, "active-ftc", plan)
    _assert_same(ref, fast, p_ref, p_fast)
    assert ref.status == "ok", ref.message
    labels = [e.text for e in ref.events if e.kind == "fault_onset"]
    # the reference gives no onset Event for a scripted measurement-link window (q dropout)
    assert len(labels) == 7 and sum(x.startswith("runtime") for x in labels) == 5, labels


class _BlockPoller(_Poller):
    def step_block(self, t_s, rows):
        self.rows.extend((float(t), list(r)) for t, r in zip(t_s, rows))


def test_block_sink_poller_equals_the_reference():
    """A poller that takes blocks (``step_block``): polled every step all the same, so the flight and the
    Events equal the reference's; the sink gets every row and the same Events, one block late at most."""
    sc = _scenario(3.2)
    p_ref, p_fast = _Poller(MIXED), _BlockPoller(MIXED)
    ref = runner.run(sc, "active-ftc", sinks=[p_ref], **_REF_KW)
    fast = loop.run(sc, "active-ftc", sinks=[p_fast])
    _assert_same(ref, fast, p_ref, p_fast)


def test_crash_after_an_injection_equals_the_reference():
    """An elevator hardover at 40 m: the aircraft reaches the ground; same status, step and Events, and
    no poll at the step the run stops at (the reference stops before polling)."""
    sc = _scenario(4.0, scripted_sensor=False)
    d = sc.model_dump(by_alias=True)
    sc = validate_scenario(dict(d, initial=dict(d["initial"], altitude_m=40.0)))
    plan = [(0.5, InjectedFault("elevator", "hardover", 25.0 * D2R, source="test"))]
    ref, fast, p_ref, p_fast = _fly(sc, "ndi", plan)
    _assert_same(ref, fast, p_ref, p_fast)
    assert ref.status == "crashed" and len(p_fast.polls) == ref.time_s.size


def test_sensor_clear_and_reinject_on_one_step_equals_the_reference():
    """A clear and a new fault on the same channel at one step, cleared again later, and a cadence > 1."""
    sc = _scenario(2.4)
    plan = [(0.5, InjectedFault("q", "bias", 1.0 * D2R, source="test")),
            (1.0, InjectedFault("q", "clear", 0.0, clear=True, source="test")),
            (1.0, InjectedFault("q", "scale", 0.5, source="test")),
            (1.5, InjectedFault("q", "clear", 0.0, clear=True, source="test")),
            (1.5, InjectedFault("q", "spike", 3.0 * D2R, source="test")),
            (2.0, InjectedFault(None, "clear", 0.0, clear=True, source="test"))]
    ref, fast, p_ref, p_fast = _fly(sc, "active-ftc", plan)
    _assert_same(ref, fast, p_ref, p_fast)
    e = ref.signals["sensor_fault_q_dps"]
    t = ref.time_s
    assert np.allclose(e[(t > 0.51) & (t < 1.0)], 1.0) and np.all(e[(t > 1.01) & (t < 1.5)] != 1.0)
    p2 = _Poller(plan)
    r2 = loop.run(sc, "active-ftc", sinks=[p2], poll_every_steps=5)
    assert r2.status == "ok" and len(p2.polls) == len(range(0, t.size, 5))
    assert [x.t_s for x in r2.events if x.channel == "q"] == [0.5, 1.0, 1.0, 1.5, 1.5, 2.0]


def test_python_controller_path_with_injections():
    """A controller without a kernel (INDI, flown in Python between the compiled halves)."""
    sc = _scenario(2.2)
    plan = MIXED[:3]
    p_ref, p_fast = _Poller(plan), _Poller(plan)
    ref = runner.run(sc, "indi", sinks=[p_ref], **_REF_KW)
    fast = loop.run(sc, "indi", sinks=[p_fast], python_controller=True)
    _assert_same(ref, fast, p_ref, p_fast)


def test_poll_cadence_applies_at_the_next_polled_step():
    sc = _scenario(2.0, scripted_sensor=False)
    dt = float(sc.dt_s)
    plan = [(1.51, InjectedFault("aileron_left", "bias", 10.0 * D2R, source="test"))]
    p = _Poller(plan)
    r = loop.run(sc, "active-ftc", sinks=[p], poll_every_steps=12)
    assert r.status == "ok" and r.engine == "compiled"
    assert len(p.polls) == len(range(0, round(2.0 / dt) + 1, 12))
    onset = [e for e in r.events if e.kind == "fault_onset" and e.channel == "aileron_left"]
    k_expected = next(k for k in range(0, 10**6, 12) if k * dt >= 1.51 - 1e-9)  # first polled step after 1.51 s
    assert k_expected == 192 and len(onset) == 1 and onset[0].t_s == pytest.approx(k_expected * dt)
    p1 = _Poller(plan)
    r1 = loop.run(sc, "active-ftc", sinks=[p1])  # every step: the step at or after 1.51 s (182)
    (on1,) = [e for e in r1.events if e.kind == "fault_onset" and e.channel == "aileron_left"]
    assert on1.t_s == pytest.approx(182 * dt) and len(p1.polls) == round(2.0 / dt) + 1
    for bad in (0, -1, 1.5, True):
        with pytest.raises(ValueError, match="poll_every_steps"):
            loop.run(sc, "active-ftc", sinks=[_Poller([])], poll_every_steps=bad)


def test_covers_accepts_pollers_and_auto_dispatches():
    sc = _scenario(1.0, scripted_sensor=False)
    p = _Poller([(0.5, InjectedFault("aileron_left", "bias", 5.0 * D2R, source="test"))])
    assert loop.covers(sc, "active-ftc", [p]) is None
    r = runner.run(sc, "active-ftc", sinks=[p])  # engine="auto"
    assert r.engine == "compiled" and r.status == "ok"
    assert any(e.kind == "fault_onset" and e.channel == "aileron_left" for e in r.events)


def test_bad_runtime_fault_is_a_status_event_not_a_crash():
    """inject()'s refusals (unknown channel, non-finite magnitude) come back as status Events, as in
    the reference."""
    sc = _scenario(1.0, scripted_sensor=False)
    plan = [(0.3, InjectedFault("q", "bias", math.nan, source="test")),
            (0.4, InjectedFault("aileron", "wobble", 1.0, source="test"))]
    ref, fast, p_ref, p_fast = _fly(sc, "ndi", plan)
    _assert_same(ref, fast, p_ref, p_fast)
    assert sum(e.kind == "status" for e in fast.events) == 2


def test_mavlink_inject_failure_end_to_end_compiled(tmp_path):
    """The real MavlinkSink with the compiled loop: MAV_CMD_INJECT_FAILURE (servo 1 WRONG) accepted,
    the fault flown, the aileron detection Event, ``engine == "compiled"``."""
    pytest.importorskip("pymavlink")
    from aftc_flight.telemetry.mavlink_link import MavlinkSink
    from tests.telemetry.helpers import RawClient

    sc = _scenario(4.0, scripted_sensor=False)
    gcs = RawClient()
    sink = MavlinkSink(f"udpout:127.0.0.1:{gcs.port}", tlog_path=tmp_path / "t.tlog")
    inject_at = 1.5
    state = {"sent": False}

    class Script:
        """Sends the command from the ground station once the vehicle's clock reaches 1.5 s (placed
        before the link, so the link reads it at its next inbound service)."""

        def start(self, meta):
            pass

        def step_row(self, t_s, row):
            gcs.pump()
            if not state["sent"] and t_s >= inject_at - 1e-9 and gcs.target is not None:
                gcs.send(gcs.command_long(420, 102, 4, 1))  # SYSTEM_SERVO, WRONG, servo 1
                state["sent"] = True

        def step(self, t_s, values):  # pragma: no cover
            self.step_row(t_s, None)

        def event(self, ev):
            pass

        def finish(self, res):
            pass

    try:
        res = runner.run(sc, "active-ftc", sinks=[Script(), sink])
        msgs = gcs.receive(0.2)
    finally:
        gcs.close()
    assert res.engine == "compiled" and res.status == "ok", res.message
    assert state["sent"]
    acks = [(m.command, m.result) for m in msgs if m.get_type() == "COMMAND_ACK"]
    assert acks == [(420, 0)]  # MAV_RESULT_ACCEPTED
    assert sink.stats["injections_accepted"] == 1
    onset = [e for e in res.events if e.kind == "fault_onset" and e.channel == "aileron_left"]
    assert len(onset) == 1 and inject_at <= onset[0].t_s <= inject_at + 0.2
    t, ft = res.time_s, res.signals["fault_true_aileron_deg"]
    assert np.max(np.abs(ft[t < onset[0].t_s])) < 0.5 and np.median(np.abs(ft[t > onset[0].t_s + 0.5])) > 1.0
    det = [e for e in res.events if e.kind == "detection" and e.channel == "aileron"]
    assert det and onset[0].t_s < det[0].t_s < onset[0].t_s + 0.6
    texts = [m.text for m in msgs if m.get_type() == "STATUSTEXT"]
    assert any("aileron" in x for x in texts), texts


@pytest.mark.jsbsim
def test_sensor_fault_record_returns_to_zero_after_the_last_runtime_clear():
    """After a run-time clear of the only sensor fault, ``sensor_fault_*`` is 0 again (both engines)."""
    import math

    from aftc_flight.flight import runner
    from aftc_flight.runtime import InjectedFault
    from aftc_flight.scenario import load_scenario

    sc = load_scenario(str(Path(__file__).resolve().parents[2] / "scenarios/realistic/aileron_bias_step.yaml"))
    sc = sc.model_copy(update={"duration_s": 3.0})

    class Poller:
        def __init__(self):
            self.done = set()

        def start(self, meta):
            pass

        def step(self, t_s, values):
            pass

        def step_row(self, t_s, row):
            pass

        def event(self, ev):
            pass

        def finish(self, res):
            pass

        def poll_injections(self, t_s):
            if t_s >= 1.0 and "on" not in self.done:
                self.done.add("on")
                return [InjectedFault("q", "bias", math.radians(2.0))]
            if t_s >= 2.0 and "off" not in self.done:
                self.done.add("off")
                return [InjectedFault("q", "clear", 0.0, clear=True)]
            return []

    out = {}
    for engine in ("python", "compiled"):
        res = runner.run(sc, "ndi", sinks=[Poller()], engine=engine)
        assert res.engine == engine and res.status == "ok"
        q, t = res.signals["sensor_fault_q_dps"], res.time_s
        assert np.allclose(q[(t > 1.1) & (t < 1.9)], 2.0) and np.all(q[t > 2.1] == 0.0)
        out[engine] = res
    for name, ref in out["python"].signals.items():
        assert np.array_equal(ref, out["compiled"].signals[name], equal_nan=True), name
