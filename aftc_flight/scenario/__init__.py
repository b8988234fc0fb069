"""Scenario files: YAML with line numbers, ``extends``, strict validation, SI normalisation, JSON Schema.

Public API (one line each)
--------------------------
load_scenario(path) -> ScenarioBase
    Load a YAML file, merge its ``extends`` chain, validate; raises :class:`ScenarioError`.
ScenarioError, ScenarioIssue
    Error with ``.issues`` (file, line, col, key, message, severity); ``str()`` gives ``file:LINE:COL: key: message`` lines.
scenario_warnings(path, scenario=None) -> list[ScenarioIssue]
    Where a valid scenario leaves the plant data's validity (``severity="warning"``, ``str()`` gives
    ``file:LINE:COL: key: warning: message``); never an error: print them and run.
Scenario, SCENARIO_ADAPTER, validate_scenario(mapping)
    The discriminated union (on ``plant``) of the plant scenarios and its pydantic TypeAdapter.
ScenarioBase, YF22Scenario, PEMFCScenario, LFCScenario
    Validated, frozen scenario models. Common fields: ``name, description, plant, duration_s, dt_s`` (filled
    with the plant default), ``seed, commands, faults, controllers`` (filled with the plant's defaults),
    ``detector, outputs``; ``.descriptor`` (plant descriptor), ``.command_values(signal, t_s, trim_value)``.
    YF-22 adds ``initial`` (airspeed_mps, altitude_m, heading_rad, latitude_rad, longitude_rad, trim),
    ``limits`` (aileron_rad, stabilator_rad, rudder_rad, rate_radps; None = aircraft file), ``environment``
    (turbulence, wind_ned_mps), ``sensors`` (noise/bias per sensor channel in SI, angular_accel) and
    ``model_error`` (control_effectiveness, aero_moments, inertia). PEMFC adds ``initial`` (partial pressures,
    atm) and ``sensors``; LFC adds ``initial.x_pu`` and ``sensors``.
Fault
    ``channel, mode, shape, kind`` (actuator | sensor | link); ``.shape_object(default_seed)`` builds the core
    shape (``aftc_flight.core``). Shape values are SI / channel-native (rad, rad/s, pu, atm).
StepShape, RampShape, TriangleShape, SineShape, SquareShape, IntermittentShape, SumShape, Shape
    Fault shapes (``type:`` step | ramp | triangle | sine | square | intermittent | sum), ``.to_core()``.
ConstantSegment, StepSegment, DoubletSegment, RampSegment, SineSegment, TableSegment, Segment, profile_values
    Command segments (values in the signal's unit, e.g. ``mu_deg`` in degrees), summed per signal.
YF22Initial, PEMFCInitial, LFCInitial
    Initial-condition sections (also YF22Limits, YF22Environment, YF22Sensors, YF22ModelError in ``model``).
Reference
    Optional ``reference:`` section (source, tracking_rmse per controller and signal, note): published
    numbers printed beside the run's in the comparison table, never used to compute.
Detector, Outputs
    Detector overrides (thresholds per channel SI, persistence_s, clear_fraction); output options.
ACTUATOR_MODES, SENSOR_MODES, LINK_MODES, FAULT_MODES, CHANNEL_UNITS
    Mode names and each plant channel's native unit.
scenario_json_schema() -> dict, dump_scenario(scenario) -> dict
    JSON Schema of the YAML format (unit-suffixed spellings included); SI mapping that reloads equal.
scenario_sha256(path)
    SHA-256 of the file and its ``extends`` bases.
issue_at(path, loc, message) -> ScenarioIssue
    File/line of a model path (``("faults", 0, "mode")``) for checks made after validation (runners).
load_family(path) -> Family, is_family_file(path) -> bool, family_files(path), family_json_schema()
    Scenario families (:mod:`~aftc_flight.scenario.family`): a base scenario and a ``vary:`` mapping of key
    paths to grids or seeded distributions; ``Family.members()`` -> ``FamilyMember`` (``index, name,
    scenario, params, document``), each validated like a scenario file.
UNITS, split_unit, to_si
    Accepted unit suffixes (deg, rad, dps, radps, m, ft, km, mps, kts, s, ms, min, hz, atm, pu, a).

Unit keys
---------
A field ``<stem>_<si>`` (``heading_rad``, ``start_s``) also accepts ``<stem>_<unit>`` of the same quantity
(``heading_deg``, ``start_ms``); ``amplitude``/``offset`` of a fault shape accept any unit that fits the
fault's channel and mode (``amplitude_deg`` on a surface, ``amplitude_dps`` on the p gyro, plain
``amplitude`` only for pu, atm, fractions and gains: a bare number on an angle, rate or speed channel is
refused unless it is 0). Giving both spellings of one key in one file is an error; a file that
``extends`` a base replaces the base's spelling with its own (``airspeed_kts`` over ``airspeed_mps``).
Top-level keys starting with ``x-`` are ignored (YAML anchors).

What a run would refuse is refused here too (:mod:`aftc_flight.scenario.checks`): more steps than a run
can hold (:data:`~aftc_flight.scenario.checks.MAX_SAMPLES`); on the YF-22 a step above 0.05 s, an initial
condition outside the trimmable envelope (:mod:`aftc_flight.scenario.envelope`), faults beyond a
surface's stop or travel, overlapping faults where one would silently override the other; on the PEMFC
and LFC link faults and the other configurations their runners refuse.
"""

from .commands import (
    ConstantSegment,
    DoubletSegment,
    RampSegment,
    Segment,
    SineSegment,
    StepSegment,
    TableSegment,
    profile_values,
)
from .errors import ScenarioError, ScenarioIssue
from .loader import issue_at, load_scenario, scenario_sha256, scenario_warnings
from .model import (
    ACTUATOR_MODES,
    CHANNEL_UNITS,
    FAULT_MODES,
    LINK_MODES,
    SCENARIO_ADAPTER,
    SENSOR_MODES,
    Detector,
    Fault,
    LFCScenario,
    Outputs,
    PEMFCScenario,
    Scenario,
    ScenarioBase,
    YF22Scenario,
    validate_scenario,
)
from .schema import dump_scenario, scenario_json_schema
from .shapes import (
    IntermittentShape,
    RampShape,
    Shape,
    SineShape,
    SquareShape,
    StepShape,
    SumShape,
    TriangleShape,
)
from .units import UNITS, split_unit, to_si

__all__ = [
    "ACTUATOR_MODES", "CHANNEL_UNITS", "FAULT_MODES", "LINK_MODES", "SENSOR_MODES", "SCENARIO_ADAPTER",
    "ConstantSegment", "DoubletSegment", "RampSegment", "Segment", "SineSegment", "StepSegment", "TableSegment",
    "profile_values", "ScenarioError", "ScenarioIssue", "scenario_sha256", "Detector", "Fault", "LFCScenario",
    "Outputs", "PEMFCScenario", "Scenario", "ScenarioBase", "YF22Scenario", "load_scenario", "validate_scenario",
    "IntermittentShape", "RampShape", "Shape", "SineShape", "SquareShape", "StepShape", "SumShape",
    "TriangleShape", "UNITS", "split_unit", "to_si", "dump_scenario", "scenario_json_schema", "issue_at",
    "PEMFCInitial", "LFCInitial", "YF22Initial", "Reference", "scenario_warnings",
    "Family", "FamilyMember", "load_family", "is_family_file", "family_files", "family_json_schema",
]
from .model import LFCInitial, PEMFCInitial, Reference, YF22Initial  # noqa: E402
from .family import Family, FamilyMember, family_files, family_json_schema, is_family_file, load_family  # noqa: E402
