r"""Compiled INDI (incremental NDI inner loop, Sieberling, Chu & Mulder 2010) on flat arrays.

The one implementation of the INDI; :class:`aftc_flight.controllers.indi.INDIController` is its shell
(set-up from the configuration, ``step`` compiled or uncompiled):

.. math:: \nu = g_{in}\,v_0 + (\dot\omega_d - \dot\omega_0),\qquad v = g_{in}^{-1}\nu
          \ (\text{redistributed within the channel limits when one saturates}),\qquad u = \mathrm{clip}(Tv)

with :math:`v_0 = T^{+}u_0`, :math:`u_0` the onboard actuator model's surface positions (seed eq.
(4.30)) driven by the previous commands, passed through the same filter as the measured angular
accelerations (synchronized filtering), and :math:`\dot\omega_d` the NDI's (4.24) on the outer
loop's rate commands (4.26)–(4.27). The outer loop, the airspeed loop and the allocation are the NDI
kernel's (:mod:`.ndi_kernel`, :mod:`.alloc_kernel`).

Arrays: ``Pn, Sn`` = the NDI arrays of the controller (INDI is an NDIController); ``Pi`` (parameters)
and ``Si`` (state) below, from :func:`indi_buffers`.

==================  =====  =======================================================
``PI_TPINV``        0      :math:`T^{+}` (3×6, row-major), ``numpy.linalg.pinv`` of the ganging
``PI_HAS_SYNC``     18     1.0: the angular accelerations are filtered (synchronized filter on u0)
``PI_SYNC``         19     synchronized filter parameters (:func:`.sync_kernel.pack_sync`, 6)
``PI_ACT``          25     onboard actuator model parameters (``N_PACT(6)`` = 19)
==================  =====  =======================================================

==================  =====  =======================================================
``SI_U_MODEL``      0      actuator model output for the last command (6)
``SI_SYNC``         6      synchronized filter state (19)
``SI_WORK``         25     scratch of one step (``N_IWORK`` = 75; no meaning between steps)
``SI_ACT``          100    actuator model state (``N_SACT(6, frames)``)
==================  =====  =======================================================
"""

from __future__ import annotations

import numpy as np

from ..jit import kernel
from . import sync_kernel as fk
from . import ndi_kernel as nk
from .alloc_kernel import PA_CHLIM, redistributed_pinv
from .layout import M_PDOT, N_SURF, O_SURF, O_THROTTLE, O_WCMD

PI_TPINV = 0
PI_HAS_SYNC = 18
PI_SYNC = 19
PI_ACT = 25
N_PI = PI_ACT + nk.N_PACT(N_SURF)

SI_U_MODEL = 0
SI_SYNC = 6
SI_WORK = 25
# scratch offsets (from SI_WORK)
_W_WC, _W_F, _W_B, _W_WD, _W_U0, _W_V0, _W_G, _W_GI, _W_NU, _W_V, _W_U, _W_LO, _W_HI, _W_ONES = (
    0, 3, 6, 24, 27, 33, 36, 45, 54, 57, 60, 66, 69, 72)
N_IWORK = _W_ONES + 3  # 75
SI_ACT = SI_WORK + N_IWORK


def indi_buffers(ctrl, u0: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(Pi, Si)`` of an :class:`~aftc_flight.controllers.indi.INDIController`'s configuration
    (``allocator``, ``dt_s``, ``accel_filter``, its actuator model) with the surfaces at ``u0`` (rad).

    Raises
    ------
    ValueError
        A surface count other than the kernel's.
    """
    from .filters import ActuatorModel, SyncFilter

    t = np.asarray(ctrl.allocator.ganging, dtype=float)
    if t.shape != (N_SURF, 3):
        raise ValueError(f"compiled INDI needs {N_SURF} surfaces, got {t.shape[0]}")
    cfg = ctrl.allocator.config
    u0 = np.asarray(u0, dtype=float)
    act = ActuatorModel(ctrl.actuator[0], ctrl.actuator[1], ctrl.dt_s, N_SURF, cfg.u_min_rad, cfg.u_max_rad, u0,
                        ctrl._rate())
    sync = None
    if ctrl.accel_filter is not None:
        sync = SyncFilter(ctrl.accel_filter, ctrl.dt_s, N_SURF)
        sync.reset(u0)
    pa_act, sa_act = nk.pack_actuator(act)
    p_sy, s_sy = fk.pack_sync(sync, N_SURF)
    pi = np.zeros(N_PI)
    pi[PI_TPINV:PI_TPINV + 18] = np.linalg.pinv(t).ravel()
    pi[PI_HAS_SYNC] = 1.0 if sync is not None else 0.0
    pi[PI_SYNC:PI_SYNC + 6] = p_sy
    pi[PI_ACT:PI_ACT + pa_act.shape[0]] = pa_act
    si = np.zeros(SI_ACT + sa_act.shape[0])
    si[SI_U_MODEL:SI_U_MODEL + N_SURF] = u0
    si[SI_SYNC:SI_SYNC + s_sy.shape[0]] = s_sy
    si[SI_ACT:] = sa_act
    return pi, si


def pack_indi(ctrl) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Copies ``(Pn, Sn, Pi, Si)`` of an :class:`~aftc_flight.controllers.indi.INDIController` in its
    current state. Raises TypeError for anything else."""
    if not (isinstance(getattr(ctrl, "Pi", None), np.ndarray) and isinstance(getattr(ctrl, "Si", None), np.ndarray)):
        raise TypeError(f"pack_indi needs an INDIController, got {type(ctrl).__name__}")
    pn, sn = nk.pack_ndi(ctrl)
    return pn, sn, ctrl.Pi.copy(), ctrl.Si.copy()


@kernel(_nrt=False)
def _unsaturated_step(g, gi, nu, lim, v_pref, v_out):
    """First pass of the redistributed pseudo-inverse for a square :math:`g_{in}` with unit weights,
    :math:`g_{in}^{-1}` given: True and ``v_out`` set when the first
    pass of the redistributed pseudo-inverse stays within the channel limits and g_in is well
    conditioned (max |g| · max |g⁻¹| <= 1e6), else False."""
    mg = 0.0
    mi = 0.0
    for i in range(3):
        for j in range(3):
            # Python: max(map(abs, ...)): a NaN entry makes the product NaN only if it is the first
            # maximum; NaN never passes the limit test below either way
            if abs(g[i, j]) > mg or (i == 0 and j == 0):
                mg = abs(g[i, j])
            if abs(gi[i, j]) > mi or (i == 0 and j == 0):
                mi = abs(gi[i, j])
    if mg * mi > 1e6:
        return False
    u0 = nk.clip_float(v_pref[0], -lim[0], lim[0])
    u1 = nk.clip_float(v_pref[1], -lim[1], lim[1])
    u2 = nk.clip_float(v_pref[2], -lim[2], lim[2])
    r0 = nu[0] - (g[0, 0] * u0 + g[0, 1] * u1 + g[0, 2] * u2)
    r1 = nu[1] - (g[1, 0] * u0 + g[1, 1] * u1 + g[1, 2] * u2)
    r2 = nu[2] - (g[2, 0] * u0 + g[2, 1] * u1 + g[2, 2] * u2)
    c0 = u0 + (gi[0, 0] * r0 + gi[0, 1] * r1 + gi[0, 2] * r2)
    c1 = u1 + (gi[1, 0] * r0 + gi[1, 1] * r1 + gi[1, 2] * r2)
    c2 = u2 + (gi[2, 0] * r0 + gi[2, 1] * r1 + gi[2, 2] * r2)
    if not (-lim[0] - 1e-12 <= c0 <= lim[0] + 1e-12):
        return False
    if not (-lim[1] - 1e-12 <= c1 <= lim[1] + 1e-12):
        return False
    if not (-lim[2] - 1e-12 <= c2 <= lim[2] + 1e-12):
        return False
    v_out[0] = c0
    v_out[1] = c1
    v_out[2] = c2
    return True


@kernel
def indi_step(pn, sn, pi, si, meas, cmd, out):
    r"""One step of the INDI (module docstring). Writes ``out[O_SURF:O_SURF+6]``,
    ``out[O_THROTTLE]``, ``out[O_WCMD:O_WCMD+3]``; advances the NDI state (outer and airspeed
    integrators), the synchronized filter and the actuator model."""
    w = si[SI_WORK:SI_WORK + N_IWORK]
    wc = w[_W_WC:_W_WC + 3]
    f_in = w[_W_F:_W_F + 3]
    b = w[_W_B:_W_B + 3 * N_SURF].reshape((3, N_SURF))
    wd = w[_W_WD:_W_WD + 3]
    u0 = w[_W_U0:_W_U0 + N_SURF]
    v0 = w[_W_V0:_W_V0 + 3]
    g = w[_W_G:_W_G + 9].reshape((3, 3))
    gi = w[_W_GI:_W_GI + 9].reshape((3, 3))
    nu = w[_W_NU:_W_NU + 3]
    v = w[_W_V:_W_V + 3]
    u = w[_W_U:_W_U + N_SURF]
    pa = pn[nk.P_ALLOC:nk.P_ALLOC_END]
    nk.rate_command(pn, sn, meas, cmd, wc)
    um = si[SI_U_MODEL:SI_U_MODEL + N_SURF]
    if pi[PI_HAS_SYNC] != 0.0:
        fk.sync_step(pi[PI_SYNC:PI_SYNC + 6], si[SI_SYNC:SI_SYNC + 3 * N_SURF + 1], um, u0)
    else:
        for i in range(N_SURF):
            u0[i] = um[i]
    nk.onboard_inner(pn, meas, f_in, b)
    nk.accel_demand(pn, meas, wc, cmd, True, wd)
    for i in range(3):  # the increment ω̇_d − ω̇_0
        wd[i] = wd[i] - meas[M_PDOT + i]
    nk.ganged_gin(pa, b, g)
    tp = pi[PI_TPINV:PI_TPINV + 18].reshape((3, N_SURF))
    np.dot(tp, u0, v0)  # numpy's T^+ @ u0 (the same BLAS call)
    np.dot(g, v0, nu)
    for i in range(3):
        nu[i] = nu[i] + wd[i]
    lim = pa[PA_CHLIM:PA_CHLIM + 3]
    ok = nk.inv3(g, gi)
    if not (ok and _unsaturated_step(g, gi, nu, lim, v0, v)):
        _redistribute(g, nu, lim, v0, w, v)
    nk.to_surfaces(pa, v, u)
    nk.actuator_step(pi[PI_ACT:], si[SI_ACT:], u, um)
    for i in range(N_SURF):
        out[O_SURF + i] = u[i]
    out[O_THROTTLE] = nk.throttle(pn, sn, meas, cmd)
    for i in range(3):
        out[O_WCMD + i] = wc[i]


@kernel
def _redistribute(g, nu, lim, v0, w, v_out):
    """``redistributed_pinv(g_in, nu, -lim, lim, ones(3), u_pref=v0)`` (a channel saturates, or g_in is
    singular or ill-conditioned)."""
    lo = w[_W_LO:_W_LO + 3]
    hi = w[_W_HI:_W_HI + 3]
    ones = w[_W_ONES:_W_ONES + 3]
    for i in range(3):
        lo[i] = -lim[i]
        hi[i] = lim[i]
        ones[i] = 1.0
    redistributed_pinv(g, nu, lo, hi, ones, v0, v_out)
