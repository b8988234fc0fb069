"""Closed-loop throughput: compiled loop and Python reference loop vs bare JSBSim stepping (same aircraft, dt).

Prints steps per second and µs per step of

(a) bare ``FGFDMExec.run()`` on the trimmed wvu_yf22 model at the scenario's dt with fixed controls;
(b) the compiled loop (:func:`aftc_flight.fast.loop.run`: one numba call per frame for truth, sensor
    model, guidance, controller, faults and record) and
(c) the Python reference loop (:func:`aftc_flight.flight.runner.run`),

both on the paper aileron scenario with active FTC on three channels (or the controller given), no sinks
or telemetry, and the ratios (b)/(a), (c)/(a), (b)/(c). "loop" figures time the stepping loop only
(wall time between the run's first and last ``progress`` callbacks, i.e. without JSBSim load/trim,
controller construction and metrics); "run" figures are whole ``run()`` calls. Each figure is the
median of ``--repeat`` alternating measurements in one process (the machine is shared: medians, and the
load average is printed). The kernels' compile time is measured separately, in a subprocess with an
empty numba cache directory, and excluded from the figures above (it is paid once per machine: the
kernels are cached).

OpenBLAS: numpy's and SciPy's bundled OpenBLAS each keep a worker thread that busy-waits for a while
after a BLAS call (set-up and metrics of every run make some); on this 2-core machine that worker
takes the loop's second core and slows the compiled loop from ≈ 14-15 to ≈ 24 µs/step (measured with
/proc per-thread CPU times; the reference loop is affected less in proportion). Run with
``OPENBLAS_NUM_THREADS=1`` to see the loop without it (the products in the kernels are 3×6, never
threaded); the figures printed say which setting was in force. The ``aftc-flight`` CLI sets
``OPENBLAS_NUM_THREADS=1`` by default (unless the environment sets it), and so does this script, so that
it measures what the CLI runs; ``OPENBLAS_NUM_THREADS=2 python benchmarks/bench_closed_loop.py`` shows
the threaded figure.

Usage: ``python benchmarks/bench_closed_loop.py [controller] [--repeat N] [--duration S] [--no-compile]``
(``--breakdown`` prints the reference loop's per-component µs, as before; ``--mavlink`` measures what
polling the real MavlinkSink for run-time injections costs per step, see :func:`mavlink_poll_cost`).

Measured (14:40 UTC, load average 1.8-2.0, medians of 7, 4801 steps, active FTC): bare JSBSim 5.0 µs/step;
with ``OPENBLAS_NUM_THREADS=1`` compiled loop 14.2 µs/step (ratio 0.351, CPU-time ratio 0.351, median
window 0.333; whole run() 17.1 µs/step, 0.291), Python loop 169.5 µs/step (0.029); with the default
OpenBLAS threads compiled 24.5 µs/step (0.203; median window 14.6 µs, 0.328). NDI, 15 s, with
``OPENBLAS_NUM_THREADS=1``: compiled 11.8 µs/step (0.425). Compile with an empty numba cache 40.8 s;
first call with a warm cache 0.3-0.5 s.

``--mavlink`` (15:01 UTC, load ≈ 1, medians of 7, 40 s, active FTC): compiled loop with the real
MavlinkSink at its default rates 24.5 µs/step polled every step (the default), 22.6 every 12 steps,
21.7 without polls: per-step polling costs 2.7 µs/step (0.9 µs per ``poll_injections`` call, ≈ 1 µs the
loop's status check before a poll); before that check was added (14:57) 22.7 / 21.8 / 21.3. A whole
run() with the MavlinkSink 25.5 µs/step against 193.5 in the reference loop.
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")  # as the CLI does (see the docstring), before numpy

import argparse
import collections
import inspect
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from aftc_flight.fast import loop
from aftc_flight.flight import runner
from aftc_flight.flight.plant import JSBSimIO
from aftc_flight.scenario import load_scenario

ROOT = Path(__file__).resolve().parents[1]
SCENARIO = ROOT / "scenarios" / "paper" / "aileron_triangle.yaml"


def reference_run(sc, ctrl, **kw):
    """The Python reference loop (``engine="python"`` once runner.run dispatches to the compiled loop)."""
    if "engine" in inspect.signature(runner.run).parameters:
        kw["engine"] = "python"
    return runner.run(sc, ctrl, **kw)


def bare(n: int, dt: float, block: int) -> tuple[float, float, float]:
    """(wall, CPU, median-window) steps per second of bare FGFDMExec.run() on the trimmed aircraft;
    the last is the median over windows of ``block`` steps (robust to other processes' bursts)."""
    io = JSBSimIO.create(dt)
    io.start(41.0, 300.0, 0.0, 0.69, -1.39, True)
    run = io.fdm.run
    pc = time.perf_counter
    windows = []
    t0, c0 = pc(), time.process_time()
    for _ in range(n // block):
        w0 = pc()
        for _ in range(block):
            run()
        windows.append(pc() - w0)
    wall, cpu = pc() - t0, time.process_time() - c0
    m = (n // block) * block
    return m / wall, m / cpu, block / statistics.median(windows)


def timed(fn, sc, ctrl: str) -> tuple[float, float, float, float, str, int]:
    """(loop steps/s wall, loop steps/s CPU, median-window steps/s, whole-run steps/s wall, status,
    steps) of one run; windows are the 0.1 s of flight between two ``progress`` calls."""
    marks = []

    def progress(t_s: float) -> None:
        marks.append((time.perf_counter(), time.process_time(), t_s))

    t0 = time.perf_counter()
    r = fn(sc, ctrl, seed=1, progress=progress)
    wall = time.perf_counter() - t0
    (w0, c0, t_first), (w1, c1, t_last) = marks[0], marks[-1]
    steps_between = round((t_last - t_first) / float(sc.dt_s))
    win = [(b[0] - a[0]) / round((b[2] - a[2]) / float(sc.dt_s)) for a, b in zip(marks, marks[1:])]
    return (steps_between / (w1 - w0), steps_between / (c1 - c0), 1.0 / statistics.median(win),
            r.time_s.size / wall, r.status, r.time_s.size)


_COMPILE_SNIPPET = r"""
import time, sys
t0 = time.perf_counter()
from aftc_flight.fast import loop
from aftc_flight.scenario import load_scenario
sc = load_scenario(sys.argv[1]).model_copy(update={"duration_s": 0.5})
t1 = time.perf_counter()
loop.run(sc, sys.argv[2], seed=1)
t2 = time.perf_counter()
loop.run(sc, sys.argv[2], seed=1)
t3 = time.perf_counter()
print(f"{t1 - t0:.3f} {t2 - t1:.3f} {t3 - t2:.3f}")
"""


def compile_times(ctrl: str) -> tuple[float, float]:
    """(first call with an empty cache, first call with the cache warm) minus a warm call, seconds."""
    out = []
    with tempfile.TemporaryDirectory(prefix="aftc_numba_") as cache:
        env = dict(os.environ, NUMBA_CACHE_DIR=cache)
        for _ in range(2):  # cold cache, then warm cache (fresh process each time)
            p = subprocess.run([sys.executable, "-c", _COMPILE_SNIPPET, str(SCENARIO), ctrl], env=env,
                               capture_output=True, text=True, check=True)
            _imp, first, warm = (float(x) for x in p.stdout.split())
            out.append(first - warm)
    return out[0], out[1]


def breakdown(sc, ctrl: str) -> None:
    """µs per step of the reference loop's collaborators (inclusive times; nested entries indented)."""
    from aftc_flight.airframe.jsbsim_plant import JSBSimPlant
    from aftc_flight.controllers import CONTROLLERS
    from aftc_flight.flight import faults, guidance, sensors
    from aftc_flight.runtime import Recorder

    acc: collections.Counter = collections.Counter()
    targets = [
        ("controller step", CONTROLLERS[ctrl], "step"),
        ("JSBSim step + truth snapshot", JSBSimPlant, "step"), ("  truth snapshot", JSBSimPlant, "truth"),
        ("sensor model", sensors.SensorModel, "measure"), ("guidance (plan lookup)", guidance.GuidancePlan, "at"),
        ("fault injector", faults.FaultInjector, "apply"), ("recorder", Recorder, "append_row"),
    ]
    saved = []
    for label, cls, name in targets:
        f = getattr(cls, name)
        saved.append((cls, name, f))

        def w(*a, _f=f, _l=label, **k):
            t0 = time.perf_counter()
            try:
                return _f(*a, **k)
            finally:
                acc[_l] += time.perf_counter() - t0

        setattr(cls, name, w)
    try:
        t0 = time.perf_counter()
        r = reference_run(sc, ctrl, seed=1)
        wall = time.perf_counter() - t0
    finally:
        for cls, name, f in saved:
            setattr(cls, name, f)
    n = r.time_s.size
    print(f"reference breakdown ({ctrl}, wrapped run {wall / n * 1e6:.0f} us/step):")
    for label in dict.fromkeys(label for label, _, _ in targets):
        print(f"  {label:40s} {acc[label] / n * 1e6:7.1f} us/step")


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("controller", nargs="?", default="active-ftc")
    ap.add_argument("--repeat", type=int, default=7)
    ap.add_argument("--duration", type=float, default=None, help="seconds of flight (default: the scenario's)")
    ap.add_argument("--no-compile", action="store_true", help="skip the compile-time measurement")
    ap.add_argument("--breakdown", action="store_true")
    ap.add_argument("--mavlink", action="store_true",
                    help="also measure the per-step cost of polling the MavlinkSink for injections")
    a = ap.parse_args()
    ctrl = a.controller
    sc = load_scenario(SCENARIO)
    if a.duration is not None:
        sc = sc.model_copy(update={"duration_s": a.duration})
    why = loop.covers(sc, ctrl)
    if why is not None:
        sys.exit(f"the compiled loop does not cover {ctrl} on {SCENARIO.name}: {why}")
    dt = float(sc.dt_s)
    n = int(round(sc.duration_s / dt))
    if not a.no_compile:
        cold, warm = compile_times(ctrl)
    loop.run(sc.model_copy(update={"duration_s": 0.5}), ctrl, seed=1)  # load the kernels in this process
    block = max(1, round(0.1 / dt))
    rb, rbc, rbm, cl, clc, clm, cr, pl, plc, plm, pr, st = [], [], [], [], [], [], [], [], [], [], [], set()
    for _ in range(a.repeat):
        bw, bc, bm = bare(n, dt, block)
        rb.append(bw)
        rbc.append(bc)
        rbm.append(bm)
        c_loop, c_cpu, c_med, c_run, s1, steps = timed(loop.run, sc, ctrl)
        p_loop, p_cpu, p_med, p_run, s2, _ = timed(reference_run, sc, ctrl)
        cl.append(c_loop)
        clc.append(c_cpu)
        clm.append(c_med)
        cr.append(c_run)
        pl.append(p_loop)
        plc.append(p_cpu)
        plm.append(p_med)
        pr.append(p_run)
        st.add((s1, s2))
    med = statistics.median
    b, c, cw, p, pw = med(rb), med(cl), med(cr), med(pl), med(pr)
    bc, cc, pc = med(rbc), med(clc), med(plc)
    bm, cm, pm = med(rbm), med(clm), med(plm)
    print(f"scenario        : {SCENARIO.relative_to(ROOT)} ({sc.duration_s:g} s, {steps} steps, dt {dt:.6f} s), "
          f"controller {ctrl}, statuses (compiled, python) {sorted(st)}")
    print(f"load average    : {' '.join(f'{x:.2f}' for x in os.getloadavg())} (2 cores, shared); medians of {a.repeat}; "
          f"OPENBLAS_NUM_THREADS={os.environ.get('OPENBLAS_NUM_THREADS', 'unset')}")
    print(f"bare JSBSim     : {b:10.0f} steps/s  ({1e6 / b:6.1f} us/step)")
    print(f"compiled loop   : {c:10.0f} steps/s  ({1e6 / c:6.1f} us/step); whole run() {1e6 / cw:6.1f} us/step")
    print(f"python loop     : {p:10.0f} steps/s  ({1e6 / p:6.1f} us/step); whole run() {1e6 / pw:6.1f} us/step")
    print(f"ratio compiled/bare : {c / b:6.3f}  (whole run {cw / b:.3f}; target >= 0.33, stretch 0.5)")
    print(f"ratio python/bare   : {p / b:6.3f}  (whole run {pw / b:.3f})")
    print(f"speed-up compiled/python: {c / p:6.1f} x (whole run {cw / pw:.1f} x); "
          f"real-time factor compiled {c * dt:.0f} x")
    print(f"CPU time (process_time, not inflated by other processes' scheduling): bare {1e6 / bc:.1f}, "
          f"compiled {1e6 / cc:.1f}, python {1e6 / pc:.1f} us/step; ratio compiled/bare {cc / bc:.3f}, "
          f"python/bare {pc / bc:.3f}")
    print(f"median 0.1-s window (robust to other processes' bursts): bare {1e6 / bm:.1f}, compiled "
          f"{1e6 / cm:.1f}, python {1e6 / pm:.1f} us/step; ratio compiled/bare {cm / bm:.3f}, "
          f"python/bare {pm / bm:.3f}")
    if not a.no_compile:
        print(f"compile (empty numba cache, excluded above): {cold:.1f} s; first call with a warm cache: "
              f"{warm:.2f} s")
    if a.breakdown:
        breakdown(sc, ctrl)
    if a.mavlink:
        mavlink_poll_cost(sc, ctrl, a.repeat)


class _NoPoll:
    """The same MavlinkSink without ``poll_injections`` (what the run costs with the link but no polls)."""

    def __init__(self, inner):
        self.inner = inner

    def start(self, meta):
        self.inner.start(meta)

    def step_row(self, t_s, row):
        self.inner.step_row(t_s, row)

    def step_block(self, t_s, rows):
        self.inner.step_block(t_s, rows)

    def event(self, ev):
        self.inner.event(ev)

    def finish(self, res):
        self.inner.finish(res)


def mavlink_poll_cost(sc, ctrl: str, repeat: int) -> None:
    """µs per step of polling the real :class:`~aftc_flight.telemetry.mavlink_link.MavlinkSink` for run-time
    injections in the compiled loop: the sink at its default rates (UDP to a local socket nobody reads)
    with ``poll_every_steps`` 1 (the reference's cadence, the default), 12 (one 0.1 s block) and
    without polls; plus the bare cost of one ``poll_injections`` call (no inbound traffic)."""
    import socket

    from aftc_flight.telemetry.mavlink_link import MavlinkSink

    rx = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    rx.bind(("127.0.0.1", 0))
    port = rx.getsockname()[1]
    med = statistics.median
    res: dict[str, list[float]] = {"every step (1)": [], "every 12 steps": [], "no polls": []}
    dt = float(sc.dt_s)
    try:
        for _ in range(repeat):
            for label in res:
                sink = MavlinkSink(f"udpout:127.0.0.1:{port}")
                sinks = [_NoPoll(sink)] if label == "no polls" else [sink]
                n_poll = 12 if label == "every 12 steps" else 1
                marks = []
                r = loop.run(sc, ctrl, seed=1, sinks=sinks, poll_every_steps=n_poll,
                             progress=lambda t: marks.append((time.perf_counter(), t)))
                assert r.engine == "compiled", r.message
                (w0, t0), (w1, t1) = marks[0], marks[-1]
                res[label].append((w1 - w0) / round((t1 - t0) / dt) * 1e6)
        sink = MavlinkSink(f"udpout:127.0.0.1:{port}")
        n = 100_000
        poll = sink.poll_injections
        t0 = time.perf_counter()
        for k in range(n):
            poll(k * dt)
        call_us = (time.perf_counter() - t0) / n * 1e6
        sink.close()
    finally:
        rx.close()
    print(f"MavlinkSink (default rates) in the compiled loop, loop us/step, medians of {repeat}:")
    for label, v in res.items():
        print(f"  polled {label:16s}: {med(v):6.1f} us/step  (runs: {', '.join(f'{x:.1f}' for x in v)})")
    print(f"  per-step polling costs {med(res['every step (1)']) - med(res['no polls']):+.1f} us/step "
          f"(every 12 steps: {med(res['every 12 steps']) - med(res['no polls']):+.1f}); one poll_injections call "
          f"without inbound traffic: {call_us:.2f} us (inbound read at the sink's rx_rate_hz)")


if __name__ == "__main__":
    main()
