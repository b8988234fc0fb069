r"""Compiled adaptive FTC (the seed's comparison [178], as reconstructed in
:mod:`aftc_flight.controllers.adaptive`) on flat arrays.

The one implementation of the adaptive FTC; :class:`~aftc_flight.controllers.adaptive.AdaptiveFTCController`
is its shell (set-up from the configuration, ``step`` compiled or uncompiled):

.. math::
    e = \omega - \omega_c,\quad \hat d = \hat W^T\phi(e),\quad \nu = \dot\omega_d - f_{in} - \hat d,\quad
    \hat W \leftarrow \mathrm{clip}(\hat W + \Delta t\,\Gamma(\phi e\,[\text{alarm}] - \sigma\hat W), \pm w_{max})

with the NDI's outer loop (4.26)–(4.27), inner demand (4.24) and allocation (:mod:`.ndi_kernel`).

Arrays: ``Pn, Sn`` = the NDI arrays of the controller; ``Pa`` (parameters) and ``Sa`` (state) below,
from :func:`adaptive_buffers`; ``nc`` = centres per axis.

==================  ========  ====================================================
``PA_NC``           0         centres per axis
``PA_WIDTH``        1         RBF width s (rad/s)
``PA_GAMMA``        2         Γ
``PA_SIGMA``        3         σ-modification
``PA_THR``          4         alarm threshold on ‖e‖ (rad/s)
``PA_PERSIST``      5         alarm persistence (s)
``PA_WMAX``         6         weight clip
``PA_DT``           7         dt (s)
``PA_CENTRES``      8         the centres (nc)
==================  ========  ====================================================

==================  ========  ====================================================
``SA_ALARM_T``      0         time ‖e‖ has exceeded the threshold (s)
``SA_ALARM``        1         1.0 once the alarm is raised (it latches, as the reference)
``SA_W``            2         weights Ŵ (3 × (1 + nc), row-major)
``SA_WORK``         2 + 3(1 + nc)  scratch of one step (no meaning between steps)
==================  ========  ====================================================
"""

from __future__ import annotations

import math

import numpy as np

from ..jit import kernel
from . import ndi_kernel as nk
from .layout import M_P, M_SURF, N_SURF, O_SURF, O_THROTTLE, O_WCMD

PA_NC, PA_WIDTH, PA_GAMMA, PA_SIGMA, PA_THR, PA_PERSIST, PA_WMAX, PA_DT, PA_CENTRES = range(9)
SA_ALARM_T, SA_ALARM, SA_W = 0, 1, 2
# scratch (from the work offset): wc 3, e 3, phi 3(1+nc), d_hat 3, f_in 3, b 18, wd 3, nu 3, u 6, ch 3, off 3
_N_FIXED_WORK = 3 + 3 + 3 + 3 + 18 + 3 + 3 + N_SURF + 3 + 3


def adaptive_buffers(ctrl) -> tuple[np.ndarray, np.ndarray]:
    """``(Pa, Sa)`` of an :class:`~aftc_flight.controllers.adaptive.AdaptiveFTCController`'s configuration
    (``ad``: :class:`~aftc_flight.controllers.defaults.AdaptiveGains`, ``centres``, ``dt_s``) at the start
    of a flight (weights 0, no alarm)."""
    ad = ctrl.ad
    nc = int(ctrl.centres.shape[0])
    pa = np.zeros(PA_CENTRES + nc)
    pa[PA_NC] = nc
    pa[PA_WIDTH] = ad.width_radps
    pa[PA_GAMMA] = ad.gamma
    pa[PA_SIGMA] = ad.sigma_mod
    pa[PA_THR] = ad.alarm_threshold_radps
    pa[PA_PERSIST] = ad.alarm_persistence_s
    pa[PA_WMAX] = ad.w_max_radps2
    pa[PA_DT] = ctrl.dt_s
    pa[PA_CENTRES:] = ctrl.centres
    nw = 3 * (1 + nc)
    return pa, np.zeros(SA_W + nw + nw + _N_FIXED_WORK)


def weights(pa: np.ndarray, sa: np.ndarray) -> np.ndarray:
    """Python side: view of the weights Ŵ (3 × (1 + nc)) in ``sa``."""
    nw = 3 * (1 + int(pa[PA_NC]))
    return sa[SA_W:SA_W + nw].reshape((3, nw // 3))


def compensation(pa: np.ndarray, sa: np.ndarray) -> np.ndarray:
    """Python side: view of the last step's compensation d̂ (rad/s², 3) in the scratch of ``sa``."""
    nw = 3 * (1 + int(pa[PA_NC]))
    o = SA_W + 2 * nw
    return sa[o + 6:o + 9]


def pack_adaptive(ctrl) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Copies ``(Pn, Sn, Pa, Sa)`` of an :class:`~aftc_flight.controllers.adaptive.AdaptiveFTCController`
    in its current state. Raises TypeError for anything else."""
    if not (isinstance(getattr(ctrl, "Pa", None), np.ndarray) and isinstance(getattr(ctrl, "Sa", None), np.ndarray)):
        raise TypeError(f"pack_adaptive needs an AdaptiveFTCController, got {type(ctrl).__name__}")
    pn, sn = nk.pack_ndi(ctrl)
    return pn, sn, ctrl.Pa.copy(), ctrl.Sa.copy()


@kernel
def adaptive_step(pn, sn, pa, sa, meas, cmd, out):
    """One step of the adaptive FTC (module docstring). Writes ``out[O_SURF:O_SURF+6]``,
    ``out[O_THROTTLE]``, ``out[O_WCMD:O_WCMD+3]``; advances the NDI state, the alarm and the weights."""
    nc = int(pa[PA_NC])
    m1 = 1 + nc
    nw = 3 * m1
    o = SA_W + nw
    phi = sa[o:o + nw].reshape((3, m1))
    o += nw
    wc = sa[o:o + 3]
    e = sa[o + 3:o + 6]
    d_hat = sa[o + 6:o + 9]
    f_in = sa[o + 9:o + 12]
    b = sa[o + 12:o + 12 + 3 * N_SURF].reshape((3, N_SURF))
    o2 = o + 12 + 3 * N_SURF
    wd = sa[o2:o2 + 3]
    nu = sa[o2 + 3:o2 + 6]
    u = sa[o2 + 6:o2 + 6 + N_SURF]
    ch = sa[o2 + 6 + N_SURF:o2 + 9 + N_SURF]
    off = sa[o2 + 9 + N_SURF:o2 + 12 + N_SURF]
    w = sa[SA_W:SA_W + nw].reshape((3, m1))
    dt = pa[PA_DT]
    nk.rate_command(pn, sn, meas, cmd, wc)
    for i in range(3):
        e[i] = meas[M_P + i] - wc[i]
    # np.linalg.norm of a 3-vector: sqrt of the sum of squares
    if math.sqrt(e[0] * e[0] + e[1] * e[1] + e[2] * e[2]) > pa[PA_THR]:
        sa[SA_ALARM_T] += dt
    else:
        sa[SA_ALARM_T] = 0.0
    if sa[SA_ALARM_T] >= pa[PA_PERSIST]:
        sa[SA_ALARM] = 1.0
    s2 = 2.0 * pa[PA_WIDTH] * pa[PA_WIDTH]
    for i in range(3):  # rbf_features
        phi[i, 0] = 1.0
        for j in range(nc):
            x = e[i] - pa[PA_CENTRES + j]
            phi[i, 1 + j] = np.exp(-(x * x) / s2)
    for i in range(3):  # np.sum(w * phi, axis=1)
        acc = 0.0
        for j in range(m1):
            acc += w[i, j] * phi[i, j]
        d_hat[i] = acc
    nk.onboard_inner(pn, meas, f_in, b)
    nk.accel_demand(pn, meas, wc, cmd, True, wd)
    for i in range(3):  # ν = ω̇_d − f_in (4.23), then − d̂
        nu[i] = (wd[i] - f_in[i]) - d_hat[i]
        off[i] = 0.0
    nk.allocate(pn[nk.P_ALLOC:nk.P_ALLOC_END], sn[nk.S_ALLOC:nk.S_ALLOC_END], b, nu,
                meas[M_SURF:M_SURF + N_SURF], off, u, ch)
    g = pa[PA_GAMMA]
    sig = pa[PA_SIGMA]
    wmax = pa[PA_WMAX]
    active = sa[SA_ALARM] != 0.0
    for i in range(3):  # adaptive.weight_update
        for j in range(m1):
            drive = phi[i, j] * e[i] if active else 0.0
            wn = w[i, j] + dt * g * (drive - sig * w[i, j])
            w[i, j] = min(max(wn, -wmax), wmax)
    for i in range(N_SURF):
        out[O_SURF + i] = u[i]
    out[O_THROTTLE] = nk.throttle(pn, sn, meas, cmd)
    for i in range(3):
        out[O_WCMD + i] = wc[i]
