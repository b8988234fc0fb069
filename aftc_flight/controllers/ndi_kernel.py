r"""Compiled two-loop NDI (seed section 4.4.1, eqs. (4.22)–(4.27)) as numba kernels on flat arrays.

The one implementation of the NDI: :class:`aftc_flight.controllers.ndi.NDIController` is its shell
(set-up, ``step`` compiled or uncompiled); ``tests/naive_control.py`` holds a slow, obviously-correct
reference of (4.22)–(4.27) that ``tests/fast/test_fast_ndi.py`` checks these kernels against.
Building blocks (for the composed active-FTC kernel, which calls them in the order of
``ActiveFTCController.step``):

* onboard model: :func:`~.onboard_kernel.onboard_inner` (f, B of (4.22)),
  :func:`~.onboard_kernel.onboard_outer_f` (f_out of (4.25)) — re-exported here;
* :func:`rate_command` (4.26)–(4.27) with the PI integrator, :func:`accel_demand` (4.24) with the
  command feed-forward, :func:`inner_virtual` (ν = ω̇_d − f), :func:`throttle` (airspeed loop);
* allocation (:mod:`.alloc_kernel`, re-exported): ``ganged_gin``, ``inv3``, ``mul3``,
  ``ganged_virtual``, ``to_surfaces``, ``allocate``, ``declare_failed``, ``reconfigured``;
* :func:`actuator_step` — the onboard actuator model (4.30) of ``filters.ActuatorModel`` on its
  own parameter/state arrays from :func:`pack_actuator` (one pair per instance).

Arrays (float64). ``meas``, ``cmd``, ``out``: :mod:`aftc_flight.controllers.layout`.

Speed: every kernel here allocates nothing and is compiled with ``_nrt=False`` (no reference
counting). Measured on this 2-core VM: a numba function holding array arguments across a call
that LLVM does not inline (or that allocates, even in a branch never taken) keeps an atomic
incref/decref pair per array, ~100-150 ns per call for five arrays; without NRT the same call costs
< 1 ns. The saturated and reconfigured allocation paths allocate and are ordinary (NRT) functions
called from these.

Parameters ``P`` (``N_P``), from :func:`ndi_params`:

================  =====  ==============================================================
``P_MODEL``       0      onboard model, ``N_PMODEL`` = 84 entries (:mod:`.onboard_kernel`);
                         ``P`` itself can be passed wherever a ``P_model`` is expected
``P_KP``          84     outer gains ω_β, ω_α, ω_μ (1/s, 3)
``P_KI``          87     outer integral gains k₂ = ω²/4 (1/s², 3)
``P_WMAX``        90     rate-command limits p, q, r (rad/s, 3)
``P_KIN``         93     inner gains ω_p, ω_q, ω_r (1/s, 3)
``P_VT_KP``       96     airspeed loop k_p (1/(m/s))
``P_VT_KI``       97     airspeed loop k_i (1/(m/s·s))
``P_VT_IMAX``     98     airspeed integrator clamp (m/s·s)
``P_FF``          99     1.0: command feed-forward on (``FlightGains.feedforward``)
``P_OUTER_INT``   100    1.0: outer integral on (``FlightGains.outer_integral``)
``P_XI_MAX``      101    outer integrator clamp (rad·s)
``P_DT``          102    dt (s)
``P_ALLOC``       103    allocator parameters, ``N_PALLOC`` = 43 entries (:mod:`.alloc_kernel`)
================  =====  ==============================================================

``N_P`` = 146. State ``S`` (``N_S``):

================  =====  ==============================================================
``S_VT_INTEG``    0      airspeed integrator (m/s·s)
``S_THR_TRIM``    1      throttle trim (0..1)
``S_XI``          2      outer integrators ∫e of β, α, μ (rad·s, 3)
``S_ALLOC``       5      allocator state, ``N_SALLOC`` = 75 entries (failed set, held positions,
                         frozen commands, and the allocator's scratch; :mod:`.alloc_kernel`)
``S_WORK``        80     scratch of :func:`ndi_step` (``N_WORK`` = 42; not state, overwritten)
================  =====  ==============================================================

``N_S`` = 122. Slices ``P[P_ALLOC:P_ALLOC_END]`` and ``S[S_ALLOC:S_ALLOC_END]`` are the allocator's
``pa`` and ``sa``.

Actuator model arrays (:func:`pack_actuator`), n surfaces: ``PACT`` = [b0, b1, a1 (Tustin lag),
max_step (rad per frame), has_rate (0/1), frames (delay), n, lo[n], hi[n]] (``N_PACT(n)`` = 7 + 2n);
``SACT`` = [ring index, z[n] (lag state), prev[n] (rate-limit memory), buf[max(frames,1)·n] (delay
line, row-major)] (``N_SACT(n, frames)``).
"""

from __future__ import annotations

import math

import numpy as np

from .defaults import DEFAULT_GAINS, FlightGains
from .interface import FlightCommand, Measured
from ..jit import kernel
from . import layout as L
from .alloc_kernel import (N_PALLOC, N_SALLOC, alloc_reset, allocate, clip_float, declare_failed, failed_flags, readmit,
                           ganged_gin, ganged_virtual, inv3, mul3, pack_alloc, priority_wls,
                           reconfigured, redistributed_pinv, to_surfaces)
from .layout import (C_HAS_DDOT, C_VT, C_X, C_XDDOT, C_XDOT, M_ALPHA, M_BETA, M_P, M_SURF, M_VT,
                     N_CMD, N_MEAS, N_SURF, O_SURF, O_THROTTLE, O_WCMD)
from .onboard_kernel import (N_PMODEL, gamma_mu, onboard_f_in3, onboard_inner, onboard_outer_f,
                             onboard_outer_f3, pack_onboard)

__all__ = [
    "N_P", "N_S", "P_ALLOC", "P_ALLOC_END", "S_ALLOC", "S_ALLOC_END", "S_WORK", "N_WORK", "N_PACT", "N_SACT",
    "pack_onboard", "onboard_inner", "onboard_outer_f", "onboard_f_in3", "onboard_outer_f3", "gamma_mu",
    "pack_ndi", "pack_alloc", "pack_actuator", "pack_measured", "pack_command",
    "apply_g_out_inverse", "rate_command", "accel_demand", "inner_virtual", "throttle",
    "ganged_gin", "inv3", "mul3", "ganged_virtual", "to_surfaces", "allocate", "declare_failed",
    "reconfigured", "readmit", "failed_flags", "alloc_reset", "priority_wls", "redistributed_pinv", "clip_float",
    "actuator_step", "ndi_step", "ndi_reset", "ndi_params", "ndi_state",
]

P_MODEL = 0
P_KP = N_PMODEL
P_KI = P_KP + 3
P_WMAX = P_KI + 3
P_KIN = P_WMAX + 3
P_VT_KP = P_KIN + 3
P_VT_KI = P_VT_KP + 1
P_VT_IMAX = P_VT_KI + 1
P_FF = P_VT_IMAX + 1
P_OUTER_INT = P_FF + 1
P_XI_MAX = P_OUTER_INT + 1
P_DT = P_XI_MAX + 1
P_ALLOC = P_DT + 1
P_ALLOC_END = P_ALLOC + N_PALLOC
N_P = P_ALLOC_END

S_VT_INTEG = 0
S_THR_TRIM = 1
S_XI = 2
S_ALLOC = 5
S_ALLOC_END = S_ALLOC + N_SALLOC
S_WORK = S_ALLOC_END
# scratch of ndi_step (views into S; not state: overwritten every step)
_W_WC, _W_F, _W_WD, _W_NU, _W_U, _W_CH, _W_OFF, _W_B = 0, 3, 6, 9, 12, 18, 21, 24
N_WORK = _W_B + 3 * N_SURF
N_S = S_WORK + N_WORK

# actuator arrays
A_B0, A_B1, A_A1, A_MAXSTEP, A_HASRATE, A_FRAMES, A_N, A_LO = 0, 1, 2, 3, 4, 5, 6, 7
SA_I, SA_Z = 0, 1

RAD2DEG = 180.0 / math.pi


def N_PACT(n: int) -> int:
    """Length of an actuator parameter array for n surfaces."""
    return A_LO + 2 * n


def N_SACT(n: int, frames: int) -> int:
    """Length of an actuator state array for n surfaces and ``frames`` frames of delay."""
    return SA_Z + 2 * n + max(frames, 1) * n


# ------------------------------------------------------------------ packing (Python side)
def ndi_params(model, allocator, dt_s: float, gains: FlightGains = DEFAULT_GAINS) -> np.ndarray:
    """``P`` (layout in the module docstring) of the two-loop NDI: the onboard model's tables, the gains,
    dt and the allocator's parameters (``PA`` of an :class:`~aftc_flight.controllers.allocation.Allocator`).

    Raises
    ------
    TypeError
        The onboard model is not the airframe's (:func:`pack_onboard`).
    """
    g = gains
    p = np.zeros(N_P)
    p[P_MODEL:P_MODEL + N_PMODEL] = pack_onboard(model)
    p[P_KP:P_KP + 3] = np.broadcast_to(g.outer_ps, 3)
    p[P_KI:P_KI + 3] = np.broadcast_to(0.25 * np.asarray(g.outer_ps, dtype=float) ** 2, 3)  # k2 = k1^2/4 (3.40)
    p[P_WMAX:P_WMAX + 3] = np.broadcast_to(g.rate_cmd_max_radps, 3)
    p[P_KIN:P_KIN + 3] = np.broadcast_to(g.inner_ps, 3)
    p[P_VT_KP] = g.vt_kp_per_mps
    p[P_VT_KI] = g.vt_ki_per_mps_s
    p[P_VT_IMAX] = g.vt_integ_max_mps_s
    p[P_FF] = 1.0 if g.feedforward else 0.0
    p[P_OUTER_INT] = 1.0 if g.outer_integral else 0.0
    p[P_XI_MAX] = g.outer_integ_max_rad_s
    p[P_DT] = float(dt_s)
    p[P_ALLOC:P_ALLOC_END] = allocator.PA
    return p


def ndi_state(trim_throttle: float) -> np.ndarray:
    """``S`` at the start of a flight: integrators 0, the throttle trim, nothing declared failed."""
    s = np.zeros(N_S)
    s[S_THR_TRIM] = float(trim_throttle)
    return s


def pack_ndi(ctrl) -> tuple[np.ndarray, np.ndarray]:
    """Copies ``(P, S)`` of the NDI part of a controller built on
    :class:`~aftc_flight.controllers.ndi.NDIController` (NDI, INDI, adaptive and active FTC) in its
    current state.

    Raises
    ------
    TypeError
        If ``ctrl`` has no NDI arrays.
    """
    if not (isinstance(getattr(ctrl, "P", None), np.ndarray) and isinstance(getattr(ctrl, "S", None), np.ndarray)
            and ctrl.P.shape == (N_P,) and ctrl.S.shape == (N_S,)):
        raise TypeError(f"pack_ndi needs an NDIController, got {type(ctrl).__name__}")
    return ctrl.P.copy(), ctrl.S.copy()


def pack_actuator(act) -> tuple[np.ndarray, np.ndarray]:
    """``(PACT, SACT)`` of a :class:`~aftc_flight.controllers.filters.ActuatorModel` in its current state."""
    n = int(act.n)
    frames = int(act.frames)
    pa = np.zeros(N_PACT(n))
    pa[A_B0], pa[A_B1], pa[A_A1] = act._b0, act._b1, act._a1
    if act.max_step is not None:
        pa[A_MAXSTEP] = act.max_step
        pa[A_HASRATE] = 1.0
    pa[A_FRAMES] = frames
    pa[A_N] = n
    pa[A_LO:A_LO + n] = act._lo
    pa[A_LO + n:A_LO + 2 * n] = act._hi
    sa = np.zeros(N_SACT(n, frames))
    sa[SA_I] = act._i
    sa[SA_Z:SA_Z + n] = act._z
    sa[SA_Z + n:SA_Z + 2 * n] = act._prev
    sa[SA_Z + 2 * n:] = np.asarray(act._buf, dtype=float).ravel()
    return pa, sa


def pack_measured(m: Measured, out: np.ndarray | None = None) -> np.ndarray:
    """``meas`` array (:mod:`.layout`) of a :class:`~aftc_flight.controllers.interface.Measured`."""
    a = np.empty(N_MEAS) if out is None else out
    a[L.M_T] = m.t_s
    a[L.M_P:L.M_P + 3] = m.omega_radps
    a[L.M_PDOT:L.M_PDOT + 3] = m.omega_dot_radps2
    a[L.M_BETA:L.M_BETA + 3] = m.x_out_rad
    a[L.M_PHI] = m.phi_rad
    a[L.M_THETA] = m.theta_rad
    a[L.M_PSI] = m.psi_rad
    a[L.M_GAMMA] = m.gamma_rad
    a[L.M_VT] = m.vt_mps
    a[L.M_ALT] = m.alt_m
    a[L.M_QBAR] = m.qbar_pa
    a[L.M_THROTTLE] = m.throttle
    a[M_SURF:M_SURF + N_SURF] = m.surf_pos_rad
    a[L.M_AGE:L.M_AGE + 3] = m.omega_age_s
    return a


def pack_command(cmd: FlightCommand, out: np.ndarray | None = None) -> np.ndarray:
    """``cmd`` array (:mod:`.layout`) of a :class:`~aftc_flight.controllers.interface.FlightCommand`."""
    a = np.zeros(N_CMD) if out is None else out
    a[C_X:C_X + 3] = cmd.x_out_cmd_rad
    a[C_XDOT:C_XDOT + 3] = cmd.x_out_cmd_dot_radps
    if cmd.x_out_cmd_ddot_radps2 is None:
        a[C_XDDOT:C_XDDOT + 3] = 0.0
        a[C_HAS_DDOT] = 0.0
    else:
        a[C_XDDOT:C_XDDOT + 3] = cmd.x_out_cmd_ddot_radps2
        a[C_HAS_DDOT] = 1.0
    a[C_VT] = cmd.vt_cmd_mps
    return a


# ------------------------------------------------------------------ control laws
@kernel(_nrt=False)
def _pymin(a, b):
    """Python's builtin ``min(a, b)`` (``a`` unless ``b < a``; NaN handling included)."""
    return b if b < a else a


@kernel(_nrt=False)
def _pymax(a, b):
    """Python's builtin ``max(a, b)``."""
    return b if b > a else a


@kernel(_nrt=False)
def _g_out_inv3(alpha_rad, beta_rad, v0, v1, v2):
    """:func:`apply_g_out_inverse` on scalars, returning a tuple."""
    sa = math.sin(alpha_rad)
    ca = math.cos(alpha_rad)
    cb = math.cos(beta_rad)
    sb = math.sin(beta_rad)
    return sa * v0 + ca * cb * v2, v1 + sb * v2, -ca * v0 + sa * cb * v2


@kernel(_nrt=False)
def apply_g_out_inverse(alpha_rad, beta_rad, v, out):
    r""":math:`g_{out}^{-1} v` the closed-form inverse of (4.25)'s g_out.

    .. math:: g_{out}^{-1} = \begin{bmatrix} \sin\alpha & 0 & \cos\alpha\cos\beta \\ 0 & 1 & \sin\beta \\
              -\cos\alpha & 0 & \sin\alpha\cos\beta \end{bmatrix}
    """
    x0, x1, x2 = _g_out_inv3(alpha_rad, beta_rad, v[0], v[1], v[2])
    out[0] = x0
    out[1] = x1
    out[2] = x2


@kernel(_nrt=False)
def rate_command(p, s, meas, cmd, wc_out):
    r"""Outer loop, seed eqs. (4.26)–(4.27) ; updates ``s[S_XI:]``.

    .. math:: \dot x_d = \dot x_c + k_1 e + k_2\textstyle\int e,\quad
              [p_c, q_c, r_c] = \mathrm{clip}\big(g_{out}^{-1}(\dot x_d - f_{out})\big)

    (the PI form of (3.39) with critical damping :math:`k_2 = k_1^2/4`, READING.md on (3.40); the
    integrator clamped at ``P_XI_MAX``; feed-forward and integral as the gains' flags say).
    """
    e0 = cmd[C_X] - meas[M_BETA]
    e1 = cmd[C_X + 1] - meas[M_BETA + 1]
    e2 = cmd[C_X + 2] - meas[M_BETA + 2]
    xd0 = p[P_KP] * e0
    xd1 = p[P_KP + 1] * e1
    xd2 = p[P_KP + 2] * e2
    if p[P_FF] != 0.0:
        xd0 = xd0 + cmd[C_XDOT]
        xd1 = xd1 + cmd[C_XDOT + 1]
        xd2 = xd2 + cmd[C_XDOT + 2]
    if p[P_OUTER_INT] != 0.0:
        lim = p[P_XI_MAX]
        dt = p[P_DT]
        s[S_XI] = clip_float(s[S_XI] + e0 * dt, -lim, lim)
        s[S_XI + 1] = clip_float(s[S_XI + 1] + e1 * dt, -lim, lim)
        s[S_XI + 2] = clip_float(s[S_XI + 2] + e2 * dt, -lim, lim)
        xd0 = xd0 + p[P_KI] * s[S_XI]
        xd1 = xd1 + p[P_KI + 1] * s[S_XI + 1]
        xd2 = xd2 + p[P_KI + 2] * s[S_XI + 2]
    f0, f1, f2 = onboard_outer_f3(p, meas)
    w0, w1, w2 = _g_out_inv3(meas[M_ALPHA], meas[M_BETA], xd0 - f0, xd1 - f1, xd2 - f2)
    wc_out[0] = clip_float(w0, -p[P_WMAX], p[P_WMAX])
    wc_out[1] = clip_float(w1, -p[P_WMAX + 1], p[P_WMAX + 1])
    wc_out[2] = clip_float(w2, -p[P_WMAX + 2], p[P_WMAX + 2])


@kernel(_nrt=False)
def accel_demand(p, meas, wc, cmd, use_cmd, wd_out):
    r"""Inner-loop desired angular acceleration, seed eq. (4.24), plus the command feed-forward
    (``use_cmd`` False: without the feed-forward).

    .. math:: \dot\omega_d = \mathrm{diag}(\omega_p,\omega_q,\omega_r)(\omega_c - \omega) + g_{out}^{-1}\ddot x_c
    """
    for i in range(3):
        wd_out[i] = p[P_KIN + i] * (wc[i] - meas[M_P + i])
    if use_cmd and p[P_FF] != 0.0 and cmd[C_HAS_DDOT] != 0.0:
        ff0, ff1, ff2 = _g_out_inv3(meas[M_ALPHA], meas[M_BETA], cmd[C_XDDOT], cmd[C_XDDOT + 1],
                                    cmd[C_XDDOT + 2])
        wd_out[0] = wd_out[0] + ff0
        wd_out[1] = wd_out[1] + ff1
        wd_out[2] = wd_out[2] + ff2


@kernel(_nrt=False)
def inner_virtual(wd, f_in, nu_out):
    r"""Inner-loop NDI virtual control :math:`\nu = \dot\omega_d - f` of seed eq. (4.23)."""
    for i in range(3):
        nu_out[i] = wd[i] - f_in[i]


@kernel(_nrt=False)
def throttle(p, s, meas, cmd):
    r"""Airspeed hold by throttle (the seed's stabiliser form (3.39) with critical damping); updates
    ``s[S_VT_INTEG]``.

    .. math:: \delta_T = \mathrm{clip}_{[0,1]}\big(\delta_{T,trim} + k_p (V_c - V) + k_i \textstyle\int (V_c - V)\,dt\big)
    """
    vc = cmd[C_VT]
    vt = meas[M_VT]
    err = vc - vt
    lim = p[P_VT_IMAX]
    s[S_VT_INTEG] = _pymin(lim, _pymax(-lim, s[S_VT_INTEG] + err * p[P_DT]))
    thr = s[S_THR_TRIM] + p[P_VT_KP] * (vc - vt) + p[P_VT_KI] * s[S_VT_INTEG]
    return _pymin(1.0, _pymax(0.0, thr))


@kernel(_nrt=False)
def ndi_reset(p, s, trim_throttle):
    """Start of a flight in place: integrators 0, allocator reset, throttle trim set."""
    s[S_VT_INTEG] = 0.0
    s[S_THR_TRIM] = trim_throttle
    for i in range(3):
        s[S_XI + i] = 0.0
    alloc_reset(s[S_ALLOC:S_ALLOC_END])


@kernel(_nrt=False)
def ndi_step(p, s, meas, cmd, out):
    r"""One step of the two-loop NDI, seed eqs. (4.23)–(4.27).

    :math:`u = \mathrm{alloc}(B, \dot\omega_d - f_{in})` with :math:`\dot\omega_d` from (4.24) on the
    rate commands of (4.26)–(4.27). Writes ``out[O_SURF:O_SURF+6]``, ``out[O_THROTTLE]``,
    ``out[O_WCMD:O_WCMD+3]`` (rad/s); other entries of ``out`` are not touched.
    """
    w = s[S_WORK:S_WORK + N_WORK]
    wc = w[_W_WC:_W_WC + 3]
    f_in = w[_W_F:_W_F + 3]
    wd = w[_W_WD:_W_WD + 3]
    nu = w[_W_NU:_W_NU + 3]
    u = w[_W_U:_W_U + N_SURF]
    ch = w[_W_CH:_W_CH + 3]
    off = w[_W_OFF:_W_OFF + 3]
    off[0] = 0.0
    off[1] = 0.0
    off[2] = 0.0
    b = w[_W_B:_W_B + 3 * N_SURF].reshape((3, N_SURF))
    rate_command(p, s, meas, cmd, wc)
    onboard_inner(p, meas, f_in, b)
    accel_demand(p, meas, wc, cmd, True, wd)
    inner_virtual(wd, f_in, nu)
    allocate(p[P_ALLOC:P_ALLOC_END], s[S_ALLOC:S_ALLOC_END], b, nu, meas[M_SURF:M_SURF + N_SURF],
             off, u, ch)
    for i in range(N_SURF):
        out[O_SURF + i] = u[i]
    out[O_THROTTLE] = throttle(p, s, meas, cmd)
    for i in range(3):
        out[O_WCMD + i] = wc[i]


# ------------------------------------------------------------------ actuator model (4.30)
@kernel(_nrt=False)
def actuator_step(pa, sa, u_cmd, out):
    r"""Onboard actuator model, seed eq. (4.30): :math:`e^{-T_d s}/(1+\tau s)`, rate-limited, clipped
    (``filters.ActuatorModel.step``: lag → rate limit → delay → clip). Advances ``sa``; writes the
    modelled positions into ``out`` (n,).
    """
    n = int(pa[A_N])
    frames = int(pa[A_FRAMES])
    b0 = pa[A_B0]
    b1 = pa[A_B1]
    a1 = pa[A_A1]
    rate = pa[A_HASRATE] != 0.0
    ms = pa[A_MAXSTEP]
    oz = SA_Z
    op = SA_Z + n
    ob = SA_Z + 2 * n
    k = int(sa[SA_I])
    row = ob + k * n
    for i in range(n):  # per surface: lag, rate limit, delay line, clip (elementwise: same numbers)
        xi = u_cmd[i]
        yi = b0 * xi + sa[oz + i]
        sa[oz + i] = b1 * xi - a1 * yi
        if rate:
            lo = sa[op + i] - ms
            hi = sa[op + i] + ms
            yi = clip_float(yi, lo, hi)
            sa[op + i] = yi
        if frames > 0:
            d = sa[row + i]
            sa[row + i] = yi
            yi = d
        out[i] = clip_float(yi, pa[A_LO + i], pa[A_LO + n + i])
    if frames > 0:
        sa[SA_I] = (k + 1) % frames
