"""Plug-in use: attach a fault-tolerant controller to a JSBSim ``FGFDMExec`` you already run.

For a script or a gym-style environment that owns the simulation loop and loaded ``wvu_yf22``
(:func:`yf22_fdm` makes one, trimmed, the way the runner does; or load it yourself with
``fdm.set_aircraft_path(str(aftc_flight.airframe.AIRCRAFT_DIR))`` before ``load_model("wvu_yf22")``)::

    from aftc_flight.flight.plugin import FTCAutopilot, yf22_fdm
    fdm = yf22_fdm(airspeed_mps=41.0, altitude_m=300.0)
    ap = FTCAutopilot(fdm)                      # active FTC by default; reads the current state
    for k in range(n):
        ap.set_command(mu_deg=20.0)             # bank, alpha, beta, airspeed setpoints (None = hold)
        ap.step()                               # measure -> control -> write fcs/<surface>/cmd-rad, throttle
        fdm.run()                               # the caller steps JSBSim
    ap.events, ap.last.diagnostics              # detections, isolation, failures; per-step diagnostics

The controller sees JSBSim through the same sensor model as the runner (ideal angular accelerations
and no noise unless ``sensors=`` is given). Faults are whatever the caller does to the aircraft (the
FCS properties ``fcs/<surface>/bias-rad``, ``effectiveness``, the clip limits...).
"""

from __future__ import annotations

import math

import numpy as np

from ..airframe.data import GANGED_TO_SURFACES, SURFACES
from ..airframe.jsbsim_plant import PILOT_PROPS
from ..airframe.xmlgen import DESIGN_DT_S
from ..controllers.allocation import AllocatorConfig
from ..controllers.interface import ControlOutput, FlightCommand
from .guidance import OnlinePrefilter
from .onboard import AirframeOnboard
from .plant import JSBSimIO
from .setup import build_controller
from .sensors import SensorModel

__all__ = ["FTCAutopilot", "yf22_fdm"]

D2R = math.pi / 180.0


def yf22_fdm(*, airspeed_mps: float = 41.0, altitude_m: float = 300.0, heading_deg: float = 0.0,
             dt_s: float = DESIGN_DT_S, trim: bool = True):
    """A new ``jsbsim.FGFDMExec`` with the ``wvu_yf22`` aircraft loaded at ``dt_s``, its initial
    conditions set (wings level, engine running) and, with ``trim``, trimmed for level flight: the
    same set-up as a scenario's ``initial`` section. The caller owns and steps it.

    Raises
    ------
    ValueError
        ``dt_s`` out of range, or the trim cannot be reached at this airspeed and altitude.
    """
    io = JSBSimIO.create(dt_s)
    try:
        io.start(float(airspeed_mps), float(altitude_m), math.radians(heading_deg), 0.0, 0.0, bool(trim))
    except RuntimeError as exc:
        raise ValueError(str(exc)) from None
    return io.plant.fdm


class FTCAutopilot:
    """A controller bound to a caller-owned FGFDMExec (see module docstring).

    Parameters
    ----------
    fdm : jsbsim.FGFDMExec
        Loaded with the ``wvu_yf22`` aircraft, initial conditions run (trimmed or not).
    controller : str
        ``active-ftc`` (default), ``ndi``, ``indi`` or ``adaptive-ftc``.
    sensors : SensorModel, optional
        Default: ideal, noise-free (the surface travel the controller assumes is the aircraft's
        clip limits as loaded).
    model_error : dict, optional
        Scenario-style ``model_error`` factors of the onboard model.
    seed : int
        Seed of the default sensor model's random generator (used only when it draws noise).

    ``reset()`` starts again from the FDM's current state (after the caller re-ran its initial
    conditions, or to forget everything the FDI has learned).
    """

    def __init__(self, fdm, controller: str = "active-ftc", *, sensors: SensorModel | None = None,
                 model_error: dict | None = None, seed: int = 0) -> None:
        self._name, self._model_error, self._seed, self._given_sensors = controller, model_error, seed, sensors
        self.io = JSBSimIO.attach(fdm)
        self.dt_s = float(fdm.get_delta_t())
        self.reset()

    def reset(self) -> None:
        """Read the FDM's current state and start the controller, prefilter and events afresh."""
        # the controller owns the surfaces: fold JSBSim's normalised pilot/trim commands into the
        # per-surface commands (what the surfaces are at now, less any bias the caller applied)
        p = self.io.plant
        pos = np.array([p.get(f"fcs/{s}/pos-rad") for s in SURFACES])
        bias = np.array([p.get(f"fcs/{s}/bias-rad") for s in SURFACES])
        for prop in PILOT_PROPS:
            p.set(prop, 0.0)
        p.set_surface_commands(pos - bias)
        self.io._last = p.truth()
        model = AirframeOnboard(**(self._model_error or {}))
        data = model.data
        self.sensors = self._given_sensors or SensorModel(self.dt_s, {}, {}, "ideal",
                                                          np.random.default_rng(self._seed))
        alloc = AllocatorConfig(SURFACES, GANGED_TO_SURFACES, self.io.nominal_min, self.io.nominal_max,
                                np.ones(len(SURFACES)))
        self.controller = build_controller(self._name, model, alloc, self.dt_s, self.sensors, data,
                                           rate_radps=data.rate_limit_dps * D2R)
        truth = self.io.truth()
        self.sensors.reset(truth)
        m0 = self.sensors.measure(truth)
        self.controller.reset(m0, truth.surf_pos_rad, truth.throttle)
        self._x = np.array(truth.x_out_rad, dtype=float)
        self._vt = float(truth.vt_mps)
        self._pf = OnlinePrefilter(self.dt_s, self._x)
        self.events: list = []
        self.last: ControlOutput | None = None

    def set_command(self, *, mu_deg: float | None = None, alpha_deg: float | None = None,
                    beta_deg: float | None = None, vt_mps: float | None = None) -> None:
        """New setpoints (degrees, m/s); None keeps the previous one. They are shaped by the prefilter."""
        for i, v in ((0, beta_deg), (1, alpha_deg), (2, mu_deg)):
            if v is not None:
                if not math.isfinite(v):
                    raise ValueError(f"command must be finite, got {v!r}")
                self._x[i] = v * D2R
        if vt_mps is not None:
            if not (math.isfinite(vt_mps) and vt_mps > 0):
                raise ValueError(f"airspeed command must be a positive number, got {vt_mps!r}")
            self._vt = float(vt_mps)

    def step(self) -> ControlOutput:
        """Read the state, run the controller, write the surface and throttle commands (no fdm.run())."""
        self.io._last = self.io.plant.truth()
        m = self.sensors.measure(self.io.truth())
        xc, xd, xdd = self._pf.step(self._x)
        out = self.controller.step(m, FlightCommand(xc, xd, self._vt, xdd))
        self.io.set_surfaces(np.clip(np.nan_to_num(out.surf_cmd_rad), self.io.nominal_min, self.io.nominal_max))
        self.io.set_throttle(out.throttle_cmd)
        pop = getattr(self.controller, "pop_events", None)
        if pop is not None:
            self.events.extend(pop())
        self.last = out
        return out
