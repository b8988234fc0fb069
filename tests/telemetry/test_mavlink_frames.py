"""The fast MAVLink framer packs the same bytes as pymavlink (signed and unsigned, seq interleaved)."""

import math
import os
import socket

import numpy as np
import pytest

os.environ.setdefault("MAVLINK20", "1")
from pymavlink.dialects.v20 import common as mavlink2  # noqa: E402

from aftc_flight.telemetry import SyntheticFlight  # noqa: E402
from aftc_flight.telemetry.mavlink_frames import FrameEncoder  # noqa: E402
from aftc_flight.telemetry.mavlink_link import _ENCODE, MavlinkSink  # noqa: E402

KEY = bytes(range(7, 39))


class _Out:
    def __init__(self):
        self.frames = []

    def write(self, buf):
        self.frames.append(bytes(buf))


def _args(name, rng):
    """Arguments in <name>_encode order with values across each field's range (zeros included, so
    trailing-zero trimming is exercised)."""
    u = lambda hi: int(rng.integers(0, hi))  # noqa: E731
    i = lambda lo, hi: int(rng.integers(lo, hi))  # noqa: E731
    f = lambda: float(rng.choice([0.0, rng.normal() * 10, math.nan, -1e-3]))  # noqa: E731
    return {
        "HEARTBEAT": lambda: (u(30), u(20), u(256), u(2**32), u(9), 3),
        "ATTITUDE": lambda: (u(2**32), f(), f(), f(), f(), f(), f()),
        "GLOBAL_POSITION_INT": lambda: (u(2**32), i(-900000000, 900000000), i(-1800000000, 1800000000),
                                        i(-2**31, 2**31), i(-2**31, 2**31), i(-32768, 32768), i(-32768, 32768),
                                        i(-32768, 32768), u(36000)),
        "GPS_RAW_INT": lambda: (u(2**63), u(9), i(-900000000, 900000000), i(-1800000000, 1800000000),
                                i(-2**31, 2**31), u(65536), u(65536), u(65535), u(36000), u(256),
                                i(-2**31, 2**31), u(2**32), u(2**32), u(2**32), u(2**32), u(36000)),
        "VFR_HUD": lambda: (f(), f(), i(-180, 360), u(101), f(), f()),
        "SYS_STATUS": lambda: (u(2**32), u(2**32), u(2**32), u(1001), u(65536), i(-1, 32767), i(-1, 101),
                               u(10001), u(65536), 0, 0, 0, 0, u(2**32), u(2**32), 0),
        "SERVO_OUTPUT_RAW": lambda: (u(2**32), u(256), *[int(rng.choice([0, 1000, 1500, 2000])) for _ in range(16)]),
        "NAMED_VALUE_FLOAT": lambda: (u(2**32), rng.choice([b"fe_ail", b"fi_rud", b"fe_sta_l"]).item(), f()),
    }[name]()


@pytest.mark.parametrize("key", [None, KEY], ids=["unsigned", "signed"])
def test_frames_equal_pymavlink(key):
    rng = np.random.default_rng(11)
    ref, fast = (mavlink2.MAVLink(_Out(), srcSystem=7, srcComponent=1) for _ in range(2))
    for m in (ref, fast):
        if key is not None:
            m.signing.secret_key, m.signing.sign_outgoing, m.signing.link_id = key, True, 0
            m.signing.timestamp = 123456789
    enc = FrameEncoder(fast, mavlink2, tuple(_ENCODE))
    for k in range(400):
        name = list(_ENCODE)[k % len(_ENCODE)]
        args = _args(name, rng)
        ref.send(getattr(ref, _ENCODE[name])(*args))
        fast.file.write(enc.encode(name, args))
        if k % 37 == 0:  # pymavlink-made frames on the same link in between (STATUSTEXT, acks)
            for m in (ref, fast):
                m.send(m.statustext_encode(4, b"aileron fault detected", 0, 0))
    assert len(ref.file.frames) == 411 and ref.file.frames == fast.file.frames
    assert ref.seq == fast.seq and ref.signing.timestamp == fast.signing.timestamp
    assert ref.total_bytes_sent == fast.total_bytes_sent and ref.total_packets_sent == fast.total_packets_sent


def test_out_of_range_values_raise_like_pymavlink():
    enc = FrameEncoder(mavlink2.MAVLink(_Out()), mavlink2, ("ATTITUDE",))
    with pytest.raises(Exception) as e_fast:
        enc.encode("ATTITUDE", (-1, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0))
    m = mavlink2.MAVLink(_Out())
    with pytest.raises(Exception) as e_ref:
        m.send(m.attitude_encode(-1, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0))
    assert type(e_fast.value) is type(e_ref.value)


def test_the_link_sends_the_same_frames_with_and_without_the_fast_framer(tmp_path):
    gcs = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    gcs.bind(("127.0.0.1", 0))
    gcs.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 1 << 22)
    logs = []
    try:
        for fast in (True, False):
            path = tmp_path / f"{fast}.tlog"
            sink = MavlinkSink(f"udpout:127.0.0.1:{gcs.getsockname()[1]}", tlog_path=path, key=KEY,
                               wall_clock=lambda: 1.7e9)
            if not fast:
                sink._frames = None  # noqa: SLF001 - the pymavlink path, for reference
            SyntheticFlight(3.0).run([sink])
            logs.append(path.read_bytes())
    finally:
        gcs.close()
    assert len(logs[0]) > 10000 and logs[0] == logs[1]
