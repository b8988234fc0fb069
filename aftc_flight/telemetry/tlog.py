"""Telemetry log (``.tlog``): each record is an 8-byte big-endian microsecond timestamp + raw packet."""

from __future__ import annotations

import struct
from pathlib import Path

from .errors import TelemetryError

_STAMP = struct.Struct(">Q")


class TlogWriter:
    """Append MAVLink packets to a ``.tlog`` readable by pymavlink (``mavlogdump``) and MAVExplorer.

    Parameters
    ----------
    path : Path
        File to create (parent directories are made).
    """

    def __init__(self, path: Path) -> None:
        self.path = Path(path)
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            self._f = open(self.path, "wb")  # noqa: SIM115 - closed in close()
        except OSError as exc:
            raise TelemetryError(f"cannot write tlog {self.path}: {exc.strerror or exc}") from None
        self.records = 0

    def write(self, stamp_us: int, packet: bytes | bytearray) -> None:
        """Write one record stamped ``stamp_us`` (µs since the Unix epoch)."""
        if self._f is None:
            return
        self._f.write(_STAMP.pack(max(0, int(stamp_us))) + packet)  # one buffered write per record
        self.records += 1

    def write_many(self, stamps_us: list[int], packets: list[bytes]) -> None:
        """Write several records (the same bytes as :meth:`write` on each, in one buffered write)."""
        if self._f is None or not packets:
            return
        pack = _STAMP.pack
        self._f.write(b"".join([pack(max(0, int(s))) + p for s, p in zip(stamps_us, packets)]))
        self.records += len(packets)

    def close(self) -> None:
        if self._f is not None:
            self._f.close()
            self._f = None
