"""Shipped scenarios validate, round-trip, and match the JSON Schema; the schema rejects the broken corpus."""

from __future__ import annotations

import io
import json
import os

import jsonschema
import pytest
from ruamel.yaml import YAML

from aftc_flight import cli
from aftc_flight.scenario import ScenarioError, load_scenario, validate_scenario
from aftc_flight.scenario.loader import read_yaml, resolve
from aftc_flight.scenario.schema import dump_scenario, scenario_json_schema

from .conftest import REPO, broken_cases, shipped_scenarios

SCHEMA_FILE = REPO / "schema" / "scenario.schema.json"
SHIPPED = shipped_scenarios()

#: Broken files the JSON Schema cannot reject, and why (the loader does, see test_broken_corpus).
LOADER_ONLY = {
    "dt_longer_than_run": "compares two values",
    "fault_after_end": "compares a fault time with duration_s",
    "unit_does_not_fit_channel": "depends on the channel named in a sibling key",
    "degrees_on_grid_state": "depends on the channel named in a sibling key",
    "plain_amplitude_on_surface": "depends on the channel named in a sibling key",
    "sensor_mode_on_actuator": "depends on the channel named in a sibling key",
    "both_spellings": "two spellings of one key",
    "loe_out_of_range": "range depends on the mode",
    "end_before_start": "compares two values",
    "table_not_increasing": "order of list items",
    "table_length_mismatch": "compares two list lengths",
    "extends_missing_file": "file system",
    "extends_circular": "file system",
    "error_in_base_file": "the error is in the base file",
    "noise_negative": "bounds apply after unit conversion",
    "reference_unknown_controller": "the reference section is shared by all plants; the loader checks names",
    "missing_name": "the schema leaves `name` to the loader so that base files validate in editors",
    "nan_duration": "NaN is not a JSON number; a JSON Schema cannot speak of it",
    "infinite_amplitude": "Infinity is not a JSON number; a JSON Schema cannot speak of it",
    # what a run would refuse (aftc_flight/scenario/checks.py): plant physics and relations between keys
    "yf22_dt_too_long": "the step bound is the yf22 plant's; dt_s is shared by all plants",
    "airspeed_outside_trim_envelope": "the trimmable envelope depends on the altitude",
    "airspeed_below_trim_envelope": "the trimmable envelope depends on the altitude",
    "altitude_at_ground": "the crash altitude is the runner's; the schema only says > 0",
    "too_many_samples": "compares duration_s with dt_s",
    "pemfc_too_many_samples": "compares duration_s with dt_s",
    "bias_beyond_travel": "the stop comes from limits or the aircraft data",
    "hardover_beyond_stop": "the stop comes from limits or the aircraft data",
    "stuck_beyond_scenario_limit": "the stop comes from limits or the aircraft data",
    "overlapping_holding_faults": "compares two faults",
    "overlapping_stuck_and_bias": "compares two faults",
    "overlapping_sensor_stuck": "compares two faults",
    "pemfc_link_fault": "the fault model is shared by all plants; the pemfc runner has no links",
    "pemfc_partial_initial": "all or none of five keys",
    "lfc_stuck_sensor_zero": "depends on the mode and the plant",
}


@pytest.fixture(scope="module")
def validator():
    schema = json.loads(SCHEMA_FILE.read_text(encoding="utf-8"))
    jsonschema.Draft202012Validator.check_schema(schema)
    return jsonschema.Draft202012Validator(schema)


def test_checked_in_schema_is_current(capsys):
    assert json.loads(SCHEMA_FILE.read_text(encoding="utf-8")) == scenario_json_schema(), (
        "schema/scenario.schema.json is stale: run `aftc-flight schema --out schema/scenario.schema.json`")
    assert cli.main(["schema"]) == 0
    assert json.loads(capsys.readouterr().out) == scenario_json_schema()


def test_there_are_shipped_scenarios():
    assert SHIPPED, "no scenarios under scenarios/"


@pytest.mark.parametrize("path", SHIPPED, ids=[str(p.relative_to(REPO)) for p in SHIPPED])
def test_shipped_scenario_validates_and_round_trips(path, tmp_path, validator):
    sc = load_scenario(path)
    dumped = dump_scenario(sc)
    assert validate_scenario(dumped) == sc
    # through YAML text and the file loader too
    buf = io.StringIO()
    YAML().dump(dumped, buf)
    again = tmp_path / "again.yaml"
    again.write_text(buf.getvalue(), encoding="utf-8")
    assert load_scenario(again) == sc
    # the schema accepts the file as written and the merged document
    raw = read_yaml(str(path)).data
    errors = sorted(validator.iter_errors(raw), key=str)
    assert not errors, f"{path}: {errors[0].message} at {list(errors[0].absolute_path)}"
    assert not list(validator.iter_errors(resolve(str(path)).data))
    assert not list(validator.iter_errors(dumped))


BASES = sorted((REPO / "scenarios").glob("base/*.yaml"))


@pytest.mark.parametrize("path", BASES, ids=[p.name for p in BASES])
def test_schema_accepts_base_files(path, validator):
    errors = list(validator.iter_errors(read_yaml(str(path)).data))
    assert not errors, f"{path}: {errors[0].message[:200]}"


@pytest.mark.parametrize("path", SHIPPED + BASES, ids=[str(p.relative_to(REPO)) for p in SHIPPED + BASES])
def test_shipped_scenario_has_schema_line(path):
    first = [ln for ln in path.read_text(encoding="utf-8").splitlines() if ln.startswith("# yaml-language-server:")]
    assert first, f"{path}: add '# yaml-language-server: $schema=<relative path>/schema/scenario.schema.json'"
    target = first[0].split("$schema=", 1)[1].strip()
    assert os.path.normpath(path.parent / target) == str(SCHEMA_FILE)


CASES = broken_cases()


@pytest.mark.parametrize("path", [c[0] for c in CASES], ids=[c[0].stem for c in CASES])
def test_schema_rejects_broken_files(path, validator):
    try:
        data = read_yaml(str(path)).data
    except ScenarioError:
        return  # not even YAML (or not a mapping): nothing for a schema to accept
    errors = list(validator.iter_errors(data))
    if path.stem in LOADER_ONLY:
        with pytest.raises(ScenarioError):
            load_scenario(path)
    else:
        assert errors, f"{path.name}: the JSON Schema accepts it"


def test_loader_only_list_is_small_and_real():
    names = {c[0].stem for c in CASES}
    assert set(LOADER_ONLY) <= names
    assert len(names) - len(LOADER_ONLY) >= 30
