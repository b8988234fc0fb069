"""Through the CLI: a fault injected over MAVLink is listed in results.json's ``faults`` (the file
describes the run on its own), and the ``results:`` line names the recording and tlog it wrote."""

from __future__ import annotations

import json
import os
import threading
import time
from pathlib import Path

import pytest

os.environ.setdefault("MAVLINK20", "1")
pytest.importorskip("jsbsim")

ROOT = Path(__file__).resolve().parents[2]


@pytest.mark.jsbsim
def test_runtime_injection_is_in_results_faults_and_outputs_are_named(tmp_path, capsys):
    from pymavlink import mavutil

    from aftc_flight.cli import main

    gcs = mavutil.mavlink_connection("udpin:127.0.0.1:0", source_system=255, source_component=190, dialect="common")
    port = gcs.port.getsockname()[1]
    done = threading.Event()

    def ground_station():
        sent = False
        deadline = time.monotonic() + 60
        while not done.is_set() and time.monotonic() < deadline:
            m = gcs.recv_match(blocking=True, timeout=0.05)
            t_ms = getattr(m, "time_boot_ms", None) if m is not None else None
            if not sent and t_ms is not None and t_ms >= 1000:
                gcs.mav.command_long_send(1, 1, mavutil.mavlink.MAV_CMD_INJECT_FAILURE, 0,
                                          mavutil.mavlink.FAILURE_UNIT_SYSTEM_SERVO,
                                          mavutil.mavlink.FAILURE_TYPE_WRONG, 1, 0, 0, 0, 0)
                sent = True

    th = threading.Thread(target=ground_station)
    th.start()
    out = tmp_path / "run"
    try:
        code = main(["run", str(ROOT / "scenarios/paper/aileron_triangle.yaml"), "--controller", "active-ftc",
                     "--duration", "4", "--out", str(out), "--no-plots",
                     "--mavlink", f"udpout:127.0.0.1:{port}", "--speed", "2"])
    finally:
        done.set()
        th.join()
        gcs.close()
    assert code == 0
    stdout = capsys.readouterr().out
    line = next(ln for ln in stdout.splitlines() if ln.startswith("results: "))
    assert str(out / "telemetry.rrd") in line and str(out / "telemetry.tlog") in line
    entry = json.loads((out / "results.json").read_text(encoding="utf-8"))["controllers"]["active-ftc"]
    sources = [f["source"] for f in entry["faults"]]
    assert sources.count("scenario") == 1  # the paper triangle (starts after 4 s: not flown here)
    (mav,) = [f for f in entry["faults"] if f["source"] == "mavlink"]
    assert mav["channel"] == "aileron_left" and mav["mode"] == "bias" and 1.0 <= mav["start_s"] < 4.0
    onset = [e for e in entry["events"] if e["kind"] == "fault_onset" and e["channel"] == "aileron_left"]
    assert onset and onset[0]["t_s"] == pytest.approx(mav["start_s"])
