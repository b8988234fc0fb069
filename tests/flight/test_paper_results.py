"""The headline results: the seed's ordering on the three paper scenarios and the 120 s false-alarm check
(full-length runs, about 3 s each on this machine)."""

from pathlib import Path

import pytest

pytest.importorskip("jsbsim")

from aftc_flight.flight import runner  # noqa: E402
from aftc_flight.scenario import load_scenario  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]
FAULTED_AXIS = {"aileron": "mu_deg", "elevator": "alpha_deg", "rudder": "beta_deg"}


@pytest.mark.jsbsim
@pytest.mark.parametrize("case", ["aileron", "elevator", "rudder"])
def test_active_ftc_reproduces_the_seed_ordering(case):
    sc = load_scenario(ROOT / "scenarios" / "paper" / f"{case}_triangle.yaml")
    ftc = runner.run(sc, "active-ftc", seed=1)
    ndi = runner.run(sc, "ndi", seed=1)
    assert ftc.status == "ok"
    rm = ftc.metrics["tracking_rmse"]
    assert max(rm.values()) <= 0.25, rm
    axis = FAULTED_AXIS[case]
    # NDI loses control in every case (its RMSE is then over the time it flew)
    assert ndi.status != "ok" or ndi.metrics["tracking_rmse"][axis] >= 10 * rm[axis]
    assert ndi.metrics["tracking_rmse"][axis] >= 10 * rm[axis]
    assert ftc.metrics["false_alarms"]["count"] == 0
    assert ftc.metrics["isolation"]["correct"]
    assert ftc.metrics["detection"][case]["detection_delay_from_threshold_s"] <= 0.5


@pytest.mark.jsbsim
def test_no_false_alarm_in_120_s_of_turbulent_fault_free_flight():
    sc = load_scenario(ROOT / "scenarios" / "realistic" / "fault_free_120s.yaml")
    r = runner.run(sc, "active-ftc", seed=sc.seed)
    assert r.status == "ok"
    assert r.metrics["false_alarms"]["count"] == 0
    assert not any(e.kind in ("detection", "failure_declared") for e in r.events)


@pytest.mark.jsbsim
def test_realistic_rudder_cases_detect_and_reallocate():
    # one rudder hardover: declared failed, the other rudder takes over, beta better than NDI's
    sc = load_scenario(ROOT / "scenarios" / "realistic" / "rudder_hardover.yaml")
    ftc, ndi = runner.run(sc, "active-ftc"), runner.run(sc, "ndi")
    assert ftc.status == "ok"
    assert [e.text.split(" ")[0] for e in ftc.events if e.kind == "failure_declared"] == ["rudder_left"]
    assert ftc.metrics["detection"]["rudder"]["detection_delay_from_threshold_s"] <= 0.5
    assert ftc.metrics["tracking_rmse"]["beta_deg"] < 0.8 * ndi.metrics["tracking_rmse"]["beta_deg"]
    # 60 % rudder loss of effectiveness: detected through the gain form, no surface declared failed
    sc = load_scenario(ROOT / "scenarios" / "realistic" / "rudder_loe.yaml")
    r = runner.run(sc, "active-ftc")
    assert r.status == "ok" and r.metrics["false_alarms"]["count"] == 0
    det = [e for e in r.events if e.kind == "detection" and e.channel == "rudder"]
    assert det and 12.0 < det[0].t_s < 15.0
    assert not any(e.kind == "failure_declared" for e in r.events)
