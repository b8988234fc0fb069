"""A sink that keeps every step it sees, so a run that raises still leaves its data behind."""

from __future__ import annotations

import math
from typing import Mapping

from aftc_flight.runtime import STATUS_ERROR, Event, Recorder, RunMeta, RunResult

__all__ = ["SalvageSink"]


class SalvageSink:
    """Records steps and events (a :class:`aftc_flight.runtime.Sink`).

    The runner's returned :class:`RunResult` is authoritative; this copy is used only when the runner
    raises instead of returning (a bug in a plant or controller), so that nothing computed is lost.

    Parameters
    ----------
    capacity_hint : int
        Rows preallocated before the run's size is known.
    """

    def __init__(self, capacity_hint: int = 1024) -> None:
        self._capacity_hint = capacity_hint
        self.meta: RunMeta | None = None
        self.recorder: Recorder | None = None
        self.events: list[Event] = []
        self.finished: RunResult | None = None

    def start(self, meta: RunMeta) -> None:
        """Remember the run's metadata and preallocate one row per step."""
        self.meta = meta
        steps = int(math.ceil(meta.duration_s / meta.dt_s)) + 2 if meta.dt_s > 0 else self._capacity_hint
        self.recorder = Recorder(meta.signal_names, max(steps, 1))
        self.events = []

    def step(self, t_s: float, values: Mapping[str, float]) -> None:
        """Append one step (names outside ``meta.signal_names`` are ignored)."""
        rec = self.recorder
        if rec is None:
            return
        names = rec.names
        if tuple(values) == names:  # the usual case: exactly the run's names, in order (no lookups)
            rec.append_row(t_s, list(values.values()))
        else:
            rec.append_row(t_s, [float(values.get(n, math.nan)) for n in names])

    def step_row(self, t_s: float, row) -> None:
        """Append one step given as a row in ``meta.signal_names`` order (the runner reuses ``row``)."""
        if self.recorder is not None:
            self.recorder.append_row(t_s, list(row))

    def step_block(self, t_s, rows) -> None:
        """Append consecutive steps (``rows``: (k, n_signals) in ``meta.signal_names`` order)."""
        if self.recorder is not None:
            self.recorder.append_block(t_s, rows)

    def event(self, event: Event) -> None:
        """Keep the event."""
        self.events.append(event)

    def finish(self, result: RunResult) -> None:
        """Keep the runner's result."""
        self.finished = result

    def salvage(self, *, scenario_name: str, plant: str, controller: str, status: str = STATUS_ERROR,
                message: str = "", wall_time_s: float = 0.0) -> RunResult:
        """Build a :class:`RunResult` from what was recorded (used when the runner raised)."""
        if self.recorder is None:
            time_s = Recorder((), 1).time_s
            signals: dict = {}
        else:
            time_s = self.recorder.time_s
            signals = self.recorder.signals()
        last_t = float(time_s[-1]) if len(time_s) else 0.0
        return RunResult(
            scenario_name=scenario_name,
            plant=plant,
            controller=controller,
            status=status,
            status_time_s=last_t,
            message=message,
            sim_time_s=last_t,
            wall_time_s=wall_time_s,
            time_s=time_s,
            signals=signals,
            events=list(self.events),
            metrics={},
        )
