"""Compiled (numba) per-step kernels of the YF-22 closed loop.

The Python classes of :mod:`aftc_flight.controllers`, :mod:`aftc_flight.flight` and
:mod:`aftc_flight.core` are the reference implementation; the kernels here compute the same numbers
(equivalence tests in ``tests/fast``: bit-identical on most shipped flights, at most ~1e-5 deg after a
reallocation where a 3×3 solve rounds differently) on flat float64 arrays, so that one step of the loop
costs ~14 µs instead of ~160 µs. :func:`aftc_flight.flight.runner.run` uses them by default
(``engine="auto"``) whenever :func:`.loop.covers` accepts the run, and says why not otherwise
(``RunMeta.extra["engine_fallback"]``); ``engine="python"`` always flies the reference.

Modules
-------
sensor_kernel  truth, sensor model and sensor faults; plan_kernel: the guidance plan
loop_kernel    the step kernels; loop: ``covers`` and ``run`` (the runner's contract)

The controllers' kernels live with their controllers in :mod:`aftc_flight.controllers` (``layout``,
``onboard_kernel``, ``alloc_kernel``, ``ndi_kernel``, ``sync_kernel``, ``indi_kernel``,
``adaptive_kernel``, ``ftc_kernel``); the active FTC has no Python twin any more (its kernels are its
one implementation, :mod:`aftc_flight.controllers.active_ftc`), the other pieces are still being
folded in (issue 12).

The kernels are declared with :func:`aftc_flight.jit.kernel`: numba's on-disk cache is checked against
every module a kernel inlines, so an edit never leaves stale machine code behind.
"""
