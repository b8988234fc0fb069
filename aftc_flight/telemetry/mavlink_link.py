"""MAVLink 2 vehicle link: a fixed-wing vehicle as ground stations see it, fed by step records.

Outbound (stamped with simulation time: ``time_boot_ms`` = sim ms, ``time_usec`` = sim µs), default
rates in simulated Hz (``DEFAULT_RATES_HZ``; a ground station may change them with
MAV_CMD_SET_MESSAGE_INTERVAL): HEARTBEAT 1 (MAV_TYPE_FIXED_WING for the aircraft, else MAV_TYPE_GENERIC; MAV_AUTOPILOT_GENERIC; system_status
ACTIVE, CRITICAL while an FDI alarm is raised, EMERGENCY once a failure is declared, STANDBY after the
run), ATTITUDE 15, GLOBAL_POSITION_INT 5, GPS_RAW_INT 5, VFR_HUD 4, SYS_STATUS 1, SERVO_OUTPUT_RAW 5,
NAMED_VALUE_FLOAT 5 (streams whose signals a plant does not publish are off; ``fe_<ch>`` fault estimate and ``fi_<ch>`` injected fault per FDI channel, in the
channel's unit), STATUSTEXT on each event (severity from the event; detection ≥ WARNING, failure
declaration ≥ CRITICAL; texts longer than 50 chars are chunked). Headings whatever the range of
``psi_deg``: GLOBAL_POSITION_INT.hdg and GPS_RAW_INT.cog in centidegrees 0..35999 (rounded to the nearest
centidegree, then wrapped: 359.996° is 0, never 36000; :func:`heading_cdeg`), VFR_HUD.heading in whole
degrees 0..359 (:func:`heading_deg_int`), ATTITUDE.yaw in -pi..pi. Enum values and message ids are
pymavlink's (:mod:`.mavlink_dialect`).

Inbound: COMMAND_LONG REQUEST_MESSAGE / REQUEST_AUTOPILOT_CAPABILITIES (AUTOPILOT_VERSION, HOME_POSITION
and the streamed messages), SET_MESSAGE_INTERVAL, INJECT_FAILURE (see :mod:`.mavlink_inject`; guarded
by ``SYS_FAILURE_EN``; COMMAND_ACK then a STATUSTEXT with what was injected or why it was refused;
DELAYED / INTERMITTENT become link faults where the runner flies them, :func:`runtime_link_faults`),
anything else COMMAND_ACK UNSUPPORTED; the parameter protocol over :class:`.mavlink_params.ParamTable`;
an empty mission list; TIMESYNC. With a key every inbound frame must be signed with it and newer than the stream's last one; others are dropped and counted in ``stats``.
Every frame sent and every valid frame received goes to the tlog. After the run,
:meth:`MavlinkSink.injected_faults` describes each accepted injection in scenario terms (start = when the
runner took it, end = when an OK cleared it) and :meth:`MavlinkSink.written_files` lists the tlog.

Cost: the streamed messages are framed by :class:`.mavlink_frames.FrameEncoder` (the bytes pymavlink
would send, without a message object per frame), and on UDP the frames of one step (``step``,
``step_row``) or one block (``step_block``) go out concatenated in datagrams of at most 1400 bytes, as
PX4 and ArduPilot send them. With ``step_block`` the streams are picked from the block's rows by the
same due-time rule as per step, and inbound traffic is read once per block.
"""

from __future__ import annotations

import logging
import math
import time
import weakref
from pathlib import Path
from typing import Any, Callable, Mapping, Sequence

import numpy as np

from ..runtime import Event, InjectedFault, RunMeta, RunResult
from .blocks import check_block
from .errors import TelemetryError
from .mavlink_frames import FrameEncoder
from .mavlink_dialect import mavlink2 as _ml
from .mavlink_inject import (
    MAV_RESULT_ACCEPTED, MAV_RESULT_DENIED, MAV_RESULT_TEMPORARILY_REJECTED, MAV_RESULT_UNSUPPORTED,
    InjectionRecord, InjectionSettings, injection_record, map_inject_failure,
)
from .mavlink_params import ParamTable
from .mavlink_transport import Transport, parse_link_url
from .signals import active_flags, fault_signal, fdi_channels
from .signing import SignatureVerifier, signing_timestamp_now
from .tlog import TlogWriter

#: Default stream rates, simulated Hz (ECOSYSTEM_NOTES "Typical rates").
DEFAULT_RATES_HZ: Mapping[str, float] = {
    "HEARTBEAT": 1.0, "ATTITUDE": 15.0, "GLOBAL_POSITION_INT": 5.0, "GPS_RAW_INT": 5.0, "VFR_HUD": 4.0,
    "SYS_STATUS": 1.0, "SERVO_OUTPUT_RAW": 5.0, "NAMED_VALUE_FLOAT": 5.0,
}
# Every MAVLink enum value and message id below comes from pymavlink's common dialect (never retyped)
_MSG_IDS = {name: getattr(_ml, f"MAVLINK_MSG_ID_{name}") for name in DEFAULT_RATES_HZ}
_ID_TO_STREAM = {v: k for k, v in _MSG_IDS.items()}
_ENCODE = {name: name.lower() + "_encode" for name in _MSG_IDS}  # the streamed messages' pymavlink encoders
_MSG_AUTOPILOT_VERSION, _MSG_HOME_POSITION = _ml.MAVLINK_MSG_ID_AUTOPILOT_VERSION, _ml.MAVLINK_MSG_ID_HOME_POSITION
#: Event severity -> MAV_SEVERITY
_SEVERITY = {"critical": _ml.MAV_SEVERITY_CRITICAL, "error": _ml.MAV_SEVERITY_ERROR,
             "warning": _ml.MAV_SEVERITY_WARNING, "info": _ml.MAV_SEVERITY_INFO, "debug": _ml.MAV_SEVERITY_DEBUG}
_SEV_WARNING, _SEV_INFO, _SEV_ERROR, _SEV_CRITICAL = (
    _ml.MAV_SEVERITY_WARNING, _ml.MAV_SEVERITY_INFO, _ml.MAV_SEVERITY_ERROR, _ml.MAV_SEVERITY_CRITICAL)
_EPS_S = 1e-9
_log = logging.getLogger("aftc_flight.telemetry")
_D2R = math.pi / 180.0
_STATUSTEXT_PER_S = 20  # flood guard, per simulated second
_DATAGRAM_BYTES = 1400  # frames per UDP datagram up to this size (below a 1500-byte Ethernet MTU)

_MAV_TYPE_GENERIC, _MAV_TYPE_FIXED_WING = _ml.MAV_TYPE_GENERIC, _ml.MAV_TYPE_FIXED_WING
_MAV_AUTOPILOT_GENERIC = _ml.MAV_AUTOPILOT_GENERIC
_MODE_FLAGS = (_ml.MAV_MODE_FLAG_SAFETY_ARMED | _ml.MAV_MODE_FLAG_STABILIZE_ENABLED
               | _ml.MAV_MODE_FLAG_AUTO_ENABLED | _ml.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED)
_STATE_STANDBY, _STATE_ACTIVE, _STATE_CRITICAL, _STATE_EMERGENCY = (
    _ml.MAV_STATE_STANDBY, _ml.MAV_STATE_ACTIVE, _ml.MAV_STATE_CRITICAL, _ml.MAV_STATE_EMERGENCY)
_CMD_SET_MESSAGE_INTERVAL, _CMD_REQUEST_MESSAGE = _ml.MAV_CMD_SET_MESSAGE_INTERVAL, _ml.MAV_CMD_REQUEST_MESSAGE
_CMD_REQUEST_CAPS, _CMD_INJECT_FAILURE = _ml.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES, _ml.MAV_CMD_INJECT_FAILURE
_CAPS = (_ml.MAV_PROTOCOL_CAPABILITY_MAVLINK2 | _ml.MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_C_CAST
         | _ml.MAV_PROTOCOL_CAPABILITY_PARAM_FLOAT)
_GPS_FIX = _ml.GPS_FIX_TYPE_3D_FIX
_MISSION_ACCEPTED, _MISSION_UNSUPPORTED = _ml.MAV_MISSION_ACCEPTED, _ml.MAV_MISSION_UNSUPPORTED
_MISSION_TYPE_MISSION = _ml.MAV_MISSION_TYPE_MISSION
_SENSOR_BITS = {
    "gyro": _ml.MAV_SYS_STATUS_SENSOR_3D_GYRO, "accel": _ml.MAV_SYS_STATUS_SENSOR_3D_ACCEL,
    "mag": _ml.MAV_SYS_STATUS_SENSOR_3D_MAG, "baro": _ml.MAV_SYS_STATUS_SENSOR_ABSOLUTE_PRESSURE,
    "airdata": _ml.MAV_SYS_STATUS_SENSOR_DIFFERENTIAL_PRESSURE, "gps": _ml.MAV_SYS_STATUS_SENSOR_GPS,
    "rate_ctl": _ml.MAV_SYS_STATUS_SENSOR_ANGULAR_RATE_CONTROL,
    "att_ctl": _ml.MAV_SYS_STATUS_SENSOR_ATTITUDE_STABILIZATION, "yaw_ctl": _ml.MAV_SYS_STATUS_SENSOR_YAW_POSITION,
    "alt_ctl": _ml.MAV_SYS_STATUS_SENSOR_Z_ALTITUDE_CONTROL, "xy_ctl": _ml.MAV_SYS_STATUS_SENSOR_XY_POSITION_CONTROL,
    "outputs": _ml.MAV_SYS_STATUS_SENSOR_MOTOR_OUTPUTS, "ahrs": _ml.MAV_SYS_STATUS_AHRS,
}
_SENSOR_OF_CHANNEL = {"p": "gyro", "q": "gyro", "r": "gyro", "vt": "airdata", "alpha": "airdata",
                      "beta": "airdata", "phi": "ahrs", "theta": "ahrs", "psi": "mag"}


def _load_dialect() -> Any:
    """pymavlink's MAVLink 2 common dialect (:mod:`.mavlink_dialect`)."""
    return _ml


def named_value_names(channels: Sequence[str], prefix: str) -> dict[str, str]:
    """NAMED_VALUE_FLOAT names ``<prefix>_<abbr>`` (≤ 10 chars, unique) per channel.

    ``abbr`` is the channel itself if ≤ 4 chars, else its first part's first 3 letters plus the
    initial of each further part: aileron → ail, stabilator_left → sta_l.
    """
    out: dict[str, str] = {}
    used: set[str] = set()
    room = 10 - len(prefix) - 1
    for c in channels:
        parts = c.split("_")
        abbr = c if len(c) <= 4 else parts[0][:3] + "".join("_" + p[:1] for p in parts[1:] if p)
        name = f"{prefix}_{abbr[:room]}"
        k = 1
        while name in used:
            name = f"{prefix}_{abbr[: room - len(str(k))]}{k}"
            k += 1
        used.add(name)
        out[c] = name
    return out


def _raw(values: Mapping[str, float], name: str) -> float:
    """The value of ``name``, NaN if missing or None."""
    v = values.get(name)
    return math.nan if v is None else v


def _f(values: Mapping[str, float], name: str, default: float = 0.0) -> float:
    v = values.get(name, default)
    return v if v is not None and math.isfinite(v) else default


_UINT16_UNKNOWN = 65535  # UINT16_MAX: "unknown" for GLOBAL_POSITION_INT.hdg and GPS_RAW_INT.cog


def heading_cdeg(deg: float) -> int:
    """A heading or course (degrees, any range) as the centidegrees 0..35999 of GLOBAL_POSITION_INT.hdg and
    GPS_RAW_INT.cog: rounded to the nearest centidegree, then wrapped, so 359.996° and -0.001° give 0
    (never 36000), -0.01° gives 35999 and 360.004° gives 0; UINT16_MAX (unknown) when not finite."""
    if not math.isfinite(deg):
        return _UINT16_UNKNOWN
    return int(round(deg * 100.0)) % 36000


def heading_deg_int(deg: float) -> int:
    """A heading (degrees, any range) as VFR_HUD.heading, whole degrees 0..359: rounded, then wrapped
    (359.6° gives 0, -0.6° gives 359); 0 when not finite (the field has no "unknown")."""
    if not math.isfinite(deg):
        return 0
    return int(round(deg)) % 360


def _wrap_pi(x: float) -> float:
    """An angle (rad) in -pi..pi, as ATTITUDE.yaw: ``(x + pi) mod 2 pi - pi``, pi itself kept as pi."""
    y = (x + math.pi) % (2 * math.pi) - math.pi
    return math.pi if y == -math.pi and x > 0 else y


def _clamp_int(x: float, lo: int, hi: int) -> int:
    if not math.isfinite(x):
        return lo if x < 0 else hi
    return int(max(lo, min(hi, round(x))))


class MavlinkSink:
    """A MAVLink 2 vehicle on a UDP/TCP link; a :class:`aftc_flight.runtime.Sink` with injections.

    Parameters
    ----------
    url : str
        ``udpout:127.0.0.1:14550`` (QGroundControl default), ``udpin:127.0.0.1:14551``, ``tcpin:...``,
        ``tcp:...`` (see :mod:`.mavlink_transport`). The socket opens here, so errors surface early.
    system_id, component_id : int
        Our MAVLink ids (component 1 = autopilot by default).
    key : bytes, optional
        32-byte signing key (:func:`.signing.load_key`): outgoing frames are signed; unsigned, wrongly
        signed and replayed inbound frames are dropped and counted.
    tlog_path : Path, optional
        Write every frame sent and received there.
    allow_remote : bool
        Permit non-loopback addresses.
    rates_hz : mapping, optional
        Override of :data:`DEFAULT_RATES_HZ` (0 disables a stream).
    failure_injection_enabled : bool
        Initial ``SYS_FAILURE_EN``.
    servo_full_scale_deg : float
        Surface deflection shown as 1000/2000 µs in SERVO_OUTPUT_RAW.
    sensor_faults : bool
        Whether the runner applies run-time sensor faults, for runs whose ``RunMeta.extra`` does not
        say (a runner that does lists them in ``extra["runtime_sensor_channels"]``, as the YF-22 runner
        does); without either the sensor failure units are answered UNSUPPORTED instead of being
        accepted and then ignored.
    link_faults : bool, optional
        Whether the runner flies run-time link faults (``delay``/``dropout`` injections on the servo
        channels' command links and the sensor channels' measurement links), i.e. whether
        FAILURE_TYPE DELAYED / INTERMITTENT are accepted. None (default): ``RunMeta.extra
        ["runtime_link_modes"]`` if the run states it, else yes for the plants of
        :data:`RUNTIME_LINK_PLANTS` (the YF-22 runner flies them; the fuel cell and grid runners do not).
    rx_rate_hz : float
        How often ``step`` services inbound traffic (simulated Hz); ``poll_injections`` always does.
    wall_clock : callable
        Wall time source for tlog stamps and signing timestamps (tests inject one).
    """

    def __init__(
        self,
        url: str,
        *,
        system_id: int = 1,
        component_id: int = 1,
        key: bytes | None = None,
        tlog_path: Path | None = None,
        allow_remote: bool = False,
        rates_hz: Mapping[str, float] | None = None,
        failure_injection_enabled: bool = True,
        servo_full_scale_deg: float = 30.0,
        rx_rate_hz: float = 50.0,
        sensor_faults: bool = False,
        link_faults: bool | None = None,
        wall_clock: Callable[[], float] = time.time,
    ) -> None:
        for name, v in (("system id", system_id), ("component id", component_id)):
            if not isinstance(v, int) or not 1 <= v <= 255:
                raise TelemetryError(f"MAVLink {name} must be an integer 1..255, got {v!r}")
        rates = dict(DEFAULT_RATES_HZ)
        for k, v in (rates_hz or {}).items():
            if k not in rates:
                raise TelemetryError(f"unknown MAVLink stream {k!r}; known: {', '.join(rates)}")
            if not isinstance(v, (int, float)) or not math.isfinite(v) or v < 0:
                raise TelemetryError(f"MAVLink rate for {k} must be >= 0 Hz, got {v!r}")
            rates[k] = float(v)
        if key is not None and len(key) != 32:
            raise TelemetryError("MAVLink signing key must be 32 bytes")
        self.system_id, self.component_id = system_id, component_id
        self._wall = wall_clock
        self._ml = _load_dialect()
        addr = parse_link_url(url, allow_remote=allow_remote)
        self._transport = Transport(addr, allow_remote=allow_remote)
        self.url = url
        self._datagrams = addr.kind in ("udpin", "udpout")
        self._mav = self._ml.MAVLink(self._transport, srcSystem=system_id, srcComponent=component_id)
        self._mav.robust_parsing = True
        try:
            self._frames: FrameEncoder | None = FrameEncoder(self._mav, self._ml, tuple(_ENCODE))
        except (ValueError, AttributeError, KeyError):  # no fastcrc, or a dialect without these layouts
            self._frames = None
        self._verifier: SignatureVerifier | None = None
        if key is not None:
            ts = signing_timestamp_now(self._wall())
            self._mav.signing.secret_key = bytes(key)
            self._mav.signing.sign_outgoing = True
            self._mav.signing.timestamp = ts
            self._mav.signing.link_id = 0
            self._verifier = SignatureVerifier(bytes(key), ts)
            self._mav.check_signature = self._verifier.check  # our verifier, with failure reasons
        try:
            self._tlog = TlogWriter(tlog_path) if tlog_path is not None else None
        except TelemetryError:
            self._transport.close()
            raise
        # a runner that fails before start() never calls finish(): close the socket when dropped
        self._finalizer = weakref.finalize(self, _close_quietly, self._transport, self._tlog)
        self.params = ParamTable(system_id, component_id, failure_injection_enabled)
        self.servo_full_scale_deg = float(servo_full_scale_deg)
        self._sensor_faults = bool(sensor_faults)
        self._link_faults_opt = None if link_faults is None else bool(link_faults)
        #: whether DELAYED / INTERMITTENT are accepted for the current run (set in ``start``)
        self.link_faults = False
        self._rx_dt_s = 1.0 / float(rx_rate_hz)
        self._intervals = {k: (1.0 / v if v > 0 else math.inf) for k, v in rates.items()}
        self._default_intervals = dict(self._intervals)
        self.stats: dict[str, Any] = {
            "sent": {}, "received": {}, "rejected_unsigned": 0, "rejected_bad_signature": 0,
            "rejected_replayed": 0, "bad_data": 0, "ignored_other_target": 0, "statustext_dropped": 0,
            "injections_accepted": 0, "injections_denied": 0, "handler_errors": 0,
        }
        self.meta: RunMeta | None = None
        self._pending: list[InjectedFault] = []
        self._pending_cmd: list[tuple[int, int, int, str]] = []  # (unit, type, instance, text) per pending fault
        #: the faults injected at run time and handed to the runner, this run (see :meth:`injected_faults`)
        self.injections: list[InjectionRecord] = []
        self._last: Mapping[str, float] = {}
        self._last_row: list[float] | None = None  # step_row's values, made a mapping when needed
        self._last_block_t = -math.inf
        self._names: tuple[str, ...] = ()
        self._t = 0.0
        self._epoch_s = self._wall()
        self._next: dict[str, float] = {}
        self._vehicle_type = _MAV_TYPE_FIXED_WING
        self._next_any = 0.0
        self._next_rx = 0.0
        self._home: tuple[float, float, float] | None = None
        self._prev_pos: tuple[float, float, float, float] | None = None
        self._vel_ned = (0.0, 0.0, 0.0)
        self._text_window = (-1, 0)
        self._text_id = 0
        self._state_override: int | None = None
        self._last_cmd: dict[tuple[int, int], tuple] = {}
        self.closed = False
        self._outbox: list[bytes] | None = None  # frames of the current step/block (UDP), see _end_batch
        self._outbox_stamps: list[int] = []  # their tlog stamps
        # stream -> sender function (unbound: bound methods here would make a reference cycle and
        # delay the finalizer that closes the socket of a dropped sink)
        cls = type(self)
        self._senders: dict[str, Callable[[Any, float, Mapping[str, float]], None]] = {
            "HEARTBEAT": cls._send_heartbeat, "ATTITUDE": cls._send_attitude,
            "GLOBAL_POSITION_INT": cls._send_global_position, "GPS_RAW_INT": cls._send_gps_raw,
            "VFR_HUD": cls._send_vfr_hud, "SYS_STATUS": cls._send_sys_status,
            "SERVO_OUTPUT_RAW": cls._send_servo, "NAMED_VALUE_FLOAT": cls._send_named_values,
        }

    # ------------------------------------------------------------------ info
    @property
    def local_address(self) -> tuple[str, int]:
        """(host, port) of our socket (a test binds port 0 and reads it here)."""
        return self._transport.local_address

    @property
    def rejected_total(self) -> int:
        s = self.stats
        return s["rejected_unsigned"] + s["rejected_bad_signature"] + s["rejected_replayed"]

    # ------------------------------------------------------------------ sink protocol
    def start(self, meta: RunMeta) -> None:
        """Learn the run's channels; the first step sends the first HEARTBEAT."""
        from ..plants import PLANTS

        self.meta = meta
        names = meta.signal_names
        self._names = tuple(names)
        self._last, self._last_row = {}, None
        surfaces = [n[len("surf_pos_"):-len("_deg")] for n in names
                    if n.startswith("surf_pos_") and n.endswith("_deg")]
        plant = PLANTS.get(meta.plant)
        self.servo_channels = tuple(surfaces) if surfaces else (plant.actuator_channels if plant else ())
        # servo magnitudes (FI_SRV_*_DEG, surface position feedback) are angles only for flight surfaces
        self.servo_angles = bool(surfaces)
        # sensor failure units: the channels the runner says it injects at run time (RunMeta.extra), else
        # the plant's sensor channels if this sink was built with sensor_faults=True
        runtime_sensors = (meta.extra or {}).get("runtime_sensor_channels")
        if runtime_sensors is not None:
            self.sensor_channels = tuple(runtime_sensors)
        else:
            self.sensor_channels = plant.sensor_channels if (plant and self._sensor_faults) else ()
        self.link_faults = runtime_link_faults(meta, self._link_faults_opt)
        self.fdi = fdi_channels(names, meta.fdi_channels)
        self._fe = [(fault_signal(names, "est", c), n) for c, n in named_value_names(self.fdi, "fe").items()]
        self._fi = [(fault_signal(names, "true", c), n) for c, n in named_value_names(self.fdi, "fi").items()]
        self._fe = [x for x in self._fe if x[0] is not None]
        self._fi = [x for x in self._fi if x[0] is not None]
        self._named = [(sig, name.encode()) for sig, name in self._fe + self._fi]  # NAMED_VALUE_FLOAT
        self._epoch_s = self._wall()
        # streams need their signals: a fuel cell or a power grid gets no attitude or position
        have = set(names)
        needs = {"ATTITUDE": "phi_deg", "GLOBAL_POSITION_INT": "lat_deg", "GPS_RAW_INT": "lat_deg",
                 "VFR_HUD": "vt_mps"}
        for stream, sig in needs.items():
            if sig not in have:
                self._intervals[stream] = self._default_intervals[stream] = math.inf
        if not surfaces:
            self._intervals["SERVO_OUTPUT_RAW"] = self._default_intervals["SERVO_OUTPUT_RAW"] = math.inf
        self._vehicle_type = _MAV_TYPE_FIXED_WING if "phi_deg" in have else _MAV_TYPE_GENERIC
        self._next = {k: (0.0 if math.isfinite(iv) else math.inf) for k, iv in self._intervals.items()}
        self._next_any = 0.0
        self._next_rx = 0.0
        self._home = None
        self._prev_pos = None
        self._state_override = None
        self._last_block_t = -math.inf
        self._pending, self._pending_cmd, self.injections = [], [], []

    def step(self, t_s: float, values: Mapping[str, float]) -> None:
        """Send the streams that are due at ``t_s``; service inbound traffic at ``rx_rate_hz``."""
        self._t = t_s
        self._last, self._last_row = values, None
        if self._home is None:
            self._home = (_f(values, "lat_deg"), _f(values, "lon_deg"), _f(values, "alt_m"))
        if t_s >= self._next_any - _EPS_S:
            self._begin_batch()
            try:
                self._send_due(t_s, values)
            finally:
                self._end_batch()
        if t_s >= self._next_rx - _EPS_S:
            self._next_rx = t_s + self._rx_dt_s
            self.service()

    def step_row(self, t_s: float, row: Sequence[float]) -> None:
        """:meth:`step` with the values in ``RunMeta.signal_names`` order; the name -> value mapping is
        built only on the steps that send something (the row is copied: the runner reuses it)."""
        self._t = t_s
        self._last_row = list(row)
        if self._home is None or t_s >= self._next_any - _EPS_S:
            self.step(t_s, dict(zip(self._names, self._last_row)))
        elif t_s >= self._next_rx - _EPS_S:
            self._next_rx = t_s + self._rx_dt_s
            self.service()

    def step_block(self, t_s: Any, rows: Any) -> None:
        """k consecutive steps at once (``t_s`` (k,), ``rows`` (k, n_signals) in signal order).

        Each stream sends at its configured rate, from the rows of the steps at which per-step delivery
        would have sent it (the same due-time rule, evaluated by a binary search for the next due step
        instead of a test per step), so a ground station sees the same messages, rates, values and
        ``time_boot_ms`` stamps. Inbound traffic (commands, parameter requests, injections) is serviced
        once per block, after its messages: a reply or an accepted injection waits at most one block
        (<= 0.1 s of simulated time for the compiled loop). Events of the block come after it
        (``event``), so their STATUSTEXT follows the block's stream messages.
        """
        if self.meta is None:
            raise TelemetryError("mavlink sink: step_block before start")
        t, r = check_block(t_s, rows, len(self._names), self._last_block_t)
        k = t.shape[0]
        if k == 0:
            return
        names = self._names
        if self._home is None:
            self._t = float(t[0])
            first = dict(zip(names, r[0].tolist()))
            self._home = (_f(first, "lat_deg"), _f(first, "lon_deg"), _f(first, "alt_m"))
        i = 0
        self._begin_batch()
        try:
            while True:
                j = i + int(t[i:].searchsorted(self._next_any - _EPS_S, side="left"))
                if j >= k:
                    break
                tj = float(t[j])
                self._t = tj
                self._send_due(tj, dict(zip(names, r[j].tolist())))
                i = j + 1
        finally:
            self._end_batch()
        last = float(t[-1])
        self._last_block_t = last
        self._t = last
        self._last, self._last_row = {}, r[-1].tolist()
        self._next_rx = last + self._rx_dt_s
        self.service()

    def _latest(self) -> Mapping[str, float]:
        """The last step's values as a mapping."""
        if self._last_row is not None:
            self._last, self._last_row = dict(zip(self._names, self._last_row)), None
        return self._last

    def poll_injections(self, t_s: float) -> list[InjectedFault]:
        """Return the failures injected since the last call (inbound serviced at ``rx_rate_hz``).

        A runner that delivers blocks (``step_block``) calls this between blocks: the inbound traffic
        is then read at least once per block (by ``step_block`` itself) and an accepted injection
        reaches the runner at the next block boundary, i.e. at most one block (<= 0.1 s simulated)
        after it was read; the runner applies it from the next step on.
        """
        self._t = max(self._t, t_s)
        if t_s >= self._next_rx - _EPS_S:
            self._next_rx = t_s + self._rx_dt_s
            self.service()
        if not self._pending:
            return []
        out, self._pending = self._pending, []
        cmds, self._pending_cmd = self._pending_cmd, []
        for f, (unit, ftype, inst, text) in zip(out, cmds):
            if f.clear:  # FAILURE_TYPE_OK: the runner removes every run-time fault of the channel now
                for rec in self.injections:
                    if rec.end_s is None and (f.channel is None or rec.channel == f.channel):
                        rec.end_s = float(t_s)
            else:
                self.injections.append(injection_record(
                    f, t_s, servo_channels=self.servo_channels, servo_angles=self.servo_angles,
                    failure_unit=unit, failure_type=ftype, instance=inst, text=text))
        return out

    def injected_faults(self) -> list[dict[str, Any]]:
        """The faults injected at run time this run, in scenario terms, for results.json ``faults``:
        :meth:`.mavlink_inject.InjectionRecord.fault_entry` of each (``"source": "mavlink"``,
        ``start_s`` the simulated time the runner took it, ``end_s`` that of the FAILURE_TYPE_OK that
        cleared it or None). A fault the runner refused (its ``status`` event came back) is left out."""
        return [r.fault_entry() for r in self.injections if not r.refused]

    def written_files(self) -> tuple[Path, ...]:
        """The files this sink wrote: ``(tlog path,)`` when a tlog was asked for and exists, else ``()``."""
        tlog = self._tlog
        if tlog is not None and tlog.path.is_file():
            return (tlog.path,)
        return ()

    def event(self, event: Event) -> None:
        """STATUSTEXT for an event (and the heartbeat state follows failure declarations).

        A runner that refuses an injected fault says so with a ``status`` event on its channel at the
        time it took it (``run-time ... not supported`` / ``refused``): that injection is then marked
        ``refused`` and left out of :meth:`injected_faults`."""
        if event.kind == "status" and event.channel and self.injections:
            for rec in self.injections:
                if rec.channel == event.channel and not rec.refused and abs(rec.start_s - event.t_s) < 1e-6:
                    rec.refused = True
        sev = _SEVERITY.get(event.severity, _SEV_INFO)
        if event.kind == "detection":
            sev = min(sev, _SEV_WARNING)  # MAV_SEVERITY: lower is more severe
        elif event.kind == "failure_declared":
            sev = min(sev, _SEV_CRITICAL)
        chan = f"{event.channel}: " if event.channel and event.channel not in event.text else ""
        self.send_statustext(f"{chan}{event.text}", sev, event.t_s)

    def finish(self, result: RunResult) -> None:
        """Final STATUSTEXT and a STANDBY heartbeat, then close the socket and the tlog."""
        if self.closed:
            return
        try:
            self._t = result.sim_time_s
            self.send_statustext(f"run {result.status} at {result.sim_time_s:.1f} s",
                                 _SEV_INFO if result.status == "ok" else _SEV_ERROR, result.sim_time_s,
                                 force=True)
            self._state_override = _STATE_STANDBY
            self._send_heartbeat(result.sim_time_s, self._latest())
            self.service()
        finally:
            self.close()
        st = self.stats
        if self.rejected_total:
            _log.warning("mavlink: rejected %d unsigned, %d badly signed and %d replayed inbound frames",
                         st["rejected_unsigned"], st["rejected_bad_signature"], st["rejected_replayed"])

    def close(self) -> None:
        """Close the link and the tlog (idempotent)."""
        if not self.closed:
            self.closed = True
            self._finalizer()

    # ------------------------------------------------------------------ sending
    def _stamp_us(self, t_s: float) -> int:
        return int((self._epoch_s + max(0.0, t_s)) * 1e6)

    def _send(self, msg: Any) -> None:
        if self.closed:
            return
        if self._outbox:  # keep the frame order on the wire
            self._end_batch()
            self._begin_batch()
        self._mav.send(msg)
        if self._tlog is not None:
            self._tlog.write(self._stamp_us(self._t), msg.get_msgbuf())
        sent = self.stats["sent"]
        name = msg.get_type()
        sent[name] = sent.get(name, 0) + 1

    def _begin_batch(self) -> None:
        """Collect the streamed frames of this step (or block) to send them in few datagrams (UDP) and
        write them to the tlog in one go."""
        if self._datagrams:
            self._outbox, self._outbox_stamps = [], []

    def _end_batch(self) -> None:
        """Send the collected frames, concatenated into datagrams of at most ``_DATAGRAM_BYTES``.

        Several MAVLink frames per UDP datagram is what PX4 and ArduPilot send too; ground stations
        parse a datagram as a byte stream. It saves a ``sendto`` per frame.
        """
        box, self._outbox = self._outbox, None
        if not box:
            return
        if self._tlog is not None:
            self._tlog.write_many(self._outbox_stamps, box)
        write = self._transport.write
        part: list[bytes] = []
        size = 0
        for buf in box:
            if size + len(buf) > _DATAGRAM_BYTES and part:
                write(b"".join(part))
                part, size = [], 0
            part.append(buf)
            size += len(buf)
        write(b"".join(part))

    def _emit(self, name: str, args: tuple) -> None:
        """Send a streamed message given as its ``<name>_encode`` arguments: framed by
        :class:`.mavlink_frames.FrameEncoder` (same bytes as pymavlink, ~3x cheaper), or by pymavlink
        when the fast framer is unavailable."""
        if self.closed:
            return
        frames = self._frames
        if frames is None:
            self._send(getattr(self._mav, _ENCODE[name])(*args))
            return
        buf = frames.encode(name, args)
        box = self._outbox
        if box is not None:  # sent and logged by _end_batch, in this order
            box.append(buf)
            self._outbox_stamps.append(self._stamp_us(self._t))
        else:
            self._transport.write(buf)
            if self._tlog is not None:
                self._tlog.write(self._stamp_us(self._t), buf)
        sent = self.stats["sent"]
        sent[name] = sent.get(name, 0) + 1

    def _send_due(self, t_s: float, values: Mapping[str, float]) -> None:
        senders = self._senders
        for name, due in self._next.items():
            if t_s >= due - _EPS_S:
                iv = self._intervals[name]
                self._next[name] = max(due + iv, t_s) if math.isfinite(iv) else math.inf
                if name == "GLOBAL_POSITION_INT" or name == "GPS_RAW_INT":
                    self._update_velocity(t_s, values)
                senders[name](self, t_s, values)
        self._next_any = min(self._next.values())

    def _system_status(self, values: Mapping[str, float]) -> int:
        if self._state_override is not None:
            return self._state_override
        if active_flags(values, self.fdi, "failed"):
            return _STATE_EMERGENCY
        if active_flags(values, self.fdi, "alarm"):
            return _STATE_CRITICAL
        return _STATE_ACTIVE

    def _send_heartbeat(self, t_s: float, values: Mapping[str, float]) -> None:
        self._emit("HEARTBEAT", (
            self._vehicle_type, _MAV_AUTOPILOT_GENERIC, _MODE_FLAGS, 0, self._system_status(values), 3))

    def _send_attitude(self, t_s: float, v: Mapping[str, float]) -> None:
        self._emit("ATTITUDE", (
            round(t_s * 1000) & 0xFFFFFFFF, _f(v, "phi_deg") * _D2R, _f(v, "theta_deg") * _D2R,
            _wrap_pi(_f(v, "psi_deg") * _D2R), _f(v, "p_dps") * _D2R, _f(v, "q_dps") * _D2R,
            _f(v, "r_dps") * _D2R))

    def _update_velocity(self, t_s: float, v: Mapping[str, float]) -> None:
        pos = (t_s, _f(v, "n_m", math.nan), _f(v, "e_m", math.nan), _f(v, "d_m", math.nan))
        prev = self._prev_pos
        if prev is not None and t_s - prev[0] > 1e-6 and prev[0] != t_s:
            dt = t_s - prev[0]
            self._vel_ned = tuple((a - b) / dt for a, b in zip(pos[1:], prev[1:]))  # type: ignore[assignment]
        elif prev is None:
            vt, gam, psi = _f(v, "vt_mps"), _f(v, "gamma_deg") * _D2R, _f(v, "psi_deg") * _D2R
            self._vel_ned = (vt * math.cos(gam) * math.cos(psi), vt * math.cos(gam) * math.sin(psi),
                             -vt * math.sin(gam))
        if prev is None or prev[0] != t_s:
            self._prev_pos = pos
        self._vel_ned = tuple(x if math.isfinite(x) else 0.0 for x in self._vel_ned)  # type: ignore[assignment]

    def _send_global_position(self, t_s: float, v: Mapping[str, float]) -> None:
        vn, ve, vd = self._vel_ned
        home_alt = self._home[2] if self._home else 0.0
        alt = _f(v, "alt_m")
        self._emit("GLOBAL_POSITION_INT", (
            round(t_s * 1000) & 0xFFFFFFFF, _clamp_int(_f(v, "lat_deg") * 1e7, -900000000, 900000000),
            _clamp_int(_f(v, "lon_deg") * 1e7, -1800000000, 1800000000),
            _clamp_int(alt * 1000, -2**31, 2**31 - 1), _clamp_int((alt - home_alt) * 1000, -2**31, 2**31 - 1),
            _clamp_int(vn * 100, -32768, 32767), _clamp_int(ve * 100, -32768, 32767),
            _clamp_int(vd * 100, -32768, 32767), heading_cdeg(_raw(v, "psi_deg"))))

    def _send_gps_raw(self, t_s: float, v: Mapping[str, float]) -> None:
        vn, ve, _ = self._vel_ned
        gs = math.hypot(vn, ve)
        cog = math.degrees(math.atan2(ve, vn)) if gs > 0.1 else _raw(v, "psi_deg")  # any range: heading_cdeg wraps
        self._emit("GPS_RAW_INT", (
            round(t_s * 1e6), _GPS_FIX, _clamp_int(_f(v, "lat_deg") * 1e7, -900000000, 900000000),
            _clamp_int(_f(v, "lon_deg") * 1e7, -1800000000, 1800000000),
            _clamp_int(_f(v, "alt_m") * 1000, -2**31, 2**31 - 1), 80, 120, _clamp_int(gs * 100, 0, 65534),
            heading_cdeg(cog), 12, 0, 0, 0, 0, 0, 0))

    def _send_vfr_hud(self, t_s: float, v: Mapping[str, float]) -> None:
        vn, ve, vd = self._vel_ned
        self._emit("VFR_HUD", (
            _f(v, "vt_mps"), math.hypot(vn, ve), heading_deg_int(_f(v, "psi_deg")),
            _clamp_int(_f(v, "throttle") * 100.0, 0, 100), _f(v, "alt_m"), -vd))

    def _send_sys_status(self, t_s: float, v: Mapping[str, float]) -> None:
        b = _SENSOR_BITS
        present = sum(b.values())
        health = present
        for c in active_flags(v, self.fdi, "alarm") + active_flags(v, self.fdi, "failed"):
            health &= ~b[_SENSOR_OF_CHANNEL.get(c, "outputs")]
        if active_flags(v, self.fdi, "failed"):
            health &= ~b["att_ctl"]
        errors = min(65535, self.rejected_total + self.stats["bad_data"])
        self._emit("SYS_STATUS", (
            present, present, health, 0, 65535, -1, -1, 0, errors, 0, 0, 0, 0, 0, 0, 0))

    def _send_servo(self, t_s: float, v: Mapping[str, float]) -> None:
        fs = self.servo_full_scale_deg
        pwm = [_clamp_int(1500 + 500 * _f(v, f"surf_pos_{s}_deg") / fs, 1000, 2000) for s in self.servo_channels[:7]]
        if "throttle" in v:
            pwm += [0] * (7 - len(pwm)) + [_clamp_int(1000 + 1000 * _f(v, "throttle"), 1000, 2000)]
        pwm += [0] * (16 - len(pwm))
        self._emit("SERVO_OUTPUT_RAW", (round(t_s * 1e6) & 0xFFFFFFFF, 0, *pwm))

    def _send_named_values(self, t_s: float, v: Mapping[str, float]) -> None:
        ms = round(t_s * 1000) & 0xFFFFFFFF
        for sig, name in self._named:
            self._emit("NAMED_VALUE_FLOAT", (ms, name, _f(v, sig, math.nan)))

    def send_statustext(self, text: str, severity: int, t_s: float, *, force: bool = False) -> None:
        """Send ``text`` as STATUSTEXT (chunked by 50 chars); at most 20 per simulated second."""
        sec = int(t_s)
        window, count = self._text_window
        if sec != window:
            window, count = sec, 0
        if count >= _STATUSTEXT_PER_S and not force:
            self.stats["statustext_dropped"] += 1
            return
        self._text_window = (window, count + 1)
        data = text.encode("utf-8", errors="replace")[:200]
        if len(data) <= 50:
            self._send(self._mav.statustext_encode(severity, data, 0, 0))
            return
        self._text_id = self._text_id % 65535 + 1
        chunks = [data[i:i + 50] for i in range(0, len(data), 50)]
        for k, ch in enumerate(chunks):
            self._send(self._mav.statustext_encode(severity, ch, self._text_id, k))

    # ------------------------------------------------------------------ receiving
    def service(self, max_chunks: int = 256) -> int:
        """Read and handle what has arrived; returns the number of valid frames handled."""
        if self.closed:
            return 0
        handled = 0
        for chunk in self._transport.read(max_chunks):
            try:
                if self._verifier is not None:
                    self._verifier.last_failure = None
                msgs = self._parse(chunk)
            except Exception:  # noqa: BLE001 - garbage never stops the run
                self.stats["bad_data"] += 1
                continue
            valid = []
            for msg in msgs:
                if msg.get_type() == "BAD_DATA":
                    self._count_bad(msg)
                else:
                    valid.append(msg)
            if valid:
                self._transport.confirm_peer()  # replies go to whoever sent a valid (signed) frame
            for msg in valid:
                handled += 1
                self._record_rx(msg)
                try:
                    self._handle(msg)
                except Exception:  # noqa: BLE001 - a malformed but parseable request
                    self.stats["handler_errors"] += 1
        return handled

    def _parse(self, chunk: bytes) -> list[Any]:
        out = []
        mav = self._mav
        if self._datagrams:  # a UDP datagram holds whole frames: never carry a partial frame over
            mav.buf, mav.buf_index = bytearray(), 0
            mav.expected_length = self._ml.HEADER_LEN_V1 + 2
        m = mav.parse_char(chunk)
        while m is not None:
            out.append(m)
            if self._verifier is not None and m.get_type() == "BAD_DATA":
                m._sig_failure = self._verifier.last_failure  # noqa: SLF001 - tag for _count_bad
                self._verifier.last_failure = None
            m = mav.parse_char(b"")
        return out

    def _count_bad(self, msg: Any) -> None:
        reason = str(getattr(msg, "reason", ""))
        if self._verifier is not None and "signature" in reason.lower():
            why = getattr(msg, "_sig_failure", None)
            key = {"replayed": "rejected_replayed", "bad_signature": "rejected_bad_signature"}.get(
                why or "", "rejected_unsigned")
            self.stats[key] += 1
        else:
            self.stats["bad_data"] += 1

    def _record_rx(self, msg: Any) -> None:
        rec = self.stats["received"]
        name = msg.get_type()
        rec[name] = rec.get(name, 0) + 1
        if self._tlog is not None:
            self._tlog.write(self._stamp_us(self._t), msg.get_msgbuf())

    def _for_us(self, msg: Any) -> bool:
        ts = getattr(msg, "target_system", 0)
        tc = getattr(msg, "target_component", 0)
        ok = ts in (0, self.system_id) and tc in (0, self.component_id)
        if not ok:
            self.stats["ignored_other_target"] += 1
        return ok

    def _handle(self, msg: Any) -> None:
        kind = msg.get_type()
        if kind == "COMMAND_LONG":
            if self._for_us(msg):
                self._handle_command(msg)
        elif kind == "COMMAND_INT":
            if self._for_us(msg):
                self._ack(msg, MAV_RESULT_UNSUPPORTED)
        elif kind == "PARAM_REQUEST_LIST":
            if self._for_us(msg):
                for i in range(len(self.params)):
                    self._send_param(i)
        elif kind == "PARAM_REQUEST_READ":
            if self._for_us(msg):
                idx = msg.param_index
                if idx < 0:
                    name = _param_name(msg.param_id)
                    if self.params.get(name) is None:
                        return
                    idx = self.params.index_of(name)
                if self.params.by_index(idx) is not None:
                    self._send_param(idx)
        elif kind == "PARAM_SET":
            if self._for_us(msg):
                name = _param_name(msg.param_id)
                p, ok = self.params.set(name, msg.param_value)
                if p is None:
                    return
                if not ok:
                    self.send_statustext(f"param {name} rejected", _SEV_WARNING, self._t)
                self._send_param(self.params.index_of(name))
        elif kind == "MISSION_REQUEST_LIST":
            if self._for_us(msg):
                self._send(self._mav.mission_count_encode(
                    msg.get_srcSystem(), msg.get_srcComponent(), 0,
                    getattr(msg, "mission_type", _MISSION_TYPE_MISSION)))
        elif kind == "MISSION_COUNT":
            if self._for_us(msg):
                self._send(self._mav.mission_ack_encode(
                    msg.get_srcSystem(), msg.get_srcComponent(), _MISSION_UNSUPPORTED,
                    getattr(msg, "mission_type", _MISSION_TYPE_MISSION)))
        elif kind == "MISSION_CLEAR_ALL":
            if self._for_us(msg):
                self._send(self._mav.mission_ack_encode(
                    msg.get_srcSystem(), msg.get_srcComponent(), _MISSION_ACCEPTED,
                    getattr(msg, "mission_type", _MISSION_TYPE_MISSION)))
        elif kind == "TIMESYNC":
            if msg.tc1 == 0:
                self._send(self._mav.timesync_encode(int(self._t * 1e9), msg.ts1))

    def _send_param(self, index: int) -> None:
        p = self.params.by_index(index)
        if p is None:
            return
        self._send(self._mav.param_value_encode(p.name.encode(), float(p.value), p.type,
                                                          len(self.params), index))

    def _ack(self, msg: Any, result: int, param2: int = 0) -> None:
        self._send(self._mav.command_ack_encode(
            msg.command, result, 0, param2, msg.get_srcSystem(), msg.get_srcComponent()))

    def _handle_command(self, msg: Any) -> None:
        cmd = msg.command
        if cmd == _CMD_INJECT_FAILURE:
            self._handle_inject(msg)
        elif cmd in (_CMD_REQUEST_MESSAGE, _CMD_REQUEST_CAPS):
            mid = _MSG_AUTOPILOT_VERSION if cmd == _CMD_REQUEST_CAPS else msg.param1
            sender = self._one_shot(mid)
            if sender is None:
                self._ack(msg, MAV_RESULT_UNSUPPORTED)
                return
            self._ack(msg, MAV_RESULT_ACCEPTED)
            sender()
        elif cmd == _CMD_SET_MESSAGE_INTERVAL:
            stream = _ID_TO_STREAM.get(int(msg.param1)) if math.isfinite(msg.param1) else None
            iv_us = msg.param2
            if stream is None or not math.isfinite(iv_us) or not math.isfinite(self._default_intervals[stream]):
                self._ack(msg, MAV_RESULT_UNSUPPORTED)
                return
            if iv_us < 0:
                self._intervals[stream] = math.inf
            elif iv_us == 0:
                self._intervals[stream] = self._default_intervals[stream]
            else:
                self._intervals[stream] = max(iv_us * 1e-6, self.meta.dt_s if self.meta else 1e-3)
            self._next[stream] = self._t if math.isfinite(self._intervals[stream]) else math.inf
            self._next_any = min(self._next.values()) if self._next else 0.0
            self._ack(msg, MAV_RESULT_ACCEPTED)
        else:
            self._ack(msg, MAV_RESULT_UNSUPPORTED)

    def _one_shot(self, msg_id: float) -> Callable[[], None] | None:
        if not math.isfinite(msg_id):
            return None
        mid = int(msg_id)
        if mid == _MSG_AUTOPILOT_VERSION:
            return self._send_autopilot_version
        if mid == _MSG_HOME_POSITION:
            return self._send_home if self._home is not None else None
        stream = _ID_TO_STREAM.get(mid)
        if stream is None or self.meta is None or not math.isfinite(self._default_intervals[stream]):
            return None
        return lambda: self._senders[stream](self, self._t, self._latest())

    def _send_autopilot_version(self) -> None:
        from importlib.metadata import PackageNotFoundError, version

        try:
            parts = [int(x) for x in version("aftc-flight").split(".")[:3]]
        except (PackageNotFoundError, ValueError):
            parts = [0, 0, 0]
        parts += [0] * (3 - len(parts))
        sw = (parts[0] << 24) | (parts[1] << 16) | (parts[2] << 8)
        self._send(self._mav.autopilot_version_encode(
            _CAPS, sw, 0, 0, 0, [0] * 8, [0] * 8, [0] * 8, 0, 0, self.system_id, [0] * 18))

    def _send_home(self) -> None:
        lat, lon, alt = self._home or (0.0, 0.0, 0.0)
        self._send(self._mav.home_position_encode(
            int(lat * 1e7), int(lon * 1e7), int(alt * 1000), 0.0, 0.0, 0.0, [1.0, 0.0, 0.0, 0.0],
            0.0, 0.0, 0.0, int(self._t * 1e6)))

    def _handle_inject(self, msg: Any) -> None:
        """MAV_CMD_INJECT_FAILURE: COMMAND_ACK, then a STATUSTEXT with what was injected or, for any
        refusal, the one-line reason."""
        src = (msg.get_srcSystem(), msg.get_srcComponent())
        sig = (msg.param1, msg.param2, msg.param3)
        if msg.confirmation > 0 and self._last_cmd.get(src) == sig:
            self._ack(msg, MAV_RESULT_ACCEPTED)  # a retransmission of what we already applied
            return
        if self.meta is None:
            self._ack(msg, MAV_RESULT_TEMPORARILY_REJECTED)
            self.send_statustext("inject failure: no run yet (vehicle not started)", _SEV_WARNING, self._t)
            return
        if self.params.value("SYS_FAILURE_EN") < 0.5:
            self.stats["injections_denied"] += 1
            self._ack(msg, MAV_RESULT_DENIED)
            self.send_statustext("failure injection disabled (SYS_FAILURE_EN=0)", _SEV_WARNING, self._t)
            return
        decision = map_inject_failure(
            msg.param1, msg.param2, msg.param3, servo_channels=self.servo_channels,
            sensor_channels=self.sensor_channels, settings=injection_settings(self.params),
            latest=self._latest(), link_faults=self.link_faults, dt_s=self.meta.dt_s,
            servo_angles=self.servo_angles)
        self._ack(msg, decision.result)
        self.send_statustext(decision.text, _SEV_WARNING, self._t)
        if decision.result == MAV_RESULT_ACCEPTED:
            self._last_cmd[src] = sig
            self.stats["injections_accepted"] += 1
            self._pending.extend(decision.faults)
            cmd = (int(msg.param1), int(msg.param2), int(msg.param3), decision.text)
            self._pending_cmd.extend(cmd for _ in decision.faults)
        else:
            self.stats["injections_denied"] += 1


#: Plants whose runner flies run-time link faults (``delay``/``dropout`` InjectedFaults) on its actuator
#: command links and sensor measurement links (aftc_flight/flight/runner.py: the YF-22).
RUNTIME_LINK_PLANTS = ("yf22",)


def runtime_link_faults(meta: RunMeta, override: bool | None = None) -> bool:
    """Whether the run flies run-time link faults: ``override`` if given, else
    ``meta.extra["runtime_link_modes"]`` (non-empty) if the runner states it, else
    ``meta.plant in RUNTIME_LINK_PLANTS``."""
    if override is not None:
        return bool(override)
    extra = meta.extra or {}
    if "runtime_link_modes" in extra:
        return {"delay", "dropout"} <= set(extra["runtime_link_modes"] or ())
    return meta.plant in RUNTIME_LINK_PLANTS


def injection_settings(params: ParamTable) -> InjectionSettings:
    """The failure magnitudes from the ``FI_*`` parameters."""
    p = params
    return InjectionSettings(
        servo_bias_deg=p.value("FI_SRV_BIAS_DEG"), servo_hardover_deg=p.value("FI_SRV_HO_DEG"),
        servo_effectiveness_loss=p.value("FI_SRV_LOE"), sensor_bias=p.value("FI_SNS_BIAS"),
        sensor_noise=p.value("FI_SNS_NOISE"), link_delay_s=p.value("FI_LNK_DELAY_S"),
        link_drop_p=p.value("FI_LNK_DROP_P"))


def _param_name(raw: Any) -> str:
    if isinstance(raw, (bytes, bytearray)):
        raw = raw.decode("ascii", errors="replace")
    return str(raw).split("\x00", 1)[0]


def _close_quietly(transport: Transport, tlog: TlogWriter | None) -> None:
    transport.close()
    if tlog is not None:
        tlog.close()
