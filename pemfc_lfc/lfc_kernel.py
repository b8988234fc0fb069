"""Compiled (numba) run kernel of the two-area LFC: the whole time loop of :mod:`pemfc_lfc.lfc_runner`.

:func:`lfc_run_steps` runs steps ``k0 .. k1-1`` of a run on flat float64 arrays, the same arithmetic
as the Python loop of :func:`pemfc_lfc.lfc_runner.simulate` (the reference path):

1. false data (6.35): ``y_f = X + injected``, then every additive scripted fault in order
   (``y_f[ch] += s_j(t_k)``, shapes sampled beforehand with their vectorised ``values``);
   measurement ``y = y_f + bias + noise`` (noise pre-drawn exactly as the Python path draws it);
2. anomaly detector: residual ``r = y - C X̂`` (6.11), NNAS ``O_s`` (6.11)-(6.18) on the monitored
   channels (:func:`aftc_flight.core.nnas.nnas_bank_update`, seed 3.3-3.26 / EKF 3.10-3.12), core
   detector (:func:`aftc_flight.core.detection.detector_step`);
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

from aftc_flight.core.detection import detector_params_view, detector_state_view, detector_step
from aftc_flight.core.nnas import nnas_bank_update, nnas_params_view, nnas_state_view
from aftc_flight.jit import kernel

#: kernel return codes
OK, DIVERGED, BAD_ESTIMATE = 0, 1, 2
#: row layout (the runner's ``signal_names()`` order)
N = 10
N_ROW = 54


@kernel
def lfc_run_steps(k0, k1, t_arr, x, x_hat, injected, f_ch, f_vals, bias, has_bias, noise, has_noise,
                  C, c_identity, monitored, nnas_dims, nnas_p, nnas_s, det_p, det_s,
                  K, resilient, phi, gam, fd, gd_u, gd_y, loads, lim2,
                  rows, changes, onsets):
    """Run steps ``k0 <= k < k1``; returns ``(status, k_next, channel)``.

    The FDI state is the core kernels' flat buffers, read through their named views: NNAS bank
    ``nnas_p``/``nnas_s`` of ``nnas_dims = (n_mon, m_max, n_max)`` (:class:`aftc_flight.core.nnas.NNASParams`,
    :class:`~aftc_flight.core.nnas.NNASState`), detector ``det_p``/``det_s`` of n_mon channels.
    State arrays updated in place: ``x`` (10), ``x_hat`` (10), ``nnas_s``, ``det_s``. Outputs: ``rows[k]`` (54, the step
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
    chg = np.zeros(nm, dtype=np.int8)
    res_m = np.empty(nm)
    npar = nnas_params_view(nnas_p, nnas_dims[0], nnas_dims[1], nnas_dims[2])
    nst = nnas_state_view(nnas_s, nnas_dims[0], nnas_dims[1], nnas_dims[2])
    dpar = detector_params_view(det_p, nm)
    dst = detector_state_view(det_s, nm)
    alarm = dst.alarm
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
            res_m[j] = res[monitored[j]]
        nnas_bank_update(npar, nst, res_m, est_m)   # hold mode (the runner compiles no other)
        bad = detector_step(dpar, dst, t, est_m, chg)
        if bad:
            return BAD_ESTIMATE, k, bad - 1
        for i in range(N):
            o_s[i] = 0.0
        for j in range(nm):
            o_s[monitored[j]] = est_m[j]
            changes[k, j] = chg[j]
            onsets[k, j] = dst.run_start[j]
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
