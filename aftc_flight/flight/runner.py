"""The YF-22 plant runner: scenario × controller → :class:`~aftc_flight.runtime.RunResult`.

``run(scenario, controller, *, seed, sinks=(), should_stop=lambda: False, progress=None)``
(the contract of :mod:`aftc_flight.plants`). Per JSBSim step (fixed dt):

1. read the truth from JSBSim, 2. sensor model → measured, 3. guidance → command,
4. controller → surface commands, 5. scripted / run-time faults → JSBSim FCS properties,
6. record the step (names of docs/ARCHITECTURE.md) and publish it to the sinks, 7. ``FGFDMExec.run()``.

Every controller publishes the same names: for those without FDI (ndi, indi, adaptive-ftc)
``fault_est_*``, ``alarm_*`` and ``failed_*`` are 0 and ``RunMeta.fdi_channels`` is empty;
``fault_true_*`` is always the truth (the deflection error the injected faults cause, in the seed's
channel units). Tracking RMSE is against ``*_cmd_deg``, the shaped command the controller received.

Sensor faults (scenario and run-time, on ``p q r alpha beta phi theta psi vt``) act through the sensor
model: the controller sees the corrupted measurement, the truth is untouched; ``sensor_fault_<ch>_<unit>``
(``_dps`` for p, q, r, ``_mps`` for vt, ``_deg`` otherwise) records what they add to the measurement (0
without one). ``RunMeta.extra["runtime_sensor_channels"]`` tells sinks (MAVLink) which sensor channels a
run-time injection may address. Run-time ``delay`` (magnitude in s) and ``dropout`` (probability)
injections (:class:`~aftc_flight.runtime.InjectedFault`) are flown on actuator and sensor channels.

Link faults (``delay`` in s, ``dropout`` probability; :mod:`aftc_flight.flight.links`): on an actuator
channel the surfaces receive the delayed / dropped-and-held command (``surf_cmd_*`` stays the command
the controller sent, ``fault_true_*`` is the deflection error the link causes); on a sensor channel the
controller receives the delayed / held measurement (recorded in the measured signals and
``sensor_fault_*``; the truth is unchanged). :func:`check_scenario` (the CLI's pre-flight hook) refuses
only link shapes that would fly silently wrong (a delay shorter than half a step throughout, a negative
delay, a dropout probability outside [0, 1]); ``run`` returns an ``error`` result for them.

Never raises for a diverged run: NaN/Inf, |α| > 45°, |β| > 45°, or a body rate above 500°/s gives
status ``diverged`` (the message names the signal that tripped); altitude below 5 m gives ``crashed``;
results up to then are kept. A flight that leaves the aircraft data's validity (α, β, airspeed,
altitude beyond the limits of ``aircraft/wvu_yf22/yf22_data.json`` for 0.5 s within 2 s) is flown on
and ends ``left_envelope`` (:mod:`aftc_flight.flight.envelope`), judged on the step record by both
loops alike (the metrics, from which :class:`~aftc_flight.runtime.RunResult` sets the status).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Any, Callable, Sequence

import numpy as np

from ..airframe.data import SURFACES
from ..controllers import CONTROLLERS
from ..controllers.defaults import DEFAULT_FDI
from ..runtime import (STATUS_CRASHED, STATUS_DIVERGED, STATUS_ERROR, STATUS_INTERRUPTED, STATUS_OK,
                       Event, Recorder, RunMeta, RunResult)
from . import envelope as _envelope
from .faults import FaultInjector, unsupported_faults
from .guidance import build_plan
from .metrics import flight_metrics
from .plant import JSBSimIO
from .sensors import FAULT_CHANNELS, SensorModel
from .setup import CHANNELS, D2R, R2D, SENSOR_FAULT_SIGNALS, T_PINV, set_up_run, signal_names, surface_limits

def check_scenario(scenario) -> list[tuple[tuple, str]]:
    """What this runner cannot fly, as ``[(model path, message)]`` (the CLI's pre-flight hook): a link
    fault whose shape would fly silently wrong (:func:`~aftc_flight.flight.faults.link_magnitude_issue`),
    and an initial condition JSBSim cannot trim (with ``initial.trim``: the trim is tried on a fresh
    plant at the scenario's step and surface limits, a few ms; the scenario's own validation already
    refuses conditions clearly outside the envelope, :mod:`aftc_flight.scenario.envelope`, and this
    settles the edges). Actuator, sensor and link faults are flown."""
    dt = float(scenario.dt_s)
    issues = [(("faults", i, "shape"), msg) for i, msg in
              unsupported_faults(scenario.faults, dt, int(round(scenario.duration_s / dt)), scenario.seed)]
    msg = trim_issue(scenario)
    if msg is not None:
        issues.append((("initial", "airspeed_mps"), msg))
    return issues


def trim_issue(scenario) -> str | None:
    """Why the run's set-up (JSBSim plant, limits, initial condition, trim) would fail, or None."""
    ini = scenario.initial
    if not ini.trim:
        return None
    try:
        io = JSBSimIO.create(float(scenario.dt_s))
    except ValueError as e:
        return str(e).splitlines()[0]
    try:
        from ..airframe.data import load_airframe_data

        data = load_airframe_data()
        u_min, u_max, rate = surface_limits(scenario, data)
        io.set_limits(u_min, u_max, rate if rate is not None else data.rate_limit_dps * D2R)
        io.start(ini.airspeed_mps, ini.altitude_m, ini.heading_rad, ini.latitude_rad, ini.longitude_rad, True)
    except (ValueError, RuntimeError) as e:
        return f"the run would not start: {str(e).splitlines()[0]}"
    finally:
        io.plant.close()
    return None


@dataclass
class _Loop:
    io: JSBSimIO
    ctrl: Any
    sensors: SensorModel
    plan: Any
    faults: FaultInjector


#: ``engine`` values of :func:`run`
ENGINES = ("auto", "compiled", "python")


def _python_controller(controller: str) -> bool:
    """Whether the compiled loop flies ``controller``'s Python class between its compiled halves (the
    controllers without a kernel: indi, adaptive-ftc) rather than a kernel (ndi, active-ftc)."""
    from ..fast import loop as fast_loop
    return controller not in fast_loop.COMPILED_CONTROLLERS


def compiled_fallback_reason(scenario, controller: str, sinks: Sequence = ()) -> str | None:
    """Why the compiled loop (:mod:`aftc_flight.fast.loop`) would not fly this run (None: it does).
    Controllers without a kernel fly their Python class inside it (``RunMeta.extra["controller_engine"]``)."""
    from .. import jit

    if jit.UNAVAILABLE:
        return jit.UNAVAILABLE
    try:
        from ..fast import loop as fast_loop
    except ImportError as exc:  # numba broken: the reference flies
        return f"compiled loop unavailable ({exc})"
    return fast_loop.covers(scenario, controller, sinks, python_controller=_python_controller(controller))


def run(scenario, controller: str, *, seed: int | None = None, sinks: Sequence = (),
        should_stop: Callable[[], bool] = lambda: False, progress: Callable[[float], None] | None = None,
        fdm=None, engine: str = "auto") -> RunResult:
    """Fly ``scenario`` with ``controller`` (see module docstring). ``fdm``: an optional caller-owned
    FGFDMExec already loaded with the wvu_yf22 model (plug-in use).

    ``engine``: ``"auto"`` or ``"compiled"`` fly through the compiled loop
    (:func:`aftc_flight.fast.loop.run`, the same numbers to rounding, ``RunResult.engine ==
    "compiled"``) whenever :func:`aftc_flight.fast.loop.covers` accepts the run, else through this
    reference loop, with the reason in ``RunMeta.extra["engine_fallback"]``; ``"python"`` always
    flies this loop, with the controller's kernels uncompiled (:func:`aftc_flight.jit.python`: nothing is
    compiled for the controller; the fallback of ``"auto"`` keeps them compiled).
    """
    if engine not in ENGINES:
        raise ValueError(f"engine must be one of {', '.join(ENGINES)}, got {engine!r}")
    fallback = None
    if engine != "python":
        fallback = compiled_fallback_reason(scenario, controller, sinks)
        if fallback is None:
            from ..fast import loop as fast_loop
            return fast_loop.run(scenario, controller, seed=seed, sinks=sinks, should_stop=should_stop,
                                 progress=progress, fdm=fdm, python_controller=_python_controller(controller))
    wall0 = time.perf_counter()
    seed = scenario.seed if seed is None else int(seed)
    dt = float(scenario.dt_s)
    n_steps = int(round(scenario.duration_s / dt))
    names = signal_names()
    rec = Recorder(names, n_steps + 1)
    events: list[Event] = []

    def fail(msg: str) -> RunResult:
        return RunResult(scenario.name, "yf22", controller, STATUS_ERROR, 0.0, msg, 0.0,
                         time.perf_counter() - wall0, np.zeros(0), {n: np.zeros(0) for n in names}, [], {})

    if controller not in CONTROLLERS:
        return fail(f"unknown controller {controller!r}; known: {', '.join(CONTROLLERS)}")
    refused = unsupported_faults(scenario.faults, dt, n_steps, seed)
    if refused:
        return fail(f"faults[{refused[0][0]}]: {refused[0][1]}")
    try:
        io, model, data, u_min, u_max, rate, sensors, ctrl, injector = set_up_run(
            scenario, controller, seed, dt, n_steps, fdm,  # the controllers' kernels uncompiled too
            engine="python" if engine == "python" else "compiled")
    except (ValueError, RuntimeError) as e:
        return fail(str(e).splitlines()[0])

    truth0 = io.truth()
    sensors.reset(truth0)
    m0 = sensors.measure(truth0)
    trim_surf = truth0.surf_pos_rad.copy()
    trim = {"alpha_deg": truth0.x_out_rad[1] * R2D, "beta_deg": 0.0, "mu_deg": 0.0,
            "vt_mps": truth0.vt_mps}

    def profile(sig, t, trim_value):
        if sig not in scenario.commands:
            return np.full(np.shape(t), trim_value)
        return scenario.command_values(sig, t, trim_value)

    plan = build_plan(profile, scenario.duration_s, dt, trim)
    ctrl.reset(m0, trim_surf, truth0.throttle)
    thresholds_deg = {c: float(getattr(ctrl, "thresholds_rad", DEFAULT_FDI.thresholds_rad)[i] * R2D)
                      for i, c in enumerate(CHANNELS)}
    meta = RunMeta(scenario.name, "yf22", controller, dt, float(scenario.duration_s), names,
                   fdi_channels=CHANNELS if controller == "active-ftc" else (),
                   thresholds=thresholds_deg if controller == "active-ftc" else {},
                   extra={"seed": seed, "controller_class": type(ctrl).__name__,
                          "runtime_sensor_channels": FAULT_CHANNELS,
                          **({"engine_fallback": fallback} if fallback else {})})
    for s in sinks:
        s.start(meta)
    pollers = [s for s in sinks if hasattr(s, "poll_injections")]
    # sinks with step_row get the row itself (runtime.Sink); the mapping is built only for the others
    sink_steps = [(s.step_row, True) if callable(getattr(s, "step_row", None)) else (s.step, False)
                  for s in sinks]
    map_sinks = not all(by_row for _, by_row in sink_steps)
    idx = {n: i for i, n in enumerate(names)}
    # the step record as a preallocated list of floats (written by index, handed to the Recorder)
    row = [math.nan] * len(names)
    diag_keys = [k for k in names if k in ("p_cmd_dps", "q_cmd_dps", "r_cmd_dps")
                 or k.startswith(("fault_est_", "alarm_", "failed_"))]
    diag_idx = [(k, idx[k]) for k in diag_keys]
    surf_cmd_idx = [idx[f"surf_cmd_{s}_deg"] for s in SURFACES]
    surf_pos_idx = [idx[f"surf_pos_{s}_deg"] for s in SURFACES]
    ft_idx = [idx[f"fault_true_{c}_deg"] for c in CHANNELS]
    sf_idx = [(c, idx[n], fac) for c, n, fac in SENSOR_FAULT_SIGNALS]
    for _, j, _ in sf_idx:
        row[j] = 0.0
    sf_on = False
    pil_idx = [idx["beta_pilot_deg"], idx["alpha_pilot_deg"], idx["mu_pilot_deg"]]
    pilot_deg = (plan.pilot_rad * R2D).tolist()
    n_pilot = len(pilot_deg)
    isfinite = math.isfinite
    pop = getattr(ctrl, "pop_events", None)
    status, msg, status_t = STATUS_OK, "completed", None
    next_prog = 0.0
    t_s = 0.0
    truth = io.truth()  # later steps: the snapshot read (and checked) right after io.run()
    for k in range(n_steps + 1):
        t_s = k * dt
        meas = sensors.measure(truth, t_s)
        sf_now = bool(sensors.faults) or sensors.links is not None  # before this step's injections
        cmd = plan.at(k)
        out = ctrl.step(meas, cmd)
        u = out.surf_cmd_rad
        ul = u.tolist()
        if not (isfinite(out.throttle_cmd) and all(map(isfinite, ul))):
            status, msg, status_t = STATUS_DIVERGED, "non-finite controller output", t_s
            u = np.clip(np.nan_to_num(u), u_min, u_max)
            ul = u.tolist()
        fault_events = []  # onsets/ends of scripted and injected faults: to the result and the sinks
        for inj in pollers:
            for f in inj.poll_injections(t_s):
                fault_events.extend(injector.inject(f, t_s, sensors))
        fault_events.extend(injector.apply(k, t_s, u))
        io.set_surfaces(injector.command(k, u))  # through the command links (u itself without one)
        io.set_throttle(out.throttle_cmd)
        # -- record --
        mx, mw, tx, tw = meas.x_out_rad.tolist(), meas.omega_radps.tolist(), truth.x_out_rad.tolist(), \
            truth.omega_radps.tolist()
        mwd, cx = meas.omega_dot_radps2.tolist(), cmd.x_out_cmd_rad.tolist()
        row[0:31] = (mx[1] * R2D, mx[0] * R2D, mx[2] * R2D, meas.phi_rad * R2D,
                     meas.theta_rad * R2D, meas.psi_rad * R2D, mw[0] * R2D, mw[1] * R2D, mw[2] * R2D,
                     meas.vt_mps, meas.alt_m, truth.lat_deg, truth.lon_deg, truth.n_m, truth.e_m, truth.d_m,
                     truth.gamma_rad * R2D, truth.throttle,
                     tx[1] * R2D, tx[0] * R2D, tx[2] * R2D, tw[0] * R2D, tw[1] * R2D, tw[2] * R2D,
                     mwd[0] * R2D, mwd[1] * R2D, mwd[2] * R2D,
                     cx[1] * R2D, cx[0] * R2D, cx[2] * R2D, cmd.vt_cmd_mps)
        for j, v in zip(pil_idx, pilot_deg[min(k, n_pilot - 1)]):
            row[j] = v
        for j, v in zip(surf_cmd_idx, ul):
            row[j] = v * R2D
        for j, v in zip(surf_pos_idx, truth.surf_pos_rad.tolist()):
            row[j] = v * R2D
        for j, v in zip(ft_idx, (T_PINV @ injector.true_deflection_error(truth.surf_pos_rad)).tolist()):
            row[j] = v * R2D
        if sf_now or sf_on:  # the sensor faults' contribution to this measurement
            sf_on = sf_now
            ferr = sensors.fault_error()
            for c, j, fac in sf_idx:
                row[j] = ferr[c] * fac
        d = out.diagnostics
        for key, j in diag_idx:
            row[j] = d.get(key, 0.0)
        rec.append_row(t_s, row)
        if sinks:
            vals = dict(zip(names, row)) if map_sinks else None
            for fn, by_row in sink_steps:
                fn(t_s, row if by_row else vals)
        if fault_events:
            events.extend(fault_events)
            for ev in fault_events:
                for s in sinks:
                    s.event(ev)
        if pop is not None:
            for ev in pop():
                events.append(ev)
                for s in sinks:
                    s.event(ev)
        if status != STATUS_OK:
            break
        if progress is not None and t_s >= next_prog:
            progress(t_s)
            next_prog += 0.1
        if should_stop():
            status, msg, status_t = STATUS_INTERRUPTED, "interrupted", t_s
            break
        if k == n_steps:
            break
        pst = io.run()
        tr = io.truth()
        if pst == STATUS_DIVERGED or not _finite(tr):
            status, msg, status_t = STATUS_DIVERGED, f"non-finite state from JSBSim ({io.status_text})", t_s + dt
            break
        if pst == STATUS_CRASHED or tr.alt_m < 5.0:
            status, msg, status_t = STATUS_CRASHED, f"aircraft reached the ground at t = {t_s + dt:.2f} s", t_s + dt
            break
        tw = tr.omega_radps.tolist()
        if (abs(tr.x_out_rad[1]) > _LOSS_ALPHA_RAD or abs(tr.x_out_rad[0]) > _LOSS_BETA_RAD
                or max(abs(tw[0]), abs(tw[1]), abs(tw[2])) > _LOSS_RATE_RADPS):
            status, msg, status_t = (STATUS_DIVERGED, _envelope.loss_of_control_message(
                t_s + dt, tr.x_out_rad[1], tr.x_out_rad[0], tw[0], tw[1], tw[2]), t_s + dt)
            break
        truth = tr
    events.sort(key=lambda e: e.t_s)
    t = rec.time_s
    sig = rec.signals()
    metrics = flight_metrics(t, sig, CHANNELS if controller == "active-ftc" else (), thresholds_deg, dt)
    metrics["status"] = status
    res = RunResult(scenario.name, "yf22", controller, status, status_t, msg, float(t[-1]) if t.size else 0.0,
                    time.perf_counter() - wall0, t, sig, events, metrics)
    for s in sinks:
        s.finish(res)
    return res


#: the loss-of-control limits (flight/envelope.py; the compiled loop's status_check uses the same numbers)
_LOSS_ALPHA_RAD = _envelope.LOSS_ALPHA_DEG * D2R
_LOSS_BETA_RAD = _envelope.LOSS_BETA_DEG * D2R
_LOSS_RATE_RADPS = _envelope.LOSS_RATE_DPS * D2R


def _finite(tr) -> bool:
    w, x = tr.omega_radps, tr.x_out_rad
    return math.isfinite(w[0] + w[1] + w[2] + x[0] + x[1] + x[2] + tr.vt_mps + tr.alt_m)
