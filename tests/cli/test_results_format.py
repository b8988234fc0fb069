"""results.json pieces: detection records in one form, JSON sanitising, CSV round trip, the table."""

from __future__ import annotations

import math

import numpy as np
import pytest

from aftc_flight.results import json_ready, read_timeseries_csv, table_rows, write_timeseries_csv
from aftc_flight.results.files import detection_records
from aftc_flight.runtime import RunResult


def test_detection_records_from_the_flight_form():
    metrics = {
        "detection": {"aileron": {"onset_s": 10.44, "detection_s": 10.52, "delay_s": 0.08}},
        "estimate_rmse_deg": {"aileron": 0.036, "elevator": None},
        "isolation": {"faulted": ["aileron"], "alarmed": ["aileron"], "correct": True},
        "missed_detections": ["rudder"],
    }
    recs = detection_records(metrics)
    assert recs == [
        {"channel": "aileron", "onset_s": 10.44, "detection_s": 10.52, "delay_s": 0.08, "detected": True,
         "estimate_rmse_deg": 0.036, "isolation_correct": True},
        {"channel": "rudder", "detected": False, "isolation_correct": True},
    ]


def test_detection_records_accept_missed_detections_as_records_and_pairs():
    from aftc_flight.core import MissedDetection

    base = {"detections": [{"channel": "aileron", "onset_s": 1.0, "detection_s": 1.1}],
            "detection_rmse": {"rudder": 0.2, "x3_pu": 0.3}}
    for missed in ([{"channel": "rudder", "onset_s": 5.0}], [MissedDetection("rudder", 5.0)],
                   json_ready([MissedDetection("rudder", 5.0)])):
        recs = detection_records({**base, "missed_detections": missed})
        assert recs[1] == {"channel": "rudder", "onset_s": 5.0, "detected": False, "estimate_rmse": 0.2}
    # the LFC form (unit in the key) and a channel already recorded
    recs = detection_records({**base, "missed_detections": [("x3", 2.0), {"channel": "aileron", "onset_s": 9.0}]})
    assert recs[1:] == [{"channel": "x3", "onset_s": 2.0, "detected": False, "estimate_rmse_pu": 0.3}]
    assert len(detection_records({**base, "missed_detections": [{"onset_s": 1.0}, 3.0, []]})) == 1


def test_detection_records_from_the_list_form():
    metrics = {"detections": [{"channel": "x3", "onset_s": 3.0, "detection_s": 3.05, "delay_s": 0.05}],
               "detection_rmse": {"x3_pu": 0.07}, "isolation_correct": False}
    (rec,) = detection_records(metrics)
    assert rec["estimate_rmse_pu"] == 0.07 and rec["isolation_correct"] is False and rec["detected"] is True


def test_detection_delay_from_a_separate_mapping():
    metrics = {"detections": [{"channel": "x3", "onset_s": 3.0, "detection_s": 3.04}],
               "detection_delay_s": {"x3": [0.04, 1.2]}}
    (rec,) = detection_records(metrics)
    assert rec["delay_s"] == 0.04


def test_json_ready_replaces_non_finite_and_numpy():
    out = json_ready({"a": np.float64(1.5), "b": [np.nan, math.inf], "c": np.arange(2), "d": (np.bool_(True),)})
    assert out == {"a": 1.5, "b": [None, None], "c": [0, 1], "d": [True]}


def test_csv_round_trip_is_exact_and_decimates(tmp_path):
    rng = np.random.default_rng(0)
    t = np.arange(11) * 0.1
    sig = {"alpha_deg": rng.standard_normal(11), "alarm_aileron": (t > 0.5).astype(float)}
    r = RunResult("s", "lfc", "lqr", "ok", None, "", 1.0, 0.0, t, sig, [], {})
    assert write_timeseries_csv(tmp_path / "a.csv", r) == 11
    back = read_timeseries_csv(tmp_path / "a.csv")
    assert np.array_equal(back["time_s"], t) and np.array_equal(back["alpha_deg"], sig["alpha_deg"])
    assert write_timeseries_csv(tmp_path / "b.csv", r, decimation=4) == 4  # rows 0, 4, 8 and the last
    assert read_timeseries_csv(tmp_path / "b.csv")["time_s"].tolist() == pytest.approx([0, 0.4, 0.8, 1.0])


def test_table_rows_have_rmse_detection_and_status():
    entries = {
        "ndi": {"status": "diverged", "status_time_s": 15.37, "metrics": {"tracking_rmse": {"mu_deg": 47.6}}},
        "active-ftc": {"status": "ok", "metrics": {"tracking_rmse": {"mu_deg": 0.59}},
                       "detections": [{"channel": "aileron", "delay_s": 0.08, "detected": True}],
                       "false_alarms": {"count": 0}},
    }
    rows = dict(table_rows(entries))
    assert rows["RMSE mu_deg"] == {"ndi": 47.6, "active-ftc": 0.59}
    assert rows["aileron: detection delay [s]"] == {"active-ftc": 0.08}
    assert rows["false alarms"] == {"active-ftc": 0}
    assert rows["status"] == {"ndi": "diverged at 15.4 s", "active-ftc": "ok"}


def test_printed_table_keeps_units_in_brackets():
    from io import StringIO

    from rich.console import Console

    from aftc_flight.results import print_comparison

    buf = StringIO()
    entries = {"active-ftc": {"status": "ok", "metrics": {"tracking_rmse": {"mu_deg": 0.59}},
                              "detections": [{"channel": "aileron", "delay_s": 0.08, "estimate_rmse_deg": 0.04}]}}
    print_comparison(entries, "t [x]", Console(file=buf, width=120))
    text = buf.getvalue()
    assert "aileron: detection delay [s]" in text and "aileron: estimate RMSE [deg]" in text and "t [x]" in text


def test_signal_name_conventions_for_plots():
    from aftc_flight.results.plots import fault_pairs, fdi_channel, tracking_pairs

    names = ["alpha_deg", "alpha_cmd_deg", "p_cmd_dps", "fault_true_u_h2", "fault_est_u_h2", "fault_true_x3_pu"]
    assert tracking_pairs(names) == [("alpha_cmd_deg", "alpha_deg")]
    assert fault_pairs(names) == [("u_h2", "fault_true_u_h2", "fault_est_u_h2")]
    assert [fdi_channel(x) for x in ("aileron_deg", "x3_pu", "u_h2", "p_dps")] == ["aileron", "x3", "u_h2", "p"]


def test_reference_rows_sit_under_each_rmse_row():
    entries = {"ndi": {"status": "ok", "metrics": {"tracking_rmse": {"beta_deg": 0.3, "mu_deg": 47.0}}},
               "indi": {"status": "ok", "metrics": {"tracking_rmse": {"beta_deg": 0.05, "mu_deg": 0.4}}}}
    ref = {"source": "seed Table 4.1", "tracking_rmse": {"ndi": {"beta_deg": 14.615, "mu_deg": 491.04}}}
    rows = table_rows(entries, ref)
    labels = [r[0] for r in rows]
    assert labels[:4] == ["RMSE beta_deg", "  seed Table 4.1", "RMSE mu_deg", "  seed Table 4.1"]
    assert rows[1][1] == {"ndi": 14.615} and rows[3][1] == {"ndi": 491.04}


def test_salvage_sink_keeps_what_it_saw_in_name_order_with_nan_for_missing():
    from aftc_flight.results import SalvageSink
    from aftc_flight.runtime import RunMeta

    sink = SalvageSink()
    sink.start(RunMeta(scenario_name="s", plant="lfc", controller="lqr", dt_s=0.1, duration_s=0.2,
                       signal_names=("a", "b")))
    sink.step(0.0, {"a": 1.0, "b": 2.0})              # the runners' form: exactly the names, in order
    sink.step(0.1, {"b": 4.0, "a": 3.0, "extra": 9.0})  # any other mapping: by name, extras ignored
    sink.step(0.2, {"a": 5.0})
    r = sink.salvage(scenario_name="s", plant="lfc", controller="lqr")
    assert r.time_s.tolist() == [0.0, 0.1, 0.2] and r.sim_time_s == 0.2
    assert r.signals["a"].tolist() == [1.0, 3.0, 5.0]
    assert r.signals["b"][:2].tolist() == [2.0, 4.0] and math.isnan(r.signals["b"][2])


def test_salvage_sink_rows_and_blocks_equal_the_mapping_form():
    from aftc_flight.results import SalvageSink
    from aftc_flight.runtime import RunMeta

    meta = RunMeta(scenario_name="s", plant="yf22", controller="ndi", dt_s=0.1, duration_s=0.3,
                   signal_names=("a", "b"))
    by_map, by_row, by_block = SalvageSink(), SalvageSink(), SalvageSink()
    for s in (by_map, by_row, by_block):
        s.start(meta)
    rows = np.array([[1.0, 2.0], [3.0, 4.0], [5.0, 6.0], [7.0, 8.0]])
    t = np.array([0.0, 0.1, 0.2, 0.3])
    row = [0.0, 0.0]
    for k in range(4):
        by_map.step(float(t[k]), {"a": rows[k, 0], "b": rows[k, 1]})
        row[:] = rows[k]  # the runner reuses its row object: the sink must copy
        by_row.step_row(float(t[k]), row)
    by_block.step_block(t[:3], rows[:3])
    by_block.step_block(t[3:], rows[3:])
    rows[:] = -1.0  # blocks are views of the runner's buffer: overwritten after the call
    ref = by_map.salvage(scenario_name="s", plant="yf22", controller="ndi")
    for s in (by_row, by_block):
        r = s.salvage(scenario_name="s", plant="yf22", controller="ndi")
        assert r.time_s.tolist() == ref.time_s.tolist() == [0.0, 0.1, 0.2, 0.3]
        assert r.signals["a"].tolist() == [1.0, 3.0, 5.0, 7.0] and r.signals["b"].tolist() == [2.0, 4.0, 6.0, 8.0]


def test_recorder_append_block_grows_past_its_capacity():
    from aftc_flight.runtime import Recorder

    rec = Recorder(("x",), 2)
    rec.append_block(np.arange(5.0), np.arange(5.0)[:, None] * 2)
    rec.append_row(5.0, [10.0])
    assert rec.time_s.tolist() == [0, 1, 2, 3, 4, 5] and rec.signals()["x"].tolist() == [0, 2, 4, 6, 8, 10]


def test_salvage_sink_copy_equals_the_runner_result():
    from aftc_flight.results import SalvageSink
    from aftc_flight.scenario import load_scenario
    from pemfc_lfc import lfc_runner, pemfc_runner
    from pathlib import Path

    root = Path(__file__).resolve().parents[2] / "scenarios"
    for mod, path, ctrl in ((lfc_runner, root / "lfc" / "attack_step.yaml", "resilient"),
                            (pemfc_runner, root / "pemfc" / "valve_faults_h2_failure.yaml", "active-ftc")):
        sink = SalvageSink()
        r = mod.run(load_scenario(path), ctrl, seed=1, sinks=[sink])
        s = sink.salvage(scenario_name=r.scenario_name, plant=r.plant, controller=ctrl)
        assert np.array_equal(s.time_s, r.time_s)
        assert set(s.signals) == set(r.signals)
        assert all(np.array_equal(s.signals[k], r.signals[k], equal_nan=True) for k in r.signals)
