"""Compiled (numba) run kernel of the two-area LFC: the whole time loop of :mod:`pemfc_lfc.lfc_runner`.

:func:`lfc_run_steps` runs steps ``k0 .. k1-1`` of a run on flat float64 arrays, the same arithmetic
as the Python loop of :func:`pemfc_lfc.lfc_runner.simulate` (the reference path):

1. false data (6.35): ``y_f = X + injected``, then every additive scripted fault in order
   (``y_f[ch] += s_j(t_k)``, shapes sampled beforehand with their vectorised ``values``);
   measurement ``y = y_f + bias + noise`` (noise pre-drawn exactly as the Python path draws it);
2. anomaly detector: residual ``r = y - C X̂`` (6.11), NNAS ``O_s`` (6.11)-(6.18) on the monitored
   channels (:func:`pemfc_lfc.fdi_kernel.nnas_update`, seed 3.3-3.26 / EKF 3.10-3.12), core detector;
3. control ``u = -K y`` (``lqr``, 6.22) or ``u = -K (y - O_s)`` (``resilient``, 6.24);
4. record the step row, stop on divergence (``X·X >= lim²`` or NaN);
5. exact ZOH propagation (6.1), (6.10): ``X <- Φ X + Γ [u; ΔP_l]``,
   ``X̂ <- Φ_o X̂ + Γ_ou u + Γ_oy (y - O_s)``.

Matrix-vector products are ``np.dot`` with the operands of the Python expressions, which numba hands
to the same OpenBLAS ``gemv`` as numpy: the rounding is the same, which matters because the NNAS of
an un-attacked channel amplifies a 1e-19 difference of u to 1e-6 within 0.5 s (measured with
explicit loops; see ``tests/pemfc_lfc/test_compiled_engines.py``). No fastmath.
"""

from __future__ import annotations


import numpy as np

from aftc_flight.jit import kernel

from .fdi_kernel import detector_step, nnas_update

#: kernel return codes
OK, DIVERGED, BAD_ESTIMATE = 0, 1, 2
#: row layout (the runner's ``signal_names()`` order)
N = 10
N_ROW = 54


@kernel
def lfc_run_steps(k0, k1, t_arr, x, x_hat, injected, f_ch, f_vals, bias, has_bias, noise, has_noise,
                  C, c_identity, monitored, nnas_st, eta, r_floor, rejected,
                  th, cl, need, alarm, count, run_start,
                  K, resilient, phi, gam, fd, gd_u, gd_y, loads, lim2,
                  rows, changes, onsets):
    """Run steps ``k0 <= k < k1``; returns ``(status, k_next, channel)``.

    State arrays updated in place: ``x`` (10), ``x_hat`` (10), ``nnas_st`` (n_mon, 18), ``rejected``
    (n_mon), detector ``alarm``/``count``/``run_start`` (n_mon). Outputs: ``rows[k]`` (54, the step
    record), ``changes[k]`` (n_mon, detector change codes), ``onsets[k]`` (n_mon, onset of a new
    alarm). ``status`` is :data:`OK` (``k_next = k1``), :data:`DIVERGED` (row ``k_next - 1`` recorded,
    then the state left the bound) or :data:`BAD_ESTIMATE` (non-finite estimate on ``channel``).
    """
    n_steps = t_arr.shape[0]
    nm = monitored.shape[0]
    nf = f_ch.shape[0]
    y = np.empty(N)
    y_f = np.empty(N)
    o_s = np.zeros(N)
    est_m = np.empty(nm)
    res = np.empty(N)
    w = np.empty(4)
    u = np.empty(2)
    ku = np.empty(2)
    ye = np.empty(N)
    pa = np.empty(N)
    pb = np.empty(N)
    oa = np.empty(N)
    ob = np.empty(N)
    oc = np.empty(N)
    cx = np.empty(N)
    chg = np.empty(nm, dtype=np.int8)
    ons = np.empty(nm)
    for k in range(k0, k1):
        t = t_arr[k]
        # 1. measurement (6.35)
        for i in range(N):
            y_f[i] = x[i] + injected[i]
        for j in range(nf):
            y_f[f_ch[j]] += f_vals[j, k]
        for i in range(N):
            yi = y_f[i]
            if has_bias:
                yi = yi + bias[i]
            if has_noise:
                yi = yi + noise[k, i]
            y[i] = yi
        # 2. anomaly detector: r = y - C X̂, O_s = NNAS(r), alarms
        if c_identity:
            for i in range(N):
                res[i] = y[i] - x_hat[i]
        else:  # the Python ``y - C @ x_hat`` (same gemv)
            np.dot(C, x_hat, cx)
            for i in range(N):
                res[i] = y[i] - cx[i]
        for j in range(nm):
            ok, m_next = nnas_update(nnas_st[j], res[monitored[j]], eta[j], r_floor[j])
            if not ok:
                rejected[j] += 1
            est_m[j] = m_next
        bad = detector_step(t, est_m, th, cl, need, alarm, count, run_start, chg, ons)
        if bad >= 0:
            return BAD_ESTIMATE, k, bad
        for i in range(N):
            o_s[i] = 0.0
        for j in range(nm):
            o_s[monitored[j]] = est_m[j]
            changes[k, j] = chg[j]
            onsets[k, j] = ons[j]
        # 3. control law (6.22) / (6.24), as the Python ``-(K @ y)`` / ``-(K @ (y - O_s))``
        for i in range(N):
            ye[i] = y[i] - o_s[i]
        np.dot(K, ye if resilient else y, ku)
        u[0] = -ku[0]
        u[1] = -ku[1]
        # 4. record
        row = rows[k]
        for i in range(N):
            row[i] = y[i]
            row[10 + i] = x[i]
            row[20 + i] = y_f[i] - x[i]
            row[30 + i] = o_s[i]
            row[40 + i] = 0.0
        for j in range(nm):
            row[40 + monitored[j]] = alarm[j]
        row[50] = u[0]
        row[51] = u[1]
        row[52] = loads[k, 0]
        row[53] = loads[k, 1]
        if not np.dot(x, x) < lim2:  # also catches NaN/Inf
            return DIVERGED, k + 1, -1
        # 5. exact ZOH propagation of plant (6.1) and observer (6.10)
        if k + 1 < n_steps:
            w[0] = u[0]
            w[1] = u[1]
            w[2] = loads[k, 0]
            w[3] = loads[k, 1]
            np.dot(phi, x, pa)
            np.dot(gam, w, pb)
            np.dot(fd, x_hat, oa)
            np.dot(gd_u, u, ob)
            np.dot(gd_y, ye, oc)
            for i in range(N):
                x[i] = pa[i] + pb[i]
                x_hat[i] = oa[i] + ob[i] + oc[i]
    return OK, k1, -1
