"""One campaign run, and a batch of them, as a worker executes them.

Each run goes through ``load_runner(plant).run(...)`` exactly as ``compare`` does, with the scenario's seed
replaced by the campaign seed. A worker returns only the run's record (status, metrics, fault-free time,
faulted axis), never the time series (``keep_timeseries`` writes it as CSV in the worker instead).

A worker process keeps what is expensive to set up across the runs it flies: the imported runner
modules and the numba kernels they load on their first run stay in the process (:func:`warm` loads them
up front by flying one step of each controller); the scenario models travel once per batch.
"""

from __future__ import annotations

import math
import os
import threading
import time
from dataclasses import dataclass, field
from typing import Any, Callable, Mapping, Sequence

from aftc_flight.runtime import STATUS_ERROR, STATUS_INTERRUPTED, STATUS_OK

from .stats import STATUS_NOT_RUN, fault_free_time_s, faulted_axis, faulted_axis_rmse

__all__ = ["RunSpec", "run_one", "run_batch", "warm", "make_record", "run_key"]


@dataclass(frozen=True)
class RunSpec:
    """One item of a campaign (picklable: it travels to a worker process)."""

    index: int
    scenario: Any  # the validated scenario model (duration already truncated if asked)
    seed: int
    controller: str
    timeseries_path: str | None = None  # write the time series CSV here (in the worker)
    timeseries_rel: str | None = None  # that path relative to the campaign directory (for the record)
    engine: str = "auto"  # "auto" (the runner's default), "compiled" or "python"
    group: str | None = None  # the family's name for a family member, else None (the scenario is its group)
    member: int | None = None  # the member's index in its family
    params: Mapping[str, Any] = field(default_factory=dict)  # the family's sampled values, by key path


def run_key(scenario: str, seed: int, controller: str) -> str:
    """The identity of a run in ``runs.jsonl``: scenario, seed and controller."""
    return f"{scenario}|{seed}|{controller}"


def make_record(spec: RunSpec, status: str, message: str = "", **more: Any) -> dict[str, Any]:
    """A run record with every field present (values given in ``more`` replace the defaults)."""
    sc = spec.scenario
    rec = {"index": spec.index, "key": run_key(sc.name, spec.seed, spec.controller), "scenario": sc.name,
           "group": spec.group or sc.name, "member": spec.member, "params": dict(spec.params),
           "seed": spec.seed, "controller": spec.controller,
           "status": status, "status_time_s": None, "message": message, "sim_time_s": None, "steps": 0,
           "fault_free_s": None, "fault_free_basis": None, "faulted_axis": None, "faulted_axis_rmse": None,
           "faulted_axis_basis": None, "metrics": {}, "timeseries": None}
    rec.update(more)
    return rec


def _scenario_fault_intervals(scenario: Any) -> list[tuple[float, float]]:
    return [(f.shape.first_start_s(), f.shape.last_end_s()) for f in scenario.faults]


def run_one(spec: RunSpec, should_stop: Callable[[], bool] = lambda: False) -> dict[str, Any]:
    """Fly one scenario × seed × controller through the plant's runner; return its record (no time series).

    Never raises for a run that goes wrong: a runner exception is status ``error`` with its message, a
    stop request before the start gives ``not_run``, one during the run ``interrupted``. The record's
    ``wall_time_s`` (the whole call) and ``runner_s`` (the runner's own ``wall_time_s``) are moved to
    ``run_info`` by the caller.
    """
    from aftc_flight import plants
    from aftc_flight.results import json_ready, write_timeseries_csv

    if should_stop():
        return make_record(spec, STATUS_NOT_RUN, "campaign stopped before this run", wall_time_s=0.0)
    sc = spec.scenario
    if sc.seed != spec.seed:
        sc = sc.model_copy(update={"seed": spec.seed})
    t0 = time.perf_counter()
    try:
        runner = plants.load_runner(sc.plant)
        result = runner.run(sc, spec.controller, seed=spec.seed, sinks=(), should_stop=should_stop, progress=None,
                            **({} if spec.engine == "auto" else {"engine": spec.engine}))
    except KeyboardInterrupt:  # a second signal in the in-process mode
        return make_record(spec, STATUS_INTERRUPTED, "interrupted (second signal)",
                           wall_time_s=round(time.perf_counter() - t0, 4))
    except Exception as exc:  # a bug in a plant or controller: counted, the campaign goes on
        # stopped within its first steps, a runner may fail on an empty record: that run was interrupted
        status = STATUS_INTERRUPTED if should_stop() else STATUS_ERROR
        return make_record(spec, status, f"runner raised {type(exc).__name__}: {exc}",
                           wall_time_s=round(time.perf_counter() - t0, 4))
    status, message, status_t = result.status, result.message, result.status_time_s
    complete = result.sim_time_s >= sc.duration_s - 1.5 * sc.dt_s
    if should_stop() and status == STATUS_OK and not complete:
        status, message, status_t = STATUS_INTERRUPTED, "campaign stopped", result.sim_time_s
    metrics = json_ready(result.metrics or {})
    fa = metrics.get("false_alarms") if isinstance(metrics, dict) else None
    if isinstance(fa, dict) and isinstance(fa.get("fault_free_s"), (int, float)):
        free_s, basis = float(fa["fault_free_s"]), "runner"
    else:
        free_s, basis = fault_free_time_s(_scenario_fault_intervals(sc), result.sim_time_s), "scenario"
    tracking = (metrics.get("tracking_rmse") or {}) if isinstance(metrics, dict) else {}
    axis, axis_rmse, axis_basis = faulted_axis_rmse(tracking, faulted_axis([f.channel for f in sc.faults],
                                                                           list(tracking)))
    ts = None
    if spec.timeseries_path is not None:
        os.makedirs(os.path.dirname(spec.timeseries_path), exist_ok=True)
        write_timeseries_csv(spec.timeseries_path, result, sc.outputs.decimation)
        ts = spec.timeseries_rel
    runner_s = getattr(result, "wall_time_s", None)
    return make_record(spec, status, message, status_time_s=json_ready(status_t),
                       sim_time_s=json_ready(result.sim_time_s), steps=int(len(result.time_s)), fault_free_s=free_s,
                       fault_free_basis=basis, faulted_axis=axis, faulted_axis_rmse=axis_rmse,
                       faulted_axis_basis=axis_basis, metrics=metrics, timeseries=ts,
                       wall_time_s=round(time.perf_counter() - t0, 4),
                       runner_s=round(float(runner_s), 4) if isinstance(runner_s, (int, float))
                       and math.isfinite(runner_s) else None,
                       engine=getattr(result, "engine", "python"))


def run_batch(specs: Sequence[RunSpec]) -> list[dict[str, Any]]:
    """Fly ``specs`` one after the other in this process (a worker's task); their records in order."""
    return [run_one(s) for s in specs]


_warmed: set[tuple[str, str, str]] = set()
_warm_lock = threading.Lock()


def warm(scenarios: Sequence[Any], controllers_of: Callable[[Any], Sequence[str]], engine: str = "auto") -> float:
    """Load each (plant, controller)'s runner and kernels in this process by flying a few steps of the
    first scenario of that plant (once per process); returns the seconds it took."""
    from aftc_flight import plants

    t0 = time.perf_counter()
    with _warm_lock:
        for sc in scenarios:
            for ctrl in controllers_of(sc):
                key = (sc.plant, ctrl, engine)
                if key in _warmed:
                    continue
                _warmed.add(key)
                short = sc.model_copy(update={"duration_s": max(sc.dt_s, 2 * sc.dt_s), "faults": []})
                try:
                    plants.load_runner(sc.plant).run(short, ctrl, seed=0, sinks=(), progress=None,
                                                     **({} if engine == "auto" else {"engine": engine}))
                except Exception:  # warming is an optimisation only: the real run reports any error
                    pass
    return time.perf_counter() - t0
