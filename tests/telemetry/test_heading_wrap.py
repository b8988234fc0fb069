"""Headings at north (issue 15, item 3): every MAVLink heading/course field stays in its range and
rounds to the nearest unit across north; the Rerun heading series is unwrapped (no 0/360 jump)."""

from __future__ import annotations

import math
import os

import numpy as np
import pytest

from aftc_flight.runtime import RunMeta, RunResult
from aftc_flight.telemetry.mavlink_link import MavlinkSink, heading_cdeg, heading_deg_int

from .helpers import RawClient

os.environ.setdefault("MAVLINK20", "1")


@pytest.mark.parametrize("deg,cdeg", [
    (0.0, 0), (0.004, 0), (0.006, 1), (-0.001, 0), (-0.004, 0), (-0.006, 35999), (-0.01, 35999),
    (359.99, 35999), (359.994, 35999), (359.996, 0), (359.9999, 0), (360.0, 0), (360.004, 0),
    (720.3, 30), (-180.0, 18000), (180.0, 18000), (-359.996, 0), (-1e-15, 0), (float("nan"), 65535),
    (float("inf"), 65535),
])
def test_heading_cdeg_rounds_then_wraps(deg, cdeg):
    assert heading_cdeg(deg) == cdeg


@pytest.mark.parametrize("deg,whole", [
    (0.0, 0), (0.4, 0), (-0.4, 0), (-0.6, 359), (359.4, 359), (359.6, 0), (360.0, 0), (-1e-15, 0),
    (719.7, 0), (float("nan"), 0),
])
def test_vfr_hud_heading_rounds_then_wraps(deg, whole):
    assert heading_deg_int(deg) == whole


NAMES = ("psi_deg", "phi_deg", "theta_deg", "vt_mps", "alt_m", "lat_deg", "lon_deg", "n_m", "e_m", "d_m",
         "gamma_deg", "true_psi_deg")
#: (heading, course) per step, degrees: just either side of north, both ways
STEPS = [(-0.01, -0.01), (-0.001, -0.001), (0.0, 0.0), (0.004, 0.004), (359.994, 359.994),
         (359.996, 359.996), (359.6, 359.6), (360.0, 360.0), (0.4, 0.4), (-0.6, -0.6), (180.0, 180.0),
         (-180.0, -180.0)]


def test_frames_across_north_stay_in_range_and_round_to_the_nearest(tmp_path):
    client = RawClient()
    dt = 0.01
    rates = {k: 100.0 for k in ("HEARTBEAT", "ATTITUDE", "GLOBAL_POSITION_INT", "GPS_RAW_INT", "VFR_HUD",
                                "SYS_STATUS", "SERVO_OUTPUT_RAW", "NAMED_VALUE_FLOAT")}
    sink = MavlinkSink(f"udpout:127.0.0.1:{client.port}", rates_hz=rates)
    try:
        sink.start(RunMeta("north", "yf22", "c", dt, 1.0, NAMES))
        n = e = 0.0
        vt = 40.0
        for k, (psi, course) in enumerate(STEPS):
            if k:  # move along `course` so the ground velocity points there
                n += vt * dt * math.cos(math.radians(course))
                e += vt * dt * math.sin(math.radians(course))
            vals = dict.fromkeys(NAMES, 0.0)
            vals.update(psi_deg=psi, true_psi_deg=psi, vt_mps=vt, n_m=n, e_m=e, lat_deg=47.0, lon_deg=8.0)
            sink.step(k * dt, vals)
        msgs = client.receive(0.3)
    finally:
        sink.close()
        client.close()
    by = {}
    for m in msgs:
        by.setdefault(m.get_type(), []).append(m)
    hdg = [m.hdg for m in by["GLOBAL_POSITION_INT"]]
    vfr = [m.heading for m in by["VFR_HUD"]]
    cog = [m.cog for m in by["GPS_RAW_INT"]]
    yaw = [m.yaw for m in by["ATTITUDE"]]
    assert len(hdg) == len(vfr) == len(cog) == len(yaw) == len(STEPS)
    assert hdg == [35999, 0, 0, 0, 35999, 0, 35960, 0, 40, 35940, 18000, 18000]
    assert vfr == [0, 0, 0, 0, 0, 0, 0, 0, 0, 359, 180, 180]
    # the first course comes from psi (no previous position), the others from the displacement
    assert cog[1:] == [0, 0, 0, 35999, 0, 35960, 0, 40, 35940, 18000, 18000]
    assert all(0 <= x <= 35999 for x in hdg + cog) and all(0 <= x <= 359 for x in vfr)
    assert all(-math.pi - 1e-6 <= y <= math.pi + 1e-6 for y in yaw)
    for y, (psi, _) in zip(yaw, STEPS):  # the same direction, wrapped
        assert math.cos(y) == pytest.approx(math.cos(math.radians(psi)), abs=1e-6)
        assert math.sin(y) == pytest.approx(math.sin(math.radians(psi)), abs=1e-6)
    assert abs(yaw[0]) < 1e-3 and abs(yaw[4]) < 1e-3 and abs(yaw[5]) < 1e-3  # near 0, not near ±2pi


# ------------------------------------------------------------------ Rerun
rrd_reader = pytest.importorskip("rerun.chunk").RrdReader

RR_NAMES = ("psi_deg", "true_psi_deg", "phi_deg", "theta_deg", "n_m", "e_m", "d_m")


def _turns_through_north(dt=0.01, n=400):
    """A heading that turns left through north, right back through it, with a gap and a 0..360 source."""
    t = np.arange(n) * dt
    h = 10.0 - 40.0 * np.sin(np.pi * t / (n * dt))  # 10 -> -30 -> 10 deg, across north twice
    raw = np.mod(h, 360.0)  # what a runner publishes: 350..360 / 0..10
    raw[150:153] = np.nan
    return t, h, raw


def _record(path, t, raw, block):
    from aftc_flight.telemetry.rerun_sink import RerunSink

    sink = RerunSink("save", path=path, flush_every_s=0.5)
    meta = RunMeta("north", "yf22", "c", 0.01, float(t[-1]), RR_NAMES)
    sink.start(meta)
    rows = np.zeros((len(t), len(RR_NAMES)))
    rows[:, 0] = rows[:, 1] = raw
    rows[:, 4] = np.arange(len(t))
    if block:
        for i in range(0, len(t), 37):
            sink.step_block(t[i:i + 37], rows[i:i + 37])
    else:
        for i in range(len(t)):
            sink.step_row(float(t[i]), rows[i])
    sink.finish(RunResult("north", "yf22", "c", "ok", None, "", float(t[-1]), 0.0, t, {}, [], {}))
    return sink


def _heading_series(path):
    from .test_rerun_sink import read_rrd

    data, _ = read_rrd(path)
    e = data["/c/signals/deg"]
    order = np.argsort(e["t"])
    vals = np.array([row for row in e["Scalars:scalars"]], dtype=float)[order]
    return np.array(e["t"])[order], vals  # columns in the order psi, true_psi, phi, theta


@pytest.mark.parametrize("block", [False, True])
def test_rerun_heading_is_unwrapped_across_north(tmp_path, block):
    t, h, raw = _turns_through_north()
    sink = _record(tmp_path / "n.rrd", t, raw, block)
    assert sink.written_files() == (tmp_path / "n.rrd",)
    tt, vals = _heading_series(tmp_path / "n.rrd")
    assert np.allclose(tt, t)
    for col in (0, 1):  # psi_deg, true_psi_deg
        got = vals[:, col]
        ok = np.isfinite(raw)
        assert np.array_equal(np.isfinite(got), ok)  # the gap stays a gap
        assert np.allclose(got[ok], h[ok], atol=1e-9)  # continuous through north, starting in -180..180
        assert np.max(np.abs(np.diff(got[ok]))) < 1.0  # no vertical line at 0/360
        assert np.allclose(np.mod(got[ok], 360.0), raw[ok], atol=1e-9)  # the same compass heading


def test_rerun_heading_delivery_forms_agree_and_the_pose_is_unchanged(tmp_path):
    t, _, raw = _turns_through_north()
    _record(tmp_path / "rows.rrd", t, raw, False)
    _record(tmp_path / "block.rrd", t, raw, True)
    a, b = _heading_series(tmp_path / "rows.rrd"), _heading_series(tmp_path / "block.rrd")
    assert np.array_equal(a[0], b[0]) and np.allclose(a[1], b[1], equal_nan=True)
    from .test_rerun_sink import read_rrd

    pose, _ = read_rrd(tmp_path / "rows.rrd")
    q = np.array([x[0] for x in pose["/world/c/aircraft"]["Transform3D:quaternion"]])
    qt = np.array(pose["/world/c/aircraft"]["t"])
    k = np.rint(qt / 0.01).astype(int)
    yaw = np.degrees(2 * np.arctan2(q[:, 2], q[:, 3]))  # phi = theta = 0: a pure yaw quaternion
    ok = np.isfinite(raw[k])
    assert np.allclose(np.cos(np.radians(yaw[ok])), np.cos(np.radians(raw[k][ok])), atol=1e-5)
    assert np.allclose(np.sin(np.radians(yaw[ok])), np.sin(np.radians(raw[k][ok])), atol=1e-5)
