"""The compiled YF-22 closed loop: the same flights as :func:`aftc_flight.flight.runner.run`, faster.

``run(scenario, controller, *, seed=None, sinks=(), should_stop=..., progress=None, fdm=None)`` has the
runner's contract and returns the same :class:`~aftc_flight.runtime.RunResult` (signals to rounding,
same events, statuses and :class:`~aftc_flight.runtime.RunMeta`; ``RunResult.engine == "compiled"``,
``RunMeta.extra["engine"] == "compiled"``; ``RunMeta.extra["controller_engine"]`` says whether the control
law ran in its kernel ("kernel") or as its Python class ("python")). :func:`covers` says whether it does for a given scenario,
controller and sinks (None) or why not (a one-line reason).

Per JSBSim frame, Python does only: ``FGFDMExec.run()``, the cached property reads of
:data:`~aftc_flight.fast.sensor_kernel.RAW_PROPS` and the six surface positions, one numba call (truth,
status checks, sensor model, guidance look-up, controller, scripted faults, healthy actuator model,
record row; :mod:`.loop_kernel`), and the writes of the six surface commands and the throttle (plus
the fault properties on the steps where they change). Set-up (JSBSim trim, controller construction and
reset, the first measurement, fault shapes, guidance plan) and the end (metrics, RunResult) are the
reference runner's own code, so they cannot drift apart.

Random numbers: the sensor model's Generator makes the first measurement in Python; the rest of the
run's draws are taken in one block in the reference's order (:mod:`.sensor_kernel`); each sensor fault's
own Generator (noise, spike) likewise. Fault shapes are evaluated once on the step grid (``values``),
link faults through their precomputed source indices (:mod:`aftc_flight.flight.links`); JSBSim fault
properties are written only on the steps where they change.

Speed (benchmarks/bench_closed_loop.py, paper aileron, active FTC, 2 shared cores): ≈ 15 µs per step
against 5.2 µs of bare JSBSim stepping (ratio ≈ 0.34) with ``OPENBLAS_NUM_THREADS=1``; with the default
OpenBLAS thread pools a busy-waiting worker thread takes the second core and the loop costs ≈ 24 µs
(the kernels' BLAS products are 3×6: one thread is all they use). Kernels compile once per machine
(≈ 40 s with an empty numba cache; ≈ 0.3-0.5 s to load from the cache in a new process).

Run-time injections (sinks with ``poll_injections``, e.g. the MAVLink sink's MAV_CMD_INJECT_FAILURE):
polled before each step (``run(..., poll_every_steps=1)``, the reference's cadence: the same numbers);
each fault goes through the reference's Python ``FaultInjector.inject`` and sensor model, and the
kernel's fault tables are rebuilt from them with the kernel's own fault state carried over
(:func:`_repack_faults`, ≈ 3 ms per injection on a 60 s flight). Polling the real MavlinkSink every
step costs ≈ 2.7 µs/step (0.7-0.9 µs the call, ≈ 1 µs the status check that skips the poll at a
stopping step, the rest the sink's 50 Hz inbound reads; the loop with the sink at its default rates
≈ 24.5 µs/step against 21.7 without polls), every 12 steps ≈ 0.8 (benchmarks/bench_closed_loop.py
``--mavlink``): the default stays 1, exact, for ≈ 11 % of the loop; a whole 40 s run with the
MavlinkSink takes ≈ 25-27 µs/step here against ≈ 194 µs/step in the reference loop.

Controllers: ``ndi`` runs :func:`~aftc_flight.controllers.ndi_kernel.ndi_step` inside the step kernel,
``indi`` :func:`~aftc_flight.controllers.indi_kernel.indi_step`, ``adaptive-ftc``
:func:`~aftc_flight.controllers.adaptive_kernel.adaptive_step`, ``active-ftc``
:func:`~aftc_flight.controllers.ftc_kernel.active_ftc_step`; any other controller (a replaced or wrapped class, or
``python_controller=True``) runs its Python class between two compiled halves of the step (exact, but
only the loop's own parts are faster).
"""

from __future__ import annotations

import inspect
import math
import time
from typing import Callable, Sequence

import numpy as np

from ..runtime import (STATUS_CRASHED, STATUS_DIVERGED, STATUS_ERROR, STATUS_INTERRUPTED, STATUS_OK,
                       Event, RunMeta, RunResult)
from ..controllers import layout as L
from . import loop_kernel as K
from . import sensor_kernel as SK

ENGINE = "compiled"
#: whether fault onset/end Events also go to the sinks (the reference runner does since 4158ece; before it,
#: only the controller's Events did)
FAULT_EVENTS_TO_SINKS = True
#: controllers whose control law runs inside the step kernel
COMPILED_CONTROLLERS = ("ndi", "active-ftc", "indi", "adaptive-ftc")


def stock_controller(ctrl, name: str) -> bool:
    """Whether ``ctrl`` is exactly the class the ``name`` kernel reproduces, with none of its methods
    replaced (a monkeypatched method or a wrapper object is flown by its Python ``step``, never by
    a kernel that would ignore the change)."""
    from ..controllers.active_ftc import ActiveFTCController
    from ..controllers.adaptive import AdaptiveFTCController
    from ..controllers.indi import INDIController
    from ..controllers.ndi import NDIController

    cls = {"ndi": NDIController, "active-ftc": ActiveFTCController, "indi": INDIController,
           "adaptive-ftc": AdaptiveFTCController}.get(name)
    if cls is None or type(ctrl) is not cls:
        return False
    for klass in cls.__mro__:
        if not klass.__module__.startswith("aftc_flight."):
            continue
        for v in vars(klass).values():
            f = v.__func__ if isinstance(v, (staticmethod, classmethod)) else v
            if inspect.isfunction(f) and (f.__module__ != klass.__module__
                                          or not f.__qualname__.startswith(klass.__name__ + ".")):
                return False
    return not any(inspect.isfunction(v) or inspect.ismethod(v) for v in vars(ctrl).values())


def _replaced_reference_piece() -> str | None:
    """The first reference method or function the compiled loop re-implements that has been replaced
    at run time (monkeypatched), or None: such a run is the reference's to fly."""
    from ..airframe import jsbsim_plant, kinematics
    from ..flight import faults, guidance, links, plant, sensors, setup

    for klass in (sensors.SensorModel, faults.FaultInjector, plant.JSBSimIO, jsbsim_plant.JSBSimPlant,
                  guidance.GuidancePlan, links.LinkBank):
        for name, v in vars(klass).items():
            f = v.__func__ if isinstance(v, (staticmethod, classmethod)) else v
            if inspect.isfunction(f) and (f.__module__ != klass.__module__
                                          or not f.__qualname__.startswith(klass.__name__ + ".")):
                return f"{klass.__module__}.{klass.__name__}.{name}"
    for mod, names in ((guidance, ("build_plan", "prefilter", "prefilter_matrices")),
                       (setup, ("signal_names", "surface_limits")),
                       (jsbsim_plant, ("ned_from_origin",)), (kinematics, ("wind_angles",))):
        for n in names:
            f = getattr(mod, n, None)
            if not (inspect.isfunction(f) and f.__module__ == mod.__name__ and f.__qualname__ == n):
                return f"{mod.__name__}.{n}"
    return None


def covers(scenario, controller: str, sinks: Sequence = (), *, python_controller: bool = False) -> str | None:
    """None when :func:`run` flies this combination exactly as :func:`aftc_flight.flight.runner.run`
    does (to rounding), else the reason as one line.

    Covered: actuator faults (bias, loss of effectiveness, stuck, float, hardover; any shape), sensor
    faults (all seven modes), link faults (delay, dropout) on command and measurement links, ideal and
    filtered-gyro angular accelerations, noise/bias, turbulence, model error, sinks with ``step``,
    ``step_row`` or ``step_block``, and sinks that poll run-time injections (``poll_injections``, e.g.
    the MAVLink sink's MAV_CMD_INJECT_FAILURE): :func:`run` polls them before every step by default
    (``poll_every_steps=1``, the reference runner's cadence: the same numbers), see :func:`run` for
    the latency of larger cadences. Refused: other plants, fault modes or link shapes the reference
    refuses (it returns an error result), a controller without a compiled kernel (unless
    ``python_controller``), and a step-record layout that differs from the kernels'
    (``runner.signal_names()`` changed).
    """
    from ..controllers import CONTROLLERS
    from ..flight import setup
    from ..flight.faults import unsupported_faults

    if getattr(scenario, "plant", "yf22") != "yf22":
        return f"plant {scenario.plant} has no compiled loop"
    if controller not in CONTROLLERS:
        return f"unknown controller {controller!r}"
    if not python_controller:
        if controller not in COMPILED_CONTROLLERS:
            return f"controller {controller} has no compiled kernel"
    dt = float(scenario.dt_s)
    if unsupported_faults(scenario.faults, dt, int(round(scenario.duration_s / dt)), scenario.seed):
        return "unsupported fault modes or link-fault shapes (the reference refuses them too)"
    patched = _replaced_reference_piece()
    if patched is not None:
        return f"{patched} was replaced at run time (the reference flies it)"
    if tuple(setup.signal_names()) != K.REC_NAMES:
        return "the runner's step-record names differ from the compiled record layout"
    return None


# ------------------------------------------------------------------ packing of the reference objects
def _pack_injector(injector, limits, dt_s):
    """``(ip, ist, fi, fv)`` of a freshly built :class:`~aftc_flight.flight.faults.FaultInjector`."""
    from ..flight.setup import T_PINV

    act = injector.act
    frames = int(act.frames)
    ip = np.zeros(K.N_IP)
    ip[K.IP_B0], ip[K.IP_B1], ip[K.IP_A1] = act._b0, act._b1, act._a1
    if act.max_step is not None:
        ip[K.IP_MAXSTEP], ip[K.IP_HAS_RATE] = act.max_step, 1.0
    ip[K.IP_FRAMES] = frames
    ip[K.IP_LO:K.IP_LO + 6] = act._lo
    ip[K.IP_HI:K.IP_HI + 6] = act._hi
    ip[K.IP_NMIN:K.IP_NMIN + 6] = limits[0]
    ip[K.IP_NMAX:K.IP_NMAX + 6] = limits[1]
    ip[K.IP_TPINV:K.IP_TPINV + 18] = np.asarray(T_PINV, dtype=float).ravel()
    ist = np.zeros(K.IS_BUF + 6 * max(frames, 1))
    ist[K.IS_Z:K.IS_Z + 6] = act._z
    ist[K.IS_PREV:K.IS_PREV + 6] = act._prev
    ist[K.IS_BUF:] = np.asarray(act._buf, dtype=float).ravel()
    ist[K.IS_IDX] = act._i
    ist[K.IS_MPOS:K.IS_MPOS + 6] = injector._model_pos
    ist[K.IS_MPREV:K.IS_MPREV + 6] = injector._model_prev
    ist[K.IS_EFF:K.IS_EFF + 6] = injector._eff
    ist[K.IS_BIAS:K.IS_BIAS + 6] = injector._bias
    ist[K.IS_HELD:K.IS_HELD + 6] = [1.0 if h else 0.0 for h in injector._held]
    ist[K.IS_ACT:K.IS_ACT + 6] = [1.0 if a else 0.0 for a in injector._active]
    ist[K.IS_ACTPREV:K.IS_ACTPREV + 6] = [1.0 if a else 0.0 for a in injector._active_prev]
    ist[K.IS_HOLDW:K.IS_HOLDW + 6] = math.nan
    n_items = len(injector.items)
    n_t = injector.t.shape[0]
    fi = np.zeros((n_items, K.FI_COLS))
    fv = np.zeros((n_items, n_t))
    for m, it in enumerate(injector.items):
        _pack_item(it, fi[m], fv[m])
    return ip, ist, fi, fv


def _pack_item(it, fi_row, fv_row) -> None:
    """One actuator fault of the injector (``_Active``) into its ``fi`` row and ``fv`` row (in place)."""
    if it.mode not in K.MODE_CODES:
        raise ValueError(f"compiled loop: actuator mode {it.mode!r} has no kernel")
    fi_row[K.FI_MODE] = K.MODE_CODES[it.mode]
    fi_row[K.FI_ONSET] = it.onset_s
    fi_row[K.FI_END] = it.end_s
    fi_row[K.FI_VEC:K.FI_VEC + 6] = it.vec
    vals = np.asarray(it.values, dtype=float)
    if vals.shape != fv_row.shape:
        raise ValueError("compiled loop: a fault's values do not cover the step grid")
    fv_row[:] = vals


def _plan_table(plan) -> np.ndarray:
    n = plan.t_s.shape[0]
    tab = np.zeros((n, K.PLAN_COLS))
    tab[:, L.C_X:L.C_X + 3] = plan.cmd_rad
    tab[:, L.C_XDOT:L.C_XDOT + 3] = plan.cmd_dot_radps
    tab[:, L.C_XDDOT:L.C_XDDOT + 3] = plan.cmd_ddot_radps2
    tab[:, L.C_HAS_DDOT] = 1.0
    tab[:, L.C_VT] = plan.vt_cmd_mps
    tab[:, L.N_CMD:L.N_CMD + 3] = plan.pilot_rad * K.R2D  # as the runner's pilot_deg
    return tab


def _raw_getters(io):
    plant = io.plant
    from ..airframe import SURFACES

    names = list(SK.RAW_PROPS) + [f"fcs/{s}/pos-rad" for s in SURFACES]
    return [plant.node(n).get_double_value for n in names]


# ------------------------------------------------------------------ run
def run(scenario, controller: str, *, seed: int | None = None, sinks: Sequence = (),
        should_stop: Callable[[], bool] = lambda: False, progress: Callable[[float], None] | None = None,
        fdm=None, python_controller: bool = False, poll_every_steps: int = 1) -> RunResult:
    """Fly ``scenario`` with ``controller`` through the compiled loop (contract of
    :func:`aftc_flight.flight.runner.run`; see the module docstring). A combination that
    :func:`covers` refuses returns an ``error`` result with the reason (it is never flown differently).

    Run-time injections: the sinks with ``poll_injections`` are polled at step ``k`` (``t = k·dt``)
    when ``k % poll_every_steps == 0``, before the step's kernel call; each returned fault goes
    through the Python ``FaultInjector.inject`` (as in the reference), the kernel's fault tables are
    rebuilt from the injector and sensor model (the kernel's fault state carried over) and the Events
    go with step ``k``'s (per-step sinks: after that step's row; block sinks: with the block that
    holds step ``k``). With ``poll_every_steps=1`` (default) this is the reference's cadence and
    the results equal the reference runner's; a cadence ``N > 1`` applies an injection up to
    ``N - 1`` steps later than the reference would. Block sinks (``step_block``) see the rows at the
    block boundaries (0.1 s), so what they decide from the latest row (MAVLink STUCK: the current
    position) and when their inbound command was read is up to one block (0.1 s) late — the
    injection's latency is at most one block. A run that stops at step ``k`` (plant diverged,
    crashed, lost control) does not poll at ``k``, as the reference.
    """
    if isinstance(poll_every_steps, bool) or not isinstance(poll_every_steps, (int, np.integer)) \
            or poll_every_steps < 1:
        raise ValueError(f"poll_every_steps must be an integer >= 1, got {poll_every_steps!r}")
    from ..airframe.data import SURFACES
    from ..controllers import CONTROLLERS
    from ..controllers.defaults import DEFAULT_FDI
    from ..flight import setup as R
    from ..flight.faults import unsupported_faults
    from .plan_kernel import build_plan_fast
    from ..flight.metrics import flight_metrics
    from ..flight.sensors import FAULT_CHANNELS

    wall0 = time.perf_counter()
    seed = scenario.seed if seed is None else int(seed)
    dt = float(scenario.dt_s)
    n_steps = int(round(scenario.duration_s / dt))
    names = R.signal_names()
    channels = R.CHANNELS

    def fail(msg: str) -> RunResult:
        return RunResult(scenario.name, "yf22", controller, STATUS_ERROR, 0.0, msg, 0.0,
                         time.perf_counter() - wall0, np.zeros(0), {n: np.zeros(0) for n in names}, [], {},
                         engine=ENGINE)

    if controller not in CONTROLLERS:
        return fail(f"unknown controller {controller!r}; known: {', '.join(CONTROLLERS)}")
    refused = unsupported_faults(scenario.faults, dt, n_steps, seed)
    if refused:
        return fail(f"faults[{refused[0][0]}]: {refused[0][1]}")
    why = covers(scenario, controller, sinks, python_controller=True)
    if why is not None:
        return fail(f"compiled loop: {why}")
    if python_controller or controller not in COMPILED_CONTROLLERS:
        kind = 0
    else:
        kind = {"ndi": 1, "active-ftc": 2, "indi": 3, "adaptive-ftc": 4}[controller]
    # -- set-up: the reference runner's own --
    try:
        io, model, data, u_min, u_max, rate, sensors, ctrl, injector = R.set_up_run(scenario, controller, seed,
                                                                                    dt, n_steps, fdm)
    except (ValueError, RuntimeError) as e:
        return fail(str(e).splitlines()[0])

    truth0 = io.truth()
    sensors.reset(truth0)
    m0 = sensors.measure(truth0)
    trim_surf = truth0.surf_pos_rad.copy()
    trim = {"alpha_deg": truth0.x_out_rad[1] * R.R2D, "beta_deg": 0.0, "mu_deg": 0.0,
            "vt_mps": truth0.vt_mps}

    def profile(sig, t, trim_value):
        if sig not in scenario.commands:
            return np.full(np.shape(t), trim_value)
        return scenario.command_values(sig, t, trim_value)

    plan = build_plan_fast(profile, scenario.duration_s, dt, trim)  # == guidance.build_plan, bit for bit
    ctrl.reset(m0, trim_surf, truth0.throttle)
    if kind and not stock_controller(ctrl, controller):
        kind = 0  # a replaced or wrapped controller: its own Python step, between the compiled halves
    thresholds_deg = {c: float(getattr(ctrl, "thresholds_rad", DEFAULT_FDI.thresholds_rad)[i] * R.R2D)
                      for i, c in enumerate(channels)}
    meta = RunMeta(scenario.name, "yf22", controller, dt, float(scenario.duration_s), names,
                   fdi_channels=channels if controller == "active-ftc" else (),
                   thresholds=thresholds_deg if controller == "active-ftc" else {},
                   extra={"seed": seed, "controller_class": type(ctrl).__name__,
                          "runtime_sensor_channels": FAULT_CHANNELS, "engine": ENGINE,
                          "controller_engine": "kernel" if kind else "python"})

    # -- compiled state (one workspace array W, see loop_kernel.WORK_PARTS) --
    sp, ss, n_draw = SK.pack_sensor_params(sensors)
    noise = sensors.rng.standard_normal((n_steps + 1, n_draw)) if n_draw else np.zeros((n_steps + 1, 0))
    ip, ist, fi, fv = _pack_injector(injector, (u_min, u_max), dt)
    # fault data rows: actuator-fault values | sensor-fault values and draws | sensor links | command links
    n_t = injector.t.shape[0]
    sfi, sfd = SK.pack_sensor_faults(sensors, injector.t, fv.shape[0])  # after the first measurement
    slink, slrows = SK.pack_links(sensors.links, fv.shape[0] + sfd.shape[0], False, 9)
    clink, clrows = SK.pack_links(injector.links, fv.shape[0] + sfd.shape[0] + slrows.shape[0], True, 6)
    fdat = np.zeros((fv.shape[0] + sfd.shape[0] + slrows.shape[0] + clrows.shape[0], n_t))
    o = 0
    for block in (fv, sfd, slrows, clrows):
        if block.shape[0]:
            fdat[o:o + block.shape[0]] = block
        o += block.shape[0]
    link_events = _command_link_events(injector.links)
    parts = {"raw": np.zeros(SK.N_RAW), "pc": SK.pack_plant_constants(io.plant._origin),
             "tr": SK.truth_from_python(truth0, io._last), "sp": sp, "ss": ss, "meas": np.zeros(L.N_MEAS),
             "cmd": np.zeros(L.N_CMD), "out": np.zeros(L.N_OUT), "ip": ip, "ist": ist,
             "wr": np.zeros(K.N_WR), "evb": np.zeros(1 + 2 * len(injector.items)), "fi": fi,
             "dt": np.array([dt]), "scr": np.zeros(K.N_SCR), "sfi": sfi, "serr": np.zeros(9),
             "slink": slink, "clink": clink, "dims": np.array([float(n_draw), float(n_t)]),
             "noise": noise, "plan": _plan_table(plan), "fdat": fdat,
             "rec": np.zeros((n_steps + 1) * K.N_REC)}
    ftc_events = None
    if kind == 1:
        from ..controllers.ndi_kernel import pack_ndi
        parts["c0"], parts["c1"] = pack_ndi(ctrl)
    elif kind == 2:
        ctrl_parts, ftc_events = ftc_loop_parts(ctrl)
        parts.update(ctrl_parts)
    elif kind == 3:
        from ..controllers.indi_kernel import pack_indi
        parts["c0"], parts["c1"], parts["c2"], parts["c3"] = pack_indi(ctrl)
    elif kind == 4:
        from ..controllers.adaptive_kernel import pack_adaptive
        parts["c0"], parts["c1"], parts["c2"], parts["c3"] = pack_adaptive(ctrl)
    w = K.build_workspace(parts)

    def views(w):
        """The Python-side views of ``W`` (taken again when run-time injections rebuild it)."""
        if ftc_events is not None:  # the controller's arrays are the workspace's: it holds the loop's state
            ftc_events.Pn, ftc_events.Sn, ftc_events.Pf, ftc_events.Sf = (K.workspace_part(w, c)
                                                                          for c in ("c0", "c1", "c2", "c3"))
        return (K.workspace_part(w, "c4"), K.workspace_part(w, "raw"), K.workspace_part(w, "meas"),
                K.workspace_part(w, "out"), K.workspace_part(w, "wr"), K.workspace_part(w, "evb"),
                K.workspace_part(w, "tr"), K.workspace_part(w, "scr")[5 * L.N_SURF:6 * L.N_SURF],
                K.workspace_part(w, "rec").reshape((n_steps + 1, K.N_REC)),  # a view: the kernels write it
                K.workspace_part(w, "pc"))

    ftc_flags, raw, meas, out, wr, evb, tr, scr_u, rec, pc_v = views(w)
    truth_from_raw, status_check = SK.truth_from_raw, K.status_check
    pollers = [s for s in sinks if hasattr(s, "poll_injections")]
    poll_n = int(poll_every_steps)
    sf_objs = [f for _, f in sensors.faults]  # the kernel's sensor-fault rows, in order
    dead_sf: set = set()
    repack_k = -1  # a step whose tables must be rebuilt without a new injection (see _repack_faults)

    for s in sinks:
        s.start(meta)
    block_mode = bool(sinks) and all(callable(getattr(s, "step_block", None)) for s in sinks)
    sink_steps = [(s.step_row, True) if callable(getattr(s, "step_row", None)) else (s.step, False)
                  for s in sinks]
    map_sinks = not all(by_row for _, by_row in sink_steps)
    diag_cols = [(k, K.REC_NAMES.index(k)) for k in names if k in ("p_cmd_dps", "q_cmd_dps", "r_cmd_dps")
                 or k.startswith(("fault_est_", "alarm_", "failed_"))]
    pop = getattr(ctrl, "pop_events", None) if kind == 0 else None
    events: list[Event] = []
    pending: list[Event] = []  # controller events not yet delivered to block sinks
    labels = [(it.label, it.channel) for it in injector.items]

    getters = _raw_getters(io)
    plant = io.plant
    cmd_set = [plant.node(f"fcs/{s}/cmd-rad").set_double_value for s in SURFACES]
    c0, c1, c2, c3, c4, c5 = cmd_set
    thr_set = plant.node("fcs/throttle-cmd-norm").set_double_value
    fdm_run = io.fdm.run
    step_kernel = {1: K.step_ndi, 2: K.step_ftc, 3: K.step_indi, 4: K.step_adaptive}.get(kind)
    pre = K.step_python_pre
    post = K.step_python_post
    t_grid = np.arange(n_steps + 1) * dt

    status, msg, status_t = STATUS_OK, "completed", None
    next_prog = 0.0
    block0 = 0
    next_block = 0.1
    n_rec = 0
    ok = True
    stop_any, fault_bits = K.STOP_PLANT_DIVERGED, K.CODE_FAULT_WRITES | K.CODE_FAULT_EVENTS
    nonfinite_bit, ctrl_ev_bit = K.CODE_CTRL_NONFINITE, K.CODE_CTRL_EVENTS
    wr7 = wr[0:7]
    next_link_k = min(link_events, default=-1)
    no_events: tuple = ()
    for k in range(n_steps + 1):
        inj_ev = no_events
        if pollers and (k % poll_n == 0 or k == repack_k):
            # run-time injections (the reference polls after measurement k, before the faults of step k:
            # this step's measurement is not changed by them, see _repack_faults)
            due = k % poll_n == 0
            if due and k > 0:  # the reference stops before polling when the last frame ended the run
                truth_from_raw(raw, pc_v, tr)  # (the kernel recomputes the same truth from raw)
                due = status_check(tr, ok) == 0
            got, inj_ev = (_poll(pollers, k, k * dt, injector, sensors, scr_u) if due
                           else (False, no_events))
            if got or k == repack_k:
                try:
                    w, sf_objs, again = _repack_faults(w, k, injector, sensors, sf_objs, dead_sf)
                    repack_k = k + 1 if again else -1
                except ValueError as e:
                    status, msg, status_t = STATUS_ERROR, f"run-time injection: {str(e).splitlines()[0]}", k * dt
                    break
                ftc_flags, raw, meas, out, wr, evb, tr, scr_u, rec, pc_v = views(w)
                wr7 = wr[0:7]
                labels = [(it.label, it.channel) for it in injector.items]
                link_events = _command_link_events_from(injector.links, k)
                next_link_k = min(link_events, default=-1)
        # -- one numba call: truth (after the previous frame), checks, sensors, guidance, controller,
        #    faults, record row k --
        if kind:
            code = step_kernel(k, ok, w)
        else:
            code = pre(k, ok, w)
            if code == 0:
                o = _python_controller_step(ctrl, meas, plan.at(k), out)
                code = post(k, w)
                r = rec[k]
                d = o.diagnostics
                for key, j in diag_cols:
                    r[j] = d.get(key, 0.0)
        new_ev = fault_ev = no_events
        if code:
            if code >= stop_any:
                status, msg, status_t = _stop_status(code, tr, (k - 1) * dt + dt, plant)
                break
            if code & fault_bits:
                fault_ev = _fault_side_effects(code, io, wr, evb, labels, k * dt)
        if inj_ev:  # inject()'s Events come before apply()'s in the reference
            fault_ev = list(inj_ev) + list(fault_ev)
        if k == next_link_k:  # command-link windows opening/closing (their Events follow the faults')
            fault_ev = list(fault_ev) + [Event(k * dt, kind, label, ch,
                                               "warning" if kind == "fault_onset" else "info")
                                         for kind, label, ch in link_events.pop(k)]
            next_link_k = min(link_events, default=-1)
        if code:
            if code & nonfinite_bit:
                status, msg, status_t = STATUS_DIVERGED, "non-finite controller output", k * dt
            if code & ctrl_ev_bit and kind == 2:
                t_m = float(meas[L.M_T])  # the controller's clock (Measured.t_s)
                ftc_events.raise_for_flags(t_m, ftc_flags)
                new_ev = ftc_events.events_from_flags(t_m, ftc_flags)
        n_rec = k + 1
        # -- JSBSim commands --
        wl = wr7.tolist()
        c0(wl[0])
        c1(wl[1])
        c2(wl[2])
        c3(wl[3])
        c4(wl[4])
        c5(wl[5])
        thr_set(wl[6])
        if pop is not None:
            new_ev = pop()
        if sinks:
            t_s = k * dt
            if block_mode:
                if FAULT_EVENTS_TO_SINKS:
                    pending.extend(fault_ev)
                pending.extend(new_ev)
                if t_s + 1e-9 >= next_block or status != STATUS_OK:
                    _deliver_block(sinks, t_grid, rec, block0, k + 1, pending)
                    block0 = k + 1
                    next_block = t_s + 0.1
            else:
                row = rec[k].tolist()
                vals = dict(zip(names, row)) if map_sinks else None
                for fn, by_row in sink_steps:
                    fn(t_s, row if by_row else vals)
                # the step's fault onsets/ends, then the controller's Events (the reference's order)
                if FAULT_EVENTS_TO_SINKS:
                    for ev in fault_ev:
                        for s in sinks:
                            s.event(ev)
                for ev in new_ev:
                    for s in sinks:
                        s.event(ev)
        if fault_ev:
            events.extend(fault_ev)
        if new_ev:
            events.extend(new_ev)
        if status != STATUS_OK:
            break
        if progress is not None and k * dt >= next_prog:
            progress(k * dt)
            next_prog += 0.1
        if should_stop():
            status, msg, status_t = STATUS_INTERRUPTED, "interrupted", k * dt
            break
        if k == n_steps:
            break
        ok = fdm_run()
        raw[:] = [g() for g in getters]
    if block_mode and block0 < n_rec:
        _deliver_block(sinks, t_grid, rec, block0, n_rec, pending)
    events.sort(key=lambda e: e.t_s)
    t = t_grid[:n_rec].copy()
    data_ = rec[:n_rec]
    sig = {n: data_[:, i].copy() for i, n in enumerate(K.REC_NAMES)}
    metrics = flight_metrics(t, sig, channels if controller == "active-ftc" else (), thresholds_deg, dt)
    metrics["status"] = status
    res = RunResult(scenario.name, "yf22", controller, status, status_t, msg, float(t[-1]) if t.size else 0.0,
                    time.perf_counter() - wall0, t, sig, events, metrics, engine=ENGINE)
    for s in sinks:
        s.finish(res)
    return res


def _command_link_events(bank) -> dict[int, list[tuple[str, str, str]]]:
    """Step → ``(kind, label, channel)`` of the command-link windows that open or close there
    (:meth:`LinkBank.events` evaluated ahead: scripted windows depend on the step only)."""
    out: dict[int, list] = {}
    if bank is None:
        return out
    evs = []  # (step, fault index, event): a window [onset_k, end_k) opens and closes once
    for j, f in enumerate(bank.faults):
        if f.on:
            raise ValueError("compiled loop: a command link is already open before the first step")
        if f.onset_k < min(f.end_k, bank.n):
            evs.append((f.onset_k, j, ("fault_onset", f.label, f.channel)))
            if f.end_k < bank.n:
                evs.append((f.end_k, j, ("fault_end", f.label, f.channel)))
    for k, _, ev in sorted(evs, key=lambda e: (e[0], e[1])):
        out.setdefault(k, []).append(ev)
    return out


def ftc_loop_parts(ctrl):
    """Workspace parts ``c0..c4`` (``Pn, Sn, Pf, Sf, flags``) of the active-FTC kernel: copies of a reset
    :class:`~aftc_flight.controllers.active_ftc.ActiveFTCController`'s arrays, and the controller, which
    turns the flags into Events (the loop then points its arrays at the workspace's)."""
    parts = {"c0": ctrl.Pn.copy(), "c1": ctrl.Sn.copy(), "c2": ctrl.Pf.copy(), "c3": ctrl.Sf.copy(),
             "c4": np.zeros(ctrl.flags.shape[0])}
    return parts, ctrl


def _python_controller_step(ctrl, meas, cmd, out):
    """The Python controller on the kernel's measurement (``Measured`` rebuilt from ``meas``)."""
    from ..controllers.interface import Measured

    m = meas.tolist()
    mo = Measured(t_s=m[L.M_T], omega_radps=np.array(m[L.M_P:L.M_P + 3]),
                  omega_dot_radps2=np.array(m[L.M_PDOT:L.M_PDOT + 3]),
                  x_out_rad=np.array(m[L.M_BETA:L.M_BETA + 3]), phi_rad=m[L.M_PHI], theta_rad=m[L.M_THETA],
                  psi_rad=m[L.M_PSI], gamma_rad=m[L.M_GAMMA], vt_mps=m[L.M_VT], alt_m=m[L.M_ALT],
                  qbar_pa=m[L.M_QBAR], surf_pos_rad=np.array(m[L.M_SURF:L.M_SURF + L.N_SURF]),
                  throttle=m[L.M_THROTTLE], omega_age_s=np.array(m[L.M_AGE:L.M_AGE + 3]))
    o = ctrl.step(mo, cmd)
    out[L.O_SURF:L.O_SURF + L.N_SURF] = o.surf_cmd_rad
    out[L.O_THROTTLE] = o.throttle_cmd
    return o


def _fault_side_effects(code, io, wr, evb, labels, t_s) -> list:
    """The fault-property writes of this step (through the plant's checked setters, as the reference
    injector); returns the step's fault onset/end Events."""
    events: list[Event] = []
    if code & K.CODE_FAULT_EVENTS:
        for j in range(int(evb[0])):
            m, kind = int(evb[1 + 2 * j]), int(evb[2 + 2 * j])
            label, channel = labels[m]
            if kind == 1:
                events.append(Event(t_s, "fault_onset", label, channel, "warning"))
            else:
                events.append(Event(t_s, "fault_end", label, channel))
    if code & K.CODE_FAULT_WRITES:
        w = wr.tolist()
        for i in range(L.N_SURF):
            if w[K.W_FB + i]:
                io.set_bias(i, w[K.W_BIAS + i])
            if w[K.W_FE + i]:
                io.set_effectiveness(i, w[K.W_EFF + i])
            if w[K.W_FH + i]:
                h = w[K.W_HOLD + i]
                io.hold_at(i, None if math.isnan(h) else h)
    return events


def _stop_status(code, tr, t_new, plant) -> tuple[str, str, float]:
    """Status, message and time of a stop found after a JSBSim frame (the runner's wording; ``t_new``
    is the runner's ``t_s + dt`` of the previous step)."""
    t_jsb = float(tr[SK.T_T])
    if code == K.STOP_PLANT_DIVERGED:
        return STATUS_DIVERGED, f"non-finite state from JSBSim (non-finite state at t = {t_jsb:.3f} s)", t_new
    if code == K.STOP_NONFINITE:
        return STATUS_DIVERGED, f"non-finite state from JSBSim ({plant.status_text})", t_new
    if code == K.STOP_CRASHED:
        return STATUS_CRASHED, f"aircraft reached the ground at t = {t_new:.2f} s", t_new
    from ..flight.envelope import loss_of_control_message

    return (STATUS_DIVERGED, loss_of_control_message(t_new, float(tr[SK.T_ALPHA]), float(tr[SK.T_BETA]),
                                                     float(tr[SK.T_P]), float(tr[SK.T_Q]), float(tr[SK.T_R])),
            t_new)


def _deliver_block(sinks, t_grid, rec, k0, k1, pending) -> None:
    for s in sinks:
        s.step_block(t_grid[k0:k1], rec[k0:k1])
    for ev in pending:
        for s in sinks:
            s.event(ev)
    pending.clear()


# ------------------------------------------------------------------ run-time injections (poll_injections)
def _poll(pollers, k, t_s, injector, sensors, scr_u) -> tuple[bool, list]:
    """The reference runner's ``for inj in pollers: for f in inj.poll_injections(t_s):
    fault_events.extend(injector.inject(f, t_s, sensors))``: each returned fault goes through the
    Python :class:`~aftc_flight.flight.faults.FaultInjector` and sensor model. Returns (whether any
    fault arrived, the Events ``inject`` gave). ``scr_u``: the kernel's last surface command (the
    reference injector's ``_u_last``: a command link created mid-run starts from it)."""
    got, evs = False, []
    for p in pollers:
        for f in p.poll_injections(t_s):
            if not got:
                got = True
                injector._u_last = scr_u.copy() if k > 0 else None
            evs.extend(injector.inject(f, t_s, sensors))
    return got, evs


def _repack_faults(w, k, injector, sensors, sf_objs, dead):
    """A new workspace after run-time injections at step ``k`` (before the kernel's step ``k``): the
    fault tables rebuilt from the Python injector and sensor model, the kernel's own fault state carried
    over. Returns ``(w, sf_objs, again)`` (``sf_objs``: the sensor-fault objects in the kernel's row
    order; ``again``: a cleared sensor fault is still in the tables, repack at step ``k + 1``);
    ``dead``: ids of the sensor faults already kept once after their clear (updated in place).

    * actuator faults (``fi``/``fv``): the injector only appends items (a clear sets ``end_s``): old rows
      keep their kernel state (``on``, held value) with the injector's ``end_s``; new rows are packed;
    * sensor faults (``sfi`` + two ``fdat`` rows each): matched by object; a fault added here was
      added in the reference after measurement ``k`` (its poll follows the measurement), so its shape
      values up to step ``k`` are zeroed and its own draws start at measurement ``k + 1``; a cleared
      fault (removed by ``clear_runtime`` after measurement ``k`` in the reference) keeps its rows for
      measurement ``k`` (values zeroed after it) and loses them at the repack of step ``k + 1`` (then,
      as in the reference, nothing updates that channel's recorded sensor-fault error any more);
    * links (measurement and command): source indices and window flags from the Python banks (pure
      functions of the shapes and draws); the sent-sample history of a column linked before is the
      kernel's (the Python bank's copy is not updated by the compiled loop), a new column's comes
      from the bank's priming (command links: the kernel's last command, see :func:`_poll`).
    """
    n_t = int(K.workspace_part(w, "dims")[K.D_FDAT])
    old_fdat = K.workspace_part(w, "fdat").reshape((-1, n_t))
    old_fi = K.workspace_part(w, "fi").reshape((-1, K.FI_COLS))
    old_sfi = K.workspace_part(w, "sfi").reshape((-1, SK.SFI_COLS))
    old_slink = K.workspace_part(w, "slink").copy()
    old_clink = K.workspace_part(w, "clink").copy()
    items = injector.items
    n_old = old_fi.shape[0]
    fi = np.zeros((len(items), K.FI_COLS))
    fv = np.zeros((len(items), n_t))
    fi[:n_old] = old_fi
    fv[:n_old] = old_fdat[:n_old]
    for m in range(n_old, len(items)):
        _pack_item(items[m], fi[m], fv[m])
    for m, it in enumerate(items):
        fi[m, K.FI_END] = it.end_s
    # sensor faults
    from ..flight.sensors import FAULT_CHANNELS

    row0 = len(items)
    live = {id(f) for _, f in sensors.faults}
    # the kernel's list: its faults in order (a fault cleared now stays until measurement k, taken
    # before the clear in the reference, and is dropped at the next step's repack), then the new ones
    kept = []
    for j, f in enumerate(sf_objs):
        if id(f) in live:
            kept.append((j, f))
        elif id(f) not in dead:  # cleared at this step: kept once
            dead.add(id(f))
            kept.append((j, f))
        else:  # dropped now (its id may be reused by a later fault object)
            dead.discard(id(f))
    known = {id(f) for _, f in kept}
    rows = kept + [(None, f) for _, f in sensors.faults if id(f) not in known]
    chans = {id(f): ch for ch, f in sensors.faults}
    sfi = np.zeros((len(rows), SK.SFI_COLS))
    sfd = np.zeros((2 * len(rows), n_t))
    for i, (j, f) in enumerate(rows):
        if j is not None:
            sfi[i] = old_sfi[j]
            r = int(old_sfi[j, SK.SFI_ROW])
            sfd[2 * i:2 * i + 2] = old_fdat[r:r + 2]
            if id(f) not in live:
                sfd[2 * i, k + 1:] = 0.0  # cleared: no effect after measurement k
        else:
            ch = chans[id(f)]
            sfi[i, SK.SFI_CH] = FAULT_CHANNELS.index(ch)
            sfi[i, SK.SFI_MODE] = SK.SENSOR_MODE_CODES[f.mode]
            sfi[i, SK.SFI_PROB] = f.probability
            if f.mode == "spike" and not 0.0 <= f.probability <= 1.0:
                raise ValueError(f"spike: probability must be in [0, 1], got {f.probability}")
            vals = np.asarray(f.shape.values(injector.t), dtype=float)
            vals[:k + 1] = 0.0
            sfd[2 * i] = vals
            if f.mode == "noise":
                sfd[2 * i + 1, k + 1:] = f._rng.standard_normal(n_t - k - 1)
            elif f.mode == "spike":
                sfd[2 * i + 1, k + 1:] = f._rng.random(n_t - k - 1)
        sfi[i, SK.SFI_ROW] = row0 + 2 * i
    # links
    r_sl = row0 + sfd.shape[0]
    slink, slrows = SK.pack_links(sensors.links, r_sl, False, 9)
    r_cl = r_sl + slrows.shape[0]
    clink, clrows = SK.pack_links(injector.links, r_cl, True, 6)
    for new, lrows, r0, old in ((slink, slrows, r_sl, old_slink), (clink, clrows, r_cl, old_clink)):
        for c in range(new.shape[0]):
            if new[c] >= 0 and old[c] >= 0:
                lrows[int(new[c]) - r0 + 1] = old_fdat[int(old[c]) + 1]
    fdat = np.zeros((r_cl + clrows.shape[0], n_t))
    o = 0
    for block in (fv, sfd, slrows, clrows):
        if block.shape[0]:
            fdat[o:o + block.shape[0]] = block
        o += block.shape[0]
    parts = {n: K.workspace_part(w, n) for n in K.WORK_PARTS}
    parts.update(fi=fi, evb=np.zeros(1 + 2 * len(items)), sfi=sfi, slink=slink, clink=clink, fdat=fdat)
    return K.build_workspace(parts), [f for _, f in rows], any(id(f) not in live for _, f in rows)


def _command_link_events_from(bank, k) -> dict[int, list[tuple[str, str, str]]]:
    """:func:`_command_link_events` for steps ``>= k`` after run-time link injections (a window opened
    before ``k`` closes at its end step; a cleared one at the clear's step)."""
    out: dict[int, list] = {}
    if bank is None:
        return out
    evs = []
    for j, f in enumerate(bank.faults):
        if f.onset_k < min(f.end_k, bank.n):
            if f.onset_k >= k:
                evs.append((f.onset_k, j, ("fault_onset", f.label, f.channel)))
            if k <= f.end_k < bank.n:
                evs.append((f.end_k, j, ("fault_end", f.label, f.channel)))
    for kk, _, ev in sorted(evs, key=lambda e: (e[0], e[1])):
        out.setdefault(kk, []).append(ev)
    return out
