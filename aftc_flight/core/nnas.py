"""NNAS: single-neuron recurrent fault observer per channel, weights tuned online by an EKF.

Seed chapter 3.2 (eqs. 3.3-3.26); the same recursion is (6.11)-(6.18) in chapter 6.

Sign convention
---------------
The bank is driven, every sample k, by a residual ``r(k)`` per channel: **measured minus
model-predicted, in the channel's own units** (deflection in rad for an aircraft surface, pu for a
valve, the sensor's unit for a sensor channel). Its output ``M(k)`` converges to the fault in those
units: a +0.5 bias in the residual gives ``M -> +0.5``. The actuator residual generator in
:mod:`aftc_flight.core.residuals` returns ``r = û - u`` (the negative of the seed's ``u - û``), so
``r -> f_a``. The seed's actuator error ``ũ = u - (û + M_seed)`` of (3.33) equals ``-e`` below with
``M_seed = -M``: read literally, the seed's M converges to ``-f_a``, which contradicts its own
compensation ``u = ... - M`` of (3.41)/(4.29). We flip the sign of M so that the estimate is the
fault and compensation subtracts it.

The network error of (3.3)-(3.10) is then the *innovation*

.. math:: e(k) = r(k) - M(k),

i.e. the seed's ``e = y - ŷ`` with ``ŷ = model + M``. With ``H = ∂M/∂θ`` (3.12), the update
``θ += η K e`` moves ``M`` toward ``r`` (the seed writes ``H = ∂e/∂θ``; with ``e = r - M`` that is
``-∂M/∂θ``, and the printed components (3.12) are those of ``+∂M/∂θ``: we use ``∂M/∂θ`` throughout,
which is the only sign for which (3.10) descends). ``tests/core/test_nnas.py`` shows convergence.

One step (per channel), on receiving r(k)
-----------------------------------------
The prediction ``M(k) = W σ(Z(k))`` (3.5) with ``Z(k) = Σ_j V_j M(k-j) + Σ_j V_{m+j} e(k-j)``
(3.6) and ``σ(x) = (1-e^{-x})/(1+e^{-x}) = tanh(x/2)`` (3.4) was formed at the end of the previous
step with θ(k-1). Then:

1. ``e(k) = r(k) - M(k)``.
2. ``H(k) = [σ(Z), W M(k-j) σ'(Z), W e(k-j) σ'(Z)]`` at θ(k-1) (3.12), ``σ' = (1-σ²)/2``.
3. ``R(k) = R(k-1) + (e(k)² - R(k-1))/k`` (3.11), ``k = 1, 2, ...`` counted from the (re)start.
4. ``K = P H / (Hᵀ P H + R̄)``, ``θ(k) = θ(k-1) + η K e``, ``P ← P - K Hᵀ P + Q`` (3.10).
5. ``M(k+1) = W σ(Σ_j V_j M(k-j+1) + B(k))``, ``B(k) = Σ_j V_{m+j} e(k-j+1)`` with θ(k) (3.22)/(3.34).

``step`` returns ``M(k+1)`` as the estimate: the fault estimate that already uses r(k), to be
subtracted by the controller at the coming sample. The Theorem 2.2 margin is that of θ(k) at Z(k+1).

Departures from the seed (documented, and off or inert in the seed's own case)
-------------------------------------------------------------------------------
- **Noise floor** ``R̄ = max(R(k), r_floor)``: on a noise-free, fault-free start (3.11) gives
  ``R = 0`` while ``H = 0`` and the gain of (3.10) is 0/0; and after a long noise-free stretch a
  tiny R turns the first small residual into an enormous EKF step (in this project's LFC runs an
  un-attacked channel's NNAS jumped to -17 pu with a 1e-12 floor). The floor defaults to ``R0`` (the seed's
  initial noise variance doubles as the least noise the gain assumes); it only enters the gain and
  the η bound, R itself follows (3.11) exactly. While ``R(k) >= r_floor`` the update is the seed's.
- **Process noise** ``Q`` (scalar or one value per parameter, added to the diagonal of P after the
  update): the seed's P update has none, so P collapses and the observer stops following a fault that
  keeps changing. ``Q = 0`` (the default) is exactly (3.10). :func:`tracking_q` gives the values the
  tests use to track the seed's triangular fault.
- **Symmetric P**: the update is computed as ``P - (PH)(PH)ᵀ/S``, which equals ``P - K Hᵀ P`` for a
  symmetric P and is symmetric by construction.
- **Non-finite samples**: a NaN/Inf residual (or a non-finite result) never reaches θ or P. The
  channel is *held*: state unchanged, estimate = previous estimate, innovation NaN, ``valid`` False,
  and the channel's rejection counter increments. ``NNASConfig(nonfinite="raise")`` raises instead.
- **η bound** (3.14) is evaluated as ``2 + 2R̄ / (‖H‖² λmax(P))``: the printed ``‖H‖`` must be
  squared for (3.14) to imply (3.15) (``HᵀPH ≤ ‖H‖² λmax(P)``). With ``H = 0`` the bound is +inf.
- **Theorem 2.2 margin** ``|W Δ Σ_{j≤m} V_j|`` with ``Δ = (1-σ²(Z))/2`` (3.25) is evaluated with θ(k)
  at the current operating point ``Z(k+1)`` (the equilibrium ``z*`` is not known on line). The seed's
  own θ0 = [2, 2, 2] gives 2 at Z = 0, i.e. it starts outside Theorem 2.2 (reported, not changed).

Scale
-----
``|M| <= |W|`` because ``|σ| < 1``: with the seed's θ0 = [2, 2, 2] a fault of up to about 1-2 channel
units converges in a fraction of a second (0.5 in < 0.1 s, 1.0 in 0.12 s at 100 Hz), a larger one
only as fast as the EKF can grow W (measured: a step of 5 settles to 5 % in 5.7 s, a step of 10 is
not settled after 15 s). Feed SI residuals (rad, pu), or scale ``theta0[0]`` to the expected fault size.

Implementation
--------------
One implementation, numba kernels over named state (:class:`NNASParams`, :class:`NNASState`:
``NamedTuple`` views of one flat float64 buffer each, :func:`nnas_params_view`,
:func:`nnas_state_view`): :func:`nnas_channel_update` (one channel, any ``(m, n)``, loops over the
small arrays), :func:`nnas_bank_update` (estimates only) and :func:`nnas_bank_step` (with the
Theorem 2.2 margin and the η bound). For ``m = n = 1`` the arithmetic is in the order of the former
plain-float path: ``P H`` and ``Hᵀ P H`` as left-to-right sums, the P update on the upper triangle
and mirrored, ``tanh(0.5 z)``, λmax(P) in closed form for 3×3 (Jacobi rotations otherwise; nothing allocated).
:class:`NNASBank` is the Python shell: it owns the buffers and calls the kernels, compiled
(``engine="compiled"``) or as their uncompiled twins (``engine="python"``, :func:`aftc_flight.jit.python`).
The compiled active FTC and the PEMFC/LFC run kernels call the same kernels on their own buffers.
The slow numpy references of (3.5)/(3.6)/(3.12), (3.11), (3.10), (3.14), (3.25) live in
``tests/naive.py``; the kernels are tested against them.
"""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass
from typing import NamedTuple, Sequence

import numpy as np

from .. import jit
from ..jit import kernel

__all__ = [
    "TRACKING_Q",
    "tracking_q",
    "NNASConfig",
    "NNASStep",
    "NNASSnapshot",
    "NNASBank",
    "NNASParams",
    "NNASState",
    "sigma",
    "nnas_params_size",
    "nnas_state_size",
    "nnas_params_view",
    "nnas_state_view",
    "nnas_channel_update",
    "nnas_bank_update",
    "nnas_bank_step",
    "nnas_copy_channel",
]

def tracking_q(m: int = 1, n: int = 1) -> tuple[float, ...]:
    """Process noise that keeps the seed's chapter-5 initialisation tracking a changing fault.

    ``1e-5`` on W (the amplitude follows a ramping fault), 0 on the recurrent weights
    ``V_1..V_m`` and ``1e-3`` on the error weights ``V_{m+1}..V_{m+n}`` (the EKF keeps re-learning
    how much of the last error to feed back, which is what passes measurement noise into M).
    Tuned at 100 Hz with residual noise σ = 0.01 (``tests/core/test_nnas.py``); per sample, so scale
    it with the rate. ``Q = 0`` is the seed.
    """
    return (1e-5,) + (0.0,) * int(m) + (1e-3,) * int(n)


#: :func:`tracking_q` for m = n = 1.
TRACKING_Q = tracking_q(1, 1)


def sigma(x):
    """Activation of the seed, eq. (3.4).

    .. math:: \\sigma(x) = \\frac{1 - e^{-x}}{1 + e^{-x}} = \\tanh(x/2)

    Computed as ``tanh(x/2)`` (no overflow for large ``|x|``).
    """
    return np.tanh(0.5 * np.asarray(x, dtype=float))


@dataclass(frozen=True)
class NNASConfig:
    """Configuration of one NNAS channel (seed chapter-5 values by default).

    Parameters
    ----------
    m, n : int
        Past outputs and past errors fed back (3.6); seed ch. 5: m = n = 1.
    theta0 : sequence of float, optional
        Initial ``[W, V_1..V_{m+n}]``; default all 2.0 (seed ch. 5: θ0 = [2, 2, 2]).
    P0 : float or (p, p) array
        Initial covariance; a float means ``P0·I`` (seed: 15·I).
    R0 : float
        Initial noise variance (seed: 2e-5), > 0.
    eta : float
        Learning coefficient η > 0 (seed: 1). Values outside (3.14) are accepted and reported.
    Q : float or sequence of float
        Process noise per parameter and sample, >= 0 (0 = seed). See :data:`TRACKING_Q`.
    r_floor : float, optional
        Floor of R in the gain, > 0 (guards 0/0 on a noise-free, fault-free start). Default: R0.
    nonfinite : {"hold", "raise"}
        What a NaN/Inf residual sample does (see module docstring).
    """

    m: int = 1
    n: int = 1
    theta0: Sequence[float] | None = None
    P0: float | Sequence[Sequence[float]] = 15.0
    R0: float = 2e-5
    eta: float = 1.0
    Q: float | Sequence[float] = 0.0
    r_floor: float | None = None
    nonfinite: str = "hold"

    def __post_init__(self) -> None:
        for name in ("m", "n"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < 1:
                raise ValueError(f"NNASConfig.{name} must be an integer >= 1, got {v!r}")
        p = self.size
        th = self.theta_init()
        if th.shape != (p,) or not np.all(np.isfinite(th)):
            raise ValueError(f"NNASConfig.theta0 must be {p} finite numbers (1+m+n), got {self.theta0!r}")
        P = self.P_init()
        if P.shape != (p, p) or not np.all(np.isfinite(P)) or not np.allclose(P, P.T):
            raise ValueError(f"NNASConfig.P0 must be a positive float or a symmetric {p}x{p} matrix")
        if np.linalg.eigvalsh(P)[0] <= 0.0:
            raise ValueError("NNASConfig.P0 must be positive definite")
        if self.r_floor is None:
            object.__setattr__(self, "r_floor", self.R0)
        for name in ("R0", "eta", "r_floor"):
            v = getattr(self, name)
            if not (isinstance(v, numbers.Real) and not isinstance(v, bool) and math.isfinite(v) and v > 0):
                raise ValueError(f"NNASConfig.{name} must be a finite number > 0, got {v!r}")
        q = self.Q_init()
        if q.shape != (p,) or not np.all(np.isfinite(q)) or np.any(q < 0):
            raise ValueError(f"NNASConfig.Q must be a number >= 0 or {p} numbers >= 0, got {self.Q!r}")
        if self.nonfinite not in ("hold", "raise"):
            raise ValueError(f"NNASConfig.nonfinite must be 'hold' or 'raise', got {self.nonfinite!r}")

    @property
    def size(self) -> int:
        """Number of parameters ``1 + m + n``."""
        return 1 + int(self.m) + int(self.n)

    def theta_init(self) -> np.ndarray:
        if self.theta0 is None:
            return np.full(self.size, 2.0)
        return np.array(self.theta0, dtype=float).reshape(-1)

    def P_init(self) -> np.ndarray:
        P0 = self.P0
        if np.ndim(P0) == 0:
            return float(P0) * np.eye(self.size)
        return np.array(P0, dtype=float)

    def Q_init(self) -> np.ndarray:
        if np.ndim(self.Q) == 0:
            return np.full(self.size, float(self.Q))
        return np.array(self.Q, dtype=float).reshape(-1)


@dataclass(frozen=True)
class NNASStep:
    """What one bank step returns; every field is an array with one entry per channel.

    Attributes
    ----------
    estimate : ndarray
        ``M(k)``, the fault estimate in the channel's units.
    innovation : ndarray
        ``e(k) = r(k) - M(k)`` (NaN on a held channel).
    margin : ndarray
        Theorem 2.2 margin ``|W Δ Σ V_j|`` (stable below 1).
    eta_bound : ndarray
        Right side of (3.14) (+inf when H = 0).
    eta_ok : ndarray of bool
        ``0 < η < eta_bound``.
    margin_ok : ndarray of bool
        ``margin < 1``.
    valid : ndarray of bool
        False where the sample was non-finite and the channel was held.
    """

    estimate: np.ndarray
    innovation: np.ndarray
    margin: np.ndarray
    eta_bound: np.ndarray
    eta_ok: np.ndarray
    margin_ok: np.ndarray
    valid: np.ndarray


@dataclass(frozen=True)
class NNASSnapshot:
    """Full, immutable state of an :class:`NNASBank` (for replays and campaigns)."""

    channels: tuple  # per channel: (theta, P, R, k, m_hist, e_hist, M, sigma_z)
    last: tuple  # last (margin, eta_bound) per channel
    rejected: tuple



# ====================================================================== named state and kernels
class NNASParams(NamedTuple):
    """Configuration of a bank, one row per channel (views of one flat float64 buffer,
    :func:`nnas_params_view`); ``p_max = 1 + m_max + n_max``."""

    m: np.ndarray                #: (nc,) past outputs fed back, (3.6) (whole numbers)
    n: np.ndarray                #: (nc,) past errors fed back, (3.6)
    eta: np.ndarray              #: (nc,) learning coefficient η, (3.10)
    r_floor: np.ndarray          #: (nc,) floor of R in the gain (module docstring)
    nonfinite_raise: np.ndarray  #: (nc,) 1.0: a non-finite sample is an error, 0.0: the channel is held
    Q: np.ndarray                #: (nc, p_max) process noise added to the diagonal of P


class NNASState(NamedTuple):
    """State of a bank, one row per channel (views of one flat float64 buffer, :func:`nnas_state_view`).

    Channel ``i`` uses ``theta[i, :p]``, ``P[i, :p, :p]``, ``m_hist[i, :m]``, ``e_hist[i, :n]`` with its
    own ``p = 1 + m + n``; the rest of a row is padding (banks of mixed (m, n)).
    """

    theta: np.ndarray      #: (nc, p_max) ``[W, V_1 .. V_{m+n}]`` (3.9)
    P: np.ndarray          #: (nc, p_max, p_max) EKF covariance, symmetric (3.10)
    R: np.ndarray          #: (nc,) innovation variance (3.11)
    k: np.ndarray          #: (nc,) samples since the (re)start (whole numbers)
    m_hist: np.ndarray     #: (nc, m_max) ``M(k-1) .. M(k-m)``
    e_hist: np.ndarray     #: (nc, n_max) ``e(k-1) .. e(k-n)``
    M: np.ndarray          #: (nc,) prediction ``M(k)`` for the coming sample (3.22)
    sigma_z: np.ndarray    #: (nc,) ``σ(Z(k))`` of that prediction (3.4)
    rejected: np.ndarray   #: (nc,) non-finite samples held so far
    margin: np.ndarray     #: (nc,) last Theorem 2.2 margin (3.25) (NaN: not computed)
    eta_bound: np.ndarray  #: (nc,) last right side of (3.14) (NaN: not computed)
    work: np.ndarray       #: (3 p_max + 2 p_max²,) scratch of one channel update (no meaning between calls)


def nnas_params_size(nc: int, m_max: int, n_max: int) -> int:
    """Length of the flat buffer behind :class:`NNASParams`."""
    return 5 * nc + nc * (1 + m_max + n_max)


def nnas_state_size(nc: int, m_max: int, n_max: int) -> int:
    """Length of the flat buffer behind :class:`NNASState`."""
    p = 1 + m_max + n_max
    return nc * (p + p * p + 7 + m_max + n_max) + 3 * p + 2 * p * p


@kernel
def nnas_params_view(buf, nc, m_max, n_max):
    """:class:`NNASParams` of views of ``buf`` (length :func:`nnas_params_size`), fields in order."""
    p = 1 + m_max + n_max
    m = buf[0:nc]
    n = buf[nc:2 * nc]
    eta = buf[2 * nc:3 * nc]
    r_floor = buf[3 * nc:4 * nc]
    nonfinite_raise = buf[4 * nc:5 * nc]
    Q = buf[5 * nc:5 * nc + nc * p].reshape((nc, p))
    return NNASParams(m, n, eta, r_floor, nonfinite_raise, Q)


@kernel
def nnas_state_view(buf, nc, m_max, n_max):
    """:class:`NNASState` of views of ``buf`` (length :func:`nnas_state_size`), fields in order."""
    p = 1 + m_max + n_max
    o = 0
    theta = buf[o:o + nc * p].reshape((nc, p))
    o += nc * p
    P = buf[o:o + nc * p * p].reshape((nc, p, p))
    o += nc * p * p
    R = buf[o:o + nc]
    k = buf[o + nc:o + 2 * nc]
    o += 2 * nc
    m_hist = buf[o:o + nc * m_max].reshape((nc, m_max))
    o += nc * m_max
    e_hist = buf[o:o + nc * n_max].reshape((nc, n_max))
    o += nc * n_max
    M = buf[o:o + nc]
    sigma_z = buf[o + nc:o + 2 * nc]
    rejected = buf[o + 2 * nc:o + 3 * nc]
    margin = buf[o + 3 * nc:o + 4 * nc]
    eta_bound = buf[o + 4 * nc:o + 5 * nc]
    o += 5 * nc
    work = buf[o:o + 3 * p + 2 * p * p]
    return NNASState(theta, P, R, k, m_hist, e_hist, M, sigma_z, rejected, margin, eta_bound, work)


@kernel(_nrt=False)
def lam_max_sym3(a00, a01, a02, a11, a12, a22):
    """Largest eigenvalue of a symmetric 3x3 matrix (closed form, trigonometric)."""
    p1 = a01 * a01 + a02 * a02 + a12 * a12
    q = (a00 + a11 + a22) / 3.0
    if p1 == 0.0:
        return max(a00, a11, a22)
    b00, b11, b22 = a00 - q, a11 - q, a22 - q
    p2 = b00 * b00 + b11 * b11 + b22 * b22 + 2.0 * p1
    p = math.sqrt(p2 / 6.0)
    det = (b00 * (b11 * b22 - a12 * a12) - a01 * (a01 * b22 - a12 * a02)
           + a02 * (a01 * a12 - b11 * a02))
    rr = det / (2.0 * p * p * p)
    if rr <= -1.0:
        phi = math.pi / 3.0
    elif rr >= 1.0:
        phi = 0.0
    else:
        phi = math.acos(rr) / 3.0
    return q + 2.0 * p * math.cos(phi)


@kernel(_nrt=False)
def _lam_max_jacobi(P, n, a):
    """λmax of the symmetric ``P[:n, :n]`` by cyclic Jacobi rotations on the scratch ``a`` (n², nothing
    allocated): sweeps until the off-diagonal part is below 1e-16 of the Frobenius norm (a few sweeps
    for the NNAS's positive definite P), then the largest diagonal entry."""
    frob = 0.0
    for i in range(n):
        for j in range(n):
            v = P[i, j]
            a[i * n + j] = v
            frob += v * v
    tol = 1e-32 * frob
    for _sweep in range(60):
        off = 0.0
        for i in range(n):
            for j in range(i + 1, n):
                off += a[i * n + j] * a[i * n + j]
        if not (off > tol):  # converged (or NaN: the diagonal carries it)
            break
        for i in range(n):
            for j in range(i + 1, n):
                aij = a[i * n + j]
                if aij == 0.0:
                    continue
                theta = (a[j * n + j] - a[i * n + i]) / (2.0 * aij)
                t = 1.0 / (abs(theta) + math.sqrt(theta * theta + 1.0))
                if theta < 0.0:
                    t = -t
                c = 1.0 / math.sqrt(t * t + 1.0)
                sn = t * c
                for k in range(n):  # columns i, j
                    aki = a[k * n + i]
                    akj = a[k * n + j]
                    a[k * n + i] = c * aki - sn * akj
                    a[k * n + j] = sn * aki + c * akj
                for k in range(n):  # rows i, j
                    aik = a[i * n + k]
                    ajk = a[j * n + k]
                    a[i * n + k] = c * aik - sn * ajk
                    a[j * n + k] = sn * aik + c * ajk
    best = a[0]
    for i in range(1, n):
        if a[i * n + i] > best or math.isnan(a[i * n + i]):
            best = a[i * n + i]
    return best


@kernel(_nrt=False)
def _lam_max(P, p, scratch):
    """λmax of the symmetric ``P[:p, :p]``: closed form for p = 3, Jacobi rotations on ``scratch``
    (p²) otherwise (both allocation-free, so the NNAS kernels run without reference counting)."""
    if p == 3:
        return lam_max_sym3(P[0, 0], P[0, 1], P[0, 2], P[1, 1], P[1, 2], P[2, 2])
    return _lam_max_jacobi(P, p, scratch)


@kernel(_nrt=False)
def nnas_channel_update(par, st, i, r, diag):
    r"""One sample ``r(k)`` (finite) on channel ``i``; returns False (state untouched) when the result is
    not finite, else True with the state advanced (``st.M[i]`` = M(k+1), ``st.e_hist[i, 0]`` = e(k)).

    With θ(k-1), the stored prediction ``M(k) = W σ(Z(k))`` (3.5)/(3.6) and ``σ(Z(k))`` (3.4):

    1. ``e = r - M(k)``; ``H = [σ, W σ' M(k-j), W σ' e(k-j)]`` (3.12), ``σ' = (1 - σ²)/2``;
    2. ``R(k) = R(k-1) + (e² - R(k-1))/k`` (3.11), ``R̄ = max(R, r_floor)``;
    3. ``a = P H``, ``K = a/(Hᵀa + R̄)``, ``θ += η K e``, ``P ← P - a aᵀ/(Hᵀa + R̄) + diag(Q)`` (3.10),
       on the upper triangle and mirrored;
    4. histories shifted, ``M(k+1) = W σ(Σ V_j M(k-j+1) + Σ V_{m+j} e(k-j+1))`` (3.22).

    With ``diag`` the Theorem 2.2 margin ``|W Δ Σ_{j≤m} V_j|`` at Z(k+1) (3.25) and the η bound
    ``2 + 2R̄/(‖H‖² λmax(P))`` (3.14, P before the update; +inf when H = 0) go to ``st.margin[i]``,
    ``st.eta_bound[i]``; without, both become NaN.
    """
    m = int(par.m[i])
    n = int(par.n[i])
    p = 1 + m + n
    th = st.theta[i]
    P = st.P[i]
    mh = st.m_hist[i]
    eh = st.e_hist[i]
    wk = st.work
    Mc = st.M[i]
    sc = st.sigma_z[i]
    e = r - Mc
    wds = th[0] * (0.5 * (1.0 - sc * sc))
    wk[0] = sc                                  # H (3.12) at θ(k-1): wk[0:p]
    for j in range(m):
        wk[1 + j] = wds * mh[j]
    for j in range(n):
        wk[1 + m + j] = wds * eh[j]
    k = st.k[i] + 1.0
    R = st.R[i]
    R = R + (e * e - R) / k                     # (3.11)
    r_floor = par.r_floor[i]
    Rb = R if R > r_floor else r_floor
    for a in range(p):                          # P H: wk[p:2p]
        acc = P[a, 0] * wk[0]
        for b in range(1, p):
            acc += P[a, b] * wk[b]
        wk[p + a] = acc
    hph = wk[0] * wk[p]
    for a in range(1, p):
        hph += wk[a] * wk[p + a]
    inv = 1.0 / (hph + Rb)
    g = par.eta[i] * e * inv                    # (3.10)
    for a in range(p):                          # θ(k): wk[2p:3p]
        wk[2 * p + a] = th[a] + g * wk[p + a]
    q = par.Q[i]
    o = 3 * p                                   # P(k), upper triangle: wk[3p + a p + b], b >= a
    for a in range(p):
        for b in range(a, p):
            v = P[a, b] - wk[p + a] * (wk[p + b] * inv)
            if a == b:
                v = v + q[a]
            wk[o + a * p + b] = v
    z = wk[2 * p + 1] * Mc                      # (3.6) for k+1: histories shifted by one
    for j in range(1, m):
        z += wk[2 * p + 1 + j] * mh[j - 1]
    z += wk[2 * p + 1 + m] * e
    for j in range(1, n):
        z += wk[2 * p + 1 + m + j] * eh[j - 1]
    s = math.tanh(0.5 * z)                      # (3.4)
    Mn = wk[2 * p] * s                          # (3.22)
    chk = Mn
    for a in range(p):
        chk += wk[2 * p + a]
    for a in range(p):
        for b in range(a, p):
            chk += wk[o + a * p + b]
    chk += R
    if not math.isfinite(chk):
        return False
    if diag:
        vs = wk[2 * p + 1]
        for j in range(1, m):
            vs += wk[2 * p + 1 + j]
        st.margin[i] = abs(wk[2 * p] * 0.5 * (1.0 - s * s) * vs)   # Theorem 2.2, (3.25)
        hh = wk[0] * wk[0]
        for a in range(1, p):
            hh += wk[a] * wk[a]
        bound = math.inf
        if hh != 0.0:
            lam = _lam_max(P, p, wk[3 * p + p * p:3 * p + 2 * p * p])
            if lam > 0.0:
                bound = 2.0 + 2.0 * Rb / (hh * lam)                  # (3.14)
        st.eta_bound[i] = bound
    else:
        st.margin[i] = math.nan
        st.eta_bound[i] = math.nan
    for a in range(p):
        th[a] = wk[2 * p + a]
        for b in range(a, p):
            v = wk[o + a * p + b]
            P[a, b] = v
            P[b, a] = v
    st.R[i] = R
    st.k[i] = k
    for j in range(m - 1, 0, -1):
        mh[j] = mh[j - 1]
    mh[0] = Mc
    for j in range(n - 1, 0, -1):
        eh[j] = eh[j - 1]
    eh[0] = e
    st.M[i] = Mn
    st.sigma_z[i] = s
    return True


@kernel(_nrt=False)
def nnas_bank_update(par, st, r, est_out):
    """One sample per channel, estimates only (no margin/η bound: both become NaN): ``est_out[i]`` =
    M(k+1) (:func:`nnas_channel_update`), or on a non-finite residual or result the held ``M(k)`` with
    ``st.rejected[i] += 1`` (state otherwise untouched).

    Returns 0, or ``i + 1`` when channel ``i`` is configured to raise and got a non-finite sample
    (channels before ``i`` are updated, ``i`` and after are not).
    """
    for i in range(r.shape[0]):
        ri = r[i]
        ok = False
        if math.isfinite(ri):
            ok = nnas_channel_update(par, st, i, ri, False)
        if not ok:
            if par.nonfinite_raise[i] != 0.0:
                return i + 1
            st.rejected[i] += 1.0
            st.margin[i] = math.nan
            st.eta_bound[i] = math.nan
        est_out[i] = st.M[i]
    return 0


@kernel(_nrt=False)
def nnas_bank_step(par, st, r, est_out, inn_out, valid_out):
    """:func:`nnas_bank_update` with the diagnostics: ``inn_out`` = e(k) (NaN on a held channel),
    ``valid_out`` 1.0/0.0, and ``st.margin``/``st.eta_bound`` of this sample (a held channel keeps its
    last ones). Same return code."""
    for i in range(r.shape[0]):
        ri = r[i]
        ok = False
        if math.isfinite(ri):
            ok = nnas_channel_update(par, st, i, ri, True)
        if ok:
            inn_out[i] = st.e_hist[i, 0]
            valid_out[i] = 1.0
        else:
            if par.nonfinite_raise[i] != 0.0:
                return i + 1
            st.rejected[i] += 1.0
            inn_out[i] = math.nan
            valid_out[i] = 0.0
        est_out[i] = st.M[i]
    return 0


@kernel
def nnas_copy_channel(dst, src, i):
    """Channel ``i`` of ``src`` into ``dst`` (θ, P, R, k, histories, prediction; not the rejected
    counter nor the diagnostics): a restart from a kept initial state."""
    for a in range(dst.theta.shape[1]):
        dst.theta[i, a] = src.theta[i, a]
        for b in range(dst.theta.shape[1]):
            dst.P[i, a, b] = src.P[i, a, b]
    dst.R[i] = src.R[i]
    dst.k[i] = src.k[i]
    for j in range(dst.m_hist.shape[1]):
        dst.m_hist[i, j] = src.m_hist[i, j]
    for j in range(dst.e_hist.shape[1]):
        dst.e_hist[i, j] = src.e_hist[i, j]
    dst.M[i] = src.M[i]
    dst.sigma_z[i] = src.sigma_z[i]


@kernel
def nnas_bank_update_flat(pbuf, sbuf, nc, m_max, n_max, r, est_out):
    """:func:`nnas_bank_update` on flat buffers (one array each across the Python boundary)."""
    return nnas_bank_update(nnas_params_view(pbuf, nc, m_max, n_max), nnas_state_view(sbuf, nc, m_max, n_max),
                            r, est_out)


@kernel
def nnas_bank_step_flat(pbuf, sbuf, nc, m_max, n_max, r, est_out, inn_out, valid_out):
    """:func:`nnas_bank_step` on flat buffers."""
    return nnas_bank_step(nnas_params_view(pbuf, nc, m_max, n_max), nnas_state_view(sbuf, nc, m_max, n_max),
                          r, est_out, inn_out, valid_out)


# ====================================================================== the Python shell
def _init_channel(cfg: NNASConfig, st: NNASState, i: int) -> None:
    """Channel ``i`` of ``st`` at ``cfg``'s initial state (zero histories: Z(1) = 0, M(1) = W σ(0) = 0)."""
    p = cfg.size
    st.theta[i] = 0.0
    st.theta[i, :p] = cfg.theta_init()
    st.P[i] = 0.0
    st.P[i, :p, :p] = cfg.P_init()
    st.R[i] = float(cfg.R0)
    st.k[i] = 0.0
    st.m_hist[i] = 0.0
    st.e_hist[i] = 0.0
    st.M[i] = 0.0
    st.sigma_z[i] = 0.0
    st.rejected[i] = 0.0
    st.margin[i] = math.nan
    st.eta_bound[i] = math.nan


class NNASBank:
    """A bank of independent NNAS channels (one per actuator or sensor channel).

    Parameters
    ----------
    configs : sequence of NNASConfig
        One per channel, in the order of the residual vector.
    force_general : bool
        Accepted for compatibility; there is one implementation for every (m, n).
    engine : {"compiled", "python"}
        Run the kernels compiled (default) or as their uncompiled twins (nothing is compiled).

    Notes
    -----
    ``step(residual)`` consumes one sample ``r(k)`` (measured minus model-predicted, channel units,
    see the module docstring for the sign convention) and returns an :class:`NNASStep`. The state
    lives in two flat buffers, :attr:`params_buffer` and :attr:`state_buffer`, read through the named
    views :attr:`params` (:class:`NNASParams`) and :attr:`state` (:class:`NNASState`);
    :attr:`dims` = ``(nc, m_max, n_max)`` rebuilds those views on a copy of the buffers.
    """

    def __init__(self, configs: Sequence[NNASConfig], *, force_general: bool = False,
                 engine: str = "compiled") -> None:
        configs = tuple(configs)
        if not configs:
            raise ValueError("NNASBank needs at least one NNASConfig")
        for c in configs:
            if not isinstance(c, NNASConfig):
                raise TypeError(f"NNASBank expects NNASConfig items, got {type(c).__name__}")
        if engine not in ("compiled", "python"):
            raise ValueError(f"NNASBank: engine must be 'compiled' or 'python', got {engine!r}")
        self.configs = configs
        self.n_channels = nc = len(configs)
        self.engine = engine
        m_max = max(int(c.m) for c in configs)
        n_max = max(int(c.n) for c in configs)
        self.dims = (nc, m_max, n_max)
        self._eta = np.array([float(c.eta) for c in configs])
        self.params_buffer = np.zeros(nnas_params_size(*self.dims))
        self.state_buffer = np.zeros(nnas_state_size(*self.dims))
        self.params = jit.python(nnas_params_view)(self.params_buffer, *self.dims)
        self.state = jit.python(nnas_state_view)(self.state_buffer, *self.dims)
        par = self.params
        for i, c in enumerate(configs):
            par.m[i], par.n[i] = float(c.m), float(c.n)
            par.eta[i], par.r_floor[i] = float(c.eta), float(c.r_floor)
            par.nonfinite_raise[i] = 1.0 if c.nonfinite == "raise" else 0.0
            par.Q[i, :c.size] = c.Q_init()
        if engine == "compiled":
            self._update, self._step = nnas_bank_update_flat, nnas_bank_step_flat
        else:
            self._update = jit.python(nnas_bank_update)
            self._step = jit.python(nnas_bank_step)
        self._est = np.zeros(nc)
        self._inn = np.zeros(nc)
        self._val = np.zeros(nc)
        self.reset()

    def _run(self, diag: bool, r: np.ndarray) -> int:
        if self.engine == "compiled":
            if diag:
                return self._step(self.params_buffer, self.state_buffer, *self.dims, r, self._est, self._inn,
                                  self._val)
            return self._update(self.params_buffer, self.state_buffer, *self.dims, r, self._est)
        if diag:
            return self._step(self.params, self.state, r, self._est, self._inn, self._val)
        return self._update(self.params, self.state, r, self._est)

    # ------------------------------------------------------------------ state
    def reset(self) -> None:
        """Return every channel to its configured initial state."""
        for i, c in enumerate(self.configs):
            _init_channel(c, self.state, i)

    def reset_channel(self, i: int) -> None:
        """Return one channel to its initial state (e.g. after a redundant actuator was switched in)."""
        if not (isinstance(i, (int, np.integer)) and 0 <= i < self.n_channels):
            raise ValueError(f"reset_channel: channel index must be in 0..{self.n_channels - 1}, got {i!r}")
        _init_channel(self.configs[i], self.state, int(i))

    def snapshot(self) -> NNASSnapshot:
        """Immutable copy of the full state (θ, P, R, k, histories, prediction, diagnostics).

        ``channels[i]`` = ``(theta, P, R, k, m_hist, e_hist, M, sigma_z)`` of channel ``i`` (its own
        sizes; arrays are copies), ``last[i]`` = ``(margin, eta_bound)``, ``rejected[i]`` an int.
        """
        st = self.state
        chans = []
        for i, c in enumerate(self.configs):
            p, m, n = c.size, int(c.m), int(c.n)
            chans.append((st.theta[i, :p].copy(), st.P[i, :p, :p].copy(), float(st.R[i]), int(st.k[i]),
                          st.m_hist[i, :m].copy(), st.e_hist[i, :n].copy(), float(st.M[i]),
                          float(st.sigma_z[i])))
        last = tuple((float(a), float(b)) for a, b in zip(st.margin, st.eta_bound))
        return NNASSnapshot(tuple(chans), last, tuple(int(v) for v in st.rejected))

    def restore(self, snap: NNASSnapshot) -> None:
        """Restore a state taken by :meth:`snapshot` from a bank of the same configuration."""
        if not isinstance(snap, NNASSnapshot) or len(snap.channels) != self.n_channels \
                or len(snap.last) != self.n_channels or len(snap.rejected) != self.n_channels:
            raise ValueError("restore: snapshot does not come from a bank of this configuration")
        for ch, c in zip(snap.channels, self.configs):
            if len(ch) != 8 or np.shape(ch[0]) != (c.size,) or np.shape(ch[4]) != (c.m,) \
                    or np.shape(ch[5]) != (c.n,):
                raise ValueError("restore: snapshot channel layout does not match this bank")
        st = self.state
        for i, (ch, c) in enumerate(zip(snap.channels, self.configs)):
            p, m, n = c.size, int(c.m), int(c.n)
            th, P, R, k, mh, eh, M, s = ch
            st.theta[i, :p] = th
            st.P[i, :p, :p] = P
            st.R[i], st.k[i] = R, float(k)
            st.m_hist[i, :m] = mh
            st.e_hist[i, :n] = eh
            st.M[i], st.sigma_z[i] = M, s
            st.margin[i], st.eta_bound[i] = snap.last[i]
            st.rejected[i] = float(snap.rejected[i])

    @property
    def estimate(self) -> np.ndarray:
        """Current fault estimate ``M`` per channel (the last step's output)."""
        return self.state.M.copy()

    @property
    def theta(self) -> list[np.ndarray]:
        """Current parameters θ per channel (copies)."""
        return [self.state.theta[i, :c.size].copy() for i, c in enumerate(self.configs)]

    @property
    def P(self) -> list[np.ndarray]:
        """Current covariance per channel (copies)."""
        return [self.state.P[i, :c.size, :c.size].copy() for i, c in enumerate(self.configs)]

    @property
    def R(self) -> np.ndarray:
        """Current noise-variance estimate (3.11) per channel."""
        return self.state.R.copy()

    @property
    def rejected(self) -> tuple[int, ...]:
        """Number of non-finite samples rejected (held) per channel."""
        return tuple(int(v) for v in self.state.rejected)

    # ------------------------------------------------------------------ step
    def _residual(self, residual, who: str) -> np.ndarray:
        r = np.array(residual, dtype=float).reshape(-1)
        if r.shape[0] != self.n_channels:
            raise ValueError(f"NNASBank.{who}: expected {self.n_channels} residuals, got {r.shape[0]}")
        return r

    def step(self, residual) -> NNASStep:
        """Consume one residual sample per channel and return the estimates and diagnostics.

        Parameters
        ----------
        residual : array_like, shape (n_channels,)
            ``r(k)``, measured minus model-predicted, channel units.
        """
        r = self._residual(residual, "step")
        err = self._run(True, r)
        if err:
            raise ValueError(f"NNASBank.step: non-finite residual or state on channel {err - 1} "
                             f"(residual {float(r[err - 1])!r})")
        st = self.state
        mar, bnd = st.margin.copy(), st.eta_bound.copy()
        return NNASStep(self._est.copy(), self._inn.copy(), mar, bnd,
                        (self._eta > 0.0) & (self._eta < bnd), mar < 1.0, self._val != 0.0)

    def step_estimates(self, residual) -> list[float]:
        """Fast path of :meth:`step` for a caller that needs only the estimates ``M(k+1)``.

        Same state update as :meth:`step` (bit-identical θ, P, R, histories and estimates, tested),
        same handling of non-finite samples (hold or raise, ``rejected`` counts), but no NNASStep
        arrays and no diagnostics: the Theorem 2.2 margin and the η bound (3.14) of this sample are
        not computed (the last ones stored become NaN, "not computed").

        Parameters
        ----------
        residual : sequence of float, length n_channels
            ``r(k)`` per channel (a list or an ndarray).

        Returns
        -------
        list of float
            ``M(k+1)`` per channel (a new list).
        """
        r = self._residual(residual, "step_estimates")
        err = self._run(False, r)
        if err:
            raise ValueError(f"NNASBank.step_estimates: non-finite residual or state on channel {err - 1} "
                             f"(residual {float(r[err - 1])!r})")
        return self._est.tolist()

    def run(self, residuals) -> dict[str, np.ndarray]:
        """Step through a (N, n_channels) residual array; returns stacked NNASStep fields."""
        arr = np.asarray(residuals, dtype=float)
        if arr.ndim == 1 and self.n_channels == 1:
            arr = arr[:, None]
        if arr.ndim != 2 or arr.shape[1] != self.n_channels:
            raise ValueError(f"NNASBank.run: residuals must have shape (N, {self.n_channels})")
        steps = [self.step(row) for row in arr]
        return {f: np.array([getattr(s, f) for s in steps]) for f in NNASStep.__dataclass_fields__}
