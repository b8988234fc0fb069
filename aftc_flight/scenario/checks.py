"""Checks across a validated scenario's sections: what a run would refuse (errors) and where it leaves
the plant data's validity (warnings).

Errors are raised from the scenario models' validators as :class:`~aftc_flight.scenario._base.KeyedError`
(so they reach the user as ``file:LINE:COL: key: message``, exit 2); warnings are gathered by
:func:`scenario_warnings` as :class:`~aftc_flight.scenario.errors.ScenarioIssue` with
``severity="warning"`` (``file:LINE:COL: key: warning: message``), which do not stop a run.

Errors (every plant)
    * more than :data:`MAX_SAMPLES` steps (``duration_s / dt_s``): a run records every signal at every
      step and would not fit in memory.
Errors (YF-22)
    * ``dt_s`` above 0.05 s (the JSBSim plant refuses it; the aircraft is generated for 1/120 s and
      re-generated for any other step);
    * initial altitude at or below 5 m (the runner ends such a flight as crashed at once);
    * with ``initial.trim`` (the default), an airspeed outside the trimmable envelope at the initial
      altitude (:mod:`aftc_flight.scenario.envelope`; the runner's pre-flight hook trims in JSBSim to
      settle the last half percent);
    * a fault larger than the surface can do: a ``hardover`` or a ``stuck`` value beyond the surface's
      stop, a ``bias`` larger than its full travel (2 × the stop); the stop is ``limits.<surface>_deg``
      or the aircraft data's;
    * two faults at overlapping times on one surface where one would silently override the other: a
      surface held in place (``stuck``, ``hardover``, ``float``) ignores any other holding fault and
      whatever reaches it through the command path (``bias``, link ``delay``/``dropout``); a ganged
      channel (``aileron``, ``elevator``, ``rudder``) acts on both of its surfaces. ``bias`` faults add
      up, losses of effectiveness multiply, link faults compose in list order and a loss of
      effectiveness combines with a held surface: those may overlap;
    * a ``stuck`` sensor fault overlapping another fault on the same sensor (the stuck reading would
      freeze or absorb it; sensor faults otherwise act in list order and may overlap).
Errors (PEMFC, LFC): :func:`check_pemfc_lfc`.
Warnings (YF-22), against the ``validity`` section of ``aircraft/wvu_yf22/yf22_data.json`` (α, β,
airspeed, altitude, Mach: where the aerodynamic data are valid, with their sources)
    * an initial airspeed or altitude outside the data's range, the trim alpha at the initial condition
      beyond the data's alpha range, or a Mach number above the data's (no compressibility terms);
      a run that flies outside them ends ``left_envelope`` (:mod:`aftc_flight.flight.envelope`);
    * an initial condition outside the trimmable envelope with ``trim: false``;
    * commanded ``alpha_deg`` or ``beta_deg`` beyond the data's range (with the trim alpha estimated),
      commanded ``vt_mps`` outside the data's airspeeds or outside the airspeeds the aircraft can hold
      level at the initial altitude.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ._base import KeyedError

__all__ = ["MAX_SAMPLES", "check_samples", "check_yf22", "check_pemfc_lfc", "yf22_warnings",
           "surfaces_of", "SURFACE_STOPS"]

#: Most steps one run may have (duration_s / dt_s + 1). A YF-22 run records about 70 signals per step
#: (8 bytes each) plus the fault, command and result arrays: a million steps is about 2.3 h at 120 Hz
#: and needs about 1.5 GB (measured: 1.46 GB peak for 550,000 steps with active-ftc); far more cannot be
#: held (1e7 s at 120 Hz died with MemoryError at 8.9 GiB).
MAX_SAMPLES = 1_000_000

#: Surfaces each YF-22 actuator channel acts on (a ganged channel drives both of its surfaces).
_GANGED = {"aileron": ("aileron_left", "aileron_right"), "elevator": ("stabilator_left", "stabilator_right"),
           "rudder": ("rudder_left", "rudder_right")}
#: scenario ``limits`` field of each surface
SURFACE_STOPS = {"aileron_left": "aileron_rad", "aileron_right": "aileron_rad",
                 "stabilator_left": "stabilator_rad", "stabilator_right": "stabilator_rad",
                 "rudder_left": "rudder_rad", "rudder_right": "rudder_rad"}

_HOLDING = ("stuck", "hardover", "float")
_THROUGH_COMMAND = ("bias", "delay", "dropout")
_R2D = 180.0 / math.pi


def surfaces_of(channel: str) -> tuple[str, ...]:
    """The YF-22 surfaces an actuator channel acts on (``aileron`` -> both ailerons)."""
    return _GANGED.get(channel, (channel,))


def _fmt_time(t: float) -> str:
    return "the end" if math.isinf(t) else f"{t:g} s"


# ------------------------------------------------------------------------------------------- errors


def check_samples(duration_s: float, dt_s: float) -> None:
    """Raise when the run would have more than :data:`MAX_SAMPLES` steps."""
    n = duration_s / dt_s + 1.0
    if n > MAX_SAMPLES:
        raise KeyedError(("duration_s",),
                         f"{duration_s:g} s at dt_s {dt_s:g} s is {n:.3g} steps; a run holds at most "
                         f"{MAX_SAMPLES:,} steps (every signal is recorded at every step), i.e. at most "
                         f"{(MAX_SAMPLES - 1) * dt_s:.6g} s at this step: shorten the run or lengthen dt_s")


def _window(fault: Any) -> tuple[float, float]:
    """``[start, end)`` in which the runner applies the fault (a sum shape lasts to the end of the run,
    as in the fault injector)."""
    from .shapes import SumShape

    start = fault.shape.first_start_s()
    end = math.inf if isinstance(fault.shape, SumShape) else fault.shape.last_end_s()
    return start, end


def _shape_values(fault: Any, t: np.ndarray) -> np.ndarray:
    return np.asarray(fault.shape_object(0).values(t), dtype=float)


def _step_grid(duration_s: float, dt_s: float) -> np.ndarray:
    return np.arange(int(round(duration_s / dt_s)) + 1) * dt_s


def _stops(scenario: Any) -> dict[str, float]:
    """Position limit (stop) of each surface, rad: the scenario's ``limits`` or the aircraft data's."""
    from .envelope import airframe_data

    data = airframe_data()
    out = {}
    for s, field in SURFACE_STOPS.items():
        v = getattr(scenario.limits, field)
        out[s] = float(v) if v is not None else math.radians(float(data.limit_deg[s]))
    return out


def _stop_source(scenario: Any, surface: str) -> str:
    field = SURFACE_STOPS[surface]
    if getattr(scenario.limits, field) is not None:
        return f"limits.{field.rsplit('_', 1)[0]}_deg"
    return "the aircraft data; override with limits." + field.rsplit("_", 1)[0] + "_deg"


def _magnitude_loc(fault: Any) -> tuple:
    from .shapes import SumShape

    return ("shape",) if isinstance(fault.shape, SumShape) else ("shape", "amplitude")


def _check_fault_magnitudes(scenario: Any, t: np.ndarray) -> None:
    from aftc_flight.plants import PLANTS

    actuators = PLANTS["yf22"].actuator_channels
    stops = _stops(scenario)
    for i, f in enumerate(scenario.faults):
        if f.channel not in actuators or f.mode not in ("hardover", "stuck", "bias"):
            continue
        vals = _shape_values(f, t)
        if f.mode in ("hardover", "stuck"):  # the value the surface is driven to / held at
            start, end = _window(f)
            on = (t >= start - 1e-12) & (t < end - 1e-12)
            if not np.any(on):
                continue
            # stuck and hardover take the value at onset (hardover: every step; 0 means the stop / the
            # position at onset)
            used = vals[on] if f.mode == "hardover" else vals[on][:1]
        else:
            used = vals
        if used.size == 0:
            continue
        peak = float(np.max(np.abs(used)))
        for s in surfaces_of(f.channel):
            stop = stops[s]
            if f.mode == "bias":
                if peak > 2.0 * stop * (1.0 + 1e-9):
                    raise KeyedError(("faults", i) + _magnitude_loc(f),
                                     f"bias of {peak * _R2D:.6g} deg is larger than the full travel of {s} "
                                     f"({2 * stop * _R2D:.6g} deg: stops at +-{stop * _R2D:.6g} deg, "
                                     f"{_stop_source(scenario, s)}); it would only pin the surface at its "
                                     "stop (use mode hardover for that)")
            elif peak > stop * (1.0 + 1e-9):
                raise KeyedError(("faults", i) + _magnitude_loc(f),
                                 f"{f.mode} to {peak * _R2D:.6g} deg is beyond the stop of {s} "
                                 f"(+-{stop * _R2D:.6g} deg, {_stop_source(scenario, s)}); the surface "
                                 f"cannot go there (it would be clipped to {stop * _R2D:.6g} deg)")


def _overlap(a: tuple[float, float], b: tuple[float, float]) -> bool:
    return a[0] < b[1] and b[0] < a[1]


def _check_overlaps(scenario: Any) -> None:
    from aftc_flight.plants import PLANTS

    actuators = PLANTS["yf22"].actuator_channels
    faults = list(scenario.faults)
    for j, fj in enumerate(faults):
        wj = _window(fj)
        for i in range(j):
            fi = faults[i]
            wi = _window(fi)
            if not _overlap(wi, wj):
                continue
            when = f"{_fmt_time(max(wi[0], wj[0]))} to {_fmt_time(min(wi[1], wj[1]))}"
            if fi.channel in actuators and fj.channel in actuators:
                shared = [s for s in surfaces_of(fj.channel) if s in surfaces_of(fi.channel)]
                if not shared:
                    continue
                modes = {fi.mode, fj.mode}
                holding = [m for m in (fi.mode, fj.mode) if m in _HOLDING]
                if len(holding) == 2 or (holding and modes & set(_THROUGH_COMMAND)):
                    other = (fi.mode if fi.mode not in _HOLDING or len(holding) == 2 else fj.mode)
                    held_by = holding[-1] if len(holding) == 2 else holding[0]
                    why = (f"a surface held by {held_by} ignores another holding fault"
                           if len(holding) == 2 else
                           f"a surface held by {held_by} ignores what reaches it through its command ({other})")
                    raise KeyedError(("faults", j),
                                     f"{fj.mode} on {fj.channel} overlaps faults[{i}] ({fi.mode} on {fi.channel}) "
                                     f"on {', '.join(shared)} from {when}: {why}, so one of them would silently "
                                     "have no effect; give them at different times or keep one")
            elif (fi.channel == fj.channel and fi.channel not in actuators
                  and "stuck" in (fi.mode, fj.mode) and fi.kind == fj.kind == "sensor"):
                raise KeyedError(("faults", j),
                                 f"{fj.mode} on sensor {fj.channel} overlaps faults[{i}] ({fi.mode} on "
                                 f"{fi.channel}) from {when}: a stuck sensor reads one held value, so the other "
                                 "fault would be frozen into it or added to it; give them at different times "
                                 "or keep one")


def check_yf22(scenario: Any) -> None:
    """Raise :class:`KeyedError` on the first YF-22 scenario problem a run would refuse or fly silently
    wrong (module docstring)."""
    from .envelope import CRASH_ALTITUDE_M, MAX_DT_S, trimmable_airspeeds

    dt = float(scenario.dt_s)
    if dt > MAX_DT_S + 1e-12:
        raise KeyedError(("dt_s",), f"the yf22 runner flies steps of at most {MAX_DT_S:g} s (JSBSim plant; the "
                                    f"aircraft is designed for 1/120 s = 0.00833 s), got {dt:g} s")
    ini = scenario.initial
    if ini.altitude_m <= CRASH_ALTITUDE_M:
        raise KeyedError(("initial", "altitude_m"),
                         f"{ini.altitude_m:g} m is at or below the {CRASH_ALTITUDE_M:g} m at which the yf22 runner "
                         "ends a flight as crashed")
    if ini.trim:
        stab = scenario.limits.stabilator_rad
        if stab is None:
            from .envelope import airframe_data

            stab = math.radians(float(airframe_data().limit_deg["stabilator_left"]))
        v_lo, v_hi = trimmable_airspeeds(ini.altitude_m, stab)
        v = ini.airspeed_mps
        # the estimate is within 0.3 % of JSBSim's edges; the runner's hook trims for the last bit
        if math.isnan(v_lo):
            raise KeyedError(("initial", "airspeed_mps"),
                             f"no airspeed can be trimmed at {ini.altitude_m:g} m with a stabilator stop of "
                             f"{math.degrees(stab):g} deg")
        if not v_lo * 0.995 <= v <= v_hi * 1.005:
            raise KeyedError(("initial", "airspeed_mps"),
                             f"{v:g} m/s is outside the trimmable envelope at {ini.altitude_m:g} m "
                             f"(about {v_lo:.1f}-{v_hi:.1f} m/s: "
                             + ("below it the trim needs more than 20 deg alpha or more stabilator than it has"
                                if v < v_lo else "above it full throttle cannot balance the drag")
                             + "); set initial.trim: false to start untrimmed")
    t = _step_grid(float(scenario.duration_s), dt)
    _check_fault_magnitudes(scenario, t)
    _check_overlaps(scenario)


def check_pemfc_lfc(scenario: Any) -> None:
    """Raise :class:`KeyedError` on what the PEMFC and LFC runners refuse at run time: link faults
    (neither models a communication link), a PEMFC ``initial`` with some but not all five partial
    pressures, PEMFC detector thresholds on anything but the valves (the FDI monitors ``u_h2``,
    ``u_o2``), and a ``stuck`` sensor whose shape is 0 at onset (these runners hold the reading at onset
    wherever the shape is non-zero: ``amplitude: 0`` would inject nothing)."""
    plant = scenario.plant
    for i, f in enumerate(scenario.faults):
        if f.kind == "link":
            raise KeyedError(("faults", i, "mode"),
                             f"the {plant} runner does not model communication links: {f.mode!r} faults are not "
                             "supported (yf22 only)")
        if f.kind == "sensor" and f.mode == "stuck":
            shape = f.shape_object(0)
            if float(shape.value(float(shape.onset_s))) == 0.0:
                raise KeyedError(("faults", i) + _magnitude_loc(f),
                                 f"the {plant} runner holds a stuck sensor at its reading at onset wherever the "
                                 "shape is non-zero; a shape that is 0 at onset (amplitude 0) would inject "
                                 "nothing: give a non-zero amplitude (its value is not used)")
    if plant == "pemfc":
        given = {k: v for k, v in scenario.initial.model_dump().items()}
        some = [k for k, v in given.items() if v is not None]
        if some and len(some) != len(given):
            missing = [k for k, v in given.items() if v is None]
            raise KeyedError(("initial",), f"give all five initial partial pressures or none (missing "
                                           f"{', '.join(missing)}); the pemfc runner refuses a partial state")
        for ch in scenario.detector.thresholds:
            if ch not in ("u_h2", "u_o2"):
                raise KeyedError(("detector", "thresholds", ch),
                                 f"the pemfc FDI monitors the valves u_h2, u_o2 only; no threshold on {ch!r}")


# ------------------------------------------------------------------------------------------ warnings


def yf22_warnings(scenario: Any) -> list[tuple[tuple, str]]:
    """``[(model path, message)]`` where a valid YF-22 scenario leaves the aircraft data's validity."""
    from .envelope import airframe_data, trim_estimate, trimmable_airspeeds

    data = airframe_data()
    valid = data.validity
    where = "(aircraft/wvu_yf22/yf22_data.json, validity)"
    out: list[tuple[tuple, str]] = []
    ini = scenario.initial
    for key, value, unit in (("airspeed_mps", ini.airspeed_mps, "m/s"), ("altitude_m", ini.altitude_m, "m")):
        lo, hi = valid[key]
        if not lo <= value <= hi:
            out.append((("initial", key), f"{value:g} {unit} is outside the {lo:g}-{hi:g} {unit} the aircraft's "
                        f"aerodynamic data are valid for {where}: the run will end left_envelope"))
    est = trim_estimate(ini.airspeed_mps, ini.altitude_m)
    stab = scenario.limits.stabilator_rad
    if stab is None:
        stab = math.radians(float(data.limit_deg["stabilator_left"]))
    v_lo, v_hi = trimmable_airspeeds(ini.altitude_m, stab)
    inside = not math.isnan(v_lo) and v_lo <= ini.airspeed_mps <= v_hi
    a_lo, a_hi = valid["alpha_deg"]
    if not ini.trim and not inside:
        out.append((("initial", "airspeed_mps"),
                    f"{ini.airspeed_mps:g} m/s at {ini.altitude_m:g} m is outside the trimmable envelope "
                    f"(about {v_lo:.1f}-{v_hi:.1f} m/s): the aircraft cannot hold it (trim: false)"))
    elif not a_lo <= math.degrees(est.alpha_rad) <= a_hi:
        out.append((("initial", "airspeed_mps"),
                    f"trimmed at {ini.airspeed_mps:g} m/s, {ini.altitude_m:g} m the aircraft flies at about "
                    f"{math.degrees(est.alpha_rad):.1f} deg alpha, beyond the {a_lo:g} to {a_hi:g} deg its "
                    f"aerodynamic data are valid for {where}"))
    if est.mach > data.valid_mach_max:
        out.append((("initial", "airspeed_mps"),
                    f"Mach {est.mach:.2f} at {ini.altitude_m:g} m: the aircraft's aerodynamic data have no Mach "
                    f"effects (taken as valid below Mach {data.valid_mach_max:g})"))
    t = _step_grid(float(scenario.duration_s), float(scenario.dt_s))
    trim_alpha_deg = math.degrees(min(est.alpha_rad, math.radians(20.0)))
    for signal, trim in (("alpha_deg", trim_alpha_deg), ("beta_deg", 0.0)):
        if signal not in scenario.commands:
            continue
        lo, hi = valid[signal]
        vals = np.asarray(scenario.command_values(signal, t, trim), dtype=float)
        if vals.size and (vals.min() < lo - 1e-9 or vals.max() > hi + 1e-9):
            name = signal.split("_")[0]
            out.append((("commands", signal),
                        f"commands {name} from {vals.min():.3g} to {vals.max():.3g} deg, beyond the {lo:g} to "
                        f"{hi:g} deg the aircraft's aerodynamic data are valid for {where}"))
    if "vt_mps" in scenario.commands:
        vals = np.asarray(scenario.command_values("vt_mps", t, ini.airspeed_mps), dtype=float)
        lo, hi = float(np.min(vals)), float(np.max(vals))
        d_lo, d_hi = valid["airspeed_mps"]
        if lo < d_lo or hi > d_hi:
            out.append((("commands", "vt_mps"),
                        f"commands airspeeds {lo:.3g}-{hi:.3g} m/s, beyond the {d_lo:g}-{d_hi:g} m/s the "
                        f"aircraft's aerodynamic data are valid for {where}"))
        elif not math.isnan(v_lo) and (lo < v_lo or hi > v_hi):
            out.append((("commands", "vt_mps"),
                        f"commands airspeeds {lo:.3g}-{hi:.3g} m/s; the aircraft holds level flight only at about "
                        f"{v_lo:.1f}-{v_hi:.1f} m/s at {ini.altitude_m:g} m"))
    return out


def _plant_warnings(scenario: Any) -> list[tuple[tuple, str]]:
    if getattr(scenario, "plant", None) == "yf22":
        return yf22_warnings(scenario)
    return []
