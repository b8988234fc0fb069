"""``campaign.parquet``: one row per run, for pandas / polars / pyarrow.

Columns: ``index, key, scenario, group, member, seed, controller, status, status_time_s, message,
sim_time_s, steps, fault_free_s, fault_free_basis, faulted_axis, faulted_axis_rmse, faulted_axis_basis,
timeseries``, then ``param.<key path>`` for each of a family's sampled values, then ``metrics.<a>.<b>``
for every scalar in the run's metrics, nested mappings flattened with dots. A column whose values are
all numbers is float64 (int64 when all are integers, bool when all are booleans), anything else a
string (lists and mappings as JSON); a run without the value has null.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any, Iterable, Mapping, Sequence

__all__ = ["PARQUET_FILE", "RUN_COLUMNS", "flatten", "run_rows", "write_parquet", "read_parquet"]

PARQUET_FILE = "campaign.parquet"
RUN_COLUMNS = ("index", "key", "scenario", "group", "member", "seed", "controller", "status", "status_time_s",
               "message", "sim_time_s", "steps", "fault_free_s", "fault_free_basis", "faulted_axis",
               "faulted_axis_rmse", "faulted_axis_basis", "timeseries")


def flatten(value: Mapping[str, Any], prefix: str) -> dict[str, Any]:
    """``{"a": {"b": 1}}`` → ``{prefix + "a.b": 1}``; lists stay values."""
    out: dict[str, Any] = {}
    for k, v in value.items():
        name = f"{prefix}{k}"
        if isinstance(v, Mapping):
            out.update(flatten(v, name + "."))
        else:
            out[name] = v
    return out


def run_rows(runs: Iterable[Mapping[str, Any]]) -> list[dict[str, Any]]:
    """One flat dict per run (see the module docstring for the columns)."""
    rows = []
    for r in runs:
        row = {c: r.get(c) for c in RUN_COLUMNS}
        row.update(flatten(r.get("params") or {}, "param."))
        row.update(flatten(r.get("metrics") or {}, "metrics."))
        rows.append(row)
    return rows


def _column(values: Sequence[Any]) -> Any:
    import pyarrow as pa

    present = [v for v in values if v is not None]
    if present and all(isinstance(v, bool) for v in present):
        return pa.array(values, type=pa.bool_())
    if present and all(isinstance(v, int) and not isinstance(v, bool) for v in present):
        return pa.array(values, type=pa.int64())
    if all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in present):
        return pa.array([None if v is None else float(v) for v in values], type=pa.float64())
    return pa.array([None if v is None else v if isinstance(v, str) else json.dumps(v, allow_nan=False,
                     default=str) for v in values], type=pa.string())


def write_parquet(path: str | Path, runs: Sequence[Mapping[str, Any]]) -> Path:
    """Write ``campaign.parquet`` (atomically: a temporary file renamed over it)."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    rows = run_rows(runs)
    names: list[str] = list(RUN_COLUMNS)
    extra = sorted({k for row in rows for k in row if k not in RUN_COLUMNS},
                   key=lambda k: (not k.startswith("param."), k))
    names += extra
    table = pa.table({n: _column([row.get(n) for row in rows]) for n in names})
    path = Path(path)
    tmp = path.with_name(path.name + ".tmp")
    pq.write_table(table, tmp)
    tmp.replace(path)
    return path


def read_parquet(path: str | Path) -> list[dict[str, Any]]:
    """The rows of a ``campaign.parquet`` as dicts (NaN read back as None)."""
    import pyarrow.parquet as pq

    rows = pq.read_table(path).to_pylist()
    return [{k: (None if isinstance(v, float) and math.isnan(v) else v) for k, v in row.items()} for row in rows]
