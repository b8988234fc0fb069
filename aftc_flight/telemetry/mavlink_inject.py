"""``MAV_CMD_INJECT_FAILURE`` (COMMAND_LONG 420) mapped onto the fault library.

The mapping is a pure function: (unit, type, instance) and the vehicle's channels in, a MAV_RESULT, a
list of :class:`aftc_flight.runtime.InjectedFault` and a one-line text out (the vehicle sends the text
as STATUSTEXT after the COMMAND_ACK, for accepted and rejected commands alike). The enum values are
pymavlink's (:mod:`.mavlink_dialect`); the numbers below are for reading only.

Units
    ``SYSTEM_SERVO`` (102): instance *i* ≥ 1 is the surface on SERVO_OUTPUT_RAW ``servo{i}`` (YF-22:
    1 aileron_left, 2 aileron_right, 3 stabilator_left, 4 stabilator_right, 5 rudder_left,
    6 rudder_right); 0 = all.
    ``SENSOR_GYRO`` (0): instance 1, 2, 3 = p, q, r; 0 = all three.
    ``SENSOR_MAG`` (2): psi.  ``SENSOR_AIRSPEED`` (8): instance 1 (or 0) = vt, the airspeed; the
    air-data vanes (alpha, beta) have no FAILURE_UNIT and are reached only from a scenario file.
    Only channels the runner injects are used (``sensor_channels``); other units are UNSUPPORTED.

Types (actuator → core mode; sensor → core mode)
    ``OK`` (0) clears the run-time faults of the addressed channels (link faults included).
    ``OFF`` (1): ``float`` (unpowered surface); sensor ``scale`` −1 (gain error −100 %: reads zero).
    ``STUCK`` (2): ``stuck`` at the current position / reading (magnitude = that value, SI).
    ``GARBAGE`` (3): ``hardover`` to ``FI_SRV_HO_DEG``; sensor ``noise`` of 1-σ ``FI_SNS_NOISE``.
    ``WRONG`` (4): ``bias`` ``FI_SRV_BIAS_DEG``; sensor ``bias`` ``FI_SNS_BIAS``.
    ``SLOW`` (5): ``loss_of_effectiveness`` of ``FI_SRV_LOE`` (fraction lost, 0..1: effect × (1 − it));
    sensors UNSUPPORTED.
    ``DELAYED`` (6): link ``delay`` of ``FI_LNK_DELAY_S`` seconds (default 0.1 s); ``INTERMITTENT``
    (7): link ``dropout`` with probability ``FI_LNK_DROP_P`` per sample (default 0.5; a lost sample
    is replaced by the last one received). On a servo unit the link is the *command* link of that
    surface (the controller's command reaches the surface late / held; the controller keeps the
    command as sent); on a sensor unit it is the *measurement* link of that sensor (the controller
    receives the reading late / held; the truth is unchanged). Semantics: :mod:`aftc_flight.flight.links`
    (core modes :data:`aftc_flight.core.modes.LINK_MODES`; the mapping is
    :func:`aftc_flight.core.modes.mode_from_mavlink` for kind ``link``). Accepted only where the
    runner flies run-time link faults (``link_faults=True``: the YF-22 runner); elsewhere UNSUPPORTED
    with the reason. A delay that rounds to no step (< dt/2) and a zero probability are DENIED (they
    would inject nothing). With instance 0 every addressed channel gets its own link fault.
Magnitudes are SI (rad, rad/s, m/s, s) or a gain / probability.

Record of what was injected: :class:`InjectionRecord` (kept by ``MavlinkSink`` per accepted fault, with
the simulated time the runner took it and the time a later ``OK`` cleared it);
:meth:`InjectionRecord.fault_entry` describes it as a scenario fault (channel, mode, kind, a ``step``
shape with ``start_s``/``end_s`` and the SI amplitude) plus ``"source": "mavlink"``.

Results: ACCEPTED; DENIED for an addressable unit with a bad instance, non-integer or non-finite
parameters, or a link magnitude that injects nothing; UNSUPPORTED for a unit or type this vehicle
does not have. Every result carries its reason in ``InjectionDecision.text``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Mapping, Sequence

from ..core.modes import mode_from_mavlink
from ..runtime import InjectedFault

from .mavlink_dialect import mavlink2 as _ml

# MAVLink enum values, from pymavlink's common dialect (never retyped here)
MAV_CMD_INJECT_FAILURE = _ml.MAV_CMD_INJECT_FAILURE

MAV_RESULT_ACCEPTED = _ml.MAV_RESULT_ACCEPTED
MAV_RESULT_TEMPORARILY_REJECTED = _ml.MAV_RESULT_TEMPORARILY_REJECTED
MAV_RESULT_DENIED = _ml.MAV_RESULT_DENIED
MAV_RESULT_UNSUPPORTED = _ml.MAV_RESULT_UNSUPPORTED
MAV_RESULT_FAILED = _ml.MAV_RESULT_FAILED

FAILURE_UNIT_SENSOR_GYRO = _ml.FAILURE_UNIT_SENSOR_GYRO
FAILURE_UNIT_SENSOR_MAG = _ml.FAILURE_UNIT_SENSOR_MAG
FAILURE_UNIT_SENSOR_AIRSPEED = _ml.FAILURE_UNIT_SENSOR_AIRSPEED
FAILURE_UNIT_SYSTEM_SERVO = _ml.FAILURE_UNIT_SYSTEM_SERVO

FAILURE_TYPE_OK = _ml.FAILURE_TYPE_OK
FAILURE_TYPE_OFF = _ml.FAILURE_TYPE_OFF
FAILURE_TYPE_STUCK = _ml.FAILURE_TYPE_STUCK
FAILURE_TYPE_GARBAGE = _ml.FAILURE_TYPE_GARBAGE
FAILURE_TYPE_WRONG = _ml.FAILURE_TYPE_WRONG
FAILURE_TYPE_SLOW = _ml.FAILURE_TYPE_SLOW
FAILURE_TYPE_DELAYED = _ml.FAILURE_TYPE_DELAYED
FAILURE_TYPE_INTERMITTENT = _ml.FAILURE_TYPE_INTERMITTENT

#: the failure types this vehicle knows, by their dialect name without ``FAILURE_TYPE_``, lower case
_TYPE_NAMES = {v: _ml.enums["FAILURE_TYPE"][v].name[len("FAILURE_TYPE_"):].lower() for v in (
    FAILURE_TYPE_OK, FAILURE_TYPE_OFF, FAILURE_TYPE_STUCK, FAILURE_TYPE_GARBAGE, FAILURE_TYPE_WRONG,
    FAILURE_TYPE_SLOW, FAILURE_TYPE_DELAYED, FAILURE_TYPE_INTERMITTENT)}
_SENSOR_UNITS: dict[int, tuple[str, ...]] = {
    FAILURE_UNIT_SENSOR_GYRO: ("p", "q", "r"),
    FAILURE_UNIT_SENSOR_MAG: ("psi",),
    FAILURE_UNIT_SENSOR_AIRSPEED: ("vt",),
}
#: step-record name and factor to SI of each sensor channel's reading
_SENSOR_SIGNAL = {
    "p": ("p_dps", math.pi / 180), "q": ("q_dps", math.pi / 180), "r": ("r_dps", math.pi / 180),
    "alpha": ("alpha_deg", math.pi / 180), "beta": ("beta_deg", math.pi / 180),
    "phi": ("phi_deg", math.pi / 180), "theta": ("theta_deg", math.pi / 180),
    "psi": ("psi_deg", math.pi / 180), "vt": ("vt_mps", 1.0),
}


@dataclass(frozen=True)
class InjectionSettings:
    """Magnitudes used for the failure types (the ``FI_*`` parameters), display units."""

    servo_bias_deg: float = 5.0
    servo_hardover_deg: float = 25.0
    servo_effectiveness_loss: float = 0.5
    sensor_bias: float = 2.0  # deg, deg/s or m/s, by channel
    sensor_noise: float = 2.0
    link_delay_s: float = 0.1  # DELAYED: transport delay of a command / measurement link, s
    link_drop_p: float = 0.5  # INTERMITTENT: probability that a link sample is lost, 0..1


@dataclass(frozen=True)
class InjectionDecision:
    """Outcome of one MAV_CMD_INJECT_FAILURE."""

    result: int
    faults: tuple[InjectedFault, ...]
    text: str


#: SI unit of each sensor channel's magnitude (scenario.model.CHANNEL_UNITS for the YF-22)
_SENSOR_UNIT = {"p": "radps", "q": "radps", "r": "radps", "alpha": "rad", "beta": "rad", "phi": "rad",
                "theta": "rad", "psi": "rad", "vt": "mps"}
#: modes whose magnitude is a pure number (gain, fraction, probability) / a time (scenario.model)
_DIMENSIONLESS_MODES = ("loss_of_effectiveness", "scale", "dropout", "float")
_TIME_MODES = ("delay",)
_LINK_MODES = ("delay", "dropout")
#: units that scenario files spell in the amplitude key (``amplitude_rad``), and their display form
_SUFFIXED = ("rad", "radps", "mps")
_DISPLAY = {"rad": (180.0 / math.pi, "deg"), "radps": (180.0 / math.pi, "deg/s"), "mps": (1.0, "m/s"),
            "s": (1.0, "s"), "": (1.0, "")}


def magnitude_unit(channel: str, mode: str, *, servo_angles: bool = True) -> str:
    """SI unit of an injected fault's magnitude: ``rad``, ``radps``, ``mps``, ``s`` or ``""`` (a gain,
    fraction or probability, or a valve's native unit), as the scenario schema reads the amplitude of
    the same fault (``aftc_flight.scenario.model``)."""
    if mode in _DIMENSIONLESS_MODES:
        return ""
    if mode in _TIME_MODES:
        return "s"
    if channel in _SENSOR_UNIT:
        return _SENSOR_UNIT[channel]
    return "rad" if servo_angles else ""


def _enum_name(enum: str, value: int) -> str:
    entry = _ml.enums.get(enum, {}).get(value)
    return entry.name if entry is not None else str(value)


@dataclass
class InjectionRecord:
    """One fault injected at run time by MAV_CMD_INJECT_FAILURE and handed to the runner.

    Attributes
    ----------
    channel : str
        The scenario channel: a surface (``aileron_left``, ...; servo instance *i*) or a sensor (``p``,
        ``psi``, ``vt``, ...).
    mode : str
        Core / scenario fault mode (``bias``, ``stuck``, ``hardover``, ``float``,
        ``loss_of_effectiveness``, ``scale``, ``noise``, ``delay``, ``dropout``).
    kind : str
        ``actuator``, ``sensor`` or ``link`` (as a scenario fault's ``kind``).
    magnitude : float
        In SI, ``unit``.
    unit : str
        ``rad``, ``radps``, ``mps``, ``s`` or ``""`` (gain, fraction, probability).
    start_s : float
        Simulated time at which the runner took the injection (``poll_injections``); it flies it from
        that step on (a measurement-link fault from the next measurement).
    end_s : float or None
        Simulated time of the ``FAILURE_TYPE_OK`` that cleared it; None = active to the end of the run.
    failure_unit, failure_type, instance : int
        The command's param1..3.
    text : str
        The STATUSTEXT answer (``inject wrong: servo 1 (aileron_left)``).
    source : str
        ``"mavlink"``.
    refused : bool
        The runner refused it (a ``status`` event on the channel at ``start_s``): it never flew.
    """

    channel: str
    mode: str
    kind: str
    magnitude: float
    unit: str
    start_s: float
    end_s: float | None = None
    failure_unit: int = -1
    failure_type: int = -1
    instance: int = 0
    text: str = ""
    source: str = "mavlink"
    refused: bool = False

    @property
    def label(self) -> str:
        """``bias 5 deg on aileron_left`` (display units)."""
        k, shown = _DISPLAY.get(self.unit, (1.0, self.unit))
        mag = f" {self.magnitude * k:.6g}" + (f" {shown}" if shown else "")
        if self.mode == "float":
            mag = ""
        return f"{self.mode}{mag} on {self.channel}"

    def fault_entry(self) -> dict[str, Any]:
        """JSON-ready description in scenario terms, for results.json ``faults``::

            {"channel": "aileron_left", "mode": "bias", "kind": "actuator",
             "shape": {"type": "step", "start_s": 12.3, "amplitude_rad": 0.0873, "end_s": 20.0},
             "source": "mavlink", "magnitude": 0.0873, "unit": "rad", "start_s": 12.3, "end_s": 20.0,
             "label": "bias 5 deg on aileron_left", "text": "inject wrong: servo 1 (aileron_left)",
             "mavlink": {"command": "MAV_CMD_INJECT_FAILURE", "failure_unit": "FAILURE_UNIT_SYSTEM_SERVO",
                         "failure_type": "FAILURE_TYPE_WRONG", "instance": 1}}

        ``shape`` is what a scenario file would give for the same fault (amplitude key suffixed with the
        SI unit for rad, rad/s and m/s, as ``dump_scenario`` writes it; ``end_s`` null = to the end).
        """
        amp_key = f"amplitude_{self.unit}" if self.unit in _SUFFIXED else "amplitude"
        return {
            "channel": self.channel, "mode": self.mode, "kind": self.kind,
            "shape": {"type": "step", "start_s": self.start_s, amp_key: self.magnitude, "end_s": self.end_s},
            "source": self.source, "magnitude": self.magnitude, "unit": self.unit,
            "start_s": self.start_s, "end_s": self.end_s, "label": self.label, "text": self.text,
            "mavlink": {"command": "MAV_CMD_INJECT_FAILURE",
                        "failure_unit": _enum_name("FAILURE_UNIT", self.failure_unit),
                        "failure_type": _enum_name("FAILURE_TYPE", self.failure_type),
                        "instance": self.instance},
        }


def injection_record(fault: InjectedFault, t_s: float, *, servo_channels: Sequence[str],
                     servo_angles: bool = True, failure_unit: int = -1, failure_type: int = -1,
                     instance: int = 0, text: str = "") -> InjectionRecord:
    """The :class:`InjectionRecord` of an accepted (non-clear) ``fault`` taken by the runner at ``t_s``."""
    ch = fault.channel or ""
    kind = "link" if fault.mode in _LINK_MODES else ("actuator" if ch in servo_channels else "sensor")
    return InjectionRecord(ch, fault.mode, kind, float(fault.magnitude),
                           magnitude_unit(ch, fault.mode, servo_angles=servo_angles), float(t_s),
                           failure_unit=int(failure_unit), failure_type=int(failure_type),
                           instance=int(instance), text=text, source=fault.source)


def _sensor_factor(channel: str) -> float:
    return _SENSOR_SIGNAL.get(channel, ("", 1.0))[1]


def _link_faults(
    failure_type: int, targets: Sequence[str], *, what: str, settings: InjectionSettings,
    link_faults: bool, dt_s: float | None,
) -> InjectionDecision:
    """DELAYED / INTERMITTENT on ``targets`` (command links of surfaces or measurement links of
    sensors) -> ``delay`` (s) / ``dropout`` (probability) link faults, or the reason for refusing."""
    tname = _TYPE_NAMES[failure_type]
    if not link_faults:
        return InjectionDecision(
            MAV_RESULT_UNSUPPORTED, (), f"inject: {tname} unsupported, no link faults")
    mode = mode_from_mavlink("link", failure_type)  # DELAYED -> delay, INTERMITTENT -> dropout
    if mode == "delay":
        mag = float(settings.link_delay_s)
        if not (math.isfinite(mag) and mag >= 0.0):
            return InjectionDecision(MAV_RESULT_DENIED, (), f"inject delayed: FI_LNK_DELAY_S {mag:g} < 0")
        if mag == 0.0:
            return InjectionDecision(MAV_RESULT_DENIED, (), "inject delayed: FI_LNK_DELAY_S 0 is no delay")
        if dt_s is not None and round(mag / dt_s) == 0:  # flight.links: n = round(delay / dt) steps
            return InjectionDecision(MAV_RESULT_DENIED, (), f"inject delayed: FI_LNK_DELAY_S {mag:g} < dt/2")
        label = f"{mag:g} s"
    else:
        mag = float(settings.link_drop_p)
        if not (math.isfinite(mag) and 0.0 <= mag <= 1.0):
            return InjectionDecision(MAV_RESULT_DENIED, (), f"inject intermittent: FI_LNK_DROP_P {mag:g} not in 0..1")
        if mag == 0.0:
            return InjectionDecision(MAV_RESULT_DENIED, (), "inject intermittent: FI_LNK_DROP_P=0, no loss")
        label = f"p={mag:g}"
    faults = tuple(InjectedFault(ch, mode, mag, source="mavlink") for ch in targets)
    return InjectionDecision(MAV_RESULT_ACCEPTED, faults, f"inject {tname} {label}: {what}")


def map_inject_failure(
    unit: float,
    failure_type: float,
    instance: float,
    *,
    servo_channels: Sequence[str],
    sensor_channels: Sequence[str],
    settings: InjectionSettings,
    latest: Mapping[str, float] | None = None,
    link_faults: bool = False,
    dt_s: float | None = None,
    servo_angles: bool = True,
) -> InjectionDecision:
    """Decide a MAV_CMD_INJECT_FAILURE (see the module docstring for the mapping).

    Parameters
    ----------
    unit, failure_type, instance : float
        COMMAND_LONG param1, param2, param3.
    servo_channels : sequence of str
        Actuator channel per servo output (index 0 = servo1).
    servo_angles : bool
        True when the servos are flight surfaces (angles): STUCK, GARBAGE and WRONG take their
        magnitudes from ``FI_SRV_*_DEG`` / the ``surf_pos_*_deg`` feedback; False (the fuel cell's
        valves, in native units) makes those three UNSUPPORTED with the reason instead of injecting a
        number of degrees read as valve units.
    sensor_channels : sequence of str
        Sensor channels the plant supports.
    settings : InjectionSettings
        Magnitudes.
    latest : mapping, optional
        Last step record, for STUCK (hold the current value).
    link_faults : bool
        Whether the runner flies run-time link faults (``delay``/``dropout``) on the servo channels'
        command links and the sensor channels' measurement links; without them DELAYED and
        INTERMITTENT are UNSUPPORTED.
    dt_s : float, optional
        The run's step: a DELAYED whose ``FI_LNK_DELAY_S`` rounds to zero steps is DENIED.

    Returns
    -------
    InjectionDecision
    """
    latest = latest or {}
    if dt_s is not None and not (isinstance(dt_s, (int, float)) and math.isfinite(dt_s) and dt_s > 0):
        raise ValueError(f"map_inject_failure: dt_s must be a finite step > 0 s, got {dt_s!r}")
    vals = (unit, failure_type, instance)
    if not all(isinstance(v, (int, float)) and math.isfinite(v) and float(v).is_integer() for v in vals):
        shown = ", ".join(f"{v:g}" if isinstance(v, (int, float)) else repr(v) for v in vals)
        return InjectionDecision(MAV_RESULT_DENIED, (), f"inject failure: non-integer params ({shown})")
    u, ft, inst = int(unit), int(failure_type), int(instance)
    tname = _TYPE_NAMES.get(ft)
    if tname is None:
        return InjectionDecision(MAV_RESULT_UNSUPPORTED, (), f"inject failure: unknown type {ft}")

    if u == FAILURE_UNIT_SYSTEM_SERVO:
        chans = list(servo_channels)
        if not chans:
            return InjectionDecision(MAV_RESULT_UNSUPPORTED, (), "inject failure: no servo outputs")
        if inst < 0 or inst > len(chans):
            return InjectionDecision(MAV_RESULT_DENIED, (), f"inject failure: no servo {inst} (1..{len(chans)}, 0 = all)")
        targets = chans if inst == 0 else [chans[inst - 1]]
        what = "all servos" if inst == 0 else f"servo {inst} ({targets[0]})"
        if ft in (FAILURE_TYPE_DELAYED, FAILURE_TYPE_INTERMITTENT):
            return _link_faults(ft, targets, what=what, settings=settings, link_faults=link_faults, dt_s=dt_s)
        if not servo_angles and ft in (FAILURE_TYPE_STUCK, FAILURE_TYPE_GARBAGE, FAILURE_TYPE_WRONG):
            # FI_SRV_*_DEG and the surf_pos_*_deg feedback are angles; these servos (valves) are not
            return InjectionDecision(MAV_RESULT_UNSUPPORTED, (),
                                     f"inject {tname}: servo is a valve, not an angle")
        faults = []
        for ch in targets:
            if ft == FAILURE_TYPE_OK:
                faults.append(InjectedFault(ch, "clear", 0.0, clear=True, source="mavlink"))
            elif ft == FAILURE_TYPE_OFF:
                faults.append(InjectedFault(ch, "float", 0.0, source="mavlink"))
            elif ft == FAILURE_TYPE_STUCK:
                pos = latest.get(f"surf_pos_{ch}_deg", 0.0)
                pos = pos if math.isfinite(pos) else 0.0
                faults.append(InjectedFault(ch, "stuck", math.radians(pos), source="mavlink"))
            elif ft == FAILURE_TYPE_GARBAGE:
                faults.append(InjectedFault(ch, "hardover", math.radians(settings.servo_hardover_deg), source="mavlink"))
            elif ft == FAILURE_TYPE_WRONG:
                faults.append(InjectedFault(ch, "bias", math.radians(settings.servo_bias_deg), source="mavlink"))
            else:  # SLOW
                faults.append(InjectedFault(ch, "loss_of_effectiveness", settings.servo_effectiveness_loss, source="mavlink"))
        return InjectionDecision(MAV_RESULT_ACCEPTED, tuple(faults), f"inject {tname}: {what}")

    if u in _SENSOR_UNITS:
        unit_chans = [c for c in _SENSOR_UNITS[u] if c in sensor_channels]
        if not unit_chans:
            return InjectionDecision(MAV_RESULT_UNSUPPORTED, (), f"inject failure: unit {u} not on this plant")
        all_chans = _SENSOR_UNITS[u]
        if inst < 0 or inst > len(all_chans):
            return InjectionDecision(MAV_RESULT_DENIED, (), f"inject failure: no instance {inst} of unit {u}")
        if inst == 0:
            targets = unit_chans
        elif all_chans[inst - 1] in sensor_channels:
            targets = [all_chans[inst - 1]]
        else:
            return InjectionDecision(MAV_RESULT_UNSUPPORTED, (), f"inject failure: unit {u}/{inst} not on this plant")
        if ft in (FAILURE_TYPE_DELAYED, FAILURE_TYPE_INTERMITTENT):
            return _link_faults(ft, targets, what=f"sensor {', '.join(targets)}", settings=settings,
                                link_faults=link_faults, dt_s=dt_s)
        faults = []
        for ch in targets:
            k = _sensor_factor(ch)
            if ft == FAILURE_TYPE_OK:
                faults.append(InjectedFault(ch, "clear", 0.0, clear=True, source="mavlink"))
            elif ft == FAILURE_TYPE_OFF:
                faults.append(InjectedFault(ch, "scale", -1.0, source="mavlink"))  # (1 - 1) * reading
            elif ft == FAILURE_TYPE_STUCK:
                name = _SENSOR_SIGNAL.get(ch, ("", 1.0))[0]
                v = latest.get(name, 0.0)
                faults.append(InjectedFault(ch, "stuck", (v if math.isfinite(v) else 0.0) * k, source="mavlink"))
            elif ft == FAILURE_TYPE_GARBAGE:
                faults.append(InjectedFault(ch, "noise", settings.sensor_noise * k, source="mavlink"))
            elif ft == FAILURE_TYPE_WRONG:
                faults.append(InjectedFault(ch, "bias", settings.sensor_bias * k, source="mavlink"))
            else:
                return InjectionDecision(MAV_RESULT_UNSUPPORTED, (), f"inject failure: sensor {tname} unsupported")
        return InjectionDecision(MAV_RESULT_ACCEPTED, tuple(faults), f"inject {tname}: {', '.join(targets)}")

    return InjectionDecision(MAV_RESULT_UNSUPPORTED, (), f"inject failure: unit {u} unsupported")
