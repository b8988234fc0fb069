"""Every code block of the README runs: a newcomer copies them as they are.

- ``python`` blocks run in a fresh interpreter from the checkout's top directory;
- ``yaml`` blocks are scenarios: they load (beside a copy of the base files they extend);
- ``bash`` blocks: every ``aftc-flight`` / ``python -m`` line runs (``--out`` into a temporary
  directory, and a paced ``--speed`` flight cut to 2 s); the install lines of the first block are what
  ``.ci/run`` executes verbatim.
"""

from __future__ import annotations

import os
import re
import shlex
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from aftc_flight.data import SCENARIOS_DIR
from aftc_flight.scenario import load_scenario

REPO = Path(__file__).resolve().parents[2]
README = (REPO / "README.md").read_text(encoding="utf-8")
BLOCKS = re.findall(r"^```(\w+)\n(.*?)^```", README, flags=re.S | re.M)
ENV = {**os.environ, "MPLBACKEND": "Agg", "OPENBLAS_NUM_THREADS": "1"}
BIN = Path(sys.executable).parent


def _blocks(lang: str) -> list[str]:
    return [body for kind, body in BLOCKS if kind == lang]


def test_readme_starts_with_the_two_commands():
    first = _blocks("bash")[0].strip().splitlines()
    assert first[0].startswith("python -m pip install -e . && aftc-flight compare ")
    assert first[1] == "python -m pip install -e '.[test]' && python -m pytest"
    ci = (REPO / ".ci" / "run").read_text(encoding="utf-8")
    assert "README.md" in ci  # CI takes the two commands from the README itself


@pytest.mark.parametrize("index", range(len(_blocks("python"))))
def test_python_block_runs(index):
    code = _blocks("python")[index]
    proc = subprocess.run([sys.executable, "-c", code], cwd=REPO, env=ENV, capture_output=True, text=True,
                          timeout=600)
    assert proc.returncode == 0, f"README python block {index} failed:\n{code}\n{proc.stderr[-3000:]}"


@pytest.mark.parametrize("index", range(len(_blocks("yaml"))))
def test_yaml_block_is_a_valid_scenario(index, tmp_path):
    text = _blocks("yaml")[index]
    shutil.copytree(SCENARIOS_DIR / "base", tmp_path / "base")
    path = tmp_path / "mine" / "scenario.yaml"
    path.parent.mkdir()
    path.write_text(text, encoding="utf-8")
    sc = load_scenario(path)
    assert sc.name and sc.duration_s > 0


def _command_lines() -> list[str]:
    lines = []
    for body in _blocks("bash")[1:]:
        for line in body.splitlines():
            line = line.split("  #", 1)[0].strip()
            if line and not line.startswith("#"):
                lines.append(line)
    return lines


@pytest.mark.parametrize("line", _command_lines())
def test_bash_block_command_runs(line, tmp_path):
    argv = shlex.split(line)
    if argv[0] == "aftc-flight":
        argv[0] = str(BIN / "aftc-flight")
        if argv[1] in ("run", "compare", "campaign"):
            argv += ["--out", str(tmp_path / "out"), "--no-plots"] if argv[1] != "campaign" else \
                ["--out", str(tmp_path / "out")]
        if "--speed" in argv:  # paced at real time: 2 s of it show the command works
            argv += ["--duration", "2"]
    elif argv[0] == "python":
        argv[0] = sys.executable
    proc = subprocess.run(argv, cwd=REPO, env=ENV, capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, f"{line}\n{proc.stdout[-2000:]}\n{proc.stderr[-3000:]}"
