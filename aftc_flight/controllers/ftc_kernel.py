r"""Compiled active FTC: NDI + NNAS actuator FDI + compensation + reallocation in one numba call per step.

:func:`active_ftc_step` is the active FTC of :mod:`aftc_flight.controllers.active_ftc` (whose module
docstring states steps 1-11 and their equations; the class there is the shell that sets these arrays
up and turns the flags into Events). In order:

1. outer loop (4.26)–(4.27) and onboard model f_in, B (4.22) (:mod:`.ndi_kernel`);
2. residual (4.20) :math:`r = g_{in}^{-1}(\dot\omega - f_{in} - B u_m)` with the onboard actuator
   model's output :math:`u_m` (4.30) (a declared surface at its measured position when
   ``Pf[PF_COMP_AFTER]``, step 8 of :mod:`.active_ftc`), synchronized filtering of the prediction when the
   angular accelerations are a filtered gyro derivative, and the remaining fault ρ against the nominal
   (uncompensated) actuator model;
3. NNAS (3.3)–(3.26) on r (:func:`aftc_flight.core.nnas.nnas_bank_update`), first-order detection
   filters of M and ρ, detector (:func:`aftc_flight.core.detection.detector_step`);
4. surface monitor (step 6), gain monitor (step 7), alarm bookkeeping;
5. fault analyzer, seed Algorithm 1 (:func:`aftc_flight.core.analyzer.analyzer_step`) with the
   reconfiguration;
6. compensation (4.29) with the actuator lead, the ganged allocation (4.23) or the reconfigured
   allocator, both actuator models, the airspeed loop.

Everything Python needs to produce the :class:`~aftc_flight.runtime.Event` objects of a step is
written into ``flags`` (:data:`N_FLAGS` floats, layout below);
:func:`events_from_flags` turns them into the Events, and needs to be called only
when ``flags[F_ANY] != 0``.

Parameter array ``Pf`` (:data:`N_PF`, read only)
-----------------------------------------------
=================  ======  ===================================================================
``PF_DT``          0       dt (s)
``PF_A_DET``       1       detection filter coefficient dt/(T_det + dt)
``PF_LEAD_ON``     2       1.0: actuator lead on (``FDISettings.actuator_lead``)
``PF_A_LEAD``      3       lead filter coefficient dt/(T_lead + dt)
``PF_LEAD``        4       lead time τ + T_d + dt (s)
``PF_ISO_ONLY``    5       1.0: ``compensate == "isolated"``
``PF_SURF_MON``    6       1.0: surface monitor on
``PF_GAIN_ON``     7       1.0: gain monitor on (``gain_window_s > 0``)
``PF_GAIN_W``      8       gain-window forgetting factor w = 1 − dt/T_w
``PF_XMIN2``       9       (gain_min_deflection_rad)²
``PF_MISMATCH``    10      surface_mismatch_rad
``PF_FAIL_FRAMES`` 11      frames of mismatch that declare a surface (window + persistence)
``PF_REALLOC``     12      1.0: reallocation on
``PF_HAS_SYNC``    13      1.0: synchronized filter on the prediction
``PF_TPINV``       14      T⁺ (3×6, row-major)
``PF_SURF_CH``     32      channel of each surface (6; −1 = none)
``PF_T``           38      ganging T (6×3, row-major)
``PF_NNAS``        56      NNAS bank parameters (``N_PNNAS`` = 24: :class:`aftc_flight.core.nnas.NNASParams`)
``PF_DET``         80      detector of M (9)
``PF_GDET``        89      gain detector (9)
``PF_SDET``        98      surface detector (18)
``PF_AN``          116     fault analyzer (4)
``PF_SYNC``        120     sync filter coefficients (6)
``PF_SACT_LEN``    126     length of one actuator-model state
``PF_COMP_AFTER``  127     1.0: ``FDISettings.compensate_after_declaration`` (step 8 of :mod:`.active_ftc`)
``PF_UNUSED``      128     not used (kept so the layout does not move)
``PF_U_HOLD``      129     command of a declared surface: its trim (6, step 9)
``PF_READMIT_N``   135     frames in band that re-admit a declared surface (0: never, last command frozen)
``PF_READMIT_RAD`` 136     band of the filtered position residual for re-admission (rad)
``PF_READMIT_MAX`` 137     re-admissions allowed per surface
``PF_STALE_N``     138     frames a stale gyro sample keeps its channels' updates held (0: off, step 10)
``PF_DLY_ROWS``    139     rows of the delay identification (delay_max_s/dt + 1; 0: off, step 11)
``PF_DLY_W``       140     its forgetting factor w = 1 - dt/delay_window_s
``PF_DLY_RATIO``   141     ``delay_ratio``
``PF_DLY_MIN_MS``  142     (delay_min_rate_radps · dt)²
``PF_DLY_PERS``    143     frames a delay must be accepted in a row before it takes effect
``PF_ACT``         144     actuator-model parameters (``N_PACT(6)`` = 19, :mod:`.ndi_kernel`)
=================  ======  ===================================================================

State array ``Sf`` (:data:`N_SF_BASE` + 2 × ``Pf[PF_SACT_LEN]``, updated in place)
-------------------------------------------------------------------------------
=====================  ======  ==============================================================
``SF_NNAS``            0       NNAS bank state (``N_SNNAS`` = 81: :class:`aftc_flight.core.nnas.NNASState`)
``SF_DET``             81      detector of M (9)
``SF_GDET``            90      gain detector (9)
``SF_SDET``            99      surface detector (18)
``SF_AN``              117     fault analyzer (9)
``SF_SYNC``            126     sync filter (19)
``SF_PRIMED``          145     1.0 after the first step
``SF_FAILED_CH``       146     channel declared failed (3)
``SF_M_PREV``          149     previous finite estimate (3)
``SF_M_DET``           152     low-passed M (3)
``SF_RHO_DET``         155     low-passed ρ (3)
``SF_MDOT``            158     filtered dM/dt of the lead (3)
``SF_PREV_ALARM``      161     previous step's alarms (3)
``SF_E_CMD``           164     surface position residual vs the command sent (6)
``SF_E_NOM``           170     ... vs the nominal command (6)
``SF_POS_COUNT``       176     frames both exceed the mismatch (6)
``SF_SURF_ALARM``      182     surface detector alarms (6)
``SF_SURF_FAILED``     188     surface declared failed (6)
``SF_U_SENT``          194     last surface command sent (6)
``SF_SXY``, ``SF_SXX`` 200/203 gain least-squares sums (3 + 3)
``SF_GAIN_ERR``        206     gain estimate θ (3)
``SF_GAIN_ALARM``      209     gain detector alarms (3)
``SF_U_MODEL``         212     actuator model output for the command sent (6)
``SF_U_NOM_MODEL``     218     ... for the nominal command (6)
``SF_RESID``           224     last residual r (3)
``SF_COMP_OFF``        227     channel's compensation (4.29) switched off (3)
``SF_IN_BAND``         230     frames a declared surface's residual stayed in the re-admission band (6)
``SF_READMITS``        236     re-admissions so far per surface (6)
``SF_STALE``           242     frames left in the stale window per gyro p, q, r (3, step 10)
``SF_TMP``             245     scratch of one step (``N_TMP`` = 168; no meaning between steps)
``SF_ACT_CMD``         413     actuator model of the command sent
``SF_ACT_NOM``         413+L   actuator model of the nominal command (L = ``Pf[PF_SACT_LEN]``)
``SF_ACT_CMD + 2L``    ...     delay identification (step 11), R = ``Pf[PF_DLY_ROWS]`` rows: ring index,
                               primed flag, previous positions (6), identified delay per surface (6),
                               frames in a row each surface's delay has been accepted (6),
                               ring of modelled positions for the command sent (R×6) and the nominal
                               (R×6), accumulated mismatch per lag (R×6), ring of the model's
                               frame-to-frame changes (R×6)
=====================  ======  ==============================================================

Flags ``flags`` (:data:`N_FLAGS`, written every step; 0/1 flags and the values the messages print)
------------------------------------------------------------------------------------------------
=================  ======  ===================================================================
``F_ANY``          0       number of event-producing happenings this step (0: no Event)
``F_ALARM_ON``     1       alarm raised on channel i (3)
``F_ALARM_OFF``    4       alarm cleared on channel i (3)
``F_MDET``         7       filtered M of channel i at this step (rad, 3)
``F_ISO``          10      1.0: the alarm vector changed (isolation Event)
``F_ISO_MASK``     11      bit i set: channel i alarms (any detector), set on an alarm change
``F_SURF_ON``      12      surface j's position alarm raised (6)
``F_SURF_E``       18      surface j's filtered position residual (rad, 6)
``F_SURF_DECL``    24      surface j declared by the surface monitor (6)
``F_SURF_POS``     30      measured position of surface j (rad, 6)
``F_GAIN_ON``      36      gain alarm raised on channel i (3)
``F_GAIN_STAT``    39      gain statistic of channel i (3)
``F_AN_RESULT``    42      analyzer declaration of channel i: 0 none, 1 no reallocation,
                           2 surface ``F_AN_SURF`` declared, 3 surface already declared (3)
``F_AN_SURF``      45      surface index of that declaration (3)
``F_ERROR``        48      0, or 1 NNAS non-finite (raise mode), 2/4/5 non-finite input of the M /
                           surface / gain detector, 3 non-finite ganged demand (``compensate_deflection``)
``F_ERROR_CH``     49      channel of that error
``F_ERROR_VAL``    50      the offending value (NNAS: the residual)
``F_SURF_READMIT`` 51      surface j re-admitted: its re-admission count, else 0 (6)
``F_DLY_ON``       57      surface j's command-path delay identified: its frames, else 0 (6)
``F_DLY_OFF``      63      surface j's command-path delay cleared: 1, else 0 (6)
=================  ======  ===================================================================

Cache
-----
The kernels are declared with :func:`aftc_flight.jit.kernel`, whose numba cache is fresh against
every module a kernel inlines (a stale cache cannot serve old code after an edit).
"""

from __future__ import annotations

import math

import numpy as np

from ..core.analyzer import analyzer_params_view, analyzer_state_view, analyzer_step
from ..core.detection import detector_params_view, detector_state_view, detector_step
from ..core.nnas import nnas_bank_update, nnas_params_size, nnas_params_view, nnas_state_size, nnas_state_view
from ..jit import kernel
from ..runtime import Event
from . import sync_kernel as fk
from . import ndi_kernel as nk
from .layout import (M_AGE, M_PDOT, M_SURF, N_SURF, O_ALARM, O_FAILED, O_FAULT_EST,
                     O_RESIDUAL, O_SURF, O_THROTTLE, O_WCMD)

RAD2DEG = 180.0 / math.pi

PF_DT, PF_A_DET, PF_LEAD_ON, PF_A_LEAD, PF_LEAD, PF_ISO_ONLY, PF_SURF_MON = 0, 1, 2, 3, 4, 5, 6
PF_GAIN_ON, PF_GAIN_W, PF_XMIN2, PF_MISMATCH, PF_FAIL_FRAMES, PF_REALLOC, PF_HAS_SYNC = 7, 8, 9, 10, 11, 12, 13
PF_TPINV = 14
#: the FDI blocks are the core kernels' flat buffers (named views built inside the kernel):
#: NNAS bank of 3 channels with m = n = 1, detectors of 3 / 6 channels, analyzer of 3
N_PNNAS = nnas_params_size(3, 1, 1)
N_SNNAS = nnas_state_size(3, 1, 1)
PF_SURF_CH = 32
PF_T = 38
PF_NNAS = 56
PF_DET = PF_NNAS + N_PNNAS
PF_GDET = PF_DET + 9
PF_SDET = PF_GDET + 9
PF_AN = PF_SDET + 18
PF_SYNC = PF_AN + 4
PF_SACT_LEN = PF_SYNC + 6
PF_COMP_AFTER = PF_SACT_LEN + 1
PF_UNUSED = PF_COMP_AFTER + 1
PF_U_HOLD = PF_UNUSED + 1
PF_READMIT_N = PF_U_HOLD + 6
PF_READMIT_RAD = PF_READMIT_N + 1
PF_READMIT_MAX = PF_READMIT_RAD + 1
PF_STALE_N = PF_READMIT_MAX + 1
PF_DLY_ROWS = PF_STALE_N + 1
PF_DLY_W = PF_DLY_ROWS + 1
PF_DLY_RATIO = PF_DLY_W + 1
PF_DLY_MIN_MS = PF_DLY_RATIO + 1
PF_DLY_PERS = PF_DLY_MIN_MS + 1
PF_ACT = PF_DLY_PERS + 1
N_PF = PF_ACT + nk.N_PACT(N_SURF)

SF_NNAS = 0
SF_DET = SF_NNAS + N_SNNAS
SF_GDET = SF_DET + 9
SF_SDET = SF_GDET + 9
SF_AN = SF_SDET + 18
SF_SYNC = SF_AN + 9
SF_PRIMED = SF_SYNC + 19
SF_FAILED_CH = SF_PRIMED + 1
SF_M_PREV = SF_FAILED_CH + 3
SF_M_DET = SF_M_PREV + 3
SF_RHO_DET = SF_M_DET + 3
SF_MDOT = SF_RHO_DET + 3
SF_PREV_ALARM = SF_MDOT + 3
SF_E_CMD = SF_PREV_ALARM + 3
SF_E_NOM = SF_E_CMD + 6
SF_POS_COUNT = SF_E_NOM + 6
SF_SURF_ALARM = SF_POS_COUNT + 6
SF_SURF_FAILED = SF_SURF_ALARM + 6
SF_U_SENT = SF_SURF_FAILED + 6
SF_SXY = SF_U_SENT + 6
SF_SXX = SF_SXY + 3
SF_GAIN_ERR = SF_SXX + 3
SF_GAIN_ALARM = SF_GAIN_ERR + 3
SF_U_MODEL = SF_GAIN_ALARM + 3
SF_U_NOM_MODEL = SF_U_MODEL + 6
SF_RESID = SF_U_NOM_MODEL + 6
SF_COMP_OFF = SF_RESID + 3
SF_IN_BAND = SF_COMP_OFF + 3
SF_READMITS = SF_IN_BAND + 6
SF_STALE = SF_READMITS + 6
SF_TMP = SF_STALE + 3
# scratch of one step (offsets from SF_TMP; contents meaningless between steps)
T_WC = 0
T_F_IN = 3
T_B = 6
T_G_IN = 24
T_G_INV = 33
T_BU = 42
T_BN = 45
T_PP = 48
T_Q = 54
T_R = 60
T_R_REM = 63
T_D1 = 66
T_D2 = 69
T_EST = 72
T_ALARMS = 75
T_S_AL = 78
T_XS = 84
T_STAT = 87
T_G_AL = 90
T_RHO = 93
T_NEWLY = 96
T_EST_F = 99
T_M_IN = 102
T_COMP = 105
T_WD = 108
T_NU = 111
T_U = 114
T_U_NOM = 120
T_CH = 126
T_V = 129
T_VC = 132
T_UM = 135
T_ZERO3 = 141
T_URES = 144
T_URES_NOM = 150
T_UDIFF = 156
T_BDIFF = 162
T_DECL = 165
N_TMP = 168
SF_ACT_CMD = SF_TMP + N_TMP
N_SF_BASE = SF_ACT_CMD

F_ANY = 0
F_ALARM_ON = 1
F_ALARM_OFF = 4
F_MDET = 7
F_ISO = 10
F_ISO_MASK = 11
F_SURF_ON = 12
F_SURF_E = 18
F_SURF_DECL = 24
F_SURF_POS = 30
F_GAIN_ON = 36
F_GAIN_STAT = 39
F_AN_RESULT = 42
F_AN_SURF = 45
F_ERROR = 48
F_ERROR_CH = 49
F_ERROR_VAL = 50
F_SURF_READMIT = 51
F_DLY_ON = 57
F_DLY_OFF = 63
N_FLAGS = 69
# delay-identification block (offsets from its start, after the two actuator states)
DL_I, DL_PRIMED, DL_PPREV, DL_HAT, DL_CNT, DL_RING = 0, 1, 2, 8, 14, 20

AN_NONE, AN_NO_REALLOC, AN_DECLARED, AN_ALREADY = 0, 1, 2, 3
ERR_NNAS, ERR_DETECTOR, ERR_COMPENSATE, ERR_SURF_DETECTOR, ERR_GAIN_DETECTOR = 1, 2, 3, 4, 5


# ------------------------------------------------------------------ set-up (Python side)
def build_buffers(ctrl, u0: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(Pf, Sf)`` of an :class:`~aftc_flight.controllers.active_ftc.ActiveFTCController`'s configuration
    (``fdi``, ``dt_s``, ``actuator``, ``accel_filter``, ``thresholds_rad``, ``persistence_s``,
    ``clear_fraction``, ``reallocation``, ``analyzer_tolerance_rad``, ``analyzer_confirmation_s``,
    ``allocator``, ``channels``, ``engine``) with the surfaces at
    ``u0`` (rad): the initial state of a flight.

    Raises
    ------
    ValueError
        A configuration the kernel does not cover (channel or surface count).
    """
    from ..core import Detector, NNASBank, NNASConfig
    from ..core.analyzer import FaultAnalyzer
    from .filters import ActuatorModel, SyncFilter

    cfg = ctrl.allocator.config
    n = len(cfg.surfaces)
    if n != N_SURF or len(ctrl.channels) != 3:
        raise ValueError(f"compiled active FTC needs 3 channels and {N_SURF} surfaces, "
                         f"got {len(ctrl.channels)} and {n}")
    fdi, dt, eng = ctrl.fdi, float(ctrl.dt_s), ctrl.engine
    u0 = np.asarray(u0, dtype=float)
    rate = float(ctrl.actuator[2]) if len(ctrl.actuator) > 2 and ctrl.actuator[2] is not None else None
    act = ActuatorModel(ctrl.actuator[0], ctrl.actuator[1], dt, n, cfg.u_min_rad, cfg.u_max_rad, u0, rate)
    pa_act, sa_act = nk.pack_actuator(act)
    lact = sa_act.shape[0]
    nnas = NNASBank([NNASConfig(m=1, n=1, theta0=fdi.theta0, P0=fdi.P0, R0=fdi.R0, eta=fdi.eta, Q=fdi.Q)] * 3,
                    engine=eng)
    det = Detector(ctrl.thresholds_rad, ctrl.persistence_s, ctrl.clear_fraction, dt, names=ctrl.channels,
                   engine=eng)
    gdet = Detector(np.array([x if x is not None else 1e9 for x in fdi.gain_thresholds]),  # None: off
                    ctrl.persistence_s, ctrl.clear_fraction, dt, names=ctrl.channels, engine=eng)
    sdet = Detector(np.full(n, fdi.surface_alarm_rad), ctrl.persistence_s, ctrl.clear_fraction, dt,
                    names=cfg.surfaces, engine=eng)
    an = FaultAnalyzer(ctrl.analyzer_tolerance_rad, ctrl.analyzer_confirmation_s, dt, names=ctrl.channels,
                       engine=eng)
    sync = SyncFilter(ctrl.accel_filter, dt, 6) if ctrl.accel_filter else None
    p_sy, s_sy = fk.pack_sync(sync, 6)
    t = np.asarray(ctrl.allocator.ganging, dtype=float)
    surf_ch = [int(np.argmax(np.abs(t[j]))) if np.any(t[j] != 0) else -1 for j in range(n)]
    nd = int(round(fdi.delay_max_s / dt)) + 1 if fdi.delay_max_s > 0 else 0
    pf = np.zeros(N_PF)
    pf[PF_DT] = dt
    pf[PF_A_DET] = dt / (fdi.detection_filter_s + dt)
    pf[PF_LEAD_ON] = 1.0 if fdi.actuator_lead else 0.0
    pf[PF_A_LEAD] = dt / (fdi.lead_filter_s + dt)
    pf[PF_LEAD] = ctrl.actuator[0] + ctrl.actuator[1] + dt
    pf[PF_ISO_ONLY] = 1.0 if fdi.compensate == "isolated" else 0.0
    pf[PF_SURF_MON] = 1.0 if fdi.surface_monitor else 0.0
    pf[PF_GAIN_ON] = 1.0 if fdi.gain_window_s > 0 else 0.0
    pf[PF_GAIN_W] = (1.0 - dt / fdi.gain_window_s) if fdi.gain_window_s > 0 else 0.0
    pf[PF_XMIN2] = fdi.gain_min_deflection_rad ** 2
    pf[PF_MISMATCH] = fdi.surface_mismatch_rad
    pf[PF_FAIL_FRAMES] = int(round((fdi.compensation_window_s + fdi.failure_persistence_s) / dt))
    pf[PF_REALLOC] = 1.0 if ctrl.reallocation else 0.0
    pf[PF_HAS_SYNC] = 1.0 if sync is not None else 0.0
    pf[PF_TPINV:PF_TPINV + 18] = np.linalg.pinv(t).ravel()
    pf[PF_SURF_CH:PF_SURF_CH + 6] = surf_ch
    pf[PF_T:PF_T + 18] = t.ravel()
    pf[PF_NNAS:PF_NNAS + N_PNNAS] = nnas.params_buffer
    pf[PF_DET:PF_DET + 9] = det.params_buffer
    pf[PF_GDET:PF_GDET + 9] = gdet.params_buffer
    pf[PF_SDET:PF_SDET + 18] = sdet.params_buffer
    pf[PF_AN:PF_AN + 4] = an.params_buffer
    pf[PF_SYNC:PF_SYNC + 6] = p_sy
    pf[PF_SACT_LEN] = lact
    pf[PF_COMP_AFTER] = 1.0 if fdi.compensate_after_declaration else 0.0
    pf[PF_U_HOLD:PF_U_HOLD + 6] = u0  # command of a declared surface: its trim (step 9)
    pf[PF_READMIT_N] = int(round(fdi.readmit_s / dt))
    pf[PF_READMIT_RAD] = fdi.readmit_rad
    pf[PF_READMIT_MAX] = fdi.readmit_max
    pf[PF_STALE_N] = int(round(fdi.stale_settle_s / dt))
    pf[PF_DLY_ROWS] = nd
    if nd:
        pf[PF_DLY_W] = 1.0 - dt / fdi.delay_window_s
        pf[PF_DLY_RATIO] = fdi.delay_ratio
        pf[PF_DLY_MIN_MS] = (fdi.delay_min_rate_radps * dt) ** 2
        pf[PF_DLY_PERS] = int(round(fdi.delay_persistence_s / dt))
    pf[PF_ACT:PF_ACT + pa_act.shape[0]] = pa_act
    sf = np.zeros(N_SF_BASE + 2 * lact + (DL_RING + 4 * nd * N_SURF if nd else 0))
    sf[SF_NNAS:SF_NNAS + N_SNNAS] = nnas.state_buffer
    sf[SF_DET:SF_DET + 9] = det.state_buffer
    sf[SF_GDET:SF_GDET + 9] = gdet.state_buffer
    sf[SF_SDET:SF_SDET + 18] = sdet.state_buffer
    sf[SF_AN:SF_AN + 9] = an.state_buffer
    sf[SF_SYNC:SF_SYNC + 19] = s_sy
    sf[SF_U_SENT:SF_U_SENT + 6] = u0
    sf[SF_U_MODEL:SF_U_MODEL + 6] = u0
    sf[SF_U_NOM_MODEL:SF_U_NOM_MODEL + 6] = u0
    sf[SF_ACT_CMD:SF_ACT_CMD + lact] = sa_act
    sf[SF_ACT_CMD + lact:SF_ACT_CMD + 2 * lact] = sa_act
    if nd:
        r = SF_ACT_CMD + 2 * lact + DL_RING
        sf[r:r + nd * 6] = np.tile(u0, nd)
        sf[r + nd * 6:r + 2 * nd * 6] = np.tile(u0, nd)
    return pf, sf


#: per-step state by name: (offset in ``Sf``, length)
STATE_FIELDS = {
    "primed": (SF_PRIMED, 1), "failed_ch": (SF_FAILED_CH, 3), "m_prev": (SF_M_PREV, 3), "m_det": (SF_M_DET, 3),
    "rho_det": (SF_RHO_DET, 3), "mdot": (SF_MDOT, 3), "prev_alarm": (SF_PREV_ALARM, 3),
    "e_cmd": (SF_E_CMD, 6), "e_nom": (SF_E_NOM, 6), "pos_count": (SF_POS_COUNT, 6),
    "surf_alarm": (SF_SURF_ALARM, 6), "surf_failed": (SF_SURF_FAILED, 6), "u_sent": (SF_U_SENT, 6),
    "sxy": (SF_SXY, 3), "sxx": (SF_SXX, 3), "gain_err": (SF_GAIN_ERR, 3), "gain_alarm": (SF_GAIN_ALARM, 3),
    "u_model": (SF_U_MODEL, 6), "u_nom_model": (SF_U_NOM_MODEL, 6), "resid": (SF_RESID, 3),
    "comp_off": (SF_COMP_OFF, 3), "in_band": (SF_IN_BAND, 6), "readmits": (SF_READMITS, 6),
    "stale": (SF_STALE, 3),
}


def state_field(pf: np.ndarray, sf: np.ndarray, name: str) -> np.ndarray:
    """View of the state entry ``name`` (:data:`STATE_FIELDS`) of ``Sf``."""
    o, n = STATE_FIELDS[name]
    return sf[o:o + n]


def delay_state(pf: np.ndarray, sf: np.ndarray) -> dict[str, np.ndarray]:
    """Views of the delay identification's state (step 11): ``hat`` (identified frames per surface) and
    ``count`` (frames in a row accepted); zeros when the identification is off."""
    nd = int(pf[PF_DLY_ROWS])
    if not nd:
        return {"hat": np.zeros(N_SURF), "count": np.zeros(N_SURF)}
    o = SF_ACT_CMD + 2 * int(pf[PF_SACT_LEN])
    return {"hat": sf[o + DL_HAT:o + DL_HAT + N_SURF], "count": sf[o + DL_CNT:o + DL_CNT + N_SURF]}


# ------------------------------------------------------------------ the step
@kernel
def surface_monitor(pf, sf, t_s, meas, alarms, flags):
    r"""Step 6 of :mod:`.active_ftc`: per-surface position
    residuals :math:`e_j = \delta_{j,meas} - \mathrm{act}(u_j)` and :math:`e^{nom}_j` through the
    onboard actuator model (4.30), low-passed like M; their detector ORs the channel alarm; both above
    the mismatch for the failure window flag the surface for declaration (done by the caller, in
    surface order, after this function: ``flags[F_SURF_DECL + j]`` = 1 marks candidates).

    Returns the detector's error code (0 ok).
    """
    a = pf[PF_A_DET]
    thr = pf[PF_MISMATCH]
    for j in range(N_SURF):
        pos = meas[M_SURF + j]
        ec = sf[SF_E_CMD + j]
        en = sf[SF_E_NOM + j]
        ec += a * ((pos - sf[SF_U_MODEL + j]) - ec)
        en += a * ((pos - sf[SF_U_NOM_MODEL + j]) - en)
        sf[SF_E_CMD + j] = ec
        sf[SF_E_NOM + j] = en
        if abs(ec) > thr and abs(en) > thr:
            sf[SF_POS_COUNT + j] += 1.0
        else:
            sf[SF_POS_COUNT + j] = 0.0
    s_al = sf[SF_TMP + T_S_AL:SF_TMP + T_S_AL + N_SURF]
    dst = detector_state_view(sf[SF_SDET:SF_SDET + 3 * N_SURF], N_SURF)
    err = detector_step(detector_params_view(pf[PF_SDET:PF_SDET + 3 * N_SURF], N_SURF), dst, t_s,
                        sf[SF_E_CMD:SF_E_CMD + N_SURF], s_al)   # s_al: the change codes, then the alarms
    if err:
        return err
    s_al[:] = dst.alarm
    for j in range(N_SURF):
        i = int(pf[PF_SURF_CH + j])
        on = s_al[j] != 0.0
        if on and i >= 0:
            alarms[i] = 1.0
        if on and sf[SF_SURF_ALARM + j] == 0.0:
            flags[F_SURF_ON + j] = 1.0
            flags[F_SURF_E + j] = sf[SF_E_CMD + j]
            flags[F_ANY] += 1.0
        sf[SF_SURF_ALARM + j] = s_al[j]
    return 0


@kernel
def readmission(pf, sn, sf, flags):
    """Step 9 of :mod:`.active_ftc`: a
    declared surface whose filtered position residual stayed under ``Pf[PF_READMIT_RAD]`` for
    ``Pf[PF_READMIT_N]`` frames goes back into the allocation (at most ``Pf[PF_READMIT_MAX]`` times)."""
    band = pf[PF_READMIT_RAD]
    for j in range(N_SURF):
        if sf[SF_SURF_FAILED + j] != 0.0 and sf[SF_READMITS + j] < pf[PF_READMIT_MAX]:
            if abs(sf[SF_E_CMD + j]) < band:
                sf[SF_IN_BAND + j] += 1.0
            else:
                sf[SF_IN_BAND + j] = 0.0
            if sf[SF_IN_BAND + j] >= pf[PF_READMIT_N]:
                nk.readmit(sn[nk.S_ALLOC:nk.S_ALLOC_END], j)
                sf[SF_SURF_FAILED + j] = 0.0
                sf[SF_IN_BAND + j] = 0.0
                sf[SF_POS_COUNT + j] = 0.0
                sf[SF_READMITS + j] += 1.0
                i = int(pf[PF_SURF_CH + j])
                if i >= 0:
                    other = False
                    for k in range(N_SURF):
                        if sf[SF_SURF_FAILED + k] != 0.0 and int(pf[PF_SURF_CH + k]) == i:
                            other = True
                    if not other:
                        sf[SF_FAILED_CH + i] = 0.0
                flags[F_SURF_READMIT + j] = sf[SF_READMITS + j]
                flags[F_ANY] += 1.0


@kernel
def declare_surface(pn, pf, sn, sf, j, i, meas, flags):
    """Surface j failed, channel i declared (its compensation
    off unless ``Pf[PF_COMP_AFTER]``, step 8 of :mod:`.active_ftc`), the allocator holds j at its measured
    position, commanded to its trim (step 9; its last command frozen when re-admission is off)
    (:func:`.ndi_kernel.declare_failed`)."""
    sf[SF_SURF_FAILED + j] = 1.0
    if i >= 0:
        sf[SF_FAILED_CH + i] = 1.0
        if pf[PF_COMP_AFTER] == 0.0:
            sf[SF_COMP_OFF + i] = 1.0
    hold = pf[PF_U_HOLD + j] if pf[PF_READMIT_N] > 0.0 else sf[SF_U_SENT + j]
    nk.declare_failed(sn[nk.S_ALLOC:nk.S_ALLOC_END], j, False, 0.0, True, hold)
    sf[SF_IN_BAND + j] = 0.0
    flags[F_SURF_POS + j] = meas[M_SURF + j]
    flags[F_ANY] += 1.0


@kernel
def gain_monitor(pf, sf, t_s, est, alarms, flags):
    r"""Step 7 of :mod:`.active_ftc`: exponentially weighted least squares of the NNAS
    estimate on the channel deflection :math:`x = T^{+} u_m`,

    .. math:: \hat\theta_c = \frac{\sum_k w^{N-k} M_{c,k} x_{c,k}}{\sum_k w^{N-k} x_{c,k}^2},\quad w = 1 - \Delta t/T_w,

    valid once the weighted rms deflection reaches the minimum; its detector ORs the channel alarm
    (unless the channel is declared failed). Returns the detector's error code.
    """
    w = pf[PF_GAIN_W]
    xmin2 = pf[PF_XMIN2]
    stat = sf[SF_TMP + T_STAT:SF_TMP + T_STAT + 3]
    stat[:] = 0.0
    xs = sf[SF_TMP + T_XS:SF_TMP + T_XS + 3]
    np.dot(pf[PF_TPINV:PF_TPINV + 3 * N_SURF].reshape((3, N_SURF)), sf[SF_U_MODEL:SF_U_MODEL + N_SURF], xs)
    for i in range(3):
        x = xs[i]
        e = est[i] if math.isfinite(est[i]) else 0.0
        sxy = w * sf[SF_SXY + i] + e * x
        sxx = w * sf[SF_SXX + i] + x * x
        sf[SF_SXY + i] = sxy
        sf[SF_SXX + i] = sxx
        if sxx * (1.0 - w) >= xmin2:
            sf[SF_GAIN_ERR + i] = sxy / sxx
            stat[i] = sf[SF_GAIN_ERR + i]
    g_al = sf[SF_TMP + T_G_AL:SF_TMP + T_G_AL + 3]
    dst = detector_state_view(sf[SF_GDET:SF_GDET + 9], 3)
    err = detector_step(detector_params_view(pf[PF_GDET:PF_GDET + 9], 3), dst, t_s, stat, g_al)
    if err:
        return err
    g_al[:] = dst.alarm
    for i in range(3):
        if g_al[i] != 0.0 and sf[SF_FAILED_CH + i] == 0.0:
            alarms[i] = 1.0
            if sf[SF_GAIN_ALARM + i] == 0.0:
                flags[F_GAIN_ON + i] = 1.0
                flags[F_GAIN_STAT + i] = stat[i]
                flags[F_ANY] += 1.0
        sf[SF_GAIN_ALARM + i] = g_al[i]
    return 0


@kernel
def analyze(pn, sn, pf, sf, t_s, alarms, meas, flags):
    """Step 5 of :mod:`.active_ftc`: Algorithm 1 on the filtered ρ (non-finite → 0), then the
    reconfiguration of each newly declared channel: the surface of the channel that departs most from
    the actuator model is declared, unless none departs by the mismatch (compensation off only, the
    seed's rule); an already declared surface keeps the channel's compensation under ``PF_COMP_AFTER``."""
    rho = sf[SF_TMP + T_RHO:SF_TMP + T_RHO + 3]
    for i in range(3):
        x = sf[SF_RHO_DET + i]
        rho[i] = x if math.isfinite(x) else 0.0
    newly = sf[SF_TMP + T_NEWLY:SF_TMP + T_NEWLY + 3]
    analyzer_step(analyzer_params_view(pf[PF_AN:PF_AN + 4], 3), analyzer_state_view(sf[SF_AN:SF_AN + 9], 3),
                  t_s, alarms, rho, newly)
    for i in range(3):
        if newly[i] == 0.0:
            continue
        best = -1.0
        j = 0
        for k in range(N_SURF):
            mm = abs(meas[M_SURF + k] - sf[SF_U_MODEL + k]) * (1.0 if abs(pf[PF_T + 3 * k + i]) > 0.0 else 0.0)
            if math.isnan(mm):  # numpy.argmax: the first NaN wins
                best = mm
                j = k
                break
            if mm > best:  # first maximum, as numpy.argmax
                best = mm
                j = k
        sf[SF_FAILED_CH + i] = 1.0
        flags[F_AN_SURF + i] = j
        if best < pf[PF_MISMATCH]:
            sf[SF_COMP_OFF + i] = 1.0
            flags[F_AN_RESULT + i] = AN_NO_REALLOC
            flags[F_ANY] += 1.0
        elif sf[SF_SURF_FAILED + j] != 0.0:
            if pf[PF_COMP_AFTER] == 0.0:
                sf[SF_COMP_OFF + i] = 1.0
            flags[F_AN_RESULT + i] = AN_ALREADY  # no Event
        else:
            flags[F_AN_RESULT + i] = AN_DECLARED
            declare_surface(pn, pf, sn, sf, j, i, meas, flags)


@kernel(_nrt=False)
def delay_identify(pf, sf, meas, flags):
    r"""Step 11 of :mod:`.active_ftc`: identify a command-path transport delay per surface from the
    position feedback.

    The onboard actuator model (4.30) is time-invariant, so a surface whose command arrives
    :math:`n` frames late sits where the model's output was :math:`n` frames ago. With
    :math:`d_{n,j}(k) = \Delta\delta_{j,meas}(k) - \Delta u_{m,j}(k-n)` (frame-to-frame changes:
    a bias, a ramp or a stuck surface shifts every candidate alike, only a delay lines one up),
    :math:`E_{n,j} \leftarrow w E_{n,j} + d_{n,j}^2` over ``delay_window_s``; the delay is
    :math:`\hat n_j = \arg\min_n E_{n,j}` (the first minimum) when :math:`E_{\hat n_j,j}` <
    ``delay_ratio`` · :math:`E_{0,j}` and the no-delay mismatch :math:`E_{0,j}(1-w)` is at least
    ``delay_min_rate_radps`` (RMS, per frame), else 0; it takes effect once it has been accepted for
    ``delay_persistence_s`` in a row. For the rest of the step ``sf[SF_U_MODEL]``/``sf[SF_U_NOM_MODEL]``
    hold the modelled positions (command sent and nominal) of :math:`\hat n_j` frames ago. Flat
    indexing and a ring of the model's frame-to-frame changes (2-D views were four times slower)."""
    nd = int(pf[PF_DLY_ROWS])
    o = SF_ACT_CMD + 2 * int(pf[PF_SACT_LEN])
    hm = o + DL_RING              # ring of modelled positions (command sent), row-major R×6
    hn = hm + nd * N_SURF         # ... for the nominal command
    e = hn + nd * N_SURF          # accumulated mismatch, lag-major R×6
    dm = e + nd * N_SURF          # ring of the model's frame-to-frame changes
    i = int(sf[o + DL_I]) + 1
    if i >= nd:
        i = 0
    ip = i - 1 if i > 0 else nd - 1
    sf[o + DL_I] = i
    for j in range(N_SURF):
        x = sf[SF_U_MODEL + j]
        sf[dm + i * N_SURF + j] = x - sf[hm + ip * N_SURF + j]  # before the row is overwritten
        sf[hm + i * N_SURF + j] = x
        sf[hn + i * N_SURF + j] = sf[SF_U_NOM_MODEL + j]
    if sf[o + DL_PRIMED] == 0.0:
        for j in range(N_SURF):
            sf[o + DL_PPREV + j] = meas[M_SURF + j]
        sf[o + DL_PRIMED] = 1.0
    w = pf[PF_DLY_W]
    dp0 = meas[M_SURF] - sf[o + DL_PPREV]
    dp1 = meas[M_SURF + 1] - sf[o + DL_PPREV + 1]
    dp2 = meas[M_SURF + 2] - sf[o + DL_PPREV + 2]
    dp3 = meas[M_SURF + 3] - sf[o + DL_PPREV + 3]
    dp4 = meas[M_SURF + 4] - sf[o + DL_PPREV + 4]
    dp5 = meas[M_SURF + 5] - sf[o + DL_PPREV + 5]
    r0 = i  # ring row of step k - n, walked backwards without a modulo
    for n in range(nd):
        b = e + n * N_SURF
        q = dm + r0 * N_SURF
        d = dp0 - sf[q]
        sf[b] = sf[b] * w + d * d
        d = dp1 - sf[q + 1]
        sf[b + 1] = sf[b + 1] * w + d * d
        d = dp2 - sf[q + 2]
        sf[b + 2] = sf[b + 2] * w + d * d
        d = dp3 - sf[q + 3]
        sf[b + 3] = sf[b + 3] * w + d * d
        d = dp4 - sf[q + 4]
        sf[b + 4] = sf[b + 4] * w + d * d
        d = dp5 - sf[q + 5]
        sf[b + 5] = sf[b + 5] * w + d * d
        r0 = r0 - 1 if r0 > 0 else nd - 1
    for j in range(N_SURF):
        sf[o + DL_PPREV + j] = meas[M_SURF + j]
    ratio = pf[PF_DLY_RATIO]
    min_ms = pf[PF_DLY_MIN_MS]
    a = 1.0 - w
    for j in range(N_SURF):
        e0 = sf[e + j]
        if not (e0 * a > min_ms):  # no mismatch to explain (the healthy case): no delay, no search
            nhat = 0
        else:
            best = 0  # numpy.argmin: the first minimum, or the first NaN
            bv = e0
            if not math.isnan(bv):
                for n in range(1, nd):
                    x = sf[e + n * N_SURF + j]
                    if math.isnan(x):
                        best = n
                        break
                    if x < bv:
                        bv = x
                        best = n
            nhat = best if sf[e + best * N_SURF + j] < ratio * e0 else 0
        if nhat != 0:  # in effect once accepted for PF_DLY_PERS frames in a row
            sf[o + DL_CNT + j] += 1.0
            if sf[o + DL_CNT + j] < pf[PF_DLY_PERS]:
                nhat = 0
        else:
            sf[o + DL_CNT + j] = 0.0
        old = int(sf[o + DL_HAT + j])
        if old == 0 and nhat != 0:
            flags[F_DLY_ON + j] = nhat
            flags[F_ANY] += 1.0
        elif old != 0 and nhat == 0:
            flags[F_DLY_OFF + j] = 1.0
            flags[F_ANY] += 1.0
        sf[o + DL_HAT + j] = nhat
        if nhat != 0:
            rr = i - nhat
            if rr < 0:
                rr += nd
            sf[SF_U_MODEL + j] = sf[hm + rr * N_SURF + j]
            sf[SF_U_NOM_MODEL + j] = sf[hn + rr * N_SURF + j]


@kernel
def active_ftc_step(pn, sn, pf, sf, meas, cmd, out, flags):
    r"""One step of the active FTC (steps 1-11 of the module docstring of
    :mod:`aftc_flight.controllers.active_ftc`), seed eqs. (4.20) (residual), (3.3)–(3.26) (NNAS),
    (4.29) (compensation :math:`v = g_{in}^{-1}(\dot\omega_d - f_{in}) - M`), (4.23) (ganged inversion),
    (4.24)–(4.27) (NDI loops), (4.30) (actuator models) and Algorithm 1 (fault analyzer).

    Writes ``out`` (:mod:`.layout`: surfaces, throttle, rate commands, M, alarms, failed flags,
    residual) and ``flags`` (module docstring). On ``flags[F_ERROR] != 0`` the step stopped on a
    non-finite input (``out`` is then incomplete); the shell raises the error as one line.
    """
    for k in range(N_FLAGS):
        flags[k] = 0.0
    t_s = meas[0]
    if pf[PF_DLY_ROWS] > 0.0:
        delay_identify(pf, sf, meas, flags)
    wc = sf[SF_TMP + T_WC:SF_TMP + T_WC + 3]
    nk.rate_command(pn, sn, meas, cmd, wc)
    f_in = sf[SF_TMP + T_F_IN:SF_TMP + T_F_IN + 3]
    b = sf[SF_TMP + T_B:SF_TMP + T_B + 3 * N_SURF].reshape((3, N_SURF))
    nk.onboard_inner(pn, meas, f_in, b)
    g_in = sf[SF_TMP + T_G_IN:SF_TMP + T_G_IN + 9].reshape((3, 3))
    nk.ganged_gin(pn[nk.P_ALLOC:nk.P_ALLOC_END], b, g_in)
    # 1. residual (4.20) with the modelled surface positions, a declared surface at its measured
    # position under PF_COMP_AFTER (step 8 of :mod:`.active_ftc`)
    # matrix products through numba's BLAS call, the one numpy's ``@`` makes: same rounding
    bu = sf[SF_TMP + T_BU:SF_TMP + T_BU + 3]
    bn = sf[SF_TMP + T_BN:SF_TMP + T_BN + 3]
    u_res = sf[SF_U_MODEL:SF_U_MODEL + N_SURF]
    u_res_nom = sf[SF_U_NOM_MODEL:SF_U_NOM_MODEL + N_SURF]
    declared = False
    if pf[PF_COMP_AFTER] != 0.0:
        any_failed = False
        for j in range(N_SURF):
            if sf[SF_SURF_FAILED + j] != 0.0:
                any_failed = True
        if any_failed:
            ur = sf[SF_TMP + T_URES:SF_TMP + T_URES + N_SURF]
            urn = sf[SF_TMP + T_URES_NOM:SF_TMP + T_URES_NOM + N_SURF]
            for j in range(N_SURF):
                if sf[SF_SURF_FAILED + j] != 0.0:
                    ur[j] = meas[M_SURF + j]
                    urn[j] = meas[M_SURF + j]
                else:
                    ur[j] = u_res[j]
                    urn[j] = u_res_nom[j]
            u_res = ur
            u_res_nom = urn
            declared = True
    np.dot(b, u_res, bu)
    np.dot(b, u_res_nom, bn)
    pp = sf[SF_TMP + T_PP:SF_TMP + T_PP + 6]
    for i in range(3):
        pp[i] = f_in[i] + bu[i]
        pp[3 + i] = f_in[i] + bn[i]
    if pf[PF_HAS_SYNC] != 0.0:
        if sf[SF_PRIMED] == 0.0:
            fk.sync_reset(pf[PF_SYNC:PF_SYNC + 6], sf[SF_SYNC:SF_SYNC + 19], pp)
        q = sf[SF_TMP + T_Q:SF_TMP + T_Q + 6]
        fk.sync_step(pf[PF_SYNC:PF_SYNC + 6], sf[SF_SYNC:SF_SYNC + 19], pp, q)
        pp[:] = q
    sf[SF_PRIMED] = 1.0
    g_inv = sf[SF_TMP + T_G_INV:SF_TMP + T_G_INV + 9].reshape((3, 3))
    inv_ok = nk.inv3(g_in, g_inv)
    r = sf[SF_TMP + T_R:SF_TMP + T_R + 3]
    r_rem = sf[SF_TMP + T_R_REM:SF_TMP + T_R_REM + 3]
    if inv_ok:
        d1 = sf[SF_TMP + T_D1:SF_TMP + T_D1 + 3]
        d2 = sf[SF_TMP + T_D2:SF_TMP + T_D2 + 3]
        for i in range(3):
            d1[i] = meas[M_PDOT + i] - pp[i]
            d2[i] = meas[M_PDOT + i] - pp[3 + i]
        nk.mul3(g_inv, d1, r)
        nk.mul3(g_inv, d2, r_rem)
    else:
        for i in range(3):
            r[i] = math.nan
            r_rem[i] = math.nan
    for i in range(3):
        sf[SF_RESID + i] = r[i]
    # step 10: channels whose residual uses a stale gyro sample hold their NNAS and analyzer updates
    if pf[PF_STALE_N] > 0.0:
        any_stale = False
        for c in range(3):
            if meas[M_AGE + c] > 0.0:
                sf[SF_STALE + c] = pf[PF_STALE_N]
            elif sf[SF_STALE + c] > 0.0:
                sf[SF_STALE + c] -= 1.0
            if sf[SF_STALE + c] > 0.0:
                any_stale = True
        if any_stale and inv_ok:
            for i in range(3):
                hold = False
                for c in range(3):
                    if sf[SF_STALE + c] > 0.0 and g_inv[i, c] != 0.0:
                        hold = True
                if hold:
                    r[i] = math.nan
                    r_rem[i] = math.nan
    # step 8: the declared surfaces' part g_in^-1 B (δ_meas - u_m), added to the reported estimate only
    decl = sf[SF_TMP + T_DECL:SF_TMP + T_DECL + 3]
    declared = declared and inv_ok
    if declared:
        ud = sf[SF_TMP + T_UDIFF:SF_TMP + T_UDIFF + N_SURF]
        for j in range(N_SURF):
            ud[j] = u_res[j] - sf[SF_U_MODEL + j]
        bd = sf[SF_TMP + T_BDIFF:SF_TMP + T_BDIFF + 3]
        np.dot(b, ud, bd)
        nk.mul3(g_inv, bd, decl)
    # 2. NNAS, 3. detection
    est = sf[SF_TMP + T_EST:SF_TMP + T_EST + 3]
    err = nnas_bank_update(nnas_params_view(pf[PF_NNAS:PF_NNAS + N_PNNAS], 3, 1, 1),
                           nnas_state_view(sf[SF_NNAS:SF_NNAS + N_SNNAS], 3, 1, 1), r, est)
    if err:
        flags[F_ERROR] = ERR_NNAS
        flags[F_ERROR_CH] = err - 1
        flags[F_ERROR_VAL] = r[err - 1]
        return
    a_det = pf[PF_A_DET]
    for i in range(3):
        e = est[i]
        x = r_rem[i]
        md = sf[SF_M_DET + i]
        rd = sf[SF_RHO_DET + i]
        sf[SF_M_DET + i] = md + a_det * ((e if math.isfinite(e) else md) - md)
        sf[SF_RHO_DET + i] = rd + a_det * ((x if math.isfinite(x) else rd) - rd)
        flags[F_MDET + i] = sf[SF_M_DET + i]
    alarms = sf[SF_TMP + T_ALARMS:SF_TMP + T_ALARMS + 3]
    dst = detector_state_view(sf[SF_DET:SF_DET + 9], 3)
    err = detector_step(detector_params_view(pf[PF_DET:PF_DET + 9], 3), dst, t_s, sf[SF_M_DET:SF_M_DET + 3],
                        alarms)   # alarms: the change codes, then the alarms
    if err:
        flags[F_ERROR] = ERR_DETECTOR
        flags[F_ERROR_CH] = err - 1
        return
    alarms[:] = dst.alarm
    if pf[PF_SURF_MON] != 0.0:
        err = surface_monitor(pf, sf, t_s, meas, alarms, flags)
        if err:
            flags[F_ERROR] = ERR_SURF_DETECTOR
            flags[F_ERROR_CH] = err - 1
            return
        if pf[PF_REALLOC] != 0.0:
            for j in range(N_SURF):
                if sf[SF_POS_COUNT + j] >= pf[PF_FAIL_FRAMES] and sf[SF_SURF_FAILED + j] == 0.0:
                    flags[F_SURF_DECL + j] = 1.0
                    declare_surface(pn, pf, sn, sf, j, int(pf[PF_SURF_CH + j]), meas, flags)
            if pf[PF_READMIT_N] > 0.0:
                readmission(pf, sn, sf, flags)
    if pf[PF_GAIN_ON] != 0.0:
        err = gain_monitor(pf, sf, t_s, est, alarms, flags)
        if err:
            flags[F_ERROR] = ERR_GAIN_DETECTOR
            flags[F_ERROR_CH] = err - 1
            return
    changed = False
    for i in range(3):
        if alarms[i] != sf[SF_PREV_ALARM + i]:
            changed = True
    if changed:
        for i in range(3):
            if alarms[i] != 0.0 and sf[SF_PREV_ALARM + i] == 0.0:
                flags[F_ALARM_ON + i] = 1.0
            elif sf[SF_PREV_ALARM + i] != 0.0 and alarms[i] == 0.0:
                flags[F_ALARM_OFF + i] = 1.0
        mask = 0  # the isolated set: channels alarmed by any detector (M, position, gain monitors)
        for i in range(3):
            if alarms[i] != 0.0:
                mask += 1 << i
        flags[F_ISO_MASK] = mask
        flags[F_ISO] = 1.0
        flags[F_ANY] += 1.0
    for i in range(3):
        sf[SF_PREV_ALARM + i] = alarms[i]
    # 5. fault analyzer (Algorithm 1)
    if pf[PF_REALLOC] != 0.0:
        analyze(pn, sn, pf, sf, t_s, alarms, meas, flags)
    # 4. compensation (4.29), with the actuator lead
    est_f = sf[SF_TMP + T_EST_F:SF_TMP + T_EST_F + 3]
    for i in range(3):
        est_f[i] = est[i] if math.isfinite(est[i]) else 0.0
    m_in = sf[SF_TMP + T_M_IN:SF_TMP + T_M_IN + 3]
    if pf[PF_LEAD_ON] != 0.0:
        a = pf[PF_A_LEAD]
        lead = pf[PF_LEAD]
        dt = pf[PF_DT]
        for i in range(3):
            md = sf[SF_MDOT + i]
            md = md + a * ((est_f[i] - sf[SF_M_PREV + i]) / dt - md)
            sf[SF_MDOT + i] = md
            m_in[i] = est_f[i] + lead * md
    else:
        for i in range(3):
            m_in[i] = est_f[i]
    for i in range(3):
        sf[SF_M_PREV + i] = est_f[i]
    iso_only = pf[PF_ISO_ONLY] != 0.0
    comp = sf[SF_TMP + T_COMP:SF_TMP + T_COMP + 3]
    for i in range(3):
        if (sf[SF_COMP_OFF + i] != 0.0 or not math.isfinite(est[i])
                or (iso_only and alarms[i] == 0.0)):
            comp[i] = 0.0
        else:
            comp[i] = -m_in[i]
    wd = sf[SF_TMP + T_WD:SF_TMP + T_WD + 3]
    nk.accel_demand(pn, meas, wc, cmd, True, wd)
    nu = sf[SF_TMP + T_NU:SF_TMP + T_NU + 3]
    nk.inner_virtual(wd, f_in, nu)
    pa = pn[nk.P_ALLOC:nk.P_ALLOC_END]
    sa = sn[nk.S_ALLOC:nk.S_ALLOC_END]
    surf_pos = meas[M_SURF:M_SURF + N_SURF]
    u = sf[SF_TMP + T_U:SF_TMP + T_U + N_SURF]
    u_nom = sf[SF_TMP + T_U_NOM:SF_TMP + T_U_NOM + N_SURF]
    ch = sf[SF_TMP + T_CH:SF_TMP + T_CH + 3]
    if nk.reconfigured(sa):
        zero3 = sf[SF_TMP + T_ZERO3:SF_TMP + T_ZERO3 + 3]
        zero3[:] = 0.0
        nk.allocate(pa, sa, b, nu, surf_pos, zero3, u_nom, ch)
        nk.allocate(pa, sa, b, nu, surf_pos, comp, u, ch)
    else:  # seed's ganged form: u = T (g_in^-1 nu - M), eq. (4.29)
        v = sf[SF_TMP + T_V:SF_TMP + T_V + 3]
        nk.ganged_virtual(pa, b, nu, g_inv, inv_ok, v)
        if not (math.isfinite(v[0]) and math.isfinite(v[1]) and math.isfinite(v[2])):
            flags[F_ERROR] = ERR_COMPENSATE
            return
        vc = sf[SF_TMP + T_VC:SF_TMP + T_VC + 3]
        for i in range(3):
            vc[i] = v[i] - -comp[i]
        nk.to_surfaces(pa, v, u_nom)
        nk.to_surfaces(pa, vc, u)
    lact = int(pf[PF_SACT_LEN])
    pact = pf[PF_ACT:]
    for j in range(N_SURF):
        sf[SF_U_SENT + j] = u[j]
    um = sf[SF_TMP + T_UM:SF_TMP + T_UM + N_SURF]
    nk.actuator_step(pact, sf[SF_ACT_CMD:SF_ACT_CMD + lact], u, um)
    nk.actuator_step(pact, sf[SF_ACT_CMD + lact:SF_ACT_CMD + 2 * lact], u_nom, sf[SF_U_NOM_MODEL:SF_U_NOM_MODEL + N_SURF])
    for j in range(N_SURF):
        sf[SF_U_MODEL + j] = um[j]
        out[O_SURF + j] = u[j]
    out[O_THROTTLE] = nk.throttle(pn, sn, meas, cmd)
    for i in range(3):
        out[O_WCMD + i] = wc[i]
        out[O_FAULT_EST + i] = est[i] + decl[i] if declared else est[i]
        out[O_ALARM + i] = alarms[i]
        out[O_FAILED + i] = sf[SF_FAILED_CH + i]
        out[O_RESIDUAL + i] = sf[SF_RESID + i]  # the residual, also where step 10 held the update


# ------------------------------------------------------------------ Events
def events_from_flags(t_s: float, flags, channels, surfaces, pf, fdi) -> list[Event]:
    """The Events of one step from its ``flags``, in the order the step raised them (the values the
    messages print are in ``flags``). Returns [] when ``flags[F_ANY] == 0``."""
    if flags[F_ANY] == 0.0:
        return []
    ev: list[Event] = []
    ch, surf = channels, surfaces
    sch = [int(x) for x in pf[PF_SURF_CH:PF_SURF_CH + N_SURF]]
    fl = flags.tolist()
    t_s = float(t_s)
    dt = float(pf[PF_DT])
    for j in range(N_SURF):  # step 11 comes first in the step
        c = ch[sch[j]] if sch[j] >= 0 else surf[j]
        if fl[F_DLY_ON + j]:
            ev.append(Event(t_s, "detection", f"{surf[j]} command path delayed by "
                            f"{int(fl[F_DLY_ON + j]) * dt:.3f} s (position feedback)", c, "warning"))
        elif fl[F_DLY_OFF + j]:
            ev.append(Event(t_s, "clear", f"{surf[j]} command path delay cleared", c))

    def declared(j: int, i: int, why: str) -> None:
        c = ch[i] if i >= 0 else surf[j]
        ev.append(Event(t_s, "failure_declared",
                        f"{surf[j]} declared failed at {fl[F_SURF_POS + j] * RAD2DEG:.1f} deg "
                        f"(channel {c}: {why})", c, "error"))
        ev.append(Event(t_s, "reconfiguration",
                        f"{surf[j]} removed from allocation, held as a known offset; "
                        "demand reallocated to the remaining surfaces", c, "warning"))

    for j in range(N_SURF):
        if fl[F_SURF_ON + j]:
            i = sch[j]
            ev.append(Event(t_s, "detection", f"{surf[j]} does not follow its command (position "
                            f"residual {fl[F_SURF_E + j] * RAD2DEG:.2f} deg)",
                            ch[i] if i >= 0 else None, "warning"))
    for j in range(N_SURF):
        if fl[F_SURF_DECL + j]:
            declared(j, sch[j], "position feedback: it neither follows the command nor the compensation")
    for j in range(N_SURF):
        if fl[F_SURF_READMIT + j]:
            i = sch[j]
            ev.append(Event(t_s, "reconfiguration",
                            f"{surf[j]} re-admitted to the allocation: it has followed its command for "
                            f"{fdi.readmit_s:.1f} s (re-admission {int(fl[F_SURF_READMIT + j])} of "
                            f"{fdi.readmit_max})", ch[i] if i >= 0 else surf[j], "info"))
    for i in range(3):
        if fl[F_GAIN_ON + i]:
            ev.append(Event(t_s, "detection", f"{ch[i]} effectiveness "
                            f"{100.0 * (1.0 + fl[F_GAIN_STAT + i]):.0f} % of the onboard model's "
                            "(gain estimate)", ch[i], "warning"))
    if fl[F_ISO]:
        for i in range(3):
            if fl[F_ALARM_ON + i]:
                ev.append(Event(t_s, "detection", f"fault alarm on {ch[i]} (|M| = "
                                f"{abs(fl[F_MDET + i]) * RAD2DEG:.2f} deg filtered)", ch[i], "warning"))
            elif fl[F_ALARM_OFF + i]:
                ev.append(Event(t_s, "clear", f"alarm cleared on {ch[i]}", ch[i]))
        mask = int(fl[F_ISO_MASK])
        iso = sorted(ch[i] for i in range(3) if mask & (1 << i))
        ev.append(Event(t_s, "isolation", "isolated: " + (", ".join(iso) or "none")))
    for i in range(3):
        res = int(fl[F_AN_RESULT + i])
        if res == AN_NO_REALLOC:
            ev.append(Event(t_s, "failure_declared",
                            f"channel {ch[i]}: compensation did not cancel the fault, but no surface "
                            "departs from its command; compensation switched off, no reallocation",
                            ch[i], "error"))
        elif res == AN_DECLARED:
            declared(int(fl[F_AN_SURF + i]), i, "compensation did not cancel it")
    return ev
