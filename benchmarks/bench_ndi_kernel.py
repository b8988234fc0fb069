"""Benchmark of the compiled NDI kernel (prints figures; not a test).

``python benchmarks/bench_ndi_kernel.py [--repeats R] [--calls N]``

Prints the first-call time of ``ndi_step`` in this process (numba compile, or cache load when
``__pycache__`` already holds the compiled kernels; set ``NUMBA_CACHE_DIR`` to an empty directory
to measure a cold compile), then µs per call, best of R batches of N calls, for: ``ndi_step``
called from Python, ``ndi_step`` inside an njit loop (what the compiled closed loop pays),
``CompiledNDI.step`` (array packing included) and the Python reference ``NDIController.step``, on
a measured state from a random-but-seeded realistic flight condition, ganged (healthy) and with a
declared right aileron (re-ganged allocation).
"""

from __future__ import annotations

import argparse
import math
import time

import numpy as np


def _best(fn, calls: int, repeats: int) -> float:
    best = math.inf
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn(calls)
        best = min(best, (time.perf_counter() - t0) / calls)
    return best * 1e6


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=7)
    ap.add_argument("--calls", type=int, default=20000)
    args = ap.parse_args(argv)
    if args.repeats < 1 or args.calls < 1:
        raise SystemExit("bench_ndi_kernel: --repeats and --calls must be >= 1")

    t0 = time.perf_counter()
    import numba

    from aftc_flight.airframe.data import GANGED_TO_SURFACES, SURFACES
    from aftc_flight.controllers.allocation import AllocatorConfig
    from aftc_flight.controllers.interface import FlightCommand, Measured
    from aftc_flight.controllers.ndi import NDIController
    from aftc_flight.flight.onboard import AirframeOnboard
    from aftc_flight.controllers import layout as L
    from aftc_flight.controllers import ndi_kernel as K
    t_import = time.perf_counter() - t0

    d2r = math.pi / 180.0
    model = AirframeOnboard(control_effectiveness=0.8)
    lim = np.array([25, 25, 25, 25, 30, 30]) * d2r
    alloc = AllocatorConfig(SURFACES, GANGED_TO_SURFACES, -lim, lim, np.ones(6))
    m = Measured(0.0, np.array([0.1, 0.05, -0.02]), np.array([0.3, -0.1, 0.2]), np.array([0.01, 0.05, 0.2]),
                 0.2, 0.06, 0.1, 0.01, 41.0, 300.0, 1000.0, np.array([0.01, -0.01, -0.02, -0.02, 0.0, 0.01]),
                 0.4)
    cmd = FlightCommand(np.array([0.0, 0.05, 0.3]), np.array([0.0, 0.0, 0.1]), 41.5, np.array([0.0, 0.0, 0.2]))
    ref = NDIController(model, alloc, 1 / 120)
    ref.reset(m, np.zeros(6), 0.42)
    p, s = K.pack_ndi(ref)
    meas, c, out = K.pack_measured(m), K.pack_command(cmd), np.zeros(L.N_OUT)
    t0, c0 = time.perf_counter(), time.process_time()
    K.ndi_step(p, s, meas, c, out)
    t_first, c_first = time.perf_counter() - t0, time.process_time() - c0

    @numba.njit
    def njit_loop(p, s, meas, c, out, n):
        for _ in range(n):
            K.ndi_step(p, s, meas, c, out)

    njit_loop(p, s, meas, c, out, 1)

    def py_loop(n):
        for _ in range(n):
            K.ndi_step(p, s, meas, c, out)

    comp = K.CompiledNDI.from_controller(ref)

    def comp_loop(n):
        for _ in range(n):
            comp.step(m, cmd)

    def ref_loop(n):
        for _ in range(n):
            ref.step(m, cmd)

    print(f"import of the kernel modules: {t_import:.2f} s; first ndi_step call (compile or cache load): "
          f"{t_first:.2f} s wall, {c_first:.2f} s CPU")
    n, r = args.calls, args.repeats
    print(f"ndi_step from Python        {_best(py_loop, n, r):8.3f} us/call")
    print(f"ndi_step inside njit        {_best(lambda k: njit_loop(p, s, meas, c, out, k), n * 10, r):8.3f} us/call")
    print(f"CompiledNDI.step            {_best(comp_loop, n, r):8.3f} us/call")
    print(f"NDIController.step (Python) {_best(ref_loop, max(1, n // 4), r):8.3f} us/call")
    K.declare_failed(s[K.S_ALLOC:K.S_ALLOC_END], 1, False, 0.0, True, 0.02)
    print(f"ndi_step inside njit, right aileron declared (re-ganged) "
          f"{_best(lambda k: njit_loop(p, s, meas, c, out, k), n, r):8.3f} us/call")


if __name__ == "__main__":
    main()
