"""Telemetry cost: sinks' main-thread cost per delivery form, and loop throughput telemetry on / off.

Modes
-----
``--mode sinks`` (default): a realistic 120 Hz YF-22 row stream (the names of
``aftc_flight.flight.runner.signal_names()``, values from the kinematic SyntheticFlight) is delivered to
each sink (Rerun save, MAVLink at default rates with a tlog, Pacer, all three) as ``step`` (a mapping
per step, built outside the timing as a runner does once for all sinks), ``step_row`` (the reused row)
and ``step_block`` (0.1 s blocks, the compiled loop's delivery). Prints the main thread's CPU time per
step (``time.thread_time``: what the loop pays), and the whole process's CPU time per step including
``finish`` (Rerun's encoder/writer threads and the final flush).

``--mode loop``: end-to-end throughput ratio telemetry on (Rerun save + MAVLink at default rates) / off
on the paper aileron scenario, alternating runs so both see the same machine load, for each
``--durations``: on the compiled loop (``aftc_flight.fast.loop``) when it exists and covers the
scenario (``covers(scenario, controller, sinks)`` is None; since the compiled loop polls run-time
injections every step, the full MAVLink sink is measured; ``OutboundOnly`` is used only when a loop
refuses pollers), and on the Python
flight runner (``--python``, or when the compiled loop is unavailable). ``--synthetic`` uses the SyntheticFlight
stream as the "loop" instead (a cheap loop, so the ratio is a worst case).

Usage: python benchmarks/bench_telemetry.py [--mode sinks|loop|all] [--duration S] [--durations 20,60]
       [--repeats N] [--block-s 0.1] [--python] [--synthetic]
"""

from __future__ import annotations

import argparse
import math
import socket
import statistics
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]


# ---------------------------------------------------------------------------------------- sinks mode
def yf22_stream(duration_s: float, dt_s: float = 1.0 / 120.0):
    """(meta, t, rows, events, result) with the flight runner's signal names (70 at the time of writing).

    Values of the names SyntheticFlight publishes come from it; the runner's extra names are filled
    from related signals (``true_x`` = measured ``x``, ``pdot`` = finite difference of ``p``, pilot =
    command, sensor faults = 0), so every column varies like a flight record.
    """
    from dataclasses import replace

    from aftc_flight.flight.runner import signal_names
    from aftc_flight.telemetry import SyntheticFlight

    class Capture:
        def start(self, meta):
            self.meta, self.t, self.rows, self.events = meta, [], [], []

        def step(self, t_s, values):
            self.t.append(t_s)
            self.rows.append(dict(values))

        def event(self, event):
            self.events.append(event)

        def finish(self, result):
            self.result = result

    cap = Capture()
    SyntheticFlight(duration_s, dt_s).run([cap])
    names = signal_names()
    t = np.array(cap.t)
    rows = np.zeros((len(t), len(names)))
    src = {n: np.array([r[n] for r in cap.rows]) for n in cap.rows[0]}
    for j, n in enumerate(names):
        if n in src:
            rows[:, j] = src[n]
        elif n.startswith("true_") and n[5:] in src:
            rows[:, j] = src[n[5:]]
        elif n.endswith("dot_dps2"):
            rows[:, j] = np.gradient(src[n[0] + "_dps"], dt_s)
        elif n.endswith("_pilot_deg"):
            rows[:, j] = src[n.replace("_pilot_", "_cmd_")]
    meta = replace(cap.meta, signal_names=names, extra={"runtime_sensor_channels": ()})
    result = replace(cap.result, signals={n: rows[:, j].copy() for j, n in enumerate(names)})
    return meta, t, rows, cap.events, result


def deliver(sink, form: str, meta, t, rows, events, result, block_n: int, maps=None):
    """Deliver the stream; return (main-thread CPU s of the steps, process CPU s incl. finish, wall s)."""
    sink.start(meta)
    n = len(t)
    ev = sorted(events, key=lambda e: e.t_s)
    ev_at = np.searchsorted(t, [e.t_s - 1e-9 for e in ev])  # step index of each event
    p0, th0, w0 = time.process_time(), time.thread_time(), time.perf_counter()
    j = 0
    if form == "step":
        for i in range(n):
            while j < len(ev) and ev_at[j] <= i:
                sink.event(ev[j]); j += 1
            sink.step(float(t[i]), maps[i])
    elif form == "step_row":
        row = [0.0] * rows.shape[1]
        tl = t.tolist()
        for i in range(n):
            while j < len(ev) and ev_at[j] <= i:
                sink.event(ev[j]); j += 1
            row[:] = rows[i].tolist()  # the runner fills its reused row (its cost: in the NullSink baseline)
            sink.step_row(tl[i], row)
    else:
        for i in range(0, n, block_n):
            k = min(block_n, n - i)
            sink.step_block(t[i:i + k], rows[i:i + k])
            while j < len(ev) and ev_at[j] < i + k:
                sink.event(ev[j]); j += 1
    th = time.thread_time() - th0
    sink.finish(result)
    return th, time.process_time() - p0, time.perf_counter() - w0


class NullSink:
    """Does nothing: the delivery loop's own cost (filling the reused row, slicing blocks), subtracted."""

    def start(self, meta): pass
    def step(self, t_s, values): pass
    def step_row(self, t_s, row): pass
    def step_block(self, t_s, rows): pass
    def event(self, event): pass
    def finish(self, result): pass


def sinks_mode(a) -> None:
    from aftc_flight.telemetry import Pacer
    try:
        from aftc_flight.telemetry.factory import SAVE_FLUSH_S
    except ImportError:  # an older tree (before/after comparisons): its save default
        SAVE_FLUSH_S = 2.0
    from aftc_flight.telemetry.mavlink_link import MavlinkSink
    from aftc_flight.telemetry.rerun_sink import RerunSink

    meta, t, rows, events, result = yf22_stream(a.duration)
    flush_s = a.rerun_flush_s or SAVE_FLUSH_S
    names = meta.signal_names
    maps = [dict(zip(names, r)) for r in rows.tolist()]
    block_n = max(1, int(round(a.block_s / meta.dt_s)))
    n = len(t)
    gcs = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    gcs.bind(("127.0.0.1", 0))
    gcs.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 1 << 22)
    url = f"udpout:127.0.0.1:{gcs.getsockname()[1]}"

    with tempfile.TemporaryDirectory() as tmp:
        k = [0]

        def build(kind):
            k[0] += 1
            out = []
            if kind in ("rerun", "all"):
                out.append(RerunSink("save", path=Path(tmp) / f"{k[0]}.rrd", flush_every_s=flush_s))
            if kind in ("mavlink", "all"):
                out.append(MavlinkSink(url, tlog_path=Path(tmp) / f"{k[0]}.tlog"))
            if kind in ("pacer", "all"):
                out.append(Pacer(1e9))  # never sleeps: its bookkeeping cost only
            return out

        class Fan:  # several sinks behind one (the runner loops over its sinks the same way)
            def __init__(self, sinks):
                self.s = sinks
            def start(self, m):
                [s.start(m) for s in self.s]
            def step(self, t_s, v):
                for s in self.s:
                    s.step(t_s, v)
            def step_row(self, t_s, r):
                for s in self.s:
                    s.step_row(t_s, r)
            def step_block(self, t_s, r):
                for s in self.s:
                    s.step_block(t_s, r)
            def event(self, e):
                [s.event(e) for s in self.s]
            def finish(self, r):
                [s.finish(r) for s in self.s]

        forms = ("step", "step_row", "step_block")
        print(f"sinks: {n} steps ({a.duration:g} s at 120 Hz, {len(names)} signals, Rerun batches of {flush_s:g} s), blocks of {block_n} steps "
              f"({block_n * meta.dt_s:g} s), best of {a.repeats}; us per step")
        print(f"{'sink':<18}" + "".join(f"{f + ' main':>16}" for f in forms) + "".join(f"{f + ' cpu':>15}" for f in forms))
        deliver(Fan(build("all")), "step_row", meta, t, rows, events, result, block_n, maps)  # warm-up
        base = {f: min(deliver(Fan([NullSink()]), f, meta, t, rows, events, result, block_n, maps)[0]
                       for _ in range(a.repeats)) for f in forms}
        for kind in ("rerun", "mavlink", "pacer", "all"):
            main, cpu = {}, {}
            for f in forms:
                best_m, best_c = [], []
                if f == "step_block":  # an older tree without step_block (before/after comparisons)
                    probe = build(kind)
                    has = all(callable(getattr(x, "step_block", None)) for x in probe)
                    for x in probe:
                        getattr(x, "close", lambda: None)()
                    if not has:
                        main[f] = cpu[f] = math.nan
                        continue
                for _ in range(a.repeats):
                    th, pc, _w = deliver(Fan(build(kind)), f, meta, t, rows, events, result, block_n, maps)
                    th -= base[f]
                    pc -= base[f]
                    best_m.append(th)
                    best_c.append(pc)
                    while True:
                        try:
                            gcs.recv(65535, socket.MSG_DONTWAIT)
                        except BlockingIOError:
                            break
                main[f], cpu[f] = min(best_m) / n * 1e6, min(best_c) / n * 1e6
            label = {"rerun": "Rerun save", "mavlink": "MAVLink+tlog", "pacer": "Pacer", "all": "all three"}[kind]
            print(f"{label:<18}" + "".join(f"{main[f]:16.2f}" for f in forms) + "".join(f"{cpu[f]:15.2f}" for f in forms))
    gcs.close()
    print("main = main-thread CPU in the delivery calls (what the loop pays); cpu = process CPU incl. "
          "Rerun's threads and finish (what the machine pays); both minus a do-nothing sink's delivery loop")


# ----------------------------------------------------------------------------------------- loop mode
class OutboundOnly:
    """A MavlinkSink seen without ``poll_injections`` (streams, heartbeat, replies to requests and the
    tlog unchanged; injected failures are acknowledged but never applied), for a loop that refuses
    sinks that poll injections (the compiled loop accepts them now): the streaming cost alone."""

    def __init__(self, inner) -> None:
        self.inner = inner
        for name in ("start", "step", "step_row", "step_block", "event", "finish", "close"):
            setattr(self, name, getattr(inner, name))

    @property
    def stats(self):
        return self.inner.stats


class ThreadTimed:
    """Forwards to a sink and adds the main thread's CPU time of each call to ``acc[method]``."""

    def __init__(self, inner, acc: dict) -> None:
        self.inner, self.acc = inner, acc
        for name in ("start", "step", "step_row", "step_block", "event", "finish", "poll_injections"):
            if callable(getattr(inner, name, None)):
                setattr(self, name, self._timed(name, getattr(inner, name)))

    def _timed(self, name, fn):
        acc = self.acc

        def call(*args):
            c0 = time.thread_time()
            out = fn(*args)
            acc[name] = acc.get(name, 0.0) + time.thread_time() - c0
            return out
        return call

    @property
    def stats(self):
        return self.inner.stats


def loop_mode(a) -> None:
    from aftc_flight.telemetry.mavlink_link import MavlinkSink
    from aftc_flight.telemetry.rerun_sink import RerunSink

    durations = [float(x) for x in a.durations.split(",")]
    gcs = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)  # a listener so sends reach a socket
    gcs.bind(("127.0.0.1", 0))
    gcs.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 1 << 22)
    port = gcs.getsockname()[1]

    from aftc_flight.telemetry.factory import SAVE_FLUSH_S

    def telemetry(tmp, k, outbound_only=False):
        """Rerun save + MAVLink at default rates with a tlog, as ``--rerun save --mavlink URL`` builds
        them (without the Pacer: throughput, not real time)."""
        ml = MavlinkSink(f"udpout:127.0.0.1:{port}", tlog_path=Path(tmp) / f"t{k}.tlog")
        return [RerunSink("save", path=Path(tmp) / f"t{k}.rrd", flush_every_s=SAVE_FLUSH_S),
                OutboundOnly(ml) if outbound_only else ml]

    loops = []
    if a.synthetic:
        from aftc_flight.telemetry import SyntheticFlight

        loops.append(("SyntheticFlight (kinematic stand-in)", lambda d, sinks: SyntheticFlight(d).run(sinks), False))
    else:
        from aftc_flight.scenario import load_scenario

        base = load_scenario(ROOT / "scenarios/paper/aileron_triangle.yaml")
        fast = None
        try:
            from aftc_flight.fast import loop as fast
        except ImportError as exc:
            print(f"compiled loop: not available ({exc}); Python flight runner only")
        if fast is not None:
            with tempfile.TemporaryDirectory() as tmp:
                probe = telemetry(tmp, "probe")
                why = fast.covers(base, "active-ftc", probe)
                outbound = False
                if why is not None and "poll_injections" in why:
                    print(f"compiled loop: refuses the MAVLink sink ({why}); measured with its outbound "
                          "side only (streams, heartbeat, tlog; no injection polling)")
                    outbound = True
                    why = fast.covers(base, "active-ftc", telemetry(tmp, "probe2", True))
                for sk in probe:
                    sk.close()
            if why is None:
                blocks = all(callable(getattr(sk, "step_block", None)) for sk in probe)
                loops.append((f"compiled loop (aftc_flight.fast.loop; sinks get {'step_block' if blocks else 'step_row'}), "
                              "paper aileron triangle, active-ftc",
                              lambda d, sinks: fast.run(base.model_copy(update={"duration_s": d}), "active-ftc",
                                                        sinks=sinks), outbound))
            else:
                print(f"compiled loop: does not cover the scenario with telemetry: {why}")
        if a.python or not loops:
            import inspect

            from aftc_flight.flight import runner

            # runner.run may dispatch to the compiled loop itself (engine="auto"): ask for the Python loop
            py = {"engine": "python"} if "engine" in inspect.signature(runner.run).parameters else {}
            loops.append(("Python flight runner (sinks get step_row), paper aileron triangle, active-ftc",
                          lambda d, sinks: runner.run(base.model_copy(update={"duration_s": d}), "active-ftc",
                                                      sinks=sinks, **py), False))

    for label, fly, outbound in loops:
        for d in durations:
            off, on, sent, size = [], [], {}, 0
            cpu = {"off": [], "on": []}
            last_n = [1]
            with tempfile.TemporaryDirectory() as tmp:
                def timed(sinks, kind=None):
                    t0, c0 = time.perf_counter(), time.process_time()
                    res = fly(d, sinks)
                    if res.status != "ok":
                        print(f"run ended {res.status}: {res.message}", file=sys.stderr)
                    last_n[0] = len(res.time_s)
                    if kind:
                        cpu[kind].append((time.process_time() - c0) / len(res.time_s))
                    return len(res.time_s) / (time.perf_counter() - t0)

                timed([])  # warm-up: imports, JSBSim load, compiled kernels
                timed(telemetry(tmp, "warm", outbound))
                in_loop: list[dict] = []  # per run: main-thread CPU per sink and method, per step
                for k in range(a.repeats):
                    off.append(timed([], "off"))
                    accs = ({}, {})
                    sinks = [ThreadTimed(sk, acc) for sk, acc in zip(telemetry(tmp, k, outbound), accs)]
                    on.append(timed(sinks, "on"))
                    n_steps = last_n[0]
                    in_loop.append({lab: {m: v / n_steps * 1e6 for m, v in acc.items()}
                                    for lab, acc in zip(("Rerun", "MAVLink"), accs)})
                    sent = sinks[1].stats["sent"]
                    while True:
                        try:
                            gcs.recv(65535, socket.MSG_DONTWAIT)
                        except BlockingIOError:
                            break
                size = (Path(tmp) / "t0.rrd").stat().st_size
            m_off, m_on = statistics.median(off), statistics.median(on)
            print(f"loop: {label}, {d:g} s simulated, {a.repeats} runs each, alternating")
            print(f"  telemetry off          : {m_off:8.0f} steps/s  ({1e6 / m_off:6.1f} us/step; runs: {', '.join(f'{x:.0f}' for x in off)})")
            print(f"  Rerun save + MAVLink   : {m_on:8.0f} steps/s  ({1e6 / m_on:6.1f} us/step; runs: {', '.join(f'{x:.0f}' for x in on)})")
            print(f"  throughput ratio on/off: {m_on / m_off:8.3f}  (medians; target >= 0.7)")
            print(f"  ratio of best runs     : {max(on) / max(off):8.3f}  (least disturbed by other load)")
            print(f"  added cost per step    : {(1 / m_on - 1 / m_off) * 1e6:8.1f} us")
            c_off, c_on = min(cpu["off"]), min(cpu["on"])
            print(f"  process CPU per step   : {c_off * 1e6:8.1f} us off, {c_on * 1e6:.1f} us on (all threads, incl. "
                  f"start/finish; min of runs): CPU ratio {c_off / c_on:.3f} = the throughput ratio on one free core")
            best = min(in_loop, key=lambda r: sum(sum(v.values()) for v in r.values()))
            print("  main thread in the sinks, us/step (run with the least): " + "; ".join(
                f"{lab} {sum(v.values()):.2f} ({', '.join(f'{m} {x:.2f}' for m, x in v.items())})"
                for lab, v in best.items()))
            print(f"  MAVLink frames per run : {sum(sent.values())} ({', '.join(f'{k} {v}' for k, v in sorted(sent.items()))})")
            print(f"  .rrd size per run      : {size / 1e6:.2f} MB")
    gcs.close()


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--mode", choices=("sinks", "loop", "all"), default="sinks")
    ap.add_argument("--duration", type=float, default=20.0, help="simulated seconds of the sinks-mode stream")
    ap.add_argument("--durations", default="20,60", help="simulated seconds per loop-mode run, comma separated")
    ap.add_argument("--repeats", type=int, default=3, help="runs per configuration")
    ap.add_argument("--block-s", type=float, default=0.1, help="block length for step_block (sim s)")
    ap.add_argument("--rerun-flush-s", type=float, default=None,
                    help="sinks mode: Rerun batch length (default: the factory's save default)")
    ap.add_argument("--python", action="store_true", help="loop mode: also the Python flight runner")
    ap.add_argument("--synthetic", action="store_true", help="loop mode: SyntheticFlight instead of JSBSim")
    a = ap.parse_args(argv)
    if a.duration <= 0 or a.repeats < 1 or a.block_s <= 0:
        ap.error("--duration and --block-s must be > 0 and --repeats >= 1")
    if a.mode in ("sinks", "all"):
        sinks_mode(a)
    if a.mode in ("loop", "all"):
        loop_mode(a)
    return 0


if __name__ == "__main__":
    sys.exit(main())
