"""A researcher's own YF-22 controller, outside the package: registered through the entry point
``my-ndi = my_controllers:DampedNDI`` of the group ``aftc_flight.controllers`` (the test writes the
distribution metadata that declares it)."""

from __future__ import annotations

import numpy as np

from aftc_flight.controllers import ControlOutput, NDIController


class DampedNDI(NDIController):
    """The NDI with its surface commands passed through a first-order smoother (time constant 20 ms)."""

    def __init__(self, model, alloc, dt_s):
        super().__init__(model, alloc, dt_s)
        self._a = dt_s / (0.02 + dt_s)
        self._u = None

    def reset(self, measured, trim_surf_rad, trim_throttle):
        super().reset(measured, trim_surf_rad, trim_throttle)
        self._u = np.array(trim_surf_rad, dtype=float)

    def step(self, measured, command):
        out = super().step(measured, command)
        self._u = self._u + self._a * (np.asarray(out.surf_cmd_rad) - self._u)
        return ControlOutput(self._u.copy(), out.throttle_cmd, {**out.diagnostics, "smoothed": 1.0})
