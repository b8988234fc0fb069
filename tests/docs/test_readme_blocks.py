"""Every code block of the README runs: a newcomer copies them as they are.

- ``python`` blocks run in a fresh interpreter from the checkout's top directory;
- ``yaml`` blocks are scenarios: they load (beside a copy of the base files they extend);
- ``bash`` blocks: every ``aftc-flight`` / ``python -m`` line runs (``--out`` into a temporary
  directory, and a paced ``--speed`` flight cut to 2 s; globs expanded from the checkout, ``VAR=value``
  prefixes set in the environment); the install lines of the first block are what ``.ci/run``
  executes verbatim;
- the cluster block (the one with ``dask scheduler``): its ``dask scheduler`` and ``dask worker`` lines
  start in the background on 127.0.0.1 (HOST) and a free port (for 8786), then its campaign lines run
  against them, in order.
"""

from __future__ import annotations

import glob
import os
import re
import shlex
import shutil
import signal
import socket
import subprocess
import sys
import time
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


def _lines(body: str) -> list[str]:
    out = []
    for line in body.splitlines():
        line = line.split("  #", 1)[0].strip()
        if line and not line.startswith("#"):
            out.append(line)
    return out


def _is_cluster(body: str) -> bool:
    return any(line.startswith("dask scheduler") for line in _lines(body))


def _command_lines() -> list[str]:
    return [line for body in _blocks("bash")[1:] if not _is_cluster(body) for line in _lines(body)]


def _argv_env(line: str, tmp_path: Path) -> tuple[list[str], dict[str, str]]:
    """A README line as argv and environment, as a shell would run it from the checkout."""
    words = shlex.split(line)
    env = dict(ENV)
    env.pop("DASK_SCHEDULER_ADDRESS", None)  # only where the line sets it
    while words and re.fullmatch(r"[A-Z_][A-Z0-9_]*=.*", words[0]):
        key, value = words.pop(0).split("=", 1)
        env[key] = value
    argv = []
    for w in words:
        matches = sorted(glob.glob(w, root_dir=REPO)) if any(c in w for c in "*?[") else []
        argv += matches or [w]
    return _adapt(argv, tmp_path), env


def _adapt(argv: list[str], tmp_path: Path) -> list[str]:
    if argv[0] == "aftc-flight":
        argv[0] = str(BIN / "aftc-flight")
        if argv[1] in ("run", "compare", "campaign"):
            argv += ["--out", str(tmp_path / "out"), "--no-plots"] if argv[1] != "campaign" else \
                ["--out", str(tmp_path / "out")]
        if "--speed" in argv:  # paced at real time: 2 s of it show the command works
            argv += ["--duration", "2"]
    elif argv[0] == "python":
        argv[0] = sys.executable
    elif argv[0] == "dask":
        argv[0] = str(BIN / "dask")
    return argv


@pytest.mark.parametrize("line", _command_lines())
def test_bash_block_command_runs(line, tmp_path):
    argv, env = _argv_env(line, tmp_path)
    proc = subprocess.run(argv, cwd=REPO, env=env, capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, f"{line}\n{proc.stdout[-2000:]}\n{proc.stderr[-3000:]}"


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.mark.parametrize("index", [i for i, b in enumerate(_blocks("bash")) if _is_cluster(b)])
def test_cluster_block_runs(index, tmp_path):
    pytest.importorskip("distributed")
    port = str(_free_port())
    body = _blocks("bash")[index].replace("HOST", "127.0.0.1").replace("8786", port)
    background: list[subprocess.Popen] = []
    try:
        for i, line in enumerate(_lines(body)):
            argv, env = _argv_env(line, tmp_path / f"line{i}")
            if argv[1:2] == ["scheduler"]:
                argv += ["--host", "127.0.0.1", "--no-dashboard"]
            if argv[1:2] in (["scheduler"], ["worker"]):
                background.append(subprocess.Popen(argv, cwd=REPO, env=env, stdout=subprocess.DEVNULL,
                                                   stderr=subprocess.DEVNULL, start_new_session=True))
                time.sleep(0.5)
                assert background[-1].poll() is None, line
                continue
            proc = subprocess.run(argv, cwd=REPO, env=env, capture_output=True, text=True, timeout=600)
            assert proc.returncode == 0, f"{line}\n{proc.stdout[-2000:]}\n{proc.stderr[-3000:]}"
            assert f"scheduler tcp://127.0.0.1:{port}" in proc.stdout, proc.stdout  # flown on that cluster
    finally:
        for p in background:  # each in its own session: the worker processes of a nanny go with it
            try:
                os.killpg(p.pid, signal.SIGKILL)
            except ProcessLookupError:
                pass
            p.wait(timeout=30)
