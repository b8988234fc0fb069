"""Runner of the two-area LFC plant (``plant: lfc``): ``run(scenario, controller, ...) -> RunResult``.

One step k (t = k dt), plant and observer integrated exactly (zero-order hold, seed (6.1), (6.10)):

1. measurement ``y = X + α(t) + bias + noise`` (6.35), with α the scripted/injected false data;
2. anomaly detector: ``O_s = NNAS(y - C X̂)``, alarms from the core detector;
3. control ``u = -K y`` (``lqr``, 6.22) or ``u = -K (y - O_s)`` (``resilient``, 6.24);
4. ``X <- Φ X + Γ_u u + Γ_l ΔP_l``; ``X̂ <- Φ_o X̂ + Γ_o [u; y - O_s]``.

Step-record names: ``x<i>_pu`` (measured, i.e. attacked), ``true_x<i>_pu``, ``fault_true_x<i>_pu``
(injected false data), ``fault_est_x<i>_pu`` (O_s), ``alarm_x<i>``, ``u1_pu``, ``u2_pu``,
``load_area1_pu``, ``load_area2_pu``.

Metrics (``RunResult.metrics``): ``detection_rmse`` (6.37) per attacked channel and their mean,
``attacked_state_rmse`` (RMSE of the true attacked state from its zero set-point, the Table 6.1
control column) per channel and mean, ``tracking_rmse`` of every true state, detections, delays,
false alarms, missed detections.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Any, Callable, Sequence

import numpy as np

from aftc_flight.core import Detector, SensorFault, detection_rmse, detection_summary, tracking_rmse
from aftc_flight.runtime import (
    STATUS_DIVERGED,
    STATUS_INTERRUPTED,
    STATUS_OK,
    Event,
    Recorder,
    RunMeta,
    RunResult,
)

from ._common import (
    SinkFan, check_engine, chunk_bounds, detection_list, fault_interval, finish_run, loop_strides, merge_intervals,
    never_stop, onset_steps, replay, restore_detector, time_grid,
)
from .lfc_control import (
    CONTROLLERS,
    AnomalyDetector,
    LFCDetectorDefaults,
    LFCNNASDefaults,
    control_law,
    identifiable_channels,
)
from .lfc_model import LFCDesign, discretize

N = 10
CHANNELS = tuple(f"x{i}" for i in range(1, N + 1))
#: run-time injections accepted (additive false data, pu)
ADDITIVE_MODES = ("bias", "fdi")
#: scripted sensor modes whose measured value is y + s(t) (core ``apply_sensor_mode``): sampled once per run
PRECOMPUTED_MODES = ("bias", "fdi", "drift")
#: |X| beyond this (pu) is declared diverged [E]: 100x the largest attack of the seed's scenarios.
DIVERGED_PU = 200.0


@dataclass(frozen=True)
class LFCRunConfig:
    """Everything a run needs (built from the validated scenario by :func:`config_from_scenario`).

    ``sensor_faults``: (channel index, core mode name, core fault shape, seed) per scripted fault,
    applied in order to the true state by :class:`aftc_flight.core.SensorFault` (6.35).
    """

    name: str
    duration_s: float
    dt_s: float
    t_s: np.ndarray
    x0: np.ndarray
    load_pu: np.ndarray  # (len(t), 2)
    sensor_faults: tuple
    noise_sigma_pu: np.ndarray  # (10,) 1-sigma white measurement noise (scenario ``sensors.noise``)
    bias_pu: np.ndarray  # (10,) constant measurement bias (scenario ``sensors.bias``)
    fault_intervals: dict  # channel -> [(onset_s, end_s)] for the core metrics
    thresholds_pu: np.ndarray
    persistence_s: float
    clear_fraction: float
    design: LFCDesign = field(default_factory=LFCDesign)
    nnas: LFCNNASDefaults = field(default_factory=LFCNNASDefaults)


def config_from_scenario(scenario: Any, seed: int) -> LFCRunConfig:
    """Map the validated :class:`aftc_flight.scenario.model.LFCScenario` onto :class:`LFCRunConfig`."""
    dt = float(scenario.dt_s)
    t = time_grid(float(scenario.duration_s), dt)
    loads = np.column_stack([np.asarray(scenario.command_values("load_area1_pu", t), dtype=float),
                             np.asarray(scenario.command_values("load_area2_pu", t), dtype=float)])
    faults = []
    intervals: dict[str, list] = {}
    for i, fault in enumerate(scenario.faults):
        if fault.kind != "sensor":
            raise ValueError(f"lfc: only sensor (false-data) faults apply, got {fault.kind} {fault.mode} on {fault.channel}")
        fseed = seed + 1000 * (i + 1)
        faults.append((CHANNELS.index(fault.channel), fault.mode, fault.shape_object(fseed), fseed))
        iv = fault_interval(fault, float(scenario.duration_s))
        if iv is not None:
            intervals.setdefault(fault.channel, []).append(iv)
    sigma = np.zeros(N)
    for ch_name, s in scenario.sensors.noise.items():
        sigma[CHANNELS.index(ch_name)] = s
    bias = np.zeros(N)
    for ch_name, b in scenario.sensors.bias.items():
        bias[CHANNELS.index(ch_name)] = b
    det = LFCDetectorDefaults()
    th = np.full(N, det.threshold_pu)
    A = LFCDesign().matrices()[0]
    monitored = {CHANNELS[i] for i in identifiable_channels(A)}
    for ch_name, v in scenario.detector.thresholds.items():
        if ch_name not in monitored:
            raise ValueError(f"lfc: detector threshold on {ch_name!r}: that state is not monitored (an ACE "
                             "integral, in null(A): anomalies there are not identifiable)")
        th[CHANNELS.index(ch_name)] = v
    x0 = np.zeros(N) if scenario.initial.x_pu is None else np.array(scenario.initial.x_pu, dtype=float)
    return LFCRunConfig(
        name=scenario.name, duration_s=float(scenario.duration_s), dt_s=dt, t_s=t, x0=x0, load_pu=loads,
        sensor_faults=tuple(faults), noise_sigma_pu=sigma, bias_pu=bias, fault_intervals=merge_intervals(intervals),
        thresholds_pu=th,
        persistence_s=det.persistence_s if scenario.detector.persistence_s is None else scenario.detector.persistence_s,
        clear_fraction=det.clear_fraction if scenario.detector.clear_fraction is None else scenario.detector.clear_fraction,
    )


def signal_names() -> tuple[str, ...]:
    """Fixed step-record names of an LFC run (see the module docstring)."""
    return (
        tuple(f"{c}_pu" for c in CHANNELS)
        + tuple(f"true_{c}_pu" for c in CHANNELS)
        + tuple(f"fault_true_{c}_pu" for c in CHANNELS)
        + tuple(f"fault_est_{c}_pu" for c in CHANNELS)
        + tuple(f"alarm_{c}" for c in CHANNELS)
        + ("u1_pu", "u2_pu", "load_area1_pu", "load_area2_pu")
    )


def run(scenario: Any, controller: str, *, seed: int, sinks: Sequence[Any] = (),
        should_stop: Callable[[], bool] = never_stop, progress: Callable[[float], None] | None = None,
        engine: str = "compiled") -> RunResult:
    """Run one LFC scenario with ``controller`` in ``("lqr", "resilient")``.

    ``engine="compiled"`` (default) runs the whole time loop in the numba kernel
    :func:`pemfc_lfc.lfc_kernel.lfc_run_steps` (:func:`simulate_compiled`) when it covers the run, else
    falls back to the Python reference loop :func:`simulate` with the reason in
    ``RunMeta.extra["engine_fallback"]``; ``engine="python"`` always runs the reference loop.
    ``RunMeta.extra["engine"]`` says which ran (sinks see it in ``start``).
    """
    check_engine(engine)
    if controller not in CONTROLLERS:
        raise ValueError(f"unknown LFC controller {controller!r}; known: {', '.join(CONTROLLERS)}")
    cfg = config_from_scenario(scenario, seed)
    if engine == "compiled":
        reason = compiled_unsupported(cfg, sinks)
        if reason is None:
            return simulate_compiled(cfg, controller, seed=seed, sinks=sinks, should_stop=should_stop,
                                     progress=progress)
        return simulate(cfg, controller, seed=seed, sinks=sinks, should_stop=should_stop, progress=progress,
                        fallback_reason=reason)
    return simulate(cfg, controller, seed=seed, sinks=sinks, should_stop=should_stop, progress=progress)


def compiled_unsupported(cfg: LFCRunConfig, sinks: Sequence[Any] = ()) -> str | None:
    """Why the compiled engine cannot run this configuration (None when it can).

    Not covered (the Python loop runs instead): sinks that poll run-time injections (MAVLink), a
    scripted sensor-fault mode other than the additive ``bias``/``fdi``/``drift`` (``noise``,
    ``spike``, ``stuck``, ``scale`` go through the core ``SensorFault`` each step), NNAS channels other
    than m = n = 1 or with ``nonfinite="raise"``, or numba missing.
    """
    if any(callable(getattr(s, "poll_injections", None)) for s in sinks):
        return "a sink polls run-time injections"
    for _, mode, _, _ in cfg.sensor_faults:
        if mode not in PRECOMPUTED_MODES:
            return f"sensor fault mode {mode!r} is not compiled"
    c = cfg.nnas.config
    if not (c.m == 1 and c.n == 1) or c.nonfinite != "hold":
        return "NNAS channels other than m = n = 1 with nonfinite='hold' are not compiled"
    from aftc_flight import jit

    if jit.UNAVAILABLE:
        return jit.UNAVAILABLE
    try:
        from . import lfc_kernel  # noqa: F401
    except ImportError as exc:  # numba broken
        return f"numba unavailable ({exc})"
    return None


def _set_up(cfg: LFCRunConfig, seed: int):
    """What both engines start from: the design's matrices and LQR gain (6.21-6.23), the exact
    discretization, the observable channels' detector and anomaly observer (6.10-6.18), the
    pre-drawn sensor noise (``default_rng(seed)``), the sensor faults and their pending onsets.

    Returns ``(A, C, K, phi, gam, monitored, detector, ad, t_arr, n_steps, noise, sensor_faults,
    onset_pending)``.
    """
    design = cfg.design
    A, B, C, D = design.matrices()
    K, _ = design.gains()
    phi, gam = discretize(A, np.hstack([B, D]), cfg.dt_s)
    monitored = identifiable_channels(A)
    detector = Detector(cfg.thresholds_pu[monitored], cfg.persistence_s, cfg.clear_fraction, cfg.dt_s,
                        names=[CHANNELS[i] for i in monitored])
    ad = AnomalyDetector(design, cfg.dt_s, cfg.nnas, detector)
    rng = np.random.default_rng(seed)
    t_arr = cfg.t_s
    n_steps = t_arr.size
    noise = rng.standard_normal((n_steps, N)) * cfg.noise_sigma_pu if np.any(cfg.noise_sigma_pu) else None
    sensor_faults = [(ch, SensorFault(mode, shape, seed=fseed)) for ch, mode, shape, fseed in cfg.sensor_faults]
    onset_pending = {CHANNELS[ch]: float(sf.shape.onset_s) for ch, sf in reversed(sensor_faults)}
    return A, C, K, phi, gam, monitored, detector, ad, t_arr, n_steps, noise, sensor_faults, onset_pending


def simulate(cfg: LFCRunConfig, controller: str, *, seed: int, sinks: Sequence[Any] = (),
             should_stop: Callable[[], bool] = never_stop, progress: Callable[[float], None] | None = None,
             fallback_reason: str | None = None) -> RunResult:
    """The Python reference loop on an internal config (see :func:`run`).

    ``fallback_reason``: why the compiled engine was not used (recorded in ``RunMeta.extra``).
    """
    wall0 = time.perf_counter()
    design = cfg.design
    _, C, K, phi, gam, monitored, detector, ad, t_arr, n_steps, noise, sensor_faults, onset_pending = \
        _set_up(cfg, seed)
    gam_u, gam_l = gam[:, :2], gam[:, 2:]
    # additive modes (y + s(t), core apply_sensor_mode) are a function of time only: their shape is
    # sampled once (vectorised ``values``); the other modes go through SensorFault every step, in order
    fault_path = [(ch, sf.shape.values(t_arr).tolist() if sf.mode in PRECOMPUTED_MODES else None, sf)
                  for ch, sf in sensor_faults]
    names = signal_names()
    rec = Recorder(names, n_steps)
    fan = SinkFan(sinks)
    meta = RunMeta(
        scenario_name=cfg.name, plant="lfc", controller=controller, dt_s=cfg.dt_s, duration_s=cfg.duration_s,
        signal_names=names, fdi_channels=tuple(CHANNELS[i] for i in monitored),
        thresholds={CHANNELS[i]: float(cfg.thresholds_pu[i]) for i in monitored},
        extra={"K": K.tolist(), "observer_poles": list(design.observer_poles), "engine": "python",
               "engine_fallback": fallback_reason},
    )
    fan.start(meta)
    poll_every, progress_every = loop_strides(cfg.dt_s)
    injected = np.zeros(N)
    x = cfg.x0.copy()
    status, status_t, message = STATUS_OK, None, ""
    loads = cfg.load_pu
    gam = np.hstack([gam_u, gam_l])  # plant input [u; ΔP_l]
    lim2 = DIVERGED_PU * DIVERGED_PU
    t_list = t_arr.tolist()
    bias = cfg.bias_pu
    has_bias = bool(np.any(bias))
    row = np.empty(len(names))
    for k in range(n_steps):
        t = t_list[k]
        if should_stop():
            status, status_t, message = STATUS_INTERRUPTED, t, "stopped on request"
            break
        if fan.pollers and k % poll_every == 0:
            for inj in fan.poll(t):
                injected = _apply_injection(injected, inj, t, fan)
        if onset_pending:
            for ch, t_on in list(onset_pending.items()):
                if t >= t_on - 1e-12:
                    fan.event(Event(t, "fault_onset", f"scripted false data on {ch}", channel=ch, severity="warning"))
                    del onset_pending[ch]
        y_f = x + injected
        for ch, vals, sf in fault_path:
            if vals is None:
                y_f[ch] = sf.apply(y_f[ch], t)
            else:
                y_f[ch] += vals[k]
        alpha = y_f - x  # false data (6.35): what the faults add to the true state
        y = y_f + bias if has_bias else y_f
        if noise is not None:
            y = y + noise[k]
        o_s = ad.measure(t, y)
        for ch_i, kind, t_c in detector.changes:
            name = detector.names[ch_i]
            fan.event(Event(t_c, kind, f"{kind} on {name} (|O_s| {abs(o_s[monitored[ch_i]]):.3f} pu)",
                            channel=name, severity="warning" if kind == "detection" else "info"))
        u = control_law(controller, K, y, o_s)
        load = loads[k]
        row[0:10] = y
        row[10:20] = x
        row[20:30] = alpha
        row[30:40] = o_s
        row[40:50] = ad.alarms
        row[50:52] = u
        row[52:54] = load
        rec.append_row(t, row)
        fan.step(t, names, row)
        if not float(x @ x) < lim2:  # also catches NaN/Inf
            status, status_t, message = STATUS_DIVERGED, t, f"state left +-{DIVERGED_PU} pu"
            fan.event(Event(t, "status", message, severity="error"))
            break
        if progress is not None and k % progress_every == 0:
            progress(t)
        if k + 1 < n_steps:
            x = phi @ x + gam @ np.concatenate([u, load])
            ad.propagate(u, y)
    sig = rec.signals()
    metrics = lfc_metrics(sig, cfg, detector)
    return finish_run(fan, rec, name=cfg.name, plant="lfc", controller=controller, status=status,
                      status_t=status_t, message=message, wall0=wall0, signals=sig, metrics=metrics)


def simulate_compiled(cfg: LFCRunConfig, controller: str, *, seed: int, sinks: Sequence[Any] = (),
                      should_stop: Callable[[], bool] = never_stop,
                      progress: Callable[[float], None] | None = None) -> RunResult:
    """The compiled engine: the time loop of :func:`simulate` in :func:`pemfc_lfc.lfc_kernel.lfc_run_steps`.

    Same set-up (design, discretization, observer, NNAS initial state, detector, pre-drawn noise from
    ``default_rng(seed)`` exactly as :func:`simulate` draws it, additive faults sampled with the
    shapes' ``values``), same records, metrics and :class:`~aftc_flight.runtime.Event` objects (built
    after each kernel call from its change flags), same order of events and rows to the sinks.

    Sinks, ``should_stop`` and ``progress`` are served between kernel calls: the kernel runs in
    chunks of 0.1 s of simulated time (the Python loop's progress stride), ``should_stop`` is asked
    before each chunk (the Python loop asks every step, so a stop lands up to 0.1 s later), and the
    chunk's rows and events go to the sinks before ``progress`` is called. Without sinks, progress
    and stop callback the whole run is one kernel call. Sinks that poll run-time injections are not
    served here (:func:`compiled_unsupported`: :func:`run` falls back to :func:`simulate`).
    """
    from aftc_flight import jit
    from aftc_flight.core.detection import detector_state_view

    from .lfc_kernel import BAD_ESTIMATE, DIVERGED, N_ROW, lfc_run_steps

    wall0 = time.perf_counter()
    design = cfg.design
    _, C, K, phi, gam, monitored, detector, ad, t_arr, n_steps, noise, sensor_faults, onset_pending = \
        _set_up(cfg, seed)
    f_ch = np.array([ch for ch, _ in sensor_faults], dtype=np.int64)
    f_vals = (np.array([np.asarray(sf.shape.values(t_arr), dtype=float) for _, sf in sensor_faults])
              if sensor_faults else np.zeros((0, n_steps)))
    names = signal_names()
    fan = SinkFan(sinks)
    meta = RunMeta(
        scenario_name=cfg.name, plant="lfc", controller=controller, dt_s=cfg.dt_s, duration_s=cfg.duration_s,
        signal_names=names, fdi_channels=tuple(CHANNELS[i] for i in monitored),
        thresholds={CHANNELS[i]: float(cfg.thresholds_pu[i]) for i in monitored},
        extra={"K": K.tolist(), "observer_poles": list(design.observer_poles), "engine": "compiled",
               "engine_fallback": None},
    )
    fan.start(meta)
    _, progress_every = loop_strides(cfg.dt_s)
    nm = monitored.size
    bank = ad.bank  # the core kernels' buffers (fresh state); named views inside the kernel
    det_s = detector.state_buffer.copy()
    dst = jit.python(detector_state_view)(det_s, nm)
    x = np.array(cfg.x0, dtype=float)
    x_hat = np.array(ad.observer.x_hat, dtype=float)
    obs = ad.observer
    rows = np.empty((n_steps, N_ROW))
    changes = np.zeros((n_steps, nm), dtype=np.int8)
    onsets = np.full((n_steps, nm), np.nan)
    noise_arr = noise if noise is not None else np.zeros((1, N))
    args_tail = (t_arr, x, x_hat, np.zeros(N), f_ch, np.ascontiguousarray(f_vals), np.asarray(cfg.bias_pu, float),
                 bool(np.any(cfg.bias_pu)), noise_arr, noise is not None, np.ascontiguousarray(C, dtype=float),
                 bool(ad._c_identity), monitored.astype(np.int64), bank.dims, bank.params_buffer.copy(),
                 bank.state_buffer.copy(), detector.params_buffer.copy(), det_s, np.ascontiguousarray(K),
                 controller == "resilient",
                 np.ascontiguousarray(phi), np.ascontiguousarray(gam), np.ascontiguousarray(obs.Fd),
                 np.ascontiguousarray(ad._gd_u), np.ascontiguousarray(ad._gd_y), np.ascontiguousarray(cfg.load_pu),
                 DIVERGED_PU * DIVERGED_PU, rows, changes, onsets)
    chunked = bool(fan.sinks) or progress is not None or should_stop is not never_stop
    status, status_t, message = STATUS_OK, None, ""
    pending = [(t_on, ch) for ch, t_on in onset_pending.items()]
    n_done = 0
    for k0, k1 in chunk_bounds(n_steps, progress_every, chunked):
        if should_stop():
            status, status_t, message = STATUS_INTERRUPTED, float(t_arr[k0]), "stopped on request"
            break
        code, k_next, bad = lfc_run_steps(k0, k1, *args_tail)
        if code == BAD_ESTIMATE:
            raise ValueError(f"Detector.step: non-finite estimate on channel {detector.names[bad]!r} "
                             f"at t={float(t_arr[k_next])}")
        n_done = k_next
        pre: dict = {}
        post: dict = {}
        for k, ch in onset_steps(t_arr, pending, k_next):
            if k >= k0:
                pre.setdefault(k, []).append(Event(float(t_arr[k]), "fault_onset", f"scripted false data on {ch}",
                                                   channel=ch, severity="warning"))
        ks, js = np.nonzero(changes[k0:k_next])
        for k, j in zip((ks + k0).tolist(), js.tolist()):
            kind = "detection" if changes[k, j] == 1 else "clear"
            name = detector.names[j]
            t_c = float(t_arr[k])
            pre.setdefault(k, []).append(Event(
                t_c, kind, f"{kind} on {name} (|O_s| {abs(rows[k, 30 + monitored[j]]):.3f} pu)",
                channel=name, severity="warning" if kind == "detection" else "info"))
        if code == DIVERGED:
            t_d = float(t_arr[k_next - 1])
            status, status_t, message = STATUS_DIVERGED, t_d, f"state left +-{DIVERGED_PU} pu"
            post[k_next - 1] = [Event(t_d, "status", message, severity="error")]
        replay(fan, names, t_arr, rows, k0, k_next, pre, post)
        if code == DIVERGED:
            break
        if progress is not None and (k_next - 1) % progress_every == 0:
            progress(float(t_arr[k_next - 1]))
    restore_detector(detector, t_arr, changes[:n_done], onsets[:n_done], dst.alarm, dst.count, dst.run_start)
    rec = Recorder(names, max(1, n_done))
    rec.append_block(t_arr[:n_done], rows[:n_done])
    sig = rec.signals()
    metrics = lfc_metrics(sig, cfg, detector)
    return finish_run(fan, rec, name=cfg.name, plant="lfc", controller=controller, status=status,
                      status_t=status_t, message=message, wall0=wall0, signals=sig, metrics=metrics,
                      engine="compiled")


def _apply_injection(injected: np.ndarray, inj: Any, t: float, fan: SinkFan) -> np.ndarray:
    """Run-time injection: ``bias``/``fdi`` add ``magnitude`` on the channel from now; ``clear`` removes."""
    out = injected.copy()
    if inj.clear:
        if inj.channel is None:
            out[:] = 0.0
        else:
            out[CHANNELS.index(inj.channel)] = 0.0
        fan.event(Event(t, "fault_end", f"run-time faults cleared on {inj.channel or 'all channels'}", channel=inj.channel))
        return out
    if inj.channel not in CHANNELS or inj.mode not in ADDITIVE_MODES:
        fan.event(Event(t, "status", f"ignored run-time fault {inj.mode} on {inj.channel}", severity="warning"))
        return out
    out[CHANNELS.index(inj.channel)] += inj.magnitude
    fan.event(Event(t, "fault_onset", f"run-time {inj.mode} {inj.magnitude:g} pu on {inj.channel} ({inj.source})",
                    channel=inj.channel, severity="warning"))
    return out


def lfc_metrics(sig: dict, cfg: LFCRunConfig, detector: Detector) -> dict:
    """Table 6.1 quantities and detection statistics with the core metrics (see the module docstring)."""
    n = sig["x1_pu"].size
    if n == 0:  # stopped before the first step: nothing to measure
        return {}
    attacked = [c for c in CHANNELS if np.any(sig[f"fault_true_{c}_pu"] != 0.0)]
    zero = np.zeros(n)
    det_rmse = {f"{c}_pu": detection_rmse(sig[f"fault_true_{c}_pu"], sig[f"fault_est_{c}_pu"]) for c in attacked}
    state_rmse = {f"{c}_pu": tracking_rmse(zero, sig[f"true_{c}_pu"]) for c in attacked}
    out: dict[str, Any] = {
        "tracking_rmse": {f"{c}_pu": tracking_rmse(zero, sig[f"true_{c}_pu"]) for c in CHANNELS},
        "detection_rmse": det_rmse,
        "detection_rmse_mean": float(np.mean(list(det_rmse.values()))) if det_rmse else None,
        "attacked_state_rmse": state_rmse,
        "attacked_state_rmse_mean": float(np.mean(list(state_rmse.values()))) if state_rmse else None,
        "max_abs_fault_est_pu": {f"{c}_pu": float(np.max(np.abs(sig[f"fault_est_{c}_pu"]))) for c in CHANNELS},
        # the two cells of the seed's Table 6.1 this run gives (AD from the resilient run)
        "table_6_1": {"rmse_ad": None, "rmse_control": None},
        "detections": detection_list(detector.records),
    }
    out["table_6_1"] = {"rmse_ad": out["detection_rmse_mean"], "rmse_control": out["attacked_state_rmse_mean"]}
    if n:
        out.update(detection_summary(detector.records, cfg.fault_intervals, detector.names,
                                     float(sig_time_span(cfg, n))))
    return out


def sig_time_span(cfg: LFCRunConfig, n: int) -> float:
    """Simulated span of ``n`` recorded samples (for false-alarm rates of interrupted runs)."""
    return max(cfg.dt_s, (n - 1) * cfg.dt_s) if n > 1 else cfg.dt_s
