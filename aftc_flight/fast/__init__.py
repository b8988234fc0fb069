"""Compiled (numba) per-step kernels of the YF-22 closed loop.

The Python classes of :mod:`aftc_flight.controllers`, :mod:`aftc_flight.flight` and
:mod:`aftc_flight.core` are the reference implementation; the kernels here compute the same numbers
(equivalence tests in ``tests/fast``) on flat float64 arrays so that one step of the loop costs a few
microseconds instead of ~170. Layout of the arrays exchanged between the kernels: :mod:`.layout`.
"""
