r"""Compiled per-step pieces of the YF-22 loop around the controller (numba, float64 arrays).

The reference is :func:`aftc_flight.flight.runner.run` with :class:`aftc_flight.flight.faults.FaultInjector`
and :class:`aftc_flight.controllers.filters.ActuatorModel` (eq. (4.30)); the kernels repeat their
arithmetic in the same order (results equal to rounding, ``tests/fast/test_fast_loop.py``).

* :func:`pre_step` – truth from the raw JSBSim reads, the runner's status checks, the sensor model;
* :func:`post_step` – the controller-output check, the scripted faults (which JSBSim fault properties
  change this step, onset/end events), the healthy actuator model of the true-fault bookkeeping, the
  JSBSim commands and the step record.

Arrays
------
``fi`` (n_faults, :data:`FI_COLS`): per scenario actuator fault ``[mode, onset_s, end_s, on, vec(6),
hold(6)]`` (mode codes :data:`MODE_CODES`); ``fv`` (n_faults, n_steps + 1): the shape's values on the
step grid (``shape.values(k·dt)``, as the reference injector precomputes them).
``ip`` (:data:`N_IP`) actuator-model and limit parameters, ``ist`` (``IS_BUF + 6·frames``) state.
``wr`` (:data:`N_WR`): what Python writes to JSBSim this step (surface commands, throttle, and the
fault properties with a changed flag each). ``evb`` (int64, 1 + 2·n_faults): ``[count, (fault, kind)...]``
of this step's fault onsets (kind 1) and ends (kind 2).
``plan`` (n_steps + 1, :data:`PLAN_COLS`): the guidance plan per step, columns 0..10 in the
:mod:`~aftc_flight.controllers.layout` ``cmd`` order, 11..13 the pilot profile β, α, μ in degrees.
``rec`` (n_steps + 1, len(:data:`REC_NAMES`)): the step record.
"""

from __future__ import annotations

import math

import numpy as np

from ..jit import kernel
from ..controllers import layout as L
from .sensor_kernel import SFI_COLS
from .sensor_kernel import (T_AGL, T_ALPHA, T_BETA, T_D, T_E, T_GAMMA, T_LAT, T_LON, T_MU, T_N, T_P,
                            T_Q, T_R, T_SURF, T_T, T_THR, T_ALT, measure, plant_finite, truth_from_raw)

R2D = 180.0 / math.pi
D2R = math.pi / 180.0
NS = L.N_SURF

#: step-record names in the order the kernels write them (== runner.signal_names(), checked by covers)
REC_NAMES = (
    'alpha_deg', 'beta_deg', 'mu_deg', 'phi_deg', 'theta_deg', 'psi_deg', 'p_dps', 'q_dps', 'r_dps', 'vt_mps',
    'alt_m', 'lat_deg', 'lon_deg', 'n_m', 'e_m', 'd_m', 'gamma_deg', 'throttle', 'true_alpha_deg',
    'true_beta_deg', 'true_mu_deg', 'true_p_dps', 'true_q_dps', 'true_r_dps', 'pdot_dps2', 'qdot_dps2',
    'rdot_dps2', 'alpha_cmd_deg', 'beta_cmd_deg', 'mu_cmd_deg', 'vt_cmd_mps', 'p_cmd_dps', 'q_cmd_dps',
    'r_cmd_dps', 'alpha_pilot_deg', 'beta_pilot_deg', 'mu_pilot_deg', 'surf_cmd_aileron_left_deg',
    'surf_pos_aileron_left_deg', 'surf_cmd_aileron_right_deg', 'surf_pos_aileron_right_deg',
    'surf_cmd_stabilator_left_deg', 'surf_pos_stabilator_left_deg', 'surf_cmd_stabilator_right_deg',
    'surf_pos_stabilator_right_deg', 'surf_cmd_rudder_left_deg', 'surf_pos_rudder_left_deg',
    'surf_cmd_rudder_right_deg', 'surf_pos_rudder_right_deg', 'fault_true_aileron_deg',
    'fault_est_aileron_deg', 'alarm_aileron', 'failed_aileron', 'fault_true_elevator_deg',
    'fault_est_elevator_deg', 'alarm_elevator', 'failed_elevator', 'fault_true_rudder_deg',
    'fault_est_rudder_deg', 'alarm_rudder', 'failed_rudder', 'sensor_fault_p_dps', 'sensor_fault_q_dps',
    'sensor_fault_r_dps', 'sensor_fault_alpha_deg', 'sensor_fault_beta_deg', 'sensor_fault_phi_deg',
    'sensor_fault_theta_deg', 'sensor_fault_psi_deg', 'sensor_fault_vt_mps',
)
N_REC = len(REC_NAMES)
C_PCMD = REC_NAMES.index("p_cmd_dps")           # p, q, r commands at 31..33
C_PILOT_ALPHA = REC_NAMES.index("alpha_pilot_deg")
C_PILOT_BETA = REC_NAMES.index("beta_pilot_deg")
C_PILOT_MU = REC_NAMES.index("mu_pilot_deg")
C_SURF = REC_NAMES.index("surf_cmd_aileron_left_deg")  # cmd/pos pairs per surface
C_FDI = REC_NAMES.index("fault_true_aileron_deg")       # per channel: true, est, alarm, failed
C_SENSOR_FAULT = REC_NAMES.index("sensor_fault_p_dps")
N_SENSOR_FAULT = N_REC - C_SENSOR_FAULT

MODE_CODES = {"bias": 0, "loss_of_effectiveness": 1, "stuck": 2, "float": 3, "hardover": 4}
FI_MODE, FI_ONSET, FI_END, FI_ON, FI_VEC, FI_HOLD = 0, 1, 2, 3, 4, 10
FI_COLS = 16

PLAN_COLS = L.N_CMD + 3

# -- injector parameters --
IP_B0, IP_B1, IP_A1, IP_MAXSTEP, IP_HAS_RATE, IP_FRAMES = 0, 1, 2, 3, 4, 5
IP_LO, IP_HI = 6, 12                 # actuator-model clip limits (nominal, per surface)
IP_NMIN, IP_NMAX = 18, 24            # the plant's nominal limits (hardover / float clip)
IP_TPINV = 30                        # pinv(T) 3 x 6, row major, at 30..47
N_IP = 48

# -- injector state --
IS_Z, IS_PREV, IS_MPOS, IS_MPREV, IS_EFF, IS_BIAS = 0, 6, 12, 18, 24, 30
IS_HELD, IS_ACT, IS_ACTPREV, IS_HOLDW = 36, 42, 48, 54   # HOLDW: last written hold (nan: released)
IS_IDX = 60
IS_BUF = 61

# -- what Python writes to JSBSim --
W_SURF, W_THR = 0, 6
W_BIAS, W_EFF, W_HOLD = 7, 13, 19
W_FB, W_FE, W_FH = 25, 31, 37       # changed flags (1.0) of bias, effectiveness, hold per surface
N_WR = 43

# -- return codes (bit flags; >= STOP_* : stop before recording this step) --
CODE_FAULT_WRITES = 1
CODE_FAULT_EVENTS = 2
CODE_CTRL_NONFINITE = 4
CODE_CTRL_EVENTS = 8
STOP_PLANT_DIVERGED = 16    # JSBSim run() failed or the plant snapshot is not finite
STOP_NONFINITE = 32         # the runner's _finite() check
STOP_CRASHED = 64
STOP_LOSS = 128
STOP_ANY = 16 | 32 | 64 | 128


@kernel
def clip_f(y, lo, hi):
    """``clip_float`` of :mod:`aftc_flight.controllers.filters` (numpy's NaN propagation)."""
    m = y if y >= lo else (lo if y < lo else math.nan)
    return m if m <= hi else (hi if m > hi else math.nan)


@kernel
def status_check(tr, ok):
    """The runner's checks after ``io.run()`` (and the plant's, :meth:`JSBSimPlant.step`): returns 0 or
    one ``STOP_*`` code. Plant: not ``ok`` or a non-finite snapshot → diverged, h_agl ≤ 0 → crashed;
    runner: non-finite rates/angles/V_t/h → diverged, h < 5 m → crashed, |α|, |β| > 45° or a body rate
    above 500°/s → loss of control."""
    pdiv = (not ok) or (not plant_finite(tr))
    pcrash = (not pdiv) and tr[T_AGL] <= 0.0
    if pdiv:
        return STOP_PLANT_DIVERGED
    s = tr[T_P] + tr[T_Q] + tr[T_R] + tr[T_BETA] + tr[T_ALPHA] + tr[T_MU] + tr[14] + tr[T_ALT]
    if not math.isfinite(s):
        return STOP_NONFINITE
    if pcrash or tr[T_ALT] < 5.0:
        return STOP_CRASHED
    lim = 45 * D2R
    if (abs(tr[T_ALPHA]) > lim or abs(tr[T_BETA]) > lim
            or max(abs(tr[T_P]), abs(tr[T_Q]), abs(tr[T_R])) > 500 * D2R):
        return STOP_LOSS
    return 0


@kernel
def pre_step(fresh, ok, raw, pc, tr, sp, ss, z, meas, k, sfi, fdat, serr, slink):
    """Truth (when ``fresh``: from ``raw`` after a JSBSim frame, with the status checks) and the
    measurement. Returns 0 or a ``STOP_*`` code (then nothing is measured)."""
    if fresh:
        truth_from_raw(raw, pc, tr)
        code = status_check(tr, ok)
        if code != 0:
            return code
    measure(tr, sp, ss, z, meas, k, sfi, fdat, serr, slink, _any_linked(slink))
    return 0


@kernel
def _any_linked(index):
    for i in range(index.shape[0]):
        if index[i] >= 0.0:
            return True
    return False


@kernel
def actuator_step(ip, ist, u, y_out, y):
    r"""One frame of :class:`~aftc_flight.controllers.filters.ActuatorModel`, eq. (4.30):
    lag :math:`1/(1+\tau s)` (Tustin) → rate limit → delay of ``frames`` → clip (``y``: scratch (6))."""
    b0, b1, a1 = ip[IP_B0], ip[IP_B1], ip[IP_A1]
    ms = ip[IP_MAXSTEP]
    has_rate = ip[IP_HAS_RATE] != 0.0
    frames = int(ip[IP_FRAMES])
    for i in range(NS):
        xi = u[i]
        yi = b0 * xi + ist[IS_Z + i]
        ist[IS_Z + i] = b1 * xi - a1 * yi
        if has_rate:
            lo = ist[IS_PREV + i] - ms
            hi = ist[IS_PREV + i] + ms
            yi = yi if yi >= lo else (lo if yi < lo else math.nan)
            yi = yi if yi <= hi else (hi if yi > hi else math.nan)
            ist[IS_PREV + i] = yi
        y[i] = yi
    if frames > 0:
        j = int(ist[IS_IDX])
        o = IS_BUF + NS * j
        for i in range(NS):
            d = ist[o + i]
            ist[o + i] = y[i]
            y_out[i] = clip_f(d, ip[IP_LO + i], ip[IP_HI + i])
        ist[IS_IDX] = (j + 1) % frames
    else:
        for i in range(NS):
            y_out[i] = clip_f(y[i], ip[IP_LO + i], ip[IP_HI + i])


@kernel
def inject_step(k, t_s, tr, u, ip, ist, fi, fv, evb, wr, scr, fdat, clink):
    """:meth:`FaultInjector.apply` for the scenario's actuator faults: which properties change (flags in
    ``wr``), onset/end events (``evb``), the healthy actuator model. Returns the ``CODE_*`` bits."""
    code = 0
    evb[0] = 0
    bias = scr[0:NS]
    eff = scr[NS:2 * NS]
    hold = scr[2 * NS:3 * NS]
    act = scr[3 * NS:4 * NS]
    for i in range(NS):
        bias[i] = 0.0
        eff[i] = 1.0
        hold[i] = math.nan
        act[i] = 0.0
    nf = fi.shape[0]
    nv = fv.shape[1]
    for m in range(nf):
        onset = fi[m, FI_ONSET]
        end = fi[m, FI_END]
        if math.isfinite(end):
            active = onset <= t_s + 1e-12 and t_s + 1e-12 < end + 1e-12
        else:
            active = onset <= t_s + 1e-12
        mode = int(fi[m, FI_MODE])
        kk = min(k, nv - 1)
        if active and fi[m, FI_ON] == 0.0:
            fi[m, FI_ON] = 1.0
            n = int(evb[0])
            evb[1 + 2 * n] = m
            evb[2 + 2 * n] = 1
            evb[0] = n + 1
            code |= CODE_FAULT_EVENTS
            if mode == 2:
                v0 = fv[m, kk]
                for i in range(NS):
                    fi[m, FI_HOLD + i] = tr[T_SURF + i] if v0 == 0.0 else fi[m, FI_VEC + i] * v0
        elif (not active) and fi[m, FI_ON] != 0.0:
            fi[m, FI_ON] = 0.0
            n = int(evb[0])
            evb[1 + 2 * n] = m
            evb[2 + 2 * n] = 2
            evb[0] = n + 1
            code |= CODE_FAULT_EVENTS
        if fi[m, FI_ON] == 0.0:
            continue
        v = fv[m, kk]
        for i in range(NS):
            if fi[m, FI_VEC + i] != 0.0:
                act[i] = 1.0
        if mode == 0:
            for i in range(NS):
                bias[i] += fi[m, FI_VEC + i] * v
        elif mode == 1:
            for i in range(NS):
                if fi[m, FI_VEC + i] != 0.0:
                    eff[i] *= 1.0 - v
        elif mode == 2:
            for i in range(NS):
                if fi[m, FI_VEC + i] != 0.0:
                    hold[i] = fi[m, FI_HOLD + i]
        elif mode == 4:
            x = v if v != 0.0 else 1e9
            for i in range(NS):
                if fi[m, FI_VEC + i] != 0.0:
                    hold[i] = clip_f(fi[m, FI_VEC + i] * x, ip[IP_NMIN + i], ip[IP_NMAX + i])
        else:
            alpha = tr[T_ALPHA]
            for i in range(NS):
                if fi[m, FI_VEC + i] != 0.0:
                    hold[i] = clip_f(-alpha, ip[IP_NMIN + i], ip[IP_NMAX + i])
    kk = min(k, fdat.shape[1] - 1)
    for i in range(NS):  # command-link fault windows count as faulted surfaces
        r = int(clink[i])
        if r >= 0 and fdat[r + 2, kk] != 0.0:
            act[i] = 1.0
    for i in range(NS):
        wr[W_FB + i] = 0.0
        wr[W_FE + i] = 0.0
        wr[W_FH + i] = 0.0
        if bias[i] != ist[IS_BIAS + i]:
            wr[W_BIAS + i] = bias[i]
            wr[W_FB + i] = 1.0
            code |= CODE_FAULT_WRITES
        if eff[i] != ist[IS_EFF + i]:
            wr[W_EFF + i] = eff[i]
            wr[W_FE + i] = 1.0
            code |= CODE_FAULT_WRITES
        h = hold[i]
        hw = ist[IS_HOLDW + i]
        if not math.isnan(h):
            if math.isnan(hw) or h != hw:  # the reference rewrites the same value every step
                wr[W_HOLD + i] = h
                wr[W_FH + i] = 1.0
                code |= CODE_FAULT_WRITES
                ist[IS_HOLDW + i] = h
            ist[IS_HELD + i] = 1.0
        elif ist[IS_HELD + i] != 0.0:
            wr[W_HOLD + i] = math.nan  # release: back to the nominal limits
            wr[W_FH + i] = 1.0
            code |= CODE_FAULT_WRITES
            ist[IS_HELD + i] = 0.0
            ist[IS_HOLDW + i] = math.nan
        ist[IS_EFF + i] = eff[i]
        ist[IS_BIAS + i] = bias[i]
        ist[IS_ACTPREV + i] = ist[IS_ACT + i]
        ist[IS_ACT + i] = act[i]
        ist[IS_MPREV + i] = ist[IS_MPOS + i]
    actuator_step(ip, ist, u, ist[IS_MPOS:IS_MPOS + NS], scr[4 * NS:5 * NS])
    return code


@kernel
def post_step(k, t_s, kind, tr, meas, plan, out, ip, ist, fi, fv, evb, wr, rec, scr, serr, fdat, clink):
    """After the controller: output check, faults, JSBSim commands (``wr``) and the record row ``k``.

    ``kind``: 0 = the controller ran in Python (its diagnostics are written into ``rec`` by the
    caller), 1 = NDI kernel (no FDI diagnostics), 2 = active-FTC kernel (``out`` FDI entries).
    Returns the ``CODE_*`` bits.
    """
    code = 0
    u = scr[5 * NS:6 * NS]
    finite = math.isfinite(out[L.O_THROTTLE])
    for i in range(NS):
        u[i] = out[L.O_SURF + i]
        if not math.isfinite(u[i]):
            finite = False
    if not finite:
        code |= CODE_CTRL_NONFINITE
        for i in range(NS):
            x = u[i]
            if math.isnan(x):
                x = 0.0
            elif x == math.inf:
                x = 1.7976931348623157e308
            elif x == -math.inf:
                x = -1.7976931348623157e308
            u[i] = min(max(x, ip[IP_NMIN + i]), ip[IP_NMAX + i])
    code |= inject_step(k, t_s, tr, u, ip, ist, fi, fv, evb, wr, scr, fdat, clink)
    kk = min(k, fdat.shape[1] - 1)
    for i in range(NS):  # the surfaces receive what their command link delivers (u without a link)
        r = int(clink[i])
        if r >= 0:
            fdat[r + 1, kk] = u[i]
            wr[W_SURF + i] = fdat[r + 1, int(fdat[r, kk])]
        else:
            wr[W_SURF + i] = u[i]
    thr = out[L.O_THROTTLE]
    thr = thr if thr > 0.0 else 0.0      # Python's max(0.0, thr) (NaN -> 0.0)
    wr[W_THR] = thr if thr < 1.0 else 1.0  # Python's min(1.0, .)
    # -- record (runner.run's row, same order and arithmetic) --
    r = rec[k]
    r[0] = meas[L.M_ALPHA] * R2D
    r[1] = meas[L.M_BETA] * R2D
    r[2] = meas[L.M_MU] * R2D
    r[3] = meas[L.M_PHI] * R2D
    r[4] = meas[L.M_THETA] * R2D
    r[5] = meas[L.M_PSI] * R2D
    r[6] = meas[L.M_P] * R2D
    r[7] = meas[L.M_Q] * R2D
    r[8] = meas[L.M_R] * R2D
    r[9] = meas[L.M_VT]
    r[10] = meas[L.M_ALT]
    r[11] = tr[T_LAT]
    r[12] = tr[T_LON]
    r[13] = tr[T_N]
    r[14] = tr[T_E]
    r[15] = tr[T_D]
    r[16] = tr[T_GAMMA] * R2D
    r[17] = tr[T_THR]
    r[18] = tr[T_ALPHA] * R2D
    r[19] = tr[T_BETA] * R2D
    r[20] = tr[T_MU] * R2D
    r[21] = tr[T_P] * R2D
    r[22] = tr[T_Q] * R2D
    r[23] = tr[T_R] * R2D
    r[24] = meas[L.M_PDOT] * R2D
    r[25] = meas[L.M_QDOT] * R2D
    r[26] = meas[L.M_RDOT] * R2D
    pk = plan[min(k, plan.shape[0] - 1)]
    r[27] = pk[L.C_X + 1] * R2D
    r[28] = pk[L.C_X] * R2D
    r[29] = pk[L.C_X + 2] * R2D
    r[30] = pk[L.C_VT]
    r[C_PILOT_BETA] = pk[L.N_CMD]
    r[C_PILOT_ALPHA] = pk[L.N_CMD + 1]
    r[C_PILOT_MU] = pk[L.N_CMD + 2]
    e = scr[6 * NS:7 * NS]
    for i in range(NS):
        r[C_SURF + 2 * i] = u[i] * R2D
        r[C_SURF + 2 * i + 1] = tr[T_SURF + i] * R2D
        if ist[IS_ACT + i] != 0.0 or ist[IS_ACTPREV + i] != 0.0:
            e[i] = ist[IS_EFF + i] * tr[T_SURF + i] - ist[IS_MPREV + i]
        else:
            e[i] = 0.0
    for c in range(3):
        acc = 0.0
        for i in range(NS):
            acc += ip[IP_TPINV + NS * c + i] * e[i]
        r[C_FDI + 4 * c] = acc * R2D
    if kind != 0:
        for c in range(3):
            r[C_PCMD + c] = out[L.O_WCMD + c] * R2D
        for c in range(3):
            if kind == 2:
                r[C_FDI + 4 * c + 1] = out[L.O_FAULT_EST + c] * R2D
                r[C_FDI + 4 * c + 2] = out[L.O_ALARM + c]
                r[C_FDI + 4 * c + 3] = out[L.O_FAILED + c]
            else:
                r[C_FDI + 4 * c + 1] = 0.0
                r[C_FDI + 4 * c + 2] = 0.0
                r[C_FDI + 4 * c + 3] = 0.0
    for j in range(N_SENSOR_FAULT):  # FAULT_CHANNELS order; vt in m/s, the others in deg(/s)
        r[C_SENSOR_FAULT + j] = serr[j] * (1.0 if j == N_SENSOR_FAULT - 1 else R2D)
    return code


# ------------------------------------------------------------------ whole steps (one call per frame)
from ..controllers.ndi_kernel import ndi_step  # noqa: E402  (after the loop pieces it composes with)

#: parts of the workspace ``W`` (one float64 array: one argument instead of twenty); the header holds
#: (offset, length) of each part at ``W[2 i], W[2 i + 1]``; the ``fi`` part is (n_faults × FI_COLS)
#: row-major; ``C0``..``C5`` are the controller kernel's arrays (NDI: P, S; active FTC: its own).
WORK_PARTS = ("raw", "pc", "tr", "sp", "ss", "meas", "cmd", "out", "ip", "ist", "wr", "evb", "fi", "dt",
              "scr", "sfi", "serr", "slink", "clink", "dims", "noise", "plan", "fdat", "rec",
              "c0", "c1", "c2", "c3", "c4", "c5")
(H_RAW, H_PC, H_TR, H_SP, H_SS, H_MEAS, H_CMD, H_OUT, H_IP, H_IST, H_WR, H_EVB, H_FI, H_DT, H_SCR,
 H_SFI, H_SERR, H_SLINK, H_CLINK, H_DIMS, H_NOISE, H_PLAN, H_FDAT, H_REC,
 H_C0, H_C1, H_C2, H_C3, H_C4, H_C5) = range(len(WORK_PARTS))
#: ``dims`` part: columns of the row-major 2-D parts ``noise`` (draws per measurement) and ``fdat``
#: (steps + 1); ``plan`` has PLAN_COLS columns, ``rec`` N_REC
D_NOISE, D_FDAT = 0, 1
#: length of the ``scr`` part (scratch of one step; no meaning between steps)
N_SCR = 7 * NS
N_HEADER = 2 * len(WORK_PARTS)


def build_workspace(parts: dict) -> np.ndarray:
    """``W`` from ``{part name: 1-D float array}`` (missing parts are empty); see :data:`WORK_PARTS`."""
    arrays = [np.asarray(parts.get(n, np.zeros(0)), dtype=float).ravel() for n in WORK_PARTS]
    total = N_HEADER + sum(a.size for a in arrays)
    w = np.zeros(total)
    o = N_HEADER
    for i, a in enumerate(arrays):
        w[2 * i], w[2 * i + 1] = o, a.size
        w[o:o + a.size] = a
        o += a.size
    return w


def workspace_part(w: np.ndarray, name: str) -> np.ndarray:
    """View of one part of ``W`` (Python side)."""
    i = WORK_PARTS.index(name)
    o, n = int(w[2 * i]), int(w[2 * i + 1])
    return w[o:o + n]


@kernel
def part(w, h):
    """View of part ``h`` (``H_*``) of the workspace."""
    o = int(w[2 * h])
    return w[o:o + int(w[2 * h + 1])]


@kernel
def _fi(w):
    f = part(w, H_FI)
    return f.reshape((f.shape[0] // FI_COLS, FI_COLS))


@kernel
def _sfi(w):
    f = part(w, H_SFI)
    return f.reshape((f.shape[0] // SFI_COLS, SFI_COLS))


@kernel
def part2(w, h, ncols):
    """Row-major 2-D view (rows × ``ncols``) of part ``h``."""
    f = part(w, h)
    if ncols == 0:
        return f.reshape((0, 0))
    return f.reshape((f.shape[0] // ncols, ncols))


@kernel
def _noise_row(w, k):
    nd = int(part(w, H_DIMS)[D_NOISE])
    f = part(w, H_NOISE)
    return f[k * nd:(k + 1) * nd]


@kernel
def _load_cmd(k, plan, cmd):
    pk = plan[min(k, plan.shape[0] - 1)]
    for i in range(L.N_CMD):
        cmd[i] = pk[i]


@kernel
def _pre(k, ok, w):
    fdat = part2(w, H_FDAT, int(part(w, H_DIMS)[D_FDAT]))
    code = pre_step(k > 0, ok, part(w, H_RAW), part(w, H_PC), part(w, H_TR), part(w, H_SP), part(w, H_SS),
                    _noise_row(w, k), part(w, H_MEAS), k, _sfi(w), fdat, part(w, H_SERR), part(w, H_SLINK))
    if code == 0:
        _load_cmd(k, part2(w, H_PLAN, PLAN_COLS), part(w, H_CMD))
    return code


@kernel
def _post(k, kind, w):
    fdat = part2(w, H_FDAT, int(part(w, H_DIMS)[D_FDAT]))
    plan = part2(w, H_PLAN, PLAN_COLS)
    rec = part2(w, H_REC, N_REC)
    fi = _fi(w)
    return post_step(k, k * part(w, H_DT)[0], kind, part(w, H_TR), part(w, H_MEAS), plan, part(w, H_OUT),
                     part(w, H_IP), part(w, H_IST), fi, fdat[:fi.shape[0]], part(w, H_EVB), part(w, H_WR),
                     rec, part(w, H_SCR), part(w, H_SERR), fdat, part(w, H_CLINK))


@kernel
def step_python_pre(k, ok, w):
    """First half of a step whose controller runs in Python: truth (from the raw reads after a frame,
    ``k > 0``), status checks, measurement, command. Returns 0 or a ``STOP_*`` code."""
    return _pre(k, ok, w)


@kernel
def step_python_post(k, w):
    """Second half of that step (the caller wrote ``out`` and writes the diagnostics into ``rec``)."""
    return _post(k, 0, w)


@kernel
def step_ndi(k, ok, w):
    """One whole frame with the NDI kernel (:func:`~aftc_flight.controllers.ndi_kernel.ndi_step`, seed
    eqs. (4.23)–(4.27)) between :func:`pre_step` and :func:`post_step`. Returns the codes."""
    code = _pre(k, ok, w)
    if code != 0:
        return code
    ndi_step(part(w, H_C0), part(w, H_C1), part(w, H_MEAS), part(w, H_CMD), part(w, H_OUT))
    return _post(k, 1, w)


from ..controllers.ftc_kernel import F_ANY, F_ERROR, active_ftc_step  # noqa: E402
from ..controllers.indi_kernel import indi_step  # noqa: E402
from ..controllers.adaptive_kernel import adaptive_step  # noqa: E402


@kernel
def step_adaptive(k, ok, w):
    """One whole frame with the adaptive-FTC kernel (:func:`~aftc_flight.controllers.adaptive_kernel.adaptive_step`:
    NDI with the RBF compensator of ref. [178]); workspace parts ``c0..c3`` = ``Pn, Sn, Pa, Sa``.
    Recorded like NDI (rate commands, no FDI)."""
    code = _pre(k, ok, w)
    if code != 0:
        return code
    adaptive_step(part(w, H_C0), part(w, H_C1), part(w, H_C2), part(w, H_C3), part(w, H_MEAS),
                  part(w, H_CMD), part(w, H_OUT))
    return _post(k, 1, w)


@kernel
def step_indi(k, ok, w):
    """One whole frame with the INDI kernel (:func:`~aftc_flight.controllers.indi_kernel.indi_step`: NDI outer
    loop (4.26)–(4.27), incremental inner loop, ganged allocation); workspace parts ``c0..c3`` =
    ``Pn, Sn, Pi, Si``. Recorded like NDI (rate commands, no FDI)."""
    code = _pre(k, ok, w)
    if code != 0:
        return code
    indi_step(part(w, H_C0), part(w, H_C1), part(w, H_C2), part(w, H_C3), part(w, H_MEAS), part(w, H_CMD),
              part(w, H_OUT))
    return _post(k, 1, w)


@kernel
def step_ftc(k, ok, w):
    """One whole frame with the active-FTC kernel (:func:`~aftc_flight.controllers.ftc_kernel.active_ftc_step`:
    NDI (4.23)–(4.27), residual (4.20), NNAS (3.3)–(3.26), detection, Algorithm 1, compensation
    (4.29)); workspace parts ``c0..c4`` = ``Pn, Sn, Pf, Sf, flags``. Adds ``CODE_CTRL_EVENTS`` when
    the flags call for Events (or report an error)."""
    code = _pre(k, ok, w)
    if code != 0:
        return code
    flags = part(w, H_C4)
    active_ftc_step(part(w, H_C0), part(w, H_C1), part(w, H_C2), part(w, H_C3), part(w, H_MEAS),
                    part(w, H_CMD), part(w, H_OUT), flags)
    code = _post(k, 2, w)
    if flags[F_ANY] != 0.0 or flags[F_ERROR] != 0.0:
        code |= CODE_CTRL_EVENTS
    return code
