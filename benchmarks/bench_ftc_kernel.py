"""Benchmark of the compiled active-FTC kernel (prints figures; not a test).

``python benchmarks/bench_ftc_kernel.py [--scenario PATH] [--duration S] [--repeats R]``

Flies the scenario (default: the realistic right-aileron-stuck case, 14 s: alarms, a declaration
and the re-ganged allocation) once with the Python runner and active FTC, recording the packed
``meas``/``cmd`` arrays the controller saw. Then prints the first-call time of ``active_ftc_step``
in this process (numba compile, or the cache load when ``__pycache__`` holds the compiled kernels;
set ``NUMBA_CACHE_DIR`` to an empty directory for a cold compile) and µs per step, best of R replays
of the whole recording from the same start state, for: ``active_ftc_step`` called from Python,
``active_ftc_step`` inside an njit loop (what a compiled closed loop pays), ``ActiveFTCController.step``
(Measured/FlightCommand packing, Events and the ControlOutput included) and the same controller with
``engine="python"`` (the kernel's uncompiled twin, for debugging), with the ratios.
"""

from __future__ import annotations

import argparse
import math
import os
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]


def _record(path: str, duration_s: float):
    from aftc_flight.flight import runner
    from aftc_flight.flight import setup as flight_setup
    from aftc_flight.scenario import load_scenario

    sc = load_scenario(path).model_copy(update={"duration_s": duration_s})
    box: dict = {"steps": []}
    build = flight_setup.build_controller

    class Recording:
        def __init__(self, inner):
            self.inner = inner

        def __getattr__(self, k):
            return getattr(self.inner, k)

        def reset(self, m, trim_surf_rad, trim_throttle):
            self.inner.reset(m, trim_surf_rad, trim_throttle)
            box["reset"] = (m, np.array(trim_surf_rad, dtype=float), float(trim_throttle))

        def step(self, m, cmd):
            box["steps"].append((m, cmd))
            return self.inner.step(m, cmd)

    def recording_build(*a, **k):
        box["args"] = (a, k)
        return Recording(build(*a, **k))

    flight_setup.build_controller = recording_build
    try:
        res = runner.run(sc, "active-ftc")
    finally:
        flight_setup.build_controller = build
    a, k = box["args"]

    def make_fresh():
        c = build(*a, **k)
        c.reset(*box["reset"])
        return c

    make_fresh.build_args = (a, k)
    make_fresh.reset_args = box["reset"]
    return make_fresh, box["steps"], res


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenario", default=str(ROOT / "scenarios/realistic/aileron_right_stuck.yaml"))
    ap.add_argument("--duration", type=float, default=14.0)
    ap.add_argument("--repeats", type=int, default=5)
    args = ap.parse_args(argv)
    if args.repeats < 1 or not (args.duration > 0):
        raise SystemExit("bench_ftc_kernel: --repeats must be >= 1 and --duration > 0")

    import numba

    from aftc_flight.controllers import ftc_kernel as F
    from aftc_flight.controllers import ndi_kernel as nk

    try:
        make_fresh, steps, res = _record(args.scenario, args.duration)
    except (OSError, ValueError) as e:
        raise SystemExit(f"bench_ftc_kernel: {str(e).splitlines()[0]}") from None
    n = len(steps)
    meas = np.array([nk.pack_measured(m) for m, _ in steps])
    cmds = np.array([nk.pack_command(c) for _, c in steps])
    c0 = make_fresh()
    pn0, sn0, pf0, sf0 = c0.Pn, c0.Sn.copy(), c0.Pf, c0.Sf.copy()
    out = np.zeros(c0.out.shape[0])
    flags = np.zeros(F.N_FLAGS)

    t0 = time.perf_counter()
    F.active_ftc_step(pn0, sn0.copy(), pf0, sf0.copy(), meas[0], cmds[0], out, flags)
    t_first = time.perf_counter() - t0

    @numba.njit
    def replay(pn, sn, pf, sf, meas, cmds, out, flags):
        for k in range(meas.shape[0]):
            F.active_ftc_step(pn, sn, pf, sf, meas[k], cmds[k], out, flags)

    replay(pn0, sn0.copy(), pf0, sf0.copy(), meas[:2], cmds[:2], out, flags)  # compile the loop

    def from_python():
        sn, sf = sn0.copy(), sf0.copy()
        step = F.active_ftc_step
        t = time.perf_counter()
        for k in range(n):
            step(pn0, sn, pf0, sf, meas[k], cmds[k], out, flags)
        return time.perf_counter() - t

    def in_njit():
        sn, sf = sn0.copy(), sf0.copy()
        t = time.perf_counter()
        replay(pn0, sn, pf0, sf, meas, cmds, out, flags)
        return time.perf_counter() - t

    def shell():
        c = make_fresh()
        t = time.perf_counter()
        for m, cmd in steps:
            c.step(m, cmd)
            c.pop_events()
        return time.perf_counter() - t

    def uncompiled():
        from aftc_flight.flight import setup as flight_setup
        a, k = make_fresh.build_args
        c = flight_setup.build_controller(*a, **{**k, "engine": "python"})
        c.reset(*make_fresh.reset_args)
        t = time.perf_counter()
        for m, cmd in steps:
            c.step(m, cmd)
            c.pop_events()
        return time.perf_counter() - t

    def best(fn):
        return min(fn() for _ in range(args.repeats)) / n * 1e6

    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else math.nan
    print(f"recording: {Path(args.scenario).name}, {n} steps ({res.status}), load average {load:.2f}")
    print(f"first call of active_ftc_step (compile or cache load): {t_first:.2f} s")
    t_py, t_nj, t_sh = best(from_python), best(in_njit), best(shell)
    t_un = min(uncompiled() for _ in range(1)) / n * 1e6
    print(f"active_ftc_step from Python:            {t_py:10.2f} us/step")
    print(f"active_ftc_step in an njit loop:        {t_nj:10.2f} us/step")
    print(f"ActiveFTCController.step:               {t_sh:10.2f} us/step")
    print(f"ActiveFTCController.step, uncompiled:   {t_un:10.2f} us/step ({t_un / t_sh:.0f}x the compiled shell)")


if __name__ == "__main__":
    main()
