"""Parallel efficiency of ``aftc-flight campaign``: runs per second with 1 and with 2 local workers, and
their ratio, measured in one run of this script; and where the time of a run goes.

Campaigns (each flown with ``--workers 1``, in-process, and ``--workers 2``, a local Dask cluster of two
worker processes, through the command line in a subprocess, with ``-q --no-plots`` and a temporary
``--out``):

- ``realistic-96``: the twelve 40 s realistic scenarios (``scenarios/realistic/*.yaml`` but the 120 s
  fault-free one) x seeds 0-1 x the four YF-22 controllers: 96 flights (target: ratio >= 1.7);
- ``family-168``: the family ``scenarios/families/rudder_hardover_grid.yaml`` (42 realistic 40 s
  members) x the four controllers, seed 0: 168 flights (target: ratio >= 1.7);
- ``readme``: the README's example, ``scenarios/realistic/*.yaml --seeds 10 --controllers indi,active-ftc``:
  260 flights (target: ratio >= 1.5).

runs/s is the flights over the session's wall time (``campaign.json`` ``run_info.wall_time_s.total``:
starting the cluster, flying, collecting and storing every run, stopping the cluster); the command's
whole wall time (Python start, loading and validating the scenarios, the Parquet file) is printed too.
Per run: the wall time per run and worker (session wall x workers / flights), the runner's own time
(``runner.run``: set-up, loop, metrics) and the loop alone (a full flight's runner time minus that of a
one-step flight of the same scenario, measured here in-process); machinery = wall per run - runner per
run, overhead = wall per run - loop.

The machine is shared: before each measurement the load averages are printed; before the first, while
the 1-minute load is above ``--max-load`` (0.7), the script waits 60 s; before each, while other
processes keep more than ``--max-busy`` cores busy over a 3 s probe (the load average still counts this
script's previous measurement for minutes), it waits 30 s; at most ``--max-wait`` s, then it measures
anyway and says so. The CPU the whole machine used during each measurement (from /proc/stat, in
cores) is printed next to it: about 1 with one worker and 2 with two means nothing else competed.

    python benchmarks/bench_campaign.py [--repeat N] [--only realistic-96|readme] [--json PATH]
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")

import argparse  # noqa: E402
import glob  # noqa: E402
import json  # noqa: E402
import statistics  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
REALISTIC = sorted(glob.glob(str(ROOT / "scenarios" / "realistic" / "*.yaml")))
FORTY = [p for p in REALISTIC if not p.endswith("fault_free_120s.yaml")]
CASES = {
    "realistic-96": {"args": [*FORTY, "--seeds", "2"], "target": 1.7,
                     "what": "12 realistic 40 s scenarios x 2 seeds x 4 controllers"},
    "family-168": {"args": [str(ROOT / "scenarios" / "families" / "rudder_hardover_grid.yaml"), "--seeds", "1"],
                   "target": 1.7, "what": "the rudder-hardover-grid family: 42 realistic 40 s members x 4 controllers"},
    "readme": {"args": [*REALISTIC, "--seeds", "10", "--controllers", "indi,active-ftc"], "target": 1.5,
               "what": "README example: scenarios/realistic/*.yaml --seeds 10 --controllers indi,active-ftc"},
}


def _cpu_jiffies() -> tuple[int, int]:
    """(busy, total) jiffies of the whole machine from /proc/stat ((0, 0) where there is none)."""
    try:
        with open("/proc/stat", encoding="ascii") as f:
            vals = [int(v) for v in f.readline().split()[1:]]
    except OSError:
        return 0, 0
    idle = vals[3] + (vals[4] if len(vals) > 4 else 0)
    return sum(vals[:8]) - idle, sum(vals[:8])


def busy_cores(probe_s: float = 3.0) -> float:
    """How many cores the machine keeps busy over ``probe_s`` seconds while this script only sleeps."""
    b0, t0 = _cpu_jiffies()
    time.sleep(probe_s)
    b1, t1 = _cpu_jiffies()
    return (os.cpu_count() or 1) * (b1 - b0) / (t1 - t0) if t1 > t0 else 0.0


def wait_for_quiet(max_load: float, max_wait_s: float, max_busy: float, first: bool) -> dict:
    """Before the first measurement: while the 1-minute load is above ``max_load``, wait 60 s. Before
    every measurement: while other processes keep more than ``max_busy`` cores busy (a 3 s probe; the
    load average also counts this script's previous measurement for minutes), wait 30 s. At most
    ``max_wait_s`` in all; returns the load averages, the probe and the seconds waited."""
    waited = 0.0
    load = os.getloadavg()
    print(f"  load average before: {load[0]:.2f} {load[1]:.2f} {load[2]:.2f}", flush=True)
    while first and load[0] > max_load and waited < max_wait_s:
        print(f"  1-minute load {load[0]:.2f} > {max_load}: waiting 60 s", flush=True)
        time.sleep(60)
        waited += 60
        load = os.getloadavg()
        print(f"  load average: {load[0]:.2f} {load[1]:.2f} {load[2]:.2f}", flush=True)
    load_ok = load[0] <= max_load
    busy = busy_cores()
    while busy > max_busy and waited < max_wait_s:
        print(f"  other processes keep {busy:.2f} cores busy (> {max_busy}): waiting 30 s", flush=True)
        time.sleep(30)
        waited += 30 + 3
        busy = busy_cores()
    load = os.getloadavg()
    quiet = busy <= max_busy and (load_ok or not first)
    print(f"  load average at start: {load[0]:.2f} {load[1]:.2f} {load[2]:.2f}; other processes' CPU "
          f"{busy:.2f} cores (3 s probe)" + ("" if quiet else f"; waited {waited:.0f} s: measuring anyway, "
                                                               "the ratio is doubtful"), flush=True)
    return {"load": [round(x, 2) for x in load], "busy_before": round(busy, 2), "waited_s": waited, "quiet": quiet}


def fly(case: str, workers: int, tmp: Path, gate: dict) -> dict:
    """One campaign through the CLI; its figures."""
    out = tmp / f"{case}-w{workers}"
    argv = [sys.executable, "-m", "aftc_flight.cli", "campaign", *CASES[case]["args"], "--workers", str(workers),
            "--out", str(out), "--force", "-q", "--no-plots"]
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(ROOT), *filter(None, [os.environ.get("PYTHONPATH")])])}
    env.pop("DASK_SCHEDULER_ADDRESS", None)
    print(f"{case}, {workers} worker(s):", flush=True)
    quiet = wait_for_quiet(**gate, first=False)
    b0, t0j = _cpu_jiffies()
    t0 = time.perf_counter()
    proc = subprocess.run(argv, cwd=ROOT, env=env, capture_output=True, text=True)
    cmd_wall = time.perf_counter() - t0
    b1, t1j = _cpu_jiffies()
    if proc.returncode != 0:
        raise SystemExit(f"campaign failed (exit {proc.returncode}):\n{proc.stdout}\n{proc.stderr}")
    doc = json.loads((out / "campaign.json").read_text(encoding="utf-8"))
    info = doc["run_info"]["wall_time_s"]
    n = len(doc["runs"])
    ncpu = os.cpu_count() or 1
    cores = ncpu * (b1 - b0) / (t1j - t0j) if t1j > t0j else float("nan")
    session = float(info["total"])
    runner = [float(x) for x in info["runner"] if isinstance(x, (int, float))]
    rec = {"case": case, "workers": workers, "flights": n, "status": doc["status"],
           "load_before": quiet["load"], "others_cores_before": quiet["busy_before"],
           "waited_s": quiet["waited_s"], "quiet": quiet["quiet"],
           "session_wall_s": session, "command_wall_s": round(cmd_wall, 3), "runs_per_s": n / session,
           "runs_per_s_command": n / cmd_wall, "machine_cores_busy": round(cores, 2),
           "wall_per_run_s": session * workers / n, "runner_per_run_s": statistics.fmean(runner),
           "runner_median_s": statistics.median(runner),
           "cluster_wait_s": doc["run_info"].get("cluster_wait_s"),
           "engines": sorted({str(r.get("engine")) for r in doc["runs"]})}
    print(f"  {n} flights, status {doc['status']}: session {session:.2f} s ({rec['runs_per_s']:.2f} runs/s), "
          f"command {cmd_wall:.2f} s; machine busy {cores:.2f} cores; runner mean "
          f"{rec['runner_per_run_s'] * 1e3:.1f} ms/run; engines {', '.join(rec['engines'])}", flush=True)
    return rec


def loop_time_per_run(repeat: int = 3) -> dict:
    """Mean over the 40 s realistic scenarios x controllers (median of ``repeat``) of the runner's time
    for the full flight, for a one-step flight, and their difference (the loop)."""
    from aftc_flight import plants
    from aftc_flight.scenario import load_scenario

    runner = plants.load_runner("yf22")
    full, short = [], []
    for path in FORTY:
        sc = load_scenario(path)
        one = sc.model_copy(update={"duration_s": sc.dt_s})
        for ctrl in sc.controllers:
            runner.run(one, ctrl, seed=0, sinks=(), progress=None)  # kernels loaded before timing
            f = [runner.run(sc, ctrl, seed=0, sinks=(), progress=None).wall_time_s for _ in range(repeat)]
            s = [runner.run(one, ctrl, seed=0, sinks=(), progress=None).wall_time_s for _ in range(repeat)]
            full.append(statistics.median(f))
            short.append(statistics.median(s))
    return {"runner_full_s": statistics.fmean(full), "runner_one_step_s": statistics.fmean(short),
            "loop_s": statistics.fmean(full) - statistics.fmean(short), "flights": len(full)}


def main() -> int:
    ap = argparse.ArgumentParser(description="campaign runs/s with 1 and 2 local workers, their ratio, "
                                             "and the per-run overhead")
    ap.add_argument("--repeat", type=int, default=1, help="measure each case N times (1, 2, 1, 2, ...)")
    ap.add_argument("--only", choices=sorted(CASES), action="append", help="only this case (repeatable)")
    ap.add_argument("--max-load", type=float, default=0.7, help="wait while the 1-minute load is above this")
    ap.add_argument("--max-wait", type=float, default=600.0, help="wait at most this long (s) per measurement")
    ap.add_argument("--max-busy", type=float, default=0.25,
                    help="wait while other processes keep more cores than this busy (3 s probe)")
    ap.add_argument("--json", metavar="PATH", help="also write the figures to PATH")
    args = ap.parse_args()
    cases = args.only or list(CASES)
    print(f"aftc-flight campaign parallel efficiency on {os.cpu_count()} CPU(s), Python "
          f"{sys.version.split()[0]}, tree {ROOT}", flush=True)
    print("loop time per 40 s flight (in-process, full flight minus one-step flight):", flush=True)
    gate = {"max_load": args.max_load, "max_wait_s": args.max_wait, "max_busy": args.max_busy}
    wait_for_quiet(**gate, first=True)
    loop = loop_time_per_run()
    print(f"  runner {loop['runner_full_s'] * 1e3:.1f} ms, one-step runner {loop['runner_one_step_s'] * 1e3:.1f} ms, "
          f"loop {loop['loop_s'] * 1e3:.1f} ms (mean over {loop['flights']} scenario x controller)", flush=True)
    results: list[dict] = []
    with tempfile.TemporaryDirectory(prefix="bench-campaign-") as tmp:
        for case in cases:
            for _ in range(args.repeat):
                for w in (1, 2):
                    results.append(fly(case, w, Path(tmp), gate))
    print()
    print(f"{'campaign':<14}{'flights':>8}{'workers':>8}{'load 1m':>8}{'others':>7}{'busy cores':>11}{'session s':>10}"
          f"{'cluster s':>10}{'runs/s':>8}{'command s':>10}{'wall/run ms':>12}{'runner ms':>10}{'machinery ms':>13}"
          f"{'overhead ms':>12}")
    for r in results:
        over = r["wall_per_run_s"] - loop["loop_s"]
        r["overhead_per_run_s"] = over
        print(f"{r['case']:<14}{r['flights']:>8}{r['workers']:>8}{r['load_before'][0]:>8.2f}{r['others_cores_before']:>7.2f}"
              f"{r['machine_cores_busy']:>11.2f}{r['session_wall_s']:>10.2f}"
              f"{(r['cluster_wait_s'] if r['cluster_wait_s'] is not None else float('nan')):>10.2f}{r['runs_per_s']:>8.2f}"
              f"{r['command_wall_s']:>10.2f}{r['wall_per_run_s'] * 1e3:>12.1f}{r['runner_per_run_s'] * 1e3:>10.1f}"
              f"{(r['wall_per_run_s'] - r['runner_per_run_s']) * 1e3:>13.1f}{over * 1e3:>12.1f}")
    print(f"(others: cores other processes kept busy just before; busy cores: the whole machine during the "
          f"measurement; cluster s: the session's wait for its cluster (run_info.cluster_wait_s); machinery = wall "
          f"per run and worker - runner per run (cluster, scheduling, records, log); overhead = wall per run and "
          f"worker - loop {loop['loop_s'] * 1e3:.1f} ms (machinery + the runner's set-up and metrics); wall per run "
          f"= session wall x workers / flights)")
    summary = []
    for case in cases:
        one = [r for r in results if r["case"] == case and r["workers"] == 1]
        two = [r for r in results if r["case"] == case and r["workers"] == 2]
        for i, (a, b) in enumerate(zip(one, two)):
            ratio = b["runs_per_s"] / a["runs_per_s"]
            ratio_cmd = b["runs_per_s_command"] / a["runs_per_s_command"]
            target = CASES[case]["target"]
            summary.append({"case": case, "repeat": i, "ratio": ratio, "ratio_command": ratio_cmd,
                            "target": target, "met": ratio >= target})
            print(f"{case} ({CASES[case]['what']}): 2 workers / 1 worker = {ratio:.2f}x runs/s "
                  f"(target >= {target}x: {'met' if ratio >= target else 'NOT met'}); "
                  f"over the whole command {ratio_cmd:.2f}x; 1-minute load before {a['load_before'][0]:.2f} / "
                  f"{b['load_before'][0]:.2f}, other processes {a['others_cores_before']:.2f} / "
                  f"{b['others_cores_before']:.2f} cores" + ("" if a["quiet"] and b["quiet"] else " (NOT quiet)"))
    for case in cases:
        mine = [x for x in summary if x["case"] == case]
        if len(mine) > 1:
            med = statistics.median(x["ratio"] for x in mine)
            each = ", ".join(f"{x['ratio']:.2f}" for x in mine)
            verdict = "met" if med >= CASES[case]["target"] else "NOT met"
            print(f"{case}: median ratio over {len(mine)} repeats {med:.2f}x (each: {each}; "
                  f"target >= {CASES[case]['target']}x: {verdict})")
    if args.json:
        Path(args.json).write_text(json.dumps({"loop": loop, "runs": results, "ratios": summary}, indent=2) + "\n",
                                   encoding="utf-8")
        print(f"figures: {args.json}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
