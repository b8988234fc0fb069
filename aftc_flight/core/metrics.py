"""Metrics: tracking RMSE (4.31), detection RMSE (6.37), detection delay, false alarms, missed
detections, isolation correctness.

Conventions (the seed reports RMSE only; these rules are ours, stated so results can be judged):

- A *fault interval* is ``(onset_s, end_s)`` of a true fault on a channel (``end_s = inf`` if it lasts).
  Its *window* is ``[onset_s, end_s + grace_s]``. A channel may carry several faults, overlapping
  or consecutive (a bias from 4 s, then a hard-over from 8 s).
- An alarm episode (:class:`~aftc_flight.core.DetectionRecord`) is a **true detection** of every
  fault on the same channel whose window contains its detection time; an episode whose detection
  time lies in no window is a **false alarm**.
- Matching a fault to alarms (:func:`match_faults`), in this order:

  1. **already alarmed**: an episode on the channel raised *before* the onset and not cleared by the
     onset (``detection_s < onset_s`` and ``clear_s`` is None or ``> onset_s``) covers the fault:
     it counts as detected with delay 0 (the channel is isolated when the fault starts; raising a
     second alarm is impossible while the first is on). The covering episode keeps its own verdict
     (true detection of the earlier fault, or false alarm if it was raised with no fault present).
  2. otherwise the first episode whose detection time lies in the window; delay = detection - onset.
  3. otherwise the fault is a **missed detection**.

  The delay is measured from the fault's onset (``detection_delay_from_onset_s`` in
  :func:`detection_summary`; ``delay_s`` and ``detection_delay_s`` are the same numbers under their
  older names). A plant whose faults grow from zero also reports the delay from the moment the true
  fault first exceeds the detection threshold (the YF-22: :mod:`aftc_flight.flight.metrics`).
- False alarms per hour are counted over the fault-free time of the run on that channel (the time
  outside every window), summed over channels.
- Isolation is correct when the set of alarmed channels equals the set of truly faulty channels.
"""

from __future__ import annotations

import math
from typing import Iterable, Mapping, NamedTuple, Sequence

import numpy as np

__all__ = [
    "tracking_rmse", "detection_rmse", "detection_delays", "false_alarms", "missed_detections",
    "isolation_correctness", "detection_summary", "match_faults", "FaultMatch", "MissedDetection",
]


def _arr(name, v) -> np.ndarray:
    a = np.asarray(v, dtype=float)
    if a.ndim != 1:
        a = a.reshape(-1)
    return a


def tracking_rmse(command, response, mask=None) -> float:
    """Tracking RMSE, seed eq. (4.31).

    .. math:: \\mathrm{RMSE} = \\sqrt{\\frac{1}{N} \\sum_{i=1}^N (\\mathrm{command}_i - \\mathrm{response}_i)^2}

    ``mask`` (bool array) restricts the samples. NaN samples are an error (a diverged run must be
    reported as such, not averaged).
    """
    c, r = _arr("command", command), _arr("response", response)
    if c.shape != r.shape:
        raise ValueError(f"tracking_rmse: command has {c.size} samples, response {r.size}")
    if mask is not None:
        m = np.asarray(mask, dtype=bool).reshape(-1)
        if m.shape != c.shape:
            raise ValueError("tracking_rmse: mask length differs from the signals")
        c, r = c[m], r[m]
    if c.size == 0:
        raise ValueError("tracking_rmse: no samples")
    if not (np.all(np.isfinite(c)) and np.all(np.isfinite(r))):
        raise ValueError("tracking_rmse: non-finite samples")
    return float(math.sqrt(np.mean((c - r) ** 2)))


def detection_rmse(true_fault, estimate, mask=None) -> float:
    """Detection RMSE, seed eq. (6.37): ``sqrt(Σ (f_i - f̂_i)² / S)`` over the S samples."""
    return tracking_rmse(true_fault, estimate, mask)


def _intervals(faults: Mapping[str, Sequence[tuple[float, float]]]) -> dict[str, list[tuple[float, float]]]:
    out = {}
    for ch, ivs in faults.items():
        lst = []
        for iv in ivs:
            a, b = float(iv[0]), float(iv[1])
            if not (math.isfinite(a) and b >= a):
                raise ValueError(f"fault interval on {ch!r} must be (onset_s, end_s >= onset_s), got {iv!r}")
            lst.append((a, b))
        out[str(ch)] = sorted(lst)
    return out


def _is_true(rec, ivs, grace_s) -> bool:
    """Whether an alarm episode's detection time lies in the window of some fault interval."""
    return any(a <= rec.detection_s <= b + grace_s for a, b in ivs)


def _active_at(rec, t_s: float) -> bool:
    """Episode raised before ``t_s`` and not cleared by then."""
    return rec.detection_s < t_s and (rec.clear_s is None or rec.clear_s > t_s)


class FaultMatch(NamedTuple):
    """How one fault interval was matched to the alarms of its channel (see the module rules).

    ``detection_s`` is the detection time of the matching episode (earlier than ``onset_s`` when
    ``already_alarmed``), ``delay_s`` = max(0, detection_s - onset_s); both None when missed.
    """

    channel: str
    onset_s: float
    end_s: float
    detected: bool
    detection_s: float | None
    delay_s: float | None
    already_alarmed: bool


class MissedDetection(NamedTuple):
    """A fault interval with no true detection: its channel name and onset time (s)."""

    channel: str
    onset_s: float


def match_faults(records: Iterable, faults: Mapping[str, Sequence[tuple[float, float]]],
                 grace_s: float = 1.0) -> dict[str, list[FaultMatch]]:
    """Per channel, one :class:`FaultMatch` per fault interval (sorted by onset), by the module rules."""
    fl = _intervals(faults)
    recs = sorted(records, key=lambda r: r.detection_s)
    out: dict[str, list[FaultMatch]] = {}
    for ch, ivs in fl.items():
        mine = [r for r in recs if r.name == ch]
        matches = []
        for a, b in ivs:
            cover = next((r for r in mine if _active_at(r, a)), None)
            if cover is not None:
                matches.append(FaultMatch(ch, a, b, True, float(cover.detection_s), 0.0, True))
                continue
            hit = next((r for r in mine if a <= r.detection_s <= b + grace_s), None)
            if hit is not None:
                d = float(hit.detection_s)
                matches.append(FaultMatch(ch, a, b, True, d, d - a, False))
            else:
                matches.append(FaultMatch(ch, a, b, False, None, None, False))
        out[ch] = matches
    return out


def detection_delays(records: Iterable, faults: Mapping[str, Sequence[tuple[float, float]]],
                     grace_s: float = 1.0) -> dict[str, list[float | None]]:
    """Per channel and fault interval (sorted by onset): detection delay in s, None if missed.

    0.0 for a fault that starts while the channel is already alarmed (module rules).
    """
    return {ch: [m.delay_s for m in ms] for ch, ms in match_faults(records, faults, grace_s).items()}


def false_alarms(records: Iterable, faults: Mapping[str, Sequence[tuple[float, float]]],
                 channels: Sequence[str], duration_s: float, grace_s: float = 1.0) -> dict:
    """False-alarm count and rate per hour of fault-free time (summed over ``channels``).

    Returns ``{"count", "fault_free_s", "per_hour"}``; ``per_hour`` is None when the run has no
    fault-free time.
    """
    if not (duration_s > 0 and math.isfinite(duration_s)):
        raise ValueError(f"false_alarms: duration_s must be > 0, got {duration_s!r}")
    fl = _intervals(faults)
    count = 0
    free_s = 0.0
    recs = list(records)
    for ch in channels:
        ivs = fl.get(ch, [])
        merged: list[list[float]] = []  # union of [onset, end + grace] clipped to the run
        for a, b in ivs:
            lo, hi = max(0.0, a), min(duration_s, b + grace_s)
            if hi <= lo:
                continue
            if merged and lo <= merged[-1][1]:
                merged[-1][1] = max(merged[-1][1], hi)
            else:
                merged.append([lo, hi])
        busy = sum(hi - lo for lo, hi in merged)
        free_s += duration_s - busy
        count += sum(1 for r in recs if r.name == ch and not _is_true(r, ivs, grace_s))
    per_hour = count / (free_s / 3600.0) if free_s > 0 else None  # None: no fault-free time (JSON-safe)
    return {"count": count, "fault_free_s": free_s, "per_hour": per_hour}


def missed_detections(records: Iterable, faults: Mapping[str, Sequence[tuple[float, float]]],
                      grace_s: float = 1.0) -> list[MissedDetection]:
    """The fault intervals with no true detection, as :class:`MissedDetection` ``(channel, onset_s)``
    named tuples (compare equal to plain tuples), by channel name then onset.

    A fault that starts while its channel is already alarmed is *not* missed (module rules).
    :func:`detection_summary` reports the channel names (results-file form) and these pairs.
    """
    ms = match_faults(records, faults, grace_s)
    return [MissedDetection(ch, m.onset_s) for ch in sorted(ms) for m in ms[ch] if not m.detected]


def isolation_correctness(isolated: Iterable[str], faulty: Iterable[str]) -> dict:
    """Compare the isolated set with the truly faulty set."""
    iso, tru = frozenset(isolated), frozenset(faulty)
    return {"correct": iso == tru, "isolated": sorted(iso), "faulty": sorted(tru),
            "wrongly_isolated": sorted(iso - tru), "not_isolated": sorted(tru - iso)}


def detection_summary(records: Iterable, faults: Mapping[str, Sequence[tuple[float, float]]],
                      channels: Sequence[str], duration_s: float, grace_s: float = 1.0) -> dict:
    """JSON-ready summary for ``RunResult.metrics``.

    Keys: ``detection_delay_from_onset_s`` ``{channel: [delay from the onset in s, or None, per fault]}``
    (also as ``detection_delay_s``, its older name); ``false_alarms``
    (:func:`false_alarms`); ``missed_detections``: sorted **channel names** with at least one missed
    fault (the results-file form, the same as the flight plant's); ``missed_faults``: ``[{"channel",
    "onset_s"}]`` per missed fault; ``fault_detections``: one record per fault ``{"channel", "onset_s",
    "end_s" (None if unbounded), "detected", "detection_s", "detection_delay_from_onset_s", "delay_s"
    (the same number), "already_alarmed"}``; ``grace_s``.
    """
    recs = list(records)
    matches = match_faults(recs, faults, grace_s)
    missed = [(ch, m.onset_s) for ch in sorted(matches) for m in matches[ch] if not m.detected]
    delays = {ch: [m.delay_s for m in ms] for ch, ms in matches.items()}
    return {
        "detection_delay_from_onset_s": delays,
        "detection_delay_s": {ch: list(v) for ch, v in delays.items()},
        "false_alarms": false_alarms(recs, faults, channels, duration_s, grace_s),
        "missed_detections": sorted({ch for ch, _ in missed}),
        "missed_faults": [{"channel": c, "onset_s": t} for c, t in missed],
        "fault_detections": [
            {"channel": m.channel, "onset_s": m.onset_s, "end_s": m.end_s if math.isfinite(m.end_s) else None,
             "detected": m.detected, "detection_s": m.detection_s, "detection_delay_from_onset_s": m.delay_s,
             "delay_s": m.delay_s, "already_alarmed": m.already_alarmed}
            for ch in sorted(matches) for m in matches[ch]],
        "grace_s": grace_s,
    }
