"""Run-time data shared by every plant, the CLI, the results writer and the telemetry sinks.

One step of any plant (YF-22 in JSBSim, PEM fuel cell, two-area grid) is published as a flat mapping of
named floats whose names carry their unit (``alpha_deg``, ``fault_est_aileron_deg``, ``p_radps``).
The set of names is fixed for a run (declared in :class:`RunMeta`). Discrete happenings (detections,
failure declarations, reconfigurations) are :class:`Event`. A finished run is a :class:`RunResult`.

Sinks (results writer, Rerun, MAVLink) implement :class:`Sink`; the core and the controllers never
import a sink.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Mapping, Protocol, Sequence

import numpy as np

#: Status values of a run.
STATUS_OK = "ok"
STATUS_DIVERGED = "diverged"  # NaN/Inf or a state beyond its envelope; results kept up to status_time_s
STATUS_CRASHED = "crashed"  # aircraft reached the ground
STATUS_INTERRUPTED = "interrupted"  # SIGINT/SIGTERM; results kept up to status_time_s
STATUS_ERROR = "error"
#: flown to the end, but some time beyond the validity of the plant's data (YF-22: the aircraft data's
#: alpha, beta, airspeed or altitude range, aftc_flight.flight.envelope); status_time_s: when it left
STATUS_LEFT_ENVELOPE = "left_envelope"
STATUSES = (STATUS_OK, STATUS_DIVERGED, STATUS_CRASHED, STATUS_INTERRUPTED, STATUS_ERROR, STATUS_LEFT_ENVELOPE)

#: Event kinds.
EVENT_KINDS = (
    "fault_onset",  # a scripted or injected fault starts (truth, for the log)
    "fault_end",
    "detection",  # alarm raised on a channel
    "clear",  # alarm cleared
    "isolation",  # isolated set changed
    "failure_declared",  # fault analyzer declared a channel failed
    "reconfiguration",  # plant reconfigured (redundant actuator in, surface dropped from allocation)
    "status",  # anything else worth a log line
)
SEVERITIES = ("debug", "info", "warning", "error", "critical")


@dataclass(frozen=True)
class Event:
    """A discrete happening during a run."""

    t_s: float
    kind: str
    text: str
    channel: str | None = None
    severity: str = "info"


@dataclass(frozen=True)
class RunMeta:
    """What a sink needs to know before the first step."""

    scenario_name: str
    plant: str
    controller: str
    dt_s: float
    duration_s: float
    signal_names: tuple[str, ...]
    #: fault/estimate channels monitored by the FDI, e.g. ("aileron", "elevator", "rudder")
    fdi_channels: tuple[str, ...] = ()
    #: detection threshold per FDI channel, in the channel's unit as used in the signal names
    thresholds: Mapping[str, float] = field(default_factory=dict)
    extra: Mapping[str, Any] = field(default_factory=dict)


@dataclass(frozen=True)
class InjectedFault:
    """A fault requested at run time (e.g. MAVLink MAV_CMD_INJECT_FAILURE from a ground station).

    The runner turns it into the same fault object a scenario's fault list produces, starting at the
    step it is received (``clear=True`` removes every run-time fault on ``channel``, or on all channels
    when ``channel`` is None).
    """

    channel: str | None
    mode: str  # a core fault-library mode name: bias, loss_of_effectiveness, stuck, float, hardover, ...
    magnitude: float = 0.0  # SI / channel units; meaning depends on the mode (bias value, gain, ...)
    clear: bool = False
    source: str = "external"


class Sink(Protocol):
    """A subscriber of step records. All methods must be cheap; batch internally if needed.

    Optionally a sink also implements ``poll_injections(t_s) -> list[InjectedFault]``; runners call it
    (at most every step, typically at 50 Hz) and apply what it returns through the scenario fault path.

    Optionally a sink also implements ``step_row(t_s, row)``: ``row`` holds the step's values in
    ``RunMeta.signal_names`` order (a list or 1-D array of floats). A runner that supports it calls
    ``step_row`` *instead of* ``step`` for such a sink, and builds the ``step`` mapping only when some
    attached sink lacks ``step_row`` (once per step, shared by those sinks). The runner reuses and
    overwrites the same ``row`` object every step: a sink that keeps values past the call copies them.
    ``step(t_s, values)`` stays mandatory (other runners and replays call only it).

    Optionally a sink also implements ``step_block(t_s, rows)``: ``t_s`` a 1-D float array of k
    consecutive step times, ``rows`` a (k, n_signals) float array in ``RunMeta.signal_names`` order.
    A runner that supports it (the compiled yf22 loop) may deliver steps in blocks instead of one by
    one, when every attached sink has ``step_block``: each step exactly once, in time order, a block at
    least every 0.1 s of simulated time and one at the end; the events whose time falls inside a
    block are delivered (``event``) right after it. The arrays may be views of the runner's buffers,
    valid only during the call: copy what you keep.
    """

    def start(self, meta: RunMeta) -> None: ...

    def step(self, t_s: float, values: Mapping[str, float]) -> None: ...

    def event(self, event: Event) -> None: ...

    def finish(self, result: "RunResult") -> None: ...


@dataclass
class RunResult:
    """Everything a run produced. ``signals`` arrays all have the length of ``time_s``.

    A run that was flown to its end (``status`` ``ok``) but whose ``metrics["envelope"]`` says it left
    the validity of its plant's data (``left`` true; the YF-22's :mod:`aftc_flight.flight.envelope`)
    is reported as :data:`STATUS_LEFT_ENVELOPE` from when it left (``status_time_s`` =
    ``envelope["t_s"]``, the message from ``envelope["text"]``, ``metrics["status"]`` too): set here, so
    that every loop that builds the result (reference runner, compiled loop) reports it the same way.
    """

    scenario_name: str
    plant: str
    controller: str
    status: str
    status_time_s: float | None
    message: str
    sim_time_s: float
    wall_time_s: float
    time_s: np.ndarray
    signals: dict[str, np.ndarray]
    events: list[Event]
    #: JSON-ready metrics: {"tracking_rmse": {"beta_deg": .., ...}, "detections": [...],
    #: "false_alarms": {"count": .., "per_hour": ..}, ...}
    metrics: dict[str, Any]
    #: which implementation flew the run: "python" (the reference) or "compiled" (numba kernels that
    #: reproduce it to rounding); the CLI records it in results.json ``run_info``
    engine: str = "python"

    def __post_init__(self) -> None:
        env = self.metrics.get("envelope") if isinstance(self.metrics, dict) else None
        if self.status == STATUS_OK and isinstance(env, Mapping) and env.get("left"):
            self.status, self.status_time_s = STATUS_LEFT_ENVELOPE, env.get("t_s")
            self.message = f"left the envelope: {env.get('text', '')}; flown on to the end"
            self.metrics["status"] = STATUS_LEFT_ENVELOPE


class Recorder:
    """Preallocated column store for step records (no per-step Python lists of dicts).

    Parameters
    ----------
    signal_names : sequence of str
        Fixed names of the recorded signals.
    capacity : int
        Expected number of steps; grows by doubling if exceeded.
    """

    def __init__(self, signal_names: Sequence[str], capacity: int) -> None:
        self.names = tuple(signal_names)
        self._index = {n: i for i, n in enumerate(self.names)}
        self._t = np.empty(max(1, capacity))
        self._data = np.empty((max(1, capacity), len(self.names)))
        self.n = 0

    def append_row(self, t_s: float, row: Sequence[float] | np.ndarray) -> None:
        """Append one step given as values in ``signal_names`` order."""
        if self.n == self._t.shape[0]:
            self._t = np.concatenate([self._t, np.empty_like(self._t)])
            self._data = np.concatenate([self._data, np.empty_like(self._data)])
        self._t[self.n] = t_s
        self._data[self.n] = row
        self.n += 1

    def append_block(self, t_s: np.ndarray, rows: np.ndarray) -> None:
        """Append k consecutive steps: ``t_s`` (k,), ``rows`` (k, n_signals) in ``signal_names`` order."""
        k = len(t_s)
        while self.n + k > self._t.shape[0]:
            self._t = np.concatenate([self._t, np.empty_like(self._t)])
            self._data = np.concatenate([self._data, np.empty_like(self._data)])
        self._t[self.n:self.n + k] = t_s
        self._data[self.n:self.n + k] = rows
        self.n += k

    def append(self, t_s: float, values: Mapping[str, float]) -> None:
        """Append one step given as a mapping (slower; missing names are NaN)."""
        row = np.full(len(self.names), np.nan)
        for k, v in values.items():
            row[self._index[k]] = v
        self.append_row(t_s, row)

    @property
    def time_s(self) -> np.ndarray:
        return self._t[: self.n].copy()

    def signals(self) -> dict[str, np.ndarray]:
        data = self._data[: self.n]
        return {n: data[:, i].copy() for i, n in enumerate(self.names)}
