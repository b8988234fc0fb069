"""Scenario families (issue 13, item 1): expansion, distributions, grids, cases, units, errors, the
shipped families, the JSON Schema, and the ``expand``/``validate`` commands."""

from __future__ import annotations

import json
import math
import os
import textwrap
from collections import Counter

import jsonschema
import pytest

from aftc_flight import cli
from aftc_flight.scenario import (ACTUATOR_MODES, ScenarioError, is_family_file, load_family, load_scenario)
from aftc_flight.scenario.family import MAX_REPORTED
from aftc_flight.scenario.loader import read_yaml
from aftc_flight.scenario import family_json_schema

from .conftest import BROKEN_DIR, REPO, SCENARIOS_DIR, shipped_families

BASE = SCENARIOS_DIR / "realistic" / "aileron_bias_step.yaml"  # aileron bias 5 deg at 12 s, 41 m/s, 300 m
SCHEMA_FILE = REPO / "schema" / "family.schema.json"


def family(tmp_path, body: str, name: str = "fam.yaml", base: str | None = None):
    """Write a family file whose base is the realistic aileron bias step (unless the body gives one)."""
    text = textwrap.dedent(body)
    if base is None and "base:" not in text:
        text = f"family: fam\nbase: {BASE}\n" + text
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return path


def refused(path) -> list:
    with pytest.raises(ScenarioError) as info:
        load_family(path)
    return info.value.issues


# ---------------------------------------------------------------- determinism


def test_same_file_and_seed_give_the_same_members(tmp_path):
    body = """\
        samples: 30
        seed: 4
        vary:
          faults[0].shape.amplitude_deg: {uniform: [1, 25]}
          environment.turbulence: {choice: [none, light, moderate]}
          seed: {integer: [0, 1000]}
    """
    a, b = load_family(family(tmp_path, body, "a.yaml")), load_family(family(tmp_path, body, "b.yaml"))
    assert [m.params for m in a.members()] == [m.params for m in b.members()]
    assert [m.scenario.model_dump() for m in a.members()] == [m.scenario.model_dump() for m in b.members()]
    other = load_family(family(tmp_path, body.replace("seed: 4", "seed: 5"), "c.yaml"))
    assert [m.params for m in other.members()] != [m.params for m in a.members()]


def test_draws_are_pinned_to_the_generator_stream(tmp_path):
    """numpy.random.default_rng([seed, grid point, sample]).random() only: the same numbers everywhere."""
    import numpy as np

    fam = load_family(family(tmp_path, """\
        samples: 3
        seed: 1
        vary:
          faults[0].shape.amplitude_deg: {uniform: [1, 25]}
          initial.altitude_m: {log_uniform: [100, 3000]}
          seed: {integer: [0, 1000]}
    """))
    for s, m in enumerate(fam.members()):
        u = np.random.default_rng([1, 0, s]).random(3)
        assert m.params == {"faults[0].shape.amplitude_deg": 1 + 24 * u[0],
                            "initial.altitude_m": pytest.approx(math.exp(math.log(100) + (math.log(3000) - math.log(100)) * u[1]), rel=1e-12),
                            "seed": int(u[2] * 1001)}
    # pinned values: a change of the generator would change every shipped family's members
    assert fam.members()[0].params["faults[0].shape.amplitude_deg"] == pytest.approx(13.283718992806161, rel=1e-15)


def test_more_samples_keep_the_first_draws(tmp_path):
    body = "samples: {n}\nvary:\n  faults[0].shape.start_s: {{uniform: [5, 30]}}\n  initial.airspeed_mps: {{grid: [30, 50]}}\n"
    few = load_family(family(tmp_path, body.format(n=4), "few.yaml")).members()
    many = load_family(family(tmp_path, body.format(n=9), "many.yaml")).members()
    for point in range(2):
        assert [m.params for m in few[point * 4:point * 4 + 4]] == [m.params for m in many[point * 9:point * 9 + 4]]


# ---------------------------------------------------------------- distributions


def test_each_distribution_stays_in_its_range(tmp_path):
    fam = load_family(family(tmp_path, """\
        samples: 400
        seed: 2
        vary:
          faults[0].shape.amplitude_deg: {uniform: [1, 25]}
          initial.altitude_m: {log_uniform: [100, 3000]}
          seed: {integer: [3, 6]}
          environment.turbulence: {choice: [none, light, moderate], weights: [1, 3, 0]}
    """))
    ms = fam.members()
    assert len(ms) == 400
    amp = [m.params["faults[0].shape.amplitude_deg"] for m in ms]
    alt = [m.params["initial.altitude_m"] for m in ms]
    seeds = Counter(m.params["seed"] for m in ms)
    turb = Counter(m.params["environment.turbulence"] for m in ms)
    assert 1 <= min(amp) < 2 and 24 < max(amp) < 25
    assert 100 <= min(alt) < 120 and 2700 < max(alt) <= 3000
    # log-uniform: as many below the geometric mean of the bounds as above it
    below = sum(a < math.sqrt(100 * 3000) for a in alt)
    assert 160 < below < 240
    assert set(seeds) == {3, 4, 5, 6} and all(isinstance(s, int) for s in seeds)  # both bounds included
    assert set(turb) == {"none", "light"} and 2 * turb["none"] < turb["light"]  # weight 0 never drawn
    for m, a in zip(ms, amp):
        assert m.scenario.faults[0].shape.amplitude == pytest.approx(math.radians(a))
        assert m.scenario.seed == m.params["seed"]


def test_a_choice_of_distributions_draws_either_sign(tmp_path):
    fam = load_family(family(tmp_path, """\
        samples: 60
        vary:
          faults[0].shape.amplitude_deg: {choice: [{uniform: [-25, -1]}, {uniform: [1, 25]}]}
    """))
    amp = [m.params["faults[0].shape.amplitude_deg"] for m in fam.members()]
    assert all(1 <= abs(a) <= 25 for a in amp)
    assert 15 < sum(a < 0 for a in amp) < 45


def test_grid_is_the_cartesian_product_first_key_slowest(tmp_path):
    fam = load_family(family(tmp_path, """\
        vary:
          initial.airspeed_mps: {grid: [30, 45, 60]}
          environment.turbulence: {grid: [none, moderate]}
    """))
    assert len(fam) == fam.grid_points == 6 and fam.samples == 1
    got = [(m.params["initial.airspeed_mps"], m.params["environment.turbulence"]) for m in fam.members()]
    assert got == [(30, "none"), (30, "moderate"), (45, "none"), (45, "moderate"), (60, "none"), (60, "moderate")]
    assert [m.name for m in fam.members()] == [f"fam-{i}" for i in range(6)]
    assert [m.scenario.name for m in fam.members()] == [m.name for m in fam.members()]
    assert [m.scenario.initial.airspeed_mps for m in fam.members()] == [30.0, 30.0, 45.0, 45.0, 60.0, 60.0]


def test_grid_times_samples_and_zero_padded_names(tmp_path):
    fam = load_family(family(tmp_path, """\
        samples: 5
        vary:
          initial.airspeed_mps: {grid: [30, 40, 50]}
          faults[0].shape.start_s: {uniform: [5, 30]}
    """))
    ms = fam.members()
    assert len(ms) == 15 and fam.grid_points == 3
    assert [m.params["initial.airspeed_mps"] for m in ms] == [30] * 5 + [40] * 5 + [50] * 5
    assert len({m.params["faults[0].shape.start_s"] for m in ms}) == 15
    assert ms[0].name == "fam-00" and ms[-1].name == "fam-14" and [m.index for m in ms] == list(range(15))


def test_cases_set_several_keys_and_nested_grids_multiply(tmp_path):
    fam = load_family(family(tmp_path, """\
        samples: 2
        vary:
          faults[0]:
            grid:
              - {channel: {grid: [aileron_left, rudder_right]}, mode: stuck, shape.amplitude_deg: {uniform: [1, 20]}}
              - {mode: loss_of_effectiveness, shape.amplitude: {uniform: [0.1, 1.0]}}
              - {mode: float, shape.amplitude: 0}
    """))
    ms = fam.members()
    assert fam.grid_points == 4 and len(ms) == 8
    modes = [(m.scenario.faults[0].channel, m.scenario.faults[0].mode) for m in ms]
    assert modes == [("aileron_left", "stuck")] * 2 + [("rudder_right", "stuck")] * 2 + \
        [("aileron", "loss_of_effectiveness")] * 2 + [("aileron", "float")] * 2
    for m in ms[:4]:
        assert set(m.params) == {"faults[0].channel", "faults[0].mode", "faults[0].shape.amplitude_deg"}
        assert m.scenario.faults[0].shape.amplitude == pytest.approx(math.radians(m.params["faults[0].shape.amplitude_deg"]))
    for m in ms[4:6]:  # a fraction, not degrees: the base's amplitude_deg is replaced by amplitude
        assert 0.1 <= m.scenario.faults[0].shape.amplitude <= 1.0
        assert "amplitude_deg" not in m.document["faults"][0]["shape"]
    assert ms[6].scenario.faults[0].shape.amplitude == 0.0


def test_a_choice_of_cases_draws_the_case_then_its_values(tmp_path):
    fam = load_family(family(tmp_path, """\
        samples: 40
        vary:
          faults[0]:
            choice:
              - {mode: hardover, shape.amplitude_deg: {uniform: [1, 25]}}
              - {mode: loss_of_effectiveness, shape.amplitude: {uniform: [0.2, 0.8]}}
    """))
    by_mode = Counter(m.scenario.faults[0].mode for m in fam.members())
    assert set(by_mode) == {"hardover", "loss_of_effectiveness"}
    for m in fam.members():
        if m.scenario.faults[0].mode == "hardover":
            assert 1 <= m.params["faults[0].shape.amplitude_deg"] < 25
        else:
            assert 0.2 <= m.params["faults[0].shape.amplitude"] < 0.8


# ---------------------------------------------------------------- units and key paths


def test_varied_keys_in_units_are_converted_by_the_scenario_model(tmp_path):
    fam = load_family(family(tmp_path, """\
        vary:
          faults[0].shape.amplitude_deg: {grid: [10]}
          faults[0].shape.start_ms: {grid: [7500]}
          initial.airspeed_kts: {grid: [80]}
          initial.heading_deg: {grid: [90]}
          commands.mu_deg[0].amplitude: {grid: [30]}
    """))
    (m,) = fam.members()
    sc = m.scenario
    assert sc.faults[0].shape.amplitude == pytest.approx(math.radians(10))
    assert sc.faults[0].shape.start_s == pytest.approx(7.5)
    assert sc.initial.airspeed_mps == pytest.approx(80 * 1852 / 3600)
    assert sc.initial.heading_rad == pytest.approx(math.pi / 2)
    assert sc.commands["mu_deg"][0].amplitude == 30
    # the user's spellings, in place of the base's (airspeed_kts where airspeed_mps was)
    assert list(m.document["initial"]) == ["airspeed_kts", "altitude_m", "heading_deg"]
    assert "start_s" not in m.document["faults"][0]["shape"]
    assert m.params == {"faults[0].shape.amplitude_deg": 10, "faults[0].shape.start_ms": 7500,
                        "initial.airspeed_kts": 80, "initial.heading_deg": 90, "commands.mu_deg[0].amplitude": 30}


def test_missing_mappings_are_created_and_an_inline_base_extends_a_file(tmp_path):
    base = SCENARIOS_DIR / "base" / "yf22_realistic.yaml"
    path = family(tmp_path, f"""\
        family: inline
        base:
          extends: {os.path.relpath(base, tmp_path)}
          faults:
            - {{channel: rudder, mode: bias, shape: {{type: step, start_s: 10, amplitude_deg: 2}}}}
        vary:
          detector.persistence_s: {{grid: [0.1, 0.2]}}
          model_error.inertia: {{grid: [1.1]}}
    """, base="inline")
    fam = load_family(path)
    assert [m.scenario.detector.persistence_s for m in fam.members()] == [0.1, 0.2]
    assert fam.members()[0].scenario.environment.turbulence == "moderate"  # from the extended file
    assert fam.files == (str(path), str(os.path.normpath(base)))


def test_is_family_file(tmp_path):
    assert is_family_file(family(tmp_path, "vary:\n  seed: {grid: [1]}\n"))
    assert not is_family_file(BASE)
    assert not is_family_file(tmp_path / "missing.yaml")
    (tmp_path / "bad.yaml").write_text("family: [\n", encoding="utf-8")
    assert not is_family_file(tmp_path / "bad.yaml")


# ---------------------------------------------------------------- errors


def test_a_failing_member_is_named_with_its_values_at_the_vary_line(tmp_path):
    path = family(tmp_path, """\
        samples: 50
        seed: 3
        vary:
          faults[0].channel: {choice: [aileron_left, rudder_left]}
          faults[0].shape.amplitude_deg: {uniform: [1, 55]}
    """)
    issues = refused(path)
    assert issues and all((i.file, i.line, i.col) == (str(path), 7, 3) for i in issues)
    assert all(i.key == "faults[0].shape.amplitude_deg" for i in issues)
    first = issues[0].message
    assert first.startswith("member fam-") and "faults[0].channel=" in first and "faults[0].shape.amplitude_deg=" in first
    assert "is larger than the full travel" in first


def test_many_failing_members_give_at_most_a_bounded_number_of_lines(tmp_path):
    path = family(tmp_path, "samples: 200\nvary:\n  faults[0].shape.amplitude_deg: {uniform: [60, 90]}\n")
    issues = refused(path)
    assert len(issues) == MAX_REPORTED + 1
    assert issues[-1].key == "vary" and f"and {200 - MAX_REPORTED} more problems in members" in issues[-1].message


def test_errors_where_the_base_wrote_the_key(tmp_path):
    # two overlapping faults of the base, whatever the family varies: at the base file's fault, naming a member
    base = tmp_path / "two_faults.yaml"
    base.write_text(textwrap.dedent(f"""\
        extends: {SCENARIOS_DIR / 'base' / 'yf22_realistic.yaml'}
        faults:
          - {{channel: aileron_left, mode: bias, shape: {{type: step, start_s: 12, amplitude_deg: 5}}}}
          - {{channel: aileron_left, mode: stuck, shape: {{type: step, start_s: 20, amplitude_deg: 3}}}}
    """), encoding="utf-8")
    path = family(tmp_path, "family: fam\nbase: two_faults.yaml\nvary:\n  environment.turbulence: {grid: [none, light]}\n",
                  base="given")
    (issue,) = refused(path)
    assert (issue.file, issue.line, issue.key) == (str(base), 4, "faults[1]")
    assert issue.message.startswith("member fam-0 (environment.turbulence=none): stuck on aileron_left overlaps faults[0]")
    assert issue.message.endswith("(and 1 more member)")
    # a fault the family changed: at the family's line of the key it set in it
    path = family(tmp_path, "family: fam\nbase: two_faults.yaml\nvary:\n  faults[1].shape.start_s: {grid: [30, 15]}\n",
                  "fam2.yaml", base="given")
    issues = refused(path)
    assert len(issues) == 2 and {(i.file, i.line, i.key) for i in issues} == {(str(path), 4, "faults[1]")}
    issue = issues[0]
    assert issue.message.startswith("member fam-0 (faults[1].shape.start_s=30): stuck on aileron_left overlaps")


def test_member_issue_at_and_family_check_locate_at_the_family(tmp_path):
    path = family(tmp_path, """\
        vary:
          initial.airspeed_mps: {grid: [30, 50]}
          faults[0]:
            grid:
              - {mode: bias}
              - {mode: stuck}
    """)
    fam = load_family(path)
    m = fam.members()[3]
    issue = m.issue_at(("faults", 0, "mode"), "not here")
    assert (issue.file, issue.line, issue.key) == (str(path), 8, "faults[0].mode")
    assert issue.message == "member fam-3 (initial.airspeed_mps=50, faults[0].mode=stuck): not here"
    issue = m.issue_at(("initial", "airspeed_mps"), "slow")
    assert (issue.file, issue.line) == (str(path), 4)
    assert (m.issue_at(("duration_s",), "x").file, m.issue_at(("duration_s",), "x").line) == \
        (str(SCENARIOS_DIR / "base" / "yf22_realistic.yaml"), 6)
    found = fam.check(lambda sc: [(("faults", 0, "mode"), "no stuck")] if sc.faults[0].mode == "stuck" else [])
    assert [str(i) for i in found] == [f"{path}:8:10: faults[0].mode: member fam-1 (initial.airspeed_mps=30, "
                                       "faults[0].mode=stuck): no stuck (and 1 more member)"]
    assert fam.warnings() == []


def test_a_grid_member_too_fast_for_the_aircraft_is_a_warning_only_with_trim_false(tmp_path):
    fam = load_family(family(tmp_path, """\
        vary:
          initial: {grid: [{airspeed_mps: 90, trim: false}]}
    """))
    (w,) = fam.warnings()
    assert w.severity == "warning" and w.line == 4 and "outside the trimmable envelope" in w.message


# ---------------------------------------------------------------- the shipped families


SHIPPED = shipped_families()


def test_there_are_shipped_families():
    names = {p.name for p in SHIPPED}
    assert {"actuator_envelope.yaml", "rudder_hardover_grid.yaml"} <= names


def test_actuator_envelope_covers_every_mode_on_every_surface():
    from aftc_flight.plants import PLANTS
    from aftc_flight.scenario.checks import SURFACE_STOPS, surfaces_of

    fam = load_family(SCENARIOS_DIR / "families" / "actuator_envelope.yaml")
    ms = fam.members()
    assert len(ms) >= 500
    channels = PLANTS["yf22"].actuator_channels
    assert len(channels) == 9  # six surfaces and the three ganged channels
    pairs = Counter((m.scenario.faults[0].channel, m.scenario.faults[0].mode) for m in ms)
    assert set(pairs) == {(c, mode) for c in channels for mode in ACTUATOR_MODES}
    assert len(set(pairs.values())) == 1  # as many flights of each
    for c in channels:
        for mode in ("bias", "stuck", "hardover"):
            sizes = [m.params["faults[0].shape.amplitude_deg"] for m in ms
                     if (m.scenario.faults[0].channel, m.scenario.faults[0].mode) == (c, mode)]
            stop = min(getattr(ms[0].scenario.limits, SURFACE_STOPS[s]) for s in surfaces_of(c))
            assert all(1 <= abs(s) <= math.degrees(stop) + 1e-9 for s in sizes)
            assert min(sizes) < 0 < max(sizes)
    every = {mode: [m for m in ms if m.scenario.faults[0].mode == mode] for mode in ACTUATOR_MODES}
    sizes_deg = [abs(m.params["faults[0].shape.amplitude_deg"]) for mode in ("bias", "stuck", "hardover")
                 for m in every[mode]]
    assert min(sizes_deg) < 1.5 and max(sizes_deg) > 29  # from 1 deg up to the (rudder's 30 deg) stop
    loe = [m.scenario.faults[0].shape.amplitude for m in every["loss_of_effectiveness"]]
    assert 0.1 <= min(loe) < 0.2 and 0.9 < max(loe) <= 1.0
    v = [m.scenario.initial.airspeed_mps for m in ms]
    h = [m.scenario.initial.altitude_m for m in ms]
    t0 = [m.scenario.faults[0].shape.start_s for m in ms]
    assert 28 <= min(v) < 29 and 59 < max(v) <= 60
    assert 100 <= min(h) < 110 and 2800 < max(h) <= 3000
    assert 0 <= min(t0) < 1 and 29 < max(t0) <= 30
    assert {m.scenario.environment.turbulence for m in ms} == {"none", "light", "moderate"}
    assert len({m.name for m in ms}) == len(ms)


def test_rudder_hardover_grid_is_a_two_parameter_grid():
    fam = load_family(SCENARIOS_DIR / "families" / "rudder_hardover_grid.yaml")
    assert len(fam) == 42 and fam.vary_keys == ("faults[0].shape.amplitude_deg", "initial.airspeed_mps")
    assert max(m.scenario.faults[0].shape.amplitude for m in fam.members()) == pytest.approx(math.radians(30))


@pytest.mark.parametrize("path", SHIPPED, ids=[p.name for p in SHIPPED])
def test_shipped_family_has_schema_line_and_matches_the_schema(path):
    first = path.read_text(encoding="utf-8").splitlines()[0]
    assert first.startswith("# yaml-language-server: $schema=")
    assert os.path.normpath(path.parent / first.split("$schema=", 1)[1].strip()) == str(SCHEMA_FILE)
    validator = jsonschema.Draft202012Validator(json.loads(SCHEMA_FILE.read_text(encoding="utf-8")))
    errors = list(validator.iter_errors(read_yaml(str(path)).data))
    assert not errors, errors[0].message[:300]


# ---------------------------------------------------------------- JSON Schema


def test_checked_in_family_schema_is_current(capsys):
    schema = json.loads(SCHEMA_FILE.read_text(encoding="utf-8"))
    jsonschema.Draft202012Validator.check_schema(schema)
    assert schema == family_json_schema(), (
        "schema/family.schema.json is stale: run `aftc-flight schema --family --out schema/family.schema.json`")
    assert cli.main(["schema", "--family"]) == 0
    assert json.loads(capsys.readouterr().out) == family_json_schema()


#: Broken family files the JSON Schema cannot reject, and why (the loader does: test_broken_corpus).
FAMILY_LOADER_ONLY = {
    "base_file_missing": "file system", "base_is_family": "file system", "error_in_base_file": "in the base file",
    "path_not_in_base": "needs the base", "index_into_value": "needs the base",
    "uniform_bounds_reversed": "compares two values", "weights_length": "compares two list lengths",
    "choice_listed_twice": "compares list items", "grid_inside_choice": "depends on the nesting",
    "entries_overlap": "compares two entries", "unit_spellings_overlap": "compares two entries",
    "case_sets_twice": "compares two keys", "samples_missing": "depends on the distributions",
    "samples_without_random": "depends on the distributions", "vary_name": "a key path like any other",
    "member_bias_beyond_travel": "member validation", "member_bad_value": "member validation",
    "member_key_typo": "member validation", "member_outside_trim_envelope": "member validation",
    "loe_size_in_degrees": "member validation", "error_in_inline_base": "the stop is in the extended file",
}


def test_family_schema_rejects_broken_families_the_loader_only_list_aside():
    validator = jsonschema.Draft202012Validator(family_json_schema())
    cases = sorted((BROKEN_DIR / "families").glob("*.yaml"))
    assert set(FAMILY_LOADER_ONLY) <= {p.stem for p in cases}
    for path in cases:
        errors = list(validator.iter_errors(read_yaml(str(path)).data))
        assert bool(errors) == (path.stem not in FAMILY_LOADER_ONLY), path.name


# ---------------------------------------------------------------- CLI: expand, validate, run


def test_expand_writes_members_that_stand_alone_and_rerun(tmp_path, capsys, monkeypatch):
    src = family(tmp_path, """\
        samples: 2
        seed: 9
        vary:
          faults[0].shape.amplitude_deg: {uniform: [1, 25]}
          initial.airspeed_kts: {grid: [70, 100]}
    """)
    fam = load_family(src)
    out = tmp_path / "out" / "members"
    assert cli.main(["expand", str(src), "--out", str(out)]) == 0
    assert f"expanded family fam: 4 member(s) in {out}" in capsys.readouterr().out
    index = json.loads((out / "family.json").read_text(encoding="utf-8"))
    assert index["family"] == "fam" and index["count"] == 4 and index["seed"] == 9 and index["grid_points"] == 2
    assert index["vary"] == ["faults[0].shape.amplitude_deg", "initial.airspeed_kts"]
    assert [(e["name"], e["file"], e["params"]) for e in index["members"]] == \
        [(m.name, f"{m.name}.yaml", m.params) for m in fam.members()]
    assert sorted(p.name for p in out.iterdir()) == sorted(["family.json"] + [f"{m.name}.yaml" for m in fam.members()])
    for m in fam.members():
        text = (out / f"{m.name}.yaml").read_text(encoding="utf-8")
        assert "extends" not in text  # the base is resolved: the file stands alone
        assert f"# Member {m.index} of 4 of the scenario family fam" in text
        assert f"#   faults[0].shape.amplitude_deg: {m.params['faults[0].shape.amplitude_deg']}" in text
        schema_line = text.splitlines()[0].split("$schema=", 1)[1]
        assert os.path.realpath(out / schema_line) == os.path.realpath(SCHEMA_FILE.with_name("scenario.schema.json"))
        assert load_scenario(out / f"{m.name}.yaml") == m.scenario
    moved = tmp_path / "elsewhere"  # still loads once moved away from the family and its base
    os.rename(out, moved)
    assert load_scenario(moved / "fam-3.yaml") == fam.members()[3].scenario
    monkeypatch.chdir(tmp_path)
    code = cli.main(["run", str(moved / "fam-3.yaml"), "--controller", "ndi", "--duration", "0.5", "--engine",
                     "python", "--no-plots", "--quiet", "--out", str(tmp_path / "run")])
    assert code == 0, capsys.readouterr().err
    doc = json.loads((tmp_path / "run" / "results.json").read_text(encoding="utf-8"))
    assert doc["scenario"]["name"] == "fam-3" and doc["controllers"]["ndi"]["status"] == "ok"


def test_expand_refuses_to_overwrite_without_force_and_removes_stale_members(tmp_path, capsys):
    big = family(tmp_path, "vary:\n  initial.airspeed_mps: {grid: [30, 40, 50]}\n", "big.yaml")
    small = family(tmp_path, "vary:\n  initial.airspeed_mps: {grid: [30, 40]}\n", "small.yaml")
    out = tmp_path / "out"
    assert cli.main(["expand", str(big), "--out", str(out)]) == 0
    assert cli.main(["expand", str(small), "--out", str(out)]) == cli.EXIT_BAD_INPUT
    assert "family.json exists" in capsys.readouterr().err and (out / "fam-2.yaml").exists()
    assert cli.main(["expand", str(small), "--out", str(out), "--force"]) == 0
    assert sorted(p.name for p in out.iterdir()) == ["fam-0.yaml", "fam-1.yaml", "family.json"]
    (tmp_path / "file").write_text("x", encoding="utf-8")
    assert cli.main(["expand", str(small), "--out", str(tmp_path / "file")]) == cli.EXIT_BAD_INPUT


def test_expand_and_run_name_what_a_scenario_and_a_family_are(tmp_path, capsys):
    assert cli.main(["expand", str(BASE), "--out", str(tmp_path / "o")]) == cli.EXIT_BAD_INPUT
    assert f"{BASE}:1:1: family: not a scenario family" in capsys.readouterr().err
    fam = family(tmp_path, "vary:\n  seed: {grid: [1, 2]}\n")
    assert cli.main(["run", str(fam), "--out", str(tmp_path / "r")]) == cli.EXIT_BAD_INPUT
    err = capsys.readouterr().err
    assert err.strip() == (f"{fam}:1:1: family: a scenario family, not a scenario: `aftc-flight expand {fam} "
                           "--out DIR` writes its members as scenario files")
    assert not (tmp_path / "r").exists()


def test_expand_a_shipped_family_by_name(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)  # no scenarios/ here: the name alone finds the shipped family
    assert cli.main(["expand", "families/rudder_hardover_grid", "--out", "grid"]) == 0
    assert len(list((tmp_path / "grid").glob("*.yaml"))) == 42
    assert "expanded family rudder-hardover-grid: 42 member(s) in grid" in capsys.readouterr().out
    assert cli.main(["validate", "grid"]) == 0
    out = capsys.readouterr().out.splitlines()
    assert len(out) == 42 and all(line.startswith("ok  grid/rudder-hardover-grid-") for line in out)


def test_validate_prints_one_ok_line_per_family(tmp_path, capsys, monkeypatch):
    base = tmp_path / "base.yaml"  # a base that leaves name to the family: a base, not an error
    base.write_text(BASE.read_text(encoding="utf-8").replace("name: realistic-aileron-bias-step\n", "").replace(
        "../base/", f"{SCENARIOS_DIR / 'base'}/"), encoding="utf-8")
    family(tmp_path, "family: fam\nbase: base.yaml\nsamples: 3\nvary:\n  faults[0].shape.start_s: {uniform: [5, 30]}\n",
           base="given")
    assert cli.main(["validate", str(tmp_path)]) == 0
    out = capsys.readouterr().out.splitlines()
    assert len(out) == 2
    assert out[0].startswith(f"ok  {base}  (base of 1 scenario(s)")
    assert out[1] == (f"ok  {tmp_path / 'fam.yaml'}  (family fam: 3 member(s), plant yf22, 1 grid point(s) x "
                      "3 sample(s), varies faults[0].shape.start_s)")


def test_validate_reports_what_the_runner_refuses_in_a_member(tmp_path, capsys):
    pytest.importorskip("jsbsim")
    path = family(tmp_path, """\
        vary:
          faults[0]:
            grid:
              - {mode: delay, shape.amplitude_s: 0.05}
              - {mode: delay, shape.amplitude_s: 0.001}
    """)
    fam = load_family(path)  # the scenario model accepts both; the yf22 runner cannot fly a 1 ms delay
    assert len(fam) == 2
    assert cli.main(["validate", str(path)]) == cli.EXIT_BAD_INPUT
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith(f"{path}:7:23: faults[0].shape: member fam-1 (faults[0].mode=delay, "
                                               "faults[0].shape.amplitude_s=0.001): delay on aileron: ")
    assert "would round to no delay" in err[0]
