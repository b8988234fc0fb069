"""Blocks of steps (``Sink.step_block``): input checks and the decimation schedule, as pure functions.

A runner that delivers blocks (the compiled YF-22 loop) hands a sink ``t_s`` (k,) and ``rows``
(k, n_signals) in ``RunMeta.signal_names`` order, views of its own buffers valid only during the call.
The sinks pick from a block the same steps per-step delivery would have picked (poses, trajectory
points, MAVLink messages), so a block and its rows one by one give the same stream.
"""

from __future__ import annotations

from bisect import bisect_left
from typing import Sequence

import numpy as np

from .errors import TelemetryError


def check_block(t_s: object, rows: object, n_signals: int, last_t_s: float) -> tuple[np.ndarray, np.ndarray]:
    """Validate a block and return it as float64 arrays (no copy when it already is one).

    Parameters
    ----------
    t_s : array_like, shape (k,)
        Step times, non-decreasing, not before ``last_t_s``.
    rows : array_like, shape (k, n_signals)
        Step values in ``RunMeta.signal_names`` order.
    n_signals : int
        ``len(RunMeta.signal_names)``.
    last_t_s : float
        Time of the last step already received (``-inf`` before the first).

    Returns
    -------
    (t, rows) : tuple of ndarray
        ``t`` (k,) and ``rows`` (k, n_signals), float64.

    Raises
    ------
    TelemetryError
        One line naming what is wrong (shape, order).
    """
    t = np.asarray(t_s, dtype=np.float64)
    r = np.asarray(rows, dtype=np.float64)
    if t.ndim != 1 or r.ndim != 2 or r.shape != (t.shape[0], n_signals):
        raise TelemetryError(
            f"step_block: expected t_s (k,) and rows (k, {n_signals}), got {t.shape} and {r.shape}")
    k = t.shape[0]
    if k and (t[0] < last_t_s or (k > 1 and bool(np.any(t[1:] < t[:-1])))):
        raise TelemetryError("step_block: step times must be non-decreasing across and within blocks")
    return t, r


def schedule_picks(t_s: Sequence[float], next_t_s: float, period_s: float,
                   eps_s: float) -> tuple[list[int], float]:
    """Indices of the steps a decimated stream publishes, and the next due time.

    The per-step rule, applied to each step time ``t`` in order: publish when ``t >= next - eps``, then
    ``next = max(next + period, t)`` (a late step re-anchors the schedule instead of bursting). Here it
    is evaluated with a binary search per published step instead of a test per step.

    Parameters
    ----------
    t_s : sequence of float, shape (k,)
        Non-decreasing step times (a list is fastest; an array is converted).
    next_t_s : float
        Due time of the next publication before these steps.
    period_s : float
        Publication period (``inf`` = never again after the next one).
    eps_s : float
        Tolerance on the schedule (step times ``k * dt`` accumulate rounding).

    Returns
    -------
    (picks, next_t_s) : tuple of (list of int, float)
    """
    if isinstance(t_s, np.ndarray) and t_s.shape[0] > 64 and np.isfinite(period_s) and period_s > 0:
        fast = _periodic_picks(t_s, float(next_t_s), float(period_s), eps_s)
        if fast is not None:
            return fast
    tl = t_s.tolist() if isinstance(t_s, np.ndarray) else t_s
    picks: list[int] = []
    k = len(tl)
    i = 0
    nxt = float(next_t_s)
    while i < k:
        j = bisect_left(tl, nxt - eps_s, i)
        if j >= k:
            break
        picks.append(j)
        nxt = max(nxt + period_s, tl[j])
        i = j + 1
    return picks, nxt


def _periodic_picks(t_s: np.ndarray, next_t_s: float, period_s: float,
                    eps_s: float) -> tuple[list[int], float] | None:
    """:func:`schedule_picks` vectorised for the usual case, or None when it does not apply.

    When no published step is later than its due time plus a period, the rule never re-anchors and
    the due times are ``next, next + period, next + 2 period, ...`` summed one by one (computed with
    ``np.add.accumulate``, which adds sequentially, so the floats are the same); the published steps
    are then the first step at or after each due time (minus ``eps``), provided those are distinct.
    The result is checked against both conditions; anything else goes to the step-by-step loop.
    """
    k = t_s.shape[0]
    span = float(t_s[-1]) - next_t_s
    if span < -eps_s:
        return [], next_t_s
    m = int(span / period_s) + 2  # due times up to (and one past) the last step
    due = np.add.accumulate(np.concatenate(([next_t_s], np.full(m, period_s))))
    idx = np.searchsorted(t_s, due - eps_s, side="left")
    n_pub = int(np.searchsorted(idx, k, side="left"))  # due times reached within these steps
    if n_pub == m + 1:
        return None  # every prepared due time reached (cannot happen with span/period + 2; be safe)
    picks = idx[:n_pub]
    if n_pub and (np.any(picks[1:] <= picks[:-1]) or np.any(t_s[picks] > due[1:n_pub + 1])):
        return None  # two due times on one step, or a late step that re-anchors: the loop decides
    return picks.tolist(), float(due[n_pub])
