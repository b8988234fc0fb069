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
