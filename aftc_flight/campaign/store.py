"""The campaign directory's append-only run log, ``runs.jsonl``.

One JSON object per line, one line per run as it finishes, written with a single ``write`` then flushed
and ``fsync``'d, so a client killed with SIGKILL loses at most the runs in flight (a line cut by the kill
is dropped, and cut off the file, when the log is opened again). Each line is the run's record plus its
``wall_time_s`` (machine-dependent; ``campaign.json`` keeps those under ``run_info``). Lines of runs that
ended ``interrupted`` or ``not_run`` are not written: a resume runs them again.
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any, Iterator

__all__ = ["RUNS_FILE", "RunLog", "read_runs"]

RUNS_FILE = "runs.jsonl"


def _complete_lines(path: Path) -> tuple[list[dict[str, Any]], int]:
    """The records of the complete, parsable lines at the start of the file, and the byte length they span."""
    data = path.read_bytes()
    out: list[dict[str, Any]] = []
    good = 0
    pos = 0
    while True:
        nl = data.find(b"\n", pos)
        if nl < 0:
            break
        try:
            rec = json.loads(data[pos:nl].decode("utf-8"))
        except (UnicodeDecodeError, json.JSONDecodeError):
            break
        if isinstance(rec, dict):
            out.append(rec)
        pos = good = nl + 1
    return out, good


def read_runs(path: str | os.PathLike[str]) -> list[dict[str, Any]]:
    """The records in a ``runs.jsonl`` (complete lines only; [] when the file does not exist)."""
    p = Path(path)
    if not p.exists():
        return []
    return _complete_lines(p)[0]


class RunLog:
    """Append-only ``runs.jsonl``: :meth:`append` persists one record durably before it returns."""

    def __init__(self, path: str | os.PathLike[str]) -> None:
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        if self.path.exists():  # drop a line cut by a kill, so the next one starts on its own line
            _, good = _complete_lines(self.path)
            if good != self.path.stat().st_size:
                with open(self.path, "r+b") as f:
                    f.truncate(good)
        self._f = open(self.path, "ab")

    def append(self, record: dict[str, Any]) -> None:
        """Write one record as one line, flush and fsync."""
        line = (json.dumps(record, allow_nan=False, separators=(",", ":")) + "\n").encode("utf-8")
        self._f.write(line)
        self._f.flush()
        os.fsync(self._f.fileno())

    def close(self) -> None:
        self._f.close()

    def __enter__(self) -> "RunLog":
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def __iter__(self) -> Iterator[dict[str, Any]]:
        return iter(read_runs(self.path))
