"""The CLI on the real plants: LFC (fast, default suite) and the README's first command on the YF-22 (jsbsim)."""

from __future__ import annotations

import json
import re
import subprocess
import sys
from pathlib import Path

import pytest

from aftc_flight import cli
from aftc_flight.results import comparable_part, read_timeseries_csv

REPO = Path(__file__).resolve().parents[2]


def test_lfc_compare_is_deterministic_and_complete(tmp_path, capsys):
    sc = str(REPO / "scenarios" / "lfc" / "attack_step.yaml")
    for out in ("a", "b"):
        assert cli.main(["compare", sc, "--duration", "4", "--out", str(tmp_path / out), "--quiet"]) == 0
    a = json.loads((tmp_path / "a" / "results.json").read_text())
    b = json.loads((tmp_path / "b" / "results.json").read_text())
    assert comparable_part(a) == comparable_part(b)
    assert json.dumps(comparable_part(a)) == json.dumps(comparable_part(b))
    assert a["scenario"]["truncated_from_s"] == 20.0 and a["scenario"]["duration_s"] == 4.0
    for ctrl, entry in a["controllers"].items():
        assert entry["status"] == "ok"
        assert (tmp_path / "a" / entry["timeseries"]).read_bytes() == (tmp_path / "b" / entry["timeseries"]).read_bytes()
        ts = read_timeseries_csv(tmp_path / "a" / entry["timeseries"])
        assert len(ts["time_s"]) == entry["steps"] == 401
        assert "x3_pu" in ts and "fault_est_x3_pu" in ts
        assert entry["metrics"]["tracking_rmse"]
    assert (tmp_path / "a" / "fault_estimates.png").stat().st_size > 5000
    assert (tmp_path / "a" / "rmse.png").stat().st_size > 5000


def _readme_first_command() -> str:
    text = (REPO / "README.md").read_text(encoding="utf-8")
    block = re.search(r"```bash\n(.*?)```", text, re.S).group(1).strip().splitlines()
    return block[0]


def test_readme_first_two_commands_are_unchanged():
    text = (REPO / "README.md").read_text(encoding="utf-8")
    block = re.search(r"```bash\n(.*?)```", text, re.S).group(1).strip().splitlines()
    assert block == [
        "python -m pip install -e . && aftc-flight compare scenarios/paper/aileron_triangle.yaml",
        "python -m pip install -e '.[test]' && python -m pytest",
    ]


@pytest.mark.jsbsim
def test_readme_first_command_runs_end_to_end(tmp_path):
    """The README's install-and-run command, after the install, on the same scenario cut to 1.5 s."""
    cmd = _readme_first_command().split("&&", 1)[1].split()
    assert cmd[:2] == ["aftc-flight", "compare"]
    out = tmp_path / "out"
    script = Path(sys.executable).with_name("aftc-flight")  # the console script pip installed
    exe = [str(script)] if script.exists() else [sys.executable, "-m", "aftc_flight.cli"]
    proc = subprocess.run([*exe, *cmd[1:], "--duration", "1.5", "--out", str(out)],
                          cwd=REPO, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    assert "RMSE beta_deg" in proc.stdout and "active-ftc" in proc.stdout
    doc = json.loads((out / "results.json").read_text())
    assert doc["status"] == "ok" and doc["scenario"]["plant"] == "yf22"
    assert list(doc["controllers"]) == ["ndi", "adaptive-ftc", "indi", "active-ftc"]
    for entry in doc["controllers"].values():
        assert entry["status"] == "ok"
        assert set(entry["metrics"]["tracking_rmse"]) >= {"alpha_deg", "beta_deg", "mu_deg"}
        ts = read_timeseries_csv(out / entry["timeseries"])
        assert ts["time_s"][-1] == pytest.approx(1.5, abs=0.01)
    for png in ("tracking.png", "surfaces.png", "rmse.png"):
        assert (out / png).stat().st_size > 5000


def test_validate_every_shipped_file_bases_included(capsys, monkeypatch):
    monkeypatch.chdir(REPO)
    files = sorted(str(p.relative_to(REPO)) for p in (REPO / "scenarios").rglob("*.yaml"))
    assert cli.main(["validate", *files]) == 0, capsys.readouterr().err
    out = capsys.readouterr().out.splitlines()
    assert len(out) == len(files) and all(line.startswith("ok  ") for line in out)
    bases = [line for line in out if "(base of" in line]
    assert len(bases) == sum("/base/" in f for f in files)
    # alone, a base that leaves `name` to its children is not a scenario
    assert cli.main(["validate", "scenarios"]) == 0  # a directory: every file below it
    assert len(capsys.readouterr().out.splitlines()) == len(files)
    base = next(f for f in files if "/base/" in f)
    assert cli.main(["validate", base]) == cli.EXIT_BAD_INPUT
    assert "required key is missing" in capsys.readouterr().err


@pytest.mark.jsbsim
def test_sigint_mid_flight_keeps_results(tmp_path):
    """SIGINT during a real JSBSim compare: exit 130, results.json marked interrupted, CSV readable.

    The 120 s fault-free flight on the Python reference engine (about 2 s of wall time per controller)
    leaves the second controller in flight when the signal arrives; the compiled engine would finish
    a controller in a fraction of a second and race the signal."""
    import os
    import signal
    import time

    out = tmp_path / "out"
    proc = subprocess.Popen([sys.executable, "-m", "aftc_flight.cli", "compare",
                             "scenarios/realistic/fault_free_120s.yaml", "--out", str(out), "--no-plots", "--quiet",
                             "--engine", "python"],
                            cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline:
        if (out / "results.json").exists() and json.loads((out / "results.json").read_text() or "{}").get("controllers"):
            break  # the first controller has finished: the second one is flying now
        time.sleep(0.05)
    time.sleep(0.5)
    proc.send_signal(signal.SIGINT)
    _, stderr = proc.communicate(timeout=60)
    assert proc.returncode == cli.EXIT_INTERRUPTED, stderr
    assert "Traceback" not in stderr
    doc = json.loads((out / "results.json").read_text())
    assert doc["status"] == "interrupted"
    statuses = {c: e["status"] for c, e in doc["controllers"].items()}
    assert "interrupted" in statuses.values()
    for ctrl, entry in doc["controllers"].items():
        ts = read_timeseries_csv(out / entry["timeseries"])
        assert len(ts["time_s"]) == entry["steps"] > 0
        if entry["status"] == "interrupted":
            assert entry["status_time_s"] < 120.0
    assert set(doc["controllers"]) | set(doc["not_run"]) == {"ndi", "adaptive-ftc", "indi", "active-ftc"}
    assert not [p for p in os.listdir(out) if p.endswith(".tmp")]


@pytest.mark.jsbsim
def test_yf22_same_scenario_and_seed_give_identical_files(tmp_path):
    sc = str(REPO / "scenarios" / "paper" / "aileron_triangle.yaml")
    for out in ("a", "b"):
        code = cli.main(["compare", sc, "--controllers", "ndi,active-ftc", "--duration", "2", "--out",
                         str(tmp_path / out), "--quiet", "--no-plots"])
        assert code == 0
    a = json.loads((tmp_path / "a" / "results.json").read_text())
    b = json.loads((tmp_path / "b" / "results.json").read_text())
    assert json.dumps(comparable_part(a)) == json.dumps(comparable_part(b))
    for entry in a["controllers"].values():
        assert (tmp_path / "a" / entry["timeseries"]).read_bytes() == (tmp_path / "b" / entry["timeseries"]).read_bytes()


@pytest.mark.jsbsim
def test_quiet_flight_prints_nothing(tmp_path):
    proc = subprocess.run([sys.executable, "-m", "aftc_flight.cli", "run", "scenarios/paper/aileron_triangle.yaml",
                           "--duration", "0.5", "--out", str(tmp_path / "o"), "--quiet", "--no-plots"],
                          cwd=REPO, capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout == "" and proc.stderr == ""
    assert json.loads((tmp_path / "o" / "results.json").read_text())["status"] == "ok"
