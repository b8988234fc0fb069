"""Speed and figures of the side module: each shipped 20 s PEMFC / LFC scenario, each controller, both engines.

Prints, per scenario and controller, the wall time of ``runner.run`` (set-up, loop, metrics: the
whole call), the real-time factor (simulated / wall time) and us/step for
the Python reference loop (``engine="python"``) and the compiled engine (``engine="compiled"``,
the default), with the compiled engine also timed the way the CLI calls it (its ``SalvageSink``, a ``should_stop``
and a progress callback: 0.1 s chunks, the rows handed over as blocks). The numba compile time is measured separately: first call
with an empty cache (a temporary ``NUMBA_CACHE_DIR``, in a subprocess) and the first call of a
process with a warm cache. Then the headline figures (Table 6.1 next to the seed, PEMFC RMSEs,
fault-estimate RMSE, switch-over time) and the max difference between the two engines' signals.

    /work/venv/bin/python benchmarks/bench_pemfc_lfc.py [--repeat N] [--skip-compile]
"""

from __future__ import annotations

import os

# Single-threaded BLAS before numpy loads: the matrices are 10x10 and multithreaded OpenBLAS only
# burns a second core (CPU time 2x the wall time on this shared 2-core machine). Override by
# exporting the variable.
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")

import argparse  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

from aftc_flight.results.recording import SalvageSink  # noqa: E402
from aftc_flight.scenario import load_scenario  # noqa: E402
from pemfc_lfc import lfc_runner, pemfc_runner  # noqa: E402
from pemfc_lfc.table61 import format_table_6_1, table_6_1  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]

_FIRST_CALL = """
import os, time
t0 = time.perf_counter()
from aftc_flight.scenario import load_scenario
from pemfc_lfc import lfc_runner, pemfc_runner
t1 = time.perf_counter()
sc = load_scenario({lfc!r}); lfc_runner.run(sc, "resilient", seed=sc.seed)
t2 = time.perf_counter()
sc = load_scenario({pemfc!r}); pemfc_runner.run(sc, "active-ftc", seed=sc.seed)
t3 = time.perf_counter()
print(t1 - t0, t2 - t1, t3 - t2)
"""


def first_call_times(cold: bool) -> tuple[float, float, float]:
    """(import s, first LFC run s, first PEMFC run s) in a fresh process; ``cold``: empty numba cache."""
    env = dict(os.environ)
    with tempfile.TemporaryDirectory() as tmp:
        if cold:
            env["NUMBA_CACHE_DIR"] = tmp
        code = _FIRST_CALL.format(lfc=str(ROOT / "scenarios/lfc/attack_step.yaml"),
                                  pemfc=str(ROOT / "scenarios/pemfc/valve_faults_h2_failure.yaml"))
        out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, check=True)
    a, b, c = (float(v) for v in out.stdout.split())
    return a, b, c


def bench(runner, sc, controller: str, repeat: int, **kw) -> tuple[float, object]:
    """Best wall time of ``repeat`` runs (the least disturbed by the other jobs on this shared machine)."""
    best = float("inf")
    res = None
    for _ in range(repeat):
        kw2 = dict(kw)
        if "sinks" in kw2:
            kw2["sinks"] = [type(s)() for s in kw2["sinks"]]
        t0 = time.perf_counter()
        res = runner.run(sc, controller, seed=sc.seed, **kw2)
        best = min(best, time.perf_counter() - t0)
    return best, res


def max_rel_diff(a, b) -> float:
    """Max over signals of max |a - b| / max(1, max |a|)."""
    worst = 0.0
    for name, ref in a.signals.items():
        d = float(np.max(np.abs(b.signals[name] - ref), initial=0.0))
        worst = max(worst, d / max(1.0, float(np.max(np.abs(ref), initial=0.0))))
    return worst


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=5, help="runs per case; the best wall time is kept")
    ap.add_argument("--skip-compile", action="store_true", help="do not measure the cold-cache compile time")
    args = ap.parse_args()
    if not args.skip_compile:
        imp, lfc_s, pem_s = first_call_times(cold=True)
        print(f"numba compile (empty cache, fresh process): first LFC run {lfc_s:.2f} s, first PEMFC run "
              f"{pem_s:.2f} s (import {imp:.2f} s)")
    imp, lfc_s, pem_s = first_call_times(cold=False)
    print(f"cache-warm first call (fresh process): first LFC run {lfc_s:.3f} s, first PEMFC run {pem_s:.3f} s "
          f"(import {imp:.2f} s)")
    print()
    print(f"{'scenario':<28}{'controller':<12}{'steps':>6} | {'python x RT':>11}{'us/step':>9} | "
          f"{'compiled x RT':>13}{'us/step':>9} | {'CLI-like x RT':>19}{'us/step':>9} | {'max rel diff':>12}")
    results = {}
    cases = [(pemfc_runner, p, c) for p in sorted((ROOT / "scenarios" / "pemfc").glob("*.yaml")) for c in ("fbl", "active-ftc")]
    cases += [(lfc_runner, p, c) for p in sorted((ROOT / "scenarios" / "lfc").glob("*.yaml")) for c in ("lqr", "resilient")]
    worst_rt = float("inf")
    for runner, path, controller in cases:
        sc = load_scenario(path)
        runner.run(sc, controller, seed=sc.seed)  # warm (cache load)
        w_py, r_py = bench(runner, sc, controller, max(1, args.repeat // 2), engine="python")
        w_c, r_c = bench(runner, sc, controller, args.repeat)
        w_s, _ = bench(runner, sc, controller, args.repeat, sinks=[SalvageSink()], should_stop=lambda: False,
                       progress=lambda t: None)
        n = len(r_c.time_s)
        sim = r_c.sim_time_s
        worst_rt = min(worst_rt, sim / w_c)
        print(f"{path.stem:<28}{controller:<12}{n:>6} | {sim / w_py:>11.0f}{1e6 * w_py / n:>9.1f} | "
              f"{sim / w_c:>13.0f}{1e6 * w_c / n:>9.2f} | {sim / w_s:>19.0f}{1e6 * w_s / n:>9.2f} | "
              f"{max_rel_diff(r_py, r_c):>12.1e}")
        results[(path.stem, controller)] = r_c
    print(f"\nslowest compiled run: {worst_rt:.0f}x real time (target >= 1000x): "
          f"{'met' if worst_rt >= 1000 else 'NOT met'}")
    print()
    print(format_table_6_1(table_6_1()))
    print()
    print("PEMFC (tracking RMSE of the true pressure vs set-point, atm; max |error|/set-point after the 1 s "
          "detection transient)")
    for stem in ("valve_step_faults", "valve_faults_h2_failure"):
        for c in ("fbl", "active-ftc"):
            m = results[(stem, c)].metrics
            rm, mx = m["tracking_rmse"], m["max_rel_error_after_transient"]
            line = (f"  {stem:<26}{c:<12} RMSE H2 {rm['p_h2_atm']:.3e}  O2 {rm['p_o2_atm']:.3e}   "
                    f"max err H2 {100 * mx['p_h2_atm']:.3f} %  O2 {100 * mx['p_o2_atm']:.3f} %")
            if c == "active-ftc":
                det = m["detection_rmse"]
                line += "   fault-est RMSE " + ", ".join(f"{k} {v:.4f} pu" for k, v in det.items())
                if m["failures"]:
                    line += "   switch-over " + ", ".join(f"{f['channel']} at {f['t_s']:.2f} s" for f in m["failures"])
            print(line)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
