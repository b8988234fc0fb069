"""Live telemetry: Rerun recordings, a MAVLink 2 vehicle link, and wall-time pacing (issue 6).

Every sink implements :class:`aftc_flight.runtime.Sink` (``start/step/event/finish``) and the two optional
delivery forms: ``step_row(t_s, row)`` (the record as a row in ``RunMeta.signal_names`` order, so the
Python YF-22 runner builds no per-step mapping) and ``step_block(t_s, rows)`` (k steps at once, what
the compiled loop delivers, at least every 0.1 s of simulated time). All three forms give the same
recording and the same MAVLink stream (tested); a block costs a few array operations instead of k
calls. The sinks subscribe to the step records of docs/ARCHITECTURE.md; the core and the controllers
never import Rerun or pymavlink (both are imported lazily, by the sink that needs them).

Blocks and run-time injection: a runner that delivers blocks must call ``poll_injections(t_s)`` of
each sink that has it between blocks (after a block's ``step_block`` and its events, before computing
the next step) and apply what comes back through the scenario fault path from the next step on; a
failure injected from a ground station then takes effect at most one block (<= 0.1 s of simulated
time) after MavlinkSink read it, and MavlinkSink reads inbound traffic once per block. With blocks the
Pacer sleeps once per block, to the block's last step: placed last (as ``build_sinks`` does) the other
sinks publish a block as soon as it is computed, so a live view runs up to one block (<= 0.1 s) ahead
of the paced wall clock and advances in 0.1 s jumps; the average rate stays exact.

Quick use
---------
``aftc-flight run S.yaml --rerun save`` writes ``DIR/telemetry.rrd`` (open with ``rerun DIR/telemetry.rrd``;
after ``compare``, ``rerun DIR/*.rrd`` overlays the controllers). ``--rerun spawn`` / ``--rerun connect``
stream live. ``--mavlink udpout:127.0.0.1:14550`` shows the vehicle in QGroundControl or
``mavproxy.py --master=udpin:127.0.0.1:14550`` at 1x (``--speed X`` to change), writes
``DIR/telemetry.tlog`` and accepts MAV_CMD_INJECT_FAILURE from any client, e.g. pymavlink
``conn.mav.command_long_send(1, 1, 420, 0, 102, 4, 1, 0, 0, 0, 0)`` (unit 102 = servo, type 4 = WRONG,
i.e. a bias of FI_SRV_BIAS_DEG, instance 1 = aileron_left), while ``SYS_FAILURE_EN`` = 1 (the
default here; set it to 0 to lock injection).

Link faults from the ground (YF-22): FAILURE_TYPE ``DELAYED`` (6) and ``INTERMITTENT`` (7) fly the
runner's link faults. On a servo unit (102, instance 1..6, 0 = all) they act on that surface's
*command link* (the surface gets the controller's command ``FI_LNK_DELAY_S`` late, or loses each
command sample with probability ``FI_LNK_DROP_P`` and holds the last one received; the controller and
its onboard model keep the command as sent); on the gyro (0: p, q, r), magnetometer (2: psi) or
airspeed (8: vt) unit they act on the *measurement link* (the controller receives the reading late or
held; the truth is unchanged). ``FI_LNK_DELAY_S`` (default 0.1 s, 0..10, flown as round(delay/dt)
whole steps) and ``FI_LNK_DROP_P`` (default 0.5, 0..1) are set with PARAM_SET before the command;
``OK`` (0) on the same unit/instance clears them. E.g. ``command_long_send(1, 1, 420, 0, 102, 6, 5, 0, 0,
0, 0)`` delays the left rudder's commands, ``(…, 420, 0, 0, 7, 0, …)`` makes the whole gyro intermittent.
Semantics in :mod:`aftc_flight.flight.links`; plants whose runner flies no link faults (fuel cell,
grid) answer UNSUPPORTED.

Every MAV_CMD_INJECT_FAILURE gets a COMMAND_ACK and then a STATUSTEXT (severity WARNING): what was
injected, or the one-line reason of the refusal — ``failure injection disabled (SYS_FAILURE_EN=0)``
(DENIED), ``inject failure: no servo 9 (1..6, 0 = all)`` (DENIED), ``inject failure: unit 100
unsupported`` (UNSUPPORTED), ``inject delayed: FI_LNK_DELAY_S 0.004 < dt/2`` (DENIED: it would round
to no delay), ``inject: delayed unsupported, no link faults`` (UNSUPPORTED on a plant without links),
``inject failure: no run yet (vehicle not started)`` (TEMPORARILY_REJECTED). ``--mavlink-key FILE`` signs the link; with a
passphrase in FILE, MAVProxy's ``signing key <passphrase>`` derives the same key (SHA-256).

Public names
------------
build_sinks(rerun, mavlink, mavlink_key, speed, out_dir, controller, *, scenario_name, controllers,
    file_stem, ...) -> list[Sink]
    The CLI's one call: sinks for ``--rerun``/``--mavlink``/``--mavlink-key``/``--speed``.
add_cli_arguments(parser), cli_sinks(args, *, out_dir, controller, scenario) -> list[Sink]
    The CLI hooks (``--rerun MODE --mavlink URL --mavlink-key FILE --mavlink-sysid N --mavlink-remote
    --speed X``); ``compare`` gets ``telemetry_<controller>.rrd/.tlog`` with a shared recording id.
    ``--rerun spawn`` where no viewer can start (no display, no or a broken ``rerun`` executable, a
    viewer that does not listen) saves ``DIR/telemetry.rrd`` instead, with one warning line on stderr,
    unpaced (:func:`.rerun_sink.spawn_unavailable_reason`, :class:`.rerun_sink.ViewerUnavailable`).
written_files(sinks) -> list[Path]
    After a run: the files its sinks wrote (``.rrd``, ``.tlog``; each sink's ``written_files()``).
injected_faults(sinks) -> list[dict]
    After a run: the faults injected at run time (MAV_CMD_INJECT_FAILURE) as results.json ``faults``
    entries in scenario terms with ``"source": "mavlink"`` (``MavlinkSink.injected_faults()``,
    :meth:`.mavlink_inject.InjectionRecord.fault_entry`).
parse_rerun_option(text) -> (mode, url)
    ``save | spawn | connect [URL] | off``.
RerunSink(mode, *, path, url, recording_id, controllers, flush_every_s, ...)
    Batched (``send_columns``) Rerun recording: timeline ``sim_time``, NED world with aircraft shape,
    pose and trajectory, commands vs response, surfaces, injected fault vs estimate with thresholds,
    alarms, event TextLog with levels, and a default blueprint; ``close()`` after a run that raised.
recording_id_for(out_dir, scenario_name) -> str
    Recording id shared by the runs of one ``compare`` (their ``.rrd`` files merge in the viewer).
MavlinkSink(url, *, system_id, component_id, key, tlog_path, allow_remote, rates_hz, ...)
    MAVLink 2 fixed-wing vehicle link with ``poll_injections(t_s)`` (MAV_CMD_INJECT_FAILURE ->
    :class:`aftc_flight.runtime.InjectedFault`), parameter and mission protocol, signing, tlog;
    ``stats`` holds sent/received counts per message and rejected-frame counters; ``close()``.
DEFAULT_RATES_HZ
    Stream rates in simulated Hz.
map_inject_failure(unit, type, instance, *, servo_channels, sensor_channels, settings, latest,
    link_faults, dt_s) -> InjectionDecision(result, faults, text)
    The pure MAV_CMD_INJECT_FAILURE -> fault mapping (module :mod:`.mavlink_inject` documents it);
    ``InjectionSettings`` holds the magnitudes (the ``FI_*`` parameters).
runtime_link_faults(meta, override=None) -> bool, RUNTIME_LINK_PLANTS
    (module :mod:`.mavlink_link`) Whether a run accepts DELAYED / INTERMITTENT: ``MavlinkSink(...,
    link_faults=None)`` asks ``RunMeta.extra["runtime_link_modes"]`` if the runner states it, else
    whether the plant is in RUNTIME_LINK_PLANTS (``("yf22",)``).
load_key(path) -> bytes
    32-byte MAVLink signing key from a file (raw, hex, or passphrase -> SHA-256).
Pacer(speed)
    Sleeps in ``step()`` (once per ``step_block``) so simulated time runs at ``speed`` × wall time.
check_block(t_s, rows, n_signals, last_t_s), schedule_picks(t_s, next_t_s, period_s, eps_s)
    (module :mod:`.blocks`) Block validation (one-line TelemetryError) and the decimation rule
    per-step delivery applies, evaluated over a block.
FrameEncoder(mav, dialect, names)
    (module :mod:`.mavlink_frames`) MAVLink 2 frames of the streamed messages, byte-equal to
    pymavlink's, without per-frame message objects.
TlogWriter(path)
    ``.tlog`` writer (8-byte big-endian µs timestamp + raw frame).
SyntheticFlight(duration_s, dt_s, ...), replay_result(result, meta, sinks)
    A kinematic YF-22 step-record stream for tests and benchmarks, and replay of a finished run.
TelemetryError
    Raised with a one-line message for bad options (the CLI prints it and exits non-zero).
"""

from .errors import TelemetryError
from .factory import (
    DEFAULT_MAVLINK_URL, add_cli_arguments, build_sinks, cli_sinks, injected_faults, parse_rerun_option, written_files,
)
from .pacer import Pacer
from .replay import SyntheticFlight, replay_result
from .signing import load_key
from .tlog import TlogWriter


def __getattr__(name: str):  # lazy: importing the package must not import rerun or pymavlink
    if name in ("RerunSink", "recording_id_for", "ViewerUnavailable", "spawn_unavailable_reason"):
        from . import rerun_sink

        return getattr(rerun_sink, name)
    if name in ("InjectionSettings", "map_inject_failure", "InjectionRecord"):
        from . import mavlink_inject  # takes its enum values from pymavlink's dialect

        return getattr(mavlink_inject, name)
    if name in ("MavlinkSink", "DEFAULT_RATES_HZ", "RUNTIME_LINK_PLANTS", "runtime_link_faults"):
        from . import mavlink_link

        return getattr(mavlink_link, name)
    raise AttributeError(name)


__all__ = [
    "DEFAULT_MAVLINK_URL", "DEFAULT_RATES_HZ", "InjectionSettings", "MavlinkSink", "Pacer", "RerunSink",
    "RUNTIME_LINK_PLANTS", "runtime_link_faults",
    "SyntheticFlight", "TelemetryError", "TlogWriter", "add_cli_arguments", "build_sinks", "cli_sinks", "load_key", "map_inject_failure",
    "parse_rerun_option", "recording_id_for", "replay_result", "written_files", "injected_faults",
    "InjectionRecord", "ViewerUnavailable", "spawn_unavailable_reason",
]
