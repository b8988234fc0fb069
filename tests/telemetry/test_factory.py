"""build_sinks and the CLI hook: which sinks, where files go, default pacing, one-line errors."""

import argparse
import socket

import pytest

from aftc_flight.telemetry import Pacer, TelemetryError, add_cli_arguments, build_sinks, cli_sinks
from aftc_flight.telemetry.mavlink_link import MavlinkSink
from aftc_flight.telemetry.rerun_sink import RerunSink


def close_all(sinks):
    for s in sinks:
        if hasattr(s, "close"):
            s.close()


def test_off_means_no_sinks(tmp_path):
    assert build_sinks("off", None, None, None, tmp_path, "ndi") == []
    assert build_sinks(None, None, None, None, tmp_path, "ndi") == []


def test_save_alone_runs_as_fast_as_possible(tmp_path):
    assert [type(s) for s in build_sinks("off", "udpin:127.0.0.1:0", None, None, tmp_path, "x")] == [
        MavlinkSink, Pacer]
    (s,) = build_sinks("save", None, None, None, tmp_path, "ndi")
    assert isinstance(s, RerunSink) and s.path == tmp_path / "telemetry.rrd" and s.flush_every_s == 10.0


def test_a_live_link_paces_at_1x_by_default_and_speed_overrides(tmp_path):
    sinks = build_sinks("save", "udpin:127.0.0.1:0", None, None, tmp_path, "ndi")
    try:
        assert [type(s) for s in sinks] == [RerunSink, MavlinkSink, Pacer]
        assert sinks[2].speed == 1.0 and sinks[0].flush_every_s == 10.0  # a file: big batches, also with a link
        assert (tmp_path / "telemetry.tlog").exists()
    finally:
        close_all(sinks)
    (p,) = build_sinks("off", None, None, 4.0, tmp_path, "ndi")
    assert isinstance(p, Pacer) and p.speed == 4.0


def test_key_turns_on_signing(tmp_path):
    key = tmp_path / "k"
    key.write_text("a passphrase")
    sinks = build_sinks(None, "udpin:127.0.0.1:0", key, None, tmp_path, "ndi")
    try:
        assert [type(s) for s in sinks] == [RerunSink, MavlinkSink, Pacer]  # --rerun defaults to save
        assert sinks[1]._mav.signing.sign_outgoing  # noqa: SLF001
    finally:
        close_all(sinks)


@pytest.mark.parametrize("kw,match", [
    (dict(mavlink=None, mavlink_key="k"), "needs --mavlink"),
    (dict(speed=0.0), "--speed"),
    (dict(speed=float("nan")), "--speed"),
    (dict(mavlink="udpout:10.1.2.3:14550"), "loopback"),
    (dict(rerun="later"), "--rerun"),
])
def test_bad_options_are_one_line_errors(tmp_path, kw, match):
    args = dict(rerun=None, mavlink=None, mavlink_key=None, speed=None)
    args.update(kw)
    if args["mavlink_key"]:
        args["mavlink_key"] = tmp_path / "missing"
    with pytest.raises(TelemetryError, match=match) as ei:
        build_sinks(args["rerun"], args["mavlink"], args["mavlink_key"], args["speed"], tmp_path, "ndi")
    assert "\n" not in str(ei.value)


class _Scenario:
    name = "s"
    controllers = ("ndi", "active-ftc")


def test_cli_hook_names_files_per_controller_in_compare(tmp_path):
    p = argparse.ArgumentParser()
    add_cli_arguments(p)
    p.add_argument("--controllers")
    args = p.parse_args(["--rerun", "save"])
    args.command = "compare"
    (s,) = cli_sinks(args, out_dir=tmp_path, controller="ndi", scenario=_Scenario())
    assert s.path == tmp_path / "telemetry_ndi.rrd" and s.controllers == ("ndi", "active-ftc")
    args.command = "run"
    (s,) = cli_sinks(args, out_dir=tmp_path, controller="ndi", scenario=_Scenario())
    assert s.path == tmp_path / "telemetry.rrd"
    bad = p.parse_args(["--mavlink", "udpout:8.8.8.8:1"])
    bad.command = "run"
    with pytest.raises(Exception, match="aftc-flight: --mavlink") as ei:
        cli_sinks(bad, out_dir=tmp_path, controller="ndi", scenario=_Scenario())
    assert type(ei.value).__name__ == "BadInput"


def test_a_viewer_gets_small_batches_a_file_big_ones(tmp_path):
    import rerun as rr

    probe = socket.socket()
    probe.bind(("127.0.0.1", 0))
    port = probe.getsockname()[1]
    probe.close()
    server = rr.RecordingStream("probe")
    url = server.serve_grpc(grpc_port=port)
    try:
        sinks = build_sinks(f"connect {url}", None, None, None, tmp_path, "ndi")
        assert isinstance(sinks[0], RerunSink) and sinks[0].flush_every_s == 0.25
        close_all(sinks)
    finally:
        server.disconnect()
