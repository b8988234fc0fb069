r"""Active FTC: two-loop NDI + NNAS actuator FDI + compensation + reallocation (seed sec. 4.3–4.4).

Per step, for the seed's three channels c ∈ {aileron, elevator, rudder} (δa, δe, δr):

1. **Residual**, seed eq. (4.20), generalised to individual surfaces. With :math:`g_{in} = B T`
   (per-surface effectiveness × ganging) and :math:`u_m` the output of the onboard actuator model
   (4.30) driven by the surface commands,

   .. math:: r = g_{in}^{-1}\left(\dot\omega_{meas} - f_{in}(x) - B u_m\right) = \hat u - u_m

   in channel deflection units (rad). This is the negative of the seed's :math:`\tilde u = u - \hat u`
   before subtracting M, i.e. the core's sign convention (:mod:`aftc_flight.core.nnas`): :math:`M \to F`.
   Using the actuator model output instead of the raw command removes the residual the actuator lag
   and delay would otherwise create during every manoeuvre. With a filtered-gyro angular acceleration
   the prediction :math:`f_{in} + B u_m` is passed through the same filter (synchronized filtering).
2. **NNAS** (eqs. (4.10)–(4.17), core :class:`~aftc_flight.core.NNASBank`) on r → :math:`M \approx F`.
3. **Detection / isolation** (core :class:`~aftc_flight.core.Detector`): alarm when the detection
   statistic (M low-passed over ``detection_filter_s``, see :class:`~.defaults.FDISettings`) exceeds
   the channel threshold for the persistence time; isolation = the alarmed channels.
4. **Compensation**, seed eq. (4.29) in deflection form: the channel deflections are
   :math:`v = g_{in}^{-1}(\dot\omega_d - f_{in}) - M` (READING.md: "u = u_nominal − f̂"). Applied on all
   channels at every step, as in the seed (the NNAS estimate is ≈ 0 without a fault).

   *Departure (actuator lead):* the residual compares the measured response with the actuator
   model's output, so M converges to the fault **as it appears at the surface**, i.e. the fault
   passed through the actuator of eq. (4.30). A command-path fault must be cancelled at the actuator
   *input*; subtracting M there leaves :math:`F - \mathrm{act}(F) \approx \tau_{act}\dot F` (0.35° of
   aileron on the seed's 55° triangle, enough to bias the bank by 2°). The compensation therefore uses
   :math:`M + \tau_{act}\dot M_f` with :math:`\tau_{act}` = lag + delay + one frame and
   :math:`\dot M_f` a first-order filtered difference (0.1 s), the first-order inverse of (4.30);
   exact for a ramping fault, 0 for a constant one. ``FDISettings.actuator_lead = False`` gives the
   seed's literal u = u_nom − M.
5. **Fault analyzer** (seed Algorithm 1, ch. 5, adapted to surfaces): after an alarm has been
   compensated for ``compensation_window_s``, if the channel still shows a *remaining* fault
   :math:`|g_{in}^{-1}(\dot\omega - f_{in} - B\,\mathrm{act}(T v_{nom}))| >` 2 × threshold (what the
   nominal command would have produced, compared with what happened: near zero when the compensation
   works, large when the surface does not respond) for ``failure_persistence_s``, the surface of that
   channel whose measured position departs most from the actuator model is declared failed (stuck,
   floating or hardover). The allocator then holds it at its measured position as a known offset and
   reallocates the demand to the remaining surfaces; see step 8 for that channel's compensation.
   Which surface of a ganged pair failed cannot be told from three moments alone: the surface position
   feedback (servo potentiometers) is used for that.
6. **Per-surface position residuals** (departure from the seed, which has no surface feedback in its
   UAV chapter): :math:`e_j = \delta_{j,meas} - \mathrm{act}(u_j)` per surface, through the same
   onboard actuator model. A command-path fault (stuck, float, hardover, bias) shows here at once
   and whatever its size relative to the turbulence-driven moment residual; a loss of
   effectiveness does not (the surface moves, its moment is what is missing: the NNAS residual
   above remains the only detector for it). It raises the channel's alarm (OR with the NNAS
   alarm) and declares a surface failed when it follows neither its command nor the
   uncompensated command (:func:`~.ftc_kernel.surface_monitor`). The NNAS estimate stays
   what is compensated. After a declaration the allocator
   (:meth:`~aftc_flight.controllers.allocation.Allocator.allocate`) keeps the seed's ganged inversion
   with the failed surface as a known offset while every channel keeps a surface (one rudder left
   takes the whole δr), else the bounded least squares; the declared surface is commanded to its
   trim (step 9).
7. **Gain form of the estimate** (:func:`~.ftc_kernel.gain_monitor`): the NNAS estimate M
   divided by the channel deflection, by exponentially weighted least squares, detects a loss of
   effectiveness that the additive threshold misses (the fault is proportional to a deflection
   that is small most of the time). Detection only; the compensation stays the seed's additive M.
8. **Compensation after a surface is declared** (``FDISettings.compensate_after_declaration``, default
   on; a departure from the seed, whose reconfiguration switches the declared channel's compensation
   off). Once surface j is declared failed, the residual (4.20) predicts its moment from its
   **measured** position, in both the compensated and the nominal prediction:

   .. math:: r = g_{in}^{-1}\left(\dot\omega_{meas} - f_{in}(x) - B\,\tilde u_m\right),\qquad
             \tilde u_{m,j} = \delta_{j,meas}\ (j\ \text{declared}),\quad \tilde u_{m,k} = u_{m,k}\ \text{otherwise},

   so the stuck surface's moment is no longer "fault": what the NNAS then estimates is the remaining,
   unmodelled part (gusts, the 20 % effectiveness error, anything wrong with the other surfaces of the
   channel), and the channel's compensation (4.29) stays on, applied through the remaining surfaces by
   the reconfigured allocator. Without it the channel loses the NNAS's rejection of everything else
   for the rest of the flight (measured on the realistic right-aileron stuck case: μ RMSE 1.31° with
   the compensation off, see :class:`~.defaults.FDISettings` for the figures with it on). The seed's rule is
   kept where it applies: a channel the fault analyzer (Algorithm 1) declares failed **without** a
   surface departing from its command ("compensation did not cancel the fault, but no surface
   departs") keeps its compensation switched off, whatever the setting. The NNAS state is not reset at
   the declaration: the estimate carried the stuck surface's fault until then and transits to the
   remaining part through its own EKF tracking in about 0.2 s; a reset was measured and is worse
   (figures in :class:`~.defaults.FDISettings`).
   The reported fault estimate (``fault_est_<channel>_deg``) adds back the declared surfaces' part
   :math:`g_{in}^{-1} B (\tilde u_m - u_m)` (unfiltered), so it still shows the whole fault; the
   compensation uses M alone. With the setting off the controller is the previous one exactly (u_m in
   the residual, the declared channel's compensation off).
9. **Command of a declared surface, and re-admission** (departure from the seed, whose declaration
   is permanent; ``FDISettings.readmit_s``, ``readmit_rad``, ``readmit_max``). A declared surface is
   commanded to its trim deflection, not frozen at the last command it was sent (that command is
   whatever the loop asked at the declaration: 10° of aileron in the command-dropout case, which the
   remaining surfaces then had to fight for the rest of the flight). It stays accounted at its
   measured position (step 8). Its position residual :math:`e_j` (step 6, against the actuator model
   driven by that trim command) keeps being computed; when :math:`|e_j|` has stayed under
   ``readmit_rad`` (0.5°, half the alarm threshold) for ``readmit_s`` (2 s) the surface is taken back
   into the allocation (Event ``reconfiguration``, "re-admitted"), its channel no longer declared
   unless another of its surfaces is. A stuck, hardover or floating surface sits away from its trim
   command and is never re-admitted; a surface stuck within 0.5° of trim could be, and would be
   declared again when it next fails to follow (one 0.5 s failure window later): ``readmit_max`` = 2
   re-admissions per surface and flight, after which the declaration latches. ``readmit_s = 0``
   restores the permanent declaration with the last command frozen.
10. **Stale gyro samples** (departure from the seed, which assumes every sample arrives;
    ``FDISettings.stale_settle_s``). A measurement link that drops or delays gyro samples makes the
    controller use an old p, q or r (``Measured.omega_age_s`` > 0: a sensor bus stamps its samples, so
    the flight computer knows). The residual (4.20) of such a step compares a prediction from old rates
    with a derivative of held ones: the NNAS would read it as an actuator fault. Each channel whose
    residual uses a stale gyro sample (a nonzero entry of :math:`g_{in}^{-1}` on that axis: the
    elevator for q, aileron and rudder for p and r) passes a NaN residual to its NNAS and analyzer,
    i.e. holds them (the core's rule for a missing sample: state and estimate unchanged), while the
    sample is stale and for ``stale_settle_s`` (0.15 s) after the last stale one, the settling of the
    filtered derivative (second order, 40 rad/s, ζ 0.7: 4/(ζω) = 0.14 s). The estimate, its
    compensation and the alarms keep their held values; the recorded residual is the computed one. A
    command link carries no such stamp back: a dropped or delayed surface command is invisible to the
    loop except through the surface position (step 6, and step 11 for a delay).
11. **Command-path delay identification** (departure from the seed, which assumes the actuator model
    (4.30) is right; ``FDISettings.delay_*``, :func:`~.ftc_kernel.delay_identify`). A transport
    delay between the controller and a servo (a link fault) makes the surface sit where the onboard
    actuator model's output was :math:`n` frames earlier; the residual (4.20) then reads the lag as an
    actuator fault and the compensation (4.29), acting on a command that arrives late, destabilises
    the loop (measured: 50 ms on the rudders, β 5.1° vs NDI's 0.88°). Per surface, at the start of each
    step, the lag :math:`n \le` ``delay_max_s`` that best lines up the surface position's
    frame-to-frame changes with the model's is identified over ``delay_window_s``; when it explains
    the mismatch (``delay_ratio``) and there is one (``delay_min_rate_radps``), the modelled positions of
    that many frames ago replace the model's current ones for the residual, the position, gain and
    analyzer monitors (Event ``detection``: "command path delayed by ... s"; ``clear`` when it goes).
    Frame-to-frame changes make a bias, a ramp, a stuck or floating surface shift every lag alike, so
    only a delay is identified (no shipped case other than the delay changes). The compensation's
    actuator lead is not lengthened (a 0.2 s lead would be a high-frequency gain of 6).

One implementation: the steps above are the numba kernels of :mod:`.ftc_kernel`
(:func:`~.ftc_kernel.active_ftc_step` composes them, on the NDI kernels of :mod:`.ndi_kernel` and the
core FDI kernels); :class:`ActiveFTCController` is the shell that sets their parameters and state up
from the configuration, steps them (compiled, or with ``engine="python"`` their uncompiled twins from
the same source, :func:`aftc_flight.jit.python`) and turns the step's flags into
:class:`~aftc_flight.runtime.Event` objects. The compiled flight loop runs the same kernel on the
shell's arrays.
"""

from __future__ import annotations

import math

import numpy as np

from ..runtime import Event
from . import ftc_kernel as F
from . import ndi_kernel as nk
from .allocation import AllocatorConfig
from .defaults import DEFAULT_FDI, DEFAULT_GAINS, FDISettings, FlightGains
from .interface import ControlOutput, FlightCommand, Measured, OnboardModel
from .layout import N_SURF, O_ALARM, O_FAILED, O_FAULT_EST, O_RESIDUAL, O_SURF, O_THROTTLE, O_WCMD
from .ndi import NDIController

RAD2DEG = 180.0 / math.pi


class ActiveFTCController(NDIController):
    """NDI + NNAS FDI (4.20) + compensation (4.29) + fault analyzer with reallocation.

    Parameters
    ----------
    actuator : (tau_s, delay_s) or (tau_s, delay_s, rate_radps)
        The onboard actuator model (seed eq. (4.30)), optionally rate-limited.
    accel_filter : (omega_n, zeta) or None
        Filter of the measured angular accelerations (None = ideal sensor).
    fdi : FDISettings
    thresholds_rad : array (3,), optional
        Overrides of the detection thresholds (scenario ``detector`` section).
    analyzer_tolerance_rad, analyzer_confirmation_s : optional
        Fault analyzer (Algorithm 1, step 5): tolerance on the remaining fault per channel (default 2 ×
        the thresholds) and how long it must hold (default ``compensation_window_s +
        failure_persistence_s``); for studies of the analyzer alone.
    engine : {"compiled", "python"}
        How :meth:`step` runs :func:`~.ftc_kernel.active_ftc_step`: compiled, or its uncompiled twin.

    The kernel's parameters and state are ``Pn, Sn`` (the NDI part, :mod:`.ndi_kernel`) and ``Pf, Sf``
    (:mod:`.ftc_kernel`); ``flags`` holds what the last step reported.
    """

    name = "active-ftc"

    def __init__(self, model: OnboardModel, alloc: AllocatorConfig, dt_s: float,
                 gains: FlightGains = DEFAULT_GAINS, fdi: FDISettings = DEFAULT_FDI,
                 actuator: tuple = (0.0424, 0.02),
                 accel_filter: tuple[float, float] | None = None,
                 thresholds_rad: np.ndarray | None = None,
                 persistence_s: float | None = None, clear_fraction: float | None = None,
                 reallocation: bool = True, *, analyzer_tolerance_rad=None,
                 analyzer_confirmation_s: float | None = None, engine: str = "compiled") -> None:
        super().__init__(model, alloc, dt_s, gains, engine=engine)
        self.fdi = fdi
        self.channels = tuple(fdi.channels)
        if len(self.channels) != 3:
            raise ValueError(f"ActiveFTCController needs the 3 channels aileron, elevator, rudder, "
                             f"got {self.channels}")
        self.surfaces = tuple(alloc.surfaces)
        self.thresholds_rad = np.asarray(fdi.thresholds_rad if thresholds_rad is None else thresholds_rad,
                                         dtype=float)
        self.persistence_s = fdi.persistence_s if persistence_s is None else persistence_s
        self.clear_fraction = fdi.clear_fraction if clear_fraction is None else clear_fraction
        self.actuator = actuator
        self.accel_filter = accel_filter
        self.reallocation = reallocation
        self.analyzer_tolerance_rad = (2.0 * self.thresholds_rad if analyzer_tolerance_rad is None
                                       else np.broadcast_to(np.asarray(analyzer_tolerance_rad, dtype=float), 3).copy())
        self.analyzer_confirmation_s = (fdi.compensation_window_s + fdi.failure_persistence_s
                                        if analyzer_confirmation_s is None else float(analyzer_confirmation_s))
        self.diagnostic_names = self.diagnostic_names + tuple(
            f"{k}_{c}{u}" for c in self.channels
            for k, u in (("fault_est", "_deg"), ("alarm", ""), ("failed", ""), ("residual", "_deg")))
        self._diag_keys = tuple((f"fault_est_{c}_deg", f"alarm_{c}", f"failed_{c}", f"residual_{c}_deg")
                                for c in self.channels)
        self.flags = np.zeros(F.N_FLAGS)
        self._set_up(np.zeros(len(self.surfaces)))

    def _set_up(self, u0: np.ndarray) -> None:
        """Parameters and initial state of the kernel with the surfaces at ``u0`` (rad)."""
        self.Pf, self.Sf = F.build_buffers(self, np.asarray(u0, dtype=float))
        self.events: list[Event] = []

    def reset(self, m: Measured, trim_surf_rad: np.ndarray, trim_throttle: float) -> None:
        super().reset(m, trim_surf_rad, trim_throttle)
        self._set_up(trim_surf_rad)

    def pop_events(self) -> list[Event]:
        ev, self.events = self.events, []
        return ev

    # -- state, by name ----------------------------------------------------------------------
    @property
    def Pn(self) -> np.ndarray:
        """The NDI part's parameters (``P`` of :class:`~.ndi.NDIController`)."""
        return self.P

    @Pn.setter
    def Pn(self, value: np.ndarray) -> None:
        self.P = value

    @property
    def Sn(self) -> np.ndarray:
        """The NDI part's state (``S`` of :class:`~.ndi.NDIController`)."""
        return self.S

    @Sn.setter
    def Sn(self, value: np.ndarray) -> None:
        self.S = value

    @property
    def last_residual(self) -> np.ndarray:
        """Residual (4.20) of the last step per channel (rad)."""
        return F.state_field(self.Pf, self.Sf, "resid").copy()

    @property
    def gain_error(self) -> list[float]:
        """Gain estimate θ per channel (step 7; 0 = nominal effectiveness)."""
        return F.state_field(self.Pf, self.Sf, "gain_err").tolist()

    @property
    def failed_surfaces(self) -> tuple[str, ...]:
        """Surfaces declared failed (removed from the allocation)."""
        failed = F.state_field(self.Pf, self.Sf, "surf_failed")
        return tuple(s for j, s in enumerate(self.surfaces) if failed[j])

    @property
    def failed_channels(self) -> tuple[str, ...]:
        """Channels declared failed (reported as ``failed_<channel>``)."""
        failed = F.state_field(self.Pf, self.Sf, "failed_ch")
        return tuple(c for i, c in enumerate(self.channels) if failed[i])

    @property
    def compensation_off(self) -> tuple[str, ...]:
        """Channels whose compensation (4.29) is switched off (step 8)."""
        off = F.state_field(self.Pf, self.Sf, "comp_off")
        return tuple(c for i, c in enumerate(self.channels) if off[i])

    @property
    def delay_frames(self) -> list[int]:
        """Identified extra command-path delay per surface (frames, step 11; 0 when off)."""
        return [int(x) for x in F.delay_state(self.Pf, self.Sf)["hat"]]

    # -- the step ----------------------------------------------------------------------------
    def raise_for_flags(self, t_s: float, flags: np.ndarray) -> None:
        """Raise the one-line ValueError of an error the kernel stopped on (``flags[F_ERROR]``)."""
        code = int(flags[F.F_ERROR])
        if code == 0:
            return
        i = int(flags[F.F_ERROR_CH])
        if code == F.ERR_NNAS:
            raise ValueError(f"NNASBank.step_estimates: non-finite residual or state on channel {i} "
                             f"(residual {float(flags[F.F_ERROR_VAL])!r})")
        if code in (F.ERR_DETECTOR, F.ERR_SURF_DETECTOR, F.ERR_GAIN_DETECTOR):
            name = (self.surfaces if code == F.ERR_SURF_DETECTOR else self.channels)[i]
            raise ValueError(f"Detector.step: non-finite estimate on channel {name!r} at t={float(t_s)}")
        raise ValueError("compensate_deflection: non-finite input")

    def events_from_flags(self, t_s: float, flags: np.ndarray) -> list[Event]:
        """The Events of one step from its ``flags`` ([] when ``flags[F_ANY] == 0``)."""
        return F.events_from_flags(t_s, flags, self.channels, self.surfaces, self.Pf, self.fdi)

    def step(self, m: Measured, cmd: FlightCommand) -> ControlOutput:
        """One step of the active FTC (module docstring, steps 1-11) through the kernel."""
        out, flags = self.out, self.flags
        meas = nk.pack_measured(m, self._meas)
        self.kernel(F.active_ftc_step)(self.P, self.S, self.Pf, self.Sf, meas, nk.pack_command(cmd, self._cmd), out,
                                       flags)
        if flags[F.F_ANY] != 0.0 or flags[F.F_ERROR] != 0.0:
            self.raise_for_flags(m.t_s, flags)
            self.events.extend(self.events_from_flags(m.t_s, flags))
        ol = out.tolist()
        diag = {"p_cmd_dps": ol[O_WCMD] * RAD2DEG, "q_cmd_dps": ol[O_WCMD + 1] * RAD2DEG,
                "r_cmd_dps": ol[O_WCMD + 2] * RAD2DEG}
        for i, (k_est, k_al, k_fl, k_r) in enumerate(self._diag_keys):
            diag[k_est] = ol[O_FAULT_EST + i] * RAD2DEG
            diag[k_al] = ol[O_ALARM + i]
            diag[k_fl] = ol[O_FAILED + i]
            diag[k_r] = ol[O_RESIDUAL + i] * RAD2DEG
        return ControlOutput(out[O_SURF:O_SURF + N_SURF].copy(), ol[O_THROTTLE], diag)
