"""``results.json`` and the time-series CSV of a run directory.

Layout of a run directory::

    results.json                  schema_version, scenario (name, path, sha256, plant, ...), status,
                                  controllers.<name> (status, sim time, metrics, detections, events),
                                  run_info (UTC start, wall times: the only part that differs between
                                  two runs of the same scenario and seed)
    timeseries_<controller>.csv   time_s then one column per signal, unit in the column name
    *.png                         plots (see :mod:`aftc_flight.results.plots`)

``schema/results.schema.json`` (JSON Schema 2020-12) describes ``results.json``; tests validate the files
the CLI writes for every plant against it.
"""

from __future__ import annotations

import json
import math
import os
from pathlib import Path
from typing import Any, Iterable, Mapping

import numpy as np

from aftc_flight.runtime import RunResult

__all__ = [
    "RESULTS_SCHEMA_VERSION",
    "RESULTS_FILE",
    "json_ready",
    "timeseries_name",
    "write_timeseries_csv",
    "read_timeseries_csv",
    "controller_entry",
    "detection_records",
    "results_document",
    "write_results_json",
    "comparable_part",
]

#: Version of the results.json layout; bump on any incompatible change.
RESULTS_SCHEMA_VERSION = "1.0"
RESULTS_FILE = "results.json"


def json_ready(value: Any) -> Any:
    """Copy ``value`` into JSON types: numpy scalars/arrays to Python, NaN/Inf to ``None``, tuples to lists."""
    if isinstance(value, Mapping):
        return {str(k): json_ready(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [json_ready(v) for v in value]
    if isinstance(value, np.ndarray):
        return [json_ready(v) for v in value.tolist()]
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    if isinstance(value, (int, np.integer)):
        return int(value)
    if isinstance(value, (float, np.floating)):
        f = float(value)
        return f if math.isfinite(f) else None
    if value is None or isinstance(value, str):
        return value
    return str(value)


def timeseries_name(controller: str) -> str:
    """File name of one controller's time series."""
    return f"timeseries_{controller}.csv"


def write_timeseries_csv(path: str | os.PathLike[str], result: RunResult, decimation: int = 1) -> int:
    """Write ``time_s`` and every signal as CSV (17 significant digits, so re-reading is exact).

    Parameters
    ----------
    path : path-like
        Output file; written to ``path.tmp`` first and renamed, so a reader never sees half a file.
    result : RunResult
        The run.
    decimation : int
        Keep every n-th row (the last row is always kept).

    Returns
    -------
    int
        Number of data rows written.
    """
    names = list(result.signals)
    n = len(result.time_s)
    idx = np.arange(0, n, max(1, int(decimation)))
    if n and idx[-1] != n - 1:
        idx = np.append(idx, n - 1)
    cols = [np.asarray(result.time_s, dtype=float)[idx]]
    cols += [np.asarray(result.signals[k], dtype=float)[idx] for k in names]
    table = np.column_stack(cols) if cols[0].size else np.empty((0, len(names) + 1))
    tmp = Path(f"{os.fspath(path)}.tmp")
    with open(tmp, "w", encoding="utf-8", newline="") as fh:
        fh.write(",".join(["time_s"] + names) + "\n")
        if table.size:
            np.savetxt(fh, table, fmt="%.17g", delimiter=",")
    os.replace(tmp, path)
    return int(table.shape[0])


def read_timeseries_csv(path: str | os.PathLike[str]) -> dict[str, np.ndarray]:
    """Read a time-series CSV back into ``{column: array}``."""
    with open(path, encoding="utf-8") as fh:
        header = fh.readline().strip().split(",")
        data = np.loadtxt(fh, delimiter=",", ndmin=2)
    if data.size == 0:
        return {h: np.empty(0) for h in header}
    return {h: data[:, i] for i, h in enumerate(header)}


def detection_records(metrics: Mapping[str, Any]) -> list[dict[str, Any]]:
    """Per-fault detection records from a runner's metrics, in one form whatever the plant.

    Accepts ``detections`` as a list of records (contract form) or ``detection`` as ``{channel: record}``;
    adds the channel's estimate RMSE (``estimate_rmse_<unit>`` or ``detection_rmse`` mappings), the delay
    from the fault's onset (``detection_delay_from_onset_s``, or its older name ``detection_delay_s``:
    ``{channel: [delays]}``, first one) as ``detection_delay_from_onset_s`` and ``delay_s`` when a
    record has none, the
    isolation verdict (``isolation.correct`` or ``isolation_correct``) and a record with
    ``detected: false`` for each of ``missed_detections`` (channel names, ``{"channel", "onset_s"}``
    mappings or ``(channel, onset_s)`` pairs; an entry without a channel name is ignored).

    Returns
    -------
    list of dict
        ``channel, detected, onset_s, detection_s, detection_delay_from_onset_s, delay_s (the same
        number), estimate_rmse[_unit], isolation_correct``, and the YF-22's ``threshold_crossing_s``,
        ``detection_delay_from_threshold_s``, ``already_alarmed`` (:mod:`aftc_flight.flight.metrics`)
        (keys present when the runner gave them).
    """
    raw = metrics.get("detections")
    records: list[dict[str, Any]] = []
    if isinstance(raw, list):
        records = [dict(r) for r in raw if isinstance(r, Mapping)]
    elif isinstance(metrics.get("detection"), Mapping):
        records = [{"channel": ch, **dict(r)} for ch, r in metrics["detection"].items() if isinstance(r, Mapping)]
    for r in records:
        r.setdefault("detected", r.get("detection_s") is not None)
    for missed in metrics.get("missed_detections") or []:
        ch, onset = _missed_channel(missed)
        if ch is not None and not any(r.get("channel") == ch for r in records):
            records.append({"channel": ch, "detected": False} if onset is None
                           else {"channel": ch, "onset_s": onset, "detected": False})
    rmse_maps = {k: v for k, v in metrics.items()
                 if isinstance(v, Mapping) and (k.startswith("estimate_rmse") or k == "detection_rmse")}
    isolation = metrics.get("isolation")
    correct = isolation.get("correct") if isinstance(isolation, Mapping) else metrics.get("isolation_correct")
    for r in records:
        ch = r.get("channel")
        for key, per in rmse_maps.items():
            unit = key[len("estimate_rmse"):] if key.startswith("estimate_rmse") else ""
            value = per.get(ch)
            if value is None:  # LFC keys carry the unit: {"x3_pu": ...}
                value = next((v for k, v in per.items() if k.startswith(f"{ch}_")), None)
                unit = unit or next((k[len(ch):] for k in per if k.startswith(f"{ch}_")), "")
            if value is not None:
                r.setdefault(f"estimate_rmse{unit}", value)
        delays = metrics.get("detection_delay_from_onset_s", metrics.get("detection_delay_s"))
        if isinstance(delays, Mapping) and "detection_delay_from_onset_s" not in r and r.get("detected"):
            d = delays.get(ch)
            d = d[0] if isinstance(d, list) and d else d
            if isinstance(d, (int, float)):
                r["detection_delay_from_onset_s"] = d
                r.setdefault("delay_s", d)
        if correct is not None:
            r.setdefault("isolation_correct", bool(correct))
    return records


def _missed_channel(missed: Any) -> tuple[str | None, Any]:
    """``(channel, onset_s or None)`` of one ``missed_detections`` entry: a channel name (results-file
    form), a ``{"channel", "onset_s"}`` mapping, or a ``(channel, onset_s)`` pair such as the core's
    :class:`~aftc_flight.core.metrics.MissedDetection` (a list once through :func:`json_ready`)."""
    if isinstance(missed, str):
        return missed, None
    if isinstance(missed, Mapping):
        ch = missed.get("channel")
        return (str(ch) if ch is not None else None), missed.get("onset_s")
    if isinstance(missed, (list, tuple)) and missed and isinstance(missed[0], str):
        return missed[0], missed[1] if len(missed) > 1 else None
    return None, None


def controller_entry(result: RunResult, timeseries_file: str | None, rows_written: int,
                     meta: Any | None = None, faults: Iterable[Mapping[str, Any]] = ()) -> dict[str, Any]:
    """The deterministic part of one controller's record in ``results.json``.

    ``meta`` (the run's :class:`aftc_flight.runtime.RunMeta`, when a sink saw it) adds the FDI channels
    and their thresholds (signal units), so plots can be redrawn from the files alone. ``faults``: every
    fault that acted on this run, the scenario's (``"source": "scenario"``) and those injected at run
    time (``"source": "mavlink"``, with their start and clear times), so the file describes the run.
    """
    metrics = json_ready(result.metrics or {})
    entry: dict[str, Any] = {
        "fdi_channels": list(getattr(meta, "fdi_channels", ()) or ()),
        "thresholds": json_ready(dict(getattr(meta, "thresholds", {}) or {})),
        "status": result.status,
        "status_time_s": json_ready(result.status_time_s),
        "message": result.message,
        "sim_time_s": json_ready(result.sim_time_s),
        "steps": int(len(result.time_s)),
        "metrics": metrics,
        "detections": detection_records(metrics) if isinstance(metrics, dict) else [],
        "false_alarms": metrics.get("false_alarms") if isinstance(metrics, dict) else None,
        "faults": [json_ready(dict(f)) for f in faults],
        "events": [
            {"t_s": json_ready(e.t_s), "kind": e.kind, "channel": e.channel, "severity": e.severity, "text": e.text}
            for e in result.events
        ],
        "timeseries": timeseries_file,
        "timeseries_rows": rows_written,
    }
    return entry


def results_document(
    *,
    scenario_info: Mapping[str, Any],
    entries: Mapping[str, Mapping[str, Any]],
    not_run: Iterable[str] = (),
    run_info: Mapping[str, Any],
    status: str,
    tool_version: str = "unknown",
    worst_controller_status: str | None = None,
) -> dict[str, Any]:
    """Assemble ``results.json`` (``run_info`` holds everything that changes between identical runs).

    ``status`` is the command's outcome (what its exit code says); ``worst_controller_status`` the worst
    of the controllers' own statuses (``ok`` / ``diverged`` / ``crashed`` / ``error`` / ``interrupted``),
    so a comparison in which a baseline lost control is ``ok`` with ``diverged`` beside it.
    """
    return {
        "schema_version": RESULTS_SCHEMA_VERSION,
        "tool": {"name": "aftc-flight", "version": tool_version},
        "status": status,
        "worst_controller_status": worst_controller_status or status,
        "scenario": json_ready(dict(scenario_info)),
        "controllers": {k: dict(v) for k, v in entries.items()},
        "not_run": list(not_run),
        "run_info": json_ready(dict(run_info)),
    }


def write_results_json(out_dir: str | os.PathLike[str], document: Mapping[str, Any]) -> Path:
    """Write ``results.json`` atomically (temp file then rename); keys in insertion order, 2-space indent."""
    path = Path(out_dir) / RESULTS_FILE
    tmp = path.with_suffix(".json.tmp")
    text = json.dumps(json_ready(document), indent=2, allow_nan=False) + "\n"
    tmp.write_text(text, encoding="utf-8")
    os.replace(tmp, path)
    return path


def comparable_part(document: Mapping[str, Any]) -> dict[str, Any]:
    """``results.json`` without ``run_info``: equal for the same scenario and seed."""
    return {k: v for k, v in document.items() if k != "run_info"}
