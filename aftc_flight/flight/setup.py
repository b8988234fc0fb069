"""What every YF-22 run is made of, shared by the reference runner (:mod:`.runner`) and the compiled
loop (:mod:`aftc_flight.fast.loop`) so that the two cannot set a run up differently: the step-record
names, the surface limits, the controllers with the plant's defaults, and the set-up of one run
(JSBSim, onboard model, trim, environment, sensor model, controller, fault injector).
"""

from __future__ import annotations

import inspect

import math

import numpy as np

from ..airframe.data import GANGED_TO_SURFACES, SURFACES
from ..controllers import CONTROLLERS
from ..controllers.allocation import AllocatorConfig
from ..controllers.defaults import DEFAULT_FDI
from .faults import FaultInjector, sensor_faults, sensor_links
from .onboard import AirframeOnboard
from .plant import JSBSimIO
from .sensors import FAULT_CHANNELS, SensorModel

__all__ = ["CHANNELS", "SENSOR_FAULT_SIGNALS", "SENSOR_NOISE_STREAM", "signal_names", "surface_limits",
           "sensor_noise_rng", "build_controller", "set_up_run"]

R2D = 180.0 / math.pi
D2R = math.pi / 180.0
CHANNELS = DEFAULT_FDI.channels
T_PINV = np.linalg.pinv(GANGED_TO_SURFACES)
#: step-record name and factor from SI of each sensor fault channel's ``sensor_fault_*`` signal
SENSOR_FAULT_SIGNALS = tuple((c, f"sensor_fault_{c}_" + ("mps" if c == "vt" else "dps" if c in "pqr" else "deg"),
                              1.0 if c == "vt" else R2D) for c in FAULT_CHANNELS)


#: spawn key of the sensor-noise stream (:func:`sensor_noise_rng`)
SENSOR_NOISE_STREAM = 1


def sensor_noise_rng(seed: int) -> np.random.Generator:
    """The sensor model's noise generator for run seed ``seed``: numpy's ``SeedSequence(seed,
    spawn_key=(SENSOR_NOISE_STREAM,))``.

    Each seed gets its own stream (SeedSequence hashes the seed), and the spawn key keeps it apart from
    the faults' streams, which are ``default_rng(seed * 1000 + i)`` for fault ``i``
    (:mod:`aftc_flight.flight.faults`): a plain ``default_rng(seed)`` would be, for seed 0, the very
    stream of fault 0 (its intermittent switching times, dropout draws or noise), and for seed ``s``
    that of run seed 0's fault ``s``. JSBSim's gusts have their own generator
    (:func:`aftc_flight.airframe.jsbsim_plant.turbulence_generator_seed`).
    """
    return np.random.default_rng(np.random.SeedSequence(int(seed), spawn_key=(SENSOR_NOISE_STREAM,)))


def signal_names() -> tuple[str, ...]:
    """Step-record names published by this runner (docs/ARCHITECTURE.md, plus ``*_pilot_deg``)."""
    st = ["alpha_deg", "beta_deg", "mu_deg", "phi_deg", "theta_deg", "psi_deg", "p_dps", "q_dps", "r_dps",
          "vt_mps", "alt_m", "lat_deg", "lon_deg", "n_m", "e_m", "d_m", "gamma_deg", "throttle"]
    names = st + ["true_" + n for n in ("alpha_deg", "beta_deg", "mu_deg", "p_dps", "q_dps", "r_dps")]
    names += ["pdot_dps2", "qdot_dps2", "rdot_dps2"]
    names += ["alpha_cmd_deg", "beta_cmd_deg", "mu_cmd_deg", "vt_cmd_mps", "p_cmd_dps", "q_cmd_dps", "r_cmd_dps"]
    names += ["alpha_pilot_deg", "beta_pilot_deg", "mu_pilot_deg"]
    for s in SURFACES:
        names += [f"surf_cmd_{s}_deg", f"surf_pos_{s}_deg"]
    for c in CHANNELS:
        names += [f"fault_true_{c}_deg", f"fault_est_{c}_deg", f"alarm_{c}", f"failed_{c}"]
    names += [n for _, n, _ in SENSOR_FAULT_SIGNALS]
    return tuple(names)


def surface_limits(scenario, data) -> tuple[np.ndarray, np.ndarray, float | None]:
    """``(u_min, u_max, rate)`` of the six surfaces: the scenario's ``limits`` or the aircraft data's
    (rate None: the data's rate limit)."""
    lim = scenario.limits
    a = lim.aileron_rad if lim.aileron_rad is not None else data.limit_deg["aileron_left"] * D2R
    s = lim.stabilator_rad if lim.stabilator_rad is not None else data.limit_deg["stabilator_left"] * D2R
    r = lim.rudder_rad if lim.rudder_rad is not None else data.limit_deg["rudder_left"] * D2R
    hi = np.array([a, a, s, s, r, r])
    return -hi, hi, lim.rate_radps


def build_controller(name: str, model, alloc: AllocatorConfig, dt_s: float, sensors: SensorModel,
                     data, detector_overrides=None, rate_radps: float | None = None, *, engine: str = "compiled"):
    """Instantiate a controller by name with the plant's documented defaults.

    ``engine`` ("compiled" | "python"): how the controller's kernels run when its ``step`` is called
    ("python": their uncompiled twins); given to every controller whose constructor takes it.
    """
    if name not in CONTROLLERS:
        raise ValueError(f"unknown controller {name!r}; known: {', '.join(CONTROLLERS)}")
    cls = CONTROLLERS[name]
    if name == "active-ftc":
        th = np.array(DEFAULT_FDI.thresholds_rad)
        pers = clear = None
        if detector_overrides is not None:
            for i, c in enumerate(CHANNELS):
                if c in detector_overrides.thresholds:
                    th[i] = detector_overrides.thresholds[c]
            pers, clear = detector_overrides.persistence_s, detector_overrides.clear_fraction
        return cls(model, alloc, dt_s, actuator=(data.actuator_tau_s, data.actuator_delay_s, rate_radps),
                   accel_filter=sensors.accel_filter, thresholds_rad=th, persistence_s=pers,
                   clear_fraction=clear, engine=engine)
    kw = {"engine": engine} if "engine" in inspect.signature(cls).parameters else {}
    if name == "indi":
        return cls(model, alloc, dt_s, accel_filter=sensors.accel_filter,
                   actuator=(data.actuator_tau_s, data.actuator_delay_s, rate_radps), **kw)
    return cls(model, alloc, dt_s, **kw)


def set_up_run(scenario, controller: str, seed: int, dt: float, n_steps: int, fdm=None, *,
               engine: str = "compiled"):
    """JSBSim, onboard model, limits, trim, environment, sensor model, controller and fault injector of
    one run (shared by this runner and the compiled loop, :mod:`aftc_flight.fast.loop`, so the two
    cannot set a run up differently). Raises ``ValueError``/``RuntimeError`` on bad input.

    ``engine`` goes to :func:`build_controller` (``"python"`` for the reference loop of an
    ``engine="python"`` run: the controller's FDI kernels then run uncompiled).

    Returns ``(io, model, data, u_min, u_max, rate, sensors, ctrl, injector)``.
    """
    io = JSBSimIO.attach(fdm) if fdm is not None else JSBSimIO.create(dt)
    model = AirframeOnboard(control_effectiveness=scenario.model_error.control_effectiveness,
                             aero_moments=scenario.model_error.aero_moments,
                             inertia=scenario.model_error.inertia)
    data = model.data
    u_min, u_max, rate = surface_limits(scenario, data)
    rate = rate if rate is not None else data.rate_limit_dps * D2R
    ini = scenario.initial
    io.set_limits(u_min, u_max, rate)  # the adapter keeps them through its IC and trim
    io.start(ini.airspeed_mps, ini.altitude_m, ini.heading_rad, ini.latitude_rad, ini.longitude_rad,
             ini.trim)
    # the run's seed also seeds JSBSim's gust generator (each seed flies its own gust history)
    io.set_environment(scenario.environment.turbulence, scenario.environment.wind_ned_mps, seed)
    rng = sensor_noise_rng(seed)
    sensors = SensorModel(dt, dict(scenario.sensors.noise), dict(scenario.sensors.bias),
                          scenario.sensors.angular_accel, rng, faults=sensor_faults(scenario.faults, seed),
                          links=sensor_links(scenario.faults, seed, dt, n_steps))
    alloc = AllocatorConfig(SURFACES, GANGED_TO_SURFACES, u_min, u_max, np.ones(len(SURFACES)))
    ctrl = build_controller(controller, model, alloc, dt, sensors, data, scenario.detector, rate, engine=engine)
    injector = FaultInjector(scenario.faults, io, dt, n_steps, seed, data, rate)
    return io, model, data, u_min, u_max, rate, sensors, ctrl, injector
