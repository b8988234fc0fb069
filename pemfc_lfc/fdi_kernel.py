"""Compiled (numba) FDI pieces shared by the PEMFC and LFC run kernels.

Module-level ``@numba.njit(cache=True)`` pure functions on float64 arrays, the same arithmetic in
the same order as the core's Python reference (``aftc_flight.core``), which stays the reference:

* :func:`nnas_update`: one m = n = 1 NNAS sample, seed (3.3)-(3.26) with the EKF update
  (3.10)-(3.12) and the noise recursion (3.11) -- a transcription of the core's estimates-only fast
  path ``aftc_flight.core.nnas._fast_update`` (the channel state row has the core's 18-entry layout
  ``[w, v1, v2, p00, p01, p02, p11, p12, p22, R, k, M(k-1), e(k-1), q0, q1, q2, M(k), σ(Z(k))]``,
  obtained from :meth:`aftc_flight.core.NNASBank.snapshot`);
* :func:`detector_step`: the core :class:`aftc_flight.core.Detector` threshold/persistence/
  hysteresis rule;
* :func:`analyzer_step`: the core :class:`aftc_flight.core.FaultAnalyzer` (seed Algorithm 1,
  sec. 5.4.3: suspicion = alarm and ``|ρ| >= tolerance`` held for the confirmation time).

No fastmath: results equal the Python reference to rounding (tested in ``tests/pemfc_lfc``).

The kernels are declared with :func:`aftc_flight.jit.kernel` (a cache that is fresh against every
module a kernel inlines).
"""

from __future__ import annotations

import math

from aftc_flight.fast.fdi_kernel import nnas_channel_update
from aftc_flight.jit import kernel

#: per-channel NNAS state row length (core fast-path layout)
NNAS_STATE_LEN = 18
#: detector change codes written by :func:`detector_step`
CHANGE_NONE, CHANGE_DETECTION, CHANGE_CLEAR = 0, 1, 2


@kernel
def nnas_update(st, r, eta, r_floor):
    r"""One sample of an m = n = 1 NNAS channel; returns ``(ok, M(k+1))``, ``st`` updated in place.

    Seed (3.4)-(3.6) (network), (3.12) (gradient H at θ(k-1)), (3.11) (innovation variance,
    floored at ``r_floor`` in the gain), (3.10) (EKF: :math:`K = PH/(H^TPH+R)`,
    :math:`\theta^+ = \theta + \eta K e`, :math:`P^+ = P - K H^T P + \mathrm{diag}(Q)`), (3.22)
    (output for k+1): the flight stack's kernel
    :func:`aftc_flight.fast.fdi_kernel.nnas_channel_update` on the row ``st`` (one copy of the maths
    for every plant). ``ok`` is False when the residual or the updated state is not finite: the state
    is then left unchanged and the held estimate ``M(k)`` is returned (the core's hold policy).
    """
    if not math.isfinite(r):
        return False, st[16]
    m_next = nnas_channel_update(st, 0, r, eta, r_floor)
    if not math.isfinite(m_next):
        return False, st[16]
    return True, m_next


@kernel
def detector_step(t_s, est, th, cl, need, alarm, count, run_start, change, onset):
    """One sample of the core threshold detector on ``est`` (per channel).

    A channel alarms when ``|M| > th`` has held for ``need`` samples; it clears when ``|M| < cl``
    has held for ``need`` samples. ``alarm`` (0/1), ``count`` and ``run_start`` are the detector
    state (updated in place); ``change[i]`` is set to :data:`CHANGE_DETECTION`/:data:`CHANGE_CLEAR`
    (else :data:`CHANGE_NONE`) and ``onset[i]`` to the first sample time of the exceedance run that
    raised an alarm. Returns -1, or the index of a channel whose estimate is not finite (the core
    raises; the caller does too).
    """
    for i in range(est.shape[0]):
        change[i] = CHANGE_NONE
        v = est[i]
        if not math.isfinite(v):
            return i
        a = abs(v)
        if alarm[i] == 0.0:
            if a > th[i]:
                if count[i] == 0:
                    run_start[i] = t_s
                count[i] += 1
                if count[i] >= need[i]:
                    alarm[i] = 1.0
                    count[i] = 0
                    change[i] = CHANGE_DETECTION
                    onset[i] = run_start[i]
            elif count[i] != 0:
                count[i] = 0
        else:
            if a < cl[i]:
                count[i] += 1
                if count[i] >= need[i]:
                    alarm[i] = 0.0
                    count[i] = 0
                    change[i] = CHANGE_CLEAR
            elif count[i] != 0:
                count[i] = 0
    return -1


@kernel
def analyzer_step(t_s, alarm, rho, tol, need, count, since, failed, declared):
    """One sample of the core fault analyzer (seed Algorithm 1, generalised).

    A channel not yet failed is suspected while ``alarm`` and ``|ρ| >= tol``; when suspicion has
    held for more than ``need`` samples (the core's ``count > ceil(confirmation/dt)``) it is declared
    failed: ``failed[i] = 1`` and ``declared[i] = 1`` for this sample (else 0), ``since[i]`` the
    start of suspicion. Returns -1, or the index of a channel whose ρ is not finite (the core raises).
    """
    for i in range(rho.shape[0]):
        declared[i] = 0
        if failed[i] != 0.0:
            continue
        r = rho[i]
        if not math.isfinite(r):
            return i
        if alarm[i] != 0.0 and abs(r) >= tol[i]:
            if count[i] == 0:
                since[i] = t_s
            count[i] += 1
            if count[i] > need:
                failed[i] = 1.0
                declared[i] = 1
        else:
            count[i] = 0
    return -1
