r"""Compiled synchronized filter (Sieberling et al. 2010) of the INDI kernel and the active-FTC kernel.

The NNAS bank, the detector and the fault analyzer are no longer here: the one implementation of each
is a kernel over named state in :mod:`aftc_flight.core` (:func:`aftc_flight.core.nnas.nnas_bank_update`,
:func:`aftc_flight.core.detection.detector_step`, :func:`aftc_flight.core.analyzer.analyzer_step`),
called by :mod:`.ftc_kernel` and the PEMFC/LFC run kernels on their buffers.

Reference: :class:`aftc_flight.controllers.filters.SyncFilter` (the kernels reproduce it to rounding,
``tests/fast/test_fast_ftc.py``). Module-level kernels on float64 arrays; state updated in place.

Array layout (``n`` signals, second-order low-pass + one frame), :func:`pack_sync`:

* ``P`` (6): ``[b0, b1, b2, a0, a1, a2]`` (Tustin, ``a0 == 1``).
* ``S`` (3 n + 1): ``[z0(n), z1(n), prev(n), has_prev]``.
"""

from __future__ import annotations

import numpy as np

from ..jit import kernel

SYNC_P_SIZE = 6


# -------------------------------------------------------------------------------- sync filter
def pack_sync(sync, n: int) -> tuple[np.ndarray, np.ndarray]:
    """``(P, S)`` of a :class:`~aftc_flight.controllers.filters.SyncFilter` on ``n`` signals, or of
    none (``sync`` None: zeros, never stepped)."""
    p = np.zeros(SYNC_P_SIZE)
    s = np.zeros(3 * n + 1)
    if sync is None:
        return p, s
    lp = sync.lp
    if lp.order != 2:
        raise ValueError("pack_sync: the compiled sync filter is second order")
    p[0:3] = lp.b
    p[3:6] = lp.a
    z = lp.z
    s[0:n] = z[0]
    s[n:2 * n] = z[1]
    if sync.prev is not None:
        s[2 * n:3 * n] = sync.prev
        s[3 * n] = 1.0
    return p, s


@kernel
def sync_reset(P, S, x0):
    """:meth:`SyncFilter.reset`: the low-pass at rest at ``x0`` (DF-II-T steady state, unit DC gain) and
    the one-frame delay holding ``x0``."""
    n = x0.shape[0]
    bs = (P[0] + P[1]) + P[2]
    as_ = (P[3] + P[4]) + P[5]
    for i in range(n):
        y0 = x0[i] * bs / as_
        z1 = P[2] * x0[i] - P[5] * y0
        S[n + i] = z1
        S[i] = P[1] * x0[i] - P[4] * y0 + z1
        S[2 * n + i] = x0[i]
    S[3 * n] = 1.0


@kernel
def sync_step(P, S, x, out):
    r""":meth:`SyncFilter.step` (synchronized filtering, Sieberling et al. 2010): the second-order
    low-pass :math:`\omega_n^2/(s^2 + 2\zeta\omega_n s + \omega_n^2)` (Tustin, DF-II-T) and one frame of
    delay; ``out`` = the previous frame's filtered value (the current one before the first frame)."""
    n = x.shape[0]
    b0, b1, b2, a1, a2 = P[0], P[1], P[2], P[4], P[5]
    has_prev = S[3 * n] != 0.0
    for i in range(n):
        xi = x[i]
        y = b0 * xi + S[i]
        S[i] = b1 * xi - a1 * y + S[n + i]
        S[n + i] = b2 * xi - a2 * y
        out[i] = S[2 * n + i] if has_prev else y
        S[2 * n + i] = y
    S[3 * n] = 1.0
