"""Fault analyzer, seed Algorithm 1 (sec. 5.4.3), generalised to any plant.

The seed gives analytical compensation 0.2 s; if 0.1 pu or more of the fault remains, it switches a
redundant actuator in. Its pseudo-code (``while ||M(t) - u(t)|| >= 0.1 pu: t_f += 0.01 ...``) is
garbled; its intent is implemented here.

Remaining fault (from measurable signals)
-----------------------------------------
For an actuator channel with nominal (fault-free) demand ``u_nom``, commanded input
``u_cmd = u_nom - M`` and effective input ``û = g(x)⁻¹(ẋ - f(x))`` inferred from the measured state
derivative (3.33), the remaining fault is

.. math:: \\rho = \\hat u - u_{nom} = (u_{cmd} + f_a) - u_{nom} = f_a - M,

what compensation has not cancelled (see :func:`remaining_fault`). A compensable bias gives
``ρ -> 0`` once M has converged; a stuck, floating or hard-over surface, or a compensation that the
actuator limits clip, leaves ``|ρ|`` large as soon as the demand moves away from what the surface does.

Rule
----
A channel is *suspected* while its detector alarm is on and ``|ρ| >= tolerance``; when suspicion has
held continuously for ``confirmation_s`` (seed: 0.2 s, tolerance 0.1 pu), the channel is declared
failed, the plant's ``on_failure(channel, t_s)`` callback is called once (switch a redundant actuator
in, or remove the channel from control allocation), and the declaration stays until :meth:`reset`:
it never flaps. The timer restarts whenever suspicion drops (a transient during convergence is not a
failure).

One implementation: :func:`analyzer_step`, a numba kernel over named parameters and state
(:class:`AnalyzerParams`, :class:`AnalyzerState`: ``NamedTuple`` views of one flat float64 buffer
each). :class:`FaultAnalyzer` is the Python shell (records, the ``on_failure`` callback, snapshots)
that calls it, compiled or, with ``engine="python"``, as its uncompiled twin; the compiled active FTC
and the PEMFC run kernel call it on their own buffers.
"""

from __future__ import annotations

import numbers
import math
from dataclasses import dataclass
from typing import Callable, NamedTuple, Sequence

import numpy as np

from .. import jit
from ..jit import kernel
from .detection import positive_per_channel

__all__ = ["FailureRecord", "FaultAnalyzer", "remaining_fault", "AnalyzerParams", "AnalyzerState",
           "analyzer_step", "analyzer_params_view", "analyzer_state_view"]


class AnalyzerParams(NamedTuple):
    """Parameters (views of one flat float64 buffer of ``n + 1``, in this order)."""

    tolerance: np.ndarray  #: (n,) ``|ρ|`` at or above which the fault is not cancelled
    need: np.ndarray       #: (1,) suspicion must hold for more than this many samples (``ceil(confirmation/dt)``)


class AnalyzerState(NamedTuple):
    """State (views of one flat float64 buffer of ``3 n``, in this order)."""

    count: np.ndarray   #: (n,) samples of continuous suspicion (whole numbers)
    since: np.ndarray   #: (n,) first sample time of that suspicion
    failed: np.ndarray  #: (n,) 1.0 once declared failed (for good)


@kernel
def analyzer_params_view(buf, n):
    """:class:`AnalyzerParams` of views of ``buf`` (``n + 1``)."""
    return AnalyzerParams(buf[0:n], buf[n:n + 1])


@kernel
def analyzer_state_view(buf, n):
    """:class:`AnalyzerState` of views of ``buf`` (``3 n``)."""
    return AnalyzerState(buf[0:n], buf[n:2 * n], buf[2 * n:3 * n])


@kernel(_nrt=False)
def analyzer_step(par, st, t_s, alarms, rho, declared_out):
    """One sample of seed Algorithm 1 (sec. 5.4.3), generalised (module docstring).

    A channel not yet failed is suspected while ``alarms[i] != 0`` and ``|ρ_i| >= tolerance``; when
    suspicion has held for more than ``need`` samples it is declared failed, once, for good:
    ``declared_out[i]`` = 1.0 for the channels declared at this sample (else 0.0), ``st.since[i]`` the
    start of suspicion. Returns 0, or ``i + 1`` for a non-finite ρ on a channel not yet failed
    (channels before ``i`` are updated; the shell raises ValueError).
    """
    n = rho.shape[0]
    for i in range(n):
        declared_out[i] = 0.0
    for i in range(n):
        if st.failed[i] != 0.0:
            continue
        r = rho[i]
        if not math.isfinite(r):
            return i + 1
        if alarms[i] != 0.0 and abs(r) >= par.tolerance[i]:
            if st.count[i] == 0.0:
                st.since[i] = t_s
            st.count[i] += 1.0
            if st.count[i] > par.need[0]:  # held for confirmation_s after the first sample
                st.failed[i] = 1.0
                declared_out[i] = 1.0
        else:
            st.count[i] = 0.0
    return 0


@kernel
def analyzer_step_flat(pbuf, sbuf, t_s, alarms, rho, declared_out):
    """:func:`analyzer_step` on flat buffers (one array each across the Python boundary)."""
    n = rho.shape[0]
    return analyzer_step(analyzer_params_view(pbuf, n), analyzer_state_view(sbuf, n), t_s, alarms, rho,
                         declared_out)


def remaining_fault(u_effective, u_nominal) -> np.ndarray:
    """Remaining fault ``ρ = û - u_nom`` (see module docstring)."""
    ue = np.asarray(u_effective, dtype=float).reshape(-1)
    un = np.asarray(u_nominal, dtype=float).reshape(-1)
    if ue.shape != un.shape:
        raise ValueError(f"remaining_fault: {ue.shape[0]} effective inputs, {un.shape[0]} nominal")
    return ue - un


@dataclass(frozen=True)
class FailureRecord:
    """A failure declaration."""

    channel: int
    name: str
    t_s: float
    suspected_since_s: float


class FaultAnalyzer:
    """Declares failures that compensation cannot cancel (seed Algorithm 1, generalised).

    Parameters
    ----------
    tolerance : float or sequence of float
        ``|ρ|`` at or above which compensation has not fixed the fault, channel units (seed 0.1 pu).
    confirmation_s : float
        Time suspicion must hold before a failure is declared (seed 0.2 s).
    dt_s : float
        Sample time of :meth:`step`.
    on_failure : callable(channel: int, t_s: float), optional
        Plant-supplied reconfiguration, called once per declared channel.
    names : sequence of str, optional
        Channel names.
    n_channels : int, optional
        Needed when ``tolerance`` is a scalar and ``names`` is not given (default 1).
    engine : {"compiled", "python"}
        Run :func:`analyzer_step` compiled (default) or as its uncompiled twin (nothing is compiled).
    """

    def __init__(self, tolerance, confirmation_s: float, dt_s: float,
                 on_failure: Callable[[int, float], None] | None = None, *,
                 names: Sequence[str] | None = None, n_channels: int | None = None,
                 engine: str = "compiled") -> None:
        if engine not in ("compiled", "python"):
            raise ValueError(f"FaultAnalyzer: engine must be 'compiled' or 'python', got {engine!r}")
        tol = positive_per_channel(tolerance, names, n_channels, "FaultAnalyzer", "tolerance")
        nc = tol.shape[0]
        for nm, v in (("confirmation_s", confirmation_s), ("dt_s", dt_s)):
            if not ((isinstance(v, numbers.Real) and not isinstance(v, bool)) and math.isfinite(v) and v >= 0):
                raise ValueError(f"FaultAnalyzer: {nm} must be a finite number >= 0, got {v!r}")
        if dt_s <= 0:
            raise ValueError(f"FaultAnalyzer: dt_s must be > 0, got {dt_s!r}")
        if on_failure is not None and not callable(on_failure):
            raise ValueError("FaultAnalyzer: on_failure must be callable")
        self.n_channels = nc
        self.tolerance = tol
        self.confirmation_s = float(confirmation_s)
        self.dt_s = float(dt_s)
        self.on_failure = on_failure
        self.names = tuple(names) if names is not None else tuple(str(i) for i in range(nc))
        self._need = max(1, int(math.ceil(self.confirmation_s / self.dt_s - 1e-9)))
        self.engine = engine
        self.params_buffer = np.zeros(nc + 1)
        self.state_buffer = np.zeros(3 * nc)
        self.params = jit.python(analyzer_params_view)(self.params_buffer, nc)
        self.state = jit.python(analyzer_state_view)(self.state_buffer, nc)
        self.params.tolerance[:] = tol
        self.params.need[0] = float(self._need)
        self._step = analyzer_step_flat if engine == "compiled" else jit.python(analyzer_step)
        self._declared = np.zeros(nc)
        self.reset()

    def reset(self) -> None:
        """Forget every suspicion and declaration."""
        st = self.state
        st.count[:] = 0.0
        st.since[:] = math.nan
        st.failed[:] = 0.0
        self._records: list[FailureRecord] = []

    def step(self, t_s: float, alarms, remaining) -> np.ndarray:
        """Update with the detector alarms and the remaining fault ρ; returns the failed flags.

        ``on_failure(channel, t_s)`` is called for each channel declared at this sample, in channel order.
        """
        t_s = float(t_s)
        al = np.array(alarms, dtype=bool).reshape(-1).astype(float)
        rho = np.array(remaining, dtype=float).reshape(-1)
        if al.shape[0] != self.n_channels or rho.shape[0] != self.n_channels:
            raise ValueError(f"FaultAnalyzer.step: expected {self.n_channels} alarms and remaining faults")
        dec = self._declared
        if self.engine == "compiled":
            err = self._step(self.params_buffer, self.state_buffer, t_s, al, rho, dec)
        else:
            err = self._step(self.params, self.state, t_s, al, rho, dec)
        if dec.any():
            for i in np.flatnonzero(dec[:err - 1] if err else dec).tolist():
                self._records.append(FailureRecord(i, self.names[i], t_s, float(self.state.since[i])))
                if self.on_failure is not None:
                    self.on_failure(i, t_s)
        if err:
            raise ValueError(f"FaultAnalyzer.step: non-finite remaining fault on {self.names[err - 1]!r}")
        return self.state.failed != 0.0

    def snapshot(self) -> tuple:
        """Immutable copy of the state (for replays): ``(counts, suspected since, failed, records)``."""
        st = self.state
        return (tuple(int(c) for c in st.count), tuple(float(v) for v in st.since),
                tuple(bool(f) for f in st.failed), tuple(self._records))

    def restore(self, snap: tuple) -> None:
        """Restore a state from :meth:`snapshot` (the callback is not re-run)."""
        c, s, f, r = snap
        if len(c) != self.n_channels:
            raise ValueError("FaultAnalyzer.restore: snapshot does not match this analyzer")
        st = self.state
        st.count[:] = c
        st.since[:] = s
        st.failed[:] = [1.0 if v else 0.0 for v in f]
        self._records = list(r)

    @property
    def failed(self) -> np.ndarray:
        """Declared-failed flag per channel."""
        return self.state.failed != 0.0

    @property
    def records(self) -> list[FailureRecord]:
        """Failure declarations in order."""
        return list(self._records)
