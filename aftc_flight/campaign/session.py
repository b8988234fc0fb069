"""One campaign session: fly what ``runs.jsonl`` does not hold yet, persist each run, write the results.

:func:`fly_campaign` takes a :class:`Plan` (every run of the campaign, in its fixed order) and a campaign
directory. Runs already in ``DIR/runs.jsonl`` (a resumed campaign) are kept as they are; the others are
flown in this process, on a local cluster or on an existing one (:mod:`.execute`). Each finished run is
appended to the log at once; ``campaign.json`` is rewritten every ``write_every_s`` seconds (or, when
building it takes longer than a fiftieth of that, fifty times as long as it took: the aggregates of a
large campaign must not take the CPU the runs need) and at the end, when ``campaign.parquet`` and the
plots are written too. A record is stored as its JSON text reads back, so a resumed campaign and an
uninterrupted one hold identical records.
"""

from __future__ import annotations

import json
import os
import platform
import time
from dataclasses import dataclass, field
from datetime import datetime, timezone
from pathlib import Path
from typing import Any, Callable, Mapping, Sequence

from aftc_flight.runtime import STATUS_ERROR, STATUS_INTERRUPTED, STATUS_OK

from . import CAMPAIGN_FILE, PARQUET_FILE, campaign_document
from .runs import RunSpec, make_record
from .stats import STATUS_NOT_RUN, is_ended
from .store import RUNS_FILE, RunLog, read_runs

__all__ = ["Plan", "Outcome", "fly_campaign", "MACHINE_FIELDS"]

#: record fields that depend on the machine: kept in runs.jsonl and run_info, not in the records
MACHINE_FIELDS = ("wall_time_s", "runner_s", "engine_wall_s")


@dataclass
class Plan:
    """Every run of a campaign and what ``campaign.json`` says about it."""

    specs: list[RunSpec]
    groups: list[tuple[str, str]]  # (group, controller) in table order
    scenarios: list[dict[str, Any]]  # per scenario: name, path, sha256, plant, duration, family...
    seeds: list[int]
    controllers: list[str] | None  # as given with --controllers, else None (each scenario's list)
    sources: list[dict[str, Any]]  # the files given: {"path", "kind", "sha256"}
    options: dict[str, Any] = field(default_factory=dict)


@dataclass
class Outcome:
    """What a session ended with."""

    status: str
    document: dict[str, Any]
    written: list[Path]
    flown: int
    reused: int
    failure: str | None = None


def _plain(rec: Mapping[str, Any]) -> dict[str, Any]:
    from aftc_flight.results import json_ready

    return json.loads(json.dumps(json_ready(dict(rec)), allow_nan=False))


def fly_campaign(plan: Plan, out_dir: Path, *, mode: str, workers: int = 1, scheduler: str | None = None,
                 should_stop: Callable[[], bool], holding: Callable[[], Any], quiet: bool = False,
                 progress_interval_s: float = 5.0, argv: Sequence[str] = (), tool_version: str = "unknown",
                 write_every_s: float = 2.0, plots: bool = True,
                 on_note: Callable[[str], None] | None = None, cluster: Any = None) -> Outcome:
    """Fly the runs of ``plan`` missing from ``out_dir/runs.jsonl`` and write the results.

    ``mode``: ``"process"`` (here), ``"local"`` (a LocalCluster of ``workers`` processes) or
    ``"scheduler"`` (the cluster at ``scheduler``). ``holding()``: a context manager during which a
    signal only sets the stop flag (no half-written file). ``cluster``: for ``"local"``, a
    :class:`~aftc_flight.campaign.execute.LocalClusterStart` already on its way up (closed here).
    """
    from .execute import ClusterError, connect, local_cluster, run_in_process, run_on_cluster
    from .parquet import write_parquet
    from .report import Progress

    out_dir.mkdir(parents=True, exist_ok=True)
    by_key = {s.scenario.name + "|" + str(s.seed) + "|" + s.controller: s for s in plan.specs}
    records: dict[int, dict[str, Any]] = {}
    machine: dict[int, dict[str, Any]] = {}
    for rec in read_runs(out_dir / RUNS_FILE):
        spec = by_key.get(str(rec.get("key")))
        if spec is None or not is_ended(rec.get("status")):
            continue
        machine[spec.index] = {k: rec.pop(k, None) for k in MACHINE_FIELDS}
        rec["index"] = spec.index
        records[spec.index] = rec
    reused = len(records)
    todo = [s for s in plan.specs if s.index not in records]
    sessions = 1
    old = out_dir / CAMPAIGN_FILE
    if reused and old.exists():
        try:
            sessions = int(json.loads(old.read_text(encoding="utf-8")).get("run_info", {}).get("sessions", 1)) + 1
        except (ValueError, OSError, AttributeError):
            sessions = 2
    run_info: dict[str, Any] = {
        "started_utc": datetime.now(timezone.utc).isoformat(timespec="seconds"),
        "out_dir": str(out_dir), "argv": list(argv), "python": platform.python_version(),
        "mode": mode, "workers": workers if mode != "scheduler" else None, "scheduler": scheduler,
        "sessions": sessions, "resumed_runs": reused,
        "cluster_wait_s": None,  # from the session's start until the cluster's client was there
        "wall_time_s": {"total": None, "runs": [machine.get(s.index, {}).get("wall_time_s") for s in plan.specs],
                        "runner": [machine.get(s.index, {}).get("runner_s") for s in plan.specs]},
    }
    t0 = time.perf_counter()

    def runs() -> list[dict[str, Any]]:
        return [records.get(s.index) or _plain(make_record(s, STATUS_NOT_RUN, "")) for s in plan.specs]

    def write(status: str) -> dict[str, Any]:
        run_info["wall_time_s"]["total"] = round(time.perf_counter() - t0, 3)
        doc = campaign_document(scenarios=plan.scenarios, seeds=plan.seeds, controllers=plan.controllers,
                                runs=runs(), groups=plan.groups, status=status, run_info=run_info,
                                tool_version=tool_version, sources=plan.sources, options=plan.options)
        path = out_dir / CAMPAIGN_FILE
        tmp = path.with_suffix(".json.tmp")
        tmp.write_text(json.dumps(doc, indent=2, allow_nan=False) + "\n", encoding="utf-8")
        os.replace(tmp, path)
        return doc

    progress = Progress(len(plan.specs), quiet=quiet, interval_s=progress_interval_s, done=reused)
    next_write = [time.perf_counter() + write_every_s]
    failure: str | None = None
    with RunLog(out_dir / RUNS_FILE) as log:
        def on_result(rec: dict[str, Any]) -> None:
            with holding():
                idx = int(rec["index"])
                spec = plan.specs[idx]
                rec = _plain({**rec, "index": idx})
                if is_ended(rec.get("status")) and idx not in records:
                    log.append(rec)
                    info = {k: rec.pop(k, None) for k in MACHINE_FIELDS}
                    records[idx] = rec
                    run_info["wall_time_s"]["runs"][idx] = info.get("wall_time_s")
                    run_info["wall_time_s"]["runner"][idx] = info.get("runner_s")
                    progress.update(1)
                    if rec["status"] != STATUS_OK and not quiet:
                        progress.write(f"aftc-flight: {spec.scenario.name} seed {spec.seed} {spec.controller}: "
                                       f"{rec['status']}" + (f": {rec['message']}" if rec.get("message") else ""))
                elif rec.get("status") == STATUS_INTERRUPTED:
                    records.setdefault(idx, {k: v for k, v in rec.items() if k not in MACHINE_FIELDS})
                now = time.perf_counter()
                if now > next_write[0]:
                    write("running")
                    done = time.perf_counter()
                    next_write[0] = done + max(write_every_s, 50.0 * (done - now))

        with holding():
            write("running")
        try:
            if todo:
                if mode == "process":
                    run_in_process(todo, on_result, should_stop)
                elif mode == "local":
                    with (cluster.client() if cluster is not None else local_cluster(workers)) as client:
                        run_info["cluster_wait_s"] = round(time.perf_counter() - t0, 3)
                        run_on_cluster(todo, client, on_result, should_stop, on_note=progress.write)
                else:
                    with connect(str(scheduler)) as client:
                        run_info["cluster_wait_s"] = round(time.perf_counter() - t0, 3)
                        run_on_cluster(todo, client, on_result, should_stop, on_note=progress.write)
        except KeyboardInterrupt:
            pass
        except ClusterError as exc:
            failure = f"aftc-flight: campaign: {exc}"
        except Exception as exc:  # e.g. the scheduler went away: keep what came back, say what happened
            failure = f"aftc-flight: campaign: {type(exc).__name__}: {exc}"
        finally:
            if cluster is not None:  # not flown (nothing to do, or stopped): shut it down all the same
                cluster.close()
            progress.close()
    # interrupted runs were never persisted: a resume flies them again
    statuses = [r["status"] for r in runs()]
    if failure is not None:
        status = STATUS_ERROR
    elif should_stop() or STATUS_INTERRUPTED in statuses or STATUS_NOT_RUN in statuses:
        status = STATUS_INTERRUPTED
    elif STATUS_ERROR in statuses:
        status = STATUS_ERROR
    else:
        status = STATUS_OK
    written: list[Path] = []
    with holding():
        doc = write(status)
        done = [r for r in doc["runs"] if is_ended(r["status"])]
        written.append(write_parquet(out_dir / PARQUET_FILE, doc["runs"]))
        if plots and done:
            from .plots import write_campaign_plots

            try:
                written += write_campaign_plots(out_dir, done, plan.options.get("envelope"))
            except Exception as exc:  # a plot must never lose the results
                if on_note is not None:
                    on_note(f"aftc-flight: campaign: plots not written: {type(exc).__name__}: {exc}")
    flown = sum(1 for r in doc["runs"] if is_ended(r["status"])) - reused
    return Outcome(status, doc, written, flown, reused, failure)
