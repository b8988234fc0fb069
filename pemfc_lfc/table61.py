"""The seed's Table 6.1 (LFC, RMSE of detection, resilient control and LQR) next to our values.

``python -m pemfc_lfc.table61`` runs scenarios I-III (``scenarios/lfc/attack_*.yaml``) with both
controllers and prints the table. Definitions (the seed does not define its control columns):

* detection: RMSE (6.37) of ``α - O_s`` on the attacked channel(s), from the ``resilient`` run,
  over the whole run (S = every sample), mean over the two attacked states in scenario III;
* resilient control / LQR: RMSE of the *true* attacked state from its set-point 0 (no load change
  in these scenarios, so the attack-free trajectory is 0), same averaging.
"""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Sequence

from aftc_flight.data import SCENARIOS_DIR

#: Seed Table 6.1 [V seed]: (detection, resilient control, LQR).
SEED_TABLE_6_1 = {
    "I": (0.0681, 0.3144, 0.9603),
    "II": (0.1219, 0.2792, 0.7076),
    "III": (0.0952, 0.3435, 1.0489),
}

SCENARIO_FILES = {"I": "attack_step.yaml", "II": "attack_sine.yaml", "III": "attack_square.yaml"}


def default_scenario_dir() -> Path:
    """The shipped ``scenarios/lfc`` (package data of ``aftc_flight``)."""
    return SCENARIOS_DIR / "lfc"


def table_6_1(scenario_dir: str | Path | None = None) -> list[dict]:
    """Run scenarios I-III with ``lqr`` and ``resilient``; one row per scenario.

    Returns
    -------
    list of dict
        Keys ``scenario, detection, resilient, lqr, ratio`` and ``seed_*`` for the seed's values.
    """
    from aftc_flight.scenario import load_scenario

    from . import lfc_runner

    base = Path(scenario_dir) if scenario_dir is not None else default_scenario_dir()
    rows = []
    for label, fname in SCENARIO_FILES.items():
        sc = load_scenario(base / fname)
        res = lfc_runner.run(sc, "resilient", seed=sc.seed)
        lqr = lfc_runner.run(sc, "lqr", seed=sc.seed)
        det = res.metrics["detection_rmse_mean"]
        r_res = res.metrics["attacked_state_rmse_mean"]
        r_lqr = lqr.metrics["attacked_state_rmse_mean"]
        sd, sr, sl = SEED_TABLE_6_1[label]
        rows.append({
            "scenario": label, "detection": det, "resilient": r_res, "lqr": r_lqr, "ratio": r_res / r_lqr,
            "seed_detection": sd, "seed_resilient": sr, "seed_lqr": sl, "seed_ratio": sr / sl,
            "status": (res.status, lqr.status),
            "false_alarms": res.metrics["false_alarms"]["count"],
        })
    return rows


def format_table_6_1(rows: Sequence[dict]) -> str:
    """Text table in the seed's layout, ours / seed in each cell."""
    lines = [
        "Table 6.1 (seed layout): RMSE, ours / seed",
        f"{'Anomaly':<14}{'RMSE in AD':>22}{'RMSE resilient':>22}{'RMSE LQR':>22}{'resilient/LQR':>22}",
    ]
    for r in rows:
        star = "*" if r["scenario"] == "III" else ""
        lines.append(
            f"{'Scenario ' + r['scenario'] + star:<14}"
            f"{r['detection']:>12.4f} / {r['seed_detection']:<7.4f}"
            f"{r['resilient']:>12.4f} / {r['seed_resilient']:<7.4f}"
            f"{r['lqr']:>12.4f} / {r['seed_lqr']:<7.4f}"
            f"{r['ratio']:>12.3f} / {r['seed_ratio']:<7.3f}"
        )
    lines.append("* mean of the two attacked states (3 and 8).")
    lines.append("AD: RMSE of alpha - O_s (6.37) in the resilient run; control columns: RMSE of the true")
    lines.append("attacked state from 0. Model: PLANT_DATA two-area system, not the seed's (unavailable).")
    return "\n".join(lines)


def main(argv: Sequence[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    rows = table_6_1(argv[0] if argv else None)
    print(format_table_6_1(rows))
    return 0


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
