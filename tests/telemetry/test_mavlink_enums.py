"""MAVLink enum values come from pymavlink's dialect, never retyped as integers (issue 15, item 2).

Three checks over the source of ``aftc_flight/telemetry/*.py``, each knowing what an enum is from the
dialect itself (not from our constants):

* every argument of a ``<msg>_encode``/``<msg>_send`` call, of ``_emit("<MSG>", (...))``, of
  ``send_statustext(text, severity, ...)`` and of ``_ack(msg, result)`` that lands in a field the
  dialect types with an enum (``fieldenums_by_name``: MAV_TYPE, MAV_STATE, MAV_SEVERITY, MAV_RESULT,
  MAV_MISSION_RESULT, GPS_FIX_TYPE, ...) must not be an integer literal (a 0 is allowed where the
  enum has no 0 entry: an empty bitmask);
* no integer literal in the code of the ``mavlink_*`` modules (comments and strings excepted) equals
  one of the distinctive dialect values the vehicle uses (command ids, FAILURE_UNIT_SYSTEM_SERVO,
  message ids, capability bits, SYS_STATUS sensor bits);
* no module-level name spelled like a dialect enum entry (``MAV_CMD_INJECT_FAILURE``,
  ``_STATE_STANDBY``, ``FAILURE_TYPE_OK``...) is bound to an integer literal.

And the constants the modules export equal the dialect's, and the vehicle behaves by them.
"""

from __future__ import annotations

import ast
import io
import os
import tokenize
from pathlib import Path

import pytest

os.environ.setdefault("MAVLINK20", "1")

from pymavlink.dialects.v20 import common as mavlink2  # noqa: E402

PKG = Path(__file__).resolve().parents[2] / "aftc_flight" / "telemetry"
SOURCES = sorted(PKG.glob("*.py"))

#: message name -> (field names in argument order, {field: enum})
_MSGS = {c.msgname: (list(c.fieldnames), dict(c.fieldenums_by_name)) for c in mavlink2.mavlink_map.values()}
#: every enum entry name of the dialect (MAV_CMD_INJECT_FAILURE, FAILURE_TYPE_OK, ...)
_ENTRY_NAMES = {e.name for entries in mavlink2.enums.values() for e in entries.values()}
_ENTRY_NAMES |= {n for n in dir(mavlink2) if n.startswith("MAVLINK_MSG_ID_")}


def _literal_value(node: ast.AST) -> int | None:
    try:
        v = ast.literal_eval(node)
    except ValueError:
        return None
    return v if type(v) is int else None


def _stands_for_entry(enum: str, node: ast.AST) -> bool:
    """An integer literal in a field of ``enum``, other than a 0 where the enum has no 0 entry (an
    empty bitmask: no flag set)."""
    if not _int_literal(node):
        return False
    v = _literal_value(node)
    return not (v == 0 and 0 not in mavlink2.enums.get(enum, {}))


def _int_literal(node: ast.AST) -> bool:
    """An integer literal, or an expression made only of integer literals (``128 | 16``, ``-1``)."""
    if isinstance(node, ast.Constant):
        return type(node.value) is int
    if isinstance(node, ast.UnaryOp):
        return _int_literal(node.operand)
    if isinstance(node, ast.BinOp):
        return _int_literal(node.left) and _int_literal(node.right)
    return False


def _call_name(node: ast.Call) -> str:
    f = node.func
    return f.attr if isinstance(f, ast.Attribute) else f.id if isinstance(f, ast.Name) else ""


def enum_literals(source: str, filename: str = "<src>") -> list[str]:
    """``file:line field=value (ENUM)`` for every integer literal passed where the dialect wants an enum."""
    bad: list[str] = []
    for node in ast.walk(ast.parse(source)):
        if not isinstance(node, ast.Call):
            continue
        name = _call_name(node)
        args: list[ast.AST] = list(node.args)
        msg = None
        if name.endswith("_encode") or name.endswith("_send"):
            msg = name.rsplit("_", 1)[0].upper()
        elif name == "_emit" and len(args) == 2 and isinstance(args[0], ast.Constant) \
                and isinstance(args[1], ast.Tuple):
            msg, args = str(args[0].value), list(args[1].elts)
        elif name == "send_statustext" and len(args) >= 2:
            msg, args = "STATUSTEXT", [args[1]]
            fields = ["severity"]
        elif name == "_ack" and len(args) >= 2:
            msg, args = "COMMAND_ACK", [None, args[1]]
            fields = ["command", "result"]
        if msg not in _MSGS:
            continue
        if name not in ("send_statustext", "_ack"):
            fields = _MSGS[msg][0]
        enums = _MSGS[msg][1]
        for field, arg in zip(fields, args):
            if arg is not None and field in enums and _stands_for_entry(enums[field], arg):
                bad.append(f"{filename}:{arg.lineno} {msg}.{field}={ast.unparse(arg)} ({enums[field]})")
        for kw in node.keywords:
            if kw.arg in enums and _stands_for_entry(enums[kw.arg], kw.value):
                bad.append(f"{filename}:{kw.value.lineno} {msg}.{kw.arg}={ast.unparse(kw.value)} ({enums[kw.arg]})")
    return bad


#: dialect values distinctive enough that an integer literal equal to one is a retyped enum
_DISTINCTIVE_NAMES = (
    "MAV_CMD_INJECT_FAILURE", "MAV_CMD_SET_MESSAGE_INTERVAL", "MAV_CMD_REQUEST_MESSAGE",
    "MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES", "FAILURE_UNIT_SYSTEM_SERVO", "MAVLINK_MSG_ID_AUTOPILOT_VERSION",
    "MAVLINK_MSG_ID_HOME_POSITION", "MAVLINK_MSG_ID_NAMED_VALUE_FLOAT", "MAVLINK_MSG_ID_VFR_HUD",
    "MAV_PROTOCOL_CAPABILITY_MAVLINK2", "MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_C_CAST",
    "MAV_SYS_STATUS_SENSOR_ANGULAR_RATE_CONTROL", "MAV_SYS_STATUS_SENSOR_ATTITUDE_STABILIZATION",
    "MAV_SYS_STATUS_SENSOR_YAW_POSITION", "MAV_SYS_STATUS_SENSOR_XY_POSITION_CONTROL",
    "MAV_SYS_STATUS_AHRS",
)
DISTINCTIVE = {getattr(mavlink2, n): n for n in _DISTINCTIVE_NAMES}


def distinctive_literals(source: str, filename: str = "<src>") -> list[str]:
    """``file:line value (ENUM)`` for each number token of the code equal to a distinctive dialect value
    (applied to the MAVLink modules: elsewhere 148 can be a colour component)."""
    bad = []
    for tok in tokenize.generate_tokens(io.StringIO(source).readline):
        if tok.type != tokenize.NUMBER:
            continue
        try:
            v = int(tok.string, 0)
        except ValueError:
            continue
        if v in DISTINCTIVE:
            bad.append(f"{filename}:{tok.start[0]} {tok.string} ({DISTINCTIVE[v]})")
    return bad


def retyped_constants(source: str, filename: str = "<src>") -> list[str]:
    """Module-level ``NAME = <int literal>`` where NAME (less a leading ``_``) is, or is the tail after a
    prefix of, a dialect enum entry name (``_STATE_STANDBY`` -> MAV_STATE_STANDBY)."""
    bad = []
    for node in ast.parse(source).body:
        if not isinstance(node, ast.Assign):
            continue
        pairs: list[tuple[ast.AST, ast.AST]] = []
        for target in node.targets:
            if isinstance(target, ast.Tuple) and isinstance(node.value, ast.Tuple):
                pairs += list(zip(target.elts, node.value.elts))
            else:
                pairs.append((target, node.value))
        for target, value in pairs:
            if not (isinstance(target, ast.Name) and _int_literal(value)):
                continue
            key = target.id.lstrip("_")
            if len(key) >= 6 and any(e == key or e.endswith("_" + key) for e in _ENTRY_NAMES):
                bad.append(f"{filename}:{node.lineno} {target.id} = {ast.unparse(value)}")
    return bad


# ------------------------------------------------------------------ the checks catch what they should
def test_the_checks_catch_retyped_enums():
    """The three scanners flag the forms the tree had before the fix (so a green run means something)."""
    old = (
        "_CMD_INJECT_FAILURE = 420\n"
        "_STATE_STANDBY, _STATE_ACTIVE = 3, 4\n"
        "MAV_RESULT_DENIED = 2\n"
        "_MODE_FLAGS = 128 | 16 | 4 | 1\n"
        "def f(self, msg, v):\n"
        "    if msg.command == 420:\n"
        "        self._ack(msg, 3)\n"
        "    self.send_statustext('x', 4, 0.0)\n"
        "    self._emit('HEARTBEAT', (1, 0, self._flags, 0, 4, 3))\n"
        "    self._send(self._mav.mission_ack_encode(1, 1, 3, 0))\n"
        "    self._emit('GPS_RAW_INT', (0, 3, 1, 2, 3, 80, 120, 0, 0, 12, 0, 0, 0, 0, 0, 0))\n"
    )
    assert len(retyped_constants(old)) == 4  # _CMD_INJECT_FAILURE, _STATE_STANDBY, _STATE_ACTIVE, MAV_RESULT_DENIED
    assert [b.split()[1] for b in distinctive_literals(old)] == ["420", "420"]
    found = " ".join(enum_literals(old))
    for want in ("COMMAND_ACK.result=3", "STATUSTEXT.severity=4", "HEARTBEAT.type=1", "HEARTBEAT.autopilot=0",
                 "HEARTBEAT.system_status=4", "MISSION_ACK.type=3", "MISSION_ACK.mission_type=0",
                 "GPS_RAW_INT.fix_type=3"):
        assert want in found, (want, found)
    assert "HEARTBEAT.mavlink_version" not in found  # not an enum field
    fixed = ("def f(self, msg):\n    self._ack(msg, MAV_RESULT_UNSUPPORTED)\n"
             "    self.send_statustext('x', _SEV_WARNING, 0.0)\n")
    assert enum_literals(fixed) == [] and distinctive_literals(fixed) == [] and retyped_constants(fixed) == []


@pytest.mark.parametrize("path", SOURCES, ids=lambda p: p.name)
def test_no_integer_literal_stands_in_for_a_dialect_enum(path):
    src = path.read_text()
    bad = enum_literals(src, path.name) + retyped_constants(src, path.name)
    if path.name.startswith("mavlink"):
        bad += distinctive_literals(src, path.name)
    assert bad == [], "retyped MAVLink enums (use pymavlink's dialect, .mavlink_dialect):\n" + "\n".join(bad)


# ------------------------------------------------------------------ the constants and the vehicle
def test_exported_constants_are_the_dialects():
    from aftc_flight.telemetry import mavlink_inject, mavlink_link, mavlink_params

    for mod in (mavlink_inject, mavlink_params):
        names = [n for n in vars(mod) if n in _ENTRY_NAMES]
        assert names, mod.__name__
        for n in names:
            assert getattr(mod, n) == getattr(mavlink2, n), n
    assert mavlink_link._MSG_IDS == {n: getattr(mavlink2, f"MAVLINK_MSG_ID_{n}") for n in mavlink_link._MSG_IDS}  # noqa: SLF001
    assert mavlink_inject._TYPE_NAMES[mavlink2.FAILURE_TYPE_INTERMITTENT] == "intermittent"  # noqa: SLF001


def test_importing_the_package_still_imports_no_pymavlink():
    """mavlink_inject now imports the dialect, so the package exposes it lazily."""
    import subprocess
    import sys

    code = ("import sys, aftc_flight.telemetry as t\n"
            "assert not [m for m in sys.modules if m.startswith('pymavlink')]\n"
            "t.map_inject_failure, t.InjectionSettings\n"
            "assert 'pymavlink.dialects.v20.common' in sys.modules\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stderr
