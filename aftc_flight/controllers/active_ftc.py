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
   uncompensated command (:meth:`ActiveFTCController._surface_monitor`). The NNAS estimate stays
   what is compensated. After a declaration the allocator
   (:meth:`~aftc_flight.controllers.allocation.Allocator.allocate`) keeps the seed's ganged inversion
   with the failed surface as a known offset while every channel keeps a surface (one rudder left
   takes the whole δr), else the bounded least squares; the declared surface is commanded to its
   trim (step 9).
7. **Gain form of the estimate** (:meth:`ActiveFTCController._gain_monitor`): the NNAS estimate M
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
    (4.30) is right; ``FDISettings.delay_*``, :meth:`ActiveFTCController._delay_identify`). A transport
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
"""

from __future__ import annotations

import math

import numpy as np

from ..core import Detector, NNASBank, NNASConfig
from ..core.analyzer import FaultAnalyzer
from ..core.compensation import compensate_deflection
from ..runtime import Event
from .allocation import AllocatorConfig, inv3, mul3
from .defaults import DEFAULT_FDI, DEFAULT_GAINS, FDISettings, FlightGains
from .filters import ActuatorModel, SyncFilter
from .interface import ControlOutput, FlightCommand, Measured, OnboardModel
from .laws import inner_ndi_virtual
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
    """

    name = "active-ftc"

    def __init__(self, model: OnboardModel, alloc: AllocatorConfig, dt_s: float,
                 gains: FlightGains = DEFAULT_GAINS, fdi: FDISettings = DEFAULT_FDI,
                 actuator: tuple = (0.0424, 0.02),
                 accel_filter: tuple[float, float] | None = None,
                 thresholds_rad: np.ndarray | None = None,
                 persistence_s: float | None = None, clear_fraction: float | None = None,
                 reallocation: bool = True, *, engine: str = "compiled") -> None:
        super().__init__(model, alloc, dt_s, gains)
        self.engine = engine  # of the core FDI kernels (NNAS bank, detectors, analyzer): "compiled" | "python"
        self.fdi = fdi
        self.channels = fdi.channels
        self.thresholds_rad = np.asarray(fdi.thresholds_rad if thresholds_rad is None else thresholds_rad,
                                         dtype=float)
        self.persistence_s = fdi.persistence_s if persistence_s is None else persistence_s
        self.clear_fraction = fdi.clear_fraction if clear_fraction is None else clear_fraction
        self.actuator = actuator
        self.accel_filter = accel_filter
        self.reallocation = reallocation
        cfg = NNASConfig(m=1, n=1, theta0=fdi.theta0, P0=fdi.P0, R0=fdi.R0, eta=fdi.eta, Q=fdi.Q)
        self._nnas_cfg = cfg
        self.diagnostic_names = self.diagnostic_names + tuple(
            f"{k}_{c}{u}" for c in self.channels
            for k, u in (("fault_est", "_deg"), ("alarm", ""), ("failed", ""), ("residual", "_deg")))
        self._diag_keys = tuple((f"fault_est_{c}_deg", f"alarm_{c}", f"failed_{c}", f"residual_{c}_deg")
                                for c in self.channels)
        self.events: list[Event] = []
        self._init_state(np.zeros(len(alloc.surfaces)))

    def _init_state(self, u0: np.ndarray) -> None:
        cfg = self.allocator.config
        n = len(cfg.surfaces)
        self.nnas = NNASBank([self._nnas_cfg] * 3, engine=self.engine)
        self.detector = Detector(self.thresholds_rad, self.persistence_s, self.clear_fraction, self.dt_s,
                                 names=self.channels, engine=self.engine)
        self.act_model = ActuatorModel(self.actuator[0], self.actuator[1], self.dt_s, n,
                                       cfg.u_min_rad, cfg.u_max_rad, u0, self._rate())
        self.act_nominal = ActuatorModel(self.actuator[0], self.actuator[1], self.dt_s, n,
                                         cfg.u_min_rad, cfg.u_max_rad, u0, self._rate())
        self._sync = SyncFilter(self.accel_filter, self.dt_s, 6) if self.accel_filter else None
        self._u_model = np.asarray(u0, dtype=float).copy()
        self._u_nom_model = self._u_model.copy()
        self._primed = False
        # per-channel state as plain floats/bools (elementwise updates: same numbers as numpy)
        self._failed_ch = [False] * 3  # channel declared failed (reported as failed_<channel>)
        self._comp_off = [False] * 3  # channel's compensation (4.29) switched off (step 8)
        self._m_prev = [0.0] * 3
        self._m_det = [0.0] * 3
        self._rho_det = [0.0] * 3
        self._mdot = [0.0] * 3
        self._pending: list[int] = []
        self.analyzer = FaultAnalyzer(2.0 * self.thresholds_rad,
                                      self.fdi.compensation_window_s + self.fdi.failure_persistence_s,
                                      self.dt_s, on_failure=lambda i, t: self._pending.append(i),
                                      names=self.channels, engine=self.engine)
        self._prev_alarm = [False] * 3
        # per-surface position residuals (step 6 of the module docstring), filtered like M
        self._e_cmd = [0.0] * n
        self._e_nom = [0.0] * n
        self._pos_count = [0] * n
        self._surf_alarm = [False] * n
        self._surf_failed = [False] * n
        self._u_sent = np.asarray(u0, dtype=float).copy()
        self._u_hold = np.asarray(u0, dtype=float).copy()  # command of a declared surface: its trim
        self._in_band = [0] * n  # frames a declared surface's position residual stayed under readmit_rad
        self._readmits = [0] * n  # re-admissions so far (step 9)
        self._readmit_frames = int(round(self.fdi.readmit_s / self.dt_s))
        self._stale_frames = int(round(self.fdi.stale_settle_s / self.dt_s))
        self._stale = [0, 0, 0]  # frames left in the stale window per gyro (p, q, r), step 10
        # step 11: command-path delay identification (ring buffers of the modelled positions)
        nd = int(round(self.fdi.delay_max_s / self.dt_s)) + 1 if self.fdi.delay_max_s > 0 else 0
        self._dly_rows = nd
        if nd:
            u0a = np.asarray(u0, dtype=float)
            self._dly_hm = np.tile(u0a, (nd, 1))
            self._dly_hn = np.tile(u0a, (nd, 1))
            self._dly_e = np.zeros((nd, n))
            self._dly_hd = np.zeros((nd, n))  # the model's frame-to-frame change of each ring row
            self._dly_i = 0
            self._dly_pprev = None
            self._dly_w = 1.0 - self.dt_s / self.fdi.delay_window_s
            self._dly_min_ms = (self.fdi.delay_min_rate_radps * self.dt_s) ** 2
            self._dly_pers = int(round(self.fdi.delay_persistence_s / self.dt_s))
            self._dly_cnt = [0] * n  # frames in a row a delay has been accepted, per surface
        self.delay_frames = [0] * n  # identified extra command-path delay per surface (frames)
        # multiplicative (gain) form of the fault estimate, step 7
        self._t_pinv = np.linalg.pinv(self.allocator.ganging)
        self._sxy = [0.0] * 3
        self._sxx = [0.0] * 3
        self.gain_error = [0.0] * 3
        self._gain_detector = Detector(np.array([x if x is not None else 1e9  # None: off
                                                 for x in self.fdi.gain_thresholds]),
                                       self.persistence_s, self.clear_fraction, self.dt_s, names=self.channels,
                                       engine=self.engine)
        self._gain_alarm = [False] * 3
        self._surf_detector = Detector(np.full(n, self.fdi.surface_alarm_rad), self.persistence_s,
                                       self.clear_fraction, self.dt_s, names=cfg.surfaces, engine=self.engine)
        t = self.allocator.ganging
        self._surf_ch = [int(np.argmax(np.abs(t[j]))) if np.any(t[j] != 0) else -1 for j in range(n)]
        self._fail_frames = int(round((self.fdi.compensation_window_s + self.fdi.failure_persistence_s)
                                      / self.dt_s))
        self.events = []
        self.last_residual = np.zeros(3)

    def reset(self, m: Measured, trim_surf_rad: np.ndarray, trim_throttle: float) -> None:
        super().reset(m, trim_surf_rad, trim_throttle)
        self._init_state(np.asarray(trim_surf_rad, dtype=float))

    def pop_events(self) -> list[Event]:
        ev, self.events = self.events, []
        return ev

    def _delay_identify(self, t_s: float, m: Measured) -> None:
        r"""Step 11: identify a command-path transport delay per surface from the position feedback.

        The onboard actuator model (4.30) is time-invariant, so a surface whose command arrives
        :math:`n` frames late sits where the model's output was :math:`n` frames ago. With
        :math:`d_{n,j}(k) = \Delta\delta_{j,meas}(k) - \Delta u_{m,j}(k-n)` (frame-to-frame changes:
        a bias, a ramp or a stuck surface shifts every candidate alike, only a delay lines one up),
        :math:`E_{n,j} \leftarrow w E_{n,j} + d_{n,j}^2` over ``delay_window_s``; the delay is
        :math:`\hat n_j = \arg\min_n E_{n,j}` when :math:`E_{\hat n_j,j}` < ``delay_ratio`` ·
        :math:`E_{0,j}` and the no-delay mismatch :math:`E_{0,j}(1-w)` is at least
        ``delay_min_rate_radps`` (RMS, per frame), else 0; it takes effect once it has been accepted
        for ``delay_persistence_s`` in a row. For the rest of the step the modelled positions
        (command sent and nominal) are those of :math:`\hat n_j` frames ago.
        """
        nd = self._dly_rows
        hm, hn, e, hd = self._dly_hm, self._dly_hn, self._dly_e, self._dly_hd
        i = (self._dly_i + 1) % nd
        self._dly_i = i
        hd[i] = self._u_model - hm[(i - 1) % nd]  # before the ring wraps onto it
        hm[i] = self._u_model
        hn[i] = self._u_nom_model
        pos = np.asarray(m.surf_pos_rad, dtype=float)
        if self._dly_pprev is None:
            self._dly_pprev = pos.copy()
        idx = (i - np.arange(nd)) % nd  # row of step k - n
        d = (pos - self._dly_pprev)[None, :] - hd[idx]
        self._dly_pprev = pos.copy()
        e *= self._dly_w
        e += d * d
        cols = np.arange(e.shape[1])
        best = np.argmin(e, axis=0)  # e[n, j]: lag n; candidate per surface (numpy: the first minimum)
        e0 = e[0]
        ok = (e[best, cols] < self.fdi.delay_ratio * e0) & (e0 * (1.0 - self._dly_w) > self._dly_min_ms)
        cand = np.where(ok, best, 0).tolist()
        cnt = self._dly_cnt
        for j in range(len(cand)):  # in effect once accepted for delay_persistence_s in a row
            cnt[j] = cnt[j] + 1 if cand[j] != 0 else 0
        nhat = np.array([cand[j] if cnt[j] >= self._dly_pers else 0 for j in range(len(cand))])
        surf = self.allocator.config.surfaces
        for j, (old, new) in enumerate(zip(self.delay_frames, nhat.tolist())):
            if (old == 0) != (new == 0):
                c = self.channels[self._surf_ch[j]] if self._surf_ch[j] >= 0 else surf[j]
                self.events.append(Event(t_s, "detection", f"{surf[j]} command path delayed by "
                                         f"{new * self.dt_s:.3f} s (position feedback)", c, "warning")
                                   if new else Event(t_s, "clear", f"{surf[j]} command path delay cleared", c))
        self.delay_frames = nhat.tolist()
        if nhat.any():
            self._u_model = hm[idx[nhat], cols]
            self._u_nom_model = hn[idx[nhat], cols]

    def step(self, m: Measured, cmd: FlightCommand) -> ControlOutput:
        t_s = m.t_s
        if self._dly_rows:
            self._delay_identify(t_s, m)
        wc = self.rate_command(m, cmd)
        f_in, b = self.model.inner(m)
        g_in = b @ self.allocator.ganging
        # 1. residual (4.20): measured acceleration vs the model with the modelled surface positions,
        # a declared surface at its measured position (step 8)
        u_res, u_res_nom = self._u_model, self._u_nom_model
        if self.fdi.compensate_after_declaration and any(self._surf_failed):
            u_res, u_res_nom = u_res.copy(), u_res_nom.copy()
            pos = m.surf_pos_rad
            for j, failed in enumerate(self._surf_failed):
                if failed:
                    u_res[j] = pos[j]
                    u_res_nom[j] = pos[j]
        pred = f_in + b @ u_res
        pred_nom = f_in + b @ u_res_nom
        if self._sync is not None:
            if not self._primed:
                self._sync.reset(np.concatenate([pred, pred_nom]))
            pp = self._sync.step(np.concatenate([pred, pred_nom]))
            pred, pred_nom = pp[:3], pp[3:]
        self._primed = True
        acc = m.omega_dot_radps2
        try:
            g_inv = inv3(g_in.tolist())
            r = mul3(g_inv, (acc - pred).tolist())
            r_remain = mul3(g_inv, (acc - pred_nom).tolist())
        except np.linalg.LinAlgError:
            g_inv = None
            r = [math.nan] * 3
            r_remain = [math.nan] * 3
        self.last_residual = np.array(r)
        # step 10: channels whose residual uses a stale gyro sample hold their NNAS and analyzer updates
        r_in, rem = r, r_remain
        if self._stale_frames > 0:
            st, age = self._stale, m.omega_age_s.tolist()
            for c in range(3):
                if age[c] > 0.0:
                    st[c] = self._stale_frames
                elif st[c] > 0:
                    st[c] -= 1
            if (st[0] or st[1] or st[2]) and g_inv is not None:
                r_in, rem = list(r), list(r_remain)
                for i in range(3):
                    if any(st[c] > 0 and g_inv[i][c] != 0.0 for c in range(3)):
                        r_in[i] = math.nan
                        rem[i] = math.nan
        # step 8: the declared surfaces' part taken out of the residual, g_in^-1 B (δ_meas - u_m), added
        # back to the reported fault estimate (diagnostics only: the compensation uses M)
        decl = None
        if u_res is not self._u_model and g_inv is not None:
            decl = mul3(g_inv, (b @ (u_res - self._u_model)).tolist())
        # 2. NNAS (estimates-only fast path of the core bank), 3. detection
        est = self.nnas.step_estimates(r_in)
        fdi, dt, isf = self.fdi, self.dt_s, math.isfinite
        a_det = dt / (fdi.detection_filter_s + dt)
        md, rd = self._m_det, self._rho_det
        for i in range(3):  # first-order filters of M and ρ, holding non-finite samples
            e, x = est[i], rem[i]
            md[i] = md[i] + a_det * ((e if isf(e) else md[i]) - md[i])
            rd[i] = rd[i] + a_det * ((x if isf(x) else rd[i]) - rd[i])
        alarms = self.detector.step(t_s, md).tolist()
        if self.fdi.surface_monitor:
            alarms = self._surface_monitor(t_s, m, alarms)
        if self.fdi.gain_window_s > 0:
            alarms = self._gain_monitor(t_s, est, alarms)
        prev = self._prev_alarm
        if alarms != prev:
            for i, c in enumerate(self.channels):
                if alarms[i] and not prev[i]:
                    self.events.append(Event(t_s, "detection", f"fault alarm on {c} (|M| = "
                                             f"{abs(md[i]) * RAD2DEG:.2f} deg filtered)", c, "warning"))
                elif prev[i] and not alarms[i]:
                    self.events.append(Event(t_s, "clear", f"alarm cleared on {c}", c))
            # isolated: the channels alarmed by any detector (M, surface position, gain monitors)
            iso = sorted(c for c, on in zip(self.channels, alarms) if on)
            self.events.append(Event(t_s, "isolation", "isolated: " + (", ".join(iso) or "none")))
        self._prev_alarm = alarms
        # 5. fault analyzer (Algorithm 1)
        if self.reallocation:
            self._analyze(t_s, alarms, rd, m)
        # 4. compensation (4.29)
        est_f = [e if isf(e) else 0.0 for e in est]
        if fdi.actuator_lead:
            a = dt / (fdi.lead_filter_s + dt)
            lead = self.actuator[0] + self.actuator[1] + dt
            mdot, mp = self._mdot, self._m_prev
            for i in range(3):
                mdot[i] = mdot[i] + a * ((est_f[i] - mp[i]) / dt - mdot[i])
            m_in = [est_f[i] + lead * mdot[i] for i in range(3)]
        else:
            m_in = est_f
        self._m_prev = est_f
        iso_only = fdi.compensate == "isolated"
        fc, off = self._failed_ch, self._comp_off
        comp_l = [0.0 if (off[i] or not isf(est[i]) or (iso_only and not alarms[i])) else -m_in[i]
                  for i in range(3)]
        comp = np.array(comp_l)
        nu = inner_ndi_virtual(self.accel_demand(m, wc, cmd), f_in)
        if self.allocator.reconfigured:
            u_nom, _ = self.allocator.allocate(b, nu, m.surf_pos_rad)
            u, _ = self.allocator.allocate(b, nu, m.surf_pos_rad, channel_offset=comp)
        else:  # seed's ganged form: u = T (g_in^-1 nu - M), eq. (4.29)
            v = self.allocator.ganged_virtual(b, nu, g_inv)
            vl = v.tolist()
            if not all(map(isf, vl)):
                compensate_deflection(v, -comp)  # the core's guard: a non-finite demand raises
            vc = [vl[0] - -comp_l[0], vl[1] - -comp_l[1], vl[2] - -comp_l[2]]  # (4.29): v - M
            u_nom = self.allocator.to_surfaces(vl)  # clip(T v), on floats
            u = np.array(self.allocator.to_surfaces(vc))
        self._u_sent = u
        self._u_model = self.act_model.step(u)
        self._u_nom_model = self.act_nominal.step(u_nom)
        diag = self.rate_diagnostics(wc)
        r_d = [x * RAD2DEG for x in r]
        for i, (k_est, k_al, k_fl, k_r) in enumerate(self._diag_keys):
            diag[k_est] = (est[i] if decl is None else est[i] + decl[i]) * RAD2DEG
            diag[k_al] = float(alarms[i])
            diag[k_fl] = float(fc[i])
            diag[k_r] = r_d[i]
        return ControlOutput(u, self.throttle(m, cmd), diag)

    def _surface_monitor(self, t_s: float, m: Measured, alarms: list) -> list:
        r"""Step 6: per-surface residuals from the surface position feedback.

        :math:`e_j = \delta_{j,meas} - \mathrm{act}(u_j)` (measured position vs the actuator model (4.30)
        driven by the command actually sent) and :math:`e^{nom}_j = \delta_{j,meas} -
        \mathrm{act}(u^{nom}_j)` (vs the command without compensation), both low-passed like M. A
        healthy actuator gives :math:`e_j = 0` (the onboard actuator model reproduces JSBSim's to
        1e-9 rad), a command-path fault (bias, stuck, float, hardover) gives :math:`e_j \ne 0`; a loss of
        effectiveness gives :math:`e_j = 0` (the surface moves, its moment is what is lost: only the
        moment residual (4.20) sees it). Outputs:

        * an alarm on the surface's channel when :math:`|e_j|` > ``surface_alarm_rad`` (core
          :class:`~aftc_flight.core.Detector`, same persistence), OR-ed with the NNAS alarm;
        * a failure declaration (reallocation, as in step 5) when both :math:`|e_j|` and
          :math:`|e^{nom}_j|` exceed ``surface_mismatch_rad`` for ``compensation_window_s +
          failure_persistence_s``: the surface neither follows the command nor ends where the
          uncompensated command would have put it, i.e. the compensation of (4.29) cannot be
          what moved it (a compensated bias fault has :math:`e^{nom}_j \approx 0`).
        """
        pos = m.surf_pos_rad.tolist()
        um, un = self._u_model.tolist(), self._u_nom_model.tolist()
        a = self.dt_s / (self.fdi.detection_filter_s + self.dt_s)
        ec, en, cnt = self._e_cmd, self._e_nom, self._pos_count
        thr = self.fdi.surface_mismatch_rad
        for j in range(len(ec)):
            ec[j] += a * ((pos[j] - um[j]) - ec[j])
            en[j] += a * ((pos[j] - un[j]) - en[j])
            cnt[j] = cnt[j] + 1 if (abs(ec[j]) > thr and abs(en[j]) > thr) else 0
        s_al = self._surf_detector.step(t_s, ec).tolist()
        out = list(alarms)
        for j, on in enumerate(s_al):
            i = self._surf_ch[j]
            if on and i >= 0:
                out[i] = True
            if on and not self._surf_alarm[j]:
                self.events.append(Event(t_s, "detection", f"{self.allocator.config.surfaces[j]} does not "
                                         f"follow its command (position residual {ec[j] * RAD2DEG:.2f} deg)",
                                         self.channels[i] if i >= 0 else None, "warning"))
        self._surf_alarm = s_al
        if self.reallocation:
            for j in range(len(ec)):
                if cnt[j] >= self._fail_frames and not self._surf_failed[j]:
                    self._declare_surface(t_s, j, self._surf_ch[j], m, "position feedback: it neither "
                                          "follows the command nor the compensation")
            if self._readmit_frames > 0:
                band, nb = self.fdi.readmit_rad, self._in_band
                for j in range(len(ec)):
                    if self._surf_failed[j] and self._readmits[j] < self.fdi.readmit_max:
                        nb[j] = nb[j] + 1 if abs(ec[j]) < band else 0
                        if nb[j] >= self._readmit_frames:
                            self._readmit_surface(t_s, j)
        return out

    def _readmit_surface(self, t_s: float, j: int) -> None:
        """Step 9: a declared surface that has followed its (trim) command for ``readmit_s`` goes back
        into the allocation; its channel is no longer declared unless another of its surfaces is."""
        surf = self.allocator.config.surfaces[j]
        self.allocator.readmit(surf)
        self._surf_failed[j] = False
        self._in_band[j] = 0
        self._pos_count[j] = 0
        self._readmits[j] += 1
        i = self._surf_ch[j]
        if i >= 0 and not any(f and self._surf_ch[k] == i for k, f in enumerate(self._surf_failed)):
            self._failed_ch[i] = False
        c = self.channels[i] if i >= 0 else surf
        self.events.append(Event(t_s, "reconfiguration",
                                 f"{surf} re-admitted to the allocation: it has followed its command for "
                                 f"{self.fdi.readmit_s:.1f} s (re-admission {self._readmits[j]} of "
                                 f"{self.fdi.readmit_max})", c, "info"))

    def _gain_monitor(self, t_s: float, est, alarms: list) -> list:
        r"""Step 7: the NNAS estimate in multiplicative form (loss of effectiveness as a gain).

        A loss of effectiveness :math:`\lambda` makes the fault proportional to the deflection,
        :math:`F = -\lambda\,\delta`: small whenever the surface is near neutral, so the additive
        estimate M stays under the detection threshold for most of a flight. Its ratio to the
        deflection :math:`x_c` of the channel (the onboard actuator model's output through
        :math:`T^{+}`) is estimated by exponentially weighted least squares over ``gain_window_s``,

        .. math:: \hat\theta_c = \frac{\sum_k w^{N-k} M_{c,k} x_{c,k}}{\sum_k w^{N-k} x_{c,k}^2},
                  \quad w = 1 - \Delta t / T_w,

        (:math:`\hat\theta = -\lambda` for a pure loss; the healthy aircraft with the onboard model
        20 % optimistic shows about :math:`1/1.2 - 1 = -0.17`), and the channel alarms (OR with the
        others) when :math:`|\hat\theta_c|` exceeds ``gain_thresholds`` while the weighted rms
        deflection is at least ``gain_min_deflection_rad`` (core Detector, same persistence).
        """
        w = 1.0 - self.dt_s / self.fdi.gain_window_s
        x = (self._t_pinv @ self._u_model).tolist()
        xmin2 = self.fdi.gain_min_deflection_rad ** 2
        stat = [0.0] * 3
        for i in range(3):
            e = est[i] if math.isfinite(est[i]) else 0.0
            self._sxy[i] = w * self._sxy[i] + e * x[i]
            self._sxx[i] = w * self._sxx[i] + x[i] * x[i]
            if self._sxx[i] * (1.0 - w) >= xmin2:
                self.gain_error[i] = self._sxy[i] / self._sxx[i]
                stat[i] = self.gain_error[i]
        g_al = self._gain_detector.step(t_s, stat).tolist()
        out = list(alarms)
        for i, on in enumerate(g_al):
            if on and not self._failed_ch[i]:
                out[i] = True
                if not self._gain_alarm[i]:
                    self.events.append(Event(t_s, "detection", f"{self.channels[i]} effectiveness "
                                             f"{100.0 * (1.0 + stat[i]):.0f} % of the onboard model's "
                                             "(gain estimate)", self.channels[i], "warning"))
        self._gain_alarm = g_al
        return out

    def _declare_surface(self, t_s: float, j: int, i: int, m: Measured, why: str) -> None:
        """Hold surface j at its measured position, drop it from the allocation (the seed's
        reconfiguration, per surface); channel i is declared failed and its compensation (4.29)
        switched off unless ``FDISettings.compensate_after_declaration`` (step 8 of the module
        docstring: the residual (4.20) then uses the surface's measured position)."""
        surf = self.allocator.config.surfaces[j]
        self._surf_failed[j] = True
        c = self.channels[i] if i >= 0 else surf
        if i >= 0:
            self._failed_ch[i] = True
            if not self.fdi.compensate_after_declaration:
                self._comp_off[i] = True
        # accounted at its measured position, commanded to its trim (step 9; with readmit_s = 0 its
        # last command is frozen): a declared surface that still responds must not be chased to its
        # measured position, nor left at whatever transient command it last received
        hold = self._u_hold[j] if self._readmit_frames > 0 else self._u_sent[j]
        self.allocator.declare_failed(surf, None, command_rad=float(hold))
        self._in_band[j] = 0
        self.events.append(Event(t_s, "failure_declared",
                                 f"{surf} declared failed at {m.surf_pos_rad[j] * RAD2DEG:.1f} deg "
                                 f"(channel {c}: {why})", c, "error"))
        self.events.append(Event(t_s, "reconfiguration",
                                 f"{surf} removed from allocation, held as a known offset; "
                                 "demand reallocated to the remaining surfaces", c, "warning"))

    def _analyze(self, t_s: float, alarms: list, r_remain: list, m: Measured) -> None:
        """Core :class:`~aftc_flight.core.analyzer.FaultAnalyzer` (Algorithm 1) on ρ = û − u_nom, then
        the reconfiguration: the surface of the declared channel that departs most from the
        actuator model is held at its measured position and dropped from the allocation. When no
        surface departs, the channel's compensation is switched off (the seed's rule, whatever
        ``compensate_after_declaration``); when that surface was already declared, the channel keeps
        its compensation under ``compensate_after_declaration`` (its fault is the declared surface's,
        now in the residual's model, step 8)."""
        rho = [x if math.isfinite(x) else 0.0 for x in r_remain]
        self.analyzer.step(t_s, alarms, rho)
        t = self.allocator.ganging
        while self._pending:
            i = self._pending.pop(0)
            mismatch = np.abs(np.asarray(m.surf_pos_rad) - self._u_model) * (np.abs(t[:, i]) > 0)
            j = int(np.argmax(mismatch))
            c = self.channels[i]
            self._failed_ch[i] = True
            if mismatch[j] < self.fdi.surface_mismatch_rad:
                self._comp_off[i] = True
                self.events.append(Event(t_s, "failure_declared",
                                         f"channel {c}: compensation did not cancel the fault, but no surface "
                                         "departs from its command; compensation switched off, no reallocation",
                                         c, "error"))
                continue
            if self._surf_failed[j]:
                if not self.fdi.compensate_after_declaration:
                    self._comp_off[i] = True
                continue
            self._declare_surface(t_s, j, i, m, "compensation did not cancel it")
