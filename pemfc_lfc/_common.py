"""Pieces shared by the two runners: time grid, fault intervals, loop strides, sink fan-out, the result."""

from __future__ import annotations

import time
from typing import Any, Iterable, Sequence

import numpy as np

from aftc_flight.runtime import Event, Recorder, RunMeta, RunResult

#: Runners poll sinks for run-time injections at this rate or every step, whichever is slower [E]
#: (docs/ARCHITECTURE.md: every step or at >= 50 Hz).
POLL_HZ = 50.0


def time_grid(duration_s: float, dt_s: float) -> np.ndarray:
    """Sample times ``k dt`` for ``k = 0 .. round(duration/dt)`` (inclusive of t = 0)."""
    n = int(round(duration_s / dt_s))
    return np.arange(n + 1) * dt_s


def loop_strides(dt_s: float) -> tuple[int, int]:
    """Steps between injection polls (:data:`POLL_HZ`, or every step) and between progress calls (0.1 s)."""
    return max(1, int(round(1.0 / (POLL_HZ * dt_s)))), max(1, int(round(0.1 / dt_s)))


def detection_list(records: Iterable[Any]) -> list[dict]:
    """The core Detector's records as the results' ``detections`` list (contract form)."""
    return [{"channel": r.name, "onset_s": r.onset_s, "detection_s": r.detection_s, "clear_s": r.clear_s}
            for r in records]


def finish_run(fan: "SinkFan", rec: Recorder, *, name: str, plant: str, controller: str, status: str,
               status_t: float | None, message: str, wall0: float, signals: dict, metrics: dict,
               engine: str = "python") -> RunResult:
    """The run's :class:`RunResult` (simulated time from the recorder, wall time since ``wall0``,
    ``engine`` the loop that ran), handed to every sink's ``finish``."""
    result = RunResult(
        scenario_name=name, plant=plant, controller=controller, status=status, status_time_s=status_t,
        message=message, sim_time_s=float(rec.time_s[-1]) if rec.n else 0.0,
        wall_time_s=time.perf_counter() - wall0, time_s=rec.time_s, signals=signals, events=fan.events,
        metrics=metrics, engine=engine,
    )
    fan.finish(result)
    return result


def fault_interval(fault: Any, duration_s: float) -> tuple[float, float] | None:
    """(onset_s, end_s) of a scenario fault, end clipped to the run (for the core metrics).

    None when the fault starts at or after the end of the run (e.g. ``--duration`` shorter than
    the onset): it never acts, so it is neither detected nor missed.
    """
    onset = float(fault.shape.first_start_s())
    if onset >= duration_s:
        return None
    return onset, min(float(fault.shape.last_end_s()), duration_s)


def merge_intervals(intervals: dict) -> dict:
    """Union of overlapping fault intervals per channel: a channel faulted by a bias from 4 s and by
    a hard-over from 8 s is one faulted episode [4, end]. (The core metrics now also count a fault
    that starts on an already-alarmed channel as detected, ``already_alarmed``; the union is kept so
    the per-fault figures and the PEMFC transient mask stay as published.)"""
    out = {}
    for ch, ivs in intervals.items():
        merged: list[list[float]] = []
        for a, b in sorted(ivs):
            if merged and a <= merged[-1][1]:
                merged[-1][1] = max(merged[-1][1], b)
            else:
                merged.append([a, b])
        out[ch] = [tuple(m) for m in merged]
    return out


class SinkFan:
    """Calls every sink; collects events; polls run-time injections of the sinks that offer them.

    Steps go to ``step_row(t_s, row)`` for the sinks that have it and to ``step(t_s, mapping)`` for
    the others (the mapping is built once per step, only when some sink needs it; runtime.py
    contract). :meth:`block` hands a block of steps to sinks that all have ``step_block``.
    """

    def __init__(self, sinks: Sequence[Any]) -> None:
        self.sinks = tuple(sinks)
        self.pollers = tuple(s for s in self.sinks if callable(getattr(s, "poll_injections", None)))
        self.events: list[Event] = []
        self._row = tuple(s for s in self.sinks if callable(getattr(s, "step_row", None)))
        self._map = tuple(s for s in self.sinks if not callable(getattr(s, "step_row", None)))
        #: every sink takes blocks of steps (``step_block``)
        self.blocks = bool(self.sinks) and all(callable(getattr(s, "step_block", None)) for s in self.sinks)

    def start(self, meta: RunMeta) -> None:
        for s in self.sinks:
            s.start(meta)

    def step(self, t_s: float, names: Sequence[str], row: Any) -> None:
        for s in self._row:
            s.step_row(t_s, row)
        if self._map:
            values = dict(zip(names, row.tolist() if isinstance(row, np.ndarray) else map(float, row)))
            for s in self._map:
                s.step(t_s, values)

    def block(self, t_s: np.ndarray, rows: np.ndarray) -> None:
        """k consecutive steps at once (only when :attr:`blocks`; views valid during the call)."""
        for s in self.sinks:
            s.step_block(t_s, rows)

    def event(self, ev: Event) -> None:
        self.events.append(ev)
        for s in self.sinks:
            s.event(ev)

    def poll(self, t_s: float) -> list:
        out: list = []
        for s in self.pollers:
            out.extend(s.poll_injections(t_s))
        return out

    def finish(self, result: Any) -> None:
        for s in self.sinks:
            s.finish(result)


# ---------------------------------------------------------------- compiled engine (shared driver pieces)

#: actuator fault mode codes of the compiled PEMFC kernel (:mod:`pemfc_lfc.pemfc_kernel`)
A_BIAS, A_LOE, A_FLOAT, A_STUCK, A_HARDOVER = 0, 1, 2, 3, 4
ACTUATOR_MODE_CODES = {"bias": A_BIAS, "loss_of_effectiveness": A_LOE, "float": A_FLOAT, "stuck": A_STUCK,
                       "hardover": A_HARDOVER}

#: engines a runner's ``run(..., engine=...)`` accepts
ENGINES = ("compiled", "python")


def never_stop() -> bool:
    """Default ``should_stop`` of the runners (identity-checked: no chunking needed for it)."""
    return False


def check_engine(engine: str) -> None:
    """One-line error for an unknown engine name."""
    if engine not in ENGINES:
        raise ValueError(f"unknown engine {engine!r}; known: {', '.join(ENGINES)}")


def persistence_samples(persistence_s: Any, dt_s: float) -> np.ndarray:
    """Samples a detector condition must hold: ``max(1, ceil(p / dt - 1e-9))`` per channel (the core
    :class:`~aftc_flight.core.Detector` rule; :class:`~aftc_flight.core.FaultAnalyzer` uses the same
    count with a strict ``>``)."""
    import math

    return np.array([max(1, int(math.ceil(float(p) / dt_s - 1e-9))) for p in np.atleast_1d(persistence_s)],
                    dtype=np.int64)


def chunk_bounds(n_steps: int, progress_every: int, chunked: bool) -> list[tuple[int, int]]:
    """Step ranges ``[k0, k1)`` the compiled kernel runs between two calls back into Python.

    With ``chunked`` (a ``should_stop``, a ``progress`` callback or sinks to feed) every range ends
    on a step the Python loop reports progress after (``k % progress_every == 0``, i.e. every 0.1 s
    of simulated time): ``[0, 1), [1, 1 + pe), ...``; ``should_stop`` is asked before each range
    (the Python loop asks before every step). Otherwise one range covers the whole run.
    """
    if n_steps <= 0:
        return []
    if not chunked:
        return [(0, n_steps)]
    out = [(0, 1)]
    k = 1
    while k < n_steps:
        k1 = min(n_steps, k + progress_every)
        out.append((k, k1))
        k = k1
    return out


def onset_steps(t_s: np.ndarray, pending: Sequence[tuple[float, str]], n_done: int) -> list[tuple[int, str]]:
    """First executed step ``k < n_done`` with ``t_k >= t_on - 1e-12`` per pending onset (the Python
    loops' fault-onset rule), in the order given; onsets never reached are left out."""
    out = []
    for t_on, ch in pending:
        k = int(np.searchsorted(t_s[:n_done], t_on - 1e-12, side="left"))
        if k < n_done:
            out.append((k, ch))
    return out


def replay(fan: "SinkFan", names: Sequence[str], t_s: np.ndarray, rows: np.ndarray, k0: int, k1: int,
           pre: dict, post: dict) -> None:
    """Hand the kernel's steps ``k0 .. k1-1`` and their events to the sinks.

    When every sink has ``step_block`` the steps go as one block (at most 0.1 s of simulated time,
    :func:`chunk_bounds`) followed by the block's events in order (runtime.py contract). Otherwise
    step by step in the Python loop's order: the step's events before its row (``pre[k]``), the row,
    then ``post[k]`` (a divergence status). Without sinks only the events are collected (same list,
    same order).
    """
    evk = sorted(kk for kk in set(pre) | set(post) if k0 <= kk < k1)
    if not fan.sinks or fan.blocks:
        if fan.blocks and k1 > k0:
            fan.block(t_s[k0:k1], rows[k0:k1])
        for k in evk:
            for ev in pre.get(k, ()):
                fan.event(ev)
            for ev in post.get(k, ()):
                fan.event(ev)
        return
    for k in range(k0, k1):
        for ev in pre.get(k, ()):
            fan.event(ev)
        fan.step(float(t_s[k]), names, rows[k])
        for ev in post.get(k, ()):
            fan.event(ev)


def restore_detector(detector: Any, t_s: np.ndarray, changes: np.ndarray, onsets: np.ndarray,
                     alarm: np.ndarray, count: np.ndarray, run_start: np.ndarray) -> list[tuple[int, int, str]]:
    """Put a core :class:`~aftc_flight.core.Detector` in the state a compiled run left it in.

    ``changes`` (steps, channels) holds the kernel's change codes (1 detection, 2 clear) and
    ``onsets`` the onset time of each new alarm; the records are rebuilt in the detector's own order
    (closed ones in clear order, then the open ones) and installed with ``Detector.restore``, so the
    metrics read ``detector.records`` exactly as after a Python run. Returns the changes as
    ``(step, channel, kind)`` in step then channel order (the order of ``Detector.changes``).
    """
    from aftc_flight.core.detection import DetectionRecord

    n_ch = detector.n_channels
    opened: list = [None] * n_ch
    closed: list = []
    out = []
    ks, js = np.nonzero(changes)
    for k, j in zip(ks.tolist(), js.tolist()):
        t = float(t_s[k])
        if changes[k, j] == 1:
            opened[j] = DetectionRecord(j, detector.names[j], float(onsets[k, j]), t)
            out.append((k, j, "detection"))
        else:
            rec = opened[j]
            closed.append(DetectionRecord(rec.channel, rec.name, rec.onset_s, rec.detection_s, t))
            opened[j] = None
            out.append((k, j, "clear"))
    detector.restore((tuple(bool(a) for a in alarm.tolist()), tuple(int(c) for c in count.tolist()),
                      tuple(float(r) for r in run_start.tolist()), tuple(opened), tuple(closed)))
    return out
