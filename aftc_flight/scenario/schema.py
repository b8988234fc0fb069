"""JSON Schema of the scenario YAML format, and the SI dump that reloads to an equal scenario.

The schema is pydantic's schema of :data:`Scenario` extended to the user's spellings: every
``<stem>_<si>`` key also appears as ``<stem>_<unit>`` for the units of the same quantity, the native
``amplitude``/``offset`` of fault shapes appear with every unit suffix, a file may carry ``extends`` (then
no key is required, since the base may give it), and the plant branches are an ``anyOf`` so that a file
extending a base without repeating ``plant`` still matches. Checks that need the plant descriptor (unit
versus channel, fault timing) are the loader's, and so is the required ``name`` (a base file that
others extend gives everything but the name).
"""

from __future__ import annotations

import copy
from typing import Any

from aftc_flight.plants import PLANTS

from .model import CHANNEL_UNITS, DIMENSIONAL_UNITS, SCENARIO_ADAPTER, ScenarioBase
from .units import SI_SUFFIX_ALIASES, UNITS

__all__ = ["SCHEMA_ID", "FAMILY_SCHEMA_ID", "scenario_json_schema", "dump_scenario"]

SCHEMA_ID = "https://aftc-flight.invalid/schema/scenario.schema.json"
FAMILY_SCHEMA_ID = "https://aftc-flight.invalid/schema/family.schema.json"
_NATIVE = ("amplitude", "offset")


def _unit_aliases(name: str) -> list[str]:
    stem, sep, suffix = name.rpartition("_")
    if not sep or suffix not in SI_SUFFIX_ALIASES:
        return []
    return [f"{stem}_{u}" for u in SI_SUFFIX_ALIASES[suffix] if u != suffix]


def _number_like(prop: dict[str, Any]) -> dict[str, Any]:
    """Schema of an alias: the same type without bounds (bounds apply after conversion)."""
    if prop.get("type") == "number":
        return {"type": "number"}
    if prop.get("type") == "array":
        out = {"type": "array", "items": {"type": "number"}}
        for k in ("minItems", "maxItems"):
            if k in prop:
                out[k] = prop[k]
        return out
    if "anyOf" in prop:
        return {"anyOf": [_number_like(p) if p.get("type") != "null" else p for p in prop["anyOf"]]}
    return {}


def _extend_object(obj: dict[str, Any], native: bool) -> None:
    props = obj.get("properties")
    if not isinstance(props, dict):
        return
    required = list(obj.get("required", []))
    alternatives: list[list[str]] = []
    for name in list(props):
        aliases = _unit_aliases(name)
        if name in _NATIVE and native:
            aliases = [f"{name}_{u}" for u in UNITS]
        for alias in aliases:
            if alias not in props:
                props[alias] = {**_number_like(props[name]), "description": f"{name} given in {alias.rsplit('_', 1)[1]}"}
        if name in required and aliases:
            required.remove(name)
            alternatives.append([name] + aliases)
    if "required" in obj:
        obj["required"] = required
    if alternatives:
        obj.setdefault("allOf", [])
        for alts in alternatives:
            obj["allOf"].append({"anyOf": [{"required": [a]} for a in alts]})


_CHANNEL_MAP_DEFS = {
    "YF22Sensors": ("yf22", "sensor", ("noise", "bias")),
    "_PEMFCSensors": ("pemfc", "sensor", ("noise", "bias")),
    "_LFCSensors": ("lfc", "sensor", ("noise", "bias")),
    "_YF22Detector": ("yf22", "all", ("thresholds",)),
    "_PEMFCDetector": ("pemfc", "all", ("thresholds",)),
    "_LFCDetector": ("lfc", "all", ("thresholds",)),
}


def _channel_key_pattern(plant: str, which: str) -> str:
    d = PLANTS[plant]
    channels = d.sensor_channels if which == "sensor" else d.actuator_channels + d.sensor_channels
    units = "|".join(sorted(UNITS))
    dims = [c for c in channels if CHANNEL_UNITS[plant][c][0] in DIMENSIONAL_UNITS]
    bare = [c for c in channels if c not in dims]
    alts = []
    if dims:  # channels in rad, rad/s, m/s need their unit in the key
        alts.append("(" + "|".join(sorted(dims, key=len, reverse=True)) + f")_({units})")
    if bare:
        alts.append("(" + "|".join(sorted(bare, key=len, reverse=True)) + f")(_({units}))?")
    return "^(" + "|".join(alts) + ")$"


def scenario_json_schema() -> dict[str, Any]:
    """The JSON Schema (draft 2020-12) of a scenario YAML file."""
    schema = copy.deepcopy(SCENARIO_ADAPTER.json_schema(mode="validation"))
    defs = schema.get("$defs", {})
    for def_name, d in defs.items():
        _extend_object(d, native=def_name.endswith("Shape"))
    for def_name, (plant, which, fields) in _CHANNEL_MAP_DEFS.items():
        for f in fields:
            defs[def_name]["properties"][f]["propertyNames"] = {"pattern": _channel_key_pattern(plant, which)}
    for d in defs.values():
        ctrl = d.get("properties", {}).get("controllers")
        if ctrl:
            for alt in ctrl.get("anyOf", [ctrl]):
                if alt.get("type") == "array":
                    alt["uniqueItems"] = True
    branches = schema.pop("oneOf")
    schema.pop("discriminator", None)
    for ref in branches:
        d = defs[ref["$ref"].split("/")[-1]]
        d["properties"]["extends"] = {"type": "string", "description": "base file, relative to this file"}
        d["patternProperties"] = {"^x-": {"description": "ignored: a place for YAML anchors"}}
        # `name` is left to the loader: a base file (scenarios/base/) gives everything but the name
        required = [r for r in d.pop("required", []) if r != "name"]
        d["if"] = {"required": ["extends"]}
        d["else"] = {"required": required}
        if "allOf" in d:  # required-with-unit-alias alternatives also only apply without extends
            d["else"]["allOf"] = d.pop("allOf")
    schema["anyOf"] = branches
    return {
        "$schema": "https://json-schema.org/draft/2020-12/schema",
        "$id": SCHEMA_ID,
        "title": "aftc-flight scenario",
        "description": "Fault-injection scenario for aftc-flight (plant: yf22 | pemfc | lfc). Keys carry units.",
        **schema,
    }


def dump_scenario(scenario: ScenarioBase) -> dict[str, Any]:
    """A plain SI mapping of ``scenario`` (JSON/YAML-ready) that :func:`validate_scenario` turns back into an equal scenario."""
    return scenario.model_dump(mode="json", by_alias=True)
