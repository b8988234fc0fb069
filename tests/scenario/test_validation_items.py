"""Validation refuses what a run would refuse, and warns where a scenario leaves the plant data (issue 15, item 6).

The broken corpus (tests/broken_scenarios) holds one file per refusal; these tests cover the edges: what
is still accepted, that the limits agree with the plant (JSBSim), the warnings, and the run-time side
(sensor stuck, JSBSim's console output).
"""

from __future__ import annotations

import math
import textwrap

import numpy as np
import pytest

from aftc_flight.scenario import ScenarioError, ScenarioIssue, load_scenario, scenario_warnings
from aftc_flight.scenario.checks import MAX_SAMPLES
from aftc_flight.scenario.envelope import MAX_DT_S, trim_estimate, trimmable_airspeeds

from .conftest import shipped_scenarios


def write(tmp_path, name, text):
    p = tmp_path / name
    p.write_text(textwrap.dedent(text), encoding="utf-8")
    return p


def yf22(tmp_path, extra="", name="a.yaml", head="name: t\nplant: yf22\nduration_s: 20\n"):
    return write(tmp_path, name, head + textwrap.dedent(extra))


def refused(path) -> ScenarioIssue:
    with pytest.raises(ScenarioError) as info:
        load_scenario(path)
    assert len(info.value.issues) == 1, str(info.value)
    return info.value.issues[0]


# ---------------------------------------------------------------- 1. dt


def test_yf22_step_limit_is_the_plants():
    from aftc_flight.airframe.jsbsim_plant import JSBSimPlant, PlantError

    with pytest.raises(PlantError, match=r"\(0, 0.05\]"):
        JSBSimPlant(MAX_DT_S * 1.001)
    JSBSimPlant(MAX_DT_S).close()


def test_yf22_step_up_to_005_validates_beyond_refused(tmp_path):
    assert load_scenario(yf22(tmp_path, "dt_s: 0.05\n")).dt_s == 0.05
    issue = refused(yf22(tmp_path, "dt_s: 0.06\n"))
    assert issue.key == "dt_s" and "at most 0.05 s" in issue.message


def test_pemfc_and_lfc_take_any_step_within_the_run(tmp_path):
    # their runners integrate with any step (RK4 / exact ZOH); only dt <= duration and the sample bound apply
    for plant in ("pemfc", "lfc"):
        p = write(tmp_path, f"{plant}.yaml", f"name: t\nplant: {plant}\nduration_s: 20\ndt_s: 0.5\n")
        assert load_scenario(p).dt_s == 0.5


# ---------------------------------------------------------------- 2. trim envelope and warnings


@pytest.mark.parametrize("altitude_m", [300.0, 5000.0])
def test_envelope_estimate_matches_jsbsim_trim(altitude_m):
    """The static envelope is within 0.5 % of where JSBSim's trim stops converging (its margin)."""
    from aftc_flight.flight.plant import JSBSimIO

    io = JSBSimIO.create(1 / 120)
    hi = np.radians([25, 25, 25, 25, 30, 30])
    io.set_limits(-hi, hi, math.radians(250))

    def trims(v):
        try:
            io.start(v, altitude_m, 0.0, math.radians(39.64), math.radians(-79.92), True)
        except RuntimeError:
            return False
        return True

    v_lo, v_hi = trimmable_airspeeds(altitude_m, math.radians(25))
    assert trims(v_lo * 1.005) and not trims(v_lo * 0.995)
    assert trims(v_hi * 0.995) and not trims(v_hi * 1.005)
    est = trim_estimate(41.0, altitude_m)
    io.start(41.0, altitude_m, 0.0, math.radians(39.64), math.radians(-79.92), True)
    assert math.degrees(est.alpha_rad) == pytest.approx(math.degrees(io.truth().x_out_rad[1]), abs=0.1)
    assert est.throttle == pytest.approx(io.truth().throttle, abs=0.01)
    io.plant.close()


def test_stabilator_stop_narrows_the_envelope(tmp_path):
    lo25, _ = trimmable_airspeeds(300.0, math.radians(25))
    lo8, _ = trimmable_airspeeds(300.0, math.radians(8))
    assert lo8 > lo25 + 2.0
    v = 0.5 * (lo25 + lo8)
    assert load_scenario(yf22(tmp_path, f"initial: {{airspeed_mps: {v}}}\n"))
    issue = refused(yf22(tmp_path, f"initial: {{airspeed_mps: {v}}}\nlimits: {{stabilator_deg: 8}}\n"))
    assert "outside the trimmable envelope" in issue.message


def test_envelope_refused_only_with_trim(tmp_path):
    p = yf22(tmp_path, "initial: {airspeed_mps: 300, trim: false}\n")
    sc = load_scenario(p)  # an untrimmed start is flown: a warning, not an error
    data_range, w, mach = scenario_warnings(p, sc)
    assert "outside the 20-98.5 m/s" in data_range.message and "left_envelope" in data_range.message
    assert "Mach 0.88" in mach.message
    assert w.severity == "warning" and w.key == "initial.airspeed_mps"
    assert str(w).startswith(f"{p}:4:") and ": initial.airspeed_mps: warning: " in str(w)
    assert "cannot hold it" in w.message


def test_runner_hook_trims_the_edge_the_estimate_leaves(tmp_path):
    from aftc_flight.flight import runner

    _, v_hi = trimmable_airspeeds(300.0, math.radians(25))
    edge = load_scenario(yf22(tmp_path, f"initial: {{airspeed_mps: {v_hi * 1.004}}}\n"))  # inside the margin
    (issue,) = runner.check_scenario(edge)
    assert issue[0] == ("initial", "airspeed_mps") and "trim" in issue[1]
    assert runner.check_scenario(load_scenario(yf22(tmp_path, "initial: {airspeed_mps: 41}\n"))) == []


def test_warnings_where_the_data_are_not_valid(tmp_path):
    slow = yf22(tmp_path, "initial: {airspeed_mps: 18}\n", name="slow.yaml")  # trims at about 14.7 deg alpha
    speed, w = scenario_warnings(slow)
    assert "18 m/s is outside the 20-98.5 m/s" in speed.message and speed.line == 4
    assert "alpha" in w.message and "12 deg" in w.message and w.line == 4
    fast = yf22(tmp_path, "initial: {airspeed_mps: 150, altitude_m: 15000}\n", name="fast.yaml")
    assert any("Mach" in w.message for w in scenario_warnings(fast))
    cmds = yf22(tmp_path, """\
        commands:
          beta_deg: [{type: step, start_s: 2, amplitude: 15}]
          alpha_deg: [{type: constant, value: trim}, {type: step, start_s: 5, amplitude: 12}]
          vt_mps: [{type: constant, value: 80}]
        """, name="cmds.yaml")
    ws = {w.key: w for w in scenario_warnings(cmds)}
    assert set(ws) == {"commands.beta_deg", "commands.alpha_deg", "commands.vt_mps"}
    assert ws["commands.beta_deg"].line == 5 and "10 deg" in ws["commands.beta_deg"].message
    assert "holds level flight only" in ws["commands.vt_mps"].message
    assert scenario_warnings(yf22(tmp_path, "initial: {airspeed_mps: 41}\n", name="ok.yaml")) == []


def test_shipped_scenarios_have_no_warnings():
    for p in shipped_scenarios():
        assert scenario_warnings(p) == [], p


def test_pemfc_and_lfc_have_no_warnings():
    for p in shipped_scenarios():
        if load_scenario(p).plant != "yf22":
            assert scenario_warnings(p) == []


# ---------------------------------------------------------------- 3. samples


def test_sample_bound(tmp_path):
    dt = 0.01
    ok = write(tmp_path, "ok.yaml", f"name: t\nplant: lfc\ndt_s: {dt}\nduration_s: {(MAX_SAMPLES - 1) * dt}\n")
    assert load_scenario(ok)
    bad = write(tmp_path, "bad.yaml", f"name: t\nplant: lfc\ndt_s: {dt}\nduration_s: {(MAX_SAMPLES + 1) * dt}\n")
    issue = refused(bad)
    assert issue.key == "duration_s" and f"{MAX_SAMPLES:,} steps" in issue.message


# ---------------------------------------------------------------- 4. overlapping faults


FAULTS_OK = [
    # one after the other on the same surface
    """\
    - {channel: aileron, mode: stuck, shape: {type: step, start_s: 5, end_s: 10, amplitude: 0}}
    - {channel: aileron_right, mode: hardover, shape: {type: step, start_s: 10, amplitude_deg: 20}}
    """,
    # biases add up, losses of effectiveness combine with a held surface
    """\
    - {channel: aileron, mode: bias, shape: {type: step, start_s: 5, amplitude_deg: 3}}
    - {channel: aileron_left, mode: bias, shape: {type: sine, start_s: 6, amplitude_deg: 2, frequency_hz: 1}}
    - {channel: rudder_left, mode: stuck, shape: {type: step, start_s: 5, amplitude_deg: 4}}
    - {channel: rudder, mode: loss_of_effectiveness, shape: {type: step, start_s: 6, amplitude: 0.5}}
    """,
    # different surfaces of one ganged channel
    """\
    - {channel: stabilator_left, mode: float, shape: {type: step, start_s: 5, amplitude: 1}}
    - {channel: stabilator_right, mode: hardover, shape: {type: step, start_s: 5, amplitude_deg: -10}}
    """,
    # sensor faults compose in list order; a stuck sensor at another time
    """\
    - {channel: q, mode: bias, shape: {type: step, start_s: 5, end_s: 8, amplitude_dps: 1}}
    - {channel: q, mode: noise, shape: {type: step, start_s: 6, amplitude_dps: 0.5}}
    - {channel: p, mode: bias, shape: {type: step, start_s: 5, end_s: 8, amplitude_dps: 1}}
    - {channel: p, mode: stuck, shape: {type: step, start_s: 8, amplitude: 0}}
    """,
]


@pytest.mark.parametrize("faults", FAULTS_OK, ids=["sequential", "combining", "other_surface", "sensors"])
def test_faults_that_do_not_override_each_other_validate(tmp_path, faults):
    sc = load_scenario(yf22(tmp_path, "faults:\n" + textwrap.indent(textwrap.dedent(faults), "  ")))
    assert len(sc.faults) >= 2


def test_command_link_fault_on_a_held_surface_is_refused(tmp_path):
    issue = refused(yf22(tmp_path, """\
        faults:
          - {channel: rudder, mode: delay, shape: {type: step, start_s: 5, amplitude_s: 0.1}}
          - {channel: rudder_right, mode: hardover, shape: {type: step, start_s: 8, end_s: 9, amplitude: 0}}
        """))
    assert issue.key == "faults[1]" and issue.line == 6 and "(delay)" in issue.message


# ---------------------------------------------------------------- 5. magnitudes vs the stops


def test_magnitudes_up_to_the_stop_validate(tmp_path):
    sc = load_scenario(yf22(tmp_path, """\
        faults:
          - {channel: rudder_left, mode: hardover, shape: {type: step, start_s: 5, amplitude_deg: 30}}
          - {channel: rudder_right, mode: hardover, shape: {type: step, start_s: 5, amplitude: 0}}
          - {channel: aileron, mode: bias, shape: {type: step, start_s: 5, amplitude_deg: -49.9}}
          - {channel: elevator, mode: stuck, shape: {type: step, start_s: 5, amplitude_deg: 25}}
        """))
    assert len(sc.faults) == 4
    # the paper cases' 90 deg stops take their 55 deg triangle
    assert load_scenario(yf22(tmp_path, """\
        limits: {aileron_deg: 90}
        faults:
          - {channel: aileron, mode: bias, shape: {type: triangle, start_s: 5, rise_s: 5, fall_s: 5, amplitude_deg: 170}}
        """))


def test_sum_bias_is_checked_on_its_values(tmp_path):
    issue = refused(yf22(tmp_path, """\
        faults:
          - channel: aileron_left
            mode: bias
            shape:
              type: sum
              terms:
                - {type: step, start_s: 5, amplitude_deg: 30}
                - {type: sine, start_s: 5, amplitude_deg: 25, frequency_hz: 1}
        """))
    assert issue.key == "faults[0].shape" and "full travel" in issue.message and "50 deg" in issue.message


# ---------------------------------------------------------------- 6. sensor stuck


def _stuck_model(tmp_path, shape_yaml):
    from aftc_flight.flight.faults import sensor_faults
    from aftc_flight.flight.sensors import SensorModel

    sc = load_scenario(yf22(tmp_path, f"faults:\n  - {{channel: alpha, mode: stuck, shape: {shape_yaml}}}\n"))
    return SensorModel(0.01, {}, {}, "ideal", np.random.default_rng(0), faults=sensor_faults(sc.faults, 0))


def _truth(alpha_rad):
    from aftc_flight.flight.sensors import Truth

    z = np.zeros(3)
    return Truth(0.0, z, z, np.array([0.0, alpha_rad, 0.0]), 0.0, 0.0, 0.0, 0.0, 40.0, 300.0, 1000.0,
                 np.zeros(6), 0.4)


def test_sensor_stuck_amplitude_0_holds_the_reading_at_onset(tmp_path):
    m = _stuck_model(tmp_path, "{type: step, start_s: 1, end_s: 2, amplitude: 0}")
    assert m.measure(_truth(0.05), 0.5).x_out_rad[1] == pytest.approx(0.05)
    assert m.measure(_truth(0.07), 1.0).x_out_rad[1] == pytest.approx(0.07)  # onset
    assert m.measure(_truth(0.10), 1.5).x_out_rad[1] == pytest.approx(0.07)  # held
    assert m.fault_error()["alpha"] == pytest.approx(-0.03)
    assert m.measure(_truth(0.10), 2.0).x_out_rad[1] == pytest.approx(0.10)  # window over


def test_sensor_stuck_at_a_value_holds_that_value(tmp_path):
    m = _stuck_model(tmp_path, "{type: step, start_s: 1, amplitude_deg: 5}")
    assert m.measure(_truth(0.05), 0.5).x_out_rad[1] == pytest.approx(0.05)
    assert m.measure(_truth(0.07), 1.0).x_out_rad[1] == pytest.approx(math.radians(5))
    assert m.measure(_truth(-0.3), 9.0).x_out_rad[1] == pytest.approx(math.radians(5))
    # a triangle is 0 at onset: stuck where it is for the triangle's window (as on an actuator)
    m = _stuck_model(tmp_path, "{type: triangle, start_s: 1, rise_s: 1, fall_s: 1, amplitude_deg: 5}")
    m.measure(_truth(0.07), 1.0)
    assert m.measure(_truth(0.2), 2.5).x_out_rad[1] == pytest.approx(0.07)
    assert m.measure(_truth(0.2), 3.0).x_out_rad[1] == pytest.approx(0.2)


@pytest.mark.parametrize("engine", ["python", "compiled"])
def test_sensor_stuck_in_a_run(tmp_path, engine):
    from aftc_flight.flight import runner

    sc = load_scenario(yf22(tmp_path, """\
        duration_s: 2
        faults:
          - {channel: theta, mode: stuck, shape: {type: step, start_s: 0.5, amplitude: 0}}
          - {channel: phi, mode: stuck, shape: {type: step, start_s: 0.5, amplitude_deg: 3}}
        commands:
          mu_deg: [{type: step, start_s: 0.2, amplitude: 10}]
        """, head="name: t\nplant: yf22\n"))
    r = runner.run(sc, "ndi", engine=engine)
    assert r.status == "ok" and r.engine == engine
    t, s = r.time_s, r.signals
    after = t >= 0.5 - 1e-9
    assert np.ptp(s["theta_deg"][after]) == 0.0 and np.any(s["sensor_fault_theta_deg"][after] != 0.0)
    assert np.allclose(s["phi_deg"][after], 3.0)


# ---------------------------------------------------------------- 7. extends: another unit overrides


def test_child_overrides_base_key_in_another_unit(tmp_path):
    write(tmp_path, "base.yaml", """\
        name: base
        plant: yf22
        duration_s: 20
        initial: {airspeed_mps: 41, altitude_m: 300}
        faults:
          - {channel: aileron, mode: bias, shape: {type: step, start_s: 5, amplitude_deg: 3}}
        """)
    child = write(tmp_path, "child.yaml", """\
        extends: base.yaml
        duration_min: 0.5
        initial: {airspeed_kts: 70}
        """)
    sc = load_scenario(child)
    assert sc.initial.airspeed_mps == pytest.approx(70 * 1852 / 3600)
    assert sc.initial.altitude_m == 300 and sc.duration_s == pytest.approx(30)
    with pytest.raises(ScenarioError) as info:  # errors on the overriding key point at the child
        load_scenario(write(tmp_path, "child2.yaml", "extends: base.yaml\ninitial: {airspeed_kts: 1000}\n"))
    (issue,) = info.value.issues
    assert issue.file.endswith("child2.yaml") and issue.key == "initial.airspeed_kts" and issue.line == 2


def test_two_spellings_in_one_child_stay_an_error(tmp_path):
    write(tmp_path, "base.yaml", "name: base\nplant: yf22\nduration_s: 20\ninitial: {airspeed_mps: 41}\n")
    child = write(tmp_path, "child.yaml", "extends: base.yaml\ninitial: {airspeed_kts: 70, airspeed_mps: 30}\n")
    issue = refused(child)
    assert issue.file.endswith("child.yaml") and "given twice" in issue.message


# ---------------------------------------------------------------- 8. JSBSim's console output


def test_failed_trim_prints_nothing_but_raises_our_message(capfd):
    from aftc_flight.airframe.jsbsim_plant import JSBSimPlant, TrimFailureError

    print("before")
    with JSBSimPlant() as plant:
        plant.set_initial(vt_mps=300.0, altitude_m=300.0)
        with pytest.raises(TrimFailureError, match="trim failed"):
            plant.trim()
        print("after")
    out, err = capfd.readouterr()
    assert "Sorry" not in out + err
    assert out == "before\nafter\n"


def test_quiet_falls_back_to_the_file_descriptor_without_a_logger_api(capfd):
    import os
    import types

    from aftc_flight.airframe.jsbsim_plant import quiet_jsbsim

    with quiet_jsbsim(types.SimpleNamespace()):  # a binding without set_logger
        os.write(1, b"from C++\n")
    os.write(1, b"ours\n")
    assert capfd.readouterr().out == "ours\n"
