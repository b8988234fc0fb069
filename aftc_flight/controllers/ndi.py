"""Two-loop NDI flight controller (seed section 4.4.1, eqs. (4.22)–(4.27); Snell et al. 1992).

Outer loop: the slow states ``x = [β, α, μ]`` follow their commands with desired rates (4.26) (plus the
command's feed-forward and a PI term in the seed's stabiliser form (3.39), critical damping k₂ = k₁²/4,
READING.md on (3.40)), inverted through g_out (4.25) into body-rate commands (4.27). Inner loop: the
rates follow with the desired angular accelerations (4.24) (plus the feed-forward g_out⁻¹ẍ_c), and the
virtual control ν = ω̇_d − f_in (4.23) is allocated to the surfaces (the seed's ganged g_in⁻¹, or the
reconfigured allocator once a surface is declared failed). An airspeed loop holds V by throttle.

One implementation: the kernels of :mod:`.ndi_kernel` (on the onboard model of :mod:`.onboard_kernel` and
the allocation of :mod:`.alloc_kernel`); :class:`NDIController` sets their arrays up from the
configuration and steps them, compiled or (``engine="python"``) uncompiled. Its subclasses (INDI,
adaptive FTC, active FTC) reuse this set-up and run their own kernels on the same NDI arrays.
"""

from __future__ import annotations

import math

import numpy as np

from .. import jit
from . import ndi_kernel as nk
from .allocation import Allocator, AllocatorConfig
from .defaults import DEFAULT_GAINS, FlightGains
from .interface import ControlOutput, FlightCommand, Measured, OnboardModel
from .layout import N_CMD, N_MEAS, N_OUT, N_SURF, O_SURF, O_THROTTLE, O_WCMD

RAD2DEG = 180.0 / math.pi

ENGINES = ("compiled", "python")


class NDIController:
    """Two-loop NDI: outer [β, α, μ] → [p_c, q_c, r_c] (4.27), inner → virtual control (4.23).

    Parameters
    ----------
    model : OnboardModel
        The onboard model (the airframe's: its tables are what the kernels evaluate).
    alloc : AllocatorConfig
        Surface set, ganging and limits.
    dt_s : float
    gains : FlightGains
    engine : {"compiled", "python"}
        How :meth:`step` runs the kernels: compiled, or their uncompiled twins (same source).

    ``P``, ``S`` are the NDI kernel's parameters and state (:mod:`.ndi_kernel`); ``allocator`` is the
    :class:`~.allocation.Allocator` on the same arrays (its ``PA`` and ``SA`` are views of ``P`` and
    ``S``): what it reports (``failed``, ``reconfigured``) is the controller's allocation state.
    """

    name = "ndi"

    def __init__(self, model: OnboardModel, alloc: AllocatorConfig, dt_s: float,
                 gains: FlightGains = DEFAULT_GAINS, *, engine: str = "compiled") -> None:
        if engine not in ENGINES:
            raise ValueError(f"{type(self).__name__}: engine must be 'compiled' or 'python', got {engine!r}")
        self.model = model
        self.dt_s = float(dt_s)
        self.gains = gains
        self.engine = engine
        self.allocator = Allocator(alloc, engine=engine)
        self.diagnostic_names = ("p_cmd_dps", "q_cmd_dps", "r_cmd_dps")
        self.P = nk.ndi_params(model, self.allocator, self.dt_s, gains)
        self.S = nk.ndi_state(0.5)
        self._meas = np.zeros(N_MEAS)
        self._cmd = np.zeros(N_CMD)
        self.out = np.zeros(N_OUT)

    @property
    def S(self) -> np.ndarray:
        """The NDI kernel's state (``ndi_kernel`` layout); assigning it re-points the allocator's views."""
        return self._S

    @S.setter
    def S(self, value: np.ndarray) -> None:
        self._S = value
        self.allocator.SA = value[nk.S_ALLOC:nk.S_ALLOC_END]

    @property
    def P(self) -> np.ndarray:
        """The NDI kernel's parameters; assigning them re-points the allocator's views."""
        return self._P

    @P.setter
    def P(self, value: np.ndarray) -> None:
        self._P = value
        self.allocator.PA = value[nk.P_ALLOC:nk.P_ALLOC_END]

    def kernel(self, fn):
        """``fn`` as this controller's engine runs it (compiled, or :func:`aftc_flight.jit.python`)."""
        return fn if self.engine == "compiled" else jit.python(fn)

    def reset(self, m: Measured, trim_surf_rad: np.ndarray, trim_throttle: float) -> None:
        """Start of a flight: integrators 0, nothing declared failed, the throttle trim."""
        self.S = nk.ndi_state(trim_throttle)

    def _rate(self) -> float | None:
        """Rate limit of the onboard actuator model: third entry of ``self.actuator`` if given."""
        act = getattr(self, "actuator", None) or getattr(self, "_actuator", None)
        return float(act[2]) if act is not None and len(act) > 2 and act[2] is not None else None

    def _arrays(self, m: Measured, cmd: FlightCommand) -> tuple[np.ndarray, np.ndarray]:
        return nk.pack_measured(m, self._meas), nk.pack_command(cmd, self._cmd)

    def _output(self, extra: dict | None = None) -> ControlOutput:
        o = self.out
        p, q, r = (o[O_WCMD:O_WCMD + 3] * RAD2DEG).tolist()
        diag = {"p_cmd_dps": p, "q_cmd_dps": q, "r_cmd_dps": r}
        if extra:
            diag.update(extra)
        return ControlOutput(o[O_SURF:O_SURF + N_SURF].copy(), float(o[O_THROTTLE]), diag)

    # -- reconfiguration of the allocation (the kernel's state) ---------------------------------
    def declare_failed(self, surface: str, position_rad: float | None = None,
                       command_rad: float | None = None) -> None:
        """Take ``surface`` out of the allocation: held at ``position_rad`` as a known offset (or at its
        measured position), commanded to ``command_rad`` (or its last command)."""
        self.allocator.declare_failed(surface, position_rad, command_rad)

    @property
    def failed_surfaces(self) -> tuple[str, ...]:
        """Surfaces the allocation has taken out (declared failed)."""
        return tuple(self.allocator.failed)

    # -- the NDI law ----------------------------------------------------------------------------
    def step(self, m: Measured, cmd: FlightCommand) -> ControlOutput:
        """Seed eqs. (4.23)–(4.27): u = alloc(B, ω̇_d − f_in) (:func:`.ndi_kernel.ndi_step`)."""
        meas, c = self._arrays(m, cmd)
        self.kernel(nk.ndi_step)(self.P, self.S, meas, c, self.out)
        return self._output()
