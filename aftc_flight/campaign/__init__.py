"""Monte-Carlo campaigns: every scenario (or family member) × seed × controller, flown in parallel with
Dask, persisted as each run ends, aggregated.

``aftc-flight campaign`` (in :mod:`aftc_flight.cli`) builds the run list and flies it:

- in this process (``--workers 1``), on a local Dask cluster it starts (``--workers N``, N ≥ 2: worker
  processes with one thread each), or on an existing cluster (``--scheduler ADDRESS`` or Dask's own
  ``scheduler-address`` configuration): :mod:`.execute`;
- each run's record is appended to ``DIR/runs.jsonl`` as it comes back (flushed and fsync'd:
  :mod:`.store`); ``--resume DIR`` flies only the runs missing from it;
- at the end (and every few seconds while running) ``DIR/campaign.json`` holds the aggregates
  (:mod:`.stats`), ``DIR/campaign.parquet`` one row per run (:mod:`.parquet`), and the PNG plots the
  envelopes and box plots (:mod:`.plots`); :mod:`.report` prints the tables and the progress.

Each run goes through ``load_runner(plant).run(...)`` exactly as ``compare`` does, with the scenario's
seed replaced by the campaign seed (:mod:`.runs`). Results do not depend on the worker count, on the
order in which runs finish, nor on interruptions and resumes: runs are stored in the fixed order
scenario, seed, controller, and machine-dependent figures (wall times, workers) only under ``run_info``.
"""

from __future__ import annotations

from typing import Any, Mapping, Sequence

from .runs import RunSpec, make_record, run_batch, run_key, run_one
from .stats import (
    BASELINE,
    COUNTED_STATUSES,
    DEFINITIONS,
    STATUS_NOT_RUN,
    aggregate_campaign,
    aggregate_runs,
    fault_free_time_s,
    fault_records,
    faulted_axis,
    paired_comparisons,
    summary_stats,
)
from .store import RUNS_FILE, RunLog, read_runs

__all__ = [
    "CAMPAIGN_SCHEMA_VERSION", "CAMPAIGN_FILE", "RUNS_FILE", "PARQUET_FILE", "STATUS_NOT_RUN", "BASELINE",
    "COUNTED_STATUSES", "DEFINITIONS", "RunSpec", "RunLog", "read_runs", "run_one", "run_batch", "run_key",
    "make_record", "summary_stats", "fault_records", "fault_free_time_s", "faulted_axis", "aggregate_runs",
    "aggregate_campaign", "paired_comparisons", "campaign_document", "comparable_campaign", "campaign_tables",
    "print_campaign",
]

#: Version of the campaign.json layout; bump on any incompatible change.
CAMPAIGN_SCHEMA_VERSION = "2.0"
CAMPAIGN_FILE = "campaign.json"
PARQUET_FILE = "campaign.parquet"


def campaign_document(*, scenarios: Sequence[Mapping[str, Any]], seeds: Sequence[int],
                      controllers: Sequence[str] | None, runs: Sequence[Mapping[str, Any]],
                      groups: Sequence[tuple[str, str]], status: str, run_info: Mapping[str, Any],
                      tool_version: str = "unknown", sources: Sequence[Mapping[str, Any]] = (),
                      options: Mapping[str, Any] | None = None) -> dict[str, Any]:
    """Assemble ``campaign.json``; everything that depends on the machine or worker count is in ``run_info``.

    ``groups``: the (group, controller) pairs in table order; ``sources``: the files given (scenarios
    and families, with their sha256) that a resume reloads; ``options``: what else a resume reuses
    (duration, engine, time series, envelope parameters).
    """
    from aftc_flight.results import json_ready

    group_ctrls: dict[str, list[str]] = {}
    for g, c in groups:
        group_ctrls.setdefault(g, []).append(c)
    return json_ready({
        "schema_version": CAMPAIGN_SCHEMA_VERSION,
        "kind": "campaign",
        "tool": {"name": "aftc-flight", "version": tool_version},
        "status": status,
        "sources": list(sources),
        "options": dict(options or {}),
        "scenarios": list(scenarios),
        "seeds": list(seeds),
        "controllers": list(controllers) if controllers is not None else None,
        "definitions": DEFINITIONS,
        "aggregates": aggregate_campaign(runs, groups),
        "paired": paired_comparisons(runs, list(group_ctrls.items())),
        "runs": list(runs),
        "run_info": dict(run_info),
    })


def comparable_campaign(document: Mapping[str, Any]) -> dict[str, Any]:
    """``campaign.json`` without ``run_info``: equal whatever the worker count, order or resumes."""
    return {k: v for k, v in document.items() if k != "run_info"}


def campaign_tables(document: Mapping[str, Any]) -> list[Any]:
    """The rich tables of :func:`aftc_flight.campaign.report.campaign_tables`."""
    from .report import campaign_tables as tables

    return tables(document)


def print_campaign(document: Mapping[str, Any], file: Any = None) -> None:
    """Print the campaign's tables (:func:`aftc_flight.campaign.report.print_campaign`)."""
    from .report import print_campaign as show

    show(document, file)
