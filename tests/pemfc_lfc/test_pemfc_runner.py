"""PEMFC scenarios of seed 5.5: the issue's acceptance checks (numbers are printed by the benchmark)."""

from pathlib import Path

import numpy as np
import pytest

from aftc_flight.runtime import STATUS_OK
from aftc_flight.scenario import load_scenario
from pemfc_lfc import pemfc_runner

SC = Path(__file__).resolve().parents[2] / "scenarios" / "pemfc"


@pytest.fixture(scope="module")
def runs():
    out = {}
    for name in ("valve_step_faults.yaml", "valve_faults_h2_failure.yaml"):
        sc = load_scenario(SC / name)
        for c in ("fbl", "active-ftc"):
            out[(name, c)] = pemfc_runner.run(sc, c, seed=sc.seed)
    return out


def test_scenario1_within_2pct_and_half_the_fbl_rmse(runs):
    fbl = runs[("valve_step_faults.yaml", "fbl")]
    ftc = runs[("valve_step_faults.yaml", "active-ftc")]
    assert fbl.status == STATUS_OK and ftc.status == STATUS_OK
    for y in ("p_h2_atm", "p_o2_atm"):
        assert ftc.metrics["max_rel_error_after_transient"][y] < 0.02
        assert ftc.metrics["tracking_rmse"][y] <= 0.5 * fbl.metrics["tracking_rmse"][y]


def test_scenario1_fault_estimate_tracks_the_steps(runs):
    ftc = runs[("valve_step_faults.yaml", "active-ftc")]
    for c in ("u_h2", "u_o2"):
        assert ftc.metrics["detection_rmse"][c] < 0.01  # pu, over the whole run (6.37)
        k = np.searchsorted(ftc.time_s, 6.0)
        assert np.all(np.abs(ftc.signals[f"fault_est_{c}"][k:] - 0.1) < 0.005)
    assert {d["channel"] for d in ftc.metrics["detections"]} == {"u_h2", "u_o2"}
    assert all(3.99 < d["detection_s"] < 4.1 for d in ftc.metrics["detections"])
    assert ftc.metrics["failures"] == []  # a compensable bias is not a failure


def test_scenario2_redundant_valve_within_0p3s_and_recovery(runs):
    fbl = runs[("valve_faults_h2_failure.yaml", "fbl")]
    ftc = runs[("valve_faults_h2_failure.yaml", "active-ftc")]
    fails = ftc.metrics["failures"]
    assert [f["channel"] for f in fails] == ["u_h2"]
    assert 8.0 < fails[0]["t_s"] <= 8.3
    assert any(e.kind == "reconfiguration" and e.channel == "u_h2" for e in ftc.events)
    t = ftc.time_s
    after = t >= 9.0
    ref = ftc.signals["p_h2_ref_atm"]
    assert np.max(np.abs(ftc.signals["true_p_h2_atm"][after] - ref[after]) / ref[after]) < 0.02
    assert ftc.signals["redundant_u_h2"][-1] == 1.0
    # the FBL alone cannot: the H2 valve is stuck open and P_H2 leaves the 2 % band
    assert fbl.metrics["max_rel_error_after_transient"]["p_h2_atm"] > 0.02


def test_the_seeds_3_atm_oxygen_set_point_also_holds():
    """With only mole fractions in (5.1)-(5.8) the 3 atm O2 set-point of the seed behaves the same."""
    from ruamel.yaml import YAML

    from aftc_flight.scenario.model import validate_scenario

    data = YAML(typ="safe").load((SC / "valve_step_faults.yaml").read_text())
    data["commands"]["p_o2_ref_atm"] = [{"type": "constant", "value": 3.0}]
    sc = validate_scenario(data)
    fbl = pemfc_runner.run(sc, "fbl", seed=sc.seed)
    ftc = pemfc_runner.run(sc, "active-ftc", seed=sc.seed)
    assert ftc.metrics["max_rel_error_after_transient"]["p_o2_atm"] < 0.02
    assert ftc.metrics["tracking_rmse"]["p_o2_atm"] <= 0.5 * fbl.metrics["tracking_rmse"]["p_o2_atm"]


def test_a_diverging_plant_returns_a_result_instead_of_raising():
    """The printed drag term dries the anode out: the runner reports it as ``diverged``."""
    from dataclasses import replace

    from aftc_flight.runtime import STATUS_DIVERGED
    from pemfc_lfc.pemfc_model import PEMFCParams

    sc = load_scenario(SC / "valve_step_faults.yaml")
    cfg = pemfc_runner.config_from_scenario(sc, sc.seed)
    cfg = replace(cfg, params=replace(PEMFCParams(), drag_fraction=1.0, flow_h2_full_molps=2.0, flow_air_full_molps=1.0))
    seen = []
    r = pemfc_runner.simulate(cfg, "fbl", seed=sc.seed, progress=seen.append)
    assert r.status == STATUS_DIVERGED and r.status_time_s is not None and r.status_time_s < 20.0
    assert len(r.time_s) >= 1 and any(e.kind == "status" for e in r.events)
    assert seen and len(seen) <= 10 * r.status_time_s + 1  # progress at most ~10 per simulated second


def test_detector_threshold_on_a_sensor_channel_is_rejected():
    from ruamel.yaml import YAML

    from aftc_flight.scenario.model import validate_scenario

    data = YAML(typ="safe").load((SC / "valve_step_faults.yaml").read_text())
    data["detector"] = {"thresholds": {"p_h2_atm": 0.1}}
    with pytest.raises(ValueError, match="valves"):
        pemfc_runner.run(validate_scenario(data), "fbl", seed=0)


def test_run_time_injection_through_a_sink_triggers_the_redundant_valve():
    from aftc_flight.runtime import InjectedFault
    from aftc_flight.scenario.model import validate_scenario

    class Injector:
        def start(self, meta):
            self.meta = meta

        def step(self, t_s, values):
            pass

        def event(self, ev):
            pass

        def finish(self, result):
            pass

        def poll_injections(self, t_s):
            return [InjectedFault("u_o2", "hardover", 1.0)] if abs(t_s - 3.0) < 1e-9 else []

    sc = validate_scenario({"name": "inj", "plant": "pemfc", "duration_s": 6.0, "seed": 3})
    r = pemfc_runner.run(sc, "active-ftc", seed=3, sinks=[Injector()])
    assert [f["channel"] for f in r.metrics["failures"]] == ["u_o2"]
    assert 3.0 < r.metrics["failures"][0]["t_s"] <= 3.3
    assert r.signals["redundant_u_o2"][-1] == 1.0


def test_noisy_pressure_sensors_low_passed_residual_keeps_active_ftc_viable():
    """1e-3 atm sensor noise: the raw (5.20) FD differentiates the noise (estimate RMSE ~2 pu, false
    failure declarations, active FTC several times worse than FBL); the runner's low-passed residual
    (declared noise -> NOISY_RESIDUAL_TAU_S) keeps the estimate and the pressures close to FBL's."""
    import dataclasses

    sc = load_scenario(SC / "valve_step_faults.yaml")
    cfg = pemfc_runner.config_from_scenario(sc, sc.seed)
    assert cfg.fdi.residual_tau_s == 0.0  # noise-free scenario: the seed's raw FD
    declared = sc.model_copy(update={"sensors": sc.sensors.model_copy(update={"noise": {"p_h2": 1e-3}})})
    assert pemfc_runner.config_from_scenario(declared, sc.seed).fdi.residual_tau_s == pemfc_runner.NOISY_RESIDUAL_TAU_S
    noisy = dataclasses.replace(cfg, noise_sigma_atm=np.array([1e-3, 1e-3]),
                                fdi=dataclasses.replace(cfg.fdi, residual_tau_s=pemfc_runner.NOISY_RESIDUAL_TAU_S))
    raw = dataclasses.replace(noisy, fdi=dataclasses.replace(cfg.fdi, residual_tau_s=0.0))
    fbl = pemfc_runner.simulate(noisy, "fbl", seed=sc.seed).metrics
    filt = pemfc_runner.simulate(noisy, "active-ftc", seed=sc.seed).metrics
    bad = pemfc_runner.simulate(raw, "active-ftc", seed=sc.seed).metrics
    assert bad["detection_rmse"]["u_h2"] > 0.5 and bad["failures"]  # the raw FD under noise
    assert filt["failures"] == [] and filt["false_alarms"]["count"] == 0 and filt["missed_detections"] == []
    for c in ("u_h2", "u_o2"):
        assert filt["detection_rmse"][c] < 0.05
    for y in ("p_h2_atm", "p_o2_atm"):
        assert filt["tracking_rmse"][y] <= 1.2 * fbl["tracking_rmse"][y]


def test_noisy_sensors_over_ten_seeds():
    """1e-3 atm on both pressures (declared, so the 0.5 s FD low-pass is on), seeds 11-20: scenario 1
    never declares a failure, its false alarms are start-up blips only (onset < 0.5 s, NOTES.md) and
    the fault estimates stay within 0.05 pu RMSE; scenario 2 always switches the H2 valve in and
    recovers. The switch-over time is 0.27-0.34 s here: the issue's 0.3 s budget is NOT met under
    this noise (NOTES.md, "Switch-over under sensor noise"); 0.4 s is a regression bound only."""
    noise = {"p_h2": 1e-3, "p_o2": 1e-3}
    s1, s2 = (load_scenario(SC / n) for n in ("valve_step_faults.yaml", "valve_faults_h2_failure.yaml"))
    s1, s2 = (s.model_copy(update={"sensors": s.sensors.model_copy(update={"noise": noise})}) for s in (s1, s2))
    for seed in range(11, 21):
        m = pemfc_runner.run(s1, "active-ftc", seed=seed).metrics
        assert m["failures"] == [], seed
        assert all(d["onset_s"] < 0.5 for d in m["detections"] if d["onset_s"] < 4.0), seed
        assert max(m["detection_rmse"].values()) < 0.05, seed
        r = pemfc_runner.run(s2, "active-ftc", seed=seed)
        f = [x for x in r.metrics["failures"] if x["channel"] == "u_h2"]
        assert len(r.metrics["failures"]) == 1 and 8.0 < f[0]["t_s"] < 8.4, seed
        assert r.metrics["max_rel_error_after_transient"]["p_h2_atm"] < 0.02, seed
