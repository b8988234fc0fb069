"""Fault-severity sweep of the realistic YF-22 cases: where does the active FTC halve NDI, and where not?

Usage: ``python scripts/severity_sweep.py [-j N] [--seeds 7,1,2] [FAMILY ...]`` (default: every family
below, the scenarios' own seed 7, 2 worker processes).

Each family is one shipped scenario of ``scenarios/realistic/`` with its fault's size swept (nothing
else changes: same turbulence, noise, model error, commands, gains and thresholds, which are chosen
once for the plant). Per size the table prints the plain RMSE (seed eq. 4.31, deg, against the
command) on the faulted axis for active FTC / NDI / INDI, the active/NDI ratio (at most
``0.5`` when the active FTC halves NDI's error), whether each controller stayed in control (``*`` =
lost control, RMSE up to the loss; ``~`` = left the aircraft data's envelope, flown to the end), and
the active FTC's detection delay from the fault's onset. The last line of a family says from which
size on the ratio stays at or below 0.5 ("halves NDI from"), or that it never does in the swept range.

Several seeds (``--seeds``) give the mean ratio and its spread (min..max) over the seeds instead of
one flight. Deterministic: each run is seeded.

The sizes are those of the shipped scenarios plus the range a user would try: biases and stuck
positions of 1-10°, a rudder runaway from 5° to the 30° stop (a hardover to the stop is the
textbook hardover), a rudder loss of effectiveness of 30-100 %, elevator triangles of 2-10° peak.
"""

from __future__ import annotations

import argparse
import math
import sys
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "scripts"))

from realistic_table import faulted_axis  # noqa: E402

DEG = math.pi / 180.0
CONTROLLERS = ("active-ftc", "ndi", "indi")

#: family -> (scenario stem, unit of the printed size, sizes, factor to the shape's SI amplitude)
FAMILIES = {
    "aileron_bias": ("aileron_bias_step", "deg", (1.0, 2.0, 3.0, 5.0, 8.0), DEG),
    "aileron_stuck": ("aileron_right_stuck", "deg", (1.0, 3.0, 5.0, 10.0), DEG),
    "elevator_triangle": ("elevator_triangle", "deg", (2.0, 4.0, 6.0, 10.0), DEG),
    "rudder_hardover": ("rudder_hardover", "deg", (5.0, 10.0, 15.0, 20.0, 25.0, 30.0), DEG),
    "rudder_loe": ("rudder_loe", "frac", (0.3, 0.6, 0.8, 0.9, 1.0), 1.0),
}


def sized(scenario, amplitude_si: float):
    """``scenario`` with its (single) fault's shape amplitude replaced (SI units)."""
    f = scenario.faults[0]
    shape = f.shape.model_copy(update={"amplitude": amplitude_si})
    return scenario.model_copy(update={"faults": [f.model_copy(update={"shape": shape})]})


def _one(job: tuple[str, float, str, int]) -> dict:
    from aftc_flight.flight import runner
    from aftc_flight.scenario import load_scenario

    stem, amp_si, ctrl, seed = job
    sc = sized(load_scenario(ROOT / "scenarios" / "realistic" / f"{stem}.yaml"), amp_si)
    sc = sc.model_copy(update={"seed": seed})
    r = runner.run(sc, ctrl)
    axis = faulted_axis(sc.faults[0].channel)
    det = r.metrics.get("detection", {}) if ctrl == "active-ftc" else {}
    delays = [d.get("detection_delay_from_onset_s") for d in det.values()]
    return {"status": r.status, "rmse": r.metrics["tracking_rmse"][axis],
            "delay": min((d for d in delays if d is not None), default=None) if delays else None}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("families", nargs="*", help=f"families (default all: {', '.join(FAMILIES)})")
    ap.add_argument("-j", "--jobs", type=int, default=2, help="worker processes (default 2)")
    ap.add_argument("--seeds", default="7", help="comma-separated seeds (default 7, the scenarios' seed)")
    a = ap.parse_args(argv)
    unknown = [f for f in a.families if f not in FAMILIES]
    if unknown:
        print(f"error: unknown family {unknown[0]!r}; known: {', '.join(FAMILIES)}", file=sys.stderr)
        return 2
    try:
        seeds = [int(s) for s in a.seeds.split(",") if s.strip()]
    except ValueError:
        print(f"error: --seeds {a.seeds!r}: comma-separated integers expected", file=sys.stderr)
        return 2
    fams = a.families or list(FAMILIES)
    jobs = [(FAMILIES[f][0], x * FAMILIES[f][3], c, s) for f in fams for x in FAMILIES[f][2]
            for c in CONTROLLERS for s in seeds]
    with ProcessPoolExecutor(max_workers=max(1, a.jobs)) as ex:
        res = dict(zip(jobs, ex.map(_one, jobs)))

    print(f"seeds {', '.join(map(str, seeds))}; plain RMSE (4.31) in deg on the faulted axis"
          + (" (mean over seeds)" if len(seeds) > 1 else "") + "; * = lost control in at least one run, "
          "~ = left the aircraft data's envelope (flown to the end) in at least one")
    print(f"{'family':18s} {'size':>6s} {'active':>8s} {'ndi':>8s} {'indi':>8s} {'act/ndi':>8s} "
          f"{'range':>11s} {'detect':>7s}")
    for f in fams:
        stem, unit, sizes, k = FAMILIES[f]
        halving = []
        for x in sizes:
            rows = {c: [res[(stem, x * k, c, s)] for s in seeds] for c in CONTROLLERS}

            def cell(c: str) -> str:
                v = sum(r["rmse"] for r in rows[c]) / len(seeds)
                lost = any(r["status"] not in ("ok", "left_envelope") for r in rows[c])
                left = any(r["status"] == "left_envelope" for r in rows[c])
                return f"{v:7.2f}" + ("*" if lost else "~" if left else " ")

            ratios = [a_["rmse"] / n["rmse"] for a_, n in zip(rows["active-ftc"], rows["ndi"])]
            mean_r = sum(ratios) / len(ratios)
            halving.append(max(ratios) <= 0.5)
            dl = [r["delay"] for r in rows["active-ftc"] if r["delay"] is not None]
            det = f"{max(dl):6.2f}s" if dl else "      -"
            rng = f"{min(ratios):.2f}..{max(ratios):.2f}" if len(seeds) > 1 else ""
            print(f"{f:18s} {x:5g}{'°' if unit == 'deg' else ' '} {cell('active-ftc')} {cell('ndi')} "
                  f"{cell('indi')} {mean_r:8.2f} {rng:>11s} {det}")
        first = next((i for i in range(len(sizes)) if all(halving[i:])), None)
        what = (f"from {sizes[first]:g}{'°' if unit == 'deg' else ''} on" if first is not None
                else "nowhere in the swept range")
        print(f"{'':18s} active FTC halves NDI (every seed): {what}")
    return 0


if __name__ == "__main__":
    import os

    os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
    raise SystemExit(main())
