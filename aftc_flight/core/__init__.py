"""Plant-agnostic FDI/FTC core of aftc-flight (numpy/scipy only; never imports jsbsim, rerun, pymavlink).

The method is the seed's (Abbaspour 2018, ch. 3): a model-based residual drives a bank of NNAS
observers (one tanh neuron per channel, weights tuned online by an EKF); the estimate is compared with
a threshold (detection/isolation) and subtracted by the controller (compensation); a fault analyzer
declares failures that compensation cannot cancel.

Sign convention: residuals are **measured minus model-predicted, in the channel's units**; the NNAS
estimate ``M`` converges to the fault in those units (``M -> +0.5`` for a +0.5 fault). The seed's
actuator error ũ = u - (û + M) of (3.33) has the opposite sign (read literally its M converges to -f_a,
which contradicts its own compensation u = ... - M of (3.41)); we use r = û - u so that M -> +f_a.

Public API
----------
NNAS (``nnas``, seed eqs. 3.3-3.26)
    NNASConfig(m=1, n=1, theta0=None, P0=15.0, R0=2e-5, eta=1.0, Q=0.0, r_floor=None (= R0), nonfinite="hold")
                        one channel's configuration (defaults: the seed's chapter-5 values; Q = 0 is the seed).
    tracking_q(m, n), TRACKING_Q
                        process noise per parameter the tests use to track changing faults at 100 Hz.
    NNASBank(configs, engine="compiled"|"python")
                        bank of channels; ``.step(residual) -> NNASStep``, ``.estimate``, ``.snapshot()``,
                        ``.restore(snap)``, ``.reset()``, ``.reset_channel(i)``, ``.run(residuals)``, ``.theta``, ``.P``, ``.R``, ``.rejected``;
                        ``.step_estimates(residual) -> list[float]``: the same update, estimates only (fast path).
                        ``step(r(k))`` returns the estimate M(k+1) of (3.22), which already uses r(k): subtract it
                        at the coming sample. NaN/Inf residuals are held (``valid`` False), never reach θ or P.
    NNASStep            per-channel arrays ``estimate, innovation, margin, eta_bound, eta_ok, margin_ok, valid``.
    NNASSnapshot        immutable full state.
    sigma               the activation (3.4).
    NNASParams, NNASState, nnas_bank_update, nnas_bank_step, nnas_channel_update
                        the kernels over named state (3.3)-(3.26) that every engine runs (the numpy
                        references of the equations are in ``tests/naive.py``).
Detection (``detection``)
    Detector(thresholds, persistence_s, clear_fraction, dt_s, *, names=None, n_channels=None)
                        ``.step(t_s, estimate) -> alarms``; ``.changes``, ``.isolation``, ``.isolated_names``,
                        ``.records`` (DetectionRecord: channel, name, onset_s, detection_s, clear_s), ``.reset()``,
                        ``.snapshot()``/``.restore()``.
Fault library (``faults`` = ``shapes`` + ``modes``)
Fault shapes (``shapes``): each has ``value(t_s)`` and ``values(t_array)``
    Step(start_s, amplitude, end_s=inf), Ramp(start_s, duration_s, amplitude, end_s=inf),
    Triangle(start_s, rise_s, fall_s, amplitude), Sine(start_s, amplitude, frequency_hz, phase_rad=0, offset=0,
    end_s=inf), Square(start_s, amplitude, period_s, duty=0.5, end_s=inf),
    Intermittent(start_s, amplitude, mean_on_s, mean_off_s, seed, end_s=inf), Sum(terms); base FaultShape.
Residuals (``residuals``)
    AffineModel          protocol: ``f(x)``, ``g(x)``, ``h(x)``.
    actuator_residual(model, x, xdot_measured, u_applied)   r = g⁻¹(ẋ - f) - u, (3.33) with the sign above.
    acceleration_residual(model, x, xdot_measured, u_applied)   r = ẋ - f - g u (estimate → g f_a).
    sensor_residual(y_measured, x_hat, model=None)   r = y - h(x̂), (3.35).
    invert_input(g, b)   solve g u = b with a clear error when g is singular.
    place_gain(A, C, poles)   Luenberger gain L (eig(A - LC) = poles) by scipy.signal.place_poles.
    LuenbergerObserver(A, B, C, L, dt_s, x0=None)   (6.10), exact ZOH; ``.step(u, y, o_s) -> r``.
Compensation (``compensation``)
    compensate_deflection(u_nom, M)            u = u_nom - M, (3.41)/(4.29).
    compensate_acceleration(nu, f, g, M_acc)   u = g⁻¹(ν - f - M_acc), (4.29)/(5.22).
    feedback_linearization(nu, f, g)           u = g⁻¹(ν - f), (3.38)/(4.23).
Fault analyzer (``analyzer``, seed Algorithm 1)
    FaultAnalyzer(tolerance, confirmation_s, dt_s, on_failure=None, *, names=None, n_channels=None)
                        ``.step(t_s, alarms, remaining) -> failed``; ``.failed``, ``.records`` (FailureRecord), ``.reset()``,
                        ``.snapshot()``/``.restore()``.
    remaining_fault(u_effective, u_nominal)    ρ = û - u_nom, the fault compensation has not cancelled.
Failure modes (``modes``)
    ACTUATOR_MODES bias, loss_of_effectiveness, stuck, float, hardover; SENSOR_MODES bias, drift, noise, stuck,
    spike, scale, fdi; LINK_MODES delay, dropout. FailureType (MAVLink FAILURE_TYPE), MAVLINK_FAILURE_TYPE
    (kind -> mode -> FailureType), mode_from_mavlink(kind, failure_type).
    apply_actuator_mode(mode, u_cmd, t_s, shape, *, u_onset, position, limit, rate) -> applied value (pure).
    apply_sensor_mode(mode, y_true, t_s, shape, *, rng, y_onset, probability) -> measured value (pure).
    ActuatorFault(mode, shape, position=None, limit=None, rate=inf).apply(u_cmd, t_s)   latches the onset value.
    SensorFault(mode, shape, seed=0, probability=0.05).apply(y_true, t_s)
    LinkFault(mode, shape, dt_s, *, delay_s=0, probability=0, seed=0).transmit(value, t_s)
Metrics (``metrics``)
    tracking_rmse(command, response, mask=None) (4.31); detection_rmse(true_fault, estimate, mask=None) (6.37);
    detection_delays, false_alarms (count, per hour of fault-free time), missed_detections -> [MissedDetection
    (channel, onset_s)], match_faults -> {channel: [FaultMatch]} (overlapping/consecutive faults on one channel:
    a fault starting while the channel is already alarmed is detected with delay 0, ``already_alarmed``),
    isolation_correctness(isolated, faulty), detection_summary(records, faults, channels, duration_s, grace_s=1)
    (``missed_detections`` = channel names, ``missed_faults``, ``fault_detections``).
"""

from .analyzer import FailureRecord, FaultAnalyzer, remaining_fault
from .compensation import compensate_acceleration, compensate_deflection, feedback_linearization
from .detection import DetectionRecord, Detector
from .nnas import (
    TRACKING_Q,
    tracking_q,
    NNASBank,
    NNASConfig,
    NNASSnapshot,
    NNASStep,
    NNASParams,
    NNASState,
    nnas_bank_step,
    nnas_bank_update,
    nnas_channel_update,
    sigma,
)
from .metrics import (
    FaultMatch,
    MissedDetection,
    match_faults,
    detection_delays,
    detection_rmse,
    detection_summary,
    false_alarms,
    isolation_correctness,
    missed_detections,
    tracking_rmse,
)
from .modes import (
    ACTUATOR_MODES,
    LINK_MODES,
    MAVLINK_FAILURE_TYPE,
    SENSOR_MODES,
    ActuatorFault,
    FailureType,
    LinkFault,
    SensorFault,
    apply_actuator_mode,
    apply_sensor_mode,
    mode_from_mavlink,
)
from .residuals import (
    AffineModel,
    LuenbergerObserver,
    acceleration_residual,
    actuator_residual,
    invert_input,
    place_gain,
    sensor_residual,
)
from .shapes import FaultShape, Intermittent, Ramp, Sine, Square, Step, Sum, Triangle

__all__ = [
    "TRACKING_Q", "tracking_q", "NNASBank", "NNASConfig", "NNASSnapshot", "NNASStep",
    "NNASParams", "NNASState", "nnas_bank_step", "nnas_bank_update", "nnas_channel_update", "sigma",
    "DetectionRecord", "Detector",
    "FaultShape", "Intermittent", "Ramp", "Sine", "Square", "Step", "Sum", "Triangle",
    "FailureRecord", "FaultAnalyzer", "remaining_fault",
    "compensate_acceleration", "compensate_deflection", "feedback_linearization",
    "detection_delays", "detection_rmse", "detection_summary", "false_alarms", "isolation_correctness",
    "missed_detections", "tracking_rmse", "match_faults", "FaultMatch", "MissedDetection",
    "ACTUATOR_MODES", "LINK_MODES", "MAVLINK_FAILURE_TYPE", "SENSOR_MODES", "ActuatorFault", "FailureType",
    "LinkFault", "SensorFault", "apply_actuator_mode", "apply_sensor_mode", "mode_from_mavlink",
    "AffineModel", "LuenbergerObserver", "acceleration_residual", "actuator_residual", "invert_input",
    "place_gain", "sensor_residual",
]
