"""The scenario model: SI normalisation, defaults, extends, shapes to core objects, command profiles."""

from __future__ import annotations

import math
import textwrap

import numpy as np
import pytest
from pydantic import ValidationError

from aftc_flight import core
from aftc_flight.plants import PLANTS
from aftc_flight.scenario import (
    LFCScenario,
    ScenarioError,
    YF22Scenario,
    load_scenario,
    scenario_sha256,
    validate_scenario,
)


def write(tmp_path, name, text):
    p = tmp_path / name
    p.write_text(textwrap.dedent(text), encoding="utf-8")
    return p


YF22 = """
name: t
plant: yf22
duration_s: 30
initial: {airspeed_kts: 80, altitude_ft: 1000, heading_deg: 90}
limits: {aileron_deg: 25, rate_dps: 120}
sensors:
  noise: {p_dps: 0.5, alpha_deg: 0.1, vt_mps: 0.2}
commands:
  mu_deg:
    - {type: doublet, start_s: 5, amplitude: 20, width_s: 4}
  alpha_deg:
    - {type: constant, value: trim}
    - {type: step, start_s: 2, amplitude: 1, end_s: 3}
faults:
  - channel: aileron
    mode: bias
    shape: {type: triangle, start_s: 10, rise_s: 5, fall_s: 5, amplitude_deg: 45}
  - channel: p
    mode: bias
    shape: {type: step, start_ms: 20000, amplitude_dps: 2}
detector: {thresholds: {aileron_deg: 2.0}, persistence_s: 0.1}
"""


def test_units_are_converted_to_si(tmp_path):
    sc = load_scenario(write(tmp_path, "a.yaml", YF22))
    assert isinstance(sc, YF22Scenario)
    assert sc.initial.airspeed_mps == pytest.approx(80 * 1852 / 3600)
    assert sc.initial.altitude_m == pytest.approx(304.8)
    assert sc.initial.heading_rad == pytest.approx(math.pi / 2)
    assert sc.limits.aileron_rad == pytest.approx(math.radians(25))
    assert sc.limits.rate_radps == pytest.approx(math.radians(120))
    assert sc.sensors.noise == pytest.approx({"p": math.radians(0.5), "alpha": math.radians(0.1), "vt": 0.2})
    assert sc.faults[0].shape.amplitude == pytest.approx(math.radians(45))
    assert sc.faults[1].shape.start_s == pytest.approx(20.0)
    assert sc.faults[1].shape.amplitude == pytest.approx(math.radians(2))
    assert sc.detector.thresholds == pytest.approx({"aileron": math.radians(2.0)})


def test_defaults_come_from_the_plant_descriptor(tmp_path):
    sc = load_scenario(write(tmp_path, "a.yaml", YF22))
    assert sc.dt_s == PLANTS["yf22"].default_dt_s
    assert sc.controllers == list(PLANTS["yf22"].default_controllers)
    assert [f.kind for f in sc.faults] == ["actuator", "sensor"]
    assert sc.environment.turbulence == "none" and sc.environment.wind_ned_mps == [0.0, 0.0, 0.0]
    assert sc.seed == 0 and sc.outputs.timeseries == "csv" and sc.outputs.plots is True


def test_command_profile_sums_segments(tmp_path):
    sc = load_scenario(write(tmp_path, "a.yaml", YF22))
    t = np.array([0.0, 4.9, 5.0, 8.9, 9.0, 12.9, 13.0])
    assert sc.command_values("mu_deg", t).tolist() == [0, 0, 20, 20, -20, -20, 0]
    alpha = sc.command_values("alpha_deg", np.array([0.0, 2.5, 3.0]), trim_value=2.7)
    assert alpha == pytest.approx([2.7, 3.7, 2.7])
    assert sc.command_values("beta_deg", np.array([1.0])).tolist() == [0.0]


def test_table_segment_linear_and_hold():
    sc = validate_scenario({
        "name": "t", "plant": "lfc", "duration_s": 10,
        "commands": {"load_area1_pu": [{"type": "table", "times_s": [1, 3], "values": [0, 0.2]}],
                     "load_area2_pu": [{"type": "table", "times_s": [1, 3], "values": [0, 0.2],
                                        "interpolation": "hold"}]},
    })
    t = np.array([0.0, 2.0, 3.0, 5.0])
    assert sc.command_values("load_area1_pu", t) == pytest.approx([0, 0.1, 0.2, 0.2])
    assert sc.command_values("load_area2_pu", t) == pytest.approx([0, 0, 0.2, 0.2])


SHAPES = [
    ({"type": "step", "start_s": 1, "amplitude": 2, "end_s": 3}, core.Step(1, 2, 3)),
    ({"type": "ramp", "start_s": 1, "duration_s": 2, "amplitude": 4}, core.Ramp(1, 2, 4)),
    ({"type": "triangle", "start_s": 1, "rise_s": 1, "fall_s": 2, "amplitude": 3}, core.Triangle(1, 1, 2, 3)),
    ({"type": "sine", "start_s": 1, "amplitude": 2, "frequency_hz": 0.5, "offset": 1},
     core.Sine(1, 2, 0.5, 0.0, 1.0)),
    ({"type": "square", "start_s": 1, "amplitude": 1, "period_s": 2, "duty": 0.25}, core.Square(1, 1, 2, 0.25)),
    ({"type": "intermittent", "start_s": 1, "amplitude": 1, "mean_on_s": 0.5, "mean_off_s": 0.5, "seed": 3},
     core.Intermittent(1, 1, 0.5, 0.5, 3)),
    ({"type": "sum", "terms": [{"type": "step", "start_s": 1, "amplitude": 1},
                               {"type": "sine", "start_s": 2, "amplitude": 0.5, "frequency_hz": 1}]},
     core.Sum([core.Step(1, 1), core.Sine(2, 0.5, 1.0)])),
]


@pytest.mark.parametrize("shape,expected", SHAPES, ids=[s[0]["type"] for s in SHAPES])
def test_shape_builds_the_core_object(shape, expected):
    sc = validate_scenario({"name": "t", "plant": "lfc", "duration_s": 10,
                            "faults": [{"channel": "x3", "mode": "fdi", "shape": shape}]})
    built = sc.faults[0].shape_object(default_seed=7)
    t = np.linspace(0, 10, 1001)
    assert type(built) is type(expected)
    assert np.array_equal(built.values(t), expected.values(t))


def test_intermittent_without_seed_uses_default_seed():
    sc = validate_scenario({"name": "t", "plant": "lfc", "duration_s": 10, "faults": [
        {"channel": "x3", "mode": "fdi",
         "shape": {"type": "intermittent", "start_s": 1, "amplitude": 1, "mean_on_s": 0.5, "mean_off_s": 0.5}}]})
    t = np.linspace(0, 10, 501)
    a = sc.faults[0].shape_object(default_seed=1).values(t)
    b = sc.faults[0].shape_object(default_seed=2).values(t)
    assert np.array_equal(a, core.Intermittent(1, 1, 0.5, 0.5, 1).values(t))
    assert not np.array_equal(a, b)


def test_models_are_frozen_and_strict():
    sc = validate_scenario({"name": "t", "plant": "lfc", "duration_s": 10})
    assert isinstance(sc, LFCScenario)
    with pytest.raises(ValidationError):
        sc.duration_s = 3.0
    with pytest.raises(ValidationError):
        validate_scenario({"name": "t", "plant": "lfc", "duration_s": "10"})


def test_extends_merges_mappings_and_replaces_lists(tmp_path):
    write(tmp_path, "base.yaml", """
        plant: yf22
        duration_s: 40
        initial: {airspeed_mps: 41, altitude_m: 300}
        controllers: [ndi, indi, active-ftc]
        faults:
          - {channel: rudder, mode: bias, shape: {type: step, start_s: 1, amplitude_deg: 1}}
    """)
    (tmp_path / "sub").mkdir()
    child = write(tmp_path, "sub/child.yaml", """
        extends: ../base.yaml
        name: child
        initial: {altitude_m: 500}
        controllers: [ndi]
    """)
    sc = load_scenario(child)
    assert sc.initial.airspeed_mps == 41 and sc.initial.altitude_m == 500
    assert sc.controllers == ["ndi"]
    assert [f.channel for f in sc.faults] == ["rudder"]
    h1 = scenario_sha256(child)
    (tmp_path / "base.yaml").write_text((tmp_path / "base.yaml").read_text() + "\nseed: 4\n")
    assert scenario_sha256(child) != h1  # the hash covers the base file too


def test_error_lines_point_into_the_right_file_after_extends(tmp_path):
    write(tmp_path, "base.yaml", "plant: yf22\nduration_s: 40\ninitial: {airspeed_mps: 41}\n")
    child = write(tmp_path, "child.yaml", "extends: base.yaml\nname: c\ninitial:\n  altitude_m: -3\n")
    with pytest.raises(ScenarioError) as info:
        load_scenario(child)
    (issue,) = info.value.issues
    assert issue.file == str(child) and issue.line == 4 and issue.key == "initial.altitude_m"
    assert "must be > 0" in issue.message


def test_several_problems_are_reported_one_line_each(tmp_path):
    p = write(tmp_path, "a.yaml", "name: t\nplant: lfc\nduration_s: -1\nseed: x\n")
    with pytest.raises(ScenarioError) as info:
        load_scenario(p)
    assert [i.line for i in info.value.issues] == [3, 4]
    assert len(str(info.value).splitlines()) == 2


def test_link_fault_kind_and_mode_checks():
    sc = validate_scenario({"name": "t", "plant": "yf22", "duration_s": 10, "faults": [
        {"channel": "elevator", "mode": "delay", "shape": {"type": "step", "start_s": 1, "amplitude_ms": 50}}]})
    assert sc.faults[0].kind == "link" and sc.faults[0].shape.amplitude == pytest.approx(0.05)
    with pytest.raises(ValidationError):
        validate_scenario({"name": "t", "plant": "yf22", "duration_s": 10, "faults": [
            {"channel": "q", "mode": "hardover", "shape": {"type": "step", "start_s": 1, "amplitude_deg": 5}}]})


def test_dump_spells_units_of_dimensional_channels(tmp_path):
    from aftc_flight.scenario import dump_scenario

    sc = load_scenario(write(tmp_path, "a.yaml", YF22))
    d = dump_scenario(sc)
    assert d["faults"][0]["shape"]["amplitude_rad"] == pytest.approx(math.radians(45))
    assert "amplitude" not in d["faults"][0]["shape"]
    assert d["sensors"]["noise"] == pytest.approx({"p_radps": math.radians(0.5), "alpha_rad": math.radians(0.1),
                                                   "vt_mps": 0.2})
    assert d["detector"]["thresholds"] == pytest.approx({"aileron_rad": math.radians(2.0)})
    assert validate_scenario(d) == sc
    lfc = validate_scenario({"name": "t", "plant": "lfc", "duration_s": 5, "sensors": {"noise": {"x3": 0.01}},
                             "faults": [{"channel": "x3", "mode": "fdi",
                                         "shape": {"type": "step", "start_s": 1, "amplitude": 1}}]})
    assert dump_scenario(lfc)["faults"][0]["shape"]["amplitude"] == 1.0  # pu: bare
    assert dump_scenario(lfc)["sensors"]["noise"] == {"x3": 0.01}


def test_bare_number_on_an_angle_channel_is_refused_unless_zero():
    base = {"name": "t", "plant": "yf22", "duration_s": 10}
    with pytest.raises(ValidationError, match="give the unit in the key"):
        validate_scenario({**base, "faults": [{"channel": "rudder", "mode": "bias",
                                               "shape": {"type": "step", "start_s": 1, "amplitude": 5}}]})
    sc = validate_scenario({**base, "faults": [{"channel": "rudder", "mode": "stuck",
                                                "shape": {"type": "step", "start_s": 1, "amplitude": 0}}]})
    assert sc.faults[0].shape.amplitude == 0.0


def test_anchors_merge_keys_and_x_keys(tmp_path):
    p = write(tmp_path, "a.yaml", """
        name: m
        plant: lfc
        duration_s: 2e1
        x-shapes:
          step: &step {type: step, start_s: 3, amplitude: 1}
        faults:
          - {channel: x3, mode: fdi, shape: *step}
          - {channel: x8, mode: fdi, shape: {<<: *step, start_s: 4}}
    """)
    sc = load_scenario(p)
    assert sc.duration_s == 20.0
    assert [f.shape.start_s for f in sc.faults] == [3.0, 4.0]
    bad = write(tmp_path, "b.yaml", p.read_text().replace("start_s: 4}", "start_s: 4, amp: 2}"))
    with pytest.raises(ScenarioError) as info:
        load_scenario(bad)
    assert info.value.issues[0].line == 9 and "unknown key" in info.value.issues[0].message
