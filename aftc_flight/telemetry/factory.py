"""``build_sinks``: the CLI's one call to turn --rerun/--mavlink/--mavlink-key/--speed into sinks."""

from __future__ import annotations

import math
import sys
from pathlib import Path
from typing import Any, Callable, Sequence

from ..errors import BadInput
from ..runtime import Sink
from .errors import TelemetryError
from .pacer import Pacer

#: Default ground-station address (QGroundControl and MAVProxy listen on UDP 14550).
DEFAULT_MAVLINK_URL = "udpout:127.0.0.1:14550"


def parse_rerun_option(rerun: str | None) -> tuple[str, str | None]:
    """Split ``--rerun`` into (mode, url): ``save``, ``spawn``, ``connect [URL]``, ``off`` (or None)."""
    if rerun is None:
        return "off", None
    text = rerun.strip()
    head, _, rest = text.partition(" ")
    if head.startswith("connect="):
        head, rest = "connect", head[len("connect="):]
    mode = head.lower()
    if mode not in ("save", "spawn", "connect", "off"):
        raise TelemetryError(f"--rerun {rerun!r}: expected save, spawn, connect [URL] or off")
    if rest.strip() and mode != "connect":
        raise TelemetryError(f"--rerun {mode} takes no argument (got {rest.strip()!r})")
    return mode, (rest.strip() or None)


#: Simulated seconds between Rerun batches: a viewer (spawn/connect) gets 4 updates per simulated
#: second; a saved file is read after the run, so it gets fewer, larger batches (a batch costs ~1 ms
#: of main thread whatever its length, ~25 µs per panel, plus the writer threads' per-chunk work).
LIVE_FLUSH_S = 0.25
SAVE_FLUSH_S = 10.0


def _warn_stderr(text: str) -> None:
    print(text, file=sys.stderr, flush=True)


def spawn_fallback_warning(reason: str, path: Path | str) -> str:
    """The one warning line of a ``--rerun spawn`` that saves to ``path`` instead (``reason``: why)."""
    return (f"aftc-flight: warning: --rerun spawn: cannot start a Rerun viewer: {reason}; saving the "
            f"recording to {path} instead (as --rerun save; open it with `rerun {path}`), not paced to wall time")


def build_sinks(
    rerun: str | None,
    mavlink: str | None,
    mavlink_key: Path | None,
    speed: float | None,
    out_dir: Path,
    controller: str,
    *,
    scenario_name: str = "",
    controllers: Sequence[str] | None = None,
    file_stem: str = "telemetry",
    system_id: int = 1,
    component_id: int = 1,
    allow_remote: bool = False,
    failure_injection_enabled: bool = True,
    warn: Callable[[str], None] | None = _warn_stderr,
    spawn_fallback_path: str | None = None,
) -> list[Sink]:
    """Build the telemetry sinks of one run (pass them to ``runner.run(..., sinks=...)``).

    Parameters
    ----------
    rerun : str or None
        ``save`` (``out_dir/<file_stem>.rrd``), ``spawn``, ``connect [URL]`` or ``off``. None: ``save``
        when a MAVLink link is on (telemetry is on), else off.
    mavlink : str or None
        Link URL (``udpout:127.0.0.1:14550``, ``udpin:...``, ``tcpin:...``, ``tcp:...``); None = no link.
        The MAVLink tlog goes to ``out_dir/<file_stem>.tlog``.
    mavlink_key : Path or None
        Signing key file (raw 32 bytes, 64 hex digits or a passphrase); requires ``mavlink``.
    speed : float or None
        Simulated seconds per wall second; None = 1.0 when a live sink (spawn, connect, MAVLink) is on,
        as fast as possible otherwise.
    out_dir : Path
        The run's output directory.
    controller : str
        This run's controller (the Rerun entity prefix).
    scenario_name : str
        Used with ``out_dir`` to derive a recording id shared by all controllers of a ``compare``
        (their files then merge in the viewer).
    controllers : sequence of str, optional
        All controllers of a ``compare``, so each file's blueprint shows them side by side.
    file_stem : str
        ``telemetry`` for ``run``; for ``compare`` with one output directory use e.g.
        ``f"telemetry_{controller}"``.
    warn : callable or None
        Receives the one-line warning of a ``spawn`` that falls back to a file (default: printed on
        stderr); None = silent.
    spawn_fallback_path : str, optional
        How that warning names the file (``compare`` gives ``DIR/telemetry_<controller>.rrd``); default
        the file's path.

    ``spawn`` on a machine where a viewer cannot start (no display, no or a broken ``rerun`` executable,
    or a spawned viewer that does not listen: :class:`.rerun_sink.ViewerUnavailable`) saves the recording
    to ``out_dir/<file_stem>.rrd`` as ``save`` would, with one warning line saying why and where, and
    without the 1x pacing of a live viewer (a MAVLink link or ``speed`` still pace). Nothing is spawned
    or connected then, so no gRPC errors follow.

    Returns
    -------
    list of Sink
        Rerun, MAVLink, then the Pacer (last, so it sleeps after the others have sent).
    """
    from .rerun_sink import RerunSink, ViewerUnavailable, recording_id_for

    out_dir = Path(out_dir)
    mode, url = parse_rerun_option(rerun)
    if rerun is None and mavlink:
        mode = "save"  # telemetry is on: keep a recording unless told --rerun off
    if mavlink_key is not None and not mavlink:
        raise TelemetryError("--mavlink-key needs --mavlink")
    if speed is not None and (not isinstance(speed, (int, float)) or not math.isfinite(speed) or speed <= 0):
        raise TelemetryError(f"--speed must be a positive number, got {speed!r}")
    sinks: list[Sink] = []
    rrd = out_dir / f"{file_stem}.rrd"

    def rerun_sink(m: str) -> RerunSink:
        return RerunSink(
            m, path=rrd if m == "save" else None, url=url,
            recording_id=recording_id_for(out_dir, scenario_name), controllers=controllers,
            flush_every_s=LIVE_FLUSH_S if m in ("spawn", "connect") else SAVE_FLUSH_S,
        )

    fallback: str | None = None
    try:
        if mode != "off":
            try:
                sinks.append(rerun_sink(mode))
            except ViewerUnavailable as exc:  # spawn: no viewer can start here, or it did not come up
                fallback, mode = exc.reason, "save"
                sinks.append(rerun_sink(mode))
        if mavlink:
            from .mavlink_link import MavlinkSink
            from .signing import load_key

            key = load_key(mavlink_key) if mavlink_key is not None else None
            sinks.append(MavlinkSink(
                mavlink, system_id=system_id, component_id=component_id, key=key,
                tlog_path=out_dir / f"{file_stem}.tlog", allow_remote=allow_remote,
                failure_injection_enabled=failure_injection_enabled,
            ))
    except TelemetryError:
        for s in sinks:
            close = getattr(s, "close", None)
            if close is not None:
                close()
        raise
    if fallback is not None and warn is not None:
        warn(spawn_fallback_warning(fallback, spawn_fallback_path or rrd))
    live = mode in ("spawn", "connect") or bool(mavlink)
    pace = speed if speed is not None else (1.0 if live else None)
    if pace is not None:
        sinks.append(Pacer(pace))
    return sinks


def add_cli_arguments(parser: Any) -> None:
    """Add the telemetry options to an ``argparse`` (sub)parser (the CLI's telemetry hook)."""
    g = parser.add_argument_group("telemetry")
    g.add_argument("--rerun", metavar="MODE", default=None,
                   help="Rerun recording: save (DIR/telemetry.rrd; the default with --mavlink), spawn "
                        "(start a viewer; where none can start, e.g. headless, saves DIR/telemetry.rrd "
                        "instead with a warning), connect or connect=URL (a running viewer), off (default otherwise)")
    g.add_argument("--mavlink", metavar="URL", default=None,
                   help=f"MAVLink 2 vehicle link, e.g. {DEFAULT_MAVLINK_URL} (QGroundControl/MAVProxy), "
                        "udpin:127.0.0.1:14551, tcpin:127.0.0.1:5760; loopback only unless --mavlink-remote")
    g.add_argument("--mavlink-key", metavar="FILE", default=None,
                   help="sign MAVLink 2 frames with this key (32 raw bytes, 64 hex digits or a passphrase); "
                        "unsigned, wrongly signed and replayed inbound frames are rejected")
    g.add_argument("--mavlink-sysid", metavar="N", type=int, default=1, help="MAVLink system id (default 1)")
    g.add_argument("--mavlink-remote", action="store_true",
                   help="allow a non-loopback MAVLink address")
    g.add_argument("--speed", metavar="X", type=float, default=None,
                   help="simulated seconds per wall second (default 1.0 with a live sink, else as fast as possible)")


def cli_sinks(args: Any, *, out_dir: Path, controller: str, scenario: Any) -> list[Sink]:
    """The CLI's telemetry hook: sinks for one controller's run from the parsed options.

    ``compare`` writes one recording per controller (``telemetry_<controller>.rrd`` / ``.tlog``) with a
    shared recording id and the controller as entity prefix, so ``rerun DIR/*.rrd`` overlays them in the
    same panels; ``run`` writes ``telemetry.rrd`` / ``telemetry.tlog``. Bad options raise the CLI's
    bad-input error (exit code 2, one line).
    """
    compare = getattr(args, "command", "") == "compare"
    ctrls: Sequence[str] | None = None
    if compare:
        raw = getattr(args, "controllers", None)
        ctrls = [c.strip() for c in raw.split(",") if c.strip()] if raw else list(scenario.controllers)
    key = getattr(args, "mavlink_key", None)
    try:
        return build_sinks(
            getattr(args, "rerun", None), getattr(args, "mavlink", None), Path(key) if key else None,
            getattr(args, "speed", None), Path(out_dir), controller, scenario_name=getattr(scenario, "name", ""),
            controllers=ctrls, file_stem=f"telemetry_{controller}" if compare else "telemetry",
            system_id=getattr(args, "mavlink_sysid", 1), allow_remote=bool(getattr(args, "mavlink_remote", False)),
            warn=_once_per_command(args),
            spawn_fallback_path=str(Path(out_dir) / "telemetry_<controller>.rrd") if compare else None,
        )
    except TelemetryError as exc:
        raise BadInput(f"aftc-flight: {exc}") from None


def _once_per_command(args: Any) -> Callable[[str], None]:
    """A ``warn`` that prints the spawn fallback once per parsed command (``compare`` builds the sinks
    once per controller; the line names the per-controller files)."""

    def warn(text: str) -> None:
        if not getattr(args, "_rerun_fallback_warned", False):
            try:
                args._rerun_fallback_warned = True
            except AttributeError:  # a read-only namespace: warn every time
                pass
            _warn_stderr(text)

    return warn


def written_files(sinks: Sequence[Any]) -> list[Path]:
    """The files the telemetry sinks of a finished run wrote (``.rrd`` recordings, ``.tlog`` logs), in
    sink order: each sink's ``written_files()`` (sinks without it are skipped, e.g. the Pacer)."""
    out: list[Path] = []
    for s in sinks:
        get = getattr(s, "written_files", None)
        if get is not None:
            out.extend(Path(p) for p in get())
    return out


def injected_faults(sinks: Sequence[Any]) -> list[dict[str, Any]]:
    """The faults injected at run time through the sinks of a finished run (MAVLink
    MAV_CMD_INJECT_FAILURE), as results.json ``faults`` entries with ``"source": "mavlink"``: each sink's
    ``injected_faults()`` (see :meth:`.mavlink_inject.InjectionRecord.fault_entry`)."""
    out: list[dict[str, Any]] = []
    for s in sinks:
        get = getattr(s, "injected_faults", None)
        if get is not None:
            out.extend(get())
    return out
