"""Campaign results: the Parquet file, rates next to every mean, paired comparisons, plots, ``show``,
and what is printed when nothing is a terminal."""

from __future__ import annotations

import json
import re
import subprocess
import sys
from pathlib import Path

import pytest

from aftc_flight import campaign as cp
from aftc_flight import cli
from aftc_flight.campaign.parquet import read_parquet
from aftc_flight.campaign.stats import faulted_axis, paired_comparisons

REPO = Path(__file__).resolve().parents[2]
LFC = REPO / "scenarios" / "lfc"
FAKE_CLI = Path(__file__).resolve().parent / "fake_cli.py"


def _doc(out: Path) -> dict:
    return json.loads((out / cp.CAMPAIGN_FILE).read_text(encoding="utf-8"))


def test_parquet_round_trip_one_row_per_run(tmp_path):
    pytest.importorskip("pyarrow")
    out = tmp_path / "c"
    assert cli.main(["campaign", str(LFC / "attack_step_noisy.yaml"), "--seed-list", "2,5", "--controllers",
                     "lqr,resilient", "--out", str(out), "-q", "--no-plots"]) == 0
    doc, rows = _doc(out), read_parquet(out / cp.PARQUET_FILE)
    assert len(rows) == len(doc["runs"]) == 4
    for row, run in zip(rows, doc["runs"]):
        assert (row["scenario"], row["seed"], row["controller"], row["status"]) == (
            run["scenario"], run["seed"], run["controller"], run["status"])
        assert row["metrics.tracking_rmse.x3_pu"] == run["metrics"]["tracking_rmse"]["x3_pu"]
        assert row["faulted_axis"] == "x3_pu" and row["faulted_axis_rmse"] == run["metrics"]["tracking_rmse"]["x3_pu"]


def _run(scenario, seed, ctrl, status, rmse, group="g", params=None):
    return {"scenario": scenario, "group": group, "seed": seed, "controller": ctrl, "status": status,
            "faulted_axis": "mu_deg", "faulted_axis_rmse": rmse, "params": params or {},
            "metrics": {"tracking_rmse": {"mu_deg": rmse}}, "fault_free_s": 0.0}


def test_aggregates_state_loss_of_control_and_error_rates_next_to_every_mean():
    runs = [_run("s", 0, "ndi", "ok", 2.0), _run("s", 1, "ndi", "diverged", 90.0), _run("s", 2, "ndi", "crashed", 50.0),
            _run("s", 3, "ndi", "error", None), _run("s", 4, "ndi", "not_run", None)]
    a = cp.aggregate_runs(runs)
    assert a["rates"]["ended"] == 4 and a["rates"]["loss_of_control_rate"] == 0.5
    assert a["rates"]["diverged_rate"] == 0.25 and a["rates"]["error_rate"] == 0.25
    st = a["tracking_rmse"]["mu_deg"]
    assert st["mean"] == 2.0 and st["n"] == 1 and st["loss_of_control_rate"] == 0.5 and st["error_rate"] == 0.25
    assert a["faulted_axis"]["rmse"]["mean"] == 2.0 and a["faulted_axis"]["rmse"]["loss_of_control_rate"] == 0.5


def test_paired_comparisons_on_the_same_scenario_and_seed():
    runs = [_run("s", 0, "ndi", "ok", 2.0), _run("s", 0, "active-ftc", "ok", 0.5),
            _run("s", 1, "ndi", "ok", 4.0), _run("s", 1, "active-ftc", "ok", 4.0),
            _run("s", 2, "ndi", "diverged", 80.0), _run("s", 2, "active-ftc", "ok", 1.0),
            _run("s", 3, "ndi", "ok", 1.0), _run("s", 3, "active-ftc", "crashed", 9.0),
            _run("s", 4, "ndi", "ok", 1.0)]  # no partner: not a pair
    (p,) = paired_comparisons(runs, [("g", ["active-ftc", "ndi"])])
    assert (p["controller"], p["versus"], p["flights"]) == ("active-ftc", "ndi", 4)
    q = p["faulted_axis_rmse_ratio"]
    assert q["n"] == 2 and q["min"] == 0.25 and q["max"] == 1.0 and q["geometric_mean"] == pytest.approx(0.5)
    assert q["share_at_most_0_5"] == 0.5 and q["share_below_1"] == 0.5
    assert p["lost_control"] == {"active-ftc_only": 1, "ndi_only": 1, "both": 0, "neither": 2}


def test_faulted_axis_of_each_plant():
    yf = ["beta_deg", "alpha_deg", "mu_deg"]
    assert faulted_axis(["aileron_left"], yf) == "mu_deg" and faulted_axis(["stabilator_right"], yf) == "alpha_deg"
    assert faulted_axis(["rudder"], yf) == "beta_deg" and faulted_axis(["q"], yf) == "alpha_deg"
    assert faulted_axis([], yf) is None
    assert faulted_axis(["x3"], ["x1_pu", "x3_pu"]) == "x3_pu"
    assert faulted_axis(["u_h2"], ["p_h2_atm", "p_o2_atm"]) == "p_h2_atm"


def test_family_envelopes_box_plots_and_show(fake, tmp_path, capsys):
    family = tmp_path / "fam.yaml"
    family.write_text(f"""family: fam
base: {LFC / 'attack_step.yaml'}
vary:
  faults[0].shape.amplitude_pu: {{grid: [0.5, 1.0, 1.5]}}
  duration_s: {{grid: [4.0, 5.0]}}
""", encoding="utf-8")
    out = tmp_path / "c"
    assert cli.main(["campaign", str(family), "--seeds", "2", "--controllers", "lqr,resilient", "--out", str(out),
                     "-q"]) == 0
    doc = _doc(out)
    assert len(doc["runs"]) == 6 * 2 * 2 and {r["group"] for r in doc["runs"]} == {"fam"}
    assert doc["runs"][0]["params"] == {"faults[0].shape.amplitude_pu": 0.5, "duration_s": 4.0}
    assert [a["scenario"] for a in doc["aggregates"]] == ["fam", "fam"]
    assert {p.name for p in out.glob("*.png")} == {"boxplots.png", "boxplots_fam.png", "envelope_fam.png"}
    rows = read_parquet(out / cp.PARQUET_FILE)
    assert rows[0]["param.faults[0].shape.amplitude_pu"] == 0.5
    capsys.readouterr()
    (out / "envelope_fam.png").unlink()
    assert cli.main(["show", str(out), "--plots"]) == 0
    shown = capsys.readouterr().out
    assert "envelope_fam.png" in shown and "paired" in shown and (out / "envelope_fam.png").exists()


def test_piped_progress_lines_full_tables_and_quiet(make_scenario, tmp_path):
    sc = make_scenario("slow", duration_s=0.3, name="a-scenario-with-a-rather-long-name-that-would-be-wrapped")
    out = tmp_path / "c"
    proc = subprocess.run([sys.executable, str(FAKE_CLI), "campaign", str(sc), "--seeds", "12", "--out", str(out),
                           "--progress-interval", "0.2"], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    lines = [ln for ln in proc.stderr.splitlines() if re.search(r"campaign: \d+/24 runs \(\d+ %\), [\d.]+ runs/s, ETA", ln)]
    assert len(lines) >= 2, proc.stderr
    assert re.search(r"campaign: 24/24 runs, 24 in [\d.]+ s", proc.stderr)
    name = "a-scenario-with-a-rather-long-name-that-would-be-wrapped"
    rows = [ln for ln in proc.stdout.splitlines() if name in ln]
    assert len(rows) >= 4 and any(len(ln) > 80 for ln in rows)  # whole rows, never cut at 80 columns
    quiet = subprocess.run([sys.executable, str(FAKE_CLI), "campaign", "--resume", str(out), "-q"],
                           capture_output=True, text=True, timeout=120)
    assert quiet.returncode == 0 and quiet.stderr == ""
    assert quiet.stdout.count("\n") == 1 and str(out / cp.CAMPAIGN_FILE) in quiet.stdout


def test_plot_axes_name_their_units_and_colour_bars_are_labelled():
    from aftc_flight.campaign.plots import axis_label, boxplot_figure, envelope_figure, unit_of

    assert axis_label("initial.airspeed_mps") == "initial.airspeed_mps [m/s]"
    assert axis_label("faults[0].shape.amplitude_deg") == "faults[0].shape.amplitude_deg [deg]"
    assert axis_label("environment.turbulence") == "environment.turbulence"
    assert unit_of("x3_pu") == "pu" and unit_of("mu_deg") == "deg" and unit_of("initial.altitude_m") == "m"
    runs = [{"scenario": f"f-{k}", "group": "f", "seed": 0, "controller": c, "status": "ok",
             "faulted_axis": "beta_deg", "faulted_axis_rmse": 1.0 + k + (c == "ndi"),
             "params": {"faults[0].shape.amplitude_deg": 5 * (k % 3), "initial.airspeed_mps": 30 + 10 * (k // 3)}}
            for k in range(6) for c in ("ndi", "indi")]
    fig = envelope_figure(runs, ["faults[0].shape.amplitude_deg", "initial.airspeed_mps"], "f")
    heat = [ax for ax in fig.axes if ax.get_xlabel()]
    assert heat and all(ax.get_xlabel().endswith("[deg]") and ax.get_ylabel().endswith("[m/s]") for ax in heat)
    bars = [ax for ax in fig.axes if not ax.get_xlabel() and ax.get_ylabel()]  # colour bars
    assert {ax.get_ylabel() for ax in bars} == {"RMSE ratio indi / ndi (< 1: better)", "lost control / runs ended"}
    box = boxplot_figure(runs, "t").axes[0]
    assert box.get_ylabel().startswith("faulted-axis RMSE [deg]")


def test_envelope_bins_share_the_flights_evenly():
    import numpy as np

    from aftc_flight.campaign.plots import N_BINS, _levels

    rng = np.random.default_rng(0)
    for xs, first in ((rng.uniform(0, 30, 600), "0.0"), (np.exp(rng.uniform(np.log(100), np.log(3000), 600)), "100")):
        labels, level = _levels(list(xs))
        counts = np.bincount([level(x) for x in xs], minlength=N_BINS)
        assert len(labels) == N_BINS and labels[0].startswith(first) and counts.min() > 0.5 * counts.mean(), labels
    assert _levels(["none", "light", "moderate", "light"])[0] == ["light", "moderate", "none"]
