"""Rerun recording of a run: NED world with the aircraft pose and trajectory, time series, event log.

Batching: step records are copied into a preallocated array (a row per ``step_row``, a slice per
``step_block``) and sent with ``send_columns`` every ``flush_every_s`` of simulated time (one call per
panel), so the per-step cost is a row copy; poses and the trajectory are decimated to ``pose_rate_hz``
and ``trajectory_rate_hz`` when the batch is sent (the same steps whatever the delivery form). The
batch's fixed cost (~25 µs of main thread per panel and the writer threads' per-chunk work) is why a
saved file gets long batches (``factory.SAVE_FLUSH_S``) and a live viewer short ones.

``compare`` writes **one recording file per controller** (``telemetry_<controller>.rrd``), all with the
same recording id (:func:`recording_id_for`) and the controller as the first entity-path element:
runs stay independent (a failed or interrupted controller never corrupts another's file, and runs could
be parallel processes), while ``rerun DIR/*.rrd`` merges them into one recording whose panels overlay
the controllers on the same ``sim_time`` axis (each file's blueprint lists all controllers).

The recording's sink (file, spawned viewer, gRPC URL) is attached in the constructor, so a bad option
fails before the run; the blueprint and static data are sent in ``start``. ``spawn`` first asks
:func:`spawn_unavailable_reason` whether a viewer can start here (a display, a ``rerun`` executable on
PATH that runs) and, after ``rr.spawn``, whether it listens on its port; when not, the constructor raises
:class:`ViewerUnavailable` (:func:`.factory.build_sinks` then saves the recording to a file instead).
After ``finish``/``close``, :meth:`RerunSink.written_files` lists the ``.rrd`` file written (if any).

Headings (``psi_deg``, ``true_psi_deg``, ``psi_cmd_deg``, ``chi_deg``, ... :data:`HEADING_SIGNALS`) are
logged **unwrapped**: the first sample wrapped to -180..180, each next one within ±180° of the previous
(the same compass heading, mod 360), so a turn through north draws a continuous line instead of a
vertical jump between 0 and 360; read the series mod 360 for the compass heading. The aircraft pose is
unaffected (a quaternion does not see the 360° turns).

Entity layout (``c`` is the controller name)::

    world                          ViewCoordinates RIGHT_HAND_Z_DOWN (x north, y east, z down), static
    world/<c>/aircraft             Transform3D (NED position from the start point, body->NED quaternion)
    world/<c>/aircraft/shape       Mesh3D, a YF-22-like outline in body axes, static
    world/<c>/trajectory           LineStrips3D, one segment per flush (shown with an unbounded past)
    <c>/tracking/<x>               Scalars [command, measured(, true)] e.g. x = alpha, beta, mu, p, q, r
    <c>/surfaces/<s>               Scalars [command, position], degrees
    <c>/fdi/<ch>                   Scalars [injected, estimate(, +threshold, -threshold)]
    <c>/alarms/<ch>                Scalars [alarm, failed]
    <c>/signals/<name>             Scalars, every other step-record signal
    <c>/events                     TextLog with level (detection, isolation, failure declaration, ...)
"""

from __future__ import annotations

import logging
import math
import operator
import os
import shutil
import socket
import subprocess
import sys
import urllib.parse
import uuid
import weakref
from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np

from ..runtime import Event, RunMeta, RunResult
from .errors import TelemetryError
from .blocks import check_block, schedule_picks
from .geometry import aircraft_mesh, euler_to_quaternion_xyzw
from .signals import SeriesGroup, layout_signals

RERUN_MODES = ("save", "spawn", "connect", "off")
TIMELINE = "sim_time"
_log = logging.getLogger("aftc_flight.telemetry")
DEFAULT_VIEWER_URL = "rerun+http://127.0.0.1:9876/proxy"
#: Port a spawned viewer listens on (``rr.spawn``'s default).
SPAWN_PORT = 9876
#: Step-record names of headings (degrees), logged unwrapped (see the module docstring).
HEADING_SIGNALS = ("psi_deg", "true_psi_deg", "psi_cmd_deg", "psi_pilot_deg", "chi_deg", "true_chi_deg",
                   "chi_cmd_deg", "course_deg", "heading_deg")
_EPS_S = 1e-9  # tolerance on sim-time schedules (t = k*dt accumulates rounding)

_LEVELS = {"debug": "DEBUG", "info": "INFO", "warning": "WARN", "error": "ERROR", "critical": "CRITICAL"}
_PALETTE = ((31, 119, 180), (255, 127, 14), (44, 160, 44), (214, 39, 40), (148, 103, 189), (140, 86, 75))


def recording_id_for(out_dir: Path, scenario_name: str = "") -> str:
    """Deterministic recording id, shared by every controller run written to one output directory.

    Rerun merges ``.rrd`` files with the same recording id into one recording in the viewer.
    """
    key = f"aftc-flight:{Path(out_dir).resolve()}:{scenario_name}"
    return str(uuid.uuid5(uuid.NAMESPACE_URL, key))


def _group_by_unit(names: Sequence[str]) -> dict[str, tuple[str, ...]]:
    """Group signal names by unit suffix (``deg``, ``m``, ``mps``, ...; ``value`` if none)."""
    known = ("deg", "dps", "rad", "radps", "m", "mps", "pu", "atm", "a", "s", "hz")
    out: dict[str, list[str]] = {}
    for n in names:
        suffix = n.rsplit("_", 1)[-1] if "_" in n else ""
        out.setdefault(suffix if suffix in known else "value", []).append(n)
    return {k: tuple(v) for k, v in out.items()}


class ViewerUnavailable(TelemetryError):
    """``--rerun spawn`` cannot show a viewer here (headless machine, no or a broken ``rerun`` executable,
    or a viewer that did not come up); ``reason`` says why, in a few words (the message is
    ``rerun spawn: <reason>``)."""

    def __init__(self, reason: str) -> None:
        super().__init__(f"rerun spawn: {reason}")
        self.reason = reason


def spawn_unavailable_reason(
    environ: Mapping[str, str] | None = None, *, platform: str | None = None, which: Any = shutil.which,
    run: Any = subprocess.run,
) -> str | None:
    """Why ``rr.spawn`` cannot show a viewer on this machine, or None when it can be tried.

    rerun-sdk 0.41's ``rr.spawn`` starts the executable ``rerun`` found on PATH (a native window: on
    Linux it needs ``DISPLAY``, ``WAYLAND_DISPLAY`` or ``WAYLAND_SOCKET``) and, whether the viewer came up
    or not, connects the recording over gRPC: on a headless machine the recording is then lost, with
    connection errors. Checked here, before anything is spawned: a display (Linux and the BSDs), the
    executable on PATH, and that ``rerun --version`` runs (a broken install exits non-zero).

    Parameters
    ----------
    environ : mapping, optional
        Environment to look at (default ``os.environ``).
    platform : str, optional
        ``sys.platform`` by default.
    which, run : callable
        ``shutil.which`` and ``subprocess.run`` (injected by tests).
    """
    env = os.environ if environ is None else environ
    plat = sys.platform if platform is None else platform
    if (plat.startswith("linux") or "bsd" in plat) and not any(
            env.get(k) for k in ("DISPLAY", "WAYLAND_DISPLAY", "WAYLAND_SOCKET")):
        return "no display (DISPLAY and WAYLAND_DISPLAY are not set)"
    exe = which("rerun", path=env.get("PATH", os.defpath))
    if not exe:
        return "no `rerun` viewer executable on PATH"
    try:
        out = run([exe, "--version"], capture_output=True, text=True, timeout=15, env=dict(env))
    except (OSError, subprocess.SubprocessError) as exc:
        return f"the viewer executable {exe} does not run ({type(exc).__name__}: {exc})"
    if out.returncode != 0:
        first = ((out.stderr or out.stdout or "").strip().splitlines() or [""])[0]
        return f"the viewer executable {exe} does not run (exit {out.returncode}{': ' + first if first else ''})"
    return None


def _port_open(host: str, port: int, timeout_s: float = 0.5) -> bool:
    try:
        socket.create_connection((host, port), timeout=timeout_s).close()
    except OSError:
        return False
    return True


def _unwrap_deg(x: np.ndarray, prev: tuple[float, float] | None) -> tuple[np.ndarray, tuple[float, float] | None]:
    """Unwrap a heading series (degrees): ``(unwrapped, state)`` with ``state`` = (last raw, last unwrapped)
    carried to the next batch; the first sample ever is wrapped to -180..180. NaN samples stay NaN and
    are skipped (the next finite sample continues from the last finite one)."""
    ok = np.isfinite(x)
    if not ok.any():
        return x, prev
    xf = x[ok]
    if prev is None:
        first = float(xf[0])
        prev = (first, (first + 180.0) % 360.0 - 180.0)
    d = np.diff(xf, prepend=prev[0])
    d = (d + 180.0) % 360.0 - 180.0
    uw = prev[1] + np.cumsum(d)
    out = np.full_like(x, np.nan)
    out[ok] = uw
    return out, (float(xf[-1]), float(uw[-1]))


def _probe_viewer(url: str, timeout_s: float = 1.0) -> None:
    """Fail early, in one line, when nothing listens at a ``rerun+http(s)://host:port/...`` URL."""
    parsed = urllib.parse.urlparse(url)
    if parsed.scheme not in ("rerun", "rerun+http", "rerun+https") or not parsed.hostname:
        raise TelemetryError(f"--rerun connect={url}: expected rerun+http://HOST:PORT/proxy")
    port = parsed.port or (443 if parsed.scheme == "rerun+https" else 9876)
    try:
        socket.create_connection((parsed.hostname, port), timeout=timeout_s).close()
    except OSError as exc:
        raise TelemetryError(
            f"no Rerun viewer at {url} ({exc.strerror or exc}); start one with `rerun` or use --rerun save"
        ) from None


def _disconnect_quietly(rec: Any) -> None:
    try:
        rec.disconnect()
    except Exception:  # noqa: BLE001 - interpreter shutdown or a dead viewer
        pass


def _row_getter(names: Sequence[str]) -> Any:
    """A C-level getter returning the values of ``names`` from a mapping, as a tuple."""
    if len(names) == 1:
        key = names[0]
        return lambda m: (m[key],)
    return operator.itemgetter(*names)


def _first(names: set[str], *candidates: str) -> str | None:
    for c in candidates:
        if c in names:
            return c
    return None


class _ArrowColumn:
    """A component column given as a ready arrow array (what ``send_columns`` reads of a column)."""

    __slots__ = ("_desc", "_array")

    def __init__(self, descriptor: Any, array: Any) -> None:
        self._desc, self._array = descriptor, array

    def component_descriptor(self) -> Any:
        return self._desc

    def as_arrow_array(self) -> Any:
        return self._array


class RerunSink:
    """Stream a run to Rerun (file, spawned viewer or a gRPC URL).

    Parameters
    ----------
    mode : {"save", "spawn", "connect"}
        Where the recording goes.
    path : Path, optional
        ``.rrd`` file for ``save``.
    url : str, optional
        gRPC URL for ``connect`` (default: the viewer's ``rerun+http://127.0.0.1:9876/proxy``).
    recording_id : str, optional
        Shared by the runs of one ``compare`` so their files merge (see :func:`recording_id_for`).
    controllers : sequence of str, optional
        Every controller whose run goes to this recording id: the default blueprint shows them all
        in the same panels. Default: only this run's controller.
    flush_every_s : float
        Simulated time between batched sends.
    pose_rate_hz, trajectory_rate_hz : float
        Decimation of the aircraft pose and the trajectory polyline (simulated time).
    shape_scale : float
        Visual scale of the aircraft shape (1 = true size, tiny next to a kilometre of trajectory).
    application_id : str
        Rerun application id.
    """

    def __init__(
        self,
        mode: str,
        *,
        path: Path | None = None,
        url: str | None = None,
        recording_id: str | None = None,
        controllers: Sequence[str] | None = None,
        flush_every_s: float = 1.0,
        pose_rate_hz: float = 30.0,
        trajectory_rate_hz: float = 10.0,
        shape_scale: float = 10.0,
        application_id: str = "aftc-flight",
    ) -> None:
        if mode not in ("save", "spawn", "connect"):
            raise TelemetryError(f"unknown rerun mode {mode!r}; use one of save, spawn, connect URL, off")
        if mode == "save" and path is None:
            raise TelemetryError("rerun save needs a file path")
        for name, v in (("flush_every_s", flush_every_s), ("pose_rate_hz", pose_rate_hz),
                        ("trajectory_rate_hz", trajectory_rate_hz), ("shape_scale", shape_scale)):
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise TelemetryError(f"rerun option {name} must be a positive number, got {v!r}")
        self.mode = mode
        self.path = Path(path) if path is not None else None
        self.url = url
        self.recording_id = recording_id
        self.controllers = tuple(controllers) if controllers else ()
        self.flush_every_s = float(flush_every_s)
        self.pose_dt_s = 1.0 / float(pose_rate_hz)
        self.traj_dt_s = 1.0 / float(trajectory_rate_hz)
        self.shape_scale = float(shape_scale)
        self.application_id = application_id
        self._rec: Any = None
        self.rows_logged = 0
        self.flushes = 0
        self._started = False
        self._open()

    def _open(self) -> None:
        """Create the recording and attach its sink now, so a bad option fails before the run."""
        import rerun as rr

        rid = self.recording_id or str(uuid.uuid4())
        try:
            rec = rr.RecordingStream(self.application_id, recording_id=rid, send_properties=False)
            if self.mode == "save":
                assert self.path is not None
                self.path.parent.mkdir(parents=True, exist_ok=True)
                rec.save(str(self.path))
            elif self.mode == "spawn":
                self._spawn(rr, rec)
            else:
                _probe_viewer(self.url or DEFAULT_VIEWER_URL)
                rec.connect_grpc(self.url)
        except TelemetryError:
            raise
        except Exception as exc:  # noqa: BLE001 - rerun raises various types; report in one line
            where = self.path if self.mode == "save" else (self.url or "viewer")
            first = (str(exc).strip().splitlines() or [type(exc).__name__])[0]
            if self.mode == "spawn":  # e.g. "Failed to find Rerun Viewer executable in PATH"
                raise ViewerUnavailable(f"the viewer did not start ({first})") from None
            raise TelemetryError(f"rerun {self.mode} to {where} failed: {first}") from None
        self._rec = rec
        self._finalizer = weakref.finalize(self, _disconnect_quietly, rec)

    def _spawn(self, rr: Any, rec: Any) -> None:
        """``rr.spawn`` a viewer, unless it cannot work here, and connect ``rec`` only once it listens.

        Raises :class:`ViewerUnavailable` (nothing connected, so no gRPC errors later) when
        :func:`spawn_unavailable_reason` says no, or when the spawned viewer does not listen on
        :data:`SPAWN_PORT` (it exited: e.g. no usable display). A viewer already listening on that port
        is used as is, as ``rr.spawn`` does (also on a headless machine: e.g. a viewer of a desktop
        reached through an SSH tunnel).
        """
        url = f"rerun+http://127.0.0.1:{SPAWN_PORT}/proxy"
        if not _port_open("127.0.0.1", SPAWN_PORT):
            reason = spawn_unavailable_reason()
            if reason is not None:
                raise ViewerUnavailable(reason)
            rr.spawn(port=SPAWN_PORT, connect=False, recording=rec)
            if not _port_open("127.0.0.1", SPAWN_PORT):
                raise ViewerUnavailable(f"the spawned viewer is not listening on port {SPAWN_PORT} (it did not start)")
        rec.connect_grpc(url)

    def written_files(self) -> tuple[Path, ...]:
        """The recording files this sink wrote: ``(path,)`` for ``save`` once the file exists (complete
        after ``finish``/``close``), ``()`` for a viewer (spawn, connect)."""
        if self.mode == "save" and self.path is not None and self.path.is_file():
            return (self.path,)
        return ()

    # ------------------------------------------------------------------ setup
    def start(self, meta: RunMeta) -> None:
        """Open the recording, log static data and the default blueprint."""
        import rerun as rr

        import pyarrow as pa  # a dependency of rerun-sdk

        self._rr = rr
        self._pa = pa
        self._offset_cache: dict[tuple[int, int], Any] = {}
        self.meta = meta
        self.prefix = meta.controller or "run"
        layout = layout_signals(meta.signal_names, meta.fdi_channels)
        self.layout = layout
        index = {n: i for i, n in enumerate(meta.signal_names)}
        self._col_names = tuple(meta.signal_names)
        self._col_index = index
        self._getter = _row_getter(self._col_names)
        cap = max(8, int(math.ceil(self.flush_every_s / max(meta.dt_s, 1e-6))) + 8)
        self._cap = cap
        self._t = np.empty(cap)
        self._buf = np.empty((cap, len(self._col_names)))
        self._n = 0
        self._last_t = -math.inf
        self._next_flush_t = self.flush_every_s

        # (entity, column indices, constant columns) per panel
        self._groups: list[tuple[str, np.ndarray, tuple[float, ...]]] = []
        p = self.prefix
        for g in layout.tracking:
            self._groups.append((f"{p}/tracking/{g.key}", self._idx(g), ()))
        for g in layout.surfaces:
            self._groups.append((f"{p}/surfaces/{g.key}", self._idx(g), ()))
        self._fdi_labels: dict[str, tuple[str, ...]] = {}
        for g in layout.fdi:
            thr = meta.thresholds.get(g.key)
            consts: tuple[float, ...] = ()
            labels = g.labels
            if thr is not None and math.isfinite(float(thr)):
                consts = (float(thr), -float(thr))
                labels = labels + ("+threshold", "-threshold")
            self._fdi_labels[g.key] = labels
            self._groups.append((f"{p}/fdi/{g.key}", self._idx(g), consts))
        for g in layout.alarms:
            self._groups.append((f"{p}/alarms/{g.key}", self._idx(g), ()))
        self._other_labels: dict[str, tuple[str, ...]] = {}
        for unit, members in _group_by_unit(layout.other).items():
            self._other_labels[unit] = members
            self._groups.append((f"{p}/signals/{unit}", np.array([index[m] for m in members]), ()))

        names = set(meta.signal_names)
        pose_names = (
            _first(names, "n_m"), _first(names, "e_m"), _first(names, "d_m"),
            _first(names, "true_phi_deg", "phi_deg"), _first(names, "true_theta_deg", "theta_deg"),
            _first(names, "true_psi_deg", "psi_deg"),
        )
        self._has_pose = all(x is not None for x in pose_names)
        self._pose_idx = np.array([index[x] for x in pose_names]) if self._has_pose else None
        self._heading_cols = [index[h] for h in HEADING_SIGNALS if h in index]
        self._heading_state: dict[int, tuple[float, float] | None] = {c: None for c in self._heading_cols}
        self._next_pose_t = 0.0
        self._next_traj_t = 0.0
        self._last_traj_pt: tuple[float, float, float] | None = None

        if self._rec is None:
            raise TelemetryError("rerun sink already finished: build one sink per run")
        self._rec.send_blueprint(self._blueprint(), make_active=True, make_default=True)
        self._scalar_desc = rr.Scalars.descriptor_scalars()
        # (descriptor, arrow type) of the pose columns, taken from rerun's own archetype once
        probe = {c.component_descriptor(): c.as_arrow_array().type
                 for c in rr.Transform3D.columns(translation=np.zeros((1, 3)), quaternion=[[0.0, 0.0, 0.0, 1.0]])}
        d_tr, d_q = rr.Transform3D.descriptor_translation(), rr.Transform3D.descriptor_quaternion()
        self._pose_types = ((d_tr, probe[d_tr]), (d_q, probe[d_q]))
        ctrls = self.controllers or (self.prefix,)
        color = _PALETTE[(ctrls.index(self.prefix) if self.prefix in ctrls else 0) % len(_PALETTE)]
        batches = {b.component_descriptor(): b.as_arrow_array()
                   for b in rr.LineStrips3D([[(0.0, 0.0, 0.0), (1.0, 1.0, 1.0)]], colors=[color]).as_component_batches()}
        d_s, d_c = rr.LineStrips3D.descriptor_strips(), rr.LineStrips3D.descriptor_colors()
        self._strip_types = ((d_s, batches[d_s].type), (d_c, batches[d_c]))
        self._log_static()
        self._started = True

    def _offsets(self, n: int, k: int) -> Any:
        """Arrow int32 offsets ``0, k, 2k, .., nk`` (cached: n is the same for every full batch)."""
        key = (n, k)
        off = self._offset_cache.get(key)
        if off is None:
            off = self._offset_cache[key] = self._pa.array(np.arange(0, n * k + 1, k, dtype=np.int32))
        return off

    def _fixed_lists(self, values: np.ndarray, arrow_type: Any) -> Any:
        """One fixed-size float32 vector per row as ``arrow_type`` (list<fixed_size_list<float32>[k]>),
        the array ``rr.Transform3D.columns`` builds, made directly (~7x cheaper)."""
        pa = self._pa
        n = values.shape[0]
        fsl = pa.FixedSizeListArray.from_arrays(
            pa.array(np.ascontiguousarray(values, dtype=np.float32).ravel()), type=arrow_type.value_type)
        return pa.ListArray.from_arrays(self._offsets(n, 1), fsl, type=arrow_type)

    def _strip_columns(self, pts: Sequence[tuple[float, float, float]]) -> list[Any]:
        """One row holding one line strip through ``pts`` in this run's colour: the columns of
        ``rr.LineStrips3D([pts], colors=[color])`` (what ``rr.log`` would send), made directly."""
        pa = self._pa
        (d_s, ty_s), (d_c, colors) = self._strip_types
        fsl = pa.FixedSizeListArray.from_arrays(pa.array(np.asarray(pts, dtype=np.float32).ravel()),
                                                type=ty_s.value_type)
        strip = pa.ListArray.from_arrays(pa.array([0, len(pts)], type=pa.int32()), fsl, type=ty_s)
        one = pa.array([0, 1], type=pa.int32())
        return [_ArrowColumn(d_s, pa.ListArray.from_arrays(one, strip)),
                _ArrowColumn(d_c, pa.ListArray.from_arrays(one, colors))]

    def _idx(self, g: SeriesGroup) -> np.ndarray:
        return np.array([self._col_index[s] for s in g.signals])

    def _blueprint(self) -> Any:
        import rerun.blueprint as rrb

        ctrls = self.controllers or (self.prefix,)
        if self.prefix not in ctrls:
            ctrls = ctrls + (self.prefix,)
        lay = self.layout

        def ts(kind: str, g: SeriesGroup, title: str) -> Any:
            return rrb.TimeSeriesView(
                origin="/", contents=[f"+ /{c}/{kind}/{g.key}" for c in ctrls], name=title
            )

        def grid(views: list[Any], name: str) -> Any:
            return rrb.Grid(*views, name=name) if views else rrb.TextDocumentView(name=name, contents=[])

        show = {"dps": "deg/s", "mps": "m/s", "radps": "rad/s"}
        tracking = [ts("tracking", g, f"{g.key} command vs response ({show.get(g.unit, g.unit)})")
                    for g in lay.tracking]
        surfaces = [ts("surfaces", g, f"{g.key} command vs position (deg)") for g in lay.surfaces]
        fdi = [ts("fdi", g, f"{g.key} fault: injected vs estimate ({show.get(g.unit, g.unit)})") for g in lay.fdi]
        fdi += [ts("alarms", g, f"{g.key} alarm / failed") for g in lay.alarms]
        unbounded = rrb.VisibleTimeRange(
            TIMELINE, start=rrb.TimeRangeBoundary.infinite(), end=rrb.TimeRangeBoundary.cursor_relative()
        )
        world = rrb.Spatial3DView(origin="world", name="NED world", time_ranges=[unbounded])
        events = rrb.TextLogView(origin="/", contents=[f"+ /{c}/events" for c in ctrls], name="events")
        return rrb.Blueprint(
            rrb.Horizontal(
                rrb.Vertical(world, events, row_shares=[3, 1]),
                rrb.Tabs(
                    grid(tracking, "commands vs response"),
                    grid(fdi, "faults vs estimates"),
                    grid(surfaces, "surfaces"),
                ),
                column_shares=[2, 3],
            ),
            collapse_panels=False,
        )

    def _log_static(self) -> None:
        rr, rec, p = self._rr, self._rec, self.prefix
        ctrls = self.controllers or (p,)
        color = _PALETTE[(ctrls.index(p) if p in ctrls else 0) % len(_PALETTE)]
        self._color = color
        rec.set_time(TIMELINE, duration=0.0)
        rec.log("world", rr.ViewCoordinates.RIGHT_HAND_Z_DOWN, static=True)
        verts, tris = aircraft_mesh()
        rec.log(
            f"world/{p}/aircraft/shape",
            rr.Mesh3D(vertex_positions=verts * self.shape_scale, triangle_indices=tris,
                      albedo_factor=[*color, 255]),
            static=True,
        )
        for entity, idx, consts in self._groups:
            kind, key = entity.split("/")[1], entity.split("/")[-1]
            if kind == "fdi":
                labels = list(self._fdi_labels[key])
            elif kind == "signals":
                labels = list(self._other_labels[key])
            else:
                g = next(g for g in getattr(self.layout, kind) if g.key == key)
                labels = list(g.labels)
            rec.log(entity, rr.SeriesLines(names=[f"{p}: {lab}" for lab in labels]), static=True)
        rec.log(f"{p}/events", rr.TextLog(
            f"run {self.meta.scenario_name!r}, controller {p}, plant {self.meta.plant}", level="INFO"))

    # ------------------------------------------------------------------ per step
    def step(self, t_s: float, values: Mapping[str, float]) -> None:
        """Copy one step record into the batch; send the batch every ``flush_every_s``."""
        try:
            vals = self._getter(values)
        except KeyError:  # a name missing from this record: NaN for it
            vals = [values.get(k, math.nan) for k in self._col_names]
        self.step_row(t_s, vals)

    def step_row(self, t_s: float, values: Sequence[float]) -> None:
        """:meth:`step` with the values in ``RunMeta.signal_names`` order (copied; the runner reuses it).

        The per-step work is a row copy and a time test: poses and trajectory points are picked from
        the batch when it is sent (:meth:`_flush`), by the same schedule.
        """
        n = self._n
        if n == self._cap:
            self._flush()
            n = 0
        self._last_t = t_s
        self._t[n] = t_s
        self._buf[n] = values
        self._n = n + 1
        if t_s >= self._next_flush_t - _EPS_S:
            self._flush()
            self._next_flush_t = t_s + self.flush_every_s

    def step_block(self, t_s: np.ndarray, rows: np.ndarray) -> None:
        """k consecutive steps at once (``t_s`` (k,), ``rows`` (k, n_signals) in signal order; copied).

        Gives the same recording as :meth:`step_row` on each row in turn: the block is cut where
        per-step delivery would send the batch (every ``flush_every_s`` of simulated time, or when the
        batch is full), so entity paths, sample counts, values and the trajectory's segments are equal.
        The cost is two array copies per block instead of a row copy per step.
        """
        if not self._started or self._rec is None:
            raise TelemetryError("rerun sink: step_block before start or after finish")
        t, rows = check_block(t_s, rows, self._buf.shape[1], self._last_t)
        k = t.shape[0]
        if k == 0:
            return
        self._last_t = float(t[-1])
        i = 0
        while i < k:
            n = self._n
            if n == self._cap:
                self._flush()
                n = 0
            end = min(k, i + self._cap - n)
            due = self._next_flush_t - _EPS_S
            flush = bool(t[end - 1] >= due)
            if flush:  # the first step of [i, end) at which step_row would send the batch
                end = i + int(t[i:end].searchsorted(due, side="left")) + 1
            m = end - i
            self._t[n:n + m] = t[i:end]
            self._buf[n:n + m] = rows[i:end]
            self._n = n + m
            if flush:
                self._flush()
                self._next_flush_t = float(t[end - 1]) + self.flush_every_s
            i = end

    def _flush(self) -> None:
        """Send the batch: one ``send_columns`` per panel, the decimated poses, a trajectory segment."""
        n = self._n
        rr, rec = self._rr, self._rec
        if n:
            t = self._t[:n].copy()
            tcol = [rr.TimeColumn(TIMELINE, duration=t)]
            data = self._buf[:n]
            for c in self._heading_cols:  # unwrapped in place (the pose's quaternion is the same)
                data[:, c], self._heading_state[c] = _unwrap_deg(data[:, c], self._heading_state[c])
            desc, pa = self._scalar_desc, self._pa
            for entity, idx, consts in self._groups:
                if consts:
                    block = np.empty((n, len(idx) + len(consts)))
                    block[:, :len(idx)] = data[:, idx]
                    block[:, len(idx):] = consts
                else:
                    block = data[:, idx]  # a C-contiguous copy
                # one multi-series row per step: the flat float64 Scalars partitioned k values per row
                # (the arrow list array rr.ComponentColumn(desc, ScalarBatch, lengths=...) builds, made
                # directly: that path costs ~3x more per call)
                col = _ArrowColumn(desc, pa.ListArray.from_arrays(self._offsets(n, block.shape[1]),
                                                                  pa.array(block.ravel())))
                rec.send_columns(entity, indexes=tcol, columns=[col])
            if self._has_pose:
                self._send_pose(t, data)
            self.rows_logged += n
            self._n = 0
        self.flushes += 1

    def _send_pose(self, t: np.ndarray, data: np.ndarray) -> None:
        """Aircraft pose at ``pose_rate_hz`` and a trajectory segment at ``trajectory_rate_hz`` from the
        batch (``t`` (n,), ``data`` (n, n_signals)); the schedules carry over from batch to batch."""
        rr, rec = self._rr, self._rec
        tl = t.tolist()
        picks, self._next_pose_t = schedule_picks(tl, self._next_pose_t, self.pose_dt_s, _EPS_S)
        if picks:
            rows = data[picks][:, self._pose_idx]
            q = euler_to_quaternion_xyzw(*np.deg2rad(rows[:, 3:6]).T)
            ok = np.all(np.isfinite(rows), axis=1)
            if ok.any():
                (d_tr, ty_tr), (d_q, ty_q) = self._pose_types
                rec.send_columns(
                    f"world/{self.prefix}/aircraft",
                    indexes=[rr.TimeColumn(TIMELINE, duration=t[picks][ok])],
                    columns=[_ArrowColumn(d_tr, self._fixed_lists(rows[ok, :3], ty_tr)),
                             _ArrowColumn(d_q, self._fixed_lists(q[ok], ty_q))],
                )
        picks, self._next_traj_t = schedule_picks(tl, self._next_traj_t, self.traj_dt_s, _EPS_S)
        if picks:
            new = [tuple(p) for p in data[picks][:, self._pose_idx[:3]].tolist()]
            pts = ([self._last_traj_pt] if self._last_traj_pt is not None else []) + new
            pts = [pt for pt in pts if all(math.isfinite(c) for c in pt)]
            if len(pts) >= 2:
                rec.send_columns(f"world/{self.prefix}/trajectory",
                                 indexes=[rr.TimeColumn(TIMELINE, duration=[tl[-1]])],
                                 columns=self._strip_columns(pts))
            self._last_traj_pt = new[-1]

    def event(self, event: Event) -> None:
        """Log an event as a TextLog line at its simulated time."""
        rr, rec = self._rr, self._rec
        if rec is None:
            return
        rec.set_time(TIMELINE, duration=float(event.t_s))
        chan = f"[{event.channel}] " if event.channel else ""
        rec.log(f"{self.prefix}/events",
                rr.TextLog(f"{event.kind}: {chan}{event.text}", level=_LEVELS.get(event.severity, "INFO")))

    def finish(self, result: RunResult) -> None:
        """Send what is buffered, log the run status, flush and close the recording."""
        rr, rec = self._rr, self._rec
        if rec is None:
            return
        if self._started:
            self._flush()
            rec.set_time(TIMELINE, duration=float(result.sim_time_s))
            level = "INFO" if result.status == "ok" else "ERROR"
            rec.log(f"{self.prefix}/events",
                    rr.TextLog(f"run finished: {result.status} at {result.sim_time_s:.2f} s {result.message}".strip(),
                               level=level))
        self.close()

    def close(self) -> None:
        """Send buffered steps, flush and detach the recording (idempotent). Call it when a run raised
        and ``finish`` never came; garbage collection only detaches (steps not yet flushed are lost)."""
        rec = self._rec
        if rec is None:
            return
        try:
            if self._started and self._n:
                self._flush()
            rec.flush(timeout_sec=10.0 if self.mode == "save" else 2.0)
        except Exception as exc:  # noqa: BLE001 - a viewer that went away must not fail the run
            where = self.path if self.mode == "save" else (self.url or "the viewer")
            _log.warning("rerun: not all data reached %s (%s)", where, (str(exc).splitlines() or [""])[0])
        finally:
            self._rec = None
            self._finalizer()
