"""Print the seed-style RMSE tables (Tables 4.1–4.3) for the three paper scenarios, every controller.

Usage: ``python scripts/compare_paper.py [scenario.yaml ...]`` (default: scenarios/paper/*_triangle.yaml).
Until the ``aftc-flight compare`` CLI exists. Runs each controller once (deterministic, seed 1).
"""

from __future__ import annotations

import sys
from pathlib import Path

from aftc_flight.flight import runner
from aftc_flight.scenario import load_scenario

ROOT = Path(__file__).resolve().parents[1]
SEED_TABLES = {  # READING.md: beta / alpha / mu, seed Tables 4.1-4.3
    "aileron": {"active-ftc": (0.0061, 0.1036, 0.0208), "adaptive-ftc": (0.0956, 17.58, 2.0746),
                "ndi": (14.615, 14.700, 491.04)},
    "elevator": {"active-ftc": (0.00004, 0.0922, 0.000346), "adaptive-ftc": (0.0026, 17.23, 0.0282),
                 "ndi": (0.000343, 2.4885, 0.00036)},
    "rudder": {"active-ftc": (0.0201, 0.1036, 0.0033), "adaptive-ftc": (0.0998, 17.51, 0.1430),
               "ndi": (5.9077, 0.1090, 11.35)},
}
CONTROLLERS = ("active-ftc", "adaptive-ftc", "ndi", "indi")


def main(paths: list[str]) -> int:
    if any(p in ("-h", "--help") for p in paths):
        print(__doc__.strip())
        print("\nThe realistic set: python scripts/realistic_table.py (faulted-axis table, detection, false alarms).")
        return 0
    paths = paths or [str(ROOT / "scenarios" / "paper" / f"{c}_triangle.yaml") for c in SEED_TABLES]
    for p in paths:
        sc = load_scenario(p)
        case = (next((c for c in SEED_TABLES if Path(p).stem == f"{c}_triangle"), None)
                if Path(p).resolve().parent.name == "paper" else None)
        what = "ours vs the seed's table" if case else "no seed counterpart"
        print(f"\n== {sc.name}  (RMSE deg, seed eq. 4.31; {what}) ==")
        print(f"{'controller':13s} {'status':9s} {'beta':>8s} {'alpha':>8s} {'mu':>8s}   "
              f"{'seed beta':>9s} {'seed alpha':>10s} {'seed mu':>8s}  FDI")
        rows = {}
        for c in CONTROLLERS:
            r = runner.run(sc, c, seed=1)
            rows[c] = r
            tr = r.metrics["tracking_rmse"]
            st = r.status if r.status == "ok" else f"{r.status}@{r.status_time_s:.1f}s"
            ref = SEED_TABLES.get(case, {}).get(c)
            refs = "  ".join(f"{v:9.4g}" for v in ref) if ref else f"{'-':>9s}  {'-':>10s} {'-':>8s}"
            fdi = ""
            if "detection" in r.metrics:
                d = r.metrics["detection"]
                delays = ", ".join(f"{k} {v['detection_delay_from_onset_s']:.2f}s from onset "
                                   f"({v['detection_delay_from_threshold_s']:+.2f}s from the threshold crossing)"
                                   if v["detection_s"] is not None else f"{k} missed" for k, v in d.items())
                est = {k: round(v, 3) for k, v in r.metrics["estimate_rmse_deg"].items() if v is not None}
                fdi = (f"delay {delays}; est RMSE {est} deg; false alarms "
                       f"{r.metrics['false_alarms']['count']}; isolation ok {r.metrics['isolation']['correct']}")
            print(f"{c:13s} {st:9s} {tr['beta_deg']:8.4f} {tr['alpha_deg']:8.4f} {tr['mu_deg']:8.4f}   {refs}  {fdi}")
        ftc = rows["active-ftc"].metrics["tracking_rmse"]
        for other in ("indi", "adaptive-ftc", "ndi"):
            o = rows[other]
            if o.status != "ok":
                continue
            wins = [f"{ax[:-4]} {o.metrics['tracking_rmse'][ax]:.4g} < {ftc[ax]:.4g}" for ax in ftc
                    if o.metrics["tracking_rmse"][ax] < ftc[ax]]
            if wins:
                print(f"  note: {other} beats active-ftc on " + ", ".join(wins))
    print("\nNDI/adaptive rows of a run that lost control are RMSE up to the loss (status column).")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
