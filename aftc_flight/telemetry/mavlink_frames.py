"""MAVLink 2 framing of the streamed messages without building pymavlink message objects.

pymavlink builds a message object per frame (``*_encode``), then ``MAVLink.send`` packs it: about
10 µs per frame, most of the link's cost at ~66 frames per simulated second. :class:`FrameEncoder`
packs the same bytes straight from the argument tuple with the message class's own ``struct`` layout,
field order, CRC extra and id (read from the pymavlink dialect, nothing retyped), and keeps the
``MAVLink`` object's sequence number and signing timestamp advancing exactly as ``MAVLink.send``
does, so frames made here and by pymavlink interleave on one link. ``tests/telemetry`` checks the
bytes equal pymavlink's for every streamed message, signed and unsigned.

Frame layout (MAVLink 2, https://mavlink.io/en/guide/serialization.html): ``0xFD len incompat compat
seq sysid compid msgid(3)`` + payload with trailing zero bytes removed (at least one byte kept) +
CRC-16/MCRF4XX over everything after the magic byte and then the message's CRC extra byte; signed
frames add ``link_id`` + 48-bit timestamp + the first 6 bytes of SHA-256(key + frame so far).
"""

from __future__ import annotations

import hashlib
import struct
from typing import Any, Sequence

_HEADER = struct.Struct("<BBBBBBBHB")
_CRC = struct.Struct("<H")
_SIGN = struct.Struct("<BQ")
_MAGIC_V2 = 253
_IFLAG_SIGNED = 0x01


class _Layout:
    __slots__ = ("msg_id", "name", "crc_extra", "packer", "perm")

    def __init__(self, cls: Any) -> None:
        packer = cls.unpacker
        if len(packer.unpack(bytes(packer.size))) != len(cls.ordered_fieldnames):  # one item per field
            raise ValueError(f"{cls.msgname}: numeric array fields are not supported by the fast framer")
        self.msg_id = int(cls.id)
        self.name = str(cls.msgname)
        self.crc_extra = int(cls.crc_extra)
        self.packer = cls.unpacker
        # argument (fieldnames) order -> wire (ordered_fieldnames) order
        perm = tuple(cls.fieldnames.index(n) for n in cls.ordered_fieldnames)
        self.perm = None if perm == tuple(range(len(perm))) else perm


class FrameEncoder:
    """Pack MAVLink 2 frames for a ``pymavlink`` ``MAVLink`` object (its ids, seq and signing state).

    Parameters
    ----------
    mav : pymavlink MAVLink
        The link's encoder: ``srcSystem``, ``srcComponent``, ``seq`` and ``signing`` are read and
        advanced as ``mav.send`` would.
    dialect : module
        The pymavlink MAVLink 2 dialect module (``pymavlink.dialects.v20.common``).
    names : sequence of str
        Message names to prepare (e.g. ``ATTITUDE``); arguments are given in the order of the
        dialect's ``<name>_encode`` signature.
    """

    def __init__(self, mav: Any, dialect: Any, names: Sequence[str]) -> None:
        self._mav = mav
        self._crc = dialect.mcrf4xx  # fastcrc; None without it (then use pymavlink's own path)
        if self._crc is None:
            raise ValueError("fastcrc is not installed")
        classes = {c.msgname: c for c in dialect.mavlink_map.values()}
        self._layouts = {n: _Layout(classes[n]) for n in names}

    def encode(self, name: str, args: Sequence[Any]) -> bytes:
        """The frame of message ``name`` with ``args`` in ``<name>_encode`` order; advances seq/signing.

        Raises ``struct.error`` for a value out of its field's range, as pymavlink does.
        """
        lay = self._layouts[name]
        perm = lay.perm
        payload = lay.packer.pack(*(args if perm is None else [args[i] for i in perm]))
        trimmed = payload.rstrip(b"\x00")
        if not trimmed:
            trimmed = payload[:1]
        mav = self._mav
        signing = mav.signing
        signed = bool(signing.sign_outgoing)
        mid = lay.msg_id
        buf = _HEADER.pack(_MAGIC_V2, len(trimmed), _IFLAG_SIGNED if signed else 0, 0, mav.seq, mav.srcSystem,
                           mav.srcComponent, mid & 0xFFFF, mid >> 16) + trimmed
        crc = self._crc(bytes((lay.crc_extra,)), self._crc(buf[1:], 0xFFFF))
        buf += _CRC.pack(crc)
        if signed:
            buf += _SIGN.pack(signing.link_id, signing.timestamp)[:7]
            buf += hashlib.sha256(signing.secret_key + buf).digest()[:6]
            signing.timestamp += 1
        mav.seq = (mav.seq + 1) % 256
        mav.total_packets_sent += 1
        mav.total_bytes_sent += len(buf)
        return buf
