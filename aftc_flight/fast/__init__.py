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
layout         index layout of the ``meas``/``cmd``/``out`` arrays the kernels exchange
onboard_kernel onboard model f_in, B, f_out (seed 4.22-4.27)
alloc_kernel   ganged (4.23) and reconfigured allocation, actuator model (4.30)
ndi_kernel     two-loop NDI (4.24-4.27): ``ndi_step``, ``pack_ndi``, ``CompiledNDI``
fdi_kernel     NNAS bank (3.3-3.26, EKF 3.10-3.12), detector, fault analyzer (Algorithm 1), sync filter
ftc_kernel     active FTC (4.20, 4.29 and the monitors): ``active_ftc_step``, ``pack_active_ftc``,
               ``CompiledActiveFTC``
indi_kernel    INDI (Sieberling et al. 2010; the NDI's outer loop): ``indi_step``, ``pack_indi``,
               ``CompiledINDI``
adaptive_kernel adaptive FTC (RBF compensator of ref. [178]): ``adaptive_step``, ``pack_adaptive``
sensor_kernel  truth, sensor model and sensor faults; plan_kernel: the guidance plan
loop_kernel    the step kernels; loop: ``covers`` and ``run`` (the runner's contract)

The kernels are declared with :func:`aftc_flight.jit.kernel`: numba's on-disk cache is checked against
every module a kernel inlines, so an edit never leaves stale machine code behind.
"""
