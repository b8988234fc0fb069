"""Where a YF-22 flight leaves the validity of its aircraft data, and the loss-of-control checks' wording.

**Envelope** (the ``validity`` section of ``aircraft/wvu_yf22/yf22_data.json``, read by
:func:`aftc_flight.airframe.data.load_airframe_data`: α, β, true airspeed, altitude; each a ``(min,
max)`` with its source). A flight has *left the envelope* at the first step ``t`` at which one signal
has been beyond its limits for :data:`PERSISTENCE_S` in total within the window ``(t - WINDOW_S, t]``.
The persistence lets a short excursion in a gust through (it is not the data that end there, but a
sample of the gust); the window, rather than an unbroken 0.5 s, catches an oscillation that crosses the
limit on every swing (a limit cycle of ±30° β leaves the limit for a third of a second per swing).

The flight is **flown on** and its figures cover the whole run. ``metrics["envelope"]`` holds the
details for every run (:func:`envelope_summary`, computed by
:func:`aftc_flight.flight.metrics.flight_metrics` in both loops), and from it a run that ended ``ok``
is reported as :data:`~aftc_flight.runtime.STATUS_LEFT_ENVELOPE` with the signal, its value, the limit
and the time (:class:`~aftc_flight.runtime.RunResult`); a run that ended otherwise (diverged,
crashed, error, interrupted) keeps its status.

The checks read the step record, so that the reference runner and the compiled loop judge the same
numbers (:func:`envelope_signals`): ``true_alpha_deg``, ``true_beta_deg``; the airspeed is the
measured ``vt_mps`` less what the sensor faults added (``sensor_fault_vt_mps``: the record holds no
true airspeed, so a scenario's constant ``sensors.bias`` and ``sensors.noise`` on vt remain, zero in the
shipped scenarios); the altitude is the true change of height (``d_m``, below the start point) from
the start altitude as the altimeter gives it on average over the run (the mean of ``alt_m + d_m``:
the true start altitude without an altimeter bias).

**Loss of control** (:func:`loss_of_control`): |α| or |β| beyond :data:`LOSS_ALPHA_DEG` /
:data:`LOSS_BETA_DEG`, or a body rate beyond :data:`LOSS_RATE_DPS`, ends the run as ``diverged``
(the same numbers as the compiled loop's ``fast.loop_kernel.status_check``); the message names the
signal(s) that tripped.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from typing import Any, Mapping

import numpy as np

__all__ = ["PERSISTENCE_S", "WINDOW_S", "LOSS_ALPHA_DEG", "LOSS_BETA_DEG", "LOSS_RATE_DPS", "ENVELOPE_SIGNALS",
           "RECORD_NAMES", "EnvelopeExit", "envelope_limits", "envelope_signals", "envelope_exit", "envelope_summary",
           "loss_of_control", "loss_of_control_message"]

#: time beyond a limit (s, in total within :data:`WINDOW_S`) that counts as having left the envelope
PERSISTENCE_S = 0.5
#: the sliding window the persistence is counted in, s
WINDOW_S = 2.0
#: the loss-of-control limits of both loops (runner.py and fast/loop_kernel.py ``status_check``)
LOSS_ALPHA_DEG = 45.0
LOSS_BETA_DEG = 45.0
LOSS_RATE_DPS = 500.0

#: (envelope signal, the validity entry that bounds it, unit, name in messages)
ENVELOPE_SIGNALS = (("alpha_deg", "alpha_deg", "deg", "alpha"), ("beta_deg", "beta_deg", "deg", "beta"),
                    ("airspeed_mps", "airspeed_mps", "m/s", "airspeed"), ("altitude_m", "altitude_m", "m", "altitude"))


@dataclass(frozen=True)
class EnvelopeExit:
    """Where a flight left the envelope: ``signal`` (an :data:`ENVELOPE_SIGNALS` name) beyond ``limit``
    (the bound it crossed) with ``value`` its most extreme value in the window, persistence met at
    ``t_s``, beyond the limit for the first time in that window at ``first_beyond_s``."""

    signal: str
    value: float
    limit: float
    t_s: float
    first_beyond_s: float

    def text(self) -> str:
        unit, name = next((u, n) for s, _, u, n in ENVELOPE_SIGNALS if s == self.signal)
        side = "above" if self.value > self.limit else "below"
        return (f"{name} {self.value:.1f} {unit}, {side} the aircraft data's {self.limit:g} {unit} for "
                f"{PERSISTENCE_S:g} s of {WINDOW_S:g} s (beyond since {self.first_beyond_s:.2f} s), at "
                f"t = {self.t_s:.2f} s")


@functools.lru_cache(maxsize=1)
def _shipped_limits() -> tuple:
    from ..airframe.data import load_airframe_data

    data = load_airframe_data()
    return tuple((s, tuple(data.validity[key])) for s, key, _, _ in ENVELOPE_SIGNALS)


def envelope_limits(data=None) -> dict[str, tuple[float, float]]:
    """``{signal: (min, max)}`` of the aircraft data's validity (default: the shipped data file)."""
    if data is None:
        return dict(_shipped_limits())
    return {s: tuple(data.validity[key]) for s, key, _, _ in ENVELOPE_SIGNALS}


#: step-record names :func:`envelope_signals` needs
RECORD_NAMES = ("true_alpha_deg", "true_beta_deg", "vt_mps", "alt_m", "d_m")


def envelope_signals(signals: Mapping[str, np.ndarray]) -> dict[str, np.ndarray]:
    """The four envelope signals of a YF-22 step record (module docstring: from which record names)."""
    vt = np.asarray(signals["vt_mps"], dtype=float)
    fault = signals.get("sensor_fault_vt_mps")
    if fault is not None:
        vt = vt - np.asarray(fault, dtype=float)
    d = np.asarray(signals["d_m"], dtype=float)
    h = np.asarray(signals["alt_m"], dtype=float) + d
    h0 = float(np.nanmean(h)) if np.isfinite(h).any() else math.nan
    return {"alpha_deg": np.asarray(signals["true_alpha_deg"], dtype=float),
            "beta_deg": np.asarray(signals["true_beta_deg"], dtype=float),
            "airspeed_mps": vt, "altitude_m": h0 - d}


def _first_exit(t: np.ndarray, x: np.ndarray, lo: float, hi: float, need: int, window: int) -> int | None:
    """First index at which ``x`` has been outside ``[lo, hi]`` for ``need`` samples of the last
    ``window`` (NaN samples count as outside: a diverged state is not inside anything)."""
    beyond = ~((x >= lo) & (x <= hi))
    if not beyond.any():
        return None
    c = np.concatenate([[0], np.cumsum(beyond)])
    idx = np.arange(1, x.size + 1)
    count = c[idx] - c[np.maximum(idx - window, 0)]
    hit = np.flatnonzero(count >= need)
    return int(hit[0]) if hit.size else None


def envelope_exit(t_s: np.ndarray, env: Mapping[str, np.ndarray], limits: Mapping[str, tuple[float, float]],
                  dt_s: float) -> EnvelopeExit | None:
    """The first envelope exit of a flight (module docstring), or None. ``env``: :func:`envelope_signals`;
    ``limits``: :func:`envelope_limits`. The earliest signal wins (ties: :data:`ENVELOPE_SIGNALS` order)."""
    t = np.asarray(t_s, dtype=float)
    need = max(1, int(math.ceil(PERSISTENCE_S / dt_s - 1e-9)))
    window = max(need, int(round(WINDOW_S / dt_s)))
    best: EnvelopeExit | None = None
    for sig, _, _, _ in ENVELOPE_SIGNALS:
        x = np.asarray(env[sig], dtype=float)[:t.size]
        lo, hi = limits[sig]
        k = _first_exit(t, x, lo, hi, need, window)
        if k is None or (best is not None and t[k] >= best.t_s):
            continue
        k0 = max(0, k - window + 1)
        seg = x[k0:k + 1]
        out = np.flatnonzero(~((seg >= lo) & (seg <= hi)))
        first = k0 + int(out[0])
        finite = seg[np.isfinite(seg)]
        above = finite[finite > hi]
        below = finite[finite < lo]
        if above.size and (not below.size or above.max() - hi >= lo - below.min()):
            value, limit = float(above.max()), hi
        elif below.size:
            value, limit = float(below.min()), lo
        else:  # only non-finite samples beyond
            value, limit = math.nan, hi
        best = EnvelopeExit(sig, value, limit, float(t[k]), float(t[first]))
    return best


def envelope_summary(t_s: np.ndarray, env: Mapping[str, np.ndarray], limits: Mapping[str, tuple[float, float]],
                     dt_s: float) -> dict:
    """``metrics["envelope"]`` (JSON-ready): ``left`` (bool), the exit (``signal, value, limit, t_s,
    first_beyond_s`` and its ``text``, :meth:`EnvelopeExit.text`; None when it stayed inside), and per
    signal the time spent beyond its limits (``time_beyond_s``), its extremes (``min``/``max``) and the
    ``limits``; ``persistence_s``, ``window_s``."""
    ex = envelope_exit(t_s, env, limits, dt_s)
    per = {}
    for sig, _, _, _ in ENVELOPE_SIGNALS:
        x = np.asarray(env[sig], dtype=float)
        lo, hi = limits[sig]
        fin = x[np.isfinite(x)]
        per[sig] = {"time_beyond_s": float(np.count_nonzero(~((x >= lo) & (x <= hi))) * dt_s),
                    "min": float(fin.min()) if fin.size else None, "max": float(fin.max()) if fin.size else None,
                    "limits": [lo, hi]}
    return {"left": ex is not None, "signal": ex.signal if ex else None, "value": ex.value if ex else None,
            "limit": ex.limit if ex else None, "t_s": ex.t_s if ex else None,
            "first_beyond_s": ex.first_beyond_s if ex else None, "text": ex.text() if ex else None, "signals": per,
            "persistence_s": PERSISTENCE_S, "window_s": WINDOW_S}


def loss_of_control(alpha_rad: float, beta_rad: float, p_radps: float, q_radps: float,
                    r_radps: float) -> list[str]:
    """The loss-of-control checks: what tripped, as ``"<signal> <value> <unit> beyond <limit> <unit>"``
    (empty: none). The order is alpha, beta, p, q, r."""
    d = 180.0 / math.pi
    out = []
    for name, v, lim, unit in (("alpha", alpha_rad * d, LOSS_ALPHA_DEG, "deg"),
                               ("beta", beta_rad * d, LOSS_BETA_DEG, "deg"),
                               ("p", p_radps * d, LOSS_RATE_DPS, "deg/s"), ("q", q_radps * d, LOSS_RATE_DPS, "deg/s"),
                               ("r", r_radps * d, LOSS_RATE_DPS, "deg/s")):
        if abs(v) > lim:
            out.append(f"{name} {v:.1f} {unit} beyond {lim:g} {unit}")
    return out


def loss_of_control_message(t_s: float, alpha_rad: float, beta_rad: float, p_radps: float, q_radps: float,
                            r_radps: float) -> str:
    """The ``diverged`` message of a loss of control at ``t_s``, naming the signal(s) that tripped."""
    tripped = loss_of_control(alpha_rad, beta_rad, p_radps, q_radps, r_radps) or ["limits"]
    d = 180.0 / math.pi
    return (f"loss of control at t = {t_s:.2f} s: {', '.join(tripped)} (alpha {alpha_rad * d:.0f} deg, "
            f"beta {beta_rad * d:.0f} deg)")
