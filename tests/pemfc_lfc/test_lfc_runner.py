"""LFC runner: Table 6.1 acceptance, the attack-free load step, runner contract."""

from pathlib import Path

import numpy as np
import pytest

from aftc_flight.runtime import STATUS_INTERRUPTED, STATUS_OK
from aftc_flight.scenario.model import validate_scenario
from aftc_flight.scenario import load_scenario
from pemfc_lfc import lfc_runner
from pemfc_lfc.table61 import SEED_TABLE_6_1, format_table_6_1, table_6_1

SC = Path(__file__).resolve().parents[2] / "scenarios" / "lfc"


@pytest.fixture(scope="module")
def table():
    return {r["scenario"]: r for r in table_6_1(SC)}


@pytest.mark.parametrize("label", ["I", "II", "III"])
def test_table_6_1_at_or_below_the_seed(table, label):
    row = table[label]
    assert row["status"] == (STATUS_OK, STATUS_OK)
    seed_det, seed_res, seed_lqr = SEED_TABLE_6_1[label]
    assert row["detection"] <= seed_det
    assert row["ratio"] <= seed_res / seed_lqr
    assert row["false_alarms"] == 0


def test_table_format_has_seed_values(table):
    text = format_table_6_1(list(table.values()))
    for label, vals in SEED_TABLE_6_1.items():
        assert f"Scenario {label}" in text
        for v in vals:
            assert f"{v:.4f}" in text


def _run(name, controller, **kw):
    sc = load_scenario(SC / name)
    return lfc_runner.run(sc, controller, seed=sc.seed, **kw)


def test_step_attack_detected_fast_and_isolated():
    r = _run("attack_step.yaml", "resilient")
    det = [d for d in r.metrics["detections"] if d["channel"] == "x3"]
    assert det and 3.0 <= det[0]["detection_s"] <= 3.2
    assert {d["channel"] for d in r.metrics["detections"]} == {"x3"}
    assert r.metrics["missed_detections"] == []
    # the estimate has converged to the 1 pu attack at the end
    assert abs(r.signals["fault_est_x3_pu"][-1] - 1.0) < 0.02


@pytest.mark.parametrize("controller", ["lqr", "resilient"])
def test_load_step_without_attack_raises_no_alarm_and_restores_frequency(controller):
    r = _run("load_step.yaml", controller)
    assert r.status == STATUS_OK
    assert r.metrics["detections"] == []
    assert r.metrics["false_alarms"]["count"] == 0
    assert abs(r.signals["true_x1_pu"][-1]) < 1e-3 and abs(r.signals["true_x6_pu"][-1]) < 1e-3
    # a margin to the 0.3 pu threshold
    assert max(r.metrics["max_abs_fault_est_pu"].values()) < 0.2


def test_resilient_law_ignores_the_attack_lqr_does_not():
    lqr = _run("attack_step.yaml", "lqr")
    res = _run("attack_step.yaml", "resilient")
    assert res.metrics["attacked_state_rmse_mean"] < 0.25 * lqr.metrics["attacked_state_rmse_mean"]


def test_runner_contract_names_determinism_and_stop():
    a = _run("attack_sine.yaml", "resilient")
    b = _run("attack_sine.yaml", "resilient")
    assert set(a.signals) == set(lfc_runner.signal_names())
    assert all(len(v) == len(a.time_s) for v in a.signals.values())
    assert np.array_equal(a.signals["fault_est_x3_pu"], b.signals["fault_est_x3_pu"])
    calls = {"n": 0}

    def stop():
        calls["n"] += 1
        return calls["n"] > 50

    c = _run("attack_sine.yaml", "resilient", should_stop=stop, engine="python")
    assert c.status == STATUS_INTERRUPTED and len(c.time_s) == 50  # the Python loop asks every step
    calls["n"] = 0
    d = _run("attack_sine.yaml", "resilient", should_stop=stop)  # compiled: asked before each 0.1 s chunk
    assert d.status == STATUS_INTERRUPTED and len(d.time_s) == 1 + 49 * 10
    assert d.status_time_s == a.time_s[len(d.time_s)]
    assert np.array_equal(d.signals["fault_est_x3_pu"], a.signals["fault_est_x3_pu"][: len(d.time_s)])


class _Sink:
    def __init__(self):
        self.meta, self.steps, self.events, self.result = None, 0, [], None

    def start(self, meta):
        self.meta = meta

    def step(self, t_s, values):
        self.steps += 1
        assert "fault_est_x3_pu" in values

    def event(self, ev):
        self.events.append(ev)

    def finish(self, result):
        self.result = result

    def poll_injections(self, t_s):
        from aftc_flight.runtime import InjectedFault

        return [InjectedFault("x8", "fdi", 0.8)] if abs(t_s - 5.0) < 1e-9 else []


def test_sink_and_run_time_injection():
    sc = validate_scenario({"name": "inj", "plant": "lfc", "duration_s": 10.0, "seed": 5})
    sink = _Sink()
    r = lfc_runner.run(sc, "resilient", seed=5, sinks=[sink])
    assert sink.meta.plant == "lfc" and "x5" not in sink.meta.fdi_channels
    assert sink.steps == len(r.time_s) and sink.result is r
    assert any(e.kind == "fault_onset" and e.channel == "x8" for e in sink.events)
    assert any(e.kind == "detection" and e.channel == "x8" for e in sink.events)
    k = np.searchsorted(r.time_s, 9.0)
    assert abs(r.signals["fault_est_x8_pu"][k] - 0.8) < 0.05


def test_noisy_step_attack_still_detected_without_false_alarm():
    lqr = _run("attack_step_noisy.yaml", "lqr")
    res = _run("attack_step_noisy.yaml", "resilient")
    assert res.metrics["false_alarms"]["count"] == 0 and lqr.metrics["false_alarms"]["count"] == 0
    assert res.metrics["detection_rmse_mean"] < 0.0681  # still below the seed's noise-free figure
    assert res.metrics["attacked_state_rmse_mean"] < 0.5 * lqr.metrics["attacked_state_rmse_mean"]


@pytest.mark.parametrize("name", ["attack_sine.yaml", "attack_step.yaml"])
def test_figures_do_not_hinge_on_rounding(name):
    """A 1e-16 pu change of the initial state must not move the detection RMSE (6.37): with the
    ch.-5 theta0 = [2, 2, 2] (outside Theorem 2.2 at the start) scenario II went 0.093 -> 0.193."""
    import dataclasses

    sc = load_scenario(SC / name)
    cfg = lfc_runner.config_from_scenario(sc, sc.seed)
    ref = lfc_runner.simulate(cfg, "resilient", seed=sc.seed).metrics["detection_rmse_mean"]
    rng = np.random.default_rng(5)
    for dx in (np.full(10, 1e-16), 1e-16 * rng.standard_normal(10), 1e-9 * rng.standard_normal(10)):
        m = lfc_runner.simulate(dataclasses.replace(cfg, x0=cfg.x0 + dx), "resilient", seed=sc.seed).metrics
        assert abs(m["detection_rmse_mean"] - ref) <= 0.02 * ref
