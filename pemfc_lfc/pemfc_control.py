"""PEMFC controllers: FBL (5.21) with a PI stabilizer, and active FTC (5.20), (5.22) + Algorithm 1.

Both controllers use the same PI stabilizer, tuned once (:data:`PEMFC_PI`), and the same valve limits.
The maths are pure functions; :class:`PEMFCController` holds the state (PI integrals, NNAS banks,
detector, fault analyzer, which valve is in the loop).

G(x) is diagonal (5.19), so the inversions of (5.18), (5.20), (5.21) are per channel divisions; the
tests check them against the core's :func:`aftc_flight.core.feedback_linearization` and
:func:`aftc_flight.core.actuator_residual`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from aftc_flight.core import Detector, FaultAnalyzer, NNASBank, NNASConfig, NNASSnapshot

from .pemfc_model import FastConstants, PEMFCParams, affine_terms, fast_output_terms

CONTROLLERS = ("fbl", "active-ftc")
CHANNELS = ("u_h2", "u_o2")


@dataclass(frozen=True)
class PIGains:
    r"""PI stabilizer of the FBL loop, seed (3.39)-(3.40) form, per output.

    .. math:: v = \dot y_d + k_1 e + k_2 \int e\,dt,\qquad e = y_d - y

    With the FBL the closed loop of each output is :math:`\ddot e + k_1\dot e + k_2 e = 0`
    ((3.40) lost its "= 0"); critical damping :math:`k_1^2 = 4 k_2` (the seed asks k1 <= 4 k2...
    for limited overshoot; READING.md). Defaults [E]: a double pole at -5 rad/s (k1 = 10 1/s,
    k2 = 25 1/s^2), 2-3x faster than the slowest internal (water) dynamics at full load
    (-1.1 to -1.6 1/s) and slow enough for the 100 Hz loop (10x margin). Chosen once.
    """

    k1_per_s: float = 10.0
    k2_per_s2: float = 25.0


#: The one PI tuning of the PEMFC plant (both controllers).
PEMFC_PI = PIGains()


@dataclass(frozen=True)
class PEMFCFDIDefaults:
    """FDI settings of the PEMFC plant, chosen once.

    ``nnas``: seed 5.5 values P0 = 15 I3, theta0 = [2, 2, 2], R0 = 2e-5, eta = 1 (m = n = 1) [V],
    with ``r_floor = R0`` (R of (5.15) never below its initial value in the gain; the same guard as
    the LFC: on a noise-free start (5.15) drives R to 0 and the first small residual gives a huge
    EKF step) and Q = 0 (the seed's (5.14); the PEMFC faults are steps).
    ``threshold_pu`` 0.05 pu [E]: half the analyzer's 0.1 pu tolerance. ``persistence_s`` 0.03 s
    (3 samples) [E] so that detection (3 samples) + the seed's 0.2 s confirmation stays within the
    issue's 0.3 s switch-over budget. ``tolerance_pu`` 0.1 pu and ``confirmation_s`` 0.2 s are the
    seed's Algorithm 1 [V seed 5.4.3].
    """

    nnas: NNASConfig = field(default_factory=lambda: NNASConfig(m=1, n=1, P0=15.0, R0=2e-5, eta=1.0, Q=0.0,
                                                                theta0=(2.0, 2.0, 2.0), r_floor=2e-5))
    threshold_pu: float = 0.05
    persistence_s: float = 0.03
    clear_fraction: float = 0.5
    tolerance_pu: float = 0.1
    confirmation_s: float = 0.2
    #: time constant of an optional first-order low-pass on the FD residual r = û - u and on the
    #: remaining fault ρ = û - u_nom (0 = off, the seed's raw (5.20); see :func:`lowpass_step`) [E]
    residual_tau_s: float = 0.0
    #: time constant of the low-pass on ρ alone, when it should differ from ``residual_tau_s``
    #: (None = the same filter; 0 = raw ρ) [E]; see NOTES.md "Switch-over under sensor noise"
    remaining_tau_s: float | None = None


#: Valve command range, pu of full-scale flow [E]: a valve cannot push more than full scale nor
#: suck gas back.
U_MIN_PU = 0.0
U_MAX_PU = 1.0


def output_terms(x: np.ndarray, i_fc_apcm2: float, params: PEMFCParams) -> tuple[np.ndarray, np.ndarray]:
    """Diagonal of G(x) (5.19) and the disturbance term p_y(x) d of the two outputs (5.19).

    Returns
    -------
    g_diag : ndarray (2,)
        ``[L_g1 h1, L_g2 h2]``, atm/s per pu.
    pd : ndarray (2,)
        ``[p_1(x) I, p_3(x) I]``, atm/s.
    """
    _, g1, g2, p = affine_terms(x, params)
    return np.array([g1[0], g2[2]]), np.array([p[0], p[2]]) * i_fc_apcm2


def fbl_law(v: np.ndarray, g_diag: np.ndarray, pd: np.ndarray) -> np.ndarray:
    r"""Feedback-linearizing input, seed (5.21): :math:`u = G^{-1}(x)\,(v - p(x) d)`."""
    return (v - pd) / g_diag


def actuator_estimate(ydot: np.ndarray, g_diag: np.ndarray, pd: np.ndarray) -> np.ndarray:
    r"""Nonlinear actuator observer, seed (5.20): :math:`\hat u = G^{-1}(x)(\dot y - p(x) d)`.

    With the measured output derivative ẏ this is the flow that actually reached the electrodes;
    ``û - u`` is the core's actuator residual (3.33 sign convention), whose NNAS estimate converges
    to the valve fault in pu.
    """
    return (ydot - pd) / g_diag


def lowpass_step(state: float, sample: float, dt_s: float, tau_s: float) -> float:
    r"""One step of a first-order low-pass :math:`1/(\tau s + 1)`, backward Euler:
    :math:`x_k = x_{k-1} + \frac{\Delta t}{\tau + \Delta t}(s_k - x_{k-1})`.

    Optional smoothing of the residual (3.33)/(5.20) before the NNAS: (5.20) differentiates the
    measured pressure, which turns sensor noise σ into ``√2 σ / (Δt G)`` pu of û noise; the filter
    trades it for a lag τ. Not in the seed (noise-free); off by default.
    """
    return state + dt_s / (tau_s + dt_s) * (sample - state)


def ftc_law(u_nominal: np.ndarray, m_estimate: np.ndarray) -> np.ndarray:
    r"""Compensated command, seed (5.22) realised in the input domain (core (3.41)):
    :math:`u = G^{-1}(v - p d) - M`.

    The printed (5.22) subtracts M inside the bracket, i.e. in atm/s; M is the NNAS estimate of
    the *valve* fault in pu (5.20), so it is subtracted after the inversion (the two agree when the
    bracket holds ``G M``).
    """
    return u_nominal - m_estimate


class PEMFCController:
    """FBL + PI (``fbl``) or FBL + PI + NNAS FD + compensation + fault analyzer (``active-ftc``).

    The FD (NNAS + detector) also runs, as a monitor only, under ``fbl``, so both runs publish the
    same signals. Under ``active-ftc`` the fault analyzer calls ``on_switch(channel, t_s)`` when it
    declares a valve failed: the plant then routes that channel's command to the redundant valve.

    Parameters
    ----------
    controller : {"fbl", "active-ftc"}
    params : PEMFCParams
    dt_s : float
    fdi : PEMFCFDIDefaults
    on_switch : callable(channel_index, t_s)
    pi : PIGains
    """

    def __init__(self, controller: str, params: PEMFCParams, dt_s: float, fdi: PEMFCFDIDefaults,
                 on_switch: Callable[[int, float], None], pi: PIGains = PEMFC_PI,
                 thresholds_pu: np.ndarray | None = None) -> None:
        if controller not in CONTROLLERS:
            raise ValueError(f"unknown PEMFC controller {controller!r}; known: {', '.join(CONTROLLERS)}")
        self.controller = controller
        self.active = controller == "active-ftc"
        self.params = params
        self._fc = FastConstants.of(params)
        self.dt_s = float(dt_s)
        self.pi = pi
        self.bank = NNASBank([fdi.nnas] * len(CHANNELS))
        self._fresh = self.bank.snapshot()
        th = np.full(2, fdi.threshold_pu) if thresholds_pu is None else np.asarray(thresholds_pu, dtype=float)
        self.detector = Detector(th, fdi.persistence_s, fdi.clear_fraction, dt_s, names=CHANNELS)
        self._on_switch = on_switch
        self.analyzer = FaultAnalyzer(fdi.tolerance_pu, fdi.confirmation_s, dt_s, self._failure, names=CHANNELS)
        # per-channel state as plain floats (the per-step maths is scalar, G is diagonal); the array
        # views below are built on demand
        self._integral = [0.0, 0.0]
        self._est = [0.0, 0.0]
        self._alarm = [False, False]
        self._failed = [False, False]
        self._u_hat = [math.nan, math.nan]
        self._tau = float(fdi.residual_tau_s)
        if not (math.isfinite(self._tau) and self._tau >= 0.0):
            raise ValueError(f"PEMFCFDIDefaults.residual_tau_s must be >= 0, got {fdi.residual_tau_s!r}")
        self._tau_rho = self._tau if fdi.remaining_tau_s is None else float(fdi.remaining_tau_s)
        if not (math.isfinite(self._tau_rho) and self._tau_rho >= 0.0):
            raise ValueError(f"PEMFCFDIDefaults.remaining_tau_s must be >= 0, got {fdi.remaining_tau_s!r}")
        self._res_f = [0.0, 0.0]  # low-pass states (residual_tau_s / remaining_tau_s > 0 only)
        self._rho_f = [0.0, 0.0]
        self._prev: tuple | None = None  # (y, g_diag, p_y, i_fc, u_sent, u_nominal) of the previous step

    @property
    def integral(self) -> np.ndarray:
        """PI integral of the output error per channel (atm s)."""
        return np.array(self._integral)

    @property
    def estimate(self) -> np.ndarray:
        """NNAS fault estimate M per valve (pu), the one the current command used."""
        return np.array(self._est)

    @property
    def alarms(self) -> np.ndarray:
        return np.array(self._alarm, dtype=bool)

    @property
    def failed(self) -> np.ndarray:
        return np.array(self._failed, dtype=bool)

    @property
    def u_hat(self) -> np.ndarray:
        """Actuator observer output û (5.20) per valve (pu), NaN before the second sample."""
        return np.array(self._u_hat)

    def _failure(self, channel: int, t_s: float) -> None:
        if self.active:
            # restart the switched valve's NNAS (the fault it learnt is gone with the failed valve)
            cur = self.bank.snapshot()
            chans = list(cur.channels)
            chans[channel] = self._fresh.channels[channel]
            self.bank.restore(NNASSnapshot(tuple(chans), cur.last, cur.rejected))
            self._res_f[channel] = 0.0  # and its residual filter (the new valve is healthy)
            self._rho_f[channel] = 0.0
            self._on_switch(channel, t_s)

    def step(self, t_s: float, x_meas: tuple, i_fc_apcm2: float, y_ref: tuple) -> tuple[list, list]:
        """One control step; returns (u_sent, u_nominal) in pu, one float per valve.

        ``x_meas``: the 5 pressures as the controller sees them (P_H2, P_O2 through the sensor
        model), a tuple of floats. Per-channel scalar maths (G is diagonal): the pure functions
        :func:`fbl_law`, :func:`actuator_estimate`, :func:`ftc_law` applied to floats.
        """
        g11, g22, p1, p3 = fast_output_terms(x_meas, self._fc)
        y = (x_meas[0], x_meas[2])
        g = (g11, g22)
        py = (p1, p3)
        dt = self.dt_s
        if self._prev is not None:
            y0, g0, py0, i0, u0, un0 = self._prev
            # measured output derivative over the last step (backward difference) and the model
            # terms averaged over that step (trapezoid, with the current applied then): exact to
            # O(dt^2) for inputs held over the step
            u_hat = [actuator_estimate((y[j] - y0[j]) / dt, 0.5 * (g0[j] + g[j]), 0.5 * (py0[j] + py[j]) * i0)
                     for j in (0, 1)]
            self._u_hat = u_hat
            # NNAS on the core's estimates-only fast path (same update as ``step``; the diagnostics
            # arrays are not used here)
            res = (u_hat[0] - u0[0], u_hat[1] - u0[1])      # r = û - u (3.33), pu
            rho = (u_hat[0] - un0[0], u_hat[1] - un0[1])    # remaining fault û - u_nom (Algorithm 1)
            tau, tau_rho = self._tau, self._tau_rho
            if tau > 0.0:
                rf = self._res_f
                res = (lowpass_step(rf[0], res[0], dt, tau), lowpass_step(rf[1], res[1], dt, tau))
                self._res_f = list(res)
            if tau_rho > 0.0:
                pf = self._rho_f
                rho = (lowpass_step(pf[0], rho[0], dt, tau_rho), lowpass_step(pf[1], rho[1], dt, tau_rho))
                self._rho_f = list(rho)
            est = self.bank.step_estimates(res)
            self._est = est
            self._alarm = self.detector.step(t_s, est).tolist()
            if self.active:
                self._failed = self.analyzer.step(t_s, self._alarm, rho).tolist()
        k1, k2 = self.pi.k1_per_s, self.pi.k2_per_s2
        u_sent, u_nom_out, u_nom_clip = [0.0, 0.0], [0.0, 0.0], [0.0, 0.0]
        integral, est = self._integral, self._est
        for j in (0, 1):
            e = y_ref[j] - y[j]
            v = k1 * e + k2 * (integral[j] + e * dt)  # PI stabilizer
            u_nom = fbl_law(v, g[j], py[j] * i_fc_apcm2)  # (5.21)
            u_cmd = ftc_law(u_nom, est[j]) if self.active else u_nom  # (5.22)
            u_c = min(U_MAX_PU, max(U_MIN_PU, u_cmd))
            # conditional integration (anti-windup): hold the integral while the valve is saturated
            # in the direction the error pushes it
            push = e * g[j]
            if not ((u_cmd > U_MAX_PU and push > 0) or (u_cmd < U_MIN_PU and push < 0)):
                integral[j] += e * dt
            u_sent[j] = u_c
            u_nom_out[j] = u_nom
            u_nom_clip[j] = min(U_MAX_PU, max(U_MIN_PU, u_nom))
        self._prev = (y, g, py, i_fc_apcm2, tuple(u_sent), tuple(u_nom_clip))
        return u_sent, u_nom_out
