"""Compiled (numba) run kernel of the PEM fuel cell: the whole time loop of :mod:`pemfc_lfc.pemfc_runner`.

:func:`pemfc_run_steps` runs steps ``k0 .. k1-1`` on flat float64 arrays with the arithmetic of the
Python reference (:func:`pemfc_lfc.pemfc_runner.simulate`, :class:`pemfc_lfc.pemfc_control.PEMFCController`,
:func:`pemfc_lfc.pemfc_model.make_fast_rk4`), in the same order:

1. sensors: ``y = [P_H2, P_O2]`` + additive scripted sensor faults (sampled beforehand with the
   shapes' ``values``) + bias + noise (pre-drawn from the run's Generator in the Python draw order);
2. controller: output terms G_11, G_22, p_1, p_3 of (5.19); from the second sample the actuator
   observer (5.20) ``û = G⁻¹(ẏ - p d)`` (backward difference, trapezoid model terms), residual
   ``r = û - u`` (3.33) and remaining fault ``ρ = û - u_nom`` (optionally low-passed), NNAS
   (:func:`aftc_flight.core.nnas.nnas_bank_update`, seed 3.3-3.26 / EKF 3.10-3.12), detector
   (:func:`aftc_flight.core.detection.detector_step`), fault analyzer (seed Algorithm 1,
   :func:`aftc_flight.core.analyzer.analyzer_step`; a declared valve restarts its NNAS channel and
   filters and the redundant valve takes the channel); PI (3.39) + FBL (5.21) + compensation (5.22), valve limits and
   conditional integration;
3. valves: the primary valve applies the scripted faults (bias added; latching modes
   loss_of_effectiveness / float / stuck / hardover as :class:`aftc_flight.core.ActuatorFault`) until
   the redundant valve is in; flows clipped to [0, 1];
4. record the row; stop when a pressure leaves (0, inf) or a command is not finite;
5. classical RK4 of (5.1)-(5.5) with the applied flows and the load held over the step.

All scalar; no fastmath (results equal the Python path to rounding, tested).
"""

from __future__ import annotations

import math

import numpy as np

from aftc_flight.core.analyzer import analyzer_params_view, analyzer_state_view, analyzer_step
from aftc_flight.core.detection import detector_params_view, detector_state_view, detector_step
from aftc_flight.core.nnas import nnas_bank_update, nnas_copy_channel, nnas_params_view, nnas_state_view
from aftc_flight.jit import kernel

from ._common import A_BIAS, A_FLOAT, A_LOE, A_STUCK

#: kernel return codes
OK, DIVERGED, BAD_ESTIMATE, BAD_REMAINING = 0, 1, 2, 3
N_ROW = 27
#: layout of the constants vector ``c`` (see :class:`pemfc_lfc.pemfc_model.FastConstants`)
C_KA, C_KC, C_C1, C_C2, C_PPA, C_PPC, C_NA, C_NC, C_YH2, C_YO2, C_YN2 = range(11)
#: layout of the controller settings vector ``s``
S_DT, S_K1, S_K2, S_TAU, S_UMIN, S_UMAX, S_ACTIVE, S_TAU_RHO = range(8)
#: layout of the controller state vector ``cs`` (PI integrals, previous-step values, filters, flags)
(CS_INT0, CS_INT1, CS_HAS_PREV, CS_Y0, CS_Y1, CS_G0, CS_G1, CS_PY0, CS_PY1, CS_I, CS_US0, CS_US1, CS_UN0,
 CS_UN1, CS_RF0, CS_RF1, CS_PF0, CS_PF1, CS_EST0, CS_EST1, CS_RED0, CS_RED1) = range(22)
N_CS = 22


@kernel
def _rhs(p_h2, p_wa, p_o2, p_n2, p_wc, n_a, n_c, c1i, c2i, c, out):
    """(5.1)-(5.5), the closure ``rhs`` of :func:`pemfc_lfc.pemfc_model.make_fast_rk4`."""
    ka = c[C_KA]
    kc = c[C_KC]
    ppa = c[C_PPA]
    ppc = c[C_PPC]
    pa = p_h2 + p_wa
    pc = p_o2 + p_n2 + p_wc
    out[0] = ka * (n_a * c[C_YH2] - c1i - (n_a - c1i) * p_h2 / pa)
    out[1] = ka * (n_a * ppa / (pa - ppa) - (n_a - c2i) * p_wa / pa - c2i)
    out[2] = kc * (n_c * c[C_YO2] - 0.5 * c1i - (n_c - 0.5 * c1i) * p_o2 / pc)
    out[3] = kc * (n_c * c[C_YN2] - n_c * p_n2 / pc)
    out[4] = kc * (n_c * ppc / (pc - ppc) + c1i - (n_c + c1i + c2i) * p_wc / pc + c2i)


@kernel
def rk4_step(x, u0, u1, i, dt, c, k1, k2, k3, k4):
    """One RK4 step of (5.1)-(5.5) in place on ``x`` (:func:`pemfc_lfc.pemfc_model.make_fast_rk4`)."""
    n_a = u0 * c[C_NA]
    n_c = u1 * c[C_NC]
    c1i = c[C_C1] * i
    c2i = c[C_C2] * i
    h = 0.5 * dt
    a0 = x[0]
    a1 = x[1]
    a2 = x[2]
    a3 = x[3]
    a4 = x[4]
    _rhs(a0, a1, a2, a3, a4, n_a, n_c, c1i, c2i, c, k1)
    _rhs(a0 + h * k1[0], a1 + h * k1[1], a2 + h * k1[2], a3 + h * k1[3], a4 + h * k1[4], n_a, n_c, c1i, c2i, c, k2)
    _rhs(a0 + h * k2[0], a1 + h * k2[1], a2 + h * k2[2], a3 + h * k2[3], a4 + h * k2[4], n_a, n_c, c1i, c2i, c, k3)
    _rhs(a0 + dt * k3[0], a1 + dt * k3[1], a2 + dt * k3[2], a3 + dt * k3[3], a4 + dt * k3[4],
         n_a, n_c, c1i, c2i, c, k4)
    s = dt / 6.0
    for j in range(5):
        x[j] = x[j] + s * (k1[j] + 2.0 * (k2[j] + k3[j]) + k4[j])


@kernel
def py_clip(lo, hi, v):
    """``min(hi, max(lo, v))`` with Python's builtin semantics (``max(lo, nan)`` is ``lo``)."""
    m = v if v > lo else lo
    return m if m < hi else hi


@kernel
def _lowpass(state, sample, dt, tau):
    """Backward-Euler first-order low-pass (:func:`pemfc_lfc.pemfc_control.lowpass_step`)."""
    return state + dt / (tau + dt) * (sample - state)


@kernel
def pemfc_run_steps(k0, k1, t_arr, x, i_fc, load_a, ref, s_vals, s_ch, bias, sigma, noise, has_noise,
                    a_ch, a_mode, a_vals, a_limit, a_onset, a_last,
                    c, s, cs, nnas_dims, nnas_p, nnas_s, nnas_fresh, det_p, det_s, an_p, an_s,
                    rows, changes, onsets, declared):
    """Run steps ``k0 <= k < k1``; returns ``(status, k_next, channel)``.

    The FDI state is the core kernels' flat buffers, read through their named views: NNAS bank
    ``nnas_p``/``nnas_s`` of ``nnas_dims = (2, m_max, n_max)`` (:class:`aftc_flight.core.nnas.NNASParams`,
    :class:`~aftc_flight.core.nnas.NNASState`; ``nnas_fresh`` the initial state a declared valve's
    channel restarts from), detector ``det_p``/``det_s`` and analyzer ``an_p``/``an_s`` of 2 channels.
    State arrays updated in place: ``x`` (5 pressures), controller state ``cs`` (:data:`N_CS`),
    ``nnas_s``, ``det_s``, ``an_s``, actuator-fault latches ``a_onset/a_last`` (NaN = none). Outputs per
    step: ``rows[k]`` (:data:`N_ROW`), detector ``changes[k]``/``onsets[k]``, analyzer ``declared[k]``.
    ``status``: :data:`OK`, :data:`DIVERGED` (row ``k_next - 1`` recorded, then the plant left its
    domain), :data:`BAD_ESTIMATE` / :data:`BAD_REMAINING` (non-finite estimate / remaining fault on
    ``channel`` at step ``k_next``; the core raises, so does the caller).
    """
    n_steps = t_arr.shape[0]
    ns = s_ch.shape[0]
    na = a_ch.shape[0]
    dt = s[S_DT]
    kp = s[S_K1]
    ki = s[S_K2]
    tau = s[S_TAU]
    tau_rho = s[S_TAU_RHO]
    umin = s[S_UMIN]
    umax = s[S_UMAX]
    active = s[S_ACTIVE] != 0.0
    y = np.empty(2)
    g = np.empty(2)
    py = np.empty(2)
    res = np.empty(2)
    rho = np.empty(2)
    est = np.empty(2)
    u_sent = np.empty(2)
    u_nom_out = np.empty(2)
    u_nom_clip = np.empty(2)
    applied = np.empty(2)
    chg = np.zeros(2, dtype=np.int8)
    dec = np.zeros(2, dtype=np.int8)
    npar = nnas_params_view(nnas_p, nnas_dims[0], nnas_dims[1], nnas_dims[2])
    nst = nnas_state_view(nnas_s, nnas_dims[0], nnas_dims[1], nnas_dims[2])
    nfresh = nnas_state_view(nnas_fresh, nnas_dims[0], nnas_dims[1], nnas_dims[2])
    dpar = detector_params_view(det_p, 2)
    dst = detector_state_view(det_s, 2)
    apar = analyzer_params_view(an_p, 2)
    ast = analyzer_state_view(an_s, 2)
    alarm = dst.alarm
    failed = ast.failed
    kk1 = np.empty(5)
    kk2 = np.empty(5)
    kk3 = np.empty(5)
    kk4 = np.empty(5)
    for k in range(k0, k1):
        t = t_arr[k]
        # 1. sensors
        y[0] = x[0]
        y[1] = x[2]
        for j in range(ns):
            y[s_ch[j]] = y[s_ch[j]] + s_vals[j, k]
        y[0] += bias[0]
        y[1] += bias[1]
        if has_noise:
            y[0] += sigma[0] * noise[k, 0]
            y[1] += sigma[1] * noise[k, 1]
        # 2. controller: output terms of (5.19) at the measured state
        f_h2 = y[0] / (y[0] + x[1])
        f_o2 = y[1] / (y[1] + x[3] + x[4])
        g[0] = c[C_KA] * c[C_NA] * (c[C_YH2] - f_h2)
        g[1] = c[C_KC] * c[C_NC] * (c[C_YO2] - f_o2)
        py[0] = c[C_KA] * c[C_C1] * (f_h2 - 1.0)
        py[1] = c[C_KC] * 0.5 * c[C_C1] * (f_o2 - 1.0)
        i_k = i_fc[k]
        changes[k, 0] = 0
        changes[k, 1] = 0
        declared[k, 0] = 0
        declared[k, 1] = 0
        if cs[CS_HAS_PREV] != 0.0:
            i0 = cs[CS_I]
            for j in range(2):
                # (5.20): û = G⁻¹(ẏ - p d), backward difference and trapezoid model terms
                u_hat = (((y[j] - cs[CS_Y0 + j]) / dt) - 0.5 * (cs[CS_PY0 + j] + py[j]) * i0) \
                    / (0.5 * (cs[CS_G0 + j] + g[j]))
                res[j] = u_hat - cs[CS_US0 + j]     # r = û - u (3.33)
                rho[j] = u_hat - cs[CS_UN0 + j]     # ρ = û - u_nom (Algorithm 1)
            if tau > 0.0:
                for j in range(2):
                    res[j] = _lowpass(cs[CS_RF0 + j], res[j], dt, tau)
                    cs[CS_RF0 + j] = res[j]
            if tau_rho > 0.0:
                for j in range(2):
                    rho[j] = _lowpass(cs[CS_PF0 + j], rho[j], dt, tau_rho)
                    cs[CS_PF0 + j] = rho[j]
            nnas_bank_update(npar, nst, res, est)   # hold mode (the runner compiles no other)
            for j in range(2):
                cs[CS_EST0 + j] = est[j]
            bad = detector_step(dpar, dst, t, est, chg)
            if bad:
                return BAD_ESTIMATE, k, bad - 1
            for j in range(2):
                changes[k, j] = chg[j]
                onsets[k, j] = dst.run_start[j]
            if active:
                bad = analyzer_step(apar, ast, t, alarm, rho, dec)
                if bad:
                    return BAD_REMAINING, k, bad - 1
                for j in range(2):
                    declared[k, j] = dec[j]
                    if dec[j] != 0:
                        # the failed valve's NNAS restarts and its filters reset; redundant valve in
                        nnas_copy_channel(nst, nfresh, j)
                        cs[CS_RF0 + j] = 0.0
                        cs[CS_PF0 + j] = 0.0
                        cs[CS_RED0 + j] = 1.0
        # PI (3.39) + FBL (5.21) + compensation (5.22), valve limits, conditional integration
        for j in range(2):
            e = ref[k, j] - y[j]
            v = kp * e + ki * (cs[CS_INT0 + j] + e * dt)
            u_nom = (v - py[j] * i_k) / g[j]
            u_cmd = u_nom - cs[CS_EST0 + j] if active else u_nom
            u_c = py_clip(umin, umax, u_cmd)
            push = e * g[j]
            if not ((u_cmd > umax and push > 0) or (u_cmd < umin and push < 0)):
                cs[CS_INT0 + j] += e * dt
            u_sent[j] = u_c
            u_nom_out[j] = u_nom
            u_nom_clip[j] = py_clip(umin, umax, u_nom)
        cs[CS_HAS_PREV] = 1.0
        cs[CS_Y0] = y[0]
        cs[CS_Y1] = y[1]
        cs[CS_G0] = g[0]
        cs[CS_G1] = g[1]
        cs[CS_PY0] = py[0]
        cs[CS_PY1] = py[1]
        cs[CS_I] = i_k
        cs[CS_US0] = u_sent[0]
        cs[CS_US1] = u_sent[1]
        cs[CS_UN0] = u_nom_clip[0]
        cs[CS_UN1] = u_nom_clip[1]
        # 3. valves: scripted faults on the primary valve until the redundant one is in
        applied[0] = u_sent[0]
        applied[1] = u_sent[1]
        for j in range(na):
            ch = a_ch[j]
            if cs[CS_RED0 + ch] != 0.0:
                continue
            sv = a_vals[j, k]
            mode = a_mode[j]
            if mode == A_BIAS:
                applied[ch] = applied[ch] + sv
                continue
            u_in = applied[ch]
            if sv != 0.0:
                if math.isnan(a_onset[j]):
                    a_onset[j] = u_in if math.isnan(a_last[j]) else a_last[j]
            else:
                a_onset[j] = np.nan
            if sv == 0.0:
                out = u_in
            elif mode == A_LOE:
                out = (1.0 - sv) * u_in
            elif mode == A_FLOAT:
                out = 0.0
            elif mode == A_STUCK:
                out = a_onset[j]
            else:  # hardover at infinite rate: the limit
                out = a_limit[j]
            a_last[j] = out
            applied[ch] = out
        for j in range(2):
            applied[j] = py_clip(0.0, 1.0, applied[j])
        # 4. record
        row = rows[k]
        row[0] = y[0]
        row[1] = y[1]
        row[2] = x[0]
        row[3] = x[1]
        row[4] = x[2]
        row[5] = x[3]
        row[6] = x[4]
        row[7] = ref[k, 0]
        row[8] = ref[k, 1]
        row[9] = load_a[k]
        row[10] = i_k
        row[11] = u_sent[0]
        row[12] = u_sent[1]
        row[13] = u_nom_out[0]
        row[14] = u_nom_out[1]
        row[15] = applied[0]
        row[16] = applied[1]
        row[17] = applied[0] - u_sent[0]
        row[18] = applied[1] - u_sent[1]
        row[19] = cs[CS_EST0]
        row[20] = cs[CS_EST1]
        row[21] = alarm[0]
        row[22] = alarm[1]
        row[23] = failed[0]
        row[24] = failed[1]
        row[25] = cs[CS_RED0]
        row[26] = cs[CS_RED1]
        mn = x[0]
        for j in range(1, 5):
            if x[j] < mn:
                mn = x[j]
        if not (mn > 0.0 and math.isfinite(x[0] + x[1] + x[2] + x[3] + x[4] + u_sent[0] + u_sent[1])):
            return DIVERGED, k + 1, -1
        # 5. RK4 of (5.1)-(5.5)
        if k + 1 < n_steps:
            rk4_step(x, applied[0], applied[1], i_k, dt, c, kk1, kk2, kk3, kk4)
    return OK, k1, -1
