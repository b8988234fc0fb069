"""``aftc-flight campaign``: aggregation functions, worker-count independence, failures counted, Ctrl-C.

The Dask-cluster, resume and kill tests are in test_campaign_dask.py, results and plots in
test_campaign_results.py."""

from __future__ import annotations

import json
import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from aftc_flight import campaign as cp
from aftc_flight import cli
from aftc_flight.results import read_timeseries_csv
from aftc_flight.scenario import scenario_sha256

REPO = Path(__file__).resolve().parents[2]
LFC = REPO / "scenarios" / "lfc"
FAKE_CLI = Path(__file__).resolve().parent / "fake_cli.py"


def _doc(out: Path) -> dict:
    return json.loads((out / cp.CAMPAIGN_FILE).read_text(encoding="utf-8"))


# ------------------------------------------------------------------------------------------ pure parts


def test_summary_stats_known_values_and_gaps():
    st = cp.summary_stats([4.0, None, 1.0, float("nan"), 3.0, 2.0, float("inf")])
    assert st["n"] == 4 and st["mean"] == 2.5 and st["min"] == 1.0 and st["max"] == 4.0
    assert st["std"] == pytest.approx(math.sqrt(5.0 / 3.0))  # sample std (ddof = 1)
    assert st["p95"] == pytest.approx(3.85)  # linear interpolation: 3 + 0.85 * (4 - 3)
    one = cp.summary_stats([7.0])
    assert one["n"] == 1 and one["mean"] == one["p95"] == 7.0 and one["std"] is None
    assert cp.summary_stats([]) == {"n": 0, "mean": None, "std": None, "min": None, "max": None, "p95": None}


def test_fault_free_time_merges_clips_and_handles_open_ends():
    assert cp.fault_free_time_s([], 20.0) == 20.0
    assert cp.fault_free_time_s([(3.0, math.inf)], 20.0) == 3.0
    assert cp.fault_free_time_s([(2.0, 6.0), (5.0, 8.0), (15.0, 30.0)], 20.0) == pytest.approx(20 - 6 - 5)
    assert cp.fault_free_time_s([(25.0, 30.0)], 20.0) == 20.0


def test_fault_records_prefer_matched_faults_over_alarm_records():
    m = {"detections": [{"channel": "x3", "detection_s": 3.0}, {"channel": "x5", "detection_s": 9.0}],
         "fault_detections": [{"channel": "x3", "detected": True, "delay_s": 0.1}]}
    assert cp.fault_records(m) == [{"channel": "x3", "detected": True, "delay_s": 0.1}]
    yf = {"detection": {"aileron": {"onset_s": 10.0, "detection_s": 10.5, "delay_s": 0.5}},
          "missed_detections": ["rudder"]}
    recs = {r["channel"]: r for r in cp.fault_records(yf)}
    assert recs["aileron"]["detected"] and recs["aileron"]["delay_s"] == 0.5 and not recs["rudder"]["detected"]


def _rec(status, rmse, delay=None, fa=0, free_s=1800.0, detected=True):
    metrics = {"tracking_rmse": {"x_pu": rmse},
               "fault_detections": [{"channel": "x", "detected": detected, "delay_s": delay}],
               "false_alarms": {"count": fa}}
    return {"scenario": "s", "controller": "c", "status": status, "metrics": metrics, "fault_free_s": free_s}


def test_aggregate_counts_failures_and_averages_only_ok_runs():
    runs = [_rec("ok", 1.0, 0.2, fa=1), _rec("ok", 3.0, 0.4, fa=2), _rec("ok", 2.0, detected=False),
            _rec("diverged", 100.0, 0.1, fa=50), _rec("crashed", 50.0), _rec("error", 9.0)]
    a = cp.aggregate_runs(runs)
    assert a["runs"] == 6 and a["diverged_or_crashed"] == 2
    assert a["status_counts"]["ok"] == 3 and a["status_counts"]["error"] == 1
    assert a["tracking_rmse"]["x_pu"]["mean"] == 2.0 and a["tracking_rmse"]["x_pu"]["max"] == 3.0
    assert a["detection"]["faults"] == 3 and a["detection"]["detected"] == 2
    assert a["detection"]["rate"] == pytest.approx(2 / 3)
    assert a["detection"]["delay_s"]["mean"] == pytest.approx(0.3)
    assert a["detection"]["delay_s"]["p95"] == pytest.approx(0.39)
    # 3 false alarms over 3 x 1800 s of fault-free time = 2 per hour
    assert a["false_alarms"]["total"] == 3 and a["false_alarms"]["per_hour"] == pytest.approx(2.0)
    none = cp.aggregate_runs([_rec("diverged", 1.0)])
    assert none["tracking_rmse"] == {} and none["detection"]["rate"] is None
    assert none["false_alarms"]["total"] is None and none["false_alarms"]["per_hour"] is None


# ------------------------------------------------------------------------------------------ the command


def test_one_and_two_workers_give_the_same_campaign(tmp_path):
    scen = [str(LFC / "attack_step_noisy.yaml"), str(LFC / "load_step.yaml")]
    args = ["campaign", *scen, "--seed-list", "4,7", "--controllers", "lqr,resilient", "--quiet"]
    assert cli.main([*args, "--workers", "1", "--out", str(tmp_path / "w1")]) == 0
    assert cli.main([*args, "--workers", "2", "--out", str(tmp_path / "w2")]) == 0
    a, b = _doc(tmp_path / "w1"), _doc(tmp_path / "w2")
    assert json.dumps(cp.comparable_campaign(a)) == json.dumps(cp.comparable_campaign(b))
    assert a["run_info"]["workers"] == 1 and b["run_info"]["workers"] == 2
    assert len(a["run_info"]["wall_time_s"]["runs"]) == 8 and a["run_info"]["wall_time_s"]["total"] > 0
    assert a["schema_version"] == cp.CAMPAIGN_SCHEMA_VERSION and a["status"] == "ok" and a["seeds"] == [4, 7]
    assert [s["sha256"] for s in a["scenarios"]] == [scenario_sha256(p) for p in scen]
    assert [(r["scenario"], r["seed"], r["controller"]) for r in a["runs"]] == [
        (s, seed, c) for s in ("lfc-attack-i-step-noisy", "lfc-load-step-no-attack") for seed in (4, 7)
        for c in ("lqr", "resilient")]
    assert all(r["status"] == "ok" and r["steps"] == 2001 and "wall_time_s" not in r for r in a["runs"])
    # the noisy scenario depends on the seed; its aggregates are the statistics of its runs
    noisy = [r["metrics"]["tracking_rmse"]["x3_pu"] for r in a["runs"]
             if r["scenario"] == "lfc-attack-i-step-noisy" and r["controller"] == "resilient"]
    assert noisy[0] != noisy[1]
    agg = next(g for g in a["aggregates"] if g["scenario"] == "lfc-attack-i-step-noisy" and g["controller"] == "resilient")
    assert agg["tracking_rmse"]["x3_pu"]["mean"] == pytest.approx(np.mean(noisy))
    assert agg["tracking_rmse"]["x3_pu"]["std"] == pytest.approx(np.std(noisy, ddof=1))
    assert agg["detection"]["rate"] == 1.0 and agg["false_alarms"]["total"] == 0
    assert agg["false_alarms"]["fault_free_s"] == sum(r["fault_free_s"] for r in a["runs"]
                                                      if r["scenario"] == agg["scenario"] and r["controller"] == "resilient")


def test_diverged_and_failing_runs_are_counted_not_fatal(fake, make_scenario, tmp_path, capsys):
    good = make_scenario("", name="good")
    bad = make_scenario("diverge", name="bad")
    out = tmp_path / "o"
    assert cli.main(["campaign", str(good), str(bad), "--seeds", "3", "--out", str(out), "--keep-timeseries"]) == 0
    doc = _doc(out)
    printed = capsys.readouterr().out
    assert "tracking RMSE" in printed and "bad" in printed
    aggs = {(g["scenario"], g["controller"]): g for g in doc["aggregates"]}
    assert aggs[("bad", "lqr")]["diverged_or_crashed"] == 3 and aggs[("bad", "lqr")]["tracking_rmse"] == {}
    assert aggs[("good", "lqr")]["status_counts"]["ok"] == 3 and aggs[("good", "lqr")]["tracking_rmse"]["alpha_deg"]["n"] == 3
    run = next(r for r in doc["runs"] if r["scenario"] == "bad")
    assert run["status"] == "diverged" and run["status_time_s"] == pytest.approx(2.0)
    ts = read_timeseries_csv(out / run["timeseries"])
    assert len(ts["time_s"]) == run["steps"] and "alpha_deg" in ts
    # a runner that raises is an 'error' run: the others are still flown, the command exits 3
    boom = make_scenario("raise", name="boom")
    assert cli.main(["campaign", str(good), str(boom), "--seeds", "1", "--out", str(tmp_path / "e"), "-q"]) == 3
    doc = _doc(tmp_path / "e")
    assert doc["status"] == "error"
    assert [r["status"] for r in doc["runs"]] == ["ok", "ok", "error", "error"]
    assert "fake runner failure" in doc["runs"][2]["message"]


def test_a_status_the_campaign_does_not_know_is_stored_and_counted(fake, make_scenario, tmp_path, capsys):
    """A runner newer than the campaign code may return a status of its own: the run ended, so it is
    persisted, counted under its name (with its rate) and never flown again by a resume."""
    odd = make_scenario("newstatus", name="odd")
    good = make_scenario("", name="good")
    out = tmp_path / "o"
    assert cli.main(["campaign", str(good), str(odd), "--seeds", "2", "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    doc = _doc(out)
    assert [r["status"] for r in doc["runs"]] == ["ok"] * 4 + ["left_the_test_envelope"] * 4
    assert len((out / cp.RUNS_FILE).read_text().splitlines()) == 8
    agg = next(a for a in doc["aggregates"] if a["scenario"] == "odd" and a["controller"] == "lqr")
    assert agg["status_counts"]["left_the_test_envelope"] == 2 and agg["rates"]["left_the_test_envelope_rate"] == 1.0
    assert agg["rates"]["ended"] == 2 and agg["rates"]["loss_of_control_rate"] == 0.0
    assert "left_the_test_envelope 2 (100 %)" in printed
    assert cli.main(["campaign", "--resume", str(out), "-q"]) == 0
    assert _doc(out)["run_info"]["resumed_runs"] == 8


@pytest.mark.parametrize("extra, words", [
    (["--seeds", "0"], "--seeds"),
    (["--seeds", "2", "--seed-list", "1"], "one of them"),
    (["--seed-list", "1,x"], "--seed-list"),
    (["--seed-list", "3,3"], "twice"),
    (["--workers", "0"], "--workers"),
    (["--controllers", "lqr,pid"], "unknown controller 'pid'"),
    (["--duration", "-1"], "--duration"),
])
def test_bad_options_are_one_line_and_exit_2(tmp_path, capsys, extra, words):
    out = tmp_path / "o"
    assert cli.main(["campaign", str(LFC / "attack_step.yaml"), "--out", str(out), *extra]) == cli.EXIT_BAD_INPUT
    err = capsys.readouterr().err.strip()
    assert words in err and len(err.splitlines()) == 1
    assert not out.exists()


def test_bad_scenario_and_existing_results_are_refused(tmp_path, capsys):
    broken = tmp_path / "broken.yaml"
    broken.write_text("name: b\nplant: lfc\nduration_s: -3\n", encoding="utf-8")
    assert cli.main(["campaign", str(broken), "--out", str(tmp_path / "o")]) == cli.EXIT_BAD_INPUT
    assert f"{broken}:3:" in capsys.readouterr().err
    sc = str(LFC / "attack_step.yaml")
    assert cli.main(["campaign", sc, sc]) == cli.EXIT_BAD_INPUT
    assert "twice" in capsys.readouterr().err
    out = tmp_path / "c"
    assert cli.main(["campaign", sc, "--seeds", "1", "--duration", "4", "--out", str(out), "-q"]) == 0
    assert cli.main(["campaign", sc, "--seeds", "1", "--out", str(out), "-q"]) == cli.EXIT_BAD_INPUT
    assert "--force" in capsys.readouterr().err
    assert _doc(out)["scenarios"][0]["truncated_from_s"] == 20.0


def test_ctrl_c_keeps_every_finished_run(make_scenario, tmp_path):
    """In-process (W = 1) with the fake runner: the run in flight ends 'interrupted', the rest 'not_run'."""
    out = tmp_path / "o"
    sc = make_scenario("slow", duration_s=1.0)  # about 0.2 s per run
    proc = subprocess.Popen([sys.executable, str(FAKE_CLI), "campaign", str(sc), "--seeds", "20", "--out", str(out)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 30
    while not (out / cp.CAMPAIGN_FILE).exists() and time.monotonic() < deadline:
        time.sleep(0.05)
    time.sleep(1.0)
    proc.send_signal(signal.SIGINT)
    _, stderr = proc.communicate(timeout=30)
    assert proc.returncode == cli.EXIT_INTERRUPTED, stderr
    assert "Traceback" not in stderr
    doc = _doc(out)
    statuses = [r["status"] for r in doc["runs"]]
    assert doc["status"] == "interrupted" and len(statuses) == 40
    n_ok = statuses.count("ok")
    assert n_ok >= 2 and set(statuses) <= {"ok", "interrupted", "not_run"} and statuses.count("interrupted") <= 1
    assert statuses[0] == "ok" and statuses[-1] == "not_run"  # flown in list order
    assert all(r["metrics"]["tracking_rmse"] and r["steps"] == 101 for r in doc["runs"] if r["status"] == "ok")
    assert doc["aggregates"][0]["status_counts"]["not_run"] > 0
    assert not [p for p in os.listdir(out) if p.endswith(".tmp")]


def test_sigterm_stops_parallel_workers_and_keeps_their_runs(tmp_path):
    """W = 2 on the real LFC runner: the workers see the stop request, finished runs stay in campaign.json.
    (Python engine: ~50 ms per run, so the 400 runs cannot all finish before the signal; compiled ones
    take a few ms.)"""
    out = tmp_path / "o"
    proc = subprocess.Popen([sys.executable, "-m", "aftc_flight.cli", "campaign", str(LFC / "attack_step.yaml"),
                             "--seeds", "400", "--workers", "2", "--out", str(out), "-q", "--engine", "python"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 30
    while time.monotonic() < deadline:
        if (out / cp.CAMPAIGN_FILE).exists() and any(r["status"] == "ok" for r in _doc(out)["runs"]):
            break
        time.sleep(0.1)
    proc.send_signal(signal.SIGTERM)
    _, stderr = proc.communicate(timeout=60)
    assert proc.returncode == cli.EXIT_INTERRUPTED, stderr
    doc = _doc(out)
    statuses = [r["status"] for r in doc["runs"]]
    assert doc["status"] == "interrupted" and statuses.count("ok") >= 1 and "not_run" in statuses
    assert set(statuses) <= {"ok", "interrupted", "not_run"} and statuses.count("interrupted") <= 2
    assert sum(g["status_counts"]["ok"] for g in doc["aggregates"]) == statuses.count("ok")
    assert all(r["metrics"]["tracking_rmse"] for r in doc["runs"] if r["status"] == "ok")


@pytest.mark.jsbsim
def test_yf22_short_campaign(tmp_path):
    out = tmp_path / "o"
    sc = REPO / "scenarios" / "paper" / "aileron_triangle.yaml"
    assert cli.main(["campaign", str(sc), "--seed-list", "1", "--controllers", "active-ftc", "--duration", "0.5",
                     "--out", str(out), "-q"]) == 0
    doc = _doc(out)
    (run,) = doc["runs"]
    assert run["status"] == "ok" and run["fault_free_basis"] == "scenario"
    assert run["fault_free_s"] == pytest.approx(run["sim_time_s"])  # the fault starts later
    assert set(doc["aggregates"][0]["tracking_rmse"]) == {"beta_deg", "alpha_deg", "mu_deg"}


def test_a_broken_executor_keeps_the_runs_that_came_back(tmp_path, monkeypatch, capsys):
    from aftc_flight.campaign import execute

    real = execute.run_in_process

    def breaks_after_two(specs, on_result, should_stop):
        real(specs[:2], on_result, should_stop)
        raise RuntimeError("the scheduler went away")

    monkeypatch.setattr(execute, "run_in_process", breaks_after_two)
    out = tmp_path / "o"
    assert cli.main(["campaign", str(LFC / "attack_step.yaml"), "--seeds", "3", "--out", str(out), "-q"]) == 3
    assert "went away" in capsys.readouterr().err
    doc = _doc(out)
    assert doc["status"] == "error"
    assert [r["status"] for r in doc["runs"]] == ["ok", "ok", "not_run", "not_run", "not_run", "not_run"]
    assert len((out / cp.RUNS_FILE).read_text().splitlines()) == 2  # the finished runs are persisted
