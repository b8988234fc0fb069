r"""Compiled (numba) FDI pieces of the active FTC: NNAS bank, detector, fault analyzer, sync filter.

Reference implementations (the kernels reproduce them to rounding, ``tests/fast/test_fast_ftc.py``):
:meth:`aftc_flight.core.NNASBank.step_estimates` (m = n = 1 channels), :meth:`aftc_flight.core.Detector.step`,
:meth:`aftc_flight.core.analyzer.FaultAnalyzer.step`, :class:`aftc_flight.controllers.filters.SyncFilter`.
Every kernel is a module-level ``@numba.njit(cache=True)`` function on float64 arrays (flags as 0.0/1.0,
counters as whole floats); state arrays are updated in place, parameter arrays are read only.

Array layouts (``n`` = number of channels; offsets relative to the slice handed to the kernel)
--------------------------------------------------------------------------------------------
NNAS bank (m = n = 1 per channel), see :func:`pack_nnas`:

* ``P`` (3 n): per channel ``[eta, r_floor, raise]`` (``raise`` 1.0 = ``NNASConfig(nonfinite="raise")``).
* ``S`` (19 n): per channel the core's fast-path state list ``[w, v1, v2, p00, p01, p02, p11, p12, p22,
  R, k, M(k-1), e(k-1), q0, q1, q2, M(k), σ(Z(k))]`` (18 entries, :func:`aftc_flight.core.nnas._fast_step`)
  followed by the channel's rejected-sample counter.

Detector (:func:`pack_detector`):

* ``P`` (3 n): ``[threshold(n), clear level(n), samples needed(n)]``.
* ``S`` (3 n): ``[alarm(n), count(n), run start time(n)]``.

Fault analyzer (:func:`pack_analyzer`):

* ``P`` (n + 1): ``[tolerance(n), samples needed]``.
* ``S`` (3 n): ``[count(n), suspected since(n), failed(n)]``.

Synchronized filter (:func:`pack_sync`), ``n`` signals, second-order low-pass + one frame:

* ``P`` (6): ``[b0, b1, b2, a0, a1, a2]`` (Tustin, ``a0 == 1``).
* ``S`` (3 n + 1): ``[z0(n), z1(n), prev(n), has_prev]``.
"""

from __future__ import annotations

import math

import numpy as np

from ..jit import kernel

NNAS_P_STRIDE = 3
NNAS_S_STRIDE = 19
SYNC_P_SIZE = 6


# -------------------------------------------------------------------------------- NNAS bank
def pack_nnas(bank) -> tuple[np.ndarray, np.ndarray]:
    """``(P, S)`` of a core :class:`~aftc_flight.core.NNASBank` whose channels are all m = n = 1.

    Raises ``ValueError`` for a bank with another (m, n) or forced onto the general path.
    """
    nc = bank.n_channels
    if not all(bank._fast):
        raise ValueError("pack_nnas: only m = n = 1 channels on the fast path have a compiled kernel")
    p = np.empty(NNAS_P_STRIDE * nc)
    s = np.empty(NNAS_S_STRIDE * nc)
    for i in range(nc):
        p[3 * i:3 * i + 3] = (bank._eta[i], bank._floor[i], 1.0 if bank._raise[i] else 0.0)
        s[19 * i:19 * i + 18] = [float(v) for v in bank._ch[i]]
        s[19 * i + 18] = float(bank._rejected[i])
    return p, s


@kernel
def nnas_channel_update(s, o, r, eta, r_floor):
    r"""One m = n = 1 NNAS sample on the state ``s[o:o+18]``; returns ``M(k+1)`` or NaN (rejected).

    Seed eqs. (3.3)–(3.6) (network, :math:`\sigma(x) = \tanh(x/2)`), (3.12) (gradient H at θ(k−1)),
    (3.11) (noise variance :math:`R(k) = R(k-1) + (e^2 - R(k-1))/k`), (3.10) (EKF gain and update with
    the floor :math:`\bar R = \max(R, r_{floor})` and process noise Q), (3.22) (prediction
    :math:`M(k+1) = W\sigma(V_1 M(k) + V_2 e(k))`). The same arithmetic in the same order as the core's
    ``_fast_update``; a non-finite result leaves the state untouched (the core's hold rule).
    """
    w = s[o]
    v1 = s[o + 1]
    v2 = s[o + 2]
    p00 = s[o + 3]
    p01 = s[o + 4]
    p02 = s[o + 5]
    p11 = s[o + 6]
    p12 = s[o + 7]
    p22 = s[o + 8]
    R = s[o + 9]
    k = s[o + 10]
    q0 = s[o + 13]
    q1 = s[o + 14]
    q2 = s[o + 15]
    Mc = s[o + 16]
    sc = s[o + 17]
    mp = s[o + 11]
    ep = s[o + 12]
    e = r - Mc
    wds = w * (0.5 * (1.0 - sc * sc))
    h1 = wds * mp                              # (3.12) at θ(k-1), h0 = σ(Z(k)) = sc
    h2 = wds * ep
    k += 1.0
    R = R + (e * e - R) / k                    # (3.11)
    Rb = R if R > r_floor else r_floor
    a0 = p00 * sc + p01 * h1 + p02 * h2        # P H
    a1 = p01 * sc + p11 * h1 + p12 * h2
    a2 = p02 * sc + p12 * h1 + p22 * h2
    inv = 1.0 / ((sc * a0 + h1 * a1 + h2 * a2) + Rb)
    g = eta * e * inv                          # (3.10)
    nw = w + g * a0
    nv1 = v1 + g * a1
    nv2 = v2 + g * a2
    b0 = a0 * inv
    b1 = a1 * inv
    b2 = a2 * inv
    n00 = p00 - a0 * b0 + q0
    n01 = p01 - a0 * b1
    n02 = p02 - a0 * b2
    n11 = p11 - a1 * b1 + q1
    n12 = p12 - a1 * b2
    n22 = p22 - a2 * b2 + q2
    sn = math.tanh(0.5 * (nv1 * Mc + nv2 * e))  # (3.6), (3.4) for k+1
    Mn = nw * sn                                # (3.22)
    if not math.isfinite(Mn + nw + nv1 + nv2 + n00 + n01 + n02 + n11 + n12 + n22 + R):
        return math.nan
    s[o] = nw
    s[o + 1] = nv1
    s[o + 2] = nv2
    s[o + 3] = n00
    s[o + 4] = n01
    s[o + 5] = n02
    s[o + 6] = n11
    s[o + 7] = n12
    s[o + 8] = n22
    s[o + 9] = R
    s[o + 10] = k
    s[o + 11] = Mc
    s[o + 12] = e
    s[o + 16] = Mn
    s[o + 17] = sn
    return Mn


@kernel
def nnas_bank_step(P, S, r, est_out):
    """:meth:`NNASBank.step_estimates` for m = n = 1 channels: writes ``M(k+1)`` per channel to ``est_out``.

    Seed eqs. (3.3)–(3.26) per channel (:func:`nnas_channel_update`). A non-finite residual or result
    holds the channel (estimate = previous ``M``, rejected counter + 1), exactly as the core does.

    Returns
    -------
    int
        0, or ``i + 1`` when channel ``i`` is configured ``nonfinite="raise"`` and got a non-finite
        sample (the caller raises the core's ValueError; the state is then as the core leaves it).
    """
    nc = r.shape[0]
    for i in range(nc):
        o = NNAS_S_STRIDE * i
        ri = r[i]
        out = math.nan
        if math.isfinite(ri):
            out = nnas_channel_update(S, o, ri, P[NNAS_P_STRIDE * i], P[NNAS_P_STRIDE * i + 1])
        if math.isnan(out):
            if P[NNAS_P_STRIDE * i + 2] != 0.0:
                return i + 1
            S[o + 18] += 1.0
            out = S[o + 16]
        est_out[i] = out
    return 0


# -------------------------------------------------------------------------------- detector
def pack_detector(det) -> tuple[np.ndarray, np.ndarray]:
    """``(P, S)`` of a core :class:`~aftc_flight.core.Detector` (its current alarm/count state)."""
    p = np.concatenate([np.asarray(det._th, dtype=float), np.asarray(det._cl, dtype=float),
                        np.asarray(det._need, dtype=float)])
    s = np.concatenate([np.asarray(det._alarm, dtype=float), np.asarray(det._count, dtype=float),
                        np.asarray(det._run_start, dtype=float)])
    return p, s


@kernel
def detector_step(P, S, t_s, x, alarms_out):
    """:meth:`aftc_flight.core.Detector.step`: threshold with persistence and hysteresis.

    A channel alarms when ``|x| > threshold`` has held for ``need`` consecutive samples and clears when
    ``|x| < clear_fraction * threshold`` has held as long (the core's rule; the seed gives none). The
    onset time (first sample of the run that raised the alarm) is kept in ``S`` (run start).
    ``alarms_out[i]`` = 1.0/0.0 after the sample.

    Returns
    -------
    int
        0, or ``i + 1`` when ``x[i]`` is not finite (the core raises ValueError there; channels before
        ``i`` are already updated, as in the core).
    """
    n = x.shape[0]
    for i in range(n):
        v = x[i]
        if not math.isfinite(v):
            return i + 1
        a = abs(v)
        if S[i] == 0.0:
            if a > P[i]:
                if S[n + i] == 0.0:
                    S[2 * n + i] = t_s
                S[n + i] += 1.0
                if S[n + i] >= P[2 * n + i]:
                    S[i] = 1.0
                    S[n + i] = 0.0
            elif S[n + i] != 0.0:
                S[n + i] = 0.0
        else:
            if a < P[n + i]:
                S[n + i] += 1.0
                if S[n + i] >= P[2 * n + i]:
                    S[i] = 0.0
                    S[n + i] = 0.0
            elif S[n + i] != 0.0:
                S[n + i] = 0.0
    for i in range(n):
        alarms_out[i] = S[i]
    return 0


# -------------------------------------------------------------------------------- fault analyzer
def pack_analyzer(an) -> tuple[np.ndarray, np.ndarray]:
    """``(P, S)`` of a core :class:`~aftc_flight.core.analyzer.FaultAnalyzer` (current state)."""
    p = np.concatenate([np.asarray(an.tolerance, dtype=float), [float(an._need)]])
    s = np.concatenate([np.asarray(an._count, dtype=float), np.asarray(an._since, dtype=float),
                        np.asarray(an._failed, dtype=float)])
    return p, s


@kernel
def analyzer_step(P, S, t_s, alarms, rho, newly_out):
    """:meth:`~aftc_flight.core.analyzer.FaultAnalyzer.step`, seed Algorithm 1 (sec. 5.4.3), generalised.

    A channel is suspected while alarmed and ``|ρ| >= tolerance`` (ρ = û − u_nom, the remaining fault);
    suspicion held for more than ``need`` samples declares it failed, once, for good. ``newly_out[i]`` =
    1.0 for the channels declared at this sample (the core's ``on_failure`` calls, in channel order),
    else 0.0.

    Returns
    -------
    int
        0, or ``i + 1`` for a non-finite ρ on a channel not yet failed (the core raises ValueError).
    """
    n = rho.shape[0]
    for i in range(n):
        newly_out[i] = 0.0
    for i in range(n):
        if S[2 * n + i] != 0.0:
            continue
        r = rho[i]
        if not math.isfinite(r):
            return i + 1
        if alarms[i] != 0.0 and abs(r) >= P[i]:
            if S[i] == 0.0:
                S[n + i] = t_s
            S[i] += 1.0
            if S[i] > P[n]:
                S[2 * n + i] = 1.0
                newly_out[i] = 1.0
        else:
            S[i] = 0.0
    return 0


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
