r"""Incremental NDI on the inner loop (Sieberling, Chu & Mulder, JGCD 33(6), 2010), outer loop as NDI.

.. math::
    u = u_0 + B^{+}\left(\dot\omega_d - \dot\omega_0\right)

where :math:`\dot\omega_0` is the measured angular acceleration and :math:`u_0` the surface
positions of the onboard actuator model (4.30) driven by the previous commands, both passed through
the *same* filter (synchronized filtering, Sieberling et al. sec. IV):
the filter delay then acts on both terms alike and the increment stays consistent. When the angular
accelerations come from the ideal sensor (no filter), :math:`u_0` is used unfiltered.

INDI needs only the control-effectiveness part :math:`B` of the onboard model, not :math:`f`, which is
why it is the robust modern baseline: an additive fault on the command path appears in
:math:`\dot\omega_0` but not in :math:`u_0` and is rejected without any FDI. (Measured surface
positions would contain the bias *and* the command would get it again: the bias would be integrated,
so :math:`u_0` is taken from the actuator model, a common INDI variant.) The seed has no INDI.

One implementation: the kernels of :mod:`.indi_kernel` (on the NDI's outer loop and allocation);
:class:`INDIController` is their shell (set-up, ``step`` compiled or, ``engine="python"``, uncompiled).
"""

from __future__ import annotations

import numpy as np

from . import indi_kernel as ik
from .allocation import AllocatorConfig
from .defaults import DEFAULT_GAINS, FlightGains
from .interface import ControlOutput, FlightCommand, Measured, OnboardModel
from .ndi import NDIController


class INDIController(NDIController):
    """INDI inner loop + NDI outer loop.

    Parameters
    ----------
    accel_filter : (omega_n_radps, zeta) or None
        The filter already applied to the measured angular accelerations by the sensor model; the
        surface feedback is filtered identically. None = ideal angular-acceleration sensor.
    actuator : (tau_s, delay_s) or (tau_s, delay_s, rate_radps)
        The onboard actuator model (4.30) that gives u0.

    ``Pi``, ``Si``: the INDI kernel's parameters and state (:mod:`.indi_kernel`).
    """

    name = "indi"

    def __init__(self, model: OnboardModel, alloc: AllocatorConfig, dt_s: float,
                 gains: FlightGains = DEFAULT_GAINS,
                 accel_filter: tuple[float, float] | None = None,
                 actuator: tuple = (0.0424, 0.02), *, engine: str = "compiled") -> None:
        super().__init__(model, alloc, dt_s, gains, engine=engine)
        self.accel_filter = accel_filter
        self.actuator = actuator
        self.Pi, self.Si = ik.indi_buffers(self, np.zeros(len(alloc.surfaces)))

    def reset(self, m: Measured, trim_surf_rad: np.ndarray, trim_throttle: float) -> None:
        super().reset(m, trim_surf_rad, trim_throttle)
        self.Pi, self.Si = ik.indi_buffers(self, np.asarray(trim_surf_rad, dtype=float))

    def step(self, m: Measured, cmd: FlightCommand) -> ControlOutput:
        """u = clip(T v), v the ganged increment on u0 (module docstring), through :func:`.indi_kernel.indi_step`."""
        meas, c = self._arrays(m, cmd)
        self.kernel(ik.indi_step)(self.P, self.S, self.Pi, self.Si, meas, c, self.out)
        return self._output()
