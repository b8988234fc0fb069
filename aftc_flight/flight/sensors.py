r"""Sensor model: truth → :class:`~aftc_flight.controllers.interface.Measured`.

Gyros measure the inertial body rates (``Truth.omega_radps`` from JSBSim's ``velocities/p-rad_sec``
etc.), not the air-relative rates JSBSim's aerodynamics use. Per step, each measured signal is
``truth + bias + N(0, σ²)`` (σ and bias from the scenario's
``sensors`` section, keys carry the unit: ``p_dps``, ``alpha_deg``, ``vt_mps``), drawn from a
``numpy.random.Generator`` passed in (deterministic for a seed).

Sensor faults (scenario faults on ``p q r alpha beta phi theta psi vt``, modes of
:mod:`aftc_flight.core.modes`: bias, drift, noise, stuck, spike, scale, fdi) are applied to the
measured value after noise and bias, through :class:`aftc_flight.core.modes.SensorFault` (the core's
``apply_sensor_mode``); several faults on one channel act in list order. Only the measurement the
controller sees is corrupted, never the truth; :meth:`SensorModel.fault_error` gives what the faults
added (the runner records it as ``sensor_fault_<ch>_<unit>``). A gyro fault also corrupts the
filtered-gyro angular acceleration derived from it (with ``ideal`` accelerations it does not). Run-time
injections (:meth:`SensorModel.add_fault` with ``runtime=True``) go through the same path and are
removed by :meth:`SensorModel.clear_runtime`. μ is measured as its own signal: a fault on φ does not
reach it. (The seed's chapter-4 FDI monitors actuators only: a sensor fault is something the active
FTC is *not* designed to detect or isolate; its actuator FDI may read it as an actuator fault.)

A scenario ``stuck`` sensor fault means what it means on an actuator
(:func:`~aftc_flight.flight.faults.sensor_faults` builds it): over the shape's window (``start_s`` to
its end) the reading is held at the shape's value at onset when that is non-zero (``alpha`` stuck with
``amplitude_deg: 5`` reads 5°; built as a −100 % gain error followed by +5°, the same arithmetic in
the compiled sensor kernel), or at the reading it had at onset when the value there is 0
(``amplitude: 0``; the core ``SensorFault("stuck")`` latch on a unit step over the window). The core
``SensorFault("stuck", shape)`` itself (run-time injections, direct use) holds the reading at onset
wherever its shape is non-zero, whatever the value.

Measurement-link faults (``delay``, ``dropout`` on the same channels; :mod:`aftc_flight.flight.links`)
act last: the link carries the sensor's output (truth + bias + noise + sensor faults) to the
controller, which receives the delayed or held sample. They are part of :meth:`SensorModel.fault_error`
(the received value minus the clean one) and, on a gyro, reach the filtered-gyro angular acceleration
(computed from the received rates); the ``ideal`` accelerometer has its own path and is not affected.

Angular accelerations, two options (scenario ``sensors.angular_accel``):

* ``ideal`` – JSBSim's ``accelerations/pdot-rad_sec2`` etc., exact and noise-free (what the seed uses);
* ``filtered_gyro`` – what a real aircraft has: the *noisy* gyro rates through a second-order low-pass
  :math:`\omega_n^2/(s^2+2\zeta\omega_n s+\omega_n^2)` (Tustin), then a backward difference,

  .. math:: \dot\omega_k = (\omega^f_k - \omega^f_{k-1})/\Delta t.

  The filter (ω_n, ζ) is published as :attr:`SensorModel.accel_filter` so that the FDI and INDI can
  filter their own predictions identically (synchronized filtering); in JSBSim's loop the backward difference
  is the acceleration of the previous frame, a one-frame delay the consumers reproduce
  (:class:`~aftc_flight.controllers.filters.SyncFilter`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..controllers.defaults import DEFAULT_GAINS
from ..controllers.filters import IIR, lowpass2_coeffs
from ..controllers.interface import Measured
from .links import LinkBank

DEG = math.pi / 180.0

#: measured signal -> (unit key suffix, factor to SI)
_OMEGA = {"p": 0, "q": 1, "r": 2}
#: measured channels a sensor fault can act on (the plant's sensor channels)
FAULT_CHANNELS = ("p", "q", "r", "alpha", "beta", "phi", "theta", "psi", "vt")
_XOUT = {"beta": 0, "alpha": 1, "mu": 2}
NOISE_KEYS = {
    "p": ("p_dps", DEG), "q": ("q_dps", DEG), "r": ("r_dps", DEG),
    "alpha": ("alpha_deg", DEG), "beta": ("beta_deg", DEG), "mu": ("mu_deg", DEG),
    "phi": ("phi_deg", DEG), "theta": ("theta_deg", DEG), "psi": ("psi_deg", DEG),
    "vt": ("vt_mps", 1.0), "alt": ("alt_m", 1.0),
}


@dataclass(frozen=True)
class Truth:
    """True state from the plant at one step (SI, rad)."""

    t_s: float
    omega_radps: np.ndarray
    omega_dot_radps2: np.ndarray
    x_out_rad: np.ndarray  # [beta, alpha, mu]
    phi_rad: float
    theta_rad: float
    psi_rad: float
    gamma_rad: float
    vt_mps: float
    alt_m: float
    qbar_pa: float
    surf_pos_rad: np.ndarray
    throttle: float
    lat_deg: float = 0.0
    lon_deg: float = 0.0
    n_m: float = 0.0
    e_m: float = 0.0
    d_m: float = 0.0


def _sigma_from(section: dict[str, float], name: str) -> float:
    if name in section:  # the validated scenario model holds bare channel names in SI
        return float(section[name])
    key, fac = NOISE_KEYS[name]
    if key in section:
        return float(section[key]) * fac
    rad_key = key.rsplit("_", 1)[0] + ("_radps" if key.endswith("_dps") else "_rad")
    return float(section.get(rad_key, 0.0))


_ZERO3 = np.zeros(3)



class SensorModel:
    """Noise, bias and the angular-acceleration sensor.

    Parameters
    ----------
    dt_s : float
    noise, bias : mapping
        1-σ noise and bias per measured signal, keys with unit (``p_dps``, ``alpha_deg``; the SI forms
        ``p_radps``, ``alpha_rad`` and the bare SI channel names ``p``, ``alpha`` of the validated
        scenario model are accepted too). Unknown keys raise ``ValueError``.
    angular_accel : {"ideal", "filtered_gyro"}
    rng : numpy.random.Generator
    accel_filter : (omega_n_radps, zeta)
    faults : list of (channel, SensorFault), optional
    links : LinkBank, optional
        Measurement-link faults, columns :data:`FAULT_CHANNELS` (:func:`~aftc_flight.flight.faults.sensor_links`).
    """

    def __init__(self, dt_s: float, noise: dict[str, float], bias: dict[str, float], angular_accel: str,
                 rng: np.random.Generator,
                 accel_filter: tuple[float, float] = (DEFAULT_GAINS.indi_filter_wn_radps,
                                                      DEFAULT_GAINS.indi_filter_zeta),
                 faults: list | None = None, links: LinkBank | None = None) -> None:
        known = {k for v in NOISE_KEYS.values() for k in (v[0],)}
        known |= {k.rsplit("_", 1)[0] + ("_radps" if k.endswith("_dps") else "_rad") for k in known
                  if not k.endswith("_mps") and not k.endswith("_m")}
        known |= set(NOISE_KEYS)
        for sect_name, sect in (("noise", noise), ("bias", bias)):
            bad = sorted(set(sect) - known)
            if bad:
                raise ValueError(f"sensors.{sect_name}: unknown signal(s) {', '.join(bad)}; "
                                 f"known: {', '.join(sorted(known))}")
        if angular_accel not in ("ideal", "filtered_gyro"):
            raise ValueError(f"sensors.angular_accel must be 'ideal' or 'filtered_gyro', got {angular_accel!r}")
        self.dt_s = dt_s
        self.rng = rng
        self.angular_accel = angular_accel
        names = list(NOISE_KEYS)
        self._sig = {n: _sigma_from(noise, n) for n in names}
        self._bias = {n: _sigma_from(bias, n) for n in names}
        self._omega_sig = np.array([self._sig[n] for n in ("p", "q", "r")])
        self._omega_bias = np.array([self._bias[n] for n in ("p", "q", "r")])
        self._xout_sig = np.array([self._sig[n] for n in ("beta", "alpha", "mu")])
        self._xout_bias = np.array([self._bias[n] for n in ("beta", "alpha", "mu")])
        self.noisy = any(v > 0 for v in self._sig.values())
        self.faults: list = []  # (channel, core SensorFault), applied in order
        self._runtime: list[bool] = []
        self._fault_err = dict.fromkeys(FAULT_CHANNELS, 0.0)
        for ch, sf in faults or ():
            self.add_fault(ch, sf)
        if links is not None and tuple(links.columns) != FAULT_CHANNELS:
            raise ValueError(f"SensorModel: link bank columns must be {FAULT_CHANNELS}")
        self.links: LinkBank | None = links if links else None
        self._last: Measured | None = None  # the last measurement (primes a link bank created mid-run)
        self.accel_filter = accel_filter if angular_accel == "filtered_gyro" else None
        self._lp: IIR | None = None
        self._prev: np.ndarray | None = None
        if self.accel_filter is not None:
            b, a = lowpass2_coeffs(accel_filter[0], accel_filter[1], dt_s)
            self._lp = IIR(b, a, 3)

    def add_fault(self, channel: str, fault, *, runtime: bool = False) -> None:
        """Add a :class:`aftc_flight.core.modes.SensorFault` on a measured channel (applied after the
        channel's earlier faults). ``runtime``: a run-time injection, removed by :meth:`clear_runtime`."""
        if channel not in FAULT_CHANNELS:
            raise ValueError(f"sensor fault on {channel!r}: not a measured channel of the yf22 "
                             "(p, q, r, alpha, beta, phi, theta, psi, vt)")
        self.faults.append((channel, fault))
        self._runtime.append(bool(runtime))

    def add_link(self, channel: str, mode: str, values: np.ndarray, rng: np.random.Generator, *, k: int,
                 n_steps: int, label: str, runtime: bool = True) -> None:
        """Add a measurement-link fault on ``channel`` (``values``: the shape at the n_steps + 1 step
        times, s or probability) at step ``k``; the first bank is created here (its history before
        ``k + 1`` is the last sample sent, as the receiver held it)."""
        if channel not in FAULT_CHANNELS:
            raise ValueError(f"link fault on {channel!r}: not a measured channel of the yf22 "
                             "(p, q, r, alpha, beta, phi, theta, psi, vt)")
        if self.links is None:
            self.links = LinkBank(FAULT_CHANNELS, n_steps, self.dt_s)
        m = self._last  # a channel new to the links: the controller held the last sample it received
        prime = None
        if m is not None:
            w, x = m.omega_radps, m.x_out_rad
            prime = (k + 1, (w[0], w[1], w[2], x[1], x[0], m.phi_rad, m.theta_rad, m.psi_rad, m.vt_mps))
        self.links.add(channel, mode, [FAULT_CHANNELS.index(channel)], values, rng, label=label,
                       runtime=runtime, prime=prime)

    def clear_runtime(self, channel: str | None = None, k: int | None = None) -> list[str]:
        """Remove the run-time faults on ``channel`` (all channels when None) and end its run-time
        link faults after step ``k`` (the last measured step; needed for links); returns the channels
        cleared. Scenario faults stay (they end with their shape)."""
        keep, flags, gone = [], [], []
        for (ch, f), rt in zip(self.faults, self._runtime):
            if rt and (channel is None or ch == channel):
                gone.append(ch)
            else:
                keep.append((ch, f))
                flags.append(rt)
        self.faults, self._runtime = keep, flags
        if self.links is not None and k is not None:
            gone += self.links.clear_runtime(k + 1, channel)
        return gone

    def fault_error(self) -> dict[str, float]:
        """Per fault channel, what the sensor faults added to the last measurement (SI; 0 without one):
        measured − (truth + bias + noise). The truth signal of a sensor fault."""
        return dict(self._fault_err)

    def _n(self, name: str) -> float:
        s = self._sig[name]
        return self._bias[name] + (float(self.rng.normal(0.0, s)) if s > 0 else 0.0)

    def reset(self, truth: Truth) -> None:
        """Start the angular-acceleration filter at rest on the (biased) initial rates."""
        if self._lp is not None:
            w0 = truth.omega_radps + self._omega_bias
            self._lp.reset(w0)
            self._prev = np.asarray(w0, dtype=float).copy()

    def measure(self, truth: Truth, t_s: float | None = None) -> Measured:
        """One measurement; advances the noise generator and the filter. Sensor faults are evaluated at
        ``t_s`` (the runner's step time ``k·dt``, the clock of the actuator faults; default
        ``truth.t_s``, JSBSim's accumulated sim time, which can fall a rounding error short of it)."""
        omega = truth.omega_radps + self._omega_bias
        xout = truth.x_out_rad + self._xout_bias
        if self.noisy:
            omega = omega + self._omega_sig * self.rng.standard_normal(3)
            xout = xout + self._xout_sig * self.rng.standard_normal(3)
        err = self._fault_err
        links = self.links
        if self.faults:
            omega = omega.copy()
            xout = xout.copy()
            t = truth.t_s if t_s is None else t_s
            clean = {"p": omega[0], "q": omega[1], "r": omega[2], "beta": xout[0], "alpha": xout[1]}
            for ch, f in self.faults:
                if ch in _OMEGA:
                    omega[_OMEGA[ch]] = f.apply(omega[_OMEGA[ch]], t)
                elif ch in _XOUT:
                    xout[_XOUT[ch]] = f.apply(xout[_XOUT[ch]], t)
            if links is None:
                for ch, v in clean.items():
                    err[ch] = float((omega[_OMEGA[ch]] if ch in _OMEGA else xout[_XOUT[ch]]) - v)
        age = _ZERO3
        if links is not None:  # the measurement link to the controller (after the sensor faults)
            t = truth.t_s if t_s is None else t_s
            k = int(round(t / self.dt_s))
            if any(c < 3 for c in links.linked):  # gyro sample ages (Measured.omega_age_s)
                age = np.array([links.age_steps(k, c) * self.dt_s for c in range(3)])
            ol, xl = omega.tolist(), xout.tolist()  # plain floats: the same doubles, cheaper arithmetic
            c5 = ([float(clean[ch]) for ch in ("p", "q", "r", "beta", "alpha")] if self.faults
                  else [ol[0], ol[1], ol[2], xl[0], xl[1]])
            tx = links.transmit_value
            for c in links.linked:  # FAULT_CHANNELS order: p q r alpha beta | phi theta psi vt
                if c < 3:
                    ol[c] = tx(k, c, ol[c])
                elif c == 3:
                    xl[1] = tx(k, 3, xl[1])
                elif c == 4:
                    xl[0] = tx(k, 4, xl[0])
            omega, xout = np.array(ol), np.array(xl)
            err["p"], err["q"], err["r"] = ol[0] - c5[0], ol[1] - c5[1], ol[2] - c5[2]
            err["beta"], err["alpha"] = xl[0] - c5[3], xl[1] - c5[4]
        if self._lp is None:
            wdot = np.asarray(truth.omega_dot_radps2, dtype=float)
        else:
            wf = self._lp.step(omega)
            if self._prev is None:
                self._prev = wf.copy()
            wdot = (wf - self._prev) / self.dt_s
            self._prev = wf.copy()
        phi = truth.phi_rad + self._n("phi")
        theta = truth.theta_rad + self._n("theta")
        psi = truth.psi_rad + self._n("psi")
        vt = truth.vt_mps + self._n("vt")
        if self.faults or links is not None:
            rest = {"phi": phi, "theta": theta, "psi": psi, "vt": vt}
            clean = dict(rest)
            for ch, f in self.faults:
                if ch in rest:
                    rest[ch] = f.apply(rest[ch], t)
            if links is not None:
                for c in links.linked:
                    if c >= 5:
                        ch = FAULT_CHANNELS[c]
                        rest[ch] = links.transmit_value(k, c, float(rest[ch]))
            for ch, v in clean.items():
                err[ch] = rest[ch] - v
            phi, theta, psi, vt = rest["phi"], rest["theta"], rest["psi"], rest["vt"]
        elif any(err.values()):  # the last fault was cleared
            for ch in err:
                err[ch] = 0.0
        self._last = m = Measured(
            t_s=truth.t_s, omega_radps=omega, omega_dot_radps2=wdot, x_out_rad=xout,
            phi_rad=phi, theta_rad=theta, psi_rad=psi, gamma_rad=truth.gamma_rad,
            vt_mps=vt, alt_m=truth.alt_m + self._n("alt"),
            qbar_pa=truth.qbar_pa, surf_pos_rad=np.asarray(truth.surf_pos_rad, dtype=float),
            throttle=truth.throttle, omega_age_s=age.copy())
        return m
