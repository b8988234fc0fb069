"""Do a change's flights equal the flights before it? Every shipped scenario × every controller.

Usage::

    python scripts/regression_check.py --base REV        # this tree against git revision REV
    python scripts/regression_check.py --engines          # compiled against uncompiled, this tree
    python scripts/regression_check.py --record FILE      # write this tree's flights (JSON) to FILE
    python scripts/regression_check.py --against FILE     # this tree against a recorded FILE

Each flight is reduced to what a user reads: its status (and status time), its Events (time, kind,
channel, text) and every number of its metrics, flattened (``tracking_rmse.mu_deg``, ...).
Two flights agree when statuses and Events are equal and every metric is within ``--rtol`` relative
(``1e-6`` against a base revision, ``1e-9`` between engines; absolute ``--atol`` for values near 0).
The script prints one line per flight that differs, with the first differences, and a summary; it
exits 1 when any flight differs. ``--base`` checks ``REV`` out into a temporary git worktree and runs
this same script there with ``--record`` (the base's own code flies its own flights).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import subprocess
import sys
import tempfile
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
GROUPS = ("paper", "realistic", "pemfc", "lfc")


def _flatten(prefix: str, value: Any, out: dict[str, Any]) -> None:
    if isinstance(value, dict):
        for k in sorted(value):
            _flatten(f"{prefix}.{k}" if prefix else str(k), value[k], out)
    elif isinstance(value, (list, tuple)):
        for i, v in enumerate(value):
            _flatten(f"{prefix}[{i}]", v, out)
    elif isinstance(value, bool) or value is None or isinstance(value, str):
        out[prefix] = value
    elif isinstance(value, (int, float)):
        out[prefix] = float(value)
    else:  # numpy scalars and arrays
        try:
            out[prefix] = float(value)
        except (TypeError, ValueError):
            import numpy as np

            arr = np.asarray(value)
            for i, v in enumerate(arr.reshape(-1).tolist()):
                out[f"{prefix}[{i}]"] = float(v)


def record(engine: str) -> dict[str, Any]:
    """Every shipped scenario × controller flown with ``engine`` on this tree."""
    sys.path.insert(0, str(ROOT))
    import aftc_flight
    from aftc_flight.plants import load_runner
    from aftc_flight.scenario import load_scenario

    if not Path(aftc_flight.__file__).resolve().is_relative_to(ROOT.resolve()):
        raise SystemExit(f"regression_check: aftc_flight imports from {aftc_flight.__file__}, not from {ROOT}")

    flights: dict[str, Any] = {}
    for group in GROUPS:
        for path in sorted((ROOT / "scenarios" / group).glob("*.yaml")):
            sc = load_scenario(path)
            runner = load_runner(sc.plant)
            for ctrl in sc.descriptor.controllers:
                kwargs = {} if engine == "auto" else {"engine": engine}
                try:
                    r = runner.run(sc, ctrl, seed=sc.seed, **kwargs)
                except TypeError:  # a runner without engines
                    r = runner.run(sc, ctrl, seed=sc.seed)
                metrics: dict[str, Any] = {}
                _flatten("", r.metrics or {}, metrics)
                flights[f"{group}/{path.stem}:{ctrl}"] = {
                    "status": r.status,
                    "status_time_s": r.status_time_s,
                    "events": [[round(float(e.t_s), 9), e.kind, e.channel, e.text] for e in r.events],
                    "metrics": metrics,
                    "engine": getattr(r, "engine", "python"),
                }
    return flights


def _close(a: Any, b: Any, rtol: float, atol: float) -> bool:
    if isinstance(a, float) and isinstance(b, float):
        if math.isnan(a) or math.isnan(b):
            return math.isnan(a) and math.isnan(b)
        return abs(a - b) <= atol + rtol * max(abs(a), abs(b))
    return a == b


def compare(new: dict[str, Any], old: dict[str, Any], rtol: float, atol: float) -> list[str]:
    """One line per flight that differs (missing flights included)."""
    lines = []
    for key in sorted(set(new) | set(old)):
        if key not in old or key not in new:
            lines.append(f"{key}: only in the {'new' if key in new else 'old'} tree")
            continue
        a, b = new[key], old[key]
        diffs = []
        if a["status"] != b["status"]:
            diffs.append(f"status {b['status']} -> {a['status']}")
        if not _close(a["status_time_s"] if a["status_time_s"] is not None else -1.0,
                      b["status_time_s"] if b["status_time_s"] is not None else -1.0, rtol, atol):
            diffs.append(f"status time {b['status_time_s']} -> {a['status_time_s']}")
        if a["events"] != b["events"]:
            ea, eb = a["events"], b["events"]
            first = next((i for i in range(min(len(ea), len(eb))) if ea[i] != eb[i]), min(len(ea), len(eb)))
            diffs.append(f"events differ from #{first} ({len(eb)} -> {len(ea)}): "
                         f"{eb[first] if first < len(eb) else '-'} -> {ea[first] if first < len(ea) else '-'}")
        for m in sorted(set(a["metrics"]) | set(b["metrics"])):
            va, vb = a["metrics"].get(m, "<missing>"), b["metrics"].get(m, "<missing>")
            if not _close(va, vb, rtol, atol):
                diffs.append(f"{m} {vb} -> {va}")
        if diffs:
            lines.append(f"{key}: " + "; ".join(diffs[:6]) + (f" (+{len(diffs) - 6} more)" if len(diffs) > 6 else ""))
    return lines


def _report(lines: list[str], n: int, what: str) -> int:
    for line in lines:
        print(line)
    print(f"{n - len(lines)} of {n} flights equal ({what})")
    return 1 if lines else 0


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    mode = ap.add_mutually_exclusive_group(required=True)
    mode.add_argument("--base", metavar="REV", help="git revision to compare this tree with")
    mode.add_argument("--engines", action="store_true", help="compiled against uncompiled on this tree")
    mode.add_argument("--record", metavar="FILE", help="write this tree's flights to FILE")
    mode.add_argument("--against", metavar="FILE", help="compare this tree with a recorded FILE")
    ap.add_argument("--engine", default="auto", choices=("auto", "compiled", "python"),
                    help="engine of this tree's flights (--base/--record/--against)")
    ap.add_argument("--rtol", type=float, default=None, help="relative tolerance (1e-6; --engines 1e-9)")
    ap.add_argument("--atol", type=float, default=1e-12, help="absolute tolerance near 0")
    a = ap.parse_args(argv)
    os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
    if a.record:
        Path(a.record).write_text(json.dumps(record(a.engine), indent=1, sort_keys=True) + "\n", encoding="utf-8")
        return 0
    if a.engines:
        rtol = 1e-9 if a.rtol is None else a.rtol
        new, old = record("compiled"), record("python")
        return _report(compare(new, old, rtol, a.atol), len(new), f"compiled vs python, rtol {rtol:g}")
    rtol = 1e-6 if a.rtol is None else a.rtol
    if a.against:
        old = json.loads(Path(a.against).read_text(encoding="utf-8"))
        where = a.against
    else:
        with tempfile.TemporaryDirectory(prefix="aftc-base-") as tmp:
            wt = Path(tmp) / "tree"
            subprocess.run(["git", "-C", str(ROOT), "worktree", "add", "--detach", str(wt), a.base],
                           check=True, capture_output=True)
            try:
                out = Path(tmp) / "base.json"
                env = {**os.environ, "PYTHONPATH": str(wt)}
                script = wt / "scripts" / "regression_check.py"
                if not script.exists():  # a base older than this script: run ours on its tree
                    script = Path(tmp) / "regression_check.py"
                    script.write_text(Path(__file__).read_text(encoding="utf-8"), encoding="utf-8")
                    env["AFTC_REGRESSION_ROOT"] = str(wt)
                subprocess.run([sys.executable, str(script), "--record", str(out), "--engine", a.engine],
                               check=True, env=env, cwd=wt)
                old = json.loads(out.read_text(encoding="utf-8"))
            finally:
                subprocess.run(["git", "-C", str(ROOT), "worktree", "remove", "--force", str(wt)], check=False,
                               capture_output=True)
        where = f"revision {a.base}"
    new = record(a.engine)
    return _report(compare(new, old, rtol, a.atol), len(new), f"this tree vs {where}, rtol {rtol:g}")


if __name__ == "__main__":
    if os.environ.get("AFTC_REGRESSION_ROOT"):
        ROOT = Path(os.environ["AFTC_REGRESSION_ROOT"])
    raise SystemExit(main())
