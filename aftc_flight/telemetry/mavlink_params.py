"""The vehicle's small parameter list (MAVLink parameter protocol, values sent C-cast as float)."""

from __future__ import annotations

import math
from dataclasses import dataclass

from .mavlink_dialect import mavlink2 as _ml

MAV_PARAM_TYPE_INT32 = _ml.MAV_PARAM_TYPE_INT32
MAV_PARAM_TYPE_REAL32 = _ml.MAV_PARAM_TYPE_REAL32


@dataclass
class Param:
    """One parameter: id (≤ 16 chars), type, value, bounds, whether a ground station may set it."""

    name: str
    type: int
    value: float
    lo: float
    hi: float
    writable: bool = True
    doc: str = ""


class ParamTable:
    """Ordered parameter list with validated sets.

    Parameters
    ----------
    system_id, component_id : int
        Reported read-only as ``MAV_SYS_ID`` and ``MAV_COMP_ID``.
    failure_injection_enabled : bool
        Initial ``SYS_FAILURE_EN`` (PX4's name; QGroundControl shows its failure page when it exists).
    """

    def __init__(self, system_id: int, component_id: int, failure_injection_enabled: bool = True) -> None:
        I, R = MAV_PARAM_TYPE_INT32, MAV_PARAM_TYPE_REAL32
        self._params = [
            Param("SYS_FAILURE_EN", I, 1.0 if failure_injection_enabled else 0.0, 0, 1, True,
                  "accept MAV_CMD_INJECT_FAILURE (1) or deny it (0)"),
            Param("MAV_SYS_ID", I, float(system_id), 1, 255, False, "MAVLink system id"),
            Param("MAV_COMP_ID", I, float(component_id), 1, 255, False, "MAVLink component id"),
            Param("FI_SRV_BIAS_DEG", R, 5.0, -30.0, 30.0, True, "servo WRONG: surface bias, deg"),
            Param("FI_SRV_HO_DEG", R, 25.0, -90.0, 90.0, True, "servo GARBAGE: hardover position, deg"),
            Param("FI_SRV_LOE", R, 0.5, 0.0, 1.0, True, "servo SLOW: fraction of effectiveness lost"),
            Param("FI_SNS_BIAS", R, 2.0, -50.0, 50.0, True, "sensor WRONG: bias, deg, deg/s or m/s"),
            Param("FI_SNS_NOISE", R, 2.0, 0.0, 50.0, True, "sensor GARBAGE: noise 1-sigma"),
            Param("FI_LNK_DELAY_S", R, 0.1, 0.0, 10.0, True,
                  "servo/sensor DELAYED: command/measurement link transport delay, s"),
            Param("FI_LNK_DROP_P", R, 0.5, 0.0, 1.0, True,
                  "servo/sensor INTERMITTENT: probability a link sample is lost (last one held)"),
        ]
        self._index = {p.name: i for i, p in enumerate(self._params)}

    def __len__(self) -> int:
        return len(self._params)

    def __iter__(self):
        return iter(self._params)

    def get(self, name: str) -> Param | None:
        i = self._index.get(name)
        return None if i is None else self._params[i]

    def by_index(self, index: int) -> Param | None:
        return self._params[index] if 0 <= index < len(self._params) else None

    def index_of(self, name: str) -> int:
        return self._index[name]

    def value(self, name: str) -> float:
        p = self.get(name)
        if p is None:
            raise KeyError(name)
        return p.value

    def set(self, name: str, value: float) -> tuple[Param | None, bool]:
        """Try to set a parameter; return (param or None if unknown, accepted)."""
        p = self.get(name)
        if p is None:
            return None, False
        try:
            v = float(value)
        except (TypeError, ValueError):
            return p, False
        if not p.writable or not math.isfinite(v) or not (p.lo <= v <= p.hi):
            return p, False
        if p.type == MAV_PARAM_TYPE_INT32:
            if not v.is_integer():
                return p, False
        p.value = v
        return p, True
