"""``aftc-flight campaign`` on Dask clusters, killed and resumed.

- a real ``dask scheduler`` and two ``dask worker`` processes on 127.0.0.1; the worker flying a batch
  is SIGKILLed mid-campaign; every run is present exactly once and the results equal an in-process
  campaign; then ``DASK_SCHEDULER_ADDRESS`` alone sends a campaign to that cluster;
- the client is SIGKILLed mid-campaign (a local cluster of two workers): none of its processes
  outlives it, and ``--resume`` gives the results of an uninterrupted campaign;
- a run that kills its worker twice is recorded ``error`` with the reason; the others are flown.

The runs are the LFC plant's 20 s flights on the Python engine (tens of ms each), so a campaign lasts
seconds and can be killed mid-way. Every process a test starts is killed in a ``finally``.
"""

from __future__ import annotations

import json
import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest

from aftc_flight import campaign as cp
from aftc_flight import cli

psutil = pytest.importorskip("psutil")
pytest.importorskip("distributed")

REPO = Path(__file__).resolve().parents[2]
LFC = REPO / "scenarios" / "lfc"
SCENARIOS = [str(LFC / "attack_step_noisy.yaml"), str(LFC / "load_step.yaml")]
PRELOAD = Path(__file__).resolve().parent / "test_campaign_worker_preload.py"
ENV = {**os.environ, "OPENBLAS_NUM_THREADS": "1", "PYTHONUNBUFFERED": "1"}
ENV.pop("DASK_SCHEDULER_ADDRESS", None)


def _args(seeds: int) -> list[str]:
    return [*SCENARIOS, "--seeds", str(seeds), "--controllers", "lqr,resilient", "--engine", "python", "--no-plots"]


def _doc(out: Path) -> dict:
    return json.loads((out / cp.CAMPAIGN_FILE).read_text(encoding="utf-8"))


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _lines(out: Path) -> int:
    p = out / cp.RUNS_FILE
    return len(p.read_bytes().splitlines()) if p.exists() else 0


def _wait(cond, timeout_s: float, what: str) -> None:
    deadline = time.monotonic() + timeout_s
    while not cond():
        if time.monotonic() > deadline:
            raise AssertionError(f"timed out waiting for {what}")
        time.sleep(0.05)


def _kill_tree(proc: subprocess.Popen) -> None:
    try:
        kids = psutil.Process(proc.pid).children(recursive=True)
    except psutil.NoSuchProcess:
        kids = []
    for p in [proc, *kids]:
        try:
            os.kill(p.pid, signal.SIGKILL)
        except (ProcessLookupError, PermissionError):
            pass
    proc.wait(timeout=10)


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    """The campaign flown in-process, without interruption (16 runs per seed count below)."""
    out = tmp_path_factory.mktemp("ref") / "c"
    assert cli.main(["campaign", *_args(12), "--workers", "1", "--out", str(out), "-q"]) == 0
    return _doc(out)


def _same_results(doc: dict, ref: dict) -> None:
    a, b = cp.comparable_campaign(doc), cp.comparable_campaign(ref)
    assert json.dumps(a, sort_keys=True) == json.dumps(b, sort_keys=True)


def _dask_cli(*args: str) -> list[str]:
    """``dask scheduler`` / ``dask worker``: the venv's ``dask`` command as the README gives it."""
    exe = Path(sys.executable).parent / "dask"
    if exe.exists():
        return [str(exe), *args]
    return [sys.executable, "-m", f"distributed.cli.dask_{args[0]}", *args[1:]]


def _busy_worker_pid(address: str, pids: set[int], timeout_s: float) -> int:
    """The pid of one of ``pids`` that the scheduler at ``address`` says is flying a task right now."""
    from distributed import Client

    with Client(address, timeout=20) as client:
        pid_of = client.run(os.getpid)  # worker address -> its process id
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            for addr, keys in client.processing().items():
                pid = pid_of.get(addr)
                if keys and pid in pids:
                    return int(pid)
            time.sleep(0.02)
    raise AssertionError("no worker was flying a run")


def test_scheduler_and_two_workers_survive_a_sigkilled_worker(tmp_path, reference):
    """``dask scheduler`` + two ``dask worker`` processes (no nanny: a killed worker stays dead); the
    worker flying a batch is SIGKILLed; its runs are flown by the other and every run is stored once.
    Then the same cluster through Dask's own configuration (DASK_SCHEDULER_ADDRESS, no --scheduler)."""
    port = _free_port()
    address = f"tcp://127.0.0.1:{port}"
    procs: list[subprocess.Popen] = []
    out = tmp_path / "c"
    try:
        procs.append(subprocess.Popen(_dask_cli("scheduler", "--host", "127.0.0.1", "--port", str(port),
                                                "--no-dashboard"), env=ENV, cwd=REPO,
                                      stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL))
        workers = [subprocess.Popen(_dask_cli("worker", address, "--nthreads", "1", "--no-nanny", "--host",
                                              "127.0.0.1", "--no-dashboard", "--death-timeout", "60"),
                                    env=ENV, cwd=REPO, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
                   for _ in range(2)]
        procs += workers
        client = subprocess.Popen([sys.executable, "-m", "aftc_flight.cli", "campaign", *_args(12), "--scheduler",
                                   address, "--out", str(out), "-q"], env=ENV, cwd=REPO,
                                  stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        procs.append(client)
        _wait(lambda: _lines(out) >= 4 or client.poll() is not None, 120, "the first runs")
        assert client.poll() is None, client.communicate()
        victim = _busy_worker_pid(address, {w.pid for w in workers}, 30)
        done_at_kill = _lines(out)
        os.kill(victim, signal.SIGKILL)
        killed = next(w for w in workers if w.pid == victim)
        killed.wait(timeout=10)
        stdout, stderr = client.communicate(timeout=180)
        assert client.returncode == 0, stderr
        assert f"scheduler {address}" in stdout
        assert done_at_kill < 48  # killed mid-campaign, with a batch in flight on that worker
        doc = _doc(out)
        keys = [json.loads(line)["key"] for line in (out / cp.RUNS_FILE).read_text().splitlines()]
        assert len(keys) == len(set(keys)) == len(doc["runs"]) == 48  # every run exactly once
        assert doc["run_info"]["mode"] == "scheduler" and doc["status"] == "ok"
        _same_results(doc, reference)
        # Dask's configuration names the cluster: no --scheduler, no --workers
        env2 = {**ENV, "DASK_SCHEDULER_ADDRESS": address}
        out2 = tmp_path / "c2"
        second = subprocess.run([sys.executable, "-m", "aftc_flight.cli", "campaign", SCENARIOS[1], "--seeds", "2",
                                 "--controllers", "lqr", "--engine", "python", "--no-plots", "--out", str(out2),
                                 "-q"], env=env2, cwd=REPO, capture_output=True, text=True, timeout=120)
        assert second.returncode == 0, second.stderr
        assert f"scheduler {address}" in second.stdout
        doc2 = _doc(out2)
        assert doc2["run_info"]["scheduler"] == address and [r["status"] for r in doc2["runs"]] == ["ok", "ok"]
    finally:
        for p in reversed(procs):
            _kill_tree(p)


def test_sigkilled_client_leaves_no_worker_and_resumes_to_identical_results(tmp_path, reference):
    out = tmp_path / "c"
    client = subprocess.Popen([sys.executable, "-m", "aftc_flight.cli", "campaign", *_args(12), "--workers", "2",
                               "--out", str(out), "-q"], env=ENV, cwd=REPO,
                              stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    family: list = []
    try:
        _wait(lambda: _lines(out) >= 6 or client.poll() is not None, 120, "the first runs")
        assert client.poll() is None, client.communicate()
        family = psutil.Process(client.pid).children(recursive=True)
        assert len(family) >= 3  # forkserver, two workers (and multiprocessing's resource tracker)
        os.kill(client.pid, signal.SIGKILL)
        client.wait(timeout=10)
        done = _lines(out)
        assert 0 < done < 48
        # no orphans: every process the client started ends on its own
        _wait(lambda: not [p for p in family if p.is_running() and p.status() != psutil.STATUS_ZOMBIE], 20,
              "the client's worker processes to exit")
    finally:
        _kill_tree(client)
        for p in family:
            try:
                p.kill()
            except psutil.NoSuchProcess:
                pass
    lines_before = (out / cp.RUNS_FILE).read_text().splitlines()
    assert cli.main(["campaign", "--resume", str(out), "--workers", "1", "-q"]) == 0
    doc = _doc(out)
    lines = (out / cp.RUNS_FILE).read_text().splitlines()
    assert lines[:len(lines_before)] == lines_before  # appended to, never rewritten
    keys = [json.loads(line)["key"] for line in lines]
    assert len(keys) == len(set(keys)) == 48
    assert doc["run_info"]["sessions"] == 2 and doc["run_info"]["resumed_runs"] == len(lines_before)
    _same_results(doc, reference)
    # a resume of a complete campaign flies nothing and changes nothing
    assert cli.main(["campaign", "--resume", str(out), "-q"]) == 0
    _same_results(_doc(out), reference)


def test_a_run_that_kills_its_worker_twice_is_an_error(tmp_path):
    killer = tmp_path / "killer.yaml"
    killer.write_text(f"extends: {LFC / 'attack_step.yaml'}\nname: killer\ndescription: kill-worker\n",
                      encoding="utf-8")
    out = tmp_path / "c"
    env = {**ENV, "DASK_DISTRIBUTED__WORKER__PRELOAD": json.dumps([str(PRELOAD)])}
    proc = subprocess.run([sys.executable, "-m", "aftc_flight.cli", "campaign", str(LFC / "attack_step.yaml"),
                           str(killer), "--seeds", "3", "--controllers", "resilient", "--workers", "2",
                           "--engine", "python", "--no-plots", "--out", str(out), "-q"],
                          env=env, cwd=REPO, capture_output=True, text=True, timeout=240)
    assert proc.returncode == cli.EXIT_ABNORMAL, proc.stderr
    assert "Traceback" not in proc.stderr
    doc = _doc(out)
    status = {(r["scenario"].startswith("killer"), r["seed"]): r for r in doc["runs"]}
    assert [status[(False, s)]["status"] for s in range(3)] == ["ok"] * 3
    for s in range(3):
        r = status[(True, s)]
        assert r["status"] == "error" and "killed its worker twice" in r["message"]
    assert doc["aggregates"][1]["rates"]["error_rate"] == 1.0


def test_bad_input_with_local_workers_is_one_line_and_leaves_no_process(tmp_path):
    """The local cluster starts while the scenarios load; a bad file still exits 2 with one line, and the
    cluster it had started goes with it."""
    proc = subprocess.Popen([sys.executable, "-m", "aftc_flight.cli", "campaign", str(LFC / "attack_step.yaml"),
                             str(tmp_path / "missing.yaml"), "--workers", "2", "--out", str(tmp_path / "c")],
                            env=ENV, cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    seen: dict[int, psutil.Process] = {}
    try:
        while proc.poll() is None:
            try:
                for p in psutil.Process(proc.pid).children(recursive=True):
                    seen.setdefault(p.pid, p)
            except psutil.NoSuchProcess:
                pass
            time.sleep(0.02)
        out, err = proc.communicate(timeout=60)
        assert proc.returncode == 2, err
        assert err.strip().splitlines() == [f"{tmp_path / 'missing.yaml'}:1:1: file not found"]
        assert not (tmp_path / "c" / cp.CAMPAIGN_FILE).exists()
        assert len(seen) >= 2  # the forkserver (and its workers) and multiprocessing's resource tracker
        _wait(lambda: not [p for p in seen.values() if p.is_running() and p.status() != psutil.STATUS_ZOMBIE], 20,
              "the cluster's processes to exit")
    finally:
        _kill_tree(proc)
        for p in seen.values():
            try:
                p.kill()
            except psutil.NoSuchProcess:
                pass
