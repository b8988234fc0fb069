"""Controller gains and FDI settings for the YF-22, chosen once for the plant (not per scenario).

Reasoning
---------
* **Inner loop** (seed eq. (4.24)), ω_p = ω_q = ω_r = 12 rad/s. With an exact inversion the rate loop
  is an integrator K/s in series with the actuator of eq. (4.30) (lag 0.0424 s, delay 0.02 s, plus one
  frame of computation at 120 Hz). The phase lost at the crossover K is K·(0.0424 + 0.02 + 0.008) ≈
  0.85 rad at K = 12 rad/s, leaving ≈ 41° of phase margin, and ≈ 29° if the onboard model
  under-estimates the effectiveness by 20 % (crossover 15 rad/s). Fault-free paper-base flight
  (bank and α doublets, no fault) gave μ RMSE 0.28/0.23/0.17° for (inner, outer) = (10, 2.5), (12, 3),
  (14, 3.5); 14 rad/s was rejected for its ≈ 19° margin in that model-error case.
* **Outer loop** (eq. (4.26)), ω_β = ω_α = ω_μ = 3 rad/s: a factor 4 below the inner loop, the usual
  time-scale separation of two-loop NDI (Snell et al. 1992 use 2–3× to 5×). The command derivative is
  fed forward (see :func:`aftc_flight.controllers.ndi_kernel.rate_command`), and an integral term
  in the seed's PI form (3.39) with critical damping k2 = k1²/4 (≈1.56 s⁻²) removes the steady error
  left by any constant unmodelled moment (a lagging fault estimate, model error); clamped at 0.2 rad·s.
  All four controllers share these outer-loop settings. Re-examined in moderate turbulence and not
  changed (seed 7, 40 s fault-free β/α/μ RMSE, deg): ω_outer = 4 rad/s lowers every controller's
  turbulence floor (NDI 0.879/0.439/1.514 → 0.824/0.420/1.308, active FTC 0.768/0.559/0.592 →
  0.736/0.515/0.607, with the 0.1 s lead filter) but NDI's response to the one-rudder hardover and
  the stabilator float falls faster than the floor (plain β 1.25 → 1.06°, α 0.65 → 0.54°), and 5 rad/s
  leaves a separation of 2.4 from the inner loop. It stays at 3 rad/s on the separation argument;
  raised to 4 rad/s the active/NDI ratios of those two cases would get worse (0.67 → 0.76, 0.88 → 0.99).
* **Rate-command limits**: |p_c| ≤ 120°/s, |q_c| ≤ 50°/s, |r_c| ≤ 40°/s keep the inner loop inside what
  the surfaces can give at 41 m/s even when the outer loop sees a large error after a fault.
* **Airspeed**: PI on throttle, kp = 0.05 /(m/s), ki = 0.01 /(m/s·s), a slow loop (time constant of
  tens of seconds) that only holds the flight condition.
* **INDI** (Sieberling et al. 2010): same inner/outer gains as NDI for a like-for-like comparison;
  synchronized second-order filter ω_n = 40 rad/s, ζ = 0.7 on both the angular acceleration and the
  surface-position feedback (ω_n sits above the 12 rad/s rate loop and below the 60 Hz Nyquist limit).
* **Adaptive FTC** (ref. [178] reconstruction, see :mod:`aftc_flight.controllers.adaptive`): RBF
  network of 5 centres per axis over ±30°/s of rate error (width 10°/s) plus a bias neuron;
  adaptation gain Γ = K²/4 = 36 with K the 12 rad/s inner gain (the error/weight loop
  s² + K s + Γ is then critically damped for a unit feature), σ-modification 0.02 (a constant
  disturbance d is learnt as d/(1 + Kσ) = 81 % of it). Sensitivity, reported rather than hidden: σ =
  0.05 (62 %) loses control in the paper aileron case; σ = 0.005 (94 %) drifts in turbulence (β RMSE
  3.2° in the 120 s fault-free flight instead of 1.5°) and loses the rudder-hardover case (μ 30°);
  σ = 0.02 does neither. Weight bound
  500 rad/s² (above the ≈100 rad/s² a 55° aileron fault produces), alarm on ‖ω − ω_c‖ > 4°/s held 0.1 s.
  Being an integrator on the error, it follows a ramping fault with a lag of rate/Γ.
* **Filtered-gyro angular acceleration** (sensor model): second-order low-pass ω_n = 40 rad/s, ζ = 0.7
  before differentiation, shared by the FDI's synchronized prediction.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

DEG = math.pi / 180.0


def _arr(*v: float) -> np.ndarray:
    a = np.array(v, dtype=float)
    a.setflags(write=False)
    return a


@dataclass(frozen=True)
class FlightGains:
    """Gains of the two-loop NDI and the airspeed loop (see module docstring for the reasoning)."""

    inner_ps: np.ndarray = field(default_factory=lambda: _arr(12.0, 12.0, 12.0))
    outer_ps: np.ndarray = field(default_factory=lambda: _arr(3.0, 3.0, 3.0))  # [β, α, μ]
    rate_cmd_max_radps: np.ndarray = field(default_factory=lambda: _arr(120 * DEG, 50 * DEG, 40 * DEG))
    vt_kp_per_mps: float = 0.05
    vt_ki_per_mps_s: float = 0.01
    vt_integ_max_mps_s: float = 40.0
    feedforward: bool = True
    outer_integral: bool = True
    outer_integ_max_rad_s: float = 0.2
    indi_filter_wn_radps: float = 40.0
    indi_filter_zeta: float = 0.7


@dataclass(frozen=True)
class AdaptiveGains:
    """Reconstruction of ref. [178] (see :mod:`aftc_flight.controllers.adaptive`)."""

    centres_per_axis: int = 5
    centre_span_radps: float = 30 * DEG  # centres spread over ±span of the rate error
    width_radps: float = 10 * DEG
    gamma: float = 36.0
    sigma_mod: float = 0.02
    alarm_threshold_radps: float = 4 * DEG
    alarm_persistence_s: float = 0.1
    w_max_radps2: float = 500.0


@dataclass(frozen=True)
class FDISettings:
    r"""NNAS actuator FDI (seed eq. (4.20)) and detection settings for the YF-22 channels.

    Thresholds are in channel deflection units (rad) and apply to the detection statistic, the NNAS
    estimate M low-passed with ``detection_filter_s`` (the seed detects on M itself; in turbulence M
    follows the gust-induced moments the model does not capture). Measured in the 120 s fault-free
    moderate-turbulence flight of ``scenarios/realistic/fault_free_120s.yaml`` over four gust histories
    (seeds 1, 2, 3, 7; the run's seed also seeds JSBSim's turbulence): max |M| is 2.5–3.1 / 1.5–1.8 /
    1.8–2.8° raw and 1.58–1.65 / 0.85–1.04 / 0.63–0.92° after the 0.25 s low-pass,
    aileron/elevator/rudder (the aileron figure is mostly the 20 % control-effectiveness model error
    during the bank doublets). Thresholds: 2.0° aileron (1.2× the worst of the four), 1.5° elevator
    (1.44×), 1.5° rudder (1.6×); zero false alarms in all four.
    History, stated rather than hidden: before the sensor model's gyros measured the inertial body
    rates (they read JSBSim's air-relative rates, whose derivative carries the Dryden rotational
    gusts, several rad/s² that no moment produces) and before the one-frame synchronisation of
    :class:`~aftc_flight.controllers.filters.SyncFilter`, the same flight gave 6.6/4.1/42° raw and
    1.3/0.8/2.9° filtered, which forced a 4.5° rudder threshold and missed a 60 % rudder loss.
    Noise-free (paper) flights have |M| < 0.01° without a fault: the same thresholds apply.

    Surface position feedback (``surface_monitor``, see :mod:`aftc_flight.controllers.active_ftc`
    step 6): the onboard actuator model reproduces JSBSim's actuator to 1e-9 rad, so a healthy surface
    has a zero position residual; the alarm threshold ``surface_alarm_rad`` = 1° is 2–3× the accuracy
    of a hobby-servo potentiometer (≈ 0.3–0.5°, an estimate), and a surface is declared failed when
    it departs by more than ``surface_mismatch_rad`` = 3° both from its command and from the
    uncompensated command for ``compensation_window_s + failure_persistence_s`` = 0.5 s.

    Gain form (``gain_*``, :mod:`aftc_flight.controllers.active_ftc` step 7): θ = M / deflection over
    a 5 s exponential window, alarm when |θ| exceeds 0.45 (elevator) / 0.5 (rudder) with at least
    0.5° rms deflection. In 5 s windows of the 120 s fault-free flight θ is −0.16…−0.24 (elevator)
    and −0.23…−0.36 (rudder); the healthy value is −0.17, the 20 % optimistic model, the rest is the
    closed-loop correlation of the deflection with the gust moments it fights; with the 60 % rudder
    loss θ is −0.65…−0.69 (expected 0.4/1.2 − 1 = −0.67). Off on the aileron (None): its fault-free θ
    spans −0.17…−0.71 (the roll gusts the ailerons fight), overlapping any loss below ≈ 70 %.

    Alternatives measured on the realistic set and not adopted (figures of this paragraph with the
    earlier ``lead_filter_s`` = 0.1 s): ``compensate = "isolated"`` (M applied
    only while alarmed) loses the always-on compensation of the 20 % model error (fault-free 40 s μ
    RMSE 1.51° instead of 0.59°, paper aileron μ 0.56° > 0.25°); ``actuator_lead = False`` helps α a
    little (float case 0.54° vs 0.57°) and costs the aileron cases (bias step μ 0.80° vs 0.63°,
    intermittent 2.02° vs 1.27°).

    Lead filter (``lead_filter_s`` = 0.04 s, was 0.1 s): the compensation :math:`M + \tau\dot M_f`
    with :math:`\dot M_f` the difference of M through a first-order filter of time constant
    :math:`T_f` is the lead :math:`((T_f + \tau)s + 1)/(T_f s + 1)`, :math:`\tau` = 0.0707 s (lag +
    delay + one frame). It inverts the actuator of eq. (4.30) only below :math:`1/T_f`; with 0.1 s
    that is 10 rad/s, under the 12 rad/s inner-loop crossover, so the fault estimate reached the
    surface late inside the loop's own band. :math:`T_f` = 0.04 s puts the filter pole at 25 rad/s,
    ≈ 2× the crossover and at the actuator's own corner (1/0.0424 s = 23.6 rad/s); the
    high-frequency gain of the lead is then (0.04 + 0.0707)/0.04 = 2.8 (1.7 before). Measured
    (seed 7, moderate turbulence, before → after): fault-free 40 s β/α/μ 0.768/0.559/0.592 →
    0.763/0.558/0.515°; 120 s fault-free μ lower on all of seeds 1–8 (0.59–0.66 → 0.50–0.56°),
    zero false alarms on all eight (raw max |M| within 0.16° of before); rms surface-command rate
    aileron/stabilator/rudder 24/22/33 → 29/25/44°/s (NDI 18/19/17, INDI 15/13/34); paper cases
    unchanged to ±0.01° (aileron μ 0.232 → 0.222°). Faster filters go on improving μ a little
    (T_f = 0.02 s: fault-free μ 0.48°) for a rudder rate of 59°/s and a lead gain of 4.5, noise
    the actuators pay for: not taken. NNAS settings (R0 5e-6…2e-3, P0 1.5/15, Q 1e-4…3e-3) change
    no realistic RMSE by more than 0.02°: the NNAS estimate follows the residual well inside the
    loop's band, so the compensation's bandwidth is set by the residual's filters and this lead.

    Compensation after a declaration (``compensate_after_declaration`` = True, step 8 of
    :mod:`aftc_flight.controllers.active_ftc`): the declared surface's measured position in the
    residual (4.20) and the channel's compensation (4.29) kept on, instead of the seed's switch-off.
    Measured (moderate turbulence, scenario seed, off → on): right aileron stuck μ 1.305 → 0.571°
    (β 0.763/0.763, α 0.557/0.558); seeds 1–4 μ 1.43/1.33/1.36/1.20 → 0.56/0.56/0.50/0.53°;
    left-rudder hardover β 0.828 → 0.778° (μ 0.528 → 0.531), seeds 1–4 β 0.81/0.85/0.72/0.90 →
    0.75/0.79/0.69/0.85° (μ within +0.016°); every other realistic case, the paper cases and the
    120 s fault-free flight (seeds 1–4, 0 false alarms either way) are unchanged, no surface being
    declared there. The NNAS estimate M at the declaration (stuck aileron): mean 4.96° over the 0.3 s
    before, then mean 0.74° (max 3.9°) over the first 0.2 s after, 0.11° (range −0.39…0.51°) over
    0.2–0.5 s, and within ±0.5° (the turbulence-driven level) from 0.5 s on: the EKF with the tracking
    Q drops the stuck surface's part in about 0.2 s by itself. The reported ``fault_est`` (M plus the
    declared surface's part) then reads 3.88–3.90° from 0.5 s on as with the setting off, with a peak
    of 8.1° in the first 0.2 s (the transit). Not adopted: resetting the channel's NNAS state to its
    initial values at the declaration (measured with the lead's derivative held across the reset):
    stuck aileron μ 0.610° (seeds 1–4 0.59–0.69°) and hardover β 0.788° (seeds 1–4 0.69–0.87°), worse
    than without the reset (0.571°, 0.50–0.56°; 0.778°, 0.69–0.85°): the fresh network's start-up
    (θ0 = (2, 2, 2)) costs more than the 0.2 s transit it replaces.

    Re-admission (``readmit_s`` = 2 s, ``readmit_rad`` = 0.5°, ``readmit_max`` = 2; step 9 of
    :mod:`aftc_flight.controllers.active_ftc`): a declared surface, commanded to its trim, goes back
    into the allocation once its filtered position residual has stayed under 0.5° for 2 s. Chosen
    once: 0.5° is half the position alarm threshold (a surface at its command to servo accuracy),
    2 s is four failure windows (0.5 s), long enough that a surface following one constant command is
    not a coincidence of a moving fault. Measured (seed 7): the 90 % aileron command dropout
    (10–30 s) declares both ailerons at 27.4 s and re-admits them at 30.0 s; the flight that crashed
    at 36.9 s with the permanent declaration (and its frozen 10° command) is completed, μ RMSE 8.36°
    over 40 s (NDI 1.73°, INDI 1.21°: the active FTC still loses during the dropout itself, its NNAS
    compensating a fault of the link), 0.71° from 32 s (NDI 1.89°). No other realistic or paper case
    changes (no surface is re-admitted there; stuck 5°, hardover 10°/30°, floating surfaces stay
    away from their trim command).

    Where this loses, over seeds 0–7 of the aileron command dropout (``aftc-flight campaign``): μ RMSE
    18.4 ± 7.3° and 2 of 8 flights diverged (NDI 1.89 ± 0.16°, INDI 1.59 ± 1.03°, none lost): the
    NNAS reads the held commands as an actuator fault and the compensation's actuator lead (2.8×
    at high frequency) feeds it back through a surface that is not following. Measured and not
    adopted: switching the lead off on a channel for 1 s whenever a surface's position residual
    departs by more than ``surface_alarm_rad`` from its own 1 s average (the surface is not
    following dynamically): dropout seeds 0–7 μ 1.3–4.2°, none diverged; but the intermittent
    aileron fault 1.01 → 1.86°, the stuck aileron 0.57 → 0.68°, the bias step 0.54 → 0.60°, and by
    construction the gate also opens on any fault ramp faster than 1°/s (the paper triangles), the
    case the lead exists for. Clipping the compensation to the channel travel does not help (2/8
    diverged). The NNAS is an actuator-fault method; telling a link fault from an intermittent
    actuator fault needs information the loop does not have (link sequence numbers, servo echoes).

    Stale gyro samples (``stale_settle_s`` = 0.15 s, step 10 of
    :mod:`aftc_flight.controllers.active_ftc`): the settling time 4/(ζω_n) of the filtered-gyro
    derivative (40 rad/s, ζ 0.7), chosen from the filter, not from a flight. Measured (seed 7): the
    90 % q-measurement dropout α RMSE 3.84° → 0.48° (NDI 0.44°, INDI 0.63°), false alarms 2 → 0;
    no other shipped case has a measurement link, so none changes (a command link gives the
    controller no sample age).

    Command-path delay identification (``delay_max_s`` = 0.3 s, ``delay_window_s`` = 2 s,
    ``delay_ratio`` = 0.25, ``delay_min_rate_radps`` = 3°/s, ``delay_persistence_s`` = 0.3 s; step 11
    of :mod:`aftc_flight.controllers.active_ftc`). Chosen once: 0.3 s covers every delay a controller
    of this bandwidth could still fly with (NDI breaks at 0.15 s), 2 s is four failure windows, 0.25
    asks the identified lag to remove three quarters of the mismatch, 3°/s RMS is far above the
    healthy mismatch (1e-9 rad: the onboard actuator model reproduces JSBSim's) and far below a
    delayed manoeuvre's, 0.3 s of persistence is what a 90 % command dropout's coincidental fits
    never reach (they last 0.08–0.25 s on seeds 0, 2, 6; without the persistence seed 6 of that case
    diverged). Measured (seed 7, rudder command delay from 10 s; β RMSE active without → with the
    identification, NDI, INDI): 50 ms 5.12 → 1.05 (0.88, 4.25), identified ≈ 11.0 s; 100 ms 8.74 → 1.90
    (0.91, 9.30); 200 ms (the shipped case) 18.2 → 16.9 (16.3, 14.8). Without the persistence the
    same flights gave 0.82 / 1.60 / 16.8 (faster), at the cost of the dropout seed. Every other
    shipped scenario (paper, realistic, 120 s fault-free) is unchanged: no delay is identified.
    Measured and not taken: comparing positions instead of their frame-to-frame changes identifies a
    spurious delay at the onset of a growing additive fault (paper rudder triangle β 0.045 → 0.054°).
    """

    channels: tuple[str, ...] = ("aileron", "elevator", "rudder")
    thresholds_rad: np.ndarray = field(default_factory=lambda: _arr(2.0 * DEG, 1.5 * DEG, 1.5 * DEG))
    detection_filter_s: float = 0.25
    persistence_s: float = 0.1
    clear_fraction: float = 0.5
    # NNAS (seed ch. 5 initial values; Q from the core's tracking value)
    P0: float = 15.0
    theta0: tuple[float, float, float] = (2.0, 2.0, 2.0)
    R0: float = 2e-5
    eta: float = 1.0
    Q: float = 1e-3
    # "always": u = u_nom - M on every channel at every step (seed 4.29); "isolated": only on alarmed channels
    compensate: str = "always"
    # compensation lead for the actuator dynamics (see aftc_flight.controllers.active_ftc)
    actuator_lead: bool = True
    lead_filter_s: float = 0.04
    # fault analyzer (Algorithm 1): analytic compensation first, then declare failure
    compensation_window_s: float = 0.2
    surface_mismatch_rad: float = 3.0 * DEG
    failure_persistence_s: float = 0.3
    # per-surface position residual (surface position feedback vs the onboard actuator model)
    surface_monitor: bool = True
    surface_alarm_rad: float = 1.0 * DEG
    # gain (multiplicative) form of the estimate: window, thresholds on |theta| (None = off), excitation
    gain_window_s: float = 5.0
    gain_thresholds: tuple = (None, 0.45, 0.5)
    gain_min_deflection_rad: float = 0.5 * DEG
    # after a surface is declared failed: its measured position in the residual (4.20) and the channel's
    # compensation (4.29) kept on (step 8 of aftc_flight.controllers.active_ftc); False = seed's switch-off
    compensate_after_declaration: bool = True
    # re-admission of a declared surface (step 9 of aftc_flight.controllers.active_ftc): commanded to its
    # trim, it is taken back into the allocation once its filtered position residual has stayed under
    # readmit_rad for readmit_s; at most readmit_max times per surface and flight (then the declaration
    # latches). readmit_s = 0: a declaration is permanent (and the last command is frozen, as before)
    readmit_s: float = 2.0
    readmit_rad: float = 0.5 * DEG
    readmit_max: int = 2
    # stale gyro samples (step 10 of aftc_flight.controllers.active_ftc): a channel whose residual uses a
    # gyro sample older than this step's (Measured.omega_age_s > 0) holds its NNAS and analyzer updates,
    # and for stale_settle_s after the last stale sample (the filtered derivative's settling); 0 = off
    stale_settle_s: float = 0.15
    # command-path delay identification (step 11 of aftc_flight.controllers.active_ftc): per surface, the
    # extra delay 0..delay_max_s that best explains the surface position's frame-to-frame changes by the
    # actuator model's (exponential window delay_window_s), accepted when it leaves less than delay_ratio
    # of the no-delay mismatch and that mismatch is at least delay_min_rate_radps (RMS), for
    # delay_persistence_s in a row; 0 = off
    delay_max_s: float = 0.3
    delay_window_s: float = 2.0
    delay_ratio: float = 0.25
    delay_min_rate_radps: float = 3.0 * DEG
    delay_persistence_s: float = 0.3


DEFAULT_GAINS = FlightGains()
DEFAULT_ADAPTIVE = AdaptiveGains()
DEFAULT_FDI = FDISettings()
