r"""Control allocation: map a virtual control (angular-acceleration demand) onto the surfaces.

The inner NDI/INDI loops produce a virtual control :math:`\nu` (rad/s²); the allocator solves
:math:`B u = \nu` for the surface deflections :math:`u` with the effectiveness matrix :math:`B`
(3 × n, rad/s² per rad) of the onboard model, respecting position limits.

Two effector sets are used (see :class:`Allocator`):

* **ganged** (the seed's form, eq. (4.23)): three virtual channels δa, δe, δr with
  :math:`g_{in} = B T`, where :math:`T` (n × 3) maps channel deflections to the individual surfaces.
  With three channels the weighted pseudo-inverse is exactly :math:`g_{in}^{-1}`;
* **surfaces** (after a surface has been declared failed): the remaining individual surfaces, with
  the failed one held at its known (measured or stuck) position as an offset,
  :math:`B_{h} u_{h} \approx \nu - B_f u_f`. While every channel keeps a surface, the seed's ganged
  inversion on the surfaces left (``Allocator._reganged``), clipped and redistributed over the
  channels when one saturates (:func:`reganged_redistribute`: a rudder hardover at the stop leaves
  the other rudder at its opposite stop); when a channel has none left, the axis-prioritised
  bounded least squares of :func:`priority_wls`.

The solver is the redistributed weighted pseudo-inverse (Virnig & Bodden 1994; Bordignon 1996):
solve the unconstrained weighted minimum-norm problem, clip the surfaces that exceed a limit, freeze
them and re-solve for the remaining demand with the free ones, until none saturates. Not optimal in
general (a bounded least-squares solver can do better in the saturated corner), but cheap, exact when
nothing saturates, and never leaves a limit violated.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .filters import clip_float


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


@dataclass(frozen=True)
class AllocatorConfig:
    """Static description of the effectors.

    Attributes
    ----------
    surfaces : tuple of str
        Surface names, the columns of the onboard model's B.
    ganging : ndarray (n, 3)
        Map from the seed's channels (δa, δe, δr) to surface deflections.
    u_min_rad, u_max_rad : ndarray (n,)
        Surface limits.
    w_inv : ndarray (n,)
        Inverse weights of the surfaces for the per-surface mode (0 = never used).
    axis_weights : ndarray (3,)
        Priority of roll, pitch, yaw in the per-surface mode (default 1, 1, 0.1: after a failure the
        aircraft keeps roll and pitch control first; yaw is left to its weathercock stability when
        only the rudder could give it).
    reg_rad2 : float
        λ of :func:`priority_wls`, (rad/s²)² per rad² (default 25: negligible against the ≈100 rad/s²
        per rad of roll authority, dominant against the few rad/s² of yaw the ailerons give).
    """

    surfaces: tuple[str, ...]
    ganging: np.ndarray
    u_min_rad: np.ndarray
    u_max_rad: np.ndarray
    w_inv: np.ndarray
    axis_weights: np.ndarray = field(default_factory=lambda: np.array([1.0, 1.0, 0.1]))
    reg_rad2: float = 25.0


class Allocator:
    """Stateful wrapper: ganged allocation until a surface is declared failed, then per surface.

    Parameters
    ----------
    config : AllocatorConfig
    """

    def __init__(self, config: AllocatorConfig) -> None:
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
