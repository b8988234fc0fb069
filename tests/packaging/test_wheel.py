"""A wheel that flies: built from the checkout, installed into a fresh virtual environment in a
temporary directory, it finds its aircraft, data, scenarios and schemas and flies a paper scenario
from outside the checkout.

The new environment takes its dependencies (numpy, jsbsim, ...) from this test's environment through
a plain path entry (a ``.pth`` line, whose own ``.pth`` files, such as this checkout's editable
install, are not processed), so only the wheel's own files can provide ``aftc_flight``. ``.ci/run``
does the same with a full install of the wheel's dependencies and the compiled engine.
"""

from __future__ import annotations

import json
import subprocess
import sys
import sysconfig
import zipfile
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def wheel_venv(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("wheel")
    subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps", "-q", "-w", str(tmp / "dist"), str(REPO)],
                   check=True, capture_output=True, timeout=600)
    (whl,) = (tmp / "dist").glob("aftc_flight-*.whl")
    venv = tmp / "venv"
    subprocess.run([sys.executable, "-m", "venv", "--without-pip", str(venv)], check=True, timeout=120)
    py = venv / "bin" / "python"
    subprocess.run([sys.executable, "-m", "pip", "--python", str(py), "install", "--no-deps", "-q", str(whl)],
                   check=True, capture_output=True, timeout=600)
    site = Path(subprocess.run([str(py), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
                               check=True, capture_output=True, text=True).stdout.strip())
    (site / "zz_test_dependencies.pth").write_text(sysconfig.get_paths()["purelib"] + "\n", encoding="utf-8")
    return tmp, whl, venv


def test_wheel_carries_the_data(wheel_venv):
    _, whl, _ = wheel_venv
    names = set(zipfile.ZipFile(whl).namelist())
    for required in ("aftc_flight/data/aircraft/wvu_yf22/wvu_yf22.xml",
                     "aftc_flight/data/aircraft/wvu_yf22/yf22_data.json",
                     "aftc_flight/data/aircraft/wvu_yf22/Engines/wvu_yf22_engine.xml",
                     "aftc_flight/data/scenarios/paper/aileron_triangle.yaml",
                     "aftc_flight/data/scenarios/base/yf22_paper.yaml",
                     "aftc_flight/data/schema/scenario.schema.json",
                     "aftc_flight/data/schema/results.schema.json"):
        assert required in names, required
    shipped = {p.relative_to(REPO / "aftc_flight").as_posix() for p in (REPO / "aftc_flight" / "data").rglob("*")
               if p.is_file() and "__pycache__" not in p.parts}
    assert {f"aftc_flight/{s}" for s in shipped} <= names


def test_wheel_flies_a_paper_scenario_outside_the_checkout(wheel_venv):
    tmp, _, venv = wheel_venv
    py, exe = venv / "bin" / "python", venv / "bin" / "aftc-flight"
    where = subprocess.run([str(py), "-c", "import aftc_flight, aftc_flight.data as d; "
                            "print(aftc_flight.__file__); print(d.AIRCRAFT_DIR)"],
                           cwd=tmp, check=True, capture_output=True, text=True).stdout.split()
    assert all(Path(w).is_relative_to(venv) for w in where), where  # the wheel's copy, not the checkout
    run = subprocess.run([str(exe), "run", "paper/aileron_triangle", "--controller", "active-ftc",
                          "--engine", "python", "--out", str(tmp / "run"), "--no-plots", "--quiet"],
                         cwd=tmp, capture_output=True, text=True, timeout=600)
    assert run.returncode == 0, run.stderr
    doc = json.loads((tmp / "run" / "results.json").read_text(encoding="utf-8"))
    entry = doc["controllers"]["active-ftc"]
    assert doc["status"] == "ok" and entry["status"] == "ok" and entry["sim_time_s"] == pytest.approx(40.0)
    assert entry["metrics"]["tracking_rmse"]["mu_deg"] < 0.25  # the seed-ordering figure of the paper case
    valid = subprocess.run([str(exe), "validate", "paper/aileron_triangle"], cwd=tmp, capture_output=True, text=True)
    assert valid.returncode == 0 and "ok" in valid.stdout
