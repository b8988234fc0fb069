"""Pacing of simulated time to wall time (``--speed X``): a sink that sleeps in ``step()`` (or once per
``step_block``)."""

from __future__ import annotations

import math
import time
from typing import Callable, Mapping, Sequence

from ..runtime import Event, RunMeta, RunResult
from .errors import TelemetryError

_NO_VALUES: Mapping[str, float] = {}


class Pacer:
    """Keep simulated time at ``speed`` × wall time.

    .. math:: t_{wall}(t_{sim}) = t_{wall,0} + (t_{sim} - t_{sim,0}) / \\text{speed}

    ``step()`` sleeps until that wall time. A run slower than real time is never made to burst: when
    it falls more than ``max_lag_s`` of wall time behind, the reference is moved (and counted in
    ``resyncs``).

    Parameters
    ----------
    speed : float
        Simulated seconds per wall second (> 0).
    max_lag_s : float
        Wall-time lag tolerated before re-anchoring.
    clock, sleep : callable
        Injected for tests (default ``time.perf_counter`` and ``time.sleep``).
    """

    def __init__(
        self,
        speed: float,
        *,
        max_lag_s: float = 0.25,
        clock: Callable[[], float] = time.perf_counter,
        sleep: Callable[[float], None] = time.sleep,
    ) -> None:
        if not isinstance(speed, (int, float)) or not math.isfinite(speed) or speed <= 0:
            raise TelemetryError(f"--speed must be a positive number, got {speed!r}")
        self.speed = float(speed)
        self.max_lag_s = float(max_lag_s)
        self._clock = clock
        self._sleep = sleep
        self._t0_wall: float | None = None
        self._t0_sim = 0.0
        self.resyncs = 0
        self.slept_s = 0.0
        self._first_wall: float | None = None
        self._first_sim = 0.0
        self._last_sim = 0.0

    def start(self, meta: RunMeta) -> None:
        self._t0_wall = None

    def step(self, t_s: float, values: Mapping[str, float]) -> None:
        now = self._clock()
        if self._t0_wall is None:
            self._t0_wall, self._t0_sim = now, t_s
            self._first_wall, self._first_sim = now, t_s
            self._last_sim = t_s
            return
        self._last_sim = t_s
        target = self._t0_wall + (t_s - self._t0_sim) / self.speed
        wait = target - now
        if wait > 0.0:
            self._sleep(wait)
            self.slept_s += wait
        elif -wait > self.max_lag_s:
            self._t0_wall, self._t0_sim = now, t_s
            self.resyncs += 1

    def step_row(self, t_s: float, row: Sequence[float]) -> None:
        """:meth:`step` for a runner that publishes rows (the values are not looked at)."""
        self.step(t_s, _NO_VALUES)

    def step_block(self, t_s: Sequence[float], rows: object) -> None:
        """Pace a block of steps: sleep (once) until the wall time of the block's last step.

        The first block anchors the reference at its first step, so blocks and single steps keep the
        same rate. Live view with blocks: placed last (as :func:`.factory.build_sinks` does) the other
        sinks publish a block as soon as the runner has computed it, right after the previous block's
        sleep ended, so a viewer sees the stream advance in jumps of one block and each step up to one
        block (<= 0.1 s for the compiled loop) before its paced wall time; a Pacer placed first would
        make it up to one block late instead. Either way the offset is bounded by the block length and
        the average rate is exact. The rows are not looked at.
        """
        k = len(t_s)
        if k == 0:
            return
        if self._t0_wall is None:
            self.step(float(t_s[0]), _NO_VALUES)
        self.step(float(t_s[k - 1]), _NO_VALUES)

    def event(self, event: Event) -> None:
        pass

    def finish(self, result: RunResult) -> None:
        pass

    @property
    def achieved_speed(self) -> float:
        """Simulated seconds per wall second since the first step (nan before two steps)."""
        if self._first_wall is None:
            return math.nan
        wall = self._clock() - self._first_wall
        return (self._last_sim - self._first_sim) / wall if wall > 0 else math.nan
