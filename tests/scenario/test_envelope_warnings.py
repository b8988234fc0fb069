"""Scenarios whose initial condition or commands leave the aircraft data's validity (the ``validity``
section of aircraft/wvu_yf22/yf22_data.json) get a warning at validation, naming file, line and key."""

import math
import textwrap

import pytest

from aftc_flight.airframe.data import AirframeDataError, load_airframe_data, parse_airframe_data
from aftc_flight.scenario import load_scenario, scenario_warnings
from aftc_flight.scenario.envelope import _aero, isa


def _yf22(tmp_path, body: str, name: str = "s.yaml"):
    p = tmp_path / name
    p.write_text("name: t\nplant: yf22\nduration_s: 5\n" + textwrap.dedent(body))
    return p


def test_the_data_state_their_validity_with_sources():
    d = load_airframe_data()
    assert d.validity["alpha_deg"] == (-12.0, 12.0) and d.validity["beta_deg"] == (-10.0, 10.0)
    assert d.validity["airspeed_mps"] == (20.0, 98.5) and d.validity["altitude_m"] == (0.0, 3000.0)
    assert d.valid_mach_max == 0.3
    for key, e in d.raw["validity"].items():
        assert e["tag"] in ("V", "D", "E", "R") and len(e["source"]) > 40, key


def test_the_derived_airspeed_limits_follow_from_the_data():
    d = load_airframe_data()
    a = _aero()
    lo, hi = d.validity["airspeed_mps"]
    # min: 1-g level flight at the alpha limit at sea level, rounded up
    v_alpha = math.sqrt(2 * a.weight_n / (isa(0.0)[0] * a.area_m2 * a.lift_factor(math.radians(d.validity["alpha_deg"][1]))))
    assert v_alpha <= lo < v_alpha + 0.5
    # max: Mach 0.3 at the top altitude, rounded down
    v_mach = d.valid_mach_max * isa(d.validity["altitude_m"][1])[1]
    assert v_mach - 0.5 < hi <= v_mach


@pytest.mark.parametrize("initial, key, text", [
    ("{airspeed_mps: 45, altitude_m: 4000}", "initial.altitude_m", "4000 m is outside the 0-3000 m"),
    ("{airspeed_mps: 19.5, altitude_m: 50}", "initial.airspeed_mps", "19.5 m/s is outside the 20-98.5 m/s"),
])
def test_an_initial_condition_outside_the_data_is_a_warning(tmp_path, initial, key, text):
    p = _yf22(tmp_path, f"initial: {initial}\n")
    assert load_scenario(p)  # flown, not refused
    ws = [w for w in scenario_warnings(p) if w.key == key]
    assert ws and text in ws[0].message and ws[0].severity == "warning" and ws[0].line == 4
    assert "left_envelope" in ws[0].message and str(ws[0]).startswith(f"{p}:4:")


def test_commands_outside_the_data(tmp_path):
    p = _yf22(tmp_path, """\
        commands:
          vt_mps: [{type: constant, value: 110}]
          beta_deg: [{type: step, start_s: 1, amplitude: -11}]
        """)
    ws = {w.key: w for w in scenario_warnings(p)}
    assert "beyond the 20-98.5 m/s" in ws["commands.vt_mps"].message
    assert "from -11 to 0 deg, beyond the -10 to 10 deg" in ws["commands.beta_deg"].message


def test_a_broken_validity_section_is_a_one_line_error():
    raw = dict(load_airframe_data().raw)
    v = {k: dict(e) for k, e in raw["validity"].items()}
    v["beta_deg"]["min"] = 12.0
    with pytest.raises(AirframeDataError, match=r"^validity.beta_deg: min 12 must be below max 10$"):
        parse_airframe_data({**raw, "validity": v})
    with pytest.raises(AirframeDataError, match="missing section 'validity'"):
        parse_airframe_data({k: e for k, e in raw.items() if k != "validity"})
    v = {k: dict(e) for k, e in raw["validity"].items()}
    del v["airspeed_mps"]["source"]
    with pytest.raises(AirframeDataError, match="validity.airspeed_mps: every number needs a source"):
        parse_airframe_data({**raw, "validity": v})
