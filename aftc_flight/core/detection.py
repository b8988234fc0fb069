"""Fault detection and isolation from the NNAS estimates.

A channel alarms when ``|M| > threshold`` has held for ``persistence_s``; the alarm clears when
``|M| < clear_fraction * threshold`` has held for ``persistence_s`` (hysteresis). Isolation is the set
of alarmed channels. The seed detects by inspection of M (figs. 4.3, 5.4, 6.2) and gives no rule;
this rule is the standard threshold-with-persistence logic, stated here so results can be judged.

Times are counted in samples: ``ceil(persistence_s / dt_s)`` consecutive samples (at least 1).
The onset time of a record is the first sample of the run of exceedances that raised the alarm.

One implementation: :func:`detector_step`, a numba kernel over named parameters and state
(:class:`DetectorParams`, :class:`DetectorState`: ``NamedTuple`` views of one flat float64 buffer
each, :func:`detector_params_view`, :func:`detector_state_view`). :class:`Detector` is the Python
shell (records, changes, snapshots) that calls it, compiled or, with ``engine="python"``, as its
uncompiled twin; the compiled active FTC and the PEMFC/LFC run kernels call it on their own buffers.
"""

from __future__ import annotations

import numbers
import math
from dataclasses import dataclass
from typing import NamedTuple, Sequence

import numpy as np

from .. import jit
from ..jit import kernel

__all__ = ["DetectionRecord", "Detector", "DetectorParams", "DetectorState", "detector_step",
           "detector_params_view", "detector_state_view", "CHANGE_NONE", "CHANGE_DETECTION", "CHANGE_CLEAR"]

#: change codes written by :func:`detector_step`
CHANGE_NONE, CHANGE_DETECTION, CHANGE_CLEAR = 0, 1, 2


class DetectorParams(NamedTuple):
    """Per-channel parameters (views of one flat float64 buffer of ``3 n``, in this order)."""

    threshold: np.ndarray    #: (n,) alarm above this ``|x|``
    clear_level: np.ndarray  #: (n,) clear below this ``|x|`` (``clear_fraction * threshold``)
    need: np.ndarray         #: (n,) consecutive samples that raise or clear (whole numbers >= 1)


class DetectorState(NamedTuple):
    """Per-channel state (views of one flat float64 buffer of ``3 n``, in this order)."""

    alarm: np.ndarray      #: (n,) 1.0 while the alarm is on
    count: np.ndarray      #: (n,) samples the raising/clearing condition has held (whole numbers)
    run_start: np.ndarray  #: (n,) first sample time of the current run of exceedances (the onset)


@kernel
def detector_params_view(buf, n):
    """:class:`DetectorParams` of views of ``buf`` (``3 n``)."""
    return DetectorParams(buf[0:n], buf[n:2 * n], buf[2 * n:3 * n])


@kernel
def detector_state_view(buf, n):
    """:class:`DetectorState` of views of ``buf`` (``3 n``)."""
    return DetectorState(buf[0:n], buf[n:2 * n], buf[2 * n:3 * n])


@kernel(_nrt=False)
def detector_step(par, st, t_s, x, change_out):
    """One sample ``x`` (per channel) of the threshold detector with persistence and hysteresis.

    A channel alarms when ``|x| > threshold`` has held for ``need`` consecutive samples and clears when
    ``|x| < clear_level`` has held as long; a sample that breaks the condition restarts the count.
    ``st.run_start[i]`` is the first sample of the run of exceedances (the onset of a new alarm).
    ``change_out[i]`` = :data:`CHANGE_DETECTION`, :data:`CHANGE_CLEAR` or :data:`CHANGE_NONE`.

    Returns 0, or ``i + 1`` when ``x[i]`` is not finite (channels before ``i`` are updated, the others
    are not; the shell raises ValueError).
    """
    for i in range(x.shape[0]):
        change_out[i] = CHANGE_NONE
        v = x[i]
        if not math.isfinite(v):
            return i + 1
        a = abs(v)
        if st.alarm[i] == 0.0:
            if a > par.threshold[i]:
                if st.count[i] == 0.0:
                    st.run_start[i] = t_s
                st.count[i] += 1.0
                if st.count[i] >= par.need[i]:
                    st.alarm[i] = 1.0
                    st.count[i] = 0.0
                    change_out[i] = CHANGE_DETECTION
            elif st.count[i] != 0.0:
                st.count[i] = 0.0
        else:
            if a < par.clear_level[i]:
                st.count[i] += 1.0
                if st.count[i] >= par.need[i]:
                    st.alarm[i] = 0.0
                    st.count[i] = 0.0
                    change_out[i] = CHANGE_CLEAR
            elif st.count[i] != 0.0:
                st.count[i] = 0.0
    return 0


@kernel
def detector_step_flat(pbuf, sbuf, t_s, x, change_out):
    """:func:`detector_step` on flat buffers (one array each across the Python boundary)."""
    n = x.shape[0]
    return detector_step(detector_params_view(pbuf, n), detector_state_view(sbuf, n), t_s, x, change_out)


def positive_per_channel(values, names: Sequence[str] | None, n_channels: int | None,
                         owner: str, what: str) -> np.ndarray:
    """A per-channel level (a detector's thresholds, an analyzer's tolerance) as a 1-D float array.

    A scalar is repeated for ``len(names)`` channels, else ``n_channels`` (default 1). Raises
    ``ValueError("<owner>: <what> ...")`` unless every value is finite and > 0, the array is 1-D with
    at least one channel, and ``names`` (when given) has one name per channel.
    """
    try:
        arr = np.array(values, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"{owner}: {what} must be numbers, got {values!r}") from None
    if arr.ndim == 0:
        arr = np.full(len(names) if names is not None else int(n_channels or 1), float(arr))
    elif arr.ndim != 1:
        raise ValueError(f"{owner}: {what} must be a number or a 1-D sequence, got {values!r}")
    nc = arr.shape[0]
    if names is not None and len(names) != nc:
        raise ValueError(f"{owner}: {len(names)} names for {nc} {what}")
    if nc < 1 or not np.all(np.isfinite(arr)) or np.any(arr <= 0):
        raise ValueError(f"{owner}: {what} must be finite numbers > 0, got {values!r}")
    return arr


@dataclass(frozen=True)
class DetectionRecord:
    """One alarm episode on one channel (``clear_s`` is None while the alarm is on)."""

    channel: int
    name: str
    onset_s: float
    detection_s: float
    clear_s: float | None = None


class Detector:
    """Per-channel threshold detector with persistence and hysteresis.

    Parameters
    ----------
    thresholds : float or sequence of float
        Alarm threshold on ``|M|`` per channel, in channel units (> 0).
    persistence_s : float or sequence of float
        Time the condition must hold to raise or clear an alarm (>= 0).
    clear_fraction : float
        Clear below ``clear_fraction * threshold``; in (0, 1].
    dt_s : float
        Sample time of :meth:`step` calls (> 0).
    names : sequence of str, optional
        Channel names for records and messages; default ``"0", "1", ...``.
    n_channels : int, optional
        Needed only when ``thresholds`` is a scalar and ``names`` is not given (default 1).
    engine : {"compiled", "python"}
        Run :func:`detector_step` compiled (default) or as its uncompiled twin (nothing is compiled).
    """

    def __init__(self, thresholds, persistence_s, clear_fraction: float, dt_s: float,
                 *, names: Sequence[str] | None = None, n_channels: int | None = None,
                 engine: str = "compiled") -> None:
        if engine not in ("compiled", "python"):
            raise ValueError(f"Detector: engine must be 'compiled' or 'python', got {engine!r}")
        if not ((isinstance(dt_s, numbers.Real) and not isinstance(dt_s, bool)) and math.isfinite(dt_s) and dt_s > 0):
            raise ValueError(f"Detector: dt_s must be a finite number > 0, got {dt_s!r}")
        if not ((isinstance(clear_fraction, numbers.Real) and not isinstance(clear_fraction, bool)) and 0 < clear_fraction <= 1):
            raise ValueError(f"Detector: clear_fraction must be in (0, 1], got {clear_fraction!r}")
        th = positive_per_channel(thresholds, names, n_channels, "Detector", "thresholds")
        nc = th.shape[0]
        ps = np.asarray(persistence_s, dtype=float)
        if ps.ndim > 1 or (ps.ndim == 1 and ps.shape != (nc,)) or not np.all(np.isfinite(ps)) or np.any(ps < 0):
            raise ValueError(f"Detector: persistence_s must be a number >= 0 or {nc} of them, got {persistence_s!r}")
        ps = np.broadcast_to(ps, (nc,))
        self.n_channels = nc
        self.names = tuple(names) if names is not None else tuple(str(i) for i in range(nc))
        self.thresholds = th
        self.clear_levels = th * float(clear_fraction)
        self.persistence_s = ps.copy()
        self.dt_s = float(dt_s)
        self.clear_fraction = float(clear_fraction)
        self.engine = engine
        self.params_buffer = np.zeros(3 * nc)
        self.state_buffer = np.zeros(3 * nc)
        self.params = jit.python(detector_params_view)(self.params_buffer, nc)
        self.state = jit.python(detector_state_view)(self.state_buffer, nc)
        self.params.threshold[:] = th
        self.params.clear_level[:] = self.clear_levels
        self.params.need[:] = [max(1, int(math.ceil(p / self.dt_s - 1e-9))) for p in ps]
        self._step = detector_step_flat if engine == "compiled" else jit.python(detector_step)
        self._change = np.zeros(nc, dtype=np.int64)
        self.reset()

    def reset(self) -> None:
        """Forget every alarm and record."""
        st = self.state
        st.alarm[:] = 0.0
        st.count[:] = 0.0
        st.run_start[:] = math.nan
        self._open: list[DetectionRecord | None] = [None] * self.n_channels
        self._closed: list[DetectionRecord] = []
        self.changes: tuple = ()

    def step(self, t_s: float, estimate) -> np.ndarray:
        """Update with one sample of the estimates; returns the alarm flags (bool array).

        After the call, :attr:`changes` lists ``(channel, "detection" | "clear", t_s)`` that happened.
        """
        t_s = float(t_s)
        x = np.array(estimate, dtype=float).reshape(-1)
        if x.shape[0] != self.n_channels:
            raise ValueError(f"Detector.step: expected {self.n_channels} estimates, got {x.shape[0]}")
        ch = self._change
        if self.engine == "compiled":
            err = self._step(self.params_buffer, self.state_buffer, t_s, x, ch)
        else:
            err = self._step(self.params, self.state, t_s, x, ch)
        changes = []
        if ch.any():
            for i in np.flatnonzero(ch[:err - 1] if err else ch).tolist():
                if ch[i] == CHANGE_DETECTION:
                    self._open[i] = DetectionRecord(i, self.names[i], float(self.state.run_start[i]), t_s)
                    changes.append((i, "detection", t_s))
                else:
                    rec = self._open[i]
                    self._closed.append(DetectionRecord(rec.channel, rec.name, rec.onset_s, rec.detection_s, t_s))
                    self._open[i] = None
                    changes.append((i, "clear", t_s))
        if err:
            self.changes = tuple(changes)
            raise ValueError(f"Detector.step: non-finite estimate on channel {self.names[err - 1]!r} at t={t_s}")
        self.changes = tuple(changes)
        return self.state.alarm != 0.0

    @property
    def alarms(self) -> np.ndarray:
        """Current alarm flag per channel."""
        return self.state.alarm != 0.0

    @property
    def isolation(self) -> frozenset[int]:
        """Isolated set: indices of the alarmed channels."""
        return frozenset(np.flatnonzero(self.state.alarm).tolist())

    @property
    def isolated_names(self) -> frozenset[str]:
        """Isolated set by channel name."""
        return frozenset(self.names[i] for i in self.isolation)

    @property
    def records(self) -> list[DetectionRecord]:
        """All alarm episodes, closed ones first in clear order, then the open ones."""
        return list(self._closed) + [r for r in self._open if r is not None]

    def snapshot(self) -> tuple:
        """Immutable copy of the state (for replays): ``(alarms, counts, run starts, open records,
        closed records)``."""
        st = self.state
        return (tuple(bool(a) for a in st.alarm), tuple(int(c) for c in st.count),
                tuple(float(r) for r in st.run_start), tuple(self._open), tuple(self._closed))

    def restore(self, snap: tuple) -> None:
        """Restore a state from :meth:`snapshot`."""
        a, c, r, o, cl = snap
        if len(a) != self.n_channels:
            raise ValueError("Detector.restore: snapshot does not match this detector")
        st = self.state
        st.alarm[:] = [1.0 if v else 0.0 for v in a]
        st.count[:] = c
        st.run_start[:] = r
        self._open, self._closed = list(o), list(cl)
        self.changes = ()
