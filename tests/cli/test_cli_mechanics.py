"""CLI mechanics with the test-only fake runner: exit codes, result files, interrupts, determinism."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from aftc_flight import cli, plants
from aftc_flight.results import RESULTS_SCHEMA_VERSION, comparable_part, read_timeseries_csv

FAKE_CLI = Path(__file__).with_name("fake_cli.py")


def _results(out: Path) -> dict:
    return json.loads((out / "results.json").read_text(encoding="utf-8"))


def test_compare_writes_results_csv_and_plots(fake, make_scenario, tmp_path, capsys):
    out = tmp_path / "out"
    code = cli.main(["compare", str(make_scenario()), "--out", str(out)])
    assert code == cli.EXIT_OK
    doc = _results(out)
    assert doc["schema_version"] == RESULTS_SCHEMA_VERSION and doc["status"] == "ok"
    assert len(doc["scenario"]["sha256"]) == 64 and doc["scenario"]["plant"] == "lfc"
    assert list(doc["controllers"]) == ["lqr", "resilient"]
    lqr = doc["controllers"]["lqr"]
    assert lqr["status"] == "ok" and lqr["sim_time_s"] == pytest.approx(4.0)
    assert lqr["metrics"]["tracking_rmse"]["alpha_deg"] > 0
    assert lqr["detections"][0]["delay_s"] == 0.5 and lqr["false_alarms"]["count"] == 0
    assert lqr["events"][0]["kind"] == "detection"
    assert lqr["fdi_channels"] == ["aileron"] and lqr["thresholds"] == {"aileron": 2.0}
    ts = read_timeseries_csv(out / lqr["timeseries"])
    assert list(ts)[0] == "time_s" and "fault_est_aileron_deg" in ts and len(ts["time_s"]) == 401
    assert set(doc["run_info"]["wall_time_s"]) == {"lqr", "resilient", "total"}
    for png in ("fault_estimates.png", "tracking.png", "surfaces.png", "rmse.png"):
        data = (out / png).read_bytes()
        assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 5000, png
    table = capsys.readouterr().out
    assert "RMSE alpha_deg" in table and "aileron: detection delay" in table and "results:" in table


def test_same_scenario_and_seed_give_identical_files(fake, make_scenario, tmp_path):
    sc = make_scenario()
    for out in ("a", "b"):
        assert cli.main(["compare", str(sc), "--out", str(tmp_path / out), "--quiet", "--no-plots"]) == 0
    a, b = _results(tmp_path / "a"), _results(tmp_path / "b")
    assert json.dumps(comparable_part(a)) == json.dumps(comparable_part(b))
    for name in ("timeseries_lqr.csv", "timeseries_resilient.csv"):
        assert (tmp_path / "a" / name).read_bytes() == (tmp_path / "b" / name).read_bytes()
    assert cli.main(["compare", str(sc), "--out", str(tmp_path / "c"), "--quiet", "--no-plots", "--seed", "4"]) == 0
    assert (tmp_path / "a" / "timeseries_lqr.csv").read_bytes() != (tmp_path / "c" / "timeseries_lqr.csv").read_bytes()


def test_run_one_controller_and_quiet(fake, make_scenario, tmp_path, capsys):
    out = tmp_path / "o"
    assert cli.main(["run", str(make_scenario()), "--controller", "lqr", "--out", str(out), "--quiet"]) == 0
    assert list(_results(out)["controllers"]) == ["lqr"]
    captured = capsys.readouterr()
    assert captured.out == "" and captured.err == ""


def test_diverged_run_exit_3_and_results_kept(fake, make_scenario, tmp_path):
    out = tmp_path / "o"
    sc = str(make_scenario("diverge"))
    assert cli.main(["run", sc, "--out", str(tmp_path / "r"), "--quiet"]) == cli.EXIT_ABNORMAL
    assert _results(tmp_path / "r")["status"] == "diverged"  # run: exit 3, and the file says why
    assert cli.main(["compare", sc, "--out", str(tmp_path / "c"), "--quiet"]) == cli.EXIT_OK  # a result
    # the file agrees with the exit code: the comparison is ok, the controller's own status diverged
    compared = _results(tmp_path / "c")
    assert compared["status"] == "ok" and compared["worst_controller_status"] == "diverged"
    assert compared["controllers"]["lqr"]["status"] == "diverged"
    assert cli.main(["compare", sc, "--out", str(out), "--quiet", "--strict"]) == cli.EXIT_ABNORMAL
    doc = _results(out)
    assert doc["status"] == "diverged" and doc["worst_controller_status"] == "diverged"
    entry = doc["controllers"]["lqr"]
    assert entry["status"] == "diverged" and entry["status_time_s"] == pytest.approx(2.0)
    assert entry["timeseries_rows"] == 201


def test_runner_exception_is_salvaged(fake, make_scenario, tmp_path, capsys):
    out = tmp_path / "o"
    code = cli.main(["run", str(make_scenario("raise")), "--controller", "lqr", "--out", str(out)])
    assert code == cli.EXIT_ABNORMAL
    entry = _results(out)["controllers"]["lqr"]
    assert entry["status"] == "error" and "fake runner failure" in entry["message"]
    ts = read_timeseries_csv(out / "timeseries_lqr.csv")
    assert len(ts["time_s"]) == 200 and ts["time_s"][-1] == pytest.approx(1.99)
    err = capsys.readouterr().err
    assert "Traceback" not in err and "fake runner failure" in err


@pytest.mark.parametrize("argv,fragment", [
    (["compare", "{sc}", "--controllers", "lqr,pid"], "unknown controller 'pid'"),
    (["compare", "{sc}", "--controllers", "lqr,lqr"], "listed twice"),
    (["run", "{sc}", "--controller", "ndi"], "unknown controller 'ndi' for plant lfc"),
    (["run", "{sc}", "--duration", "-1"], "--duration: must be > 0"),
    (["run", "{sc}", "--seed", "-2"], "--seed: must be >= 0"),
    (["run", "missing.yaml"], "missing.yaml:1:1: file not found"),
    (["frobnicate"], "invalid choice"),
    (["run", "{sc}", "--seed", "x"], "invalid int value"),
])
def test_bad_input_exit_2_one_line(fake, make_scenario, tmp_path, capsys, argv, fragment):
    sc = str(make_scenario())
    argv = [a.replace("{sc}", sc) for a in argv]
    if argv[0] in ("run", "compare"):
        argv += ["--out", str(tmp_path / "o")]
    try:
        code = cli.main(argv)
    except SystemExit as exc:  # argparse's own errors
        code = exc.code
    assert code == cli.EXIT_BAD_INPUT
    err = capsys.readouterr().err
    assert fragment in err and "Traceback" not in err
    assert len(err.strip().splitlines()) == 1
    assert not (tmp_path / "o" / "results.json").exists()


def test_existing_results_are_not_overwritten(fake, make_scenario, tmp_path, capsys):
    out = tmp_path / "o"
    sc = str(make_scenario())
    assert cli.main(["run", sc, "--out", str(out), "--quiet"]) == 0
    before = (out / "results.json").read_bytes()
    assert cli.main(["run", sc, "--out", str(out), "--quiet", "--seed", "9"]) == cli.EXIT_BAD_INPUT
    assert "already holds results.json" in capsys.readouterr().err
    assert (out / "results.json").read_bytes() == before
    assert cli.main(["run", sc, "--out", str(out), "--quiet", "--seed", "9", "--force"]) == 0
    assert (out / "results.json").read_bytes() != before
    (tmp_path / "file").write_text("x")
    assert cli.main(["run", sc, "--out", str(tmp_path / "file"), "--quiet"]) == cli.EXIT_BAD_INPUT


def test_argparse_errors_exit_2(capsys):
    with pytest.raises(SystemExit) as info:
        cli.main(["run"])
    assert info.value.code == cli.EXIT_BAD_INPUT


def test_missing_runner_is_reported(monkeypatch, make_scenario, tmp_path, capsys):
    def boom(name):
        raise ModuleNotFoundError("No module named 'jsbsim'")
    monkeypatch.setattr(plants, "load_runner", boom)
    assert cli.main(["run", str(make_scenario()), "--out", str(tmp_path / "o")]) == cli.EXIT_ABNORMAL
    assert "cannot be imported: No module named 'jsbsim'" in capsys.readouterr().err


def test_list_json_and_text(capsys):
    assert cli.main(["list", "--json"]) == 0
    info = json.loads(capsys.readouterr().out)
    assert set(info["plants"]) == set(plants.PLANTS)
    assert "hardover" in info["fault_modes"]["actuator"] and "delay" in info["fault_modes"]["link"]
    assert cli.main(["list", "controllers"]) == 0
    assert "active-ftc" in capsys.readouterr().out


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
def test_signal_mid_run_leaves_valid_interrupted_results(make_scenario, tmp_path, sig):
    out = tmp_path / "o"
    sc = make_scenario("slow", duration_s=20.0)
    proc = subprocess.Popen([sys.executable, str(FAKE_CLI), "compare", str(sc), "--out", str(out), "--no-plots"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 30
    while not (out / "results.json").exists() and time.monotonic() < deadline:
        time.sleep(0.05)
    time.sleep(0.8)  # well into the first controller's run (it needs about 4 s)
    proc.send_signal(sig)
    stdout, stderr = proc.communicate(timeout=30)
    assert proc.returncode == cli.EXIT_INTERRUPTED, stderr
    assert "Traceback" not in stderr
    doc = _results(out)
    assert doc["status"] == "interrupted"
    entry = doc["controllers"]["lqr"]
    assert entry["status"] == "interrupted" and 0 < entry["status_time_s"] < 20.0
    assert doc["not_run"] == ["resilient"]
    ts = read_timeseries_csv(out / entry["timeseries"])
    assert len(ts["time_s"]) == entry["timeseries_rows"] == entry["steps"] > 10
    assert not [p for p in os.listdir(out) if p.endswith(".tmp")]


def test_runner_check_hook_gives_file_line_errors(fake, make_scenario, tmp_path, monkeypatch, capsys):
    sc = make_scenario()
    text = sc.read_text() + "faults:\n  - channel: x3\n    mode: drift\n    shape: {type: step, start_s: 1, amplitude: 1}\n"
    sc.write_text(text)
    monkeypatch.setattr(fake, "check_scenario",
                        lambda s: [(("faults", 0, "mode"), "drift is not implemented by this runner")], raising=False)
    out = tmp_path / "o"
    assert cli.main(["run", str(sc), "--out", str(out)]) == cli.EXIT_BAD_INPUT
    err = capsys.readouterr().err.strip()
    assert err == f"{sc}:10:5: faults[0].mode: drift is not implemented by this runner"
    assert not out.exists()
    assert cli.main(["validate", str(sc)]) == cli.EXIT_BAD_INPUT
    assert capsys.readouterr().err.strip() == err


def test_outputs_section_turns_files_off(fake, make_scenario, tmp_path):
    sc = make_scenario()
    sc.write_text(sc.read_text() + "outputs: {timeseries: none, plots: false}\n")
    out = tmp_path / "o"
    assert cli.main(["compare", str(sc), "--out", str(out), "--quiet"]) == 0
    assert sorted(p.name for p in out.iterdir()) == ["results.json"]
    entry = _results(out)["controllers"]["lqr"]
    assert entry["timeseries"] is None and entry["steps"] == 401 and entry["metrics"]["tracking_rmse"]


def test_show_reprints_the_table_and_redraws_plots(fake, make_scenario, tmp_path, capsys):
    out = tmp_path / "o"
    assert cli.main(["compare", str(make_scenario()), "--out", str(out)]) == 0
    first = capsys.readouterr().out
    table = first[: first.index("results:")]
    pngs = {p.name: p.read_bytes() for p in out.glob("*.png")}
    for p in out.glob("*.png"):
        p.unlink()
    assert cli.main(["show", str(out), "--plots"]) == 0
    again = capsys.readouterr().out
    assert again.startswith(table)
    assert {p.name for p in out.glob("*.png")} == set(pngs)
    assert pngs["fault_estimates.png"] == (out / "fault_estimates.png").read_bytes()  # same figure again
    assert cli.main(["show", str(tmp_path)]) == cli.EXIT_BAD_INPUT
    assert "no results here" in capsys.readouterr().err
