"""Slow, obviously-correct references of the flight control laws, for the tests only.

The package has one implementation of each law: the numba kernels of ``aftc_flight.controllers``
(``ndi_kernel``, ``indi_kernel``, ``adaptive_kernel``), stepped by the controller classes compiled or
uncompiled. These references are written independently, in plain numpy on the seed's equations, and the
kernels are checked against them (``tests/fast/test_fast_ndi.py``, ``tests/fast/test_fast_baselines.py``,
``tests/flight/test_laws_alloc.py``):

* the two-loop NDI laws, seed eqs. (4.22)–(4.27) (:class:`NaiveNDI` and the pure functions below:
  ``inner_desired_accel`` (4.24), ``outer_desired_rates`` (4.26), ``g_out_matrix``/``g_out_inverse``
  (4.25), ``outer_f_terms`` (4.4)–(4.6), ``outer_ndi`` (4.27), ``inner_ndi_virtual`` (4.23));
* the control allocation: the seed's ganged inversion (4.23) with the redistributed pseudo-inverse
  and, after a declared failure, the re-ganged inversion and the axis-prioritised bounded least squares
  (:class:`NaiveAllocator`, ``redistributed_pinv``, ``priority_wls``, ``reganged_redistribute``,
  checked against ``controllers/alloc_kernel.py``);
* INDI (Sieberling, Chu & Mulder 2010, :class:`NaiveINDI`) and the adaptive FTC of the seed's ref. [178]
  (:class:`NaiveAdaptive`).
"""

from __future__ import annotations

import math

import numpy as np

from aftc_flight.controllers.allocation import AllocatorConfig
from aftc_flight.controllers.defaults import DEFAULT_ADAPTIVE, DEFAULT_GAINS, AdaptiveGains, FlightGains
from aftc_flight.controllers.filters import ActuatorModel, SyncFilter, clip_float
from aftc_flight.controllers.interface import ControlOutput, FlightCommand, Measured, OnboardModel
from aftc_flight.controllers import ndi_kernel as _nk

RAD2DEG = 180.0 / math.pi

# ------------------------------------------------------------------ control allocation (4.23)
def inv3(a) -> tuple[tuple[float, float, float], ...]:
    r"""Inverse of a 3×3 matrix (nested sequences of floats) by its adjugate, :math:`A^{-1} = \mathrm{adj}(A)/\det A`.

    The per-step form of the seed's :math:`g_{in}^{-1}` (4.20), (4.23): on plain floats, about ten
    times cheaper than ``numpy.linalg.solve`` for one 3×3 system, equal to it up to rounding for the
    well-conditioned :math:`g_{in}` (tested). Raises ``numpy.linalg.LinAlgError`` when the determinant
    is exactly 0 (a NaN matrix gives NaN entries, as LAPACK does).
    """
    (a00, a01, a02), (a10, a11, a12), (a20, a21, a22) = a
    c00 = a11 * a22 - a12 * a21
    c10 = a12 * a20 - a10 * a22
    c20 = a10 * a21 - a11 * a20
    det = a00 * c00 + a01 * c10 + a02 * c20
    if det == 0.0:
        raise np.linalg.LinAlgError("Singular matrix")
    d = 1.0 / det
    return ((c00 * d, (a02 * a21 - a01 * a22) * d, (a01 * a12 - a02 * a11) * d),
            (c10 * d, (a00 * a22 - a02 * a20) * d, (a02 * a10 - a00 * a12) * d),
            (c20 * d, (a01 * a20 - a00 * a21) * d, (a00 * a11 - a01 * a10) * d))


def mul3(m, v) -> list[float]:
    """3×3 matrix (nested sequences) times a 3-vector, on plain floats."""
    v0, v1, v2 = v[0], v[1], v[2]
    return [m[0][0] * v0 + m[0][1] * v1 + m[0][2] * v2,
            m[1][0] * v0 + m[1][1] * v1 + m[1][2] * v2,
            m[2][0] * v0 + m[2][1] * v1 + m[2][2] * v2]


def weighted_pinv(b: np.ndarray, w_inv: np.ndarray) -> np.ndarray:
    r"""Weighted minimum-norm right inverse :math:`W^{-1}B^T(BW^{-1}B^T)^{+}`.

    Parameters
    ----------
    b : ndarray (k, n)
    w_inv : ndarray (n,)
        Inverse weights (larger = the surface is used more).
    """
    bw = b * w_inv  # B W^-1
    return bw.T @ np.linalg.pinv(bw @ b.T, rcond=1e-9)


def redistributed_pinv(b: np.ndarray, nu: np.ndarray, u_min: np.ndarray, u_max: np.ndarray,
                       w_inv: np.ndarray, u_pref: np.ndarray | None = None,
                       max_iter: int | None = None) -> tuple[np.ndarray, np.ndarray]:
    r"""Redistributed weighted pseudo-inverse allocation with position limits.

    Minimises :math:`\|W^{1/2}(u - u_p)\|` subject to :math:`Bu = \nu` on the free surfaces, clipping
    and freezing saturated surfaces one pass at a time.

    Parameters
    ----------
    b : ndarray (k, n)
        Effectiveness of the effectors.
    nu : ndarray (k,)
        Virtual-control demand.
    u_min, u_max : ndarray (n,)
        Position limits (rad).
    w_inv : ndarray (n,)
        Inverse weights; an entry 0 removes an effector from the solution (held at ``u_pref``).
    u_pref : ndarray (n,), optional
        Preferred position (default 0).

    Returns
    -------
    u : ndarray (n,)
        Allocated positions, within limits.
    nu_achieved : ndarray (k,)
        :math:`B u`; differs from ``nu`` only when the demand is not attainable.
    """
    n = b.shape[1]
    u = np.zeros(n) if u_pref is None else np.array(u_pref, dtype=float)
    u = np.clip(u, u_min, u_max)
    free = np.asarray(w_inv) > 0.0
    for _ in range(max_iter or n):
        if not free.any():
            break
        resid = nu - b @ u
        bf = b[:, free]
        du = weighted_pinv(bf, w_inv[free]) @ resid
        cand = u.copy()
        cand[free] = u[free] + du
        over = (cand > u_max + 1e-12) | (cand < u_min - 1e-12)
        if not over.any():
            u = cand
            break
        # scale the step to the first limit hit is the classic daisy-free RPI variant: clip all
        # violators, freeze them, redistribute the rest of the demand to the others.
        u = np.clip(cand, u_min, u_max)
        free = free & ~over
    return u, b @ u


def priority_wls(b: np.ndarray, nu: np.ndarray, u_min: np.ndarray, u_max: np.ndarray,
                 w_axis: np.ndarray, lam: float, free: np.ndarray, u_pref: np.ndarray,
                 max_iter: int | None = None) -> np.ndarray:
    r"""Bounded, axis-weighted regularised least squares allocation (used after a surface failure).

    .. math:: \min_u \|W_\nu (B u - \nu)\|^2 + \lambda \|u - u_p\|^2, \quad u_{min} \le u \le u_{max}

    over the ``free`` surfaces (the others stay at ``u_pref``), by the same clip-and-freeze active set as
    :func:`redistributed_pinv`. When the remaining surfaces cannot give every axis (a failed rudder
    leaves no useful yaw authority), :math:`W_\nu` says which axes matter most, and :math:`\lambda`
    stops the solver from spending large deflections on a nearly singular direction.
    """
    u = np.clip(np.array(u_pref, dtype=float), u_min, u_max)
    free = np.asarray(free, dtype=bool).copy()
    sl = np.sqrt(lam)
    for _ in range(max_iter or b.shape[1]):
        if not free.any():
            break
        resid = nu - b @ u
        bf = w_axis[:, None] * b[:, free]
        a = np.vstack([bf, sl * np.eye(bf.shape[1])])
        rhs = np.concatenate([w_axis * resid, np.zeros(bf.shape[1])])
        du = np.linalg.lstsq(a, rhs, rcond=None)[0]
        cand = u.copy()
        cand[free] = u[free] + du
        over = (cand > u_max + 1e-12) | (cand < u_min - 1e-12)
        if not over.any():
            return cand
        u = np.clip(cand, u_min, u_max)
        free = free & ~over
    return u


def reganged_redistribute(g, rhs, v_tot, off, t, healthy, u_min, u_max, w_axis):
    r"""Clip-and-redistribute of the re-ganged inversion when a channel saturates (``Allocator._reganged``).

    The re-ganged solve :math:`v = (BT')^{-1}(\nu - B u_f)` asked a healthy surface for more than its
    travel (a rudder hardover at the stop: the rudder left must go to its own stop to cancel it, and
    the yaw demand on top cannot be met). As the redistributed pseudo-inverse of the module docstring,
    on the three channels: each channel is bounded by its healthy surfaces' limits
    (:math:`\ell_i \le T'_{ij}(v_j + \mathrm{off}_j) \le h_i`), the channels over a bound are clipped
    and frozen, and the free ones take the moment the clipping removed, by the axis-weighted least
    squares :math:`\min \|W_\nu(g'_{free}\,\Delta v - \rho)\|` (``axis_weights``: roll and pitch
    before yaw), :math:`\rho = \nu - Bu_f - g'(v_{tot} - \mathrm{off})`, until none is over a bound.
    Unlike :func:`priority_wls` (kept for a channel with no surface left) nothing pulls the deflections
    towards zero, so the surface left is driven to its stop against the failed one.

    On plain floats (the compiled kernel repeats the same operations). ``v_tot`` is the unconstrained
    :math:`v + \mathrm{off}`. Returns the channel deflections :math:`v + \mathrm{off}` (list of 3), or
    None when a healthy surface is ganged to two channels (then the bounds are not per channel).
    """
    lo = [-math.inf] * 3
    hi = [math.inf] * 3
    for i, row in enumerate(t):
        if not healthy[i]:
            continue
        nz = [j for j in range(3) if row[j] != 0.0]
        if len(nz) > 1:
            return None
        if not nz:
            continue
        j = nz[0]
        a, bnd_lo, bnd_hi = row[j], u_min[i] / row[j], u_max[i] / row[j]
        if a < 0.0:
            bnd_lo, bnd_hi = bnd_hi, bnd_lo
        lo[j] = max(lo[j], bnd_lo)
        hi[j] = min(hi[j], bnd_hi)
    v = list(v_tot)
    free = [True, True, True]
    w2 = [w * w for w in w_axis]
    for _ in range(3):
        changed = False
        for j in range(3):
            if free[j] and (v[j] > hi[j] + 1e-12 or v[j] < lo[j] - 1e-12):
                v[j] = hi[j] if v[j] > hi[j] else lo[j]
                free[j] = False
                changed = True
        if not changed:
            break
        fj = [j for j in range(3) if free[j]]
        if not fj:
            break
        res = [rhs[k] - sum(g[k][j] * (v[j] - off[j]) for j in range(3)) for k in range(3)]
        if len(fj) == 1:
            j = fj[0]
            a = sum(w2[k] * g[k][j] * g[k][j] for k in range(3))
            if a == 0.0:
                break
            v[j] += sum(w2[k] * g[k][j] * res[k] for k in range(3)) / a
        else:
            j, l = fj
            a00 = sum(w2[k] * g[k][j] * g[k][j] for k in range(3))
            a01 = sum(w2[k] * g[k][j] * g[k][l] for k in range(3))
            a11 = sum(w2[k] * g[k][l] * g[k][l] for k in range(3))
            y0 = sum(w2[k] * g[k][j] * res[k] for k in range(3))
            y1 = sum(w2[k] * g[k][l] * res[k] for k in range(3))
            det = a00 * a11 - a01 * a01
            if det == 0.0:
                break
            v[j] += (a11 * y0 - a01 * y1) / det
            v[l] += (a00 * y1 - a01 * y0) / det
    for j in range(3):  # a channel freed last may still sit over a bound: clip it
        v[j] = min(max(v[j], lo[j]), hi[j])
    return v


class NaiveAllocator:
    """Stateful wrapper: ganged allocation until a surface is declared failed, then per surface.

    Parameters
    ----------
    config : AllocatorConfig
    """

    def __init__(self, config) -> None:
        self.config = config
        n = len(config.surfaces)
        t = np.asarray(config.ganging, dtype=float)
        if t.shape != (n, 3):
            raise ValueError(f"ganging must be {n}x3, got {t.shape}")
        self._t = t
        # channel limits: the tightest surface limit over the surfaces the channel drives
        with np.errstate(divide="ignore", invalid="ignore"):
            lim = []
            for j in range(3):
                col = np.abs(t[:, j])
                sel = col > 0
                lim.append(np.min(np.minimum(-config.u_min_rad[sel], config.u_max_rad[sel]) / col[sel]))
        self._ch_lim = np.array(lim)
        self._ch_lim_l = self._ch_lim.tolist()
        self._failed: dict[int, float | None] = {}
        self._hold_cmd: dict[int, float] = {}

    @property
    def failed(self) -> dict[str, float | None]:
        """Failed surfaces and the position they are held at (None = use the measured position)."""
        return {self.config.surfaces[i]: v for i, v in self._failed.items()}

    @property
    def reconfigured(self) -> bool:
        return bool(self._failed)

    def declare_failed(self, surface: str, position_rad: float | None = None,
                       command_rad: float | None = None) -> None:
        """Remove a surface from the allocation; account for it at ``position_rad`` (or its measured one).

        ``command_rad``: the command it then keeps receiving (frozen). Without it the surface is
        commanded to the position it is accounted at, which is right for a stuck surface but feeds
        back on a surface that still responds with an offset (a declared bias: commanding it to its
        measured position walks it to the limit); the active FTC commands it to its trim deflection
        (or freezes the last command with re-admission off).
        """
        try:
            i = self.config.surfaces.index(surface)
        except ValueError:
            raise ValueError(f"unknown surface {surface!r}; known: {', '.join(self.config.surfaces)}") from None
        self._failed[i] = position_rad
        if command_rad is not None:
            self._hold_cmd[i] = float(command_rad)

    def readmit(self, surface: str) -> None:
        """Take a declared surface back into the allocation (the inverse of :meth:`declare_failed`)."""
        i = self.config.surfaces.index(surface)
        self._failed.pop(i, None)
        self._hold_cmd.pop(i, None)

    def _frozen(self, u: np.ndarray) -> np.ndarray:
        for i, c in self._hold_cmd.items():
            u[i] = c
        return u

    def reset(self) -> None:
        self._failed = {}
        self._hold_cmd = {}

    def ganged_virtual(self, b: np.ndarray, nu: np.ndarray, g_in_inv=None) -> np.ndarray:
        r"""Channel deflections of the seed's 3×3 inversion :math:`v = g_{in}^{-1}\nu` (4.23), within the
        channel limits (redistributed when a channel saturates).

        ``g_in_inv``: :math:`g_{in}^{-1}` already computed this step (``inv3(b @ ganging)``), optional.
        """
        g_in = None
        try:
            if g_in_inv is None:
                g_in = b @ self._t
                g_in_inv = inv3(g_in.tolist())
            v = mul3(g_in_inv, nu.tolist() if type(nu) is np.ndarray else nu)
            lim = self._ch_lim_l
            if abs(v[0]) <= lim[0] and abs(v[1]) <= lim[1] and abs(v[2]) <= lim[2]:
                return np.array(v)
        except np.linalg.LinAlgError:
            pass
        if g_in is None:
            g_in = b @ self._t
        v, _ = redistributed_pinv(g_in, nu, -self._ch_lim, self._ch_lim, np.ones(3))
        return v

    @property
    def ganging(self) -> np.ndarray:
        return self._t

    def to_surfaces(self, v) -> list[float]:
        r"""Surface deflections :math:`\mathrm{clip}(T v)` of channel deflections ``v`` (3 floats), within
        the surface limits; plain floats (the per-step form of ``np.clip(ganging @ v, u_min, u_max)``)."""
        if getattr(self, "_t_l", None) is None:
            self._t_l = self._t.tolist()
            self._lo_l = np.asarray(self.config.u_min_rad, dtype=float).tolist()
            self._hi_l = np.asarray(self.config.u_max_rad, dtype=float).tolist()
        v0, v1, v2 = v[0], v[1], v[2]
        lo, hi = self._lo_l, self._hi_l
        return [clip_float(r[0] * v0 + r[1] * v1 + r[2] * v2, lo[i], hi[i]) for i, r in enumerate(self._t_l)]

    def _reganged(self, b: np.ndarray, nu: np.ndarray, surf_pos_rad: np.ndarray | None,
                  off: np.ndarray) -> tuple[np.ndarray, np.ndarray] | None:
        r"""The seed's ganged inversion (4.23) on the surfaces left, while every channel keeps one.

        The failed surfaces are held at their known positions :math:`u_f` (a known moment
        :math:`B u_f`); each channel's remaining surfaces take its whole deflection (ganging column
        rescaled so that the channel deflection keeps its meaning: one rudder left moves
        :math:`2\delta_r`), and :math:`v = (B T')^{-1}(\nu - B_f u_f)`. Exact (unlike the regularised
        :func:`priority_wls`) while no surface saturates; when a surface would exceed a limit, its channel
        is clipped and the others take the rest (:func:`reganged_redistribute`). Returns None (→
        :func:`priority_wls`) when a channel has no surface left or the system is singular.
        """
        cfg = self.config
        t = self._t.copy()
        uf = np.zeros(len(cfg.surfaces))
        for i, pos in self._failed.items():
            t[i, :] = 0.0
            uf[i] = pos if pos is not None else (surf_pos_rad[i] if surf_pos_rad is not None else 0.0)
        for j in range(3):
            kept = np.abs(t[:, j]).sum()
            if kept == 0.0:
                return None
            t[:, j] *= np.abs(self._t[:, j]).sum() / kept
        try:
            v = np.linalg.solve(b @ t, nu - b @ uf)
        except np.linalg.LinAlgError:
            return None
        u = t @ (v + off) + uf
        healthy = np.ones(len(cfg.surfaces), dtype=bool)
        healthy[list(self._failed)] = False
        if np.any(u[healthy] > cfg.u_max_rad[healthy] + 1e-12) or np.any(u[healthy] < cfg.u_min_rad[healthy] - 1e-12):
            vt = reganged_redistribute((b @ t).tolist(), (nu - b @ uf).tolist(), (v + off).tolist(), off.tolist(),
                                       t.tolist(), healthy.tolist(), cfg.u_min_rad.tolist(),
                                       cfg.u_max_rad.tolist(), np.asarray(cfg.axis_weights, dtype=float).tolist())
            if vt is None:
                return None
            u = t @ np.array(vt) + uf
            return u, np.array(vt)
        return u, v + off

    def allocate(self, b: np.ndarray, nu: np.ndarray, surf_pos_rad: np.ndarray | None = None,
                 channel_offset: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        r"""Surface commands for the virtual control ``nu``.

        Parameters
        ----------
        b : ndarray (3, n)
            Surface effectiveness at the current state.
        nu : ndarray (3,)
            Angular-acceleration demand (rad/s²).
        surf_pos_rad : ndarray (n,), optional
            Measured surface positions (for failed surfaces held where they are).
        channel_offset : ndarray (3,), optional
            Additive deflection in channel units added after allocation (the fault compensation
            :math:`-\hat f` of seed eq. (4.29), mapped through the ganging).

        Returns
        -------
        surf_cmd_rad : ndarray (n,)
        channel_rad : ndarray (3,)
            The allocated deflection expressed in the seed's channels (least-squares through the
            ganging), for the FDI and the records.
        """
        cfg = self.config
        off = np.zeros(3) if channel_offset is None else channel_offset
        if not self._failed:
            vo = self.ganged_virtual(b, nu) + off
            return np.array(self.to_surfaces(vo.tolist())), vo  # clip(T (v + off))
        regang = self._reganged(b, nu, surf_pos_rad, off)
        if regang is not None:
            return self._frozen(regang[0]), regang[1]
        w_inv = cfg.w_inv.astype(float).copy()
        pref = np.zeros(len(cfg.surfaces))
        for i, pos in self._failed.items():
            w_inv[i] = 0.0
            if pos is not None:
                pref[i] = pos
            elif surf_pos_rad is not None:
                pref[i] = surf_pos_rad[i]
        lo = cfg.u_min_rad.copy()
        hi = cfg.u_max_rad.copy()
        for i in self._failed:
            lo[i] = min(lo[i], pref[i])
            hi[i] = max(hi[i], pref[i])
        u = priority_wls(b, nu, lo, hi, np.asarray(cfg.axis_weights, dtype=float), cfg.reg_rad2,
                         w_inv > 0, pref)
        # compensation of the other (not failed) channels stays additive, on the healthy surfaces only
        healthy = w_inv > 0
        u_h = u.copy()
        u_h[healthy] = u[healthy] + (self._t @ off)[healthy]
        u_h = np.clip(u_h, lo, hi)
        channel = np.linalg.lstsq(self._t, u_h, rcond=None)[0]
        return self._frozen(u_h), channel


# ------------------------------------------------------------------ the NDI laws (4.22)-(4.27)
G0_MPS2 = 9.80665


def inner_desired_accel(omega_cmd_radps: np.ndarray, omega_radps: np.ndarray,
                        gains_inner_ps: np.ndarray) -> np.ndarray:
    r"""Desired angular accelerations of the inner loop, seed eq. (4.24).

    .. math:: [\dot p_d, \dot q_d, \dot r_d]^T = \mathrm{diag}(\omega_p, \omega_q, \omega_r)
              [p_c - p, q_c - q, r_c - r]^T

    Parameters
    ----------
    omega_cmd_radps, omega_radps : ndarray (3,)
        Commanded and measured body rates [p, q, r].
    gains_inner_ps : ndarray (3,)
        Inner-loop bandwidths :math:`\omega_p, \omega_q, \omega_r` in 1/s.

    Returns
    -------
    ndarray (3,)
        Angular-acceleration demand in rad/s².
    """
    return gains_inner_ps * (omega_cmd_radps - omega_radps)


def outer_desired_rates(x_out_cmd_rad: np.ndarray, x_out_rad: np.ndarray,
                        gains_outer_ps: np.ndarray,
                        x_out_cmd_dot_radps: np.ndarray | None = None) -> np.ndarray:
    r"""Desired rates of the slow states [β, α, μ], seed eq. (4.26) with command feed-forward.

    .. math:: \dot x_d = \dot x_c + \mathrm{diag}(\omega_\beta, \omega_\alpha, \omega_\mu)(x_c - x)

    The seed's (4.26) has no :math:`\dot x_c` term; with a smooth guidance profile its derivative is
    known, and adding it (as in Snell et al. 1992, ref. [179]) removes the ramp-following lag of a pure
    proportional law. Pass ``x_out_cmd_dot_radps=None`` for the seed's literal law.
    """
    xd = gains_outer_ps * (x_out_cmd_rad - x_out_rad)
    if x_out_cmd_dot_radps is not None:
        xd = xd + x_out_cmd_dot_radps
    return xd


def g_out_matrix(alpha_rad: float, beta_rad: float) -> np.ndarray:
    r"""Outer-loop control matrix :math:`g_{out}` of seed eq. (4.25), rows from (4.4)–(4.6).

    .. math::
        g_{out} = \begin{bmatrix} \sin\alpha & 0 & -\cos\alpha \\
                  -\cos\alpha\tan\beta & 1 & -\sin\alpha\tan\beta \\
                  \cos\alpha/\cos\beta & 0 & \sin\alpha/\cos\beta \end{bmatrix}

    (the seed's text garbles (4.4)–(4.6); the rows are the standard wind-axis kinematics, see
    READING.md). Its determinant is :math:`1/\cos\beta`, so it is invertible for |β| < 90°.
    """
    sa, ca = math.sin(alpha_rad), math.cos(alpha_rad)
    cb, tb = math.cos(beta_rad), math.tan(beta_rad)
    return np.array([[sa, 0.0, -ca],
                     [-ca * tb, 1.0, -sa * tb],
                     [ca / cb, 0.0, sa / cb]])


def g_out_inverse(alpha_rad: float, beta_rad: float) -> np.ndarray:
    r"""Closed-form inverse of :func:`g_out_matrix` (used by eq. (4.27)).

    .. math::
        g_{out}^{-1} = \begin{bmatrix} \sin\alpha & 0 & \cos\alpha\cos\beta \\
                       0 & 1 & \sin\beta \\
                       -\cos\alpha & 0 & \sin\alpha\cos\beta \end{bmatrix}
    """
    sa, ca = math.sin(alpha_rad), math.cos(alpha_rad)
    cb, sb = math.cos(beta_rad), math.sin(beta_rad)
    return np.array([[sa, 0.0, ca * cb],
                     [0.0, 1.0, sb],
                     [-ca, 0.0, sa * cb]])


def apply_g_out_inverse(alpha_rad: float, beta_rad: float, v) -> list[float]:
    r""":math:`g_{out}^{-1} v` on plain floats (the matrix of :func:`g_out_inverse`, its zeros skipped).

    The per-step form of eq. (4.27) and of the inner-loop feed-forward :math:`g_{out}^{-1}\ddot x_c`;
    equal to ``g_out_inverse(alpha, beta) @ v`` up to floating-point reassociation (tested).
    """
    sa, ca = math.sin(alpha_rad), math.cos(alpha_rad)
    cb, sb = math.cos(beta_rad), math.sin(beta_rad)
    v0, v1, v2 = v[0], v[1], v[2]
    return [sa * v0 + ca * cb * v2, v1 + sb * v2, -ca * v0 + sa * cb * v2]


def outer_f_terms(alpha_rad: float, beta_rad: float, mu_rad: float, gamma_rad: float,
                  vt_mps: float, lift_n: float, side_n: float, thrust_n: float,
                  mass_kg: float, g_mps2: float = G0_MPS2) -> np.ndarray:
    r"""Rate-independent terms :math:`[f_\beta, f_\alpha, f_\mu]` of seed eqs. (4.4)–(4.6).

    .. math::
        f_\beta &= \frac{1}{mV}\left(Y\cos\beta + mg\cos\gamma\sin\mu - T\sin\beta\cos\alpha\right)\\
        f_\alpha &= \frac{1}{mV\cos\beta}\left(-L + mg\cos\gamma\cos\mu - T\sin\alpha\right)\\
        f_\mu &= -\frac{g}{V}\tan\beta\cos\mu\cos\gamma
                 + \frac{L + T\sin\alpha}{mV}\left(\tan\gamma\sin\mu + \tan\beta\right)
                 + \frac{Y}{mV}\tan\gamma\cos\mu\cos\beta

    Reference form (tested); the flight runner uses the airframe part's
    :meth:`aftc_flight.airframe.OnboardModel.outer`, which evaluates the same equations with its
    force model. Correction of the seed's text: its (4.4) prints the gravity term as :math:`mg\sin\gamma\sin\mu`;
    the wind-axis gravity component along :math:`y_w` is :math:`g\cos\gamma\sin\mu` (Stevens & Lewis;
    Snell et al. 1992), which is used here. ``lift_n`` is positive up in the wind frame, ``side_n`` the
    aerodynamic side force (positive to the right), ``thrust_n`` along the body x axis.
    """
    sa, ca = math.sin(alpha_rad), math.cos(alpha_rad)
    sb, cb, tb = math.sin(beta_rad), math.cos(beta_rad), math.tan(beta_rad)
    smu, cmu = math.sin(mu_rad), math.cos(mu_rad)
    cg, tg = math.cos(gamma_rad), math.tan(gamma_rad)
    mv = mass_kg * vt_mps
    f_beta = (side_n * cb + mass_kg * g_mps2 * cg * smu - thrust_n * sb * ca) / mv
    f_alpha = (-lift_n + mass_kg * g_mps2 * cg * cmu - thrust_n * sa) / (mv * cb)
    f_mu = (-(g_mps2 / vt_mps) * tb * cmu * cg
            + (lift_n + thrust_n * sa) / mv * (tg * smu + tb)
            + side_n / mv * tg * cmu * cb)
    return np.array([f_beta, f_alpha, f_mu])


def outer_ndi(x_out_dot_d_radps: np.ndarray, f_out_radps: np.ndarray,
              g_out_inv: np.ndarray) -> np.ndarray:
    r"""Outer-loop NDI, seed eq. (4.27): body-rate commands from desired slow-state rates.

    .. math:: [p_c, q_c, r_c]^T = g_{out}^{-1}\left(\dot x_d - f_{out}\right)
    """
    return g_out_inv @ (x_out_dot_d_radps - f_out_radps)


def inner_ndi_virtual(omega_dot_d_radps2: np.ndarray, f_in_radps2: np.ndarray) -> np.ndarray:
    r"""Inner-loop NDI virtual control: the angular acceleration the surfaces must produce.

    Seed eq. (4.23) is :math:`u = g_{in}^{-1}(\dot\omega_d - f)`; the bracket
    :math:`\nu = \dot\omega_d - f` is the virtual control handed to the control allocator, which solves
    :math:`B u = \nu` over the individual surfaces (the seed's 3×3 :math:`g_{in}` is the special case of
    ganged surfaces, where the allocator reduces to :math:`g_{in}^{-1}`).
    """
    return omega_dot_d_radps2 - f_in_radps2


def incremental_virtual(omega_dot_d_radps2: np.ndarray,
                        omega_dot_filt_radps2: np.ndarray) -> np.ndarray:
    r"""INDI increment of the angular-acceleration demand (Sieberling, Chu & Mulder 2010).

    .. math:: \Delta\nu = \dot\omega_d - \dot\omega_0,

    to be allocated as :math:`\Delta u = B^{+}\Delta\nu` and added to the (identically filtered)
    current surface positions :math:`u_0`. The seed has no INDI; this is the modern baseline.
    """
    return omega_dot_d_radps2 - omega_dot_filt_radps2


def airspeed_throttle(vt_cmd_mps: float, vt_mps: float, integ_mps_s: float,
                      throttle_trim: float, kp_per_mps: float, ki_per_mps_s: float) -> float:
    r"""Airspeed hold by throttle (PI, the seed's stabiliser form (3.39) with critical damping).

    .. math:: \delta_T = \delta_{T,trim} + k_p (V_c - V) + k_i \int (V_c - V)\,dt,\quad
              \delta_T \in [0, 1]

    The seed's two-loop NDI commands only α, β, μ; the airspeed loop is needed in a 6-DoF
    simulation to keep the flight condition and is kept deliberately slow.
    """
    thr = throttle_trim + kp_per_mps * (vt_cmd_mps - vt_mps) + ki_per_mps_s * integ_mps_s
    return min(1.0, max(0.0, thr))


# ------------------------------------------------------------------ NDI controller


class NaiveNDI:
    """Two-loop NDI: outer [β, α, μ] → [p_c, q_c, r_c] (4.27), inner → virtual control (4.23).

    Parameters
    ----------
    model : OnboardModel
        The onboard model (airframe part).
    alloc : AllocatorConfig
        Surface set, ganging and limits.
    dt_s : float
    gains : FlightGains
    """

    name = "ndi"

    def __init__(self, model: OnboardModel, alloc: AllocatorConfig, dt_s: float,
                 gains: FlightGains = DEFAULT_GAINS) -> None:
        self.model = model
        self.allocator = NaiveAllocator(alloc)
        self.dt_s = float(dt_s)
        self.gains = gains
        self.diagnostic_names = ("p_cmd_dps", "q_cmd_dps", "r_cmd_dps")
        self._vt_integ = 0.0
        self._thr_trim = 0.5
        self._x_integ = [0.0] * 3

    def reset(self, m: Measured, trim_surf_rad: np.ndarray, trim_throttle: float) -> None:
        self.allocator.reset()
        self._vt_integ = 0.0
        self._thr_trim = float(trim_throttle)
        self._x_integ = [0.0] * 3

    def _rate(self) -> float | None:
        """Rate limit of the onboard actuator model: third entry of ``self.actuator`` if given."""
        act = getattr(self, "actuator", None) or getattr(self, "_actuator", None)
        return float(act[2]) if act is not None and len(act) > 2 and act[2] is not None else None

    # -- pieces shared with the other controllers ---------------------------------------------
    def rate_command(self, m: Measured, cmd: FlightCommand) -> np.ndarray:
        r"""Outer loop, eqs. (4.26)–(4.27), saturated at the rate-command limits.

        The desired dynamics carry an integral term in the seed's PI-stabiliser form (3.39),
        :math:`\dot x_d = \dot x_c + k_1 e + k_2\int e`, with critical damping :math:`k_2 = k_1^2/4`
        (READING.md on (3.40)) and a clamped integrator; ``FlightGains.outer_integral = False`` gives
        the seed's proportional (4.26).
        """
        g = self.gains
        kp, ki, wmax, _ = self._gain_lists()
        # (4.26) with feed-forward and the PI term, elementwise on plain floats (the array form is
        # laws.outer_desired_rates); then (4.27) with the closed-form g_out^-1 (laws.apply_g_out_inverse)
        xc = cmd.x_out_cmd_rad.tolist()
        x = m.x_out_rad.tolist()
        e = [xc[0] - x[0], xc[1] - x[1], xc[2] - x[2]]
        xd = [kp[0] * e[0], kp[1] * e[1], kp[2] * e[2]]
        if g.feedforward and cmd.x_out_cmd_dot_radps is not None:
            xdot = cmd.x_out_cmd_dot_radps.tolist()
            xd = [xd[0] + xdot[0], xd[1] + xdot[1], xd[2] + xdot[2]]
        if g.outer_integral:
            lim, dt, xi = float(g.outer_integ_max_rad_s), self.dt_s, self._x_integ
            xi = [clip_float(xi[i] + e[i] * dt, -lim, lim) for i in range(3)]
            self._x_integ = xi
            xd = [xd[0] + ki[0] * xi[0], xd[1] + ki[1] * xi[1], xd[2] + ki[2] * xi[2]]
        f = self.model.outer_f(m).tolist()
        wc = apply_g_out_inverse(x[1], x[0], [xd[0] - f[0], xd[1] - f[1], xd[2] - f[2]])
        return np.array([clip_float(wc[i], -wmax[i], wmax[i]) for i in range(3)])

    def _gain_lists(self) -> tuple[list, list, list, list]:
        """``(outer_ps, 0.25 outer_ps², rate_cmd_max, inner_ps)`` as float lists for the per-step loop."""
        g = self.gains
        if getattr(self, "_gl_src", None) is not g:
            self._gl = (np.broadcast_to(g.outer_ps, 3).astype(float).tolist(),
                        np.broadcast_to(0.25 * g.outer_ps ** 2, 3).astype(float).tolist(),
                        np.broadcast_to(g.rate_cmd_max_radps, 3).astype(float).tolist(),
                        np.broadcast_to(g.inner_ps, 3).astype(float).tolist())
            self._gl_src = g
        return self._gl

    def accel_demand(self, m: Measured, omega_cmd: np.ndarray, cmd: FlightCommand | None = None) -> np.ndarray:
        r"""Inner-loop desired angular acceleration, eq. (4.24), plus a command feed-forward.

        .. math:: \dot\omega_d = \mathrm{diag}(\omega_p,\omega_q,\omega_r)(\omega_c - \omega)
                  + g_{out}^{-1}\ddot x_c

        The feed-forward (not in the seed) is the rate derivative the outer loop asks for when it
        follows the shaped command exactly (the variation of :math:`g_{out}` and :math:`f_{out}` is
        neglected); it removes the inner loop's lag on smooth commands.
        """
        ki = self._gain_lists()[3]
        wc = omega_cmd.tolist() if type(omega_cmd) is np.ndarray else list(omega_cmd)
        w = m.omega_radps.tolist()
        wd = [ki[0] * (wc[0] - w[0]), ki[1] * (wc[1] - w[1]), ki[2] * (wc[2] - w[2])]  # (4.24)
        if cmd is not None and self.gains.feedforward and cmd.x_out_cmd_ddot_radps2 is not None:
            x = m.x_out_rad.tolist()
            ff = apply_g_out_inverse(x[1], x[0], cmd.x_out_cmd_ddot_radps2.tolist())
            wd = [wd[0] + ff[0], wd[1] + ff[1], wd[2] + ff[2]]
        return np.array(wd)

    def throttle(self, m: Measured, cmd: FlightCommand) -> float:
        g = self.gains
        err = cmd.vt_cmd_mps - m.vt_mps
        self._vt_integ = min(g.vt_integ_max_mps_s, max(-g.vt_integ_max_mps_s,
                                                       self._vt_integ + err * self.dt_s))
        return airspeed_throttle(cmd.vt_cmd_mps, m.vt_mps, self._vt_integ, self._thr_trim,
                                 g.vt_kp_per_mps, g.vt_ki_per_mps_s)

    @staticmethod
    def rate_diagnostics(omega_cmd: np.ndarray) -> dict[str, float]:
        p, q, r = (omega_cmd * RAD2DEG).tolist()
        return {"p_cmd_dps": p, "q_cmd_dps": q, "r_cmd_dps": r}

    # -- the NDI law ----------------------------------------------------------------------------
    def step(self, m: Measured, cmd: FlightCommand) -> ControlOutput:
        """Seed eqs. (4.23)–(4.27): u = alloc(B, ω̇_d − f_in)."""
        wc = self.rate_command(m, cmd)
        f_in, b = self.model.inner(m)
        nu = inner_ndi_virtual(self.accel_demand(m, wc, cmd), f_in)
        u, _ = self.allocator.allocate(b, nu, m.surf_pos_rad)
        return ControlOutput(u, self.throttle(m, cmd), self.rate_diagnostics(wc))


# ------------------------------------------------------------------ INDI
def _unsaturated_step(g_in: np.ndarray, nu: np.ndarray, lim: list, v_pref: list) -> list | None:
    r"""First pass of :func:`~.allocation.redistributed_pinv` for a square, well-conditioned :math:`g_{in}`
    with unit weights, on floats: :math:`v = \bar v + g_{in}^{-1}(\nu - g_{in}\bar v)`, :math:`\bar v`
    the preferred channels clipped to ±lim (the weighted pseudo-inverse of an invertible 3×3 matrix is
    its inverse). Returns None when that step leaves a limit (the redistribution is then needed) or
    the matrix is singular or ill-conditioned (there the pseudo-inverse's cut-off matters)."""
    g = g_in.tolist()
    try:
        gi = inv3(g)
    except np.linalg.LinAlgError:
        return None
    if max(map(abs, g[0] + g[1] + g[2])) * max(map(abs, gi[0] + gi[1] + gi[2])) > 1e6:
        return None
    u = [clip_float(v_pref[i], -lim[i], lim[i]) for i in range(3)]
    nl = nu.tolist()
    resid = [nl[i] - (g[i][0] * u[0] + g[i][1] * u[1] + g[i][2] * u[2]) for i in range(3)]
    du = mul3(gi, resid)
    cand = [u[i] + du[i] for i in range(3)]
    for i in range(3):
        if not (-lim[i] - 1e-12 <= cand[i] <= lim[i] + 1e-12):
            return None
    return cand


class NaiveINDI(NaiveNDI):
    """INDI inner loop + NDI outer loop.

    Parameters
    ----------
    accel_filter : (omega_n_radps, zeta) or None
        The filter already applied to the measured angular accelerations by the sensor model; the
        surface feedback is filtered identically. None = ideal angular-acceleration sensor.
    """

    name = "indi"

    def __init__(self, model: OnboardModel, alloc: AllocatorConfig, dt_s: float,
                 gains: FlightGains = DEFAULT_GAINS,
                 accel_filter: tuple[float, float] | None = None,
                 actuator: tuple = (0.0424, 0.02)) -> None:
        super().__init__(model, alloc, dt_s, gains)
        self.accel_filter = accel_filter
        self._actuator = actuator
        self._act: ActuatorModel | None = None
        self._u_model = np.zeros(len(alloc.surfaces))
        self._ufilt: SyncFilter | None = None
        if accel_filter is not None:
            self._ufilt = SyncFilter(accel_filter, dt_s, len(alloc.surfaces))

    def reset(self, m: Measured, trim_surf_rad: np.ndarray, trim_throttle: float) -> None:
        super().reset(m, trim_surf_rad, trim_throttle)
        cfg = self.allocator.config
        u0 = np.asarray(trim_surf_rad, dtype=float)
        self._act = ActuatorModel(self._actuator[0], self._actuator[1], self.dt_s, len(cfg.surfaces),
                                  cfg.u_min_rad, cfg.u_max_rad, u0, self._rate())
        self._u_model = u0.copy()
        if self._ufilt is not None:
            self._ufilt.reset(u0)

    def step(self, m: Measured, cmd: FlightCommand) -> ControlOutput:
        wc = self.rate_command(m, cmd)
        u0 = self._u_model
        if self._ufilt is not None:
            u0 = self._ufilt.step(u0)
        _, b = self.model.inner(m)
        dnu = incremental_virtual(self.accel_demand(m, wc, cmd), m.omega_dot_radps2)
        t = self.allocator._t
        # increment in the seed's ganged channels (the same effector set as NDI), within limits
        g_in = b @ t
        if getattr(self, "_t_pinv", None) is None or self._t_pinv_src is not t:
            self._t_pinv, self._t_pinv_src = np.linalg.pinv(t), t  # T constant: T^+ u0 = lstsq(T, u0)
        v0 = self._t_pinv @ u0
        lim = self.allocator._ch_lim
        nu = g_in @ v0 + dnu
        v = _unsaturated_step(g_in, nu, self.allocator._ch_lim_l, v0.tolist())
        if v is None:  # a channel saturates (or g_in is ill-conditioned): the redistributing solver
            v = redistributed_pinv(g_in, nu, -lim, lim, np.ones(3), u_pref=v0)[0].tolist()
        u = np.array(self.allocator.to_surfaces(v))  # clip(T v)
        if self._act is not None:
            self._u_model = self._act.step(u)
        return ControlOutput(u, self.throttle(m, cmd), self.rate_diagnostics(wc))


# ------------------------------------------------------------------ adaptive FTC of ref. [178]
def rbf_features(e: np.ndarray, centres: np.ndarray, width: float) -> np.ndarray:
    r"""Per-axis features :math:`[1, \exp(-(e_i - c_j)^2/(2 s^2))]`, shape (3, 1 + n_c)."""
    g = np.exp(-((e[:, None] - centres[None, :]) ** 2) / (2.0 * width * width))
    return np.concatenate([np.ones((e.shape[0], 1)), g], axis=1)


def weight_update(w: np.ndarray, phi: np.ndarray, e: np.ndarray, gamma: float, sigma: float,
                  active: bool, dt_s: float, w_max: float) -> np.ndarray:
    r"""One Euler step of :math:`\dot{\hat W} = \Gamma(\phi e - \sigma\hat W)` (see module docstring)."""
    drive = phi * e[:, None] if active else 0.0
    w_new = w + dt_s * gamma * (drive - sigma * w)
    return np.clip(w_new, -w_max, w_max)


class NaiveAdaptive(NaiveNDI):
    """Two-loop NDI plus the RBF adaptive compensator of ref. [178] (reconstruction)."""

    name = "adaptive-ftc"

    def __init__(self, model: OnboardModel, alloc: AllocatorConfig, dt_s: float,
                 gains: FlightGains = DEFAULT_GAINS, adaptive: AdaptiveGains = DEFAULT_ADAPTIVE) -> None:
        super().__init__(model, alloc, dt_s, gains)
        self.ad = adaptive
        self.centres = np.linspace(-adaptive.centre_span_radps, adaptive.centre_span_radps,
                                   adaptive.centres_per_axis)
        self.w = np.zeros((3, 1 + adaptive.centres_per_axis))
        self._alarm_t = 0.0
        self.alarm = False
        self.diagnostic_names = self.diagnostic_names + ("adaptive_alarm", "adaptive_comp_p",
                                                         "adaptive_comp_q", "adaptive_comp_r")

    def reset(self, m: Measured, trim_surf_rad: np.ndarray, trim_throttle: float) -> None:
        super().reset(m, trim_surf_rad, trim_throttle)
        self.w = np.zeros_like(self.w)
        self._alarm_t = 0.0
        self.alarm = False

    def step(self, m: Measured, cmd: FlightCommand) -> ControlOutput:
        ad = self.ad
        wc = self.rate_command(m, cmd)
        e = m.omega_radps - wc
        if float(np.linalg.norm(e)) > ad.alarm_threshold_radps:
            self._alarm_t += self.dt_s
        else:
            self._alarm_t = 0.0
        if self._alarm_t >= ad.alarm_persistence_s:
            self.alarm = True
        phi = rbf_features(e, self.centres, ad.width_radps)
        d_hat = np.sum(self.w * phi, axis=1)
        f_in, b = self.model.inner(m)
        nu = inner_ndi_virtual(self.accel_demand(m, wc, cmd), f_in) - d_hat
        u, _ = self.allocator.allocate(b, nu, m.surf_pos_rad)
        self.w = weight_update(self.w, phi, e, ad.gamma, ad.sigma_mod, self.alarm, self.dt_s, ad.w_max_radps2)
        diag = self.rate_diagnostics(wc)
        diag.update({"adaptive_alarm": float(self.alarm), "adaptive_comp_p": float(d_hat[0]),
                     "adaptive_comp_q": float(d_hat[1]), "adaptive_comp_r": float(d_hat[2])})
        return ControlOutput(u, self.throttle(m, cmd), diag)


# ------------------------------------------------------------------ the kernels' arrays of a reference
def ndi_arrays(ref: NaiveNDI) -> tuple[np.ndarray, np.ndarray]:
    """``(P, S)`` of the NDI kernel holding a reference controller's configuration and state (its gains,
    integrators, throttle trim and allocator), for step-by-step comparisons."""
    g = ref.gains
    kp, ki, wmax, kin = ref._gain_lists()
    from aftc_flight.controllers.allocation import Allocator

    p = _nk.ndi_params(ref.model, Allocator(ref.allocator.config), ref.dt_s, g)
    assert np.array_equal(p[_nk.P_KP:_nk.P_KP + 3], kp) and np.array_equal(p[_nk.P_KI:_nk.P_KI + 3], ki)
    assert np.array_equal(p[_nk.P_WMAX:_nk.P_WMAX + 3], wmax) and np.array_equal(p[_nk.P_KIN:_nk.P_KIN + 3], kin)
    p[_nk.P_ALLOC:_nk.P_ALLOC_END], sa = alloc_arrays(ref.allocator)
    s = np.zeros(_nk.N_S)
    s[_nk.S_VT_INTEG] = ref._vt_integ
    s[_nk.S_THR_TRIM] = ref._thr_trim
    s[_nk.S_XI:_nk.S_XI + 3] = ref._x_integ
    s[_nk.S_ALLOC:_nk.S_ALLOC_END] = sa
    return p, s


def alloc_arrays(allocator: NaiveAllocator) -> tuple[np.ndarray, np.ndarray]:
    """``(PA, SA)`` of the allocation kernel holding a reference allocator's configuration and state
    (failed surfaces, held positions, frozen commands)."""
    from aftc_flight.controllers import alloc_kernel as A
    from aftc_flight.controllers.allocation import Allocator

    pa = Allocator(allocator.config).PA.copy()
    assert np.array_equal(pa[A.PA_CHLIM:A.PA_CHLIM + 3], allocator._ch_lim)
    sa = np.zeros(A.N_SALLOC)
    for i, pos in allocator._failed.items():
        sa[A.SA_FAILED + i] = 1.0
        if pos is not None:
            sa[A.SA_HASPOS + i] = 1.0
            sa[A.SA_FPOS + i] = float(pos)
    for i, c in allocator._hold_cmd.items():
        sa[A.SA_HOLD + i] = 1.0
        sa[A.SA_HCMD + i] = float(c)
    return pa, sa
