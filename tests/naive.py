"""Slow, obviously correct references of the seed's FDI equations, for the tests only.

The package has one implementation of each algorithm (numba kernels over named state in
``aftc_flight.core``); these are the plain numpy/Python transcriptions the kernels are checked against:

* NNAS (seed ch. 3.2): :func:`nnas_forward` (3.5), (3.6), (3.12); :func:`noise_update` (3.11);
  :func:`ekf_update` (3.10) with process noise; :func:`eta_bound` (3.14); :func:`stability_margin`
  (3.25)-(3.26); :class:`NaiveNNAS`, one channel of any (m, n) built from them (the module docstring of
  ``aftc_flight.core.nnas``: sign convention, noise floor, hold rule);
* :class:`NaiveDetector`: threshold with persistence and hysteresis (``aftc_flight.core.detection``);
* :class:`NaiveAnalyzer`: seed Algorithm 1 as generalised in ``aftc_flight.core.analyzer``.
"""

from __future__ import annotations

import math

import numpy as np


def nnas_forward(theta: np.ndarray, m_hist: np.ndarray, e_hist: np.ndarray):
    """Network output, ``Z`` and gradient: ``Z = Σ V_j M(k-j) + Σ V_{m+j} e(k-j)`` (3.6),
    ``M = W σ(Z)`` (3.5), ``H = [σ(Z), W M(k-j) σ'(Z), W e(k-j) σ'(Z)]``, ``σ' = (1 - σ²)/2`` (3.12)."""
    w = float(theta[0])
    delta = np.concatenate([m_hist, e_hist])  # δ(k) of (3.3)
    z = float(theta[1:] @ delta)
    s = math.tanh(0.5 * z)
    ds = 0.5 * (1.0 - s * s)
    H = np.empty(theta.shape[0])
    H[0] = s
    H[1:] = w * ds * delta
    return w * s, z, H


def noise_update(r_prev: float, e: float, k: int) -> float:
    """``R(k) = R(k-1) + (e(k)² - R(k-1))/k`` (3.11), ``k`` 1-based."""
    if k < 1:
        raise ValueError(f"noise_update: sample count k must be >= 1, got {k}")
    return r_prev + (e * e - r_prev) / k


def ekf_update(theta: np.ndarray, P: np.ndarray, H: np.ndarray, e: float, R: float,
               eta: float, Q: np.ndarray | float = 0.0):
    """``K = P H (Hᵀ P H + R)⁻¹``, ``θ⁺ = θ + η K e``, ``P⁺ = P - K Hᵀ P + diag(Q)`` (3.10), with
    ``P - K Hᵀ P`` as ``P - (PH)(PH)ᵀ/S`` symmetrised. Returns ``(θ⁺, P⁺, HᵀPH)``."""
    ph = P @ H
    hph = float(H @ ph)
    inv = 1.0 / (hph + R)
    theta_new = theta + (eta * e * inv) * ph
    P_new = P - np.outer(ph, ph * inv)
    P_new = 0.5 * (P_new + P_new.T)
    p = P_new.shape[0]
    P_new.flat[:: p + 1] += Q
    return theta_new, P_new, hph


def eta_bound(H: np.ndarray, P: np.ndarray, R: float) -> float:
    """``2 + 2R / (‖H‖² λmax(P))`` (3.14, ‖H‖ squared); +inf when ``H = 0``."""
    hh = float(H @ H)
    if hh == 0.0:
        return math.inf
    lam = float(np.linalg.eigvalsh(P)[-1])
    if lam <= 0.0:
        return math.inf
    return 2.0 + 2.0 * R / (hh * lam)


def stability_margin(theta: np.ndarray, z: float, m: int) -> float:
    """Theorem 2.2: ``|W Δ Σ_{j≤m} V_j|``, ``Δ = (1 - σ²(Z))/2`` (3.25)-(3.26)."""
    s = math.tanh(0.5 * z)
    th = theta.tolist()
    return abs(th[0] * 0.5 * (1.0 - s * s) * math.fsum(th[1:1 + m]))


class NaiveNNAS:
    """One channel of any (m, n) from the functions above; ``step(r)`` returns
    ``(M(k+1), e(k), margin, eta_bound)`` or None for a held (non-finite) sample."""

    def __init__(self, cfg) -> None:
        self.m, self.n = int(cfg.m), int(cfg.n)
        self.theta = cfg.theta_init()
        self.P = cfg.P_init()
        self.Q = cfg.Q_init()
        self.R = float(cfg.R0)
        self.k = 0
        self.eta, self.r_floor = float(cfg.eta), float(cfg.r_floor)
        self.m_hist = np.zeros(self.m)
        self.e_hist = np.zeros(self.n)
        self.M = nnas_forward(self.theta, self.m_hist, self.e_hist)[0]

    def step(self, r: float):
        if not math.isfinite(r):
            return None
        M, _, H = nnas_forward(self.theta, self.m_hist, self.e_hist)   # M(k), H(k) at θ(k-1)
        e = r - M
        k = self.k + 1
        R = noise_update(self.R, e, k)
        Rb = max(R, self.r_floor)
        theta, P, _ = ekf_update(self.theta, self.P, H, e, Rb, self.eta, self.Q)
        if not math.isfinite(float(theta.sum()) + float(P.sum()) + R):
            return None
        m_hist = np.concatenate([[M], self.m_hist[:-1]])
        e_hist = np.concatenate([[e], self.e_hist[:-1]])
        M_next, z_next, _ = nnas_forward(theta, m_hist, e_hist)   # (3.22)
        margin = stability_margin(theta, z_next, self.m)
        bound = eta_bound(H, self.P, Rb)
        self.theta, self.P, self.R, self.k, self.m_hist, self.e_hist, self.M = theta, P, R, k, m_hist, e_hist, M_next
        return M_next, e, margin, bound


class NaiveDetector:
    """Threshold ``|x| > th`` for ``need`` samples raises, ``|x| < clear`` for ``need`` samples clears;
    ``step`` returns the alarms and a list of ``(channel, "detection" | "clear", onset or t)``."""

    def __init__(self, th, clear, need) -> None:
        self.th, self.clear, self.need = list(th), list(clear), list(need)
        n = len(self.th)
        self.alarm, self.count, self.start = [False] * n, [0] * n, [math.nan] * n

    def step(self, t: float, x):
        out = []
        for i, v in enumerate(x):
            if not self.alarm[i]:
                if abs(v) > self.th[i]:
                    if self.count[i] == 0:
                        self.start[i] = t
                    self.count[i] += 1
                    if self.count[i] >= self.need[i]:
                        self.alarm[i], self.count[i] = True, 0
                        out.append((i, "detection", self.start[i]))
                else:
                    self.count[i] = 0
            else:
                if abs(v) < self.clear[i]:
                    self.count[i] += 1
                    if self.count[i] >= self.need[i]:
                        self.alarm[i], self.count[i] = False, 0
                        out.append((i, "clear", t))
                else:
                    self.count[i] = 0
        return list(self.alarm), out


class NaiveAnalyzer:
    """Suspected while alarmed and ``|ρ| >= tol``; declared failed (once) when suspicion has held for
    more than ``need`` samples; ``step`` returns the channels declared at this sample."""

    def __init__(self, tol, need: int) -> None:
        self.tol, self.need = list(tol), int(need)
        n = len(self.tol)
        self.count, self.since, self.failed = [0] * n, [math.nan] * n, [False] * n

    def step(self, t: float, alarms, rho):
        new = []
        for i in range(len(self.tol)):
            if self.failed[i]:
                continue
            if alarms[i] and abs(rho[i]) >= self.tol[i]:
                if self.count[i] == 0:
                    self.since[i] = t
                self.count[i] += 1
                if self.count[i] > self.need:
                    self.failed[i] = True
                    new.append(i)
            else:
                self.count[i] = 0
        return new
