"""Run metrics for the YF-22 (JSON-ready), from the recorded signals.

* tracking RMSE, seed eq. (4.31): :math:`\\sqrt{\\frac1N\\sum (x_c - x)^2}` of β, α, μ in degrees,
  over the whole run, against the command the controller received;
* per FDI channel: estimate RMSE (6.37 form, over the samples where a fault is present, in degrees),
  detection (below), false alarms (alarm episodes that start while the true fault has stayed below
  half the threshold for the preceding ``FA_LOOKBACK_S`` = 2 s: a fault proportional to the
  deflection, a loss of effectiveness, passes through zero with the surface while it is present;
  the alarm that is a fault's detection is never also a false alarm), isolation (the set of alarmed
  channels equals the set of truly faulted channels).

Detection of the fault on a channel (``metrics["detection"][channel]``), from ``fault_true_<c>_deg``,
the deflection error the injected faults cause on the channel, which the runners publish as exactly 0
while no fault acts on the channel's surfaces (:meth:`aftc_flight.flight.faults.FaultInjector.true_deflection_error`):

* an *episode* of the channel's fault runs from a sample where that error is not 0 to the last such
  sample before it has been 0 for more than ``FA_LOOKBACK_S``; the record describes the first episode
  in which ``|error|`` reaches the channel's detection threshold (a channel whose fault never reaches
  it gets no record and is not counted as faulted);
* ``onset_s``: the episode's first sample (the fault's onset); ``threshold_crossing_s``: its first
  sample with ``|error| >= threshold``;
* ``detection_s``: the first sample from the onset up to ``FA_LOOKBACK_S`` after the episode's end at
  which the channel's alarm is on (``already_alarmed``: it was already on at the onset, raised before
  it; then ``detection_s`` is the onset); None when there is none (a missed detection);
* ``detection_delay_from_onset_s`` = ``detection_s - onset_s`` (>= 0; what the README calls the
  detection delay, also under its old name ``delay_s``) and ``detection_delay_from_threshold_s`` =
  ``detection_s - threshold_crossing_s``, negative when the alarm came before the true fault reached
  the threshold (an early alarm of a slowly growing fault).
"""

from __future__ import annotations

import math
from typing import Mapping

import numpy as np

#: an alarm is false when the true fault stayed below half the threshold for this long before it
FA_LOOKBACK_S = 2.0


def tracking_rmse(cmd: np.ndarray, actual: np.ndarray) -> float:
    """Seed eq. (4.31) via :func:`aftc_flight.core.metrics.tracking_rmse`; NaN for no samples or
    non-finite samples (a run that diverged has its status say so)."""
    from ..core.metrics import tracking_rmse as core_rmse

    c, a = np.asarray(cmd, dtype=float), np.asarray(actual, dtype=float)
    if c.size == 0 or not (np.all(np.isfinite(c)) and np.all(np.isfinite(a))):
        return math.nan
    return float(core_rmse(c, a))


def _episodes(present: np.ndarray, gap: int) -> list[tuple[int, int]]:
    """``[(first, last)]`` sample indices of the runs of ``present``, runs closer than ``gap`` samples
    of absence merged."""
    idx = np.flatnonzero(present)
    if idx.size == 0:
        return []
    breaks = np.flatnonzero(np.diff(idx) > gap + 1)
    starts = np.concatenate([[idx[0]], idx[breaks + 1]])
    ends = np.concatenate([idx[breaks], [idx[-1]]])
    return list(zip(starts.tolist(), ends.tolist()))


def channel_detection(t: np.ndarray, fault_true: np.ndarray, alarm: np.ndarray, threshold: float,
                      dt_s: float) -> dict | None:
    """The detection record of one channel's fault (module docstring), or None when its fault never
    reaches ``threshold`` (same unit as ``fault_true``)."""
    found = _detection(np.asarray(t, dtype=float), np.asarray(fault_true, dtype=float),
                       np.asarray(alarm) > 0.5, float(threshold), dt_s)
    return None if found is None else found[0]


def _detection(t: np.ndarray, f: np.ndarray, a: np.ndarray, threshold: float,
               dt_s: float) -> tuple[dict, int | None] | None:
    """``(record, index of the alarm rise that detected the fault or None)``, or None (no record)."""
    look = max(0, int(round(FA_LOOKBACK_S / dt_s)))
    for first, last in _episodes(f != 0.0, look):
        over = np.flatnonzero(np.abs(f[first:last + 1]) >= threshold)
        if over.size == 0:
            continue
        onset_s, cross_s = float(t[first]), float(t[first + over[0]])
        on = np.flatnonzero(a[first:min(a.size, last + look + 1)])
        already = bool(a[first]) and first > 0 and bool(a[first - 1])
        rise = None
        if on.size:
            k = first + int(on[0])
            rise = None if already else k
            det_s = float(t[k])
            from_onset, from_threshold = det_s - onset_s, det_s - cross_s
        else:
            det_s = from_onset = from_threshold = None
        return ({"onset_s": onset_s, "threshold_crossing_s": cross_s, "detection_s": det_s,
                 "detection_delay_from_onset_s": from_onset, "detection_delay_from_threshold_s": from_threshold,
                 "delay_s": from_onset, "already_alarmed": already}, rise)
    return None


def flight_metrics(t: np.ndarray, sig: Mapping[str, np.ndarray], channels: tuple[str, ...],
                   thresholds_deg: Mapping[str, float], dt_s: float) -> dict:
    """The run's metrics (module docstring), and ``envelope``: where the flight left the aircraft data's
    validity (:func:`aftc_flight.flight.envelope.envelope_summary`; when the record has its signals)."""
    from .envelope import RECORD_NAMES, envelope_limits, envelope_signals, envelope_summary

    out: dict = {"tracking_rmse": {}}
    for x in ("beta", "alpha", "mu"):
        out["tracking_rmse"][f"{x}_deg"] = tracking_rmse(sig[f"{x}_cmd_deg"], sig[f"true_{x}_deg"])
    if all(n in sig for n in RECORD_NAMES) and np.size(t):
        out["envelope"] = envelope_summary(t, envelope_signals(sig), envelope_limits(), dt_s)
    if not channels or f"alarm_{channels[0]}" not in sig:
        return out
    dur_h = max(t[-1] - t[0], dt_s) / 3600.0 if t.size else 0.0
    det, fa, est = {}, {}, {}
    faulted, alarmed = set(), set()
    n_fa_total = 0
    look = max(0, int(round(FA_LOOKBACK_S / dt_s)))
    for c in channels:
        f = sig[f"fault_true_{c}_deg"]
        m = sig[f"fault_est_{c}_deg"]
        a = sig[f"alarm_{c}"] > 0.5
        th = thresholds_deg[c]
        present = np.abs(f) > 0.5 * th
        est[c] = tracking_rmse(f[present], m[present]) if present.any() else None
        rises = np.flatnonzero(a[1:] & ~a[:-1]) + 1
        if a.size and a[0]:
            rises = np.concatenate([[0], rises])
        found = _detection(t, np.asarray(f, dtype=float), a, th, dt_s)
        detected_at = None
        if found is not None:
            faulted.add(c)
            det[c], detected_at = found
        if a.any():
            alarmed.add(c)
        n_fa = int(sum(1 for i in rises if i != detected_at
                       and np.all(np.abs(f[max(0, i - look):i + 1]) < 0.5 * th)))
        n_fa_total += n_fa
        fa[c] = n_fa
    out["detection"] = det
    out["estimate_rmse_deg"] = est
    out["false_alarms"] = {"count": n_fa_total, "per_channel": fa,
                           "per_hour": n_fa_total / dur_h if dur_h > 0 else None}
    out["missed_detections"] = sorted(c for c in faulted if det.get(c, {}).get("detection_s") is None)
    out["isolation"] = {"faulted": sorted(faulted), "alarmed": sorted(alarmed),
                        "correct": faulted == alarmed}
    return out


#: two paired runs must agree to this (deg) before the first fault onset, or the pairing is broken
PAIRING_TOL_DEG = 1e-9


def fault_free_twin(scenario):
    """The scenario's fault-free twin for a paired comparison: the same model with ``faults = []``.

    Everything else is kept: the seed (which seeds JSBSim's gust generator and the sensor-noise
    generator), commands, model error, limits, duration. The sensor model draws the same number of
    noise samples per step whether or not a fault is present, and the runner's random streams do not
    depend on the faults, so the twin flies the same gust and noise histories; the two runs are
    identical up to the first fault onset (checked by :func:`paired_deviation_rmse` with ``onset_s``).
    After the onset the gust histories can drift apart, by the fault's own effect on the flight:
    JSBSim's Milspec (Dryden) gusts depend on the flown airspeed, altitude and attitude. Measured on
    ``scenarios/realistic`` (seed 7, rms after 12 s of the difference of ``atmosphere/turb-*`` between
    the pair, against the gust rms of 5-8 ft/s): active FTC 0.1-0.3 % (hardover, float); NDI 0.5-0.8 %
    (hardover) and 10-15 % (float, where NDI's flight departs most). The paired deviation therefore
    contains the response to that drift too; it is what the fault did to this flight.
    """
    return scenario.model_copy(update={"faults": []})


def paired_deviation_rmse(t_fault_s, y_fault, t_free_s, y_free, *, onset_s: float | None = None,
                          from_s: float | None = None) -> float:
    r"""RMSE of the deviation a fault causes, from a paired fault-free run with the same seed.

    The tracking RMSE of seed eq. (4.31), :math:`\sqrt{\frac1N\sum(x_c - x)^2}`, with the reference
    :math:`x_c` replaced by the same controller's fault-free trajectory flown through the same gust
    and sensor-noise histories:

    .. math:: \mathrm{RMSE}_{pair} = \sqrt{\frac1N \sum_{i=1}^N \left(y^{fault}_i - y^{free}_i\right)^2}

    The plain (4.31) RMSE mixes the fault's effect with the turbulence floor that no controller
    removes; this one is the part attributable to the fault (it is 0 for a fault that changes
    nothing, whatever the turbulence). It is not the headline figure: it explains it.

    Parameters
    ----------
    t_fault_s, y_fault : array_like
        Time (s) and the faulted-axis signal (any unit, e.g. true β in degrees) of the faulted run.
    t_free_s, y_free : array_like
        The same for the fault-free twin (:func:`fault_free_twin`).
    onset_s : float, optional
        First fault onset: the two runs must agree to :data:`PAIRING_TOL_DEG` at every sample before
        it, else ``ValueError`` (the pairing is broken, e.g. a random stream that depends on the fault).
    from_s : float, optional
        Only samples at or after this time enter the RMSE (default: the whole common run).

    Returns
    -------
    float
        The RMSE over the samples both runs have (a run that ended early, diverged or crashed, is
        compared up to its end; its status says so). NaN if a sample in that window is not finite.

    Raises
    ------
    ValueError
        Mismatched lengths of a time array and its signal, no common sample, time grids that differ,
        or paired runs that differ before ``onset_s``.
    """
    tf, yf = np.asarray(t_fault_s, dtype=float).reshape(-1), np.asarray(y_fault, dtype=float).reshape(-1)
    tr, yr = np.asarray(t_free_s, dtype=float).reshape(-1), np.asarray(y_free, dtype=float).reshape(-1)
    if tf.size != yf.size or tr.size != yr.size:
        raise ValueError(f"paired_deviation_rmse: time and signal lengths differ ({tf.size}/{yf.size}, "
                         f"{tr.size}/{yr.size})")
    n = min(tf.size, tr.size)
    if n == 0:
        raise ValueError("paired_deviation_rmse: no common samples")
    tf, yf, tr, yr = tf[:n], yf[:n], tr[:n], yr[:n]
    if not np.allclose(tf, tr, rtol=0.0, atol=1e-9):
        raise ValueError("paired_deviation_rmse: the two runs have different time grids")
    d = yf - yr
    if onset_s is not None:
        pre = tf < onset_s - 1e-9
        if pre.any():
            worst = float(np.nanmax(np.abs(d[pre]))) if np.isfinite(d[pre]).any() else math.inf
            if not worst <= PAIRING_TOL_DEG:
                raise ValueError(f"paired_deviation_rmse: the paired runs differ by {worst:.3g} before the "
                                 f"fault onset at {onset_s:g} s (not the same gust/noise history)")
    if from_s is not None:
        d = d[tf >= from_s - 1e-9]
        if d.size == 0:
            raise ValueError(f"paired_deviation_rmse: no samples at or after {from_s:g} s")
    if not np.all(np.isfinite(d)):
        return math.nan
    return float(math.sqrt(np.mean(d * d)))
