"""Runner of the PEM fuel-cell plant (``plant: pemfc``): ``run(scenario, controller, ...) -> RunResult``.

One step k (t = k dt, fixed-step RK4 of (5.1)-(5.5) with the inputs held over the step):

1. sensors: P_H2, P_O2 through the scenario's sensor model (noise, bias, sensor faults); the other
   three pressures are taken as measured (the FBL of (5.21) needs them for G(x) and p(x));
2. controller (:class:`~pemfc_lfc.pemfc_control.PEMFCController`): FD from the previous step's
   measured derivative (5.20), detector, fault analyzer (``active-ftc``), PI + FBL (5.21),
   compensation (5.22), valve limits;
3. valves: the primary valve applies the scripted actuator faults (core ``ActuatorFault``); once the
   analyzer declares it failed, the channel's command goes to the healthy redundant valve;
4. RK4 step with the applied flows and the load current.

Step-record names: ``p_h2_atm``, ``p_o2_atm`` (measured), ``true_p_h2_atm``, ``true_p_o2_atm``,
``p_h2o_a_atm``, ``p_n2_atm``, ``p_h2o_c_atm``, ``p_h2_ref_atm``, ``p_o2_ref_atm``, ``i_load_a``,
``i_fc_apcm2``, and per valve c in (u_h2, u_o2): ``u_cmd_<c>``, ``u_nom_<c>``, ``u_applied_<c>``,
``fault_true_<c>`` (applied minus commanded flow, pu), ``fault_est_<c>`` (NNAS), ``alarm_<c>``,
``failed_<c>``, ``redundant_<c>`` (1 when the redundant valve is in the loop).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Any, Callable, Sequence

import numpy as np
from scipy.optimize import brentq

from aftc_flight.core import ActuatorFault, SensorFault, detection_rmse, detection_summary, tracking_rmse
from aftc_flight.runtime import STATUS_DIVERGED, STATUS_INTERRUPTED, STATUS_OK, Event, Recorder, RunMeta, RunResult

from ._common import (
    ACTUATOR_MODE_CODES, SinkFan, check_engine, chunk_bounds, detection_list, fault_interval, finish_run, loop_strides, merge_intervals,
    never_stop, onset_steps, replay, restore_detector, time_grid,
)
from .pemfc_control import (
    CHANNELS, CONTROLLERS, PEMFC_PI, U_MAX_PU, U_MIN_PU, PEMFCController, PEMFCFDIDefaults, PIGains,
)
from .pemfc_model import FastConstants, PEMFCParams, make_fast_rk4, pemfc_rhs

#: Set-points used when the scenario gives no ``p_h2_ref_atm`` / ``p_o2_ref_atm`` profile.
#: H2: 3 atm [V seed 5.5, "regulate the Hydrogen and Oxygen pressure to 3 atmosphere"], the anode
#: being ~90 % H2 this is about the electrode pressure. O2: 0.3 atm [E], *not* the seed's 3 atm: with
#: air (Y_O2 = 0.21) a 3 atm O2 partial pressure means a cathode at 15-25 atm, 5-8x the anode. 0.3 atm
#: is the O2 partial pressure of a ~3 atm cathode at air stoichiometry 2 (see :func:`initial_state`),
#: so both electrodes sit near 3 atm (the membrane-protection aim of Na & Gou). Scenarios may set 3.
DEFAULT_REF_ATM = (3.0, 0.3)
#: Load used when the scenario gives no ``i_load_a`` profile [E]: 0.4 A/cm^2 on 232 cm^2.
DEFAULT_LOAD_A = 92.8
#: Window after a fault onset excluded from the "within 2 %" check [E] (the detection transient).
TRANSIENT_S = 1.0
SENSOR_CHANNELS = ("p_h2", "p_o2")


@dataclass(frozen=True)
class PEMFCRunConfig:
    """Everything a run needs (built from the validated scenario by :func:`config_from_scenario`)."""

    name: str
    duration_s: float
    dt_s: float
    t_s: np.ndarray
    x0: np.ndarray | None  # None = anode equilibrium at the initial load (see :func:`initial_state`)
    i_load_a: np.ndarray
    ref_atm: np.ndarray  # (len(t), 2)
    actuator_faults: tuple  # (channel index, mode, core shape, limit or None)
    sensor_faults: tuple  # (channel index, mode, core shape, seed)
    noise_sigma_atm: np.ndarray
    bias_atm: np.ndarray
    fault_intervals: dict
    thresholds_pu: np.ndarray | None = None
    params: PEMFCParams = field(default_factory=PEMFCParams)
    fdi: PEMFCFDIDefaults = field(default_factory=PEMFCFDIDefaults)
    pi: PIGains = PEMFC_PI


#: FD residual low-pass time constant when the scenario declares pressure-sensor noise [E]: the
#: shortest of {0.2, 0.5, 1, 2} s with no false alarm in scenario 1 at 1e-3 atm (NOTES.md).
NOISY_RESIDUAL_TAU_S = 0.5


def _profile(scenario: Any, signal: str, t: np.ndarray, default: float) -> np.ndarray:
    if scenario.commands.get(signal):
        return np.asarray(scenario.command_values(signal, t), dtype=float)
    return np.full(t.shape, default)


def config_from_scenario(scenario: Any, seed: int) -> PEMFCRunConfig:
    """Map the validated :class:`aftc_flight.scenario.model.PEMFCScenario` onto :class:`PEMFCRunConfig`."""
    dt = float(scenario.dt_s)
    dur = float(scenario.duration_s)
    t = time_grid(dur, dt)
    act, sens = [], []
    intervals: dict[str, list] = {}
    for i, fault in enumerate(scenario.faults):
        fseed = seed + 1000 * (i + 1)
        shape = fault.shape_object(fseed)
        if fault.kind == "actuator":
            limit = None
            if fault.mode == "hardover":
                vals = np.asarray(shape.values(t))
                nz = vals[vals != 0.0]
                limit = float(nz[0]) if nz.size else 0.0
            act.append((CHANNELS.index(fault.channel), fault.mode, shape, limit))
        elif fault.kind == "sensor":
            sens.append((SENSOR_CHANNELS.index(fault.channel), fault.mode, shape, fseed))
        else:
            raise ValueError(f"pemfc: link faults are not supported (fault {i} on {fault.channel})")
        iv = fault_interval(fault, dur)
        if iv is not None:
            intervals.setdefault(fault.channel, []).append(iv)
    sigma = np.zeros(2)
    for ch, s in scenario.sensors.noise.items():
        sigma[SENSOR_CHANNELS.index(ch)] = s
    bias = np.zeros(2)
    for ch, b in scenario.sensors.bias.items():
        bias[SENSOR_CHANNELS.index(ch)] = b
    d = PEMFCFDIDefaults()
    th = None
    if scenario.detector.thresholds:
        th = np.full(2, d.threshold_pu)
        for ch, v in scenario.detector.thresholds.items():
            if ch not in CHANNELS:
                raise ValueError(f"pemfc: detector threshold on {ch!r}: the FDI monitors the valves "
                                 f"{', '.join(CHANNELS)} only")
            th[CHANNELS.index(ch)] = v
    fdi = PEMFCFDIDefaults(
        persistence_s=d.persistence_s if scenario.detector.persistence_s is None else scenario.detector.persistence_s,
        clear_fraction=d.clear_fraction if scenario.detector.clear_fraction is None else scenario.detector.clear_fraction,
        # the FD is designed for the declared sensors: raw (5.20) when they are noise-free (the seed),
        # low-passed residual when P_H2 or P_O2 carries noise (NOISY_RESIDUAL_TAU_S, NOTES.md)
        residual_tau_s=NOISY_RESIDUAL_TAU_S if np.any(sigma > 0.0) else 0.0,
    )
    ini = scenario.initial
    given = [ini.p_h2_atm, ini.p_h2o_anode_atm, ini.p_o2_atm, ini.p_n2_atm, ini.p_h2o_cathode_atm]
    if all(v is None for v in given):
        x0 = None
    elif any(v is None for v in given):
        raise ValueError("pemfc: give all five initial pressures or none")
    else:
        x0 = np.array(given, dtype=float)
    ref = np.column_stack([_profile(scenario, "p_h2_ref_atm", t, DEFAULT_REF_ATM[0]),
                           _profile(scenario, "p_o2_ref_atm", t, DEFAULT_REF_ATM[1])])
    return PEMFCRunConfig(
        name=scenario.name, duration_s=dur, dt_s=dt, t_s=t, x0=x0,
        i_load_a=_profile(scenario, "i_load_a", t, DEFAULT_LOAD_A), ref_atm=ref,
        actuator_faults=tuple(act), sensor_faults=tuple(sens), noise_sigma_atm=sigma, bias_atm=bias,
        fault_intervals=merge_intervals(intervals), thresholds_pu=th, fdi=fdi,
    )


def initial_state(p_h2_atm: float, p_o2_atm: float, i_fc_apcm2: float, params: PEMFCParams) -> np.ndarray:
    """Initial pressures [E]: the anode at its equilibrium, the cathode at a stoichiometry-2 outlet.

    Anode: P_H2 given; P_H2O,a is the root of the anode water balance (5.2) with the H2 flow that
    holds P_H2 constant (5.1). Cathode: the seed's cathode equations (5.3)-(5.5) have no equilibrium
    (the three species leave with three different total outflows, so the total cathode pressure
    drifts; there is no outlet-pressure law). We start from saturated vapour
    ``P_H2O,c = phi_c P_vs`` and the dry composition of a cathode at air stoichiometry 2, O2 fraction
    ``Y_O2 (1 - 1/2) / (1 - Y_O2/2) = 0.117``, i.e. ``P_N2 = P_O2 (1/0.117 - 1)``.
    """
    def u_hold(p_wa: float) -> float:
        x = np.array([p_h2_atm, p_wa, p_o2_atm, 1.0, 0.1])
        d1 = pemfc_rhs(x, np.array([1.0, 0.0]), i_fc_apcm2, params)[0]
        d0 = pemfc_rhs(x, np.array([0.0, 0.0]), i_fc_apcm2, params)[0]
        return -d0 / (d1 - d0)  # (5.1) is affine in u_H2

    def water(p_wa: float) -> float:
        x = np.array([p_h2_atm, p_wa, p_o2_atm, 1.0, 0.1])
        return pemfc_rhs(x, np.array([u_hold(p_wa), 0.0]), i_fc_apcm2, params)[1]

    # (5.1) holds P_H2 only while F_H2 < Y_H2, i.e. P_H2O,a > P_H2 (1 - Y_H2) / Y_H2; the H2 flow
    # needed grows without bound at that limit, where the water balance is positive
    p_lo = p_h2_atm * (1.0 - params.y_h2) / params.y_h2 * (1.0 + 1e-6)
    p_wa = brentq(water, p_lo, 10.0 * p_h2_atm)
    stoich = 2.0
    f_o2_dry = params.y_o2 * (1.0 - 1.0 / stoich) / (1.0 - params.y_o2 / stoich)
    return np.array([p_h2_atm, p_wa, p_o2_atm, p_o2_atm * (1.0 / f_o2_dry - 1.0), params.phi_c * params.p_vs_atm])


def signal_names() -> tuple[str, ...]:
    """Fixed step-record names of a PEMFC run (see the module docstring)."""
    per = ("u_cmd", "u_nom", "u_applied", "fault_true", "fault_est", "alarm", "failed", "redundant")
    return (
        "p_h2_atm", "p_o2_atm", "true_p_h2_atm", "p_h2o_a_atm", "true_p_o2_atm", "p_n2_atm", "p_h2o_c_atm",
        "p_h2_ref_atm", "p_o2_ref_atm", "i_load_a", "i_fc_apcm2",
    ) + tuple(f"{p}_{c}" for p in per for c in CHANNELS)


def run(scenario: Any, controller: str, *, seed: int, sinks: Sequence[Any] = (),
        should_stop: Callable[[], bool] = never_stop, progress: Callable[[float], None] | None = None,
        engine: str = "compiled") -> RunResult:
    """Run one PEMFC scenario with ``controller`` in ``("fbl", "active-ftc")``.

    ``engine="compiled"`` (default) runs the whole time loop in the numba kernel
    :func:`pemfc_lfc.pemfc_kernel.pemfc_run_steps` (:func:`simulate_compiled`) when it covers the run,
    else falls back to the Python reference loop :func:`simulate` with the reason in
    ``RunMeta.extra["engine_fallback"]``; ``engine="python"`` always runs the reference loop.
    ``RunMeta.extra["engine"]`` says which ran (sinks see it in ``start``).
    """
    check_engine(engine)
    if controller not in CONTROLLERS:
        raise ValueError(f"unknown PEMFC controller {controller!r}; known: {', '.join(CONTROLLERS)}")
    cfg = config_from_scenario(scenario, seed)
    if engine == "compiled":
        reason = compiled_unsupported(cfg, sinks)
        if reason is None:
            return simulate_compiled(cfg, controller, seed=seed, sinks=sinks, should_stop=should_stop,
                                     progress=progress)
        return simulate(cfg, controller, seed=seed, sinks=sinks, should_stop=should_stop, progress=progress,
                        fallback_reason=reason)
    return simulate(cfg, controller, seed=seed, sinks=sinks, should_stop=should_stop, progress=progress)


def compiled_unsupported(cfg: PEMFCRunConfig, sinks: Sequence[Any] = ()) -> str | None:
    """Why the compiled engine cannot run this configuration (None when it can).

    Not covered (the Python loop runs instead): sinks that poll run-time injections (MAVLink),
    scripted sensor faults other than the additive ``bias``/``fdi``/``drift``, actuator faults with a
    set position or a finite hard-over rate, a loss of effectiveness outside [0, 1] (the core raises),
    NNAS channels other than m = n = 1 with ``nonfinite="hold"``, or numba missing.
    """
    if any(callable(getattr(s, "poll_injections", None)) for s in sinks):
        return "a sink polls run-time injections"
    for _, mode, _, _ in cfg.sensor_faults:
        if mode not in ("bias", "fdi", "drift"):
            return f"sensor fault mode {mode!r} is not compiled"
    for _, mode, shape, limit in cfg.actuator_faults:
        if mode not in ACTUATOR_MODE_CODES:
            return f"actuator fault mode {mode!r} is not compiled"
        af = ActuatorFault(mode, shape, limit=limit)
        if af.position is not None or not math.isinf(af.rate):
            return "actuator faults with a position or a finite rate are not compiled"
        if mode == "loss_of_effectiveness":
            v = np.asarray(shape.values(cfg.t_s), dtype=float)
            if np.any((v != 0.0) & ((v < 0.0) | (v > 1.0))):
                return "loss of effectiveness outside [0, 1] (the Python path reports it)"
    c = cfg.fdi.nnas
    if not (c.m == 1 and c.n == 1) or c.nonfinite != "hold":
        return "NNAS channels other than m = n = 1 with nonfinite='hold' are not compiled"
    from aftc_flight import jit

    if jit.UNAVAILABLE:
        return jit.UNAVAILABLE
    try:
        from . import pemfc_kernel  # noqa: F401
    except ImportError as exc:  # numba broken
        return f"numba unavailable ({exc})"
    return None


def simulate(cfg: PEMFCRunConfig, controller: str, *, seed: int, sinks: Sequence[Any] = (),
             should_stop: Callable[[], bool] = never_stop, progress: Callable[[float], None] | None = None,
             fallback_reason: str | None = None) -> RunResult:
    """The Python reference loop on an internal config (see :func:`run`).

    ``fallback_reason``: why the compiled engine was not used (recorded in ``RunMeta.extra``).
    """
    wall0 = time.perf_counter()
    p = cfg.params
    area = p.area_cm2
    i_fc = cfg.i_load_a / area
    x = cfg.x0.copy() if cfg.x0 is not None else initial_state(cfg.ref_atm[0, 0], cfg.ref_atm[0, 1], float(i_fc[0]), p)
    fan = SinkFan(sinks)
    redundant = [False, False]

    def on_switch(ch: int, t_s: float) -> None:
        redundant[ch] = True
        fan.event(Event(t_s, "failure_declared", f"valve {CHANNELS[ch]} failed: fault not cancelled after "
                        f"{cfg.fdi.confirmation_s:g} s", channel=CHANNELS[ch], severity="error"))
        fan.event(Event(t_s, "reconfiguration", f"redundant {CHANNELS[ch]} valve switched in",
                        channel=CHANNELS[ch], severity="warning"))

    ctrl = PEMFCController(controller, p, cfg.dt_s, cfg.fdi, on_switch, cfg.pi, cfg.thresholds_pu)
    act = [(ch, ActuatorFault(mode, shape, limit=limit)) for ch, mode, shape, limit in cfg.actuator_faults]
    # additive valve bias (u + s(t), core apply_actuator_mode) is a function of time only: sampled once
    # (vectorised ``values``); the latching modes (stuck, hardover, ...) go through ActuatorFault
    act_path = [(ch, af.shape.values(cfg.t_s).tolist() if af.mode == "bias" else None, af) for ch, af in act]
    sens = [(ch, SensorFault(mode, shape, seed=fseed)) for ch, mode, shape, fseed in cfg.sensor_faults]
    rng = np.random.default_rng(seed)
    names = signal_names()
    n_steps = cfg.t_s.size
    rec = Recorder(names, n_steps)
    meta = RunMeta(scenario_name=cfg.name, plant="pemfc", controller=controller, dt_s=cfg.dt_s,
                   duration_s=cfg.duration_s, signal_names=names, fdi_channels=CHANNELS,
                   thresholds={c: float(v) for c, v in zip(CHANNELS, ctrl.detector.thresholds)},
                   extra={"pi_k1_per_s": cfg.pi.k1_per_s, "pi_k2_per_s2": cfg.pi.k2_per_s2, "engine": "python",
                          "engine_fallback": fallback_reason})
    fan.start(meta)
    onset_pending = sorted({(float(f.shape.onset_s), CHANNELS[ch]) for ch, f in act}
                           | {(float(f.shape.onset_s), SENSOR_CHANNELS[ch]) for ch, f in sens})
    injected: dict[int, ActuatorFault] = {}
    poll_every, progress_every = loop_strides(cfg.dt_s)
    status, status_t, message = STATUS_OK, None, ""
    noisy = bool(np.any(cfg.noise_sigma_atm))
    rk4 = make_fast_rk4(FastConstants.of(p))  # fast_rk4 with the constants bound (bit-identical)
    xs = tuple(float(v) for v in x)
    t_list = cfg.t_s.tolist()
    i_list = i_fc.tolist()
    load_list = cfg.i_load_a.tolist()
    ref_list = cfg.ref_atm.tolist()
    bias = cfg.bias_atm.tolist()
    sigma = cfg.noise_sigma_atm.tolist()
    dt = cfg.dt_s
    for k in range(n_steps):
        t = t_list[k]
        if should_stop():
            status, status_t, message = STATUS_INTERRUPTED, t, "stopped on request"
            break
        if fan.pollers and k % poll_every == 0:
            for inj in fan.poll(t):
                _apply_injection(injected, inj, t, fan)
        while onset_pending and t >= onset_pending[0][0] - 1e-12:
            t_on, ch_name = onset_pending.pop(0)
            fan.event(Event(t, "fault_onset", f"scripted fault on {ch_name}", channel=ch_name, severity="warning"))
        # sensors (P_H2, P_O2; the other three pressures are used as they are)
        y = [xs[0], xs[2]]
        for ch, sf in sens:
            y[ch] = sf.apply(y[ch], t)
        y[0] += bias[0]
        y[1] += bias[1]
        if noisy:
            nz = rng.standard_normal(2)
            y[0] += sigma[0] * nz[0]
            y[1] += sigma[1] * nz[1]
        x_meas = (y[0], xs[1], y[1], xs[3], xs[4])
        # controller
        ref = ref_list[k]
        u_sent, u_nom = ctrl.step(t, x_meas, i_list[k], ref)
        for ch_i, kind, t_c in ctrl.detector.changes:
            fan.event(Event(t_c, kind, f"{kind} on {CHANNELS[ch_i]} (M {ctrl._est[ch_i]:+.3f} pu)",
                            channel=CHANNELS[ch_i], severity="warning" if kind == "detection" else "info"))
        # valves: the primary applies the faults until the redundant one is switched in
        applied = list(u_sent)
        for ch, vals, af in act_path:
            if not redundant[ch]:
                applied[ch] = af.apply(applied[ch], t) if vals is None else applied[ch] + vals[k]
        for ch, af in injected.items():
            if not redundant[ch]:
                applied[ch] = af.apply(applied[ch], t)
        # the valve itself cannot exceed full scale or reverse the flow
        applied = [min(1.0, max(0.0, a)) for a in applied]
        est = ctrl._est
        al = ctrl._alarm
        fl = ctrl._failed
        row = [y[0], y[1], xs[0], xs[1], xs[2], xs[3], xs[4], ref[0], ref[1], load_list[k], i_list[k],
               u_sent[0], u_sent[1], u_nom[0], u_nom[1], applied[0], applied[1],
               applied[0] - u_sent[0], applied[1] - u_sent[1], est[0], est[1], float(al[0]), float(al[1]),
               float(fl[0]), float(fl[1]), float(redundant[0]), float(redundant[1])]
        rec.append_row(t, row)
        fan.step(t, names, row)
        # every pressure finite and > 0 (a NaN makes the sum NaN; -inf fails min) and the command finite
        if not (min(xs) > 0.0 and math.isfinite(xs[0] + xs[1] + xs[2] + xs[3] + xs[4] + u_sent[0] + u_sent[1])):
            status, status_t = STATUS_DIVERGED, t
            message = "a partial pressure left (0, inf) or the command is not finite"
            fan.event(Event(t, "status", message, severity="error"))
            break
        if progress is not None and k % progress_every == 0:
            progress(t)
        if k + 1 < n_steps:
            xs = rk4(xs, applied[0], applied[1], i_list[k], dt)
    sig = rec.signals()
    metrics = pemfc_metrics(sig, rec.time_s, cfg, ctrl)
    return finish_run(fan, rec, name=cfg.name, plant="pemfc", controller=controller, status=status,
                      status_t=status_t, message=message, wall0=wall0, signals=sig, metrics=metrics)


def simulate_compiled(cfg: PEMFCRunConfig, controller: str, *, seed: int, sinks: Sequence[Any] = (),
                      should_stop: Callable[[], bool] = never_stop,
                      progress: Callable[[float], None] | None = None) -> RunResult:
    """The compiled engine: the time loop of :func:`simulate` in :func:`pemfc_lfc.pemfc_kernel.pemfc_run_steps`.

    Same set-up (initial state, controller settings, NNAS initial state from the controller's bank,
    detector and analyzer, noise pre-drawn from ``default_rng(seed)``: ``standard_normal((n, 2))``
    is the same stream as the Python loop's ``standard_normal(2)`` per step, tested), same records,
    metrics and :class:`~aftc_flight.runtime.Event` objects (built after each kernel call from its
    flags; the detector and fault analyzer are left in their end state for the metrics), same order
    of events and rows to the sinks.

    Sinks, ``should_stop`` and ``progress`` are served between kernel calls: chunks of 0.1 s of
    simulated time (the Python loop's progress stride), ``should_stop`` asked before each chunk (a
    stop lands up to 0.1 s later than in the Python loop), the chunk's events and rows handed to the
    sinks, then ``progress``. Without sinks, progress and stop callback the run is one kernel call.
    Sinks that poll run-time injections are not served here (:func:`compiled_unsupported`).
    """
    from aftc_flight import jit
    from aftc_flight.core.analyzer import FailureRecord, analyzer_state_view
    from aftc_flight.core.detection import detector_state_view

    from .pemfc_kernel import BAD_ESTIMATE, BAD_REMAINING, DIVERGED, N_CS, N_ROW, pemfc_run_steps

    wall0 = time.perf_counter()
    p = cfg.params
    area = p.area_cm2
    i_fc = cfg.i_load_a / area
    x0 = cfg.x0.copy() if cfg.x0 is not None else initial_state(cfg.ref_atm[0, 0], cfg.ref_atm[0, 1], float(i_fc[0]), p)
    fan = SinkFan(sinks)
    ctrl = PEMFCController(controller, p, cfg.dt_s, cfg.fdi, lambda ch, t_s: None, cfg.pi, cfg.thresholds_pu)
    act = [(ch, ActuatorFault(mode, shape, limit=limit)) for ch, mode, shape, limit in cfg.actuator_faults]
    sens = [(ch, SensorFault(mode, shape, seed=fseed)) for ch, mode, shape, fseed in cfg.sensor_faults]
    rng = np.random.default_rng(seed)
    names = signal_names()
    t_arr = cfg.t_s
    n_steps = t_arr.size
    meta = RunMeta(scenario_name=cfg.name, plant="pemfc", controller=controller, dt_s=cfg.dt_s,
                   duration_s=cfg.duration_s, signal_names=names, fdi_channels=CHANNELS,
                   thresholds={c: float(v) for c, v in zip(CHANNELS, ctrl.detector.thresholds)},
                   extra={"pi_k1_per_s": cfg.pi.k1_per_s, "pi_k2_per_s2": cfg.pi.k2_per_s2, "engine": "compiled",
                          "engine_fallback": None})
    fan.start(meta)
    pending = sorted({(float(f.shape.onset_s), CHANNELS[ch]) for ch, f in act}
                     | {(float(f.shape.onset_s), SENSOR_CHANNELS[ch]) for ch, f in sens})
    _, progress_every = loop_strides(cfg.dt_s)
    noisy = bool(np.any(cfg.noise_sigma_atm))
    noise = rng.standard_normal((n_steps, 2)) if noisy else np.zeros((1, 2))
    s_ch = np.array([ch for ch, _ in sens], dtype=np.int64)
    s_vals = (np.array([np.asarray(sf.shape.values(t_arr), dtype=float) for _, sf in sens])
              if sens else np.zeros((0, n_steps)))
    a_ch = np.array([ch for ch, _ in act], dtype=np.int64)
    a_mode = np.array([ACTUATOR_MODE_CODES[af.mode] for _, af in act], dtype=np.int64)
    a_vals = (np.array([np.asarray(af.shape.values(t_arr), dtype=float) for _, af in act])
              if act else np.zeros((0, n_steps)))
    a_limit = np.array([np.nan if af.limit is None else float(af.limit) for _, af in act], dtype=float)
    fc = FastConstants.of(p)
    c = np.array([fc.ka, fc.kc, fc.c1, fc.c2, fc.phi_pvs_a, fc.phi_pvs_c, fc.na, fc.nc, fc.y_h2, fc.y_o2, fc.y_n2])
    s = np.array([cfg.dt_s, cfg.pi.k1_per_s, cfg.pi.k2_per_s2, ctrl._tau, U_MIN_PU, U_MAX_PU,
                  1.0 if ctrl.active else 0.0, ctrl._tau_rho])
    cs = np.zeros(N_CS)
    bank = ctrl.bank
    nnas_s = bank.state_buffer.copy()  # the core kernels' buffers; named views inside the kernel
    det = ctrl.detector
    an = ctrl.analyzer
    det_s = det.state_buffer.copy()
    an_s = an.state_buffer.copy()
    x = np.array(x0, dtype=float)
    rows = np.empty((n_steps, N_ROW))
    changes = np.zeros((n_steps, 2), dtype=np.int8)
    onsets = np.full((n_steps, 2), np.nan)
    declared = np.zeros((n_steps, 2), dtype=np.int8)
    dst = jit.python(detector_state_view)(det_s, 2)  # named views of the buffers the kernel advances
    ast = jit.python(analyzer_state_view)(an_s, 2)
    args = (t_arr, x, np.ascontiguousarray(i_fc, dtype=float), np.ascontiguousarray(cfg.i_load_a, dtype=float),
            np.ascontiguousarray(cfg.ref_atm, dtype=float), s_vals, s_ch, np.asarray(cfg.bias_atm, dtype=float),
            np.asarray(cfg.noise_sigma_atm, dtype=float), noise, noisy,
            a_ch, a_mode, a_vals, a_limit, np.full(len(act), np.nan), np.full(len(act), np.nan),
            c, s, cs, bank.dims, bank.params_buffer.copy(), nnas_s, bank.state_buffer.copy(),
            det.params_buffer.copy(), det_s, an.params_buffer.copy(), an_s, rows, changes, onsets, declared)
    chunked = bool(fan.sinks) or progress is not None or should_stop is not never_stop
    status, status_t, message = STATUS_OK, None, ""
    n_done = 0
    records: list = []
    for k0, k1 in chunk_bounds(n_steps, progress_every, chunked):
        if should_stop():
            status, status_t, message = STATUS_INTERRUPTED, float(t_arr[k0]), "stopped on request"
            break
        code, k_next, bad = pemfc_run_steps(k0, k1, *args)
        if code == BAD_ESTIMATE:
            raise ValueError(f"Detector.step: non-finite estimate on channel {CHANNELS[bad]!r} "
                             f"at t={float(t_arr[k_next])}")
        if code == BAD_REMAINING:
            raise ValueError(f"FaultAnalyzer.step: non-finite remaining fault on {CHANNELS[bad]!r}")
        n_done = k_next
        pre: dict = {}
        post: dict = {}
        for k, ch_name in onset_steps(t_arr, [pv for pv in pending], k_next):
            if k >= k0:
                pre.setdefault(k, []).append(Event(float(t_arr[k]), "fault_onset", f"scripted fault on {ch_name}",
                                                   channel=ch_name, severity="warning"))
        ks, js = np.nonzero(declared[k0:k_next])
        for k, j in zip((ks + k0).tolist(), js.tolist()):
            t_c = float(t_arr[k])
            records.append(FailureRecord(j, CHANNELS[j], t_c, float(ast.since[j])))
            pre.setdefault(k, []).extend([
                Event(t_c, "failure_declared", f"valve {CHANNELS[j]} failed: fault not cancelled after "
                      f"{cfg.fdi.confirmation_s:g} s", channel=CHANNELS[j], severity="error"),
                Event(t_c, "reconfiguration", f"redundant {CHANNELS[j]} valve switched in",
                      channel=CHANNELS[j], severity="warning")])
        ks, js = np.nonzero(changes[k0:k_next])
        for k, j in zip((ks + k0).tolist(), js.tolist()):
            kind = "detection" if changes[k, j] == 1 else "clear"
            pre.setdefault(k, []).append(Event(
                float(t_arr[k]), kind, f"{kind} on {CHANNELS[j]} (M {rows[k, 19 + j]:+.3f} pu)",
                channel=CHANNELS[j], severity="warning" if kind == "detection" else "info"))
        if code == DIVERGED:
            t_d = float(t_arr[k_next - 1])
            status, status_t = STATUS_DIVERGED, t_d
            message = "a partial pressure left (0, inf) or the command is not finite"
            post[k_next - 1] = [Event(t_d, "status", message, severity="error")]
        replay(fan, names, t_arr, rows, k0, k_next, pre, post)
        if code == DIVERGED:
            break
        if progress is not None and (k_next - 1) % progress_every == 0:
            progress(float(t_arr[k_next - 1]))
    restore_detector(det, t_arr, changes[:n_done], onsets[:n_done], dst.alarm, dst.count, dst.run_start)
    an.restore((tuple(int(v) for v in ast.count.tolist()), tuple(float(v) for v in ast.since.tolist()),
                tuple(bool(v) for v in ast.failed.tolist()), tuple(records)))
    rec = Recorder(names, max(1, n_done))
    rec.append_block(t_arr[:n_done], rows[:n_done])
    sig = rec.signals()
    metrics = pemfc_metrics(sig, rec.time_s, cfg, ctrl)
    return finish_run(fan, rec, name=cfg.name, plant="pemfc", controller=controller, status=status,
                      status_t=status_t, message=message, wall0=wall0, signals=sig, metrics=metrics,
                      engine="compiled")


def _apply_injection(injected: dict, inj: Any, t: float, fan: SinkFan) -> None:
    """Run-time actuator fault on a valve from now (``clear`` removes the run-time faults)."""
    from aftc_flight.core import Step

    if inj.clear:
        for ch in list(injected):
            if inj.channel is None or CHANNELS[ch] == inj.channel:
                del injected[ch]
        fan.event(Event(t, "fault_end", f"run-time faults cleared on {inj.channel or 'all valves'}", channel=inj.channel))
        return
    if inj.channel not in CHANNELS:
        fan.event(Event(t, "status", f"ignored run-time fault {inj.mode} on {inj.channel}", severity="warning"))
        return
    ch = CHANNELS.index(inj.channel)
    mag = float(inj.magnitude)
    shape = Step(start_s=t, amplitude=mag if mag != 0.0 else 1.0)
    limit = mag if inj.mode == "hardover" else None
    injected[ch] = ActuatorFault(inj.mode, shape, limit=limit)
    fan.event(Event(t, "fault_onset", f"run-time {inj.mode} {mag:g} on {inj.channel} ({inj.source})",
                    channel=inj.channel, severity="warning"))


def pemfc_metrics(sig: dict, t_s: np.ndarray, cfg: PEMFCRunConfig, ctrl: PEMFCController) -> dict:
    """Tracking RMSE (4.31) of both pressures, the 2 % band after the detection transient, the
    fault-estimate RMSE (6.37) per faulted valve, detections and failure declarations."""
    if t_s.size == 0:
        return {}
    out: dict[str, Any] = {"tracking_rmse": {}, "max_rel_error_after_transient": {}, "detection_rmse": {}}
    onsets = [iv[0] for ivs in cfg.fault_intervals.values() for iv in ivs]
    for name, ref in (("p_h2_atm", "p_h2_ref_atm"), ("p_o2_atm", "p_o2_ref_atm")):
        tru = sig["true_" + name]
        out["tracking_rmse"][name] = tracking_rmse(sig[ref], tru)
        rel = np.abs(tru - sig[ref]) / np.abs(sig[ref])
        mask = np.ones(t_s.size, dtype=bool)
        for t_on in onsets:
            mask &= ~((t_s >= t_on) & (t_s < t_on + TRANSIENT_S))
        out["max_rel_error_after_transient"][name] = float(np.max(rel[mask])) if np.any(mask) else None
    for c in CHANNELS:
        if c in cfg.fault_intervals:
            out["detection_rmse"][c] = detection_rmse(sig[f"fault_true_{c}"], sig[f"fault_est_{c}"])
    out["detections"] = detection_list(ctrl.detector.records)
    out["failures"] = [{"channel": r.name, "t_s": r.t_s, "suspected_since_s": r.suspected_since_s}
                       for r in ctrl.analyzer.records] if ctrl.active else []
    act_iv = {c: v for c, v in cfg.fault_intervals.items() if c in CHANNELS}
    span = max(cfg.dt_s, float(t_s[-1] - t_s[0]))
    out.update(detection_summary(ctrl.detector.records, act_iv, CHANNELS, span))
    return out
