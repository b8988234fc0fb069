"""Monte-Carlo campaigns: every scenario × seed × controller, in parallel with Dask, aggregated.

``aftc-flight campaign`` (in :mod:`aftc_flight.cli`) builds the run list, executes :func:`run_one` for each
item through ``dask.delayed`` (``scheduler="processes"`` with ``num_workers=W``; ``W = 1`` runs them one
after the other in-process with the synchronous scheduler) and writes ``campaign.json``.

Each run goes through ``load_runner(plant).run(...)`` exactly as ``compare`` does, with the scenario's seed
replaced by the campaign seed. A worker returns only the run's record (status, metrics, fault-free time),
never the time series (``keep_timeseries`` writes it as CSV in the worker instead).

Aggregation (pure functions, over the runs whose status is ``ok``; diverged, crashed, error, interrupted
and not-run runs are counted, never averaged):

- :func:`summary_stats`: n, mean, sample std (ddof = 1; None for n < 2), min, max, 95th percentile
  (numpy linear interpolation) of finite values;
- :func:`fault_records`: per-fault detection records of a run (``fault_detections`` when the runner gives
  them, else :func:`aftc_flight.results.detection_records`);
- detection rate = detected faults / faults, delay statistics over the detected faults;
- false alarms: total count, and per hour = total / total fault-free time; a run's fault-free time is the
  runner's ``false_alarms.fault_free_s`` when it reports one (its own definition, summed over its
  channels), else the simulated time during which no scenario fault is active (:func:`fault_free_time_s`).

Results do not depend on the worker count: runs are stored in the fixed order scenario, seed, controller,
and wall times only under ``run_info``.
"""

from __future__ import annotations

import math
import os
import signal
import time
from dataclasses import dataclass
from typing import Any, Callable, Iterable, Mapping, Sequence

import numpy as np

from aftc_flight.runtime import (
    STATUS_CRASHED,
    STATUS_DIVERGED,
    STATUS_ERROR,
    STATUS_INTERRUPTED,
    STATUS_OK,
)

__all__ = [
    "CAMPAIGN_SCHEMA_VERSION", "CAMPAIGN_FILE", "STATUS_NOT_RUN", "RunSpec", "run_one", "run_campaign",
    "summary_stats", "fault_records", "fault_free_time_s", "aggregate_runs", "aggregate_campaign",
    "campaign_document", "comparable_campaign", "campaign_tables", "print_campaign",
]

#: Version of the campaign.json layout; bump on any incompatible change.
CAMPAIGN_SCHEMA_VERSION = "1.0"
CAMPAIGN_FILE = "campaign.json"
#: status of a run that the campaign never started (stopped by Ctrl-C / SIGTERM first)
STATUS_NOT_RUN = "not_run"
COUNTED_STATUSES = (STATUS_OK, STATUS_DIVERGED, STATUS_CRASHED, STATUS_ERROR, STATUS_INTERRUPTED, STATUS_NOT_RUN)


# ------------------------------------------------------------------------------------------ pure parts


def summary_stats(values: Iterable[Any]) -> dict[str, Any]:
    """Statistics of the finite numbers in ``values`` (None, NaN, Inf are left out).

    Returns
    -------
    dict
        ``n, mean, std, min, max, p95``; every figure None when ``n == 0``, ``std`` None when ``n < 2``
        (sample standard deviation, ddof = 1); ``p95`` by numpy's linear interpolation.
    """
    xs = np.array([float(v) for v in values if isinstance(v, (int, float)) and not isinstance(v, bool)
                   and math.isfinite(float(v))], dtype=float)
    n = int(xs.size)
    if n == 0:
        return {"n": 0, "mean": None, "std": None, "min": None, "max": None, "p95": None}
    return {"n": n, "mean": float(np.mean(xs)), "std": float(np.std(xs, ddof=1)) if n > 1 else None,
            "min": float(np.min(xs)), "max": float(np.max(xs)), "p95": float(np.percentile(xs, 95.0))}


def fault_records(metrics: Mapping[str, Any]) -> list[dict[str, Any]]:
    """One record per injected fault (``channel, detected, delay_s``...) from a run's metrics.

    ``fault_detections`` (the PEMFC/LFC runners: faults matched to alarms) when present, else the
    results module's :func:`~aftc_flight.results.detection_records` (the YF-22 runner's ``detection``
    per faulted channel plus ``missed_detections``).
    """
    raw = metrics.get("fault_detections")
    if isinstance(raw, list):
        return [dict(r) for r in raw if isinstance(r, Mapping)]
    from aftc_flight.results import detection_records

    return detection_records(metrics)


def fault_free_time_s(intervals: Iterable[tuple[float, float]], duration_s: float) -> float:
    """Length of ``[0, duration_s]`` not covered by any ``(start_s, end_s)`` interval (``end_s`` may be inf)."""
    merged: list[list[float]] = []
    for a, b in sorted((max(0.0, float(a)), min(float(duration_s), float(b))) for a, b in intervals):
        if b <= a:
            continue
        if merged and a <= merged[-1][1]:
            merged[-1][1] = max(merged[-1][1], b)
        else:
            merged.append([a, b])
    return max(0.0, float(duration_s) - sum(b - a for a, b in merged))


def _scenario_fault_intervals(scenario: Any) -> list[tuple[float, float]]:
    return [(f.shape.first_start_s(), f.shape.last_end_s()) for f in scenario.faults]


def aggregate_runs(runs: Sequence[Mapping[str, Any]]) -> dict[str, Any]:
    """Aggregate the run records of one scenario × controller (see the module docstring for the rules)."""
    counts = {s: sum(1 for r in runs if r.get("status") == s) for s in COUNTED_STATUSES}
    ok = [r for r in runs if r.get("status") == STATUS_OK]
    signals: list[str] = []
    for r in ok:
        for k in ((r.get("metrics") or {}).get("tracking_rmse") or {}):
            if k not in signals:
                signals.append(k)
    rmse = {k: summary_stats(((r.get("metrics") or {}).get("tracking_rmse") or {}).get(k) for r in ok)
            for k in signals}
    faults = [rec for r in ok for rec in fault_records(r.get("metrics") or {})]
    detected = [rec for rec in faults if rec.get("detected")]
    delays = summary_stats(rec.get("delay_s") for rec in detected)
    fa_runs = [r for r in ok if isinstance((r.get("metrics") or {}).get("false_alarms"), Mapping)]
    fa_total = sum(int(r["metrics"]["false_alarms"].get("count") or 0) for r in fa_runs)
    free_s = sum(float(r.get("fault_free_s") or 0.0) for r in fa_runs)
    return {
        "runs": len(runs),
        "status_counts": counts,
        "diverged_or_crashed": counts[STATUS_DIVERGED] + counts[STATUS_CRASHED],
        "tracking_rmse": rmse,
        "detection": {
            "faults": len(faults),
            "detected": len(detected),
            "rate": len(detected) / len(faults) if faults else None,
            "delay_s": {"n": delays["n"], "mean": delays["mean"], "p95": delays["p95"], "max": delays["max"]},
        },
        "false_alarms": {
            "runs": len(fa_runs),
            "total": fa_total if fa_runs else None,
            "fault_free_s": free_s if fa_runs else None,
            "per_hour": fa_total / (free_s / 3600.0) if fa_runs and free_s > 0 else None,
        },
    }


def aggregate_campaign(runs: Sequence[Mapping[str, Any]], groups: Sequence[tuple[str, str]]) -> list[dict[str, Any]]:
    """One aggregate per ``(scenario, controller)`` in ``groups`` order."""
    return [{"scenario": s, "controller": c,
             **aggregate_runs([r for r in runs if r.get("scenario") == s and r.get("controller") == c])}
            for s, c in groups]


DEFINITIONS = {
    "statistics": "over the runs with status ok; std is the sample std (ddof=1), p95 numpy's linear "
                  "interpolation; diverged/crashed/error/interrupted/not_run runs are counted only",
    "detection_rate": "detected faults / injected faults over the ok runs (the runner's per-fault records)",
    "false_alarms_per_hour": "total false alarms / total fault-free time; a run's fault-free time is the "
                             "runner's false_alarms.fault_free_s if it gives one (fault_free_basis runner), "
                             "else the simulated time with no scenario fault active (basis scenario)",
}


def campaign_document(*, scenarios: Sequence[Mapping[str, Any]], seeds: Sequence[int],
                      controllers: Sequence[str] | None, runs: Sequence[Mapping[str, Any]],
                      groups: Sequence[tuple[str, str]], status: str, run_info: Mapping[str, Any],
                      tool_version: str = "unknown") -> dict[str, Any]:
    """Assemble ``campaign.json``; everything that depends on the machine or worker count is in ``run_info``."""
    from aftc_flight.results import json_ready

    return json_ready({
        "schema_version": CAMPAIGN_SCHEMA_VERSION,
        "kind": "campaign",
        "tool": {"name": "aftc-flight", "version": tool_version},
        "status": status,
        "scenarios": list(scenarios),
        "seeds": list(seeds),
        "controllers": list(controllers) if controllers is not None else None,
        "definitions": DEFINITIONS,
        "aggregates": aggregate_campaign(runs, groups),
        "runs": list(runs),
        "run_info": dict(run_info),
    })


def comparable_campaign(document: Mapping[str, Any]) -> dict[str, Any]:
    """``campaign.json`` without ``run_info``: equal whatever the worker count."""
    return {k: v for k, v in document.items() if k != "run_info"}


# ------------------------------------------------------------------------------------------ one run


@dataclass(frozen=True)
class RunSpec:
    """One item of a campaign (picklable: it travels to a worker process)."""

    index: int
    scenario: Any  # the validated scenario model (duration already truncated if asked)
    seed: int
    controller: str
    stop_path: str  # the run stops (or is skipped) once this file exists
    timeseries_path: str | None = None  # write the time series CSV here (in the worker)
    timeseries_rel: str | None = None  # that path relative to the campaign directory (for the record)
    engine: str = "auto"  # "auto" (the runner's default), "compiled" or "python"


class _StopFile:
    """``should_stop`` for the runner: the stop file exists (checked at most every 50 ms)."""

    def __init__(self, path: str) -> None:
        self.path = path
        self._next = 0.0
        self._set = False

    def __call__(self) -> bool:
        if not self._set:
            now = time.monotonic()
            if now >= self._next:
                self._next = now + 0.05
                self._set = os.path.exists(self.path)
        return self._set


def _record(spec: RunSpec, status: str, message: str = "", **more: Any) -> dict[str, Any]:
    sc = spec.scenario
    rec = {"index": spec.index, "scenario": sc.name, "seed": spec.seed, "controller": spec.controller,
           "status": status, "status_time_s": None, "message": message, "sim_time_s": None, "steps": 0,
           "fault_free_s": None, "fault_free_basis": None, "metrics": {}, "timeseries": None}
    rec.update(more)
    return rec


def run_one(spec: RunSpec) -> dict[str, Any]:
    """Fly one scenario × seed × controller through the plant's runner; return its record (no time series).

    Never raises for a run that goes wrong: a runner exception is status ``error`` with its message, a
    stop request before the start gives ``not_run``, one during the run ``interrupted``. The record's
    ``wall_time_s`` is moved to ``run_info`` by the caller.
    """
    from aftc_flight import plants
    from aftc_flight.results import json_ready, write_timeseries_csv

    stop = _StopFile(spec.stop_path)
    if stop():
        return _record(spec, STATUS_NOT_RUN, "campaign stopped before this run", wall_time_s=0.0)
    sc = spec.scenario
    if sc.seed != spec.seed:
        sc = sc.model_copy(update={"seed": spec.seed})
    t0 = time.perf_counter()
    try:
        runner = plants.load_runner(sc.plant)
        result = runner.run(sc, spec.controller, seed=spec.seed, sinks=(), should_stop=stop, progress=None,
                            **({} if spec.engine == "auto" else {"engine": spec.engine}))
    except KeyboardInterrupt:  # a second signal in the synchronous (W = 1) mode
        return _record(spec, STATUS_INTERRUPTED, "interrupted (second signal)",
                       wall_time_s=round(time.perf_counter() - t0, 3))
    except Exception as exc:  # a bug in a plant or controller: counted, the campaign goes on
        # stopped within its first steps, a runner may fail on an empty record: that run was interrupted
        status = STATUS_INTERRUPTED if stop() else STATUS_ERROR
        return _record(spec, status, f"runner raised {type(exc).__name__}: {exc}",
                       wall_time_s=round(time.perf_counter() - t0, 3))
    wall = time.perf_counter() - t0
    status, message, status_t = result.status, result.message, result.status_time_s
    complete = result.sim_time_s >= sc.duration_s - 1.5 * sc.dt_s
    if stop() and status == STATUS_OK and not complete:
        status, message, status_t = STATUS_INTERRUPTED, "campaign stopped", result.sim_time_s
    metrics = json_ready(result.metrics or {})
    fa = metrics.get("false_alarms") if isinstance(metrics, dict) else None
    if isinstance(fa, dict) and isinstance(fa.get("fault_free_s"), (int, float)):
        free_s, basis = float(fa["fault_free_s"]), "runner"
    else:
        free_s, basis = fault_free_time_s(_scenario_fault_intervals(sc), result.sim_time_s), "scenario"
    ts = None
    if spec.timeseries_path is not None:
        os.makedirs(os.path.dirname(spec.timeseries_path), exist_ok=True)
        write_timeseries_csv(spec.timeseries_path, result, sc.outputs.decimation)
        ts = spec.timeseries_rel
    return _record(spec, status, message, status_time_s=json_ready(status_t),
                   sim_time_s=json_ready(result.sim_time_s), steps=int(len(result.time_s)), fault_free_s=free_s,
                   fault_free_basis=basis, metrics=metrics, timeseries=ts, wall_time_s=round(wall, 3),
                   engine=getattr(result, "engine", "python"))


def _worker_init() -> None:
    """Worker processes leave SIGINT/SIGTERM to the main process (which stops them through the stop file)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_IGN)


def run_campaign(specs: Sequence[RunSpec], workers: int,
                 on_result: Callable[[dict[str, Any]], None]) -> None:
    """Execute every spec with Dask, calling ``on_result(record)`` in the main process as each finishes.

    ``workers == 1``: synchronous scheduler (in-process, in order); otherwise the processes scheduler with
    ``num_workers=workers`` (one run per task chunk). A KeyboardInterrupt raised in the main process
    propagates; the records already passed to ``on_result`` are the caller's.
    """
    import dask
    from dask.callbacks import Callback

    # Dask runs tasks of equal priority in descending key order: keys that descend with the index make
    # W = 1 fly the list in order (only the order of execution; the results do not depend on it).
    n = len(specs)
    tasks = [dask.delayed(run_one, pure=False)(s, dask_key_name=f"campaign-run-{n - 1 - s.index:07d}")
             for s in specs]

    def posttask(key: Any, result: Any, dsk: Any, state: Any, worker_id: Any) -> None:
        if isinstance(key, str) and key.startswith("campaign-run-") and isinstance(result, dict):
            on_result(result)

    with Callback(posttask=posttask):
        if workers == 1:
            dask.compute(*tasks, scheduler="synchronous")
        else:
            dask.compute(*tasks, scheduler="processes", num_workers=workers, chunksize=1,
                         initializer=_worker_init)


# ------------------------------------------------------------------------------------------ table


def _fmt(value: Any) -> str:
    if value is None:
        return "—"
    v = float(value)
    if v == 0.0:
        return "0"
    if abs(v) >= 1e4 or abs(v) < 1e-3:
        return f"{v:.2e}"
    return f"{v:.4g}"


def campaign_tables(document: Mapping[str, Any]) -> list[Any]:
    """Two rich tables: runs/detection/false alarms per scenario × controller, and the tracking RMSE
    statistics per scenario × controller × signal."""
    from rich.markup import escape
    from rich.table import Table

    aggs = [{**a, "scenario": escape(str(a["scenario"])), "controller": escape(str(a["controller"])),
             "tracking_rmse": {escape(str(k)): v for k, v in a["tracking_rmse"].items()}}
            for a in document.get("aggregates") or []]
    n_seeds = len(document.get("seeds") or [])
    runs = Table(title=f"campaign: {n_seeds} seed(s), status {document.get('status')}", title_justify="left")
    for col in ("scenario", "controller", "ok/runs", "diverged+crashed", "error/intr/not run",
                "detected", "delay mean s", "delay p95 s", "false alarms", "per h"):
        runs.add_column(col, justify="left" if col in ("scenario", "controller") else "right")
    for a in aggs:
        c, d, fa = a["status_counts"], a["detection"], a["false_alarms"]
        runs.add_row(a["scenario"], a["controller"], f"{c[STATUS_OK]} / {a['runs']}", str(a["diverged_or_crashed"]),
                     f"{c[STATUS_ERROR]} / {c[STATUS_INTERRUPTED]} / {c[STATUS_NOT_RUN]}",
                     "—" if d["rate"] is None else f"{d['detected']}/{d['faults']} ({100 * d['rate']:.0f} %)",
                     _fmt(d["delay_s"]["mean"]), _fmt(d["delay_s"]["p95"]),
                     "—" if fa["total"] is None else str(fa["total"]), _fmt(fa["per_hour"]))
    rmse = Table(title="tracking RMSE over the ok runs", title_justify="left")
    for col in ("scenario", "controller", "signal", "n", "mean", "std", "min", "max", "p95"):
        rmse.add_column(col, justify="left" if col in ("scenario", "controller", "signal") else "right")
    for a in aggs:
        for k, st in a["tracking_rmse"].items():
            rmse.add_row(a["scenario"], a["controller"], k, str(st["n"]),
                         *(_fmt(st[f]) for f in ("mean", "std", "min", "max", "p95")))
    return [runs, rmse]


def print_campaign(document: Mapping[str, Any]) -> None:
    """Print :func:`campaign_tables` to stdout."""
    from rich.console import Console

    console = Console()
    for t in campaign_tables(document):
        console.print(t)
