"""The pymavlink MAVLink 2 dialect the MAVLink modules take their enums and message ids from.

Every MAVLink enum value (``MAV_CMD_*``, ``MAV_RESULT_*``, ``FAILURE_UNIT_*``, ``FAILURE_TYPE_*``,
``MAV_STATE_*``, ``MAV_SEVERITY_*``, ``MAV_TYPE_*``, message ids, ...) used by the telemetry package comes
from this module, never retyped as an integer (``tests/telemetry/test_mavlink_enums.py`` checks it).
``pymavlink.dialects.v20.common`` is the MAVLink 2 module whatever ``MAVLINK20`` says (only
``pymavlink.mavutil`` reads that variable); importing this module imports pymavlink, so only the MAVLink
modules (themselves imported lazily by the package) import it.
"""

from __future__ import annotations

from pymavlink.dialects.v20 import common as mavlink2

__all__ = ["mavlink2"]
