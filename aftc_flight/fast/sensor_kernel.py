r"""Compiled truth snapshot and sensor model of the YF-22 loop (numba, float64 arrays).

The reference implementations are :meth:`aftc_flight.airframe.jsbsim_plant.JSBSimPlant.truth` (raw
JSBSim properties → SI truth, with :func:`~aftc_flight.airframe.kinematics.wind_angles` and
:func:`~aftc_flight.airframe.jsbsim_plant.ned_from_origin`) and
:meth:`aftc_flight.flight.sensors.SensorModel.measure` (truth + bias + N(0, σ²), the filtered-gyro
angular acceleration). Every operation is written in the reference's order so that the results are
equal bit for bit (``tests/fast/test_fast_loop.py`` checks the whole loop against the reference).

Arrays
------
``raw`` (:data:`N_RAW`): the JSBSim properties of :data:`RAW_PROPS`, in that order, as read after a frame.
``tr`` (:data:`N_TR`): the truth in SI (indices ``T_*``).
``sp`` (:data:`N_SP`): sensor-model parameters (indices ``SP_*``), built by :func:`pack_sensor_params`.
``ss`` (:data:`N_SS`): sensor-model state (low-pass state, previous filtered rate).
``z``: one row of pre-drawn standard normals for this measurement (see :func:`noise_columns`).
``meas``: :mod:`aftc_flight.controllers.layout` ``M_*``.

Random numbers: the reference draws, per measurement, ``standard_normal(3)`` for the rates and
``standard_normal(3)`` for β, α, μ when any σ is non-zero, then one ``normal(0, σ)`` for each of
φ, θ, ψ, V_t, h whose σ is non-zero (``normal(0, σ) = 0 + σ·standard_normal()`` in numpy). numpy's
Generator fills ``standard_normal((n, k))`` with the same sequential draws, so one block drawn before the
loop gives the reference's stream exactly (tested).
"""

from __future__ import annotations

import math

import numpy as np

from ..jit import kernel
from ..controllers import layout as L

FT = 0.3048
PSF = 47.880258889
DEG2RAD = math.pi / 180.0

#: JSBSim properties read after each frame (order of the ``raw`` array)
RAW_PROPS = (
    "simulation/sim-time-sec", "aero/alpha-rad", "aero/beta-rad", "attitude/phi-rad", "attitude/theta-rad",
    "attitude/psi-rad", "velocities/p-aero-rad_sec", "velocities/q-aero-rad_sec", "velocities/r-aero-rad_sec",
    "velocities/p-rad_sec", "velocities/q-rad_sec", "velocities/r-rad_sec", "accelerations/pdot-rad_sec2",
    "accelerations/qdot-rad_sec2", "accelerations/rdot-rad_sec2", "velocities/vt-fps", "aero/qbar-psf",
    "position/h-sl-ft", "position/h-agl-ft", "position/lat-geod-deg", "position/long-gc-deg",
    "fcs/throttle-pos-norm",
)
R_T, R_ALPHA, R_BETA, R_PHI, R_THETA, R_PSI, R_PA, R_QA, R_RA, R_PB, R_QB, R_RB = range(12)
R_PDOT, R_QDOT, R_RDOT, R_VT, R_QBAR, R_H, R_HAGL, R_LAT, R_LON, R_THR = range(12, 22)
R_POS = 22  # fcs/<s>/pos-rad for the six surfaces
N_RAW = R_POS + L.N_SURF

# -- truth (SI) --
T_T = 0
T_P, T_Q, T_R = 1, 2, 3            # inertial body rates (gyro)
T_PDOT, T_QDOT, T_RDOT = 4, 5, 6
T_BETA, T_ALPHA, T_MU = 7, 8, 9
T_PHI, T_THETA, T_PSI, T_GAMMA = 10, 11, 12, 13
T_VT, T_ALT, T_QBAR, T_THR = 14, 15, 16, 17
T_SURF = 18                        # 18..23
T_LAT, T_LON, T_N, T_E, T_D = 24, 25, 26, 27, 28
T_PA, T_QA, T_RA, T_AGL = 29, 30, 31, 32   # only for the plant's status checks
N_TR = 33

# -- sensor parameters --
SP_DT = 0
SP_FILTERED = 1                    # 1.0: filtered_gyro, 0.0: ideal
SP_NOISY = 2                       # 1.0: the six rate/angle draws happen
SP_B = 3                           # low-pass b0, b1, b2 at 3..5
SP_A = 6                           # a1, a2 at 6..7 (a0 = 1)
SP_OMEGA_BIAS, SP_OMEGA_SIG = 8, 11
SP_XOUT_BIAS, SP_XOUT_SIG = 14, 17
#: per scalar channel phi, theta, psi, vt, alt: bias, sigma, column of its draw in z (-1: none)
SP_SCALAR = 20
N_SP = SP_SCALAR + 3 * 5
SCALAR_CHANNELS = ("phi", "theta", "psi", "vt", "alt")

# -- sensor state --
SS_Z = 0        # DF-II-T state z[0] (3), z[1] (3)
SS_PREV = 6     # previous filtered rates (3)
N_SS = 9

# -- plant constants for the truth (origin of the NED frame) --
PC_LAT0, PC_LON0, PC_ALT0, PC_RMER, PC_RNORM, PC_COSLAT0, PC_HAS_ORIGIN = range(7)
N_PC = 7


def noise_columns(sigmas: dict[str, float]) -> tuple[bool, list[str]]:
    """Which draws one reference measurement makes: ``(noisy, [signal per column])``.

    ``sigmas``: the sensor model's σ per signal name (``SensorModel._sig``).
    """
    noisy = any(v > 0 for v in sigmas.values())
    cols = ["p", "q", "r", "beta", "alpha", "mu"] if noisy else []
    cols += [c for c in SCALAR_CHANNELS if sigmas[c] > 0]
    return noisy, cols


def pack_sensor_params(sensors) -> tuple[np.ndarray, np.ndarray, int]:
    """``(sp, ss, n_draws)`` from a reset :class:`~aftc_flight.flight.sensors.SensorModel`
    (after its reset and its first measurement: the state continues the reference's)."""
    sp = np.zeros(N_SP)
    ss = np.zeros(N_SS)
    sp[SP_DT] = sensors.dt_s
    noisy, cols = noise_columns(sensors._sig)
    sp[SP_NOISY] = 1.0 if noisy else 0.0
    sp[SP_OMEGA_BIAS:SP_OMEGA_BIAS + 3] = sensors._omega_bias
    sp[SP_OMEGA_SIG:SP_OMEGA_SIG + 3] = sensors._omega_sig
    sp[SP_XOUT_BIAS:SP_XOUT_BIAS + 3] = sensors._xout_bias
    sp[SP_XOUT_SIG:SP_XOUT_SIG + 3] = sensors._xout_sig
    for i, c in enumerate(SCALAR_CHANNELS):
        sp[SP_SCALAR + 3 * i] = sensors._bias[c]
        sp[SP_SCALAR + 3 * i + 1] = sensors._sig[c]
        sp[SP_SCALAR + 3 * i + 2] = cols.index(c) if c in cols else -1
    if sensors._lp is not None:
        lp = sensors._lp
        if lp.order != 2 or lp._al[0] != 1.0:
            raise ValueError("compiled sensor model: the angular-acceleration filter must be second order")
        sp[SP_FILTERED] = 1.0
        sp[SP_B:SP_B + 3] = lp._bl
        sp[SP_A:SP_A + 2] = lp._al[1:]
        ss[SS_Z:SS_Z + 3] = lp._zl[0]
        ss[SS_Z + 3:SS_Z + 6] = lp._zl[1]
        ss[SS_PREV:SS_PREV + 3] = sensors._prev
    return sp, ss, len(cols)


def pack_plant_constants(origin) -> np.ndarray:
    """NED-origin constants of :func:`~aftc_flight.airframe.jsbsim_plant.ned_from_origin` (same
    expressions, evaluated once): ``origin = (lat0_deg, lon0_deg, alt0_m)`` or None."""
    from ..airframe.jsbsim_plant import _WGS84_A_M, _WGS84_E2

    pc = np.zeros(N_PC)
    if origin is None:
        return pc
    lat0, lon0, alt0 = (float(v) for v in origin)
    phi0 = math.radians(lat0)
    w = 1.0 - _WGS84_E2 * math.sin(phi0) ** 2
    pc[PC_LAT0], pc[PC_LON0], pc[PC_ALT0] = lat0, lon0, alt0
    pc[PC_RMER] = _WGS84_A_M * (1.0 - _WGS84_E2) / w**1.5 + alt0
    pc[PC_RNORM] = _WGS84_A_M / math.sqrt(w) + alt0
    pc[PC_COSLAT0] = math.cos(phi0)
    pc[PC_HAS_ORIGIN] = 1.0
    return pc


def truth_from_python(t, plant_truth) -> np.ndarray:
    """The ``tr`` array of a :class:`~aftc_flight.flight.sensors.Truth` (``t``) plus the plant
    snapshot's aerodynamic rates and height above ground (``plant_truth``, may be None)."""
    tr = np.zeros(N_TR)
    tr[T_T] = t.t_s
    tr[T_P:T_P + 3] = t.omega_radps
    tr[T_PDOT:T_PDOT + 3] = t.omega_dot_radps2
    tr[T_BETA:T_BETA + 3] = t.x_out_rad
    tr[T_PHI], tr[T_THETA], tr[T_PSI], tr[T_GAMMA] = t.phi_rad, t.theta_rad, t.psi_rad, t.gamma_rad
    tr[T_VT], tr[T_ALT], tr[T_QBAR], tr[T_THR] = t.vt_mps, t.alt_m, t.qbar_pa, t.throttle
    tr[T_SURF:T_SURF + L.N_SURF] = t.surf_pos_rad
    tr[T_LAT], tr[T_LON], tr[T_N], tr[T_E], tr[T_D] = t.lat_deg, t.lon_deg, t.n_m, t.e_m, t.d_m
    if plant_truth is not None:
        tr[T_PA], tr[T_QA], tr[T_RA] = plant_truth.p_radps, plant_truth.q_radps, plant_truth.r_radps
        tr[T_AGL] = plant_truth.alt_agl_m
    return tr


@kernel
def wind_angles_k(alpha, beta, phi, theta, psi):
    """(χ, γ, μ) exactly as :func:`aftc_flight.airframe.kinematics.wind_angles` (same operations)."""
    ca, sa = math.cos(alpha), math.sin(alpha)
    cb, sb = math.cos(beta), math.sin(beta)
    cf, sf = math.cos(phi), math.sin(phi)
    ct, st = math.cos(theta), math.sin(theta)
    cp, sp = math.cos(psi), math.sin(psi)
    w00, w02 = ca * cb, sa * cb
    b0, b1, b2 = (ct * cp, sf * st * cp - cf * sp, cf * st * cp + sf * sp)
    d0, d1, d2 = (ct * sp, sf * st * sp + cf * cp, cf * st * sp - sf * cp)
    e0, e1, e2 = (-st, sf * ct, cf * ct)
    c00 = w00 * b0 + sb * b1 + w02 * b2
    c01 = w00 * d0 + sb * d1 + w02 * d2
    c02 = w00 * e0 + sb * e1 + w02 * e2
    c12 = -ca * sb * e0 + cb * e1 + -sa * sb * e2
    c22 = -sa * e0 + ca * e2
    gamma = -math.asin(max(-1.0, min(1.0, c02)))
    mu = math.atan2(c12, c22)
    chi = math.atan2(c01, c00)
    return chi, gamma, mu


@kernel
def truth_from_raw(raw, pc, tr):
    """Raw JSBSim reads → SI truth ``tr`` (JSBSimPlant.truth + JSBSimIO.truth, same arithmetic)."""
    alpha = raw[R_ALPHA]
    beta = raw[R_BETA]
    phi = raw[R_PHI]
    theta = raw[R_THETA]
    psi = raw[R_PSI]
    if (math.isfinite(alpha) and math.isfinite(beta) and math.isfinite(phi) and math.isfinite(theta)
            and math.isfinite(psi)):
        _, gamma, mu = wind_angles_k(alpha, beta, phi, theta, psi)
    else:
        gamma = math.nan
        mu = math.nan
    h_m = raw[R_H] * FT
    if pc[PC_HAS_ORIGIN] != 0.0:
        dlon = (raw[R_LON] - pc[PC_LON0] + 180.0) % 360.0 - 180.0
        n_m = (raw[R_LAT] - pc[PC_LAT0]) * DEG2RAD * pc[PC_RMER]
        e_m = dlon * DEG2RAD * pc[PC_RNORM] * pc[PC_COSLAT0]
        d_m = pc[PC_ALT0] - h_m
    else:
        n_m = 0.0
        e_m = 0.0
        d_m = 0.0
    tr[T_T] = raw[R_T]
    tr[T_P] = raw[R_PB]
    tr[T_Q] = raw[R_QB]
    tr[T_R] = raw[R_RB]
    tr[T_PDOT] = raw[R_PDOT]
    tr[T_QDOT] = raw[R_QDOT]
    tr[T_RDOT] = raw[R_RDOT]
    tr[T_BETA] = beta
    tr[T_ALPHA] = alpha
    tr[T_MU] = mu
    tr[T_PHI] = phi
    tr[T_THETA] = theta
    tr[T_PSI] = psi
    tr[T_GAMMA] = gamma
    tr[T_VT] = raw[R_VT] * FT
    tr[T_ALT] = h_m
    tr[T_QBAR] = raw[R_QBAR] * PSF
    tr[T_THR] = raw[R_THR]
    for i in range(L.N_SURF):
        tr[T_SURF + i] = raw[R_POS + i]
    tr[T_LAT] = raw[R_LAT]
    tr[T_LON] = raw[R_LON]
    tr[T_N] = n_m
    tr[T_E] = e_m
    tr[T_D] = d_m
    tr[T_PA] = raw[R_PA]
    tr[T_QA] = raw[R_QA]
    tr[T_RA] = raw[R_RA]
    tr[T_AGL] = raw[R_HAGL] * FT


@kernel
def plant_finite(tr):
    """``JSBSimPlant.Truth.finite()`` on the ``tr`` array."""
    return (math.isfinite(tr[T_ALPHA]) and math.isfinite(tr[T_BETA]) and math.isfinite(tr[T_PHI])
            and math.isfinite(tr[T_THETA]) and math.isfinite(tr[T_PA]) and math.isfinite(tr[T_QA])
            and math.isfinite(tr[T_RA]) and math.isfinite(tr[T_PDOT]) and math.isfinite(tr[T_QDOT])
            and math.isfinite(tr[T_RDOT]) and math.isfinite(tr[T_VT]) and math.isfinite(tr[T_ALT]))


#: measured index of each sensor-fault channel (``flight.sensors.FAULT_CHANNELS`` order:
#: p q r alpha beta phi theta psi vt)
SF_MEAS_INDEX = (L.M_P, L.M_Q, L.M_R, L.M_ALPHA, L.M_BETA, L.M_PHI, L.M_THETA, L.M_PSI, L.M_VT)
SENSOR_MODE_CODES = {"bias": 0, "drift": 1, "noise": 2, "stuck": 3, "spike": 4, "scale": 5, "fdi": 6}
SFI_CH, SFI_MODE, SFI_LATCHED, SFI_ONSET, SFI_PROB, SFI_ROW = 0, 1, 2, 3, 4, 5
SFI_COLS = 6


def pack_sensor_faults(sensors, t_grid: np.ndarray, row0: int) -> tuple[np.ndarray, np.ndarray]:
    """``(sfi, sfd)`` of the sensor model's faults (after its first measurement): per fault
    ``[channel, mode, onset latched, onset value, spike probability, row]`` and, per fault, two rows of
    ``sfd`` (rows ``row``, ``row + 1`` of the loop's fault-data array, ``row0`` the first): the shape's
    values on the step grid and the fault's own pre-drawn random numbers (one per measurement, as
    ``apply_sensor_mode`` draws them: a standard normal for ``noise``, a uniform for ``spike``,
    continuing the fault's Generator)."""
    from ..flight.sensors import FAULT_CHANNELS

    n = t_grid.shape[0]
    sfi = np.zeros((len(sensors.faults), SFI_COLS))
    sfd = np.zeros((2 * len(sensors.faults), n))
    for i, (ch, f) in enumerate(sensors.faults):
        sfi[i, SFI_ROW] = row0 + 2 * i
        sfi[i, SFI_CH] = FAULT_CHANNELS.index(ch)
        sfi[i, SFI_MODE] = SENSOR_MODE_CODES[f.mode]
        sfi[i, SFI_LATCHED] = 0.0 if f._onset_value is None else 1.0
        sfi[i, SFI_ONSET] = 0.0 if f._onset_value is None else f._onset_value
        sfi[i, SFI_PROB] = f.probability
        if f.mode == "spike" and not 0.0 <= f.probability <= 1.0:
            raise ValueError(f"spike: probability must be in [0, 1], got {f.probability}")
        sfd[2 * i] = np.asarray(f.shape.values(t_grid), dtype=float)
        if f.mode == "noise":
            sfd[2 * i + 1] = f._rng.standard_normal(n)
        elif f.mode == "spike":
            sfd[2 * i + 1] = f._rng.random(n)
    return sfi, sfd


def pack_links(bank, row0: int, with_active: bool, n_columns: int) -> tuple[np.ndarray, np.ndarray]:
    """``(index, rows)`` of a :class:`~aftc_flight.flight.links.LinkBank` in its current state: per
    column the first of its rows (-1: not linked), and per linked column the rows ``[source index of
    the delivered sample per step, sent-sample history (updated in place)]`` (+ ``[fault window
    flag]`` with ``with_active``), placed from row ``row0`` of the loop's fault-data array."""
    index = np.full(n_columns, -1.0)
    if bank is not None and len(bank.columns) != n_columns:
        raise ValueError(f"compiled loop: link bank has {len(bank.columns)} columns, expected {n_columns}")
    per = 3 if with_active else 2
    if bank is None or not bank.linked:
        return index, np.zeros((0, 0))
    n = bank.n
    rows = np.zeros((per * len(bank.linked), n))
    for j, c in enumerate(bank.linked):
        index[c] = row0 + per * j
        rows[per * j] = np.asarray(bank._src[c], dtype=float)
        rows[per * j + 1] = np.asarray(bank._hist[c], dtype=float)
        if with_active:
            rows[per * j + 2] = np.asarray(bank._act[c], dtype=float)
    return index, rows


@kernel
def _apply_sensor_faults(k, sfi, sfd, meas, serr, c_lo, c_hi, slink):
    """``SensorFault.apply`` / ``apply_sensor_mode`` (core.modes) for the faults on channels
    ``c_lo <= channel < c_hi``, in list order, then the measurement links of those channels
    (``slink``: see :func:`pack_links`; the controller receives the sample the link delivers);
    ``serr`` gets measured − clean per channel (what faults and links changed)."""
    clean = np.empty(9)
    for c in range(c_lo, c_hi):
        clean[c] = meas[SF_MEAS_INDEX[c]]
    for i in range(sfi.shape[0]):
        c = int(sfi[i, SFI_CH])
        if c < c_lo or c >= c_hi:
            continue
        j = SF_MEAS_INDEX[c]
        y = meas[j]
        row = int(sfi[i, SFI_ROW])
        s = sfd[row, k]
        mode = int(sfi[i, SFI_MODE])
        if s != 0.0 and sfi[i, SFI_LATCHED] == 0.0:
            sfi[i, SFI_LATCHED] = 1.0
            sfi[i, SFI_ONSET] = y
        if s == 0.0:
            sfi[i, SFI_LATCHED] = 0.0
            continue  # the measurement is unchanged (noise/spike draws are taken per step anyway)
        if mode == 0 or mode == 1 or mode == 6:
            meas[j] = y + s
        elif mode == 5:
            meas[j] = (1.0 + s) * y
        elif mode == 3:
            meas[j] = sfi[i, SFI_ONSET]
        elif mode == 2:
            meas[j] = y + s * sfd[row + 1, k]
        else:
            u = sfd[row + 1, k]
            p = sfi[i, SFI_PROB]
            if u < p:
                meas[j] = y + (s if u < 0.5 * p else -s)
    for c in range(c_lo, c_hi):
        r = int(slink[c])
        if r >= 0:
            j = SF_MEAS_INDEX[c]
            kk = min(k, sfd.shape[1] - 1)
            sfd[r + 1, kk] = meas[j]
            meas[j] = sfd[r + 1, int(sfd[r, kk])]
    for c in range(c_lo, c_hi):
        serr[c] = meas[SF_MEAS_INDEX[c]] - clean[c]


@kernel
def _scalar(sp, z, i, truth_value):
    b = sp[SP_SCALAR + 3 * i]
    s = sp[SP_SCALAR + 3 * i + 1]
    col = int(sp[SP_SCALAR + 3 * i + 2])
    return truth_value + (b + ((0.0 + s * z[col]) if s > 0 else 0.0))


@kernel
def measure(tr, sp, ss, z, meas, k, sfi, sfd, serr, slink, has_links):
    r"""One measurement (``SensorModel.measure``), written into ``meas``; sensor faults (``sfi``/``sfd``,
    see :func:`pack_sensor_faults`) at step ``k``, what they added in ``serr`` (FAULT_CHANNELS order).

    Rates and wind-axis angles: :math:`y = (y_{true} + b) + \sigma n`; φ, θ, ψ, V_t, h:
    :math:`y = y_{true} + (b + \sigma n)`. Sensor faults act after noise and bias, in list order, on
    the rates and α, β before the angular-acceleration filter (a gyro fault reaches the filtered
    derivative) and on φ, θ, ψ, V_t after their noise. Filtered gyro: Tustin second-order low-pass
    (DF-II-T), then :math:`\dot\omega_k = (\omega^f_k - \omega^f_{k-1})/\Delta t`.
    """
    noisy = sp[SP_NOISY] != 0.0
    for i in range(3):
        w = tr[T_P + i] + sp[SP_OMEGA_BIAS + i]
        x = tr[T_BETA + i] + sp[SP_XOUT_BIAS + i]
        if noisy:
            w = w + sp[SP_OMEGA_SIG + i] * z[i]
            x = x + sp[SP_XOUT_SIG + i] * z[3 + i]
        meas[L.M_P + i] = w
        meas[L.M_BETA + i] = x
    n_sf = sfi.shape[0]
    if n_sf or has_links:
        _apply_sensor_faults(k, sfi, sfd, meas, serr, 0, 5, slink)
    if sp[SP_FILTERED] != 0.0:
        b0, b1, b2 = sp[SP_B], sp[SP_B + 1], sp[SP_B + 2]
        a1, a2 = sp[SP_A], sp[SP_A + 1]
        dt = sp[SP_DT]
        for i in range(3):
            xv = meas[L.M_P + i]
            y = b0 * xv + ss[SS_Z + i]
            ss[SS_Z + i] = b1 * xv - a1 * y + ss[SS_Z + 3 + i]
            ss[SS_Z + 3 + i] = b2 * xv - a2 * y
            meas[L.M_PDOT + i] = (y - ss[SS_PREV + i]) / dt
            ss[SS_PREV + i] = y
    else:
        for i in range(3):
            meas[L.M_PDOT + i] = tr[T_PDOT + i]
    meas[L.M_T] = tr[T_T]
    meas[L.M_PHI] = _scalar(sp, z, 0, tr[T_PHI])
    meas[L.M_THETA] = _scalar(sp, z, 1, tr[T_THETA])
    meas[L.M_PSI] = _scalar(sp, z, 2, tr[T_PSI])
    meas[L.M_VT] = _scalar(sp, z, 3, tr[T_VT])
    if n_sf or has_links:
        _apply_sensor_faults(k, sfi, sfd, meas, serr, 5, 9, slink)
    else:  # no fault (any more: the last run-time one was cleared): they add nothing (as the reference)
        for i in range(serr.shape[0]):
            serr[i] = 0.0
    meas[L.M_ALT] = _scalar(sp, z, 4, tr[T_ALT])
    meas[L.M_GAMMA] = tr[T_GAMMA]
    meas[L.M_QBAR] = tr[T_QBAR]
    meas[L.M_THROTTLE] = tr[T_THR]
    for i in range(L.N_SURF):
        meas[L.M_SURF + i] = tr[T_SURF + i]
    for c in range(3):  # gyro sample ages (Measured.omega_age_s, LinkBank.age_steps)
        age = 0.0
        if has_links:
            r = int(slink[c])
            if r >= 0:
                kk = min(k, sfd.shape[1] - 1)
                age = (kk - int(sfd[r, kk])) * sp[SP_DT]
        meas[L.M_AGE + c] = age
