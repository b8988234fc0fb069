r"""Compiled control allocation: the numba twin of :mod:`aftc_flight.controllers.allocation`.

The Python :class:`~aftc_flight.controllers.allocation.Allocator` is the reference; every function
here performs the same steps (ganged inversion of seed eq. (4.23) with channel-limit redistribution,
``to_surfaces`` clipping, the re-ganged inversion with failed surfaces as known offsets, the
axis-prioritised bounded least squares :func:`priority_wls`, frozen commands of declared surfaces).
3×3 inverses are the same adjugate formula; the pseudo-inverse of the (positive semidefinite)
:math:`BW^{-1}B^T` is taken by Jacobi eigen-decomposition (:func:`pinv_psd`) and least squares by
Householder QR (:func:`lstsq_qr`) instead of numpy's LAPACK SVD-based routines: the same answers
to rounding for these tiny systems (both backward stable: they differ by a few eps × the condition
number, tested), no LAPACK exception on non-finite input, and a shorter cold compile (numba's
``np.linalg.lstsq`` alone takes ~12 s to compile; the NDI kernels' cold compile went from 18.8 to
15.1 s CPU).

Parameters ``PA`` (flat float64, ``N_PALLOC``):

============  =====  ============================================================
``PA_T``      0      ganging T (6×3, row-major): channel (δa, δe, δr) → surfaces
``PA_LO``     18     surface lower limits u_min (rad, 6)
``PA_HI``     24     surface upper limits u_max (rad, 6)
``PA_CHLIM``  30     channel limits (rad, 3): tightest surface limit per channel
``PA_WINV``   33     inverse surface weights of the per-surface mode (6)
``PA_AXW``    39     axis weights roll, pitch, yaw of :func:`priority_wls` (3)
``PA_REG``    42     λ of :func:`priority_wls`
============  =====  ============================================================

State ``SA`` (flat float64, ``N_SALLOC``), what ``Allocator.declare_failed`` / ``reset`` change:

===============  =====  =====================================================================
``SA_FAILED``    0      1.0 if surface j is declared failed (6)
``SA_HASPOS``    6      1.0 if it is accounted at a given position, 0.0 = at its measured one (6)
``SA_FPOS``      12     that position (rad, 6)
``SA_HOLD``      18     1.0 if its command is frozen (6)
``SA_HCMD``      24     the frozen command (rad, 6)
``SA_WORK``      30     scratch of :func:`reganged` (``N_SAWORK`` = 69; not state, overwritten)
===============  =====  =====================================================================

``N_SALLOC`` = 99.

Hot path without reference counting: the functions used on every step (``ganged_virtual``,
``to_surfaces``, ``allocate`` while nothing is declared failed or while the re-ganged inversion
applies after a declaration, the 3×3 helpers, ``declare_failed``, ``reconfigured``) allocate nothing
and are compiled with ``_nrt=False``; the saturated paths (``_ganged_redistribute``,
``_allocate_priority`` and the solvers) allocate their temporaries and run with numba's runtime
(``_nrt=True`` set explicitly: numba otherwise inherits the caller's flag).

Non-finite matrices: where numpy's SVD would raise ``LinAlgError`` (a NaN effectiveness matrix,
i.e. a NaN dynamic pressure) these kernels return NaN surface commands instead (the loop reports a
non-finite controller output).
"""

from __future__ import annotations

import math

import numpy as np

from ..jit import kernel
from .layout import N_SURF

PA_T = 0
PA_LO = 18
PA_HI = 24
PA_CHLIM = 30
PA_WINV = 33
PA_AXW = 39
PA_REG = 42
N_PALLOC = 43

SA_FAILED = 0
SA_HASPOS = 6
SA_FPOS = 12
SA_HOLD = 18
SA_HCMD = 24
SA_WORK = 30      # scratch of reganged (not state)
_RW_T, _RW_UF, _RW_BT, _RW_RHS, _RW_V, _RW_U = 0, 18, 24, 33, 36, 39
# reganged_redistribute: copies of B T' and of the right-hand side (the solve overwrites them),
# channel bounds, free flags, residual
_RW_G, _RW_R, _RW_LO, _RW_HI, _RW_FREE, _RW_RES = 45, 54, 57, 60, 63, 66
N_SAWORK = _RW_RES + 3
N_SALLOC = SA_WORK + N_SAWORK

_LIM_TOL = 1e-12   # tolerance on a limit violation, as in allocation.py
_PINV_RCOND = 1e-9  # rcond of weighted_pinv


def alloc_params(config, ganging: np.ndarray, channel_limits_rad: np.ndarray) -> np.ndarray:
    """``PA`` of an :class:`~aftc_flight.controllers.allocation.AllocatorConfig` (its ganging T and
    channel limits given, as :class:`~aftc_flight.controllers.allocation.Allocator` computes them)."""
    n = len(config.surfaces)
    if n != N_SURF:
        raise ValueError(f"compiled allocator needs {N_SURF} surfaces, got {n}")
    pa = np.zeros(N_PALLOC)
    pa[PA_T:PA_T + 18] = np.asarray(ganging, dtype=float).ravel()
    pa[PA_LO:PA_LO + 6] = np.asarray(config.u_min_rad, dtype=float)
    pa[PA_HI:PA_HI + 6] = np.asarray(config.u_max_rad, dtype=float)
    pa[PA_CHLIM:PA_CHLIM + 3] = np.asarray(channel_limits_rad, dtype=float)
    pa[PA_WINV:PA_WINV + 6] = np.asarray(config.w_inv, dtype=float)
    pa[PA_AXW:PA_AXW + 3] = np.asarray(config.axis_weights, dtype=float)
    pa[PA_REG] = float(config.reg_rad2)
    return pa


def pack_alloc(allocator) -> tuple[np.ndarray, np.ndarray]:
    """Copies ``(PA, SA)`` of an :class:`~aftc_flight.controllers.allocation.Allocator` in its current state."""
    return allocator.PA.copy(), allocator.SA.copy()


# ------------------------------------------------------------------ small helpers
@kernel(_nrt=False)
def clip_float(y, lo, hi):
    """``np.minimum(np.maximum(y, lo), hi)`` with numpy's NaN propagation (``filters.clip_float``)."""
    if y >= lo:
        m = y
    elif y < lo:
        m = lo
    else:
        m = math.nan
    if m <= hi:
        return m
    if m > hi:
        return hi
    return math.nan


@kernel(_nrt=False)
def _inv3_t(a00, a01, a02, a10, a11, a12, a20, a21, a22):
    """Adjugate inverse of ``allocation.inv3`` on scalars: ``(ok, (9 entries row-major))``."""
    c00 = a11 * a22 - a12 * a21
    c10 = a12 * a20 - a10 * a22
    c20 = a10 * a21 - a11 * a20
    det = a00 * c00 + a01 * c10 + a02 * c20
    if det == 0.0:
        z = 0.0
        return False, (z, z, z, z, z, z, z, z, z)
    d = 1.0 / det
    return True, (c00 * d, (a02 * a21 - a01 * a22) * d, (a01 * a12 - a02 * a11) * d,
                  c10 * d, (a00 * a22 - a02 * a20) * d, (a02 * a10 - a00 * a12) * d,
                  c20 * d, (a01 * a20 - a00 * a21) * d, (a00 * a11 - a01 * a10) * d)


@kernel(_nrt=False)
def inv3(a, out):
    r"""Inverse of a 3×3 matrix by its adjugate, :math:`A^{-1} = \mathrm{adj}(A)/\det A` (``allocation.inv3``).

    The per-step :math:`g_{in}^{-1}` of seed eqs. (4.20), (4.23). Writes ``out`` (3×3) and returns
    True; returns False (``out`` untouched) when the determinant is exactly 0, where the Python
    function raises ``LinAlgError``.
    """
    ok, g = _inv3_t(a[0, 0], a[0, 1], a[0, 2], a[1, 0], a[1, 1], a[1, 2], a[2, 0], a[2, 1], a[2, 2])
    if ok:
        for k in range(9):
            out[k // 3, k % 3] = g[k]
    return ok


@kernel(_nrt=False)
def mul3(m, v, out):
    """3×3 matrix times 3-vector into ``out`` (``allocation.mul3``)."""
    v0 = v[0]
    v1 = v[1]
    v2 = v[2]
    out[0] = m[0, 0] * v0 + m[0, 1] * v1 + m[0, 2] * v2
    out[1] = m[1, 0] * v0 + m[1, 1] * v1 + m[1, 2] * v2
    out[2] = m[2, 0] * v0 + m[2, 1] * v1 + m[2, 2] * v2


@kernel(_nrt=True)
def _matvec(a, x):
    """a @ x for a 2-D ``a`` and 1-D ``x`` (plain loops, left-to-right sums)."""
    k, n = a.shape
    y = np.zeros(k)
    for i in range(k):
        s = 0.0
        for j in range(n):
            s += a[i, j] * x[j]
        y[i] = s
    return y


@kernel(_nrt=True)
def _all_finite2(a):
    for i in range(a.shape[0]):
        for j in range(a.shape[1]):
            if not math.isfinite(a[i, j]):
                return False
    return True


@kernel(_nrt=True)
def ganging_of(pa):
    """The ganging matrix T (6×3) as a new array."""
    t = np.empty((N_SURF, 3))
    for i in range(N_SURF):
        for j in range(3):
            t[i, j] = pa[PA_T + 3 * i + j]
    return t


@kernel(_nrt=False)
def _gin_entry(pa, b, i, j):
    s = 0.0
    for k in range(N_SURF):
        s += b[i, k] * pa[PA_T + 3 * k + j]
    return s


@kernel(_nrt=False)
def ganged_gin(pa, b, out):
    r""":math:`g_{in} = B T` (3×3), the seed's ganged control matrix of eq. (4.18), into ``out``."""
    for i in range(3):
        for j in range(3):
            out[i, j] = _gin_entry(pa, b, i, j)


# ------------------------------------------------------------------ small dense linear algebra
# Own implementations instead of numba's np.linalg (LAPACK through scipy): the same answers to
# rounding for these tiny systems, and ~15 s less numba compile time for every kernel that allocates.
_EPS = 2.220446049250313e-16


@kernel(_nrt=True)
def sym_eig(a):
    """Eigen-decomposition of a small symmetric matrix by cyclic Jacobi rotations.

    Returns ``(lam, v)`` with ``a = v diag(lam) v^T`` (columns of v orthonormal). Jacobi gives the
    eigenvalues to high relative accuracy (Demmel & Veselić 1992), as LAPACK's SVD does for the
    positive semidefinite matrices used here.
    """
    n = a.shape[0]
    m = a.copy()
    v = np.eye(n)
    for _ in range(60):
        rotated = False
        for pi in range(n - 1):
            for q in range(pi + 1, n):
                apq = m[pi, q]
                # negligible against the diagonal (relative criterion of Demmel & Veselic): skip
                if abs(apq) <= 1e-300 or abs(apq) <= _EPS * math.sqrt(abs(m[pi, pi]) * abs(m[q, q])):
                    continue
                rotated = True
                theta = (m[q, q] - m[pi, pi]) / (2.0 * apq)
                t = (1.0 if theta >= 0.0 else -1.0) / (abs(theta) + math.sqrt(theta * theta + 1.0))
                c = 1.0 / math.sqrt(t * t + 1.0)
                sn = t * c
                for k in range(n):  # columns pi, q of m <- m J
                    mkp = m[k, pi]
                    mkq = m[k, q]
                    m[k, pi] = c * mkp - sn * mkq
                    m[k, q] = sn * mkp + c * mkq
                for k in range(n):  # rows pi, q of m <- J^T m
                    mpk = m[pi, k]
                    mqk = m[q, k]
                    m[pi, k] = c * mpk - sn * mqk
                    m[q, k] = sn * mpk + c * mqk
                for k in range(n):
                    vkp = v[k, pi]
                    vkq = v[k, q]
                    v[k, pi] = c * vkp - sn * vkq
                    v[k, q] = sn * vkp + c * vkq
                m[pi, q] = 0.0
                m[q, pi] = 0.0
        if not rotated:
            break
    lam = np.empty(n)
    for i in range(n):
        lam[i] = m[i, i]
    return lam, v


@kernel(_nrt=True)
def pinv_psd(g, rcond):
    r"""Pseudo-inverse of a symmetric positive semidefinite matrix, as ``numpy.linalg.pinv(g, rcond)``.

    :math:`G^{+} = V\,\mathrm{diag}(1/\lambda_i)\,V^T` over the eigenvalues above
    ``rcond`` × the largest (for such a matrix its singular values are its eigenvalues).
    """
    n = g.shape[0]
    lam, v = sym_eig(g)
    top = 0.0
    for i in range(n):
        top = max(top, abs(lam[i]))
    cut = rcond * top
    out = np.zeros((n, n))
    for k in range(n):
        if abs(lam[k]) > cut:
            inv = 1.0 / abs(lam[k])
            for i in range(n):
                for j in range(n):
                    out[i, j] += v[i, k] * inv * v[j, k]
    return out


@kernel(_nrt=True)
def lstsq_qr(a, y):
    r"""Least-squares solution of :math:`\min\|a x - y\|` for a full-column-rank ``a`` (m ≥ n), by
    Householder QR (as ``numpy.linalg.lstsq`` to rounding in that case).

    Returns ``(ok, x)``; ``ok`` False when ``a`` is rank-deficient (a zero pivot of R) or m < n.
    """
    m, n = a.shape
    x = np.zeros(n)
    if m < n:
        return False, x
    r = a.copy()
    z = y.copy()
    for k in range(n):
        nrm = 0.0
        for i in range(k, m):
            nrm += r[i, k] * r[i, k]
        nrm = math.sqrt(nrm)
        if nrm == 0.0:
            return False, x
        alpha = -nrm if r[k, k] >= 0.0 else nrm
        vk = np.zeros(m)
        for i in range(k, m):
            vk[i] = r[i, k]
        vk[k] -= alpha
        vn = 0.0
        for i in range(k, m):
            vn += vk[i] * vk[i]
        if vn > 0.0:
            for j in range(k, n):
                d = 0.0
                for i in range(k, m):
                    d += vk[i] * r[i, j]
                f = 2.0 * d / vn
                for i in range(k, m):
                    r[i, j] -= f * vk[i]
            d = 0.0
            for i in range(k, m):
                d += vk[i] * z[i]
            f = 2.0 * d / vn
            for i in range(k, m):
                z[i] -= f * vk[i]
    big = 0.0
    for k in range(n):
        big = max(big, abs(r[k, k]))
    for k in range(n):
        if abs(r[k, k]) <= _EPS * max(m, n) * big:
            return False, x
    for i in range(n - 1, -1, -1):
        sacc = z[i]
        for j in range(i + 1, n):
            sacc -= r[i, j] * x[j]
        x[i] = sacc / r[i, i]
    return True, x


@kernel(_nrt=True)
def lstsq_min_norm(a, y):
    r"""Minimum-norm least squares :math:`a^{+} y` for any ``a``: QR when ``a`` has full column rank,
    else :math:`a^T (a a^T)^{+} y` (the rank-deficient case, cutoff ``eps·max(m, n)`` of the
    largest eigenvalue of :math:`a a^T`, i.e. numpy's default ``rcond`` on its square)."""
    ok, x = lstsq_qr(a, y)
    if ok:
        return x
    m, n = a.shape
    g = np.zeros((m, m))
    for i in range(m):
        for j in range(m):
            sacc = 0.0
            for k in range(n):
                sacc += a[i, k] * a[j, k]
            g[i, j] = sacc
    rc = _EPS * max(m, n)
    gp = pinv_psd(g, rc * rc)
    w = _matvec(gp, y)
    for k in range(n):
        sacc = 0.0
        for i in range(m):
            sacc += a[i, k] * w[i]
        x[k] = sacc
    return x


# ------------------------------------------------------------------ solvers
@kernel(_nrt=True)
def weighted_pinv(b, w_inv):
    r"""Weighted minimum-norm right inverse :math:`W^{-1}B^T(BW^{-1}B^T)^{+}` (``allocation.weighted_pinv``).

    Returns an (n, k) array; NaN-filled when ``b`` is not finite (numpy's SVD raises there).
    """
    k, n = b.shape
    bw = np.empty((k, n))
    for i in range(k):
        for j in range(n):
            bw[i, j] = b[i, j] * w_inv[j]
    g = np.zeros((k, k))
    for i in range(k):
        for j in range(k):
            s = 0.0
            for m in range(n):
                s += bw[i, m] * b[j, m]
            g[i, j] = s
    out = np.empty((n, k))
    if not _all_finite2(g):
        out[:, :] = math.nan
        return out
    gp = pinv_psd(g, _PINV_RCOND)
    for i in range(n):
        for j in range(k):
            s = 0.0
            for m in range(k):
                s += bw[m, i] * gp[m, j]
            out[i, j] = s
    return out


@kernel(_nrt=True)
def redistributed_pinv(b, nu, u_min, u_max, w_inv, u_pref, u_out):
    r"""Redistributed weighted pseudo-inverse with position limits (``allocation.redistributed_pinv``).

    Minimises :math:`\|W^{1/2}(u-u_p)\|` s.t. :math:`Bu=\nu` on the free surfaces, clipping and
    freezing the saturated ones one pass at a time (Virnig & Bodden 1994). ``u_pref``: preferred
    position (pass zeros for the Python default None). Writes ``u_out`` (n,).
    """
    k, n = b.shape
    u = np.empty(n)
    for i in range(n):
        u[i] = clip_float(u_pref[i], u_min[i], u_max[i])
    free = np.empty(n, dtype=np.bool_)
    for i in range(n):
        free[i] = w_inv[i] > 0.0
    for _ in range(n):
        nf = 0
        for i in range(n):
            if free[i]:
                nf += 1
        if nf == 0:
            break
        bu = _matvec(b, u)
        resid = np.empty(k)
        for i in range(k):
            resid[i] = nu[i] - bu[i]
        bf = np.empty((k, nf))
        wf = np.empty(nf)
        c = 0
        for j in range(n):
            if free[j]:
                for i in range(k):
                    bf[i, c] = b[i, j]
                wf[c] = w_inv[j]
                c += 1
        du = _matvec(weighted_pinv(bf, wf), resid)
        cand = u.copy()
        c = 0
        for j in range(n):
            if free[j]:
                cand[j] = u[j] + du[c]
                c += 1
        anyover = False
        over = np.empty(n, dtype=np.bool_)
        for j in range(n):
            over[j] = (cand[j] > u_max[j] + _LIM_TOL) or (cand[j] < u_min[j] - _LIM_TOL)
            anyover = anyover or over[j]
        if not anyover:
            u = cand
            break
        for j in range(n):
            u[j] = clip_float(cand[j], u_min[j], u_max[j])
            free[j] = free[j] and not over[j]
    for j in range(n):
        u_out[j] = u[j]


@kernel(_nrt=True)
def priority_wls(b, nu, u_min, u_max, w_axis, lam, free_in, u_pref, u_out):
    r"""Bounded, axis-weighted regularised least squares (``allocation.priority_wls``).

    .. math:: \min_u \|W_\nu (B u - \nu)\|^2 + \lambda \|u - u_p\|^2, \quad u_{min} \le u \le u_{max}

    over the ``free_in`` surfaces (bool array; the others stay at ``u_pref``), with the same
    clip-and-freeze active set. Writes ``u_out``.
    """
    k, n = b.shape
    u = np.empty(n)
    for i in range(n):
        u[i] = clip_float(u_pref[i], u_min[i], u_max[i])
    free = free_in.copy()
    sl = math.sqrt(lam)
    for _ in range(n):
        nf = 0
        for i in range(n):
            if free[i]:
                nf += 1
        if nf == 0:
            break
        bu = _matvec(b, u)
        a = np.zeros((k + nf, nf))
        rhs = np.zeros(k + nf)
        c = 0
        for j in range(n):
            if free[j]:
                for i in range(k):
                    a[i, c] = w_axis[i] * b[i, j]
                a[k + c, c] = sl
                c += 1
        for i in range(k):
            rhs[i] = w_axis[i] * (nu[i] - bu[i])
        if not (_all_finite2(a) and np.all(np.isfinite(rhs))):
            for j in range(n):
                u_out[j] = math.nan
            return
        du = lstsq_min_norm(a, rhs)
        cand = u.copy()
        c = 0
        for j in range(n):
            if free[j]:
                cand[j] = u[j] + du[c]
                c += 1
        anyover = False
        over = np.empty(n, dtype=np.bool_)
        for j in range(n):
            over[j] = (cand[j] > u_max[j] + _LIM_TOL) or (cand[j] < u_min[j] - _LIM_TOL)
            anyover = anyover or over[j]
        if not anyover:
            for j in range(n):
                u_out[j] = cand[j]
            return
        for j in range(n):
            u[j] = clip_float(cand[j], u_min[j], u_max[j])
            free[j] = free[j] and not over[j]
    for j in range(n):
        u_out[j] = u[j]


# ------------------------------------------------------------------ the Allocator's methods
@kernel(_nrt=False)
def _ganged_tail(pa, b, nu, ok, gi, v_out):
    """Rest of ``Allocator.ganged_virtual`` once g_in^-1 is known (``ok`` False: singular)."""
    if ok:
        v0 = nu[0]
        v1 = nu[1]
        v2 = nu[2]
        x0 = gi[0] * v0 + gi[1] * v1 + gi[2] * v2
        x1 = gi[3] * v0 + gi[4] * v1 + gi[5] * v2
        x2 = gi[6] * v0 + gi[7] * v1 + gi[8] * v2
        v_out[0] = x0
        v_out[1] = x1
        v_out[2] = x2
        if abs(x0) <= pa[PA_CHLIM] and abs(x1) <= pa[PA_CHLIM + 1] and abs(x2) <= pa[PA_CHLIM + 2]:
            return
    _ganged_redistribute(pa, b, nu, v_out)


@kernel(_nrt=True)
def _ganged_redistribute(pa, b, nu, v_out):
    """A channel saturates (or g_in is singular): redistribute within the channel limits."""
    g_in = np.empty((3, 3))
    ganged_gin(pa, b, g_in)
    lo = np.empty(3)
    hi = np.empty(3)
    for j in range(3):
        hi[j] = pa[PA_CHLIM + j]
        lo[j] = -hi[j]
    redistributed_pinv(g_in, nu, lo, hi, np.ones(3), np.zeros(3), v_out)


@kernel(_nrt=False)
def _ganged_auto(pa, b, nu, v_out):
    """``Allocator.ganged_virtual(b, nu)`` (g_in^-1 computed here)."""
    ok, gi = _inv3_t(_gin_entry(pa, b, 0, 0), _gin_entry(pa, b, 0, 1), _gin_entry(pa, b, 0, 2),
                     _gin_entry(pa, b, 1, 0), _gin_entry(pa, b, 1, 1), _gin_entry(pa, b, 1, 2),
                     _gin_entry(pa, b, 2, 0), _gin_entry(pa, b, 2, 1), _gin_entry(pa, b, 2, 2))
    _ganged_tail(pa, b, nu, ok, gi, v_out)


@kernel(_nrt=False)
def ganged_virtual(pa, b, nu, g_inv, inv_ok, v_out):
    r"""Channel deflections :math:`v = g_{in}^{-1}\nu` of seed eq. (4.23) within the channel limits
    (``Allocator.ganged_virtual``), redistributed when a channel saturates.

    Parameters
    ----------
    pa : ndarray (N_PALLOC,)
    b : ndarray (3, 6)
        Per-surface effectiveness.
    nu : ndarray (3,)
        Virtual control (rad/s²).
    g_inv : ndarray (3, 3)
        :math:`g_{in}^{-1}` already computed this step (read only when ``inv_ok``).
    inv_ok : bool
        False: compute it here (the Python ``g_in_inv=None``).
    v_out : ndarray (3,)
    """
    if inv_ok:
        gi = (g_inv[0, 0], g_inv[0, 1], g_inv[0, 2], g_inv[1, 0], g_inv[1, 1], g_inv[1, 2],
              g_inv[2, 0], g_inv[2, 1], g_inv[2, 2])
        _ganged_tail(pa, b, nu, True, gi, v_out)
    else:
        _ganged_auto(pa, b, nu, v_out)


@kernel(_nrt=False)
def to_surfaces(pa, v, u_out):
    r"""Surface deflections :math:`\mathrm{clip}(T v)` within the surface limits (``Allocator.to_surfaces``)."""
    v0 = v[0]
    v1 = v[1]
    v2 = v[2]
    for i in range(N_SURF):
        o = PA_T + 3 * i
        u_out[i] = clip_float(pa[o] * v0 + pa[o + 1] * v1 + pa[o + 2] * v2, pa[PA_LO + i], pa[PA_HI + i])


def failed_flags(sa) -> list[bool]:
    """Python side: which surfaces the state ``sa`` holds declared failed (``SA_FAILED``)."""
    return [bool(x) for x in sa[SA_FAILED:SA_FAILED + N_SURF]]


@kernel(_nrt=False)
def alloc_reset(sa):
    """``Allocator.reset``: no surface failed, no frozen command."""
    for i in range(sa.shape[0]):
        sa[i] = 0.0


@kernel(_nrt=False)
def declare_failed(sa, j, has_position, position_rad, has_command, command_rad):
    """``Allocator.declare_failed`` on surface index ``j``: drop it from the allocation, accounted at
    ``position_rad`` (``has_position``) or its measured position; its command frozen at
    ``command_rad`` when ``has_command`` (an earlier frozen command is kept otherwise)."""
    sa[SA_FAILED + j] = 1.0
    if has_position:
        sa[SA_HASPOS + j] = 1.0
        sa[SA_FPOS + j] = position_rad
    else:
        sa[SA_HASPOS + j] = 0.0
        sa[SA_FPOS + j] = 0.0
    if has_command:
        sa[SA_HOLD + j] = 1.0
        sa[SA_HCMD + j] = command_rad


@kernel(_nrt=False)
def readmit(sa, j):
    """``Allocator.readmit`` on surface index ``j``: back into the allocation, no held position or
    frozen command."""
    sa[SA_FAILED + j] = 0.0
    sa[SA_HASPOS + j] = 0.0
    sa[SA_FPOS + j] = 0.0
    sa[SA_HOLD + j] = 0.0
    sa[SA_HCMD + j] = 0.0


@kernel(_nrt=False)
def reconfigured(sa):
    """True once any surface is declared failed (``Allocator.reconfigured``)."""
    for j in range(N_SURF):
        if sa[SA_FAILED + j] != 0.0:
            return True
    return False


@kernel(_nrt=False)
def _frozen(sa, u):
    for j in range(N_SURF):
        if sa[SA_HOLD + j] != 0.0:
            u[j] = sa[SA_HCMD + j]


@kernel(_nrt=False)
def _held_position(sa, j, surf_pos_rad):
    return sa[SA_FPOS + j] if sa[SA_HASPOS + j] != 0.0 else surf_pos_rad[j]


@kernel(_nrt=False)
def _solve3(m, r, x):
    """Solve the 3×3 system ``m x = r`` by Gaussian elimination with partial pivoting (the order of
    LAPACK's getrf/getrs), in place: ``m`` and ``r`` are overwritten.

    Returns False on an exactly zero pivot (where ``numpy.linalg.solve`` raises)."""
    for c in range(3):
        p = c
        best = abs(m[c, c])
        for i in range(c + 1, 3):
            if abs(m[i, c]) > best:
                best = abs(m[i, c])
                p = i
        if m[p, c] == 0.0:
            return False
        if p != c:
            for j in range(3):
                tmp = m[c, j]
                m[c, j] = m[p, j]
                m[p, j] = tmp
            tmp = r[c]
            r[c] = r[p]
            r[p] = tmp
        for i in range(c + 1, 3):
            f = m[i, c] / m[c, c]
            for j in range(c + 1, 3):
                m[i, j] -= f * m[c, j]
            r[i] -= f * r[c]
    for i in range(2, -1, -1):
        s = r[i]
        for j in range(i + 1, 3):
            s -= m[i, j] * x[j]
        x[i] = s / m[i, i]
    return True


@kernel(_nrt=False)
def reganged_redistribute(pa, sa, g, rhs, v, off, t, lo, hi, free, res):
    r"""Clip-and-redistribute of the re-ganged inversion (``allocation.reganged_redistribute``, the same
    operations in the same order). ``v`` holds the unconstrained :math:`v + \mathrm{off}` on entry and the
    redistributed channel deflections on return; ``g`` = :math:`BT'`, ``rhs`` = :math:`\nu - Bu_f`.
    Returns False when a healthy surface is ganged to two channels."""
    for j in range(3):
        lo[j] = -np.inf
        hi[j] = np.inf
        free[j] = 1.0
    for i in range(N_SURF):
        if sa[SA_FAILED + i] != 0.0:
            continue
        nnz = 0
        jj = 0
        for j in range(3):
            if t[i, j] != 0.0:
                nnz += 1
                jj = j
        if nnz > 1:
            return False
        if nnz == 0:
            continue
        a = t[i, jj]
        bl = pa[PA_LO + i] / a
        bh = pa[PA_HI + i] / a
        if a < 0.0:
            tmp = bl
            bl = bh
            bh = tmp
        lo[jj] = max(lo[jj], bl)
        hi[jj] = min(hi[jj], bh)
    w0 = pa[PA_AXW] * pa[PA_AXW]
    w1 = pa[PA_AXW + 1] * pa[PA_AXW + 1]
    w2 = pa[PA_AXW + 2] * pa[PA_AXW + 2]
    for _ in range(3):
        changed = False
        for j in range(3):
            if free[j] != 0.0 and (v[j] > hi[j] + _LIM_TOL or v[j] < lo[j] - _LIM_TOL):
                v[j] = hi[j] if v[j] > hi[j] else lo[j]
                free[j] = 0.0
                changed = True
        if not changed:
            break
        nf = 0
        fa = -1
        fb = -1
        for j in range(3):
            if free[j] != 0.0:
                if nf == 0:
                    fa = j
                else:
                    fb = j
                nf += 1
        if nf == 0:
            break
        for k in range(3):
            acc = 0.0
            for j in range(3):
                acc += g[k, j] * (v[j] - off[j])
            res[k] = rhs[k] - acc
        if nf == 1:
            a = 0.0 + w0 * g[0, fa] * g[0, fa] + w1 * g[1, fa] * g[1, fa] + w2 * g[2, fa] * g[2, fa]
            if a == 0.0:
                break
            y = 0.0 + w0 * g[0, fa] * res[0] + w1 * g[1, fa] * res[1] + w2 * g[2, fa] * res[2]
            v[fa] += y / a
        else:
            a00 = 0.0 + w0 * g[0, fa] * g[0, fa] + w1 * g[1, fa] * g[1, fa] + w2 * g[2, fa] * g[2, fa]
            a01 = 0.0 + w0 * g[0, fa] * g[0, fb] + w1 * g[1, fa] * g[1, fb] + w2 * g[2, fa] * g[2, fb]
            a11 = 0.0 + w0 * g[0, fb] * g[0, fb] + w1 * g[1, fb] * g[1, fb] + w2 * g[2, fb] * g[2, fb]
            y0 = 0.0 + w0 * g[0, fa] * res[0] + w1 * g[1, fa] * res[1] + w2 * g[2, fa] * res[2]
            y1 = 0.0 + w0 * g[0, fb] * res[0] + w1 * g[1, fb] * res[1] + w2 * g[2, fb] * res[2]
            det = a00 * a11 - a01 * a01
            if det == 0.0:
                break
            v[fa] += (a11 * y0 - a01 * y1) / det
            v[fb] += (a00 * y1 - a01 * y0) / det
    for j in range(3):
        v[j] = min(max(v[j], lo[j]), hi[j])
    return True


@kernel(_nrt=False)
def reganged(pa, sa, b, nu, surf_pos_rad, off, u_out, ch_out):
    r"""The seed's ganged inversion (4.23) on the surfaces left (``Allocator._reganged``).

    Failed surfaces are held at their known positions :math:`u_f`; each channel's remaining
    surfaces take the whole channel deflection (ganging column rescaled), and
    :math:`v = (B T')^{-1}(\nu - B u_f)`, :math:`u = T'(v + \mathrm{off}) + u_f`; a healthy surface
    over a limit: :func:`reganged_redistribute`. Returns False (→ :func:`priority_wls`) when a channel
    has no surface left or the system is singular. Temporaries live in ``sa[SA_WORK:]`` (nothing allocated).
    """
    w = sa[SA_WORK:SA_WORK + N_SAWORK]
    t = w[_RW_T:_RW_T + 3 * N_SURF].reshape((N_SURF, 3))
    uf = w[_RW_UF:_RW_UF + N_SURF]
    bt = w[_RW_BT:_RW_BT + 9].reshape((3, 3))
    rhs = w[_RW_RHS:_RW_RHS + 3]
    v = w[_RW_V:_RW_V + 3]
    u = w[_RW_U:_RW_U + N_SURF]
    for i in range(N_SURF):
        for j in range(3):
            t[i, j] = pa[PA_T + 3 * i + j]
        uf[i] = 0.0
    for i in range(N_SURF):
        if sa[SA_FAILED + i] != 0.0:
            t[i, 0] = 0.0
            t[i, 1] = 0.0
            t[i, 2] = 0.0
            uf[i] = _held_position(sa, i, surf_pos_rad)
    for j in range(3):
        kept = 0.0
        full = 0.0
        for i in range(N_SURF):
            kept += abs(t[i, j])
            full += abs(pa[PA_T + 3 * i + j])
        if kept == 0.0:
            return False
        sc = full / kept
        for i in range(N_SURF):
            t[i, j] *= sc
    for i in range(3):
        for j in range(3):
            acc = 0.0
            for k in range(N_SURF):
                acc += b[i, k] * t[k, j]
            bt[i, j] = acc
    for i in range(3):
        acc = 0.0
        for k in range(N_SURF):
            acc += b[i, k] * uf[k]
        rhs[i] = nu[i] - acc
    g = w[_RW_G:_RW_G + 9].reshape((3, 3))
    r0 = w[_RW_R:_RW_R + 3]
    for i in range(3):
        r0[i] = rhs[i]
        for j in range(3):
            g[i, j] = bt[i, j]
    if not _solve3(bt, rhs, v):
        return False
    v0 = v[0] + off[0]
    v1 = v[1] + off[1]
    v2 = v[2] + off[2]
    for i in range(N_SURF):
        u[i] = (t[i, 0] * v0 + t[i, 1] * v1 + t[i, 2] * v2) + uf[i]
    over = False
    for i in range(N_SURF):
        if sa[SA_FAILED + i] == 0.0:
            # as np.any(u > hi + tol) or np.any(u < lo - tol): a NaN does not count as a violation
            if u[i] > pa[PA_HI + i] + _LIM_TOL or u[i] < pa[PA_LO + i] - _LIM_TOL:
                over = True
    if over:
        v[0] = v0
        v[1] = v1
        v[2] = v2
        if not reganged_redistribute(pa, sa, g, r0, v, off, t, w[_RW_LO:_RW_LO + 3], w[_RW_HI:_RW_HI + 3],
                                     w[_RW_FREE:_RW_FREE + 3], w[_RW_RES:_RW_RES + 3]):
            return False
        v0 = v[0]
        v1 = v[1]
        v2 = v[2]
        for i in range(N_SURF):
            u[i] = (t[i, 0] * v0 + t[i, 1] * v1 + t[i, 2] * v2) + uf[i]
    for i in range(N_SURF):
        u_out[i] = u[i]
    ch_out[0] = v0
    ch_out[1] = v1
    ch_out[2] = v2
    return True


@kernel(_nrt=False)
def allocate(pa, sa, b, nu, surf_pos_rad, off, u_out, ch_out):
    r"""Surface commands for the virtual control ``nu`` (``Allocator.allocate``).

    Ganged (seed eq. (4.23)) :math:`u = \mathrm{clip}(T(g_{in}^{-1}\nu + \mathrm{off}))` while no
    surface is declared failed; afterwards :func:`reganged`, else :func:`priority_wls` with the failed
    surfaces as known offsets, the channel offset added on the healthy surfaces, and the frozen
    commands of the declared surfaces.

    Parameters
    ----------
    pa, sa : ndarray
        Allocator parameters and state (module docstring).
    b : ndarray (3, 6)
    nu : ndarray (3,)
    surf_pos_rad : ndarray (6,)
        Measured surface positions.
    off : ndarray (3,)
        Channel offset (the compensation −M̂ of (4.29)); zeros for none.
    u_out : ndarray (6,)
        Written: surface commands.
    ch_out : ndarray (3,)
        Written: the allocated deflection in channel units.
    """
    if not reconfigured(sa):
        _ganged_auto(pa, b, nu, ch_out)
        for j in range(3):
            ch_out[j] = ch_out[j] + off[j]
        to_surfaces(pa, ch_out, u_out)
        return
    if reganged(pa, sa, b, nu, surf_pos_rad, off, u_out, ch_out):
        _frozen(sa, u_out)
        return
    _allocate_priority(pa, sa, b, nu, surf_pos_rad, off, u_out, ch_out)


@kernel(_nrt=True)
def _allocate_priority(pa, sa, b, nu, surf_pos_rad, off, u_out, ch_out):
    """:func:`allocate` when the re-ganged inversion does not apply: :func:`priority_wls` with the
    failed surfaces as offsets (allocates its temporaries)."""
    n = N_SURF
    w_inv = np.empty(n)
    pref = np.zeros(n)
    lo = np.empty(n)
    hi = np.empty(n)
    for i in range(n):
        w_inv[i] = pa[PA_WINV + i]
        if sa[SA_FAILED + i] != 0.0:
            w_inv[i] = 0.0
            pref[i] = _held_position(sa, i, surf_pos_rad)
    for i in range(n):
        lo[i] = pa[PA_LO + i]
        hi[i] = pa[PA_HI + i]
        if sa[SA_FAILED + i] != 0.0:
            # Python's builtin min/max: the first argument unless the second compares smaller/larger
            lo[i] = pref[i] if pref[i] < lo[i] else lo[i]
            hi[i] = pref[i] if pref[i] > hi[i] else hi[i]
    healthy = np.empty(n, dtype=np.bool_)
    for i in range(n):
        healthy[i] = w_inv[i] > 0.0
    axw = np.empty(3)
    for i in range(3):
        axw[i] = pa[PA_AXW + i]
    u = np.empty(n)
    priority_wls(b, nu, lo, hi, axw, pa[PA_REG], healthy, pref, u)
    t = ganging_of(pa)
    toff = _matvec(t, off)
    for i in range(n):
        uh = u[i] + toff[i] if healthy[i] else u[i]
        u_out[i] = clip_float(uh, lo[i], hi[i])
    if np.all(np.isfinite(u_out)):
        ch = lstsq_min_norm(t, u_out.copy())
        for j in range(3):
            ch_out[j] = ch[j]
    else:
        for j in range(3):
            ch_out[j] = math.nan
    _frozen(sa, u_out)
