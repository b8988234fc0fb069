"""``--rerun spawn`` where no viewer can start (issue 15, item 1): detected before the flight, the
recording saved to ``DIR/telemetry.rrd`` instead with one warning line, no 1x pacing, no gRPC."""

from __future__ import annotations

import argparse
import os
import stat
import subprocess
import sys
import time
from pathlib import Path

import pytest

from aftc_flight.telemetry import Pacer, SyntheticFlight, add_cli_arguments, build_sinks, cli_sinks
from aftc_flight.telemetry import factory, rerun_sink
from aftc_flight.telemetry.rerun_sink import RerunSink, ViewerUnavailable, spawn_unavailable_reason

ROOT = Path(__file__).resolve().parents[2]


def _fake_rerun(tmp_path: Path, code: int) -> Path:
    d = tmp_path / f"bin{code}"
    d.mkdir()
    exe = d / "rerun"
    exe.write_text(f"#!/bin/sh\necho 'broken install' >&2\nexit {code}\n")
    exe.chmod(exe.stat().st_mode | stat.S_IXUSR)
    return d


@pytest.fixture
def headless(monkeypatch, tmp_path):
    """No display, a PATH without any ``rerun``, and no viewer already listening on port 9876."""
    monkeypatch.setattr(rerun_sink, "_port_open", lambda host, port, timeout_s=0.5: False)
    for k in ("DISPLAY", "WAYLAND_DISPLAY", "WAYLAND_SOCKET"):
        monkeypatch.delenv(k, raising=False)
    empty = tmp_path / "empty_bin"
    empty.mkdir()
    monkeypatch.setenv("PATH", str(empty))
    return empty


def test_reason_names_what_is_missing(tmp_path):
    ok, broken = _fake_rerun(tmp_path, 0), _fake_rerun(tmp_path, 3)
    empty = tmp_path / "empty"
    empty.mkdir()
    assert "no display" in spawn_unavailable_reason({"PATH": str(ok)}, platform="linux")
    assert "no display" in spawn_unavailable_reason({"PATH": str(ok), "DISPLAY": ""}, platform="linux")
    assert "no `rerun`" in spawn_unavailable_reason({"PATH": str(empty), "DISPLAY": ":0"}, platform="linux")
    why = spawn_unavailable_reason({"PATH": str(broken), "WAYLAND_DISPLAY": "wayland-0"}, platform="linux")
    assert "does not run (exit 3: broken install)" in why
    assert spawn_unavailable_reason({"PATH": str(ok), "DISPLAY": ":0"}, platform="linux") is None
    assert spawn_unavailable_reason({"PATH": str(ok)}, platform="darwin") is None  # no DISPLAY needed there


def test_headless_spawn_saves_the_recording_with_one_warning_and_no_pacing(headless, tmp_path, capsys):
    sinks = build_sinks("spawn", None, None, None, tmp_path, "ndi")
    assert [type(s) for s in sinks] == [RerunSink]  # no Pacer: nothing live to pace for
    (s,) = sinks
    assert s.mode == "save" and s.path == tmp_path / "telemetry.rrd" and s.flush_every_s == factory.SAVE_FLUSH_S
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1, err
    assert "--rerun spawn" in err[0] and "no display" in err[0] and str(tmp_path / "telemetry.rrd") in err[0]
    t0 = time.perf_counter()
    SyntheticFlight(3.0).run(sinks)
    assert time.perf_counter() - t0 < 2.5  # 3 s of flight, not paced to 1x
    assert (tmp_path / "telemetry.rrd").stat().st_size > 1000
    assert s.written_files() == (tmp_path / "telemetry.rrd",)
    assert "grpc" not in capsys.readouterr().err.lower()


def test_headless_spawn_with_mavlink_keeps_the_links_pacing(headless, tmp_path):
    sinks = build_sinks("spawn", "udpin:127.0.0.1:0", None, None, tmp_path, "ndi", warn=None)
    try:
        assert [type(s).__name__ for s in sinks] == ["RerunSink", "MavlinkSink", "Pacer"]
        assert sinks[0].mode == "save" and sinks[2].speed == 1.0  # MAVLink is live: 1x as before
    finally:
        for s in sinks:
            getattr(s, "close", lambda: None)()
    (r, p) = build_sinks("spawn", None, None, 20.0, tmp_path, "ndi", warn=None)
    assert r.mode == "save" and isinstance(p, Pacer) and p.speed == 20.0  # an explicit --speed holds


def test_a_viewer_that_does_not_come_up_falls_back_too(monkeypatch, tmp_path):
    """Display and executable look fine, but the spawned viewer never listens: nothing is connected."""
    import rerun as rr

    calls = []
    monkeypatch.setattr(rerun_sink, "spawn_unavailable_reason", lambda: None)
    monkeypatch.setattr(rr, "spawn", lambda **kw: calls.append(kw))
    monkeypatch.setattr(rerun_sink, "_port_open", lambda host, port, timeout_s=0.5: False)
    with pytest.raises(ViewerUnavailable, match="rerun spawn: the spawned viewer is not listening"):
        RerunSink("spawn")
    assert calls and calls[0]["connect"] is False  # rr.spawn never connects the recording itself
    warned = []
    (s,) = build_sinks("spawn", None, None, None, tmp_path, "ndi", warn=warned.append)
    assert s.mode == "save" and len(warned) == 1 and "not listening on port 9876" in warned[0]


def test_compare_warns_once_naming_the_per_controller_files(headless, tmp_path, capsys):
    p = argparse.ArgumentParser()
    add_cli_arguments(p)
    p.add_argument("--controllers")
    args = p.parse_args(["--rerun", "spawn"])
    args.command = "compare"

    class Scenario:
        name = "s"
        controllers = ("ndi", "active-ftc")

    for c in Scenario.controllers:
        (s,) = cli_sinks(args, out_dir=tmp_path, controller=c, scenario=Scenario())
        assert s.mode == "save" and s.path == tmp_path / f"telemetry_{c}.rrd"
        s.close()
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "telemetry_<controller>.rrd" in err[0], err


@pytest.mark.jsbsim
def test_cli_run_rerun_spawn_headless(tmp_path):
    """The reported case end to end: exit 0, the .rrd kept, one warning, no gRPC errors, not at 1x."""
    pytest.importorskip("jsbsim")
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY", "WAYLAND_SOCKET")}
    env["PATH"] = str(Path(sys.executable).parent) + os.pathsep + env.get("PATH", "")  # `rerun` is found
    out = tmp_path / "run"
    t0 = time.perf_counter()
    proc = subprocess.run(
        [sys.executable, "-m", "aftc_flight.cli", "run", str(ROOT / "scenarios/paper/aileron_triangle.yaml"),
         "--duration", "4", "--out", str(out), "--no-plots", "--quiet", "--rerun", "spawn"],
        capture_output=True, text=True, env=env, timeout=120)
    wall = time.perf_counter() - t0
    assert proc.returncode == 0, proc.stderr
    lines = [ln for ln in proc.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1 and "no display" in lines[0] and str(out / "telemetry.rrd") in lines[0], lines
    assert "grpc" not in proc.stderr.lower()
    assert (out / "telemetry.rrd").stat().st_size > 1000
    assert wall < 20  # was 4 s of flight at 1x plus ~6 s of spawn wait and ~10 s of gRPC retries
