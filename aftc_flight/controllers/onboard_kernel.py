r"""Compiled onboard model of the YF-22 (seed eqs. (4.1)–(4.6), (4.18)–(4.19), (4.22), (4.25)).

The numba twin of :class:`aftc_flight.flight.onboard.AirframeOnboard` (``inner`` and ``outer_f``),
which is the reference: same equations, same order of floating-point operations, so the results are
equal to rounding (``tests/fast/test_fast_ndi.py``). The derivative tables are packed once, after the
scenario's ``model_error`` factors have been applied by
:func:`aftc_flight.airframe.onboard.build_tables`, into a flat float64 array ``P_model``:

=================  =====  =======================================================================
name               index  content
=================  =====  =======================================================================
``PM_DMDX``        0      3×6 moment per Pa of q̄ over (1, α, β, p̂, q̂, r̂), row-major (roll, pitch, yaw)
``PM_J``           18     3×3 inertia J (kg m²), row-major
``PM_JINV``        27     3×3 J⁻¹
``PM_GPA``         36     3×6 J⁻¹ ∂M/∂u per Pa of q̄ (rad/s² per rad per Pa), one column per surface
``PM_CL_X``        54     CL per (1, α, β, p̂, q̂, r̂)
``PM_CY_X``        60     CY per (1, α, β, p̂, q̂, r̂)
``PM_CL_U``        66     CL per rad of each surface (6)
``PM_CY_U``        72     CY per rad of each surface (6)
``PM_SPAN``        78     span b (m)
``PM_CHORD``       79     mean chord c̄ (m)
``PM_AREA``        80     wing area S (m²)
``PM_MASS``        81     mass (kg)
``PM_TMAX``        82     maximum thrust (N)
``PM_G``           83     gravity used by f_out (m/s²)
=================  =====  =======================================================================

``N_PMODEL`` = 84. Measured inputs use the layout of :mod:`aftc_flight.controllers.layout` (``meas``).

The kernels allocate nothing and are compiled with ``_nrt=False`` (no reference counting: a numba
function that holds array arguments across an opaque call pays two atomic operations per array,
~10-15 ns each on a loaded 2-core VM; see :mod:`aftc_flight.controllers.ndi_kernel`).
"""

from __future__ import annotations

import math

import numpy as np

from ..jit import kernel
from .layout import (M_ALPHA, M_BETA, M_P, M_PHI, M_Q, M_QBAR, M_R, M_SURF, M_THETA, M_THROTTLE,
                     M_VT, N_SURF)

PM_DMDX = 0
PM_J = 18
PM_JINV = 27
PM_GPA = 36
PM_CL_X = 54
PM_CY_X = 60
PM_CL_U = 66
PM_CY_U = 72
PM_SPAN = 78
PM_CHORD = 79
PM_AREA = 80
PM_MASS = 81
PM_TMAX = 82
PM_G = 83
N_PMODEL = 84

G0_MPS2 = 9.80665


def pack_onboard(model) -> np.ndarray:
    """Flat parameter array ``P_model`` (layout in the module docstring) of an onboard model.

    Parameters
    ----------
    model : aftc_flight.flight.onboard.AirframeOnboard or aftc_flight.airframe.onboard.OnboardModel
        The controller's model, model-error factors already applied (they live in its tables).

    Returns
    -------
    ndarray (N_PMODEL,)

    Raises
    ------
    TypeError
        For any other model (a kernel cannot call back into an arbitrary Python model).
    """
    inner = getattr(model, "model", model)
    if not all(hasattr(inner, a) for a in ("_g_per_pa", "data", "mass_kg", "max_thrust_n")):
        raise TypeError(f"pack_onboard needs the airframe's OnboardModel (or AirframeOnboard), "
                        f"got {type(model).__name__}")
    if np.shape(inner._g_per_pa) != (3, N_SURF):
        raise ValueError(f"compiled onboard model needs {N_SURF} surfaces, got {np.shape(inner._g_per_pa)[1]}")
    d = inner.data
    p = np.zeros(N_PMODEL)
    try:  # the per-step tables the reference itself uses (same numbers, bit for bit)
        dm_dx, j, jinv = inner._dm_dx_l, inner._j_l, inner._jinv_l
        (sl, sy), (ul, uy) = inner._cl_cy_state_l, inner._cl_cy_surf_l
    except AttributeError as e:
        raise TypeError(f"pack_onboard: the onboard model's per-step tables changed ({e}); "
                        "update aftc_flight/fast/onboard_kernel.py") from None
    p[PM_DMDX:PM_DMDX + 18] = np.asarray(dm_dx, dtype=float).ravel()
    p[PM_J:PM_J + 9] = np.asarray(j, dtype=float).ravel()
    p[PM_JINV:PM_JINV + 9] = np.asarray(jinv, dtype=float).ravel()
    p[PM_GPA:PM_GPA + 18] = np.asarray(inner._g_per_pa, dtype=float).ravel()
    p[PM_CL_X:PM_CL_X + 6] = sl
    p[PM_CY_X:PM_CY_X + 6] = sy
    p[PM_CL_U:PM_CL_U + 6] = ul
    p[PM_CY_U:PM_CY_U + 6] = uy
    p[PM_SPAN] = d.span_m
    p[PM_CHORD] = d.chord_m
    p[PM_AREA] = d.wing_area_m2
    p[PM_MASS] = inner.mass_kg
    p[PM_TMAX] = inner.max_thrust_n
    p[PM_G] = G0_MPS2
    return p


@kernel(_nrt=False)
def onboard_f_in3(pm, meas):
    """f of :func:`onboard_inner` alone, as a tuple ``(f_p, f_q, f_r)`` (rad/s², no allocation)."""
    vt = meas[M_VT]
    p = meas[M_P]
    q = meas[M_Q]
    r = meas[M_R]
    qbar = meas[M_QBAR]
    k = 0.5 / vt
    span = pm[PM_SPAN]
    x1 = meas[M_ALPHA]
    x2 = meas[M_BETA]
    x3 = p * span * k
    x4 = q * pm[PM_CHORD] * k
    x5 = r * span * k
    o = PM_DMDX
    m00 = qbar * (pm[o] + pm[o + 1] * x1 + pm[o + 2] * x2 + pm[o + 3] * x3 + pm[o + 4] * x4 + pm[o + 5] * x5)
    o = PM_DMDX + 6
    m01 = qbar * (pm[o] + pm[o + 1] * x1 + pm[o + 2] * x2 + pm[o + 3] * x3 + pm[o + 4] * x4 + pm[o + 5] * x5)
    o = PM_DMDX + 12
    m02 = qbar * (pm[o] + pm[o + 1] * x1 + pm[o + 2] * x2 + pm[o + 3] * x3 + pm[o + 4] * x4 + pm[o + 5] * x5)
    j = PM_J
    jw0 = pm[j] * p + pm[j + 1] * q + pm[j + 2] * r
    jw1 = pm[j + 3] * p + pm[j + 4] * q + pm[j + 5] * r
    jw2 = pm[j + 6] * p + pm[j + 7] * q + pm[j + 8] * r
    g0 = m00 - (q * jw2 - r * jw1)
    g1 = m01 - (r * jw0 - p * jw2)
    g2 = m02 - (p * jw1 - q * jw0)
    a = PM_JINV
    return (pm[a] * g0 + pm[a + 1] * g1 + pm[a + 2] * g2,
            pm[a + 3] * g0 + pm[a + 4] * g1 + pm[a + 5] * g2,
            pm[a + 6] * g0 + pm[a + 7] * g1 + pm[a + 8] * g2)


@kernel(_nrt=False)
def onboard_inner(pm, meas, f_in_out, b_out):
    r"""Inner-loop model f(x), B(x) of seed eqs. (4.18)–(4.19), (4.22) at the measured state.

    .. math:: \dot\omega = f(x) + B u,\quad f = J^{-1}(\bar q S\,[b C_{l0}, \bar c C_{m0}, b C_{n0}]
              - \omega\times J\omega),\quad B = \bar q\,J^{-1}\partial M/\partial u

    (rigid-body form of the garbled (4.1)–(4.3), Stevens & Lewis eq. 1.7-4; see
    :mod:`aftc_flight.airframe.onboard`). Same operations as ``OnboardModel.inner``.

    Parameters
    ----------
    pm : ndarray (N_PMODEL,)
        From :func:`pack_onboard` (or any array whose first ``N_PMODEL`` entries are that).
    meas : ndarray (N_MEAS,)
    f_in_out : ndarray (3,)
        Written: f in rad/s².
    b_out : ndarray (3, 6)
        Written: per-surface effectiveness, rad/s² per rad.
    """
    f0, f1, f2 = onboard_f_in3(pm, meas)
    f_in_out[0] = f0
    f_in_out[1] = f1
    f_in_out[2] = f2
    qbar = meas[M_QBAR]
    for i in range(3):
        for s in range(N_SURF):
            b_out[i, s] = qbar * pm[PM_GPA + N_SURF * i + s]


@kernel(_nrt=False)
def gamma_mu(alpha_rad, beta_rad, phi_rad, theta_rad):
    r"""Flight-path angle γ and wind-axis bank μ (as :func:`aftc_flight.airframe.kinematics.gamma_mu`).

    .. math:: \sin\gamma = c_\alpha c_\beta s_\theta - s_\beta s_\phi c_\theta - s_\alpha c_\beta c_\phi c_\theta,\quad
              \tan\mu = \frac{c_\alpha s_\beta s_\theta + c_\beta s_\phi c_\theta - s_\alpha s_\beta c_\phi c_\theta}
              {s_\alpha s_\theta + c_\alpha c_\phi c_\theta}
    """
    ca = math.cos(alpha_rad)
    sa = math.sin(alpha_rad)
    cb = math.cos(beta_rad)
    sb = math.sin(beta_rad)
    cf = math.cos(phi_rad)
    sf = math.sin(phi_rad)
    ct = math.cos(theta_rad)
    st = math.sin(theta_rad)
    c02 = -ca * cb * st + sb * sf * ct + sa * cb * cf * ct
    c12 = ca * sb * st + cb * sf * ct - sa * sb * cf * ct
    c22 = sa * st + ca * cf * ct
    return -math.asin(max(-1.0, min(1.0, c02))), math.atan2(c12, c22)


@kernel(_nrt=False)
def onboard_outer_f3(pm, meas):
    r"""Outer-loop terms [f_β, f_α, f_μ] of seed eqs. (4.4)–(4.6), (4.25) at the measured state.

    .. math::
        f_\beta = (a_{w,y}+g_{w,y})/V,\quad f_\alpha = (a_{w,z}+g_{w,z})/(V\cos\beta),\quad
        f_\mu = -\tan\beta\,(a_{w,z}+g_{w,z})/V + \tan\gamma\,[\cos\mu\,(a_{w,y}+g_{w,y})
        - \sin\mu\,(a_{w,z}+g_{w,z})]/V

    with the seed's (4.4) gravity term corrected to :math:`mg\cos\gamma\sin\mu` (printed
    :math:`\sin\gamma`) and the thrust side-force term kept in (4.6), exactly as
    :meth:`aftc_flight.airframe.onboard.OnboardModel.f_out` (the reference) at the measured surface
    positions and throttle.
    """
    alpha = meas[M_ALPHA]
    beta = meas[M_BETA]
    gamma, mu = gamma_mu(alpha, beta, meas[M_PHI], meas[M_THETA])
    vt = meas[M_VT]
    p = meas[M_P]
    q = meas[M_Q]
    r = meas[M_R]
    k = 0.5 / vt
    span = pm[PM_SPAN]
    x1 = alpha
    x2 = beta
    x3 = p * span * k
    x4 = q * pm[PM_CHORD] * k
    x5 = r * span * k
    dl = 0.0
    dy = 0.0
    for s in range(N_SURF):
        dl += pm[PM_CL_U + s] * meas[M_SURF + s]
    for s in range(N_SURF):
        dy += pm[PM_CY_U + s] * meas[M_SURF + s]
    qs = meas[M_QBAR] * pm[PM_AREA]
    o = PM_CL_X
    lift = qs * (pm[o] + pm[o + 1] * x1 + pm[o + 2] * x2 + pm[o + 3] * x3 + pm[o + 4] * x4
                 + pm[o + 5] * x5 + dl)
    o = PM_CY_X
    side = qs * (pm[o] + pm[o + 1] * x1 + pm[o + 2] * x2 + pm[o + 3] * x3 + pm[o + 4] * x4
                 + pm[o + 5] * x5 + dy)
    t = pm[PM_TMAX] * meas[M_THROTTLE]
    sa = math.sin(alpha)
    ca = math.cos(alpha)
    sb = math.sin(beta)
    cb = math.cos(beta)
    m = pm[PM_MASS]
    g = pm[PM_G]
    ay = (side - t * ca * sb) / m + g * math.cos(gamma) * math.sin(mu)
    az = (-lift - t * sa) / m + g * math.cos(gamma) * math.cos(mu)
    return (ay / vt, az / (vt * cb),
            -math.tan(beta) * az / vt + math.tan(gamma) * (math.cos(mu) * ay - math.sin(mu) * az) / vt)


@kernel(_nrt=False)
def onboard_outer_f(pm, meas, f_out_out):
    """[f_β, f_α, f_μ] of :func:`onboard_outer_f3` (seed eqs. (4.4)–(4.6)) written into ``f_out_out`` (3,)."""
    f0, f1, f2 = onboard_outer_f3(pm, meas)
    f_out_out[0] = f0
    f_out_out[1] = f1
    f_out_out[2] = f2
