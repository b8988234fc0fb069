r"""Link faults (``delay``, ``dropout``) on the YF-22's command and measurement links.

A *link* carries one sample per step from a sender to a receiver:

* an **actuator-command link** (fault on ``aileron``/``elevator``/``rudder`` or a single surface): the
  controller's surface command → the surface servo. The surface receives the delayed or
  dropped-and-held command; the controller, its onboard actuator model and the healthy reference
  model of ``fault_true_*`` keep the command as sent (that mismatch is the fault);
* a **measurement link** (fault on ``p q r alpha beta phi theta psi vt``): the sensor's output (after its
  noise, bias and sensor faults) → the controller. The controller sees the delayed or held sample; the
  truth is unchanged. A gyro link also feeds the filtered-gyro angular acceleration (the derivative is
  computed onboard, from the rates the controller receives).

Semantics (the scenario's shape gives the timing and the magnitude; ``s_k = shape(k·Δt)``; the link is
faulted where ``s_k ≠ 0``, as in :class:`aftc_flight.core.modes.LinkFault`):

``delay`` — transport delay of ``s`` seconds, ``n_j = round(s_j/Δt)`` whole steps, fixed at the
send time of each sample: sample *j* arrives at step ``j + n_j``, and the receiver uses the newest
sample (highest send index) that has arrived,

.. math:: \mathrm{src}_k = \max\{\, j \le k : j + n_j \le k \,\},

(the first sample when none has arrived yet). With a constant delay this is exactly
:class:`~aftc_flight.core.modes.LinkFault` (the sample sent ``n`` steps earlier) once the line has
filled; **departure, documented**: in the first ``n`` steps after the onset the receiver *holds* the
last sample received before the onset (nothing sent after the onset has arrived yet), where the core
class replays the samples of the ``n`` steps before the onset a second time, which a transport
delay cannot do. When the delay ends the newest sample arrives at once and the samples still in
flight are discarded (older than what the receiver holds). A time-varying shape is a time-varying
delay.

``dropout`` — each sample is lost with probability ``s_k`` (the shape's amplitude is the probability,
0..1), the receiver holds the last sample it received; the first sample of the run always gets
through. One uniform draw per step from the fault's own ``numpy.random.Generator`` whether the link is
faulted or not (the stream does not depend on the window, as in the core class): for a constant
probability this is :class:`~aftc_flight.core.modes.LinkFault` draw for draw.

Several link faults on one link act in list order (the output of the first is the input of the
second): the source indices compose, ``src = src₁[src₂]``. A ganged channel (``rudder``) is one command
path to both surfaces: one draw per step drops both rudder commands together.

The receiver knows how old what it holds is (a sensor bus stamps its samples): :meth:`LinkBank.age_steps`
gives it, and the sensor model passes the gyro samples' ages to the controller
(``Measured.omega_age_s``). A surface servo sends nothing back but its position, so a command link's
age reaches no one.

Everything data-independent is precomputed: per link, the index of the sent sample the receiver holds
at each step (a pure function of the shapes and the draws), so the per-step work is one history write
and one indexed read per faulted link.

The seed (2018 dissertation) names these causes — "interruptions in communication between the
actuator/sensor and the control unit" and "denial of service for a period of time due to processor
speed and network bandwidth" (ch. 1, Fig. 1.1 list; again in sec. 4.5 among the actuator faults its
compensation is said to remove) — but models every fault as an additive signal ((3.1)–(3.2)) and gives
no equation for a delay or a dropout; nothing here is one of its equations. Flying them tests the
claim: the NNAS sees the mismatch as an actuator fault, and its additive compensation of a delayed or
held command is itself late (see the realistic link-fault scenarios' measured comments).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

LINK_MODES = ("delay", "dropout")


def delay_source(delay_s: np.ndarray, dt_s: float) -> np.ndarray:
    r"""Index of the sample the receiver holds at each step under a transport delay (pure).

    Parameters
    ----------
    delay_s : ndarray (N,)
        Delay of the sample sent at each step, s (0 where the link is healthy). Must be finite, ≥ 0.
    dt_s : float
        Step.

    Returns
    -------
    ndarray of int64 (N,)
        :math:`\mathrm{src}_k = \max\{j \le k : j + \mathrm{round}(d_j/\Delta t) \le k\}` (0 when empty).
    """
    d = np.asarray(delay_s, dtype=float)
    if d.ndim != 1:
        raise ValueError("delay_source: delay_s must be 1-D")
    if not np.all(np.isfinite(d)) or np.any(d < 0):
        raise ValueError("delay_source: the delay must be finite and >= 0 s")
    n = d.size
    j = np.arange(n)
    arrive = j + np.rint(d / dt_s).astype(np.int64)
    newest = np.full(n, -1, dtype=np.int64)
    ok = arrive < n
    np.maximum.at(newest, arrive[ok], j[ok])
    src = np.maximum.accumulate(newest)
    src[src < 0] = 0
    return src


def dropout_source(probability: np.ndarray, draws: np.ndarray) -> np.ndarray:
    """Index of the sample the receiver holds at each step under dropout (pure).

    Parameters
    ----------
    probability : ndarray (N,)
        Loss probability per step, in [0, 1] (0 where the link is healthy).
    draws : ndarray (N,)
        Uniform [0, 1) draws, one per step; sample *k* is lost when ``draws[k] < probability[k]``.

    Returns
    -------
    ndarray of int64 (N,)
        The last step ≤ k whose sample got through (the first sample always does).
    """
    p = np.asarray(probability, dtype=float)
    u = np.asarray(draws, dtype=float)
    if p.shape != u.shape or p.ndim != 1:
        raise ValueError("dropout_source: probability and draws must be 1-D of the same length")
    if not np.all((p >= 0.0) & (p <= 1.0)):
        raise ValueError("dropout_source: the probability must be in [0, 1]")
    lost = u < p
    if lost.size:
        lost[0] = False
    k = np.arange(p.size, dtype=np.int64)
    return np.maximum.accumulate(np.where(lost, 0, k))


def compose_sources(first: np.ndarray, second: np.ndarray) -> np.ndarray:
    """Source index of two links in series (``first`` then ``second``): ``first[second]``."""
    return np.asarray(first)[np.asarray(second)]


def link_source(mode: str, values: np.ndarray, dt_s: float, draws: np.ndarray | None = None) -> np.ndarray:
    """Source index of one link fault from its shape values at the step times (module docstring);
    ``draws`` (one uniform per step) are needed by ``dropout`` only."""
    if mode not in LINK_MODES:
        raise ValueError(f"unknown link fault mode {mode!r}; known: {', '.join(LINK_MODES)}")
    v = np.asarray(values, dtype=float)
    if mode == "delay":
        return delay_source(v, dt_s)
    if draws is None:
        raise ValueError("dropout: needs the uniform draws (one per step)")
    return dropout_source(v, draws)


@dataclass
class _LinkFault:
    label: str
    channel: str
    mode: str
    columns: tuple[int, ...]
    values: np.ndarray  # shape value at each step (s or probability), 0 = healthy
    src: np.ndarray     # its own source index per step
    draws: np.ndarray | None = None  # dropout: one uniform per step (the fault's own generator)
    runtime: bool = False
    onset_k: int = 0
    end_k: int = 0      # first healthy step after the window (n when it never ends)
    on: bool = field(default=False, repr=False)


class LinkBank:
    """The link faults of one group of links (the six surface commands, or the sensor channels).

    Only the links with a fault keep a history (plain Python lists: a few list operations per linked
    column and step); the others pass their sample through untouched.

    Parameters
    ----------
    columns : sequence of str
        Name of each link (a surface, or a sensor channel).
    n_steps : int
        Steps of the run (the sample index runs 0..n_steps).
    dt_s : float
    """

    def __init__(self, columns, n_steps: int, dt_s: float) -> None:
        if not (dt_s > 0 and math.isfinite(dt_s)):
            raise ValueError(f"LinkBank: dt_s must be > 0, got {dt_s!r}")
        self.columns = tuple(columns)
        self.n = int(n_steps) + 1
        self.dt_s = float(dt_s)
        self.faults: list[_LinkFault] = []
        self._hist: dict[int, list[float]] = {}    # linked column -> sent sample per step
        self._src: dict[int, list[int]] = {}       # linked column -> source index per step
        self._act: dict[int, list[bool]] = {}      # linked column -> a fault window covers the step
        self.linked: tuple[int, ...] = ()  # columns with at least one link fault

    def __bool__(self) -> bool:
        return bool(self.faults)

    def add(self, channel: str, mode: str, columns, values: np.ndarray, rng: np.random.Generator, *,
            label: str, runtime: bool = False, prime: tuple[int, object] | None = None) -> None:
        """Add a link fault on ``columns`` (indices) with its shape ``values`` at the n step times.

        ``prime = (k, sample)``: the fault is added mid-run before step ``k`` is sent; a column that
        had no history yet gets ``sample`` (the last value it sent) for steps ``0..k-1``.
        """
        v = np.asarray(values, dtype=float)
        if v.shape != (self.n,):
            raise ValueError(f"{label}: expected {self.n} shape values, got {v.shape}")
        if not np.all(np.isfinite(v)):
            raise ValueError(f"{label}: non-finite {mode} magnitude")
        if mode == "delay" and np.any(v < 0):
            raise ValueError(f"{label}: a delay must be >= 0 s, got {float(v.min()):g} s")
        if mode == "dropout" and np.any((v < 0) | (v > 1)):
            raise ValueError(f"{label}: a dropout probability must be in [0, 1]")
        cols = tuple(int(c) for c in columns)
        if not cols or any(not 0 <= c < len(self.columns) for c in cols):
            raise ValueError(f"{label}: columns must be in 0..{len(self.columns) - 1}, got {cols}")
        nz = np.flatnonzero(v)
        onset = int(nz[0]) if nz.size else self.n
        end = int(nz[-1]) + 1 if nz.size else self.n
        draws = rng.random(self.n) if mode == "dropout" else None
        for c in cols:
            if c not in self._hist:
                h = [0.0] * self.n
                if prime is not None and prime[0] > 0:
                    x = float(prime[1][c])
                    h[:min(prime[0], self.n)] = [x] * min(prime[0], self.n)
                self._hist[c] = h
        self.faults.append(_LinkFault(label, channel, mode, cols, v,
                                      link_source(mode, v, self.dt_s, draws), draws, runtime, onset, end))
        self._rebuild()

    def clear_runtime(self, k: int, channel: str | None = None) -> list[str]:
        """End the run-time link faults (on ``channel``; all when None) from step ``k`` on; returns the
        channels cleared. The past is unchanged (the source indices of steps < k do not depend on
        later shape values)."""
        gone = []
        for f in self.faults:
            if f.runtime and (channel is None or f.channel == channel) and f.end_k > k:
                v = f.values.copy()
                v[k:] = 0.0
                f.values = v
                f.end_k = max(k, f.onset_k)
                f.src = link_source(f.mode, v, self.dt_s, f.draws)
                gone.append(f.channel)
        if gone:
            self._rebuild()
        return gone

    def _rebuild(self) -> None:
        self.linked = tuple(sorted({c for f in self.faults for c in f.columns}))
        src: dict[int, np.ndarray] = {c: np.arange(self.n, dtype=np.int64) for c in self.linked}
        act: dict[int, np.ndarray] = {c: np.zeros(self.n, dtype=bool) for c in self.linked}
        for f in self.faults:
            for c in f.columns:
                src[c] = compose_sources(src[c], f.src)
                act[c] |= f.values != 0.0
        self._src = {c: a.tolist() for c, a in src.items()}
        self._act = {c: a.tolist() for c, a in act.items()}

    def source(self) -> np.ndarray:
        """(N, n_columns) index of the sent sample each link delivers at each step (a new array)."""
        out = np.tile(np.arange(self.n, dtype=np.int64)[:, None], (1, len(self.columns)))
        for c, s in self._src.items():
            out[:, c] = s
        return out

    def active(self, k: int) -> list[int]:
        """The linked columns whose link-fault window covers step ``k``."""
        k = min(k, self.n - 1)
        return [c for c in self.linked if self._act[c][k]]

    def transmit(self, k: int, sample: np.ndarray) -> np.ndarray:
        """Send this step's ``sample`` (one value per column) and return what the receivers get."""
        k = min(k, self.n - 1)
        out = sample.tolist() if type(sample) is np.ndarray else [float(x) for x in sample]
        for c in self.linked:
            h = self._hist[c]
            h[k] = out[c]
            out[c] = h[self._src[c][k]]
        return np.array(out)

    def age_steps(self, k: int, col: int) -> int:
        """How many steps old the sample that column ``col``'s receiver holds at step ``k`` is (0: this
        step's; 0 for a column without link faults)."""
        src = self._src.get(col)
        if src is None:
            return 0
        k = min(k, self.n - 1)
        return k - src[k]

    def transmit_value(self, k: int, col: int, value: float) -> float:
        """Send one column's sample at step ``k`` (it must be linked) and return what its receiver gets."""
        k = min(k, self.n - 1)
        h = self._hist[col]
        h[k] = value
        return h[self._src[col][k]]

    def events(self, k: int) -> list[tuple[str, str, str]]:
        """``(kind, label, channel)`` for the link-fault windows that open (``fault_onset``) or close
        (``fault_end``) at step ``k``."""
        out = []
        for f in self.faults:
            now = f.onset_k <= k < f.end_k
            if now and not f.on:
                f.on = True
                out.append(("fault_onset", f.label, f.channel))
            elif not now and f.on:
                f.on = False
                out.append(("fault_end", f.label, f.channel))
        return out
