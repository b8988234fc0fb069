"""A controller defined in the test tree, registered as an entry point, flies through ``compare``
(the scenario, the CLI, results.json) and through the plug-in, like a built-in one."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

pytest.importorskip("jsbsim")

HERE = Path(__file__).resolve().parent / "user_controller"


@pytest.fixture
def registered(tmp_path):
    """A site directory holding a distribution whose metadata declares ``my-ndi``."""
    dist = tmp_path / "site" / "my_controllers-0.1.dist-info"
    dist.mkdir(parents=True)
    (dist / "METADATA").write_text("Metadata-Version: 2.1\nName: my-controllers\nVersion: 0.1\n", encoding="utf-8")
    (dist / "entry_points.txt").write_text("[aftc_flight.controllers]\nmy-ndi = my_controllers:DampedNDI\n",
                                           encoding="utf-8")
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(tmp_path / "site"), str(HERE)]),
           "OPENBLAS_NUM_THREADS": "1", "MPLBACKEND": "Agg"}
    return env


@pytest.mark.jsbsim
def test_user_controller_flies_through_compare(registered, tmp_path):
    exe = Path(sys.executable).parent / "aftc-flight"
    listed = subprocess.run([str(exe), "list", "controllers"], env=registered, capture_output=True, text=True)
    assert "my-ndi" in listed.stdout
    out = tmp_path / "run"
    proc = subprocess.run([str(exe), "compare", "paper/aileron_triangle", "--controllers", "ndi,my-ndi",
                           "--duration", "8", "--out", str(out), "--no-plots", "--quiet"],
                          env=registered, capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr
    doc = json.loads((out / "results.json").read_text(encoding="utf-8"))
    mine, ndi = doc["controllers"]["my-ndi"], doc["controllers"]["ndi"]
    assert mine["status"] == "ok" and mine["sim_time_s"] == pytest.approx(8.0)
    # its own law: close to the NDI it smooths, not the same numbers
    rm, rn = mine["metrics"]["tracking_rmse"]["mu_deg"], ndi["metrics"]["tracking_rmse"]["mu_deg"]
    assert rm != rn and rm < 2.0 * rn + 0.1
    assert doc["run_info"]["controller_engine"]["my-ndi"] == "python"  # its step is Python
    assert doc["run_info"]["controller_engine"]["ndi"] == "kernel"


@pytest.mark.jsbsim
def test_user_controller_in_the_plug_in(registered):
    code = (
        "from aftc_flight.flight.plugin import FTCAutopilot, yf22_fdm\n"
        "fdm = yf22_fdm()\n"
        "ap = FTCAutopilot(fdm, 'my-ndi')\n"
        "for _ in range(240):\n"
        "    out = ap.step(); fdm.run()\n"
        "assert out.diagnostics['smoothed'] == 1.0\n"
        "assert abs(fdm['velocities/p-rad_sec']) < 0.05\n"
        "print(type(ap.controller).__name__)\n"
    )
    proc = subprocess.run([sys.executable, "-c", code], env=registered, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip() == "DampedNDI"


@pytest.mark.jsbsim
def test_a_broken_entry_point_is_one_clear_error(registered, tmp_path):
    dist = next((tmp_path / "site").glob("*.dist-info"))
    (dist / "entry_points.txt").write_text("[aftc_flight.controllers]\nbroken = no_such_module:X\n", encoding="utf-8")
    exe = Path(sys.executable).parent / "aftc-flight"
    proc = subprocess.run([str(exe), "run", "paper/aileron_triangle", "--controller", "broken", "--duration", "1",
                           "--out", str(tmp_path / "b"), "--no-plots", "--quiet"],
                          env=registered, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 2 and "Traceback" not in proc.stderr and len(proc.stderr.strip().splitlines()) == 1
    assert "entry point no_such_module:X" in proc.stderr and "could not be loaded" in proc.stderr
