"""The compiled YF-22 loop delivers blocks (step_block) to the Rerun sink and the Pacer; the recording
holds every step with the run's values, and equals a per-step replay of the same result."""

from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("jsbsim")
fast_loop = pytest.importorskip("aftc_flight.fast.loop")

from aftc_flight.telemetry import Pacer  # noqa: E402
from aftc_flight.telemetry.rerun_sink import RerunSink  # noqa: E402

from .test_rerun_sink import read_rrd  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]


class _BlockLog:
    """Records what the loop hands a block sink: block lengths and span, events after blocks."""

    def start(self, meta):
        self.meta, self.blocks, self.order = meta, [], []

    def step(self, t_s, values):
        raise AssertionError("a block-delivering loop must not call step()")

    def step_block(self, t_s, rows):
        self.blocks.append((float(t_s[0]), float(t_s[-1]), len(t_s)))
        self.order.append(("block", float(t_s[-1])))

    def event(self, event):
        self.order.append(("event", event.t_s))

    def finish(self, result):
        pass


@pytest.mark.jsbsim
def test_compiled_loop_blocks_make_the_per_step_recording(tmp_path):
    from aftc_flight.scenario import load_scenario
    from aftc_flight.telemetry import replay_result

    sc = load_scenario(ROOT / "scenarios/paper/aileron_triangle.yaml").model_copy(update={"duration_s": 13.0})
    log = _BlockLog()
    sinks = [RerunSink("save", path=tmp_path / "block.rrd", flush_every_s=2.0, recording_id="r"),
             log, Pacer(1e6)]
    if fast_loop.covers(sc, "active-ftc", sinks) is not None:
        pytest.skip(f"compiled loop does not cover it: {fast_loop.covers(sc, 'active-ftc', sinks)}")
    res = fast_loop.run(sc, "active-ftc", sinks=sinks)
    assert res.status == "ok"
    n = len(res.time_s)
    # blocks: each step once, in order, <= 0.1 s of simulated time each (+ one step), the last at the end
    assert sum(b[2] for b in log.blocks) == n and log.blocks[-1][1] == pytest.approx(res.time_s[-1])
    assert all(b[1] - b[0] <= 0.1 + 1e-9 for b in log.blocks) and len(log.blocks) >= 13.0 / 0.1
    # every event comes after the block holding its time, before the next block
    last_block_t = -1.0
    for kind, t in log.order:
        if kind == "block":
            last_block_t = t
        else:
            assert t <= last_block_t + 1e-9
    # the loop hands sinks every event of the run (scripted fault onsets/ends and the controller's
    # detections, isolation, ...), as the Python runner does
    delivered = [t for k, t in log.order if k == "event"]
    assert delivered == [e.t_s for e in res.events]
    assert any(e.kind == "fault_onset" for e in res.events)
    data, _ = read_rrd(tmp_path / "block.rrd")
    fdi = data["/active-ftc/fdi/aileron"]
    vals = np.array(fdi["Scalars:scalars"])
    assert len(fdi["t"]) == n and np.array_equal(vals[:, 1], res.signals["fault_est_aileron_deg"])
    # the same result replayed step by step gives the same recording
    replay_result(res, log.meta, [RerunSink("save", path=tmp_path / "step.rrd", flush_every_s=2.0, recording_id="r")])
    ref, _ = read_rrd(tmp_path / "step.rrd")
    for entity in ("/active-ftc/fdi/aileron", "/active-ftc/tracking/alpha", "/world/active-ftc/aircraft",
                   "/world/active-ftc/trajectory", "/active-ftc/surfaces/rudder_left"):
        assert {k: repr(v) for k, v in ref[entity].items()} == {k: repr(v) for k, v in data[entity].items()}, entity
