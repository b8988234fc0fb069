"""Metrics: RMSE (4.31)/(6.37), detection delay, false alarms, missed detections, isolation."""

import math

import numpy as np
import pytest

from aftc_flight.core import (
    DetectionRecord, Detector, MissedDetection, detection_delays, detection_rmse, detection_summary,
    false_alarms, isolation_correctness, match_faults, missed_detections, tracking_rmse,
)


def test_rmse_closed_form():
    assert tracking_rmse([1.0, 2.0, 3.0], [1.0, 2.0, 5.0]) == pytest.approx(math.sqrt(4 / 3))
    assert detection_rmse([0, 0, 1, 1], [0, 0, 1, 0.5], mask=[False, False, True, True]) == pytest.approx(
        math.sqrt(0.25 / 2))
    with pytest.raises(ValueError, match="non-finite"):
        tracking_rmse([1.0, np.nan], [1.0, 1.0])
    with pytest.raises(ValueError, match="samples"):
        tracking_rmse([1.0], [1.0, 2.0])


def _rec(name, det, onset=None, clear=None):
    return DetectionRecord(0, name, det if onset is None else onset, det, clear)


def test_delays_false_alarms_missed():
    faults = {"aileron": [(10.0, 20.0)], "rudder": [(30.0, 35.0)]}
    recs = [_rec("aileron", 10.2), _rec("aileron", 50.0), _rec("elevator", 5.0)]
    d = detection_delays(recs, faults)
    assert d["aileron"] == [pytest.approx(0.2)] and d["rudder"] == [None]
    assert missed_detections(recs, faults) == [("rudder", 30.0)]
    fa = false_alarms(recs, faults, ["aileron", "elevator", "rudder"], duration_s=100.0, grace_s=1.0)
    assert fa["count"] == 2  # aileron at 50 s and elevator at 5 s
    free = (100 - 11) + 100 + (100 - 6)
    assert fa["fault_free_s"] == pytest.approx(free)
    assert fa["per_hour"] == pytest.approx(2 / (free / 3600))
    s = detection_summary(recs, faults, ["aileron", "elevator", "rudder"], 100.0)
    assert s["false_alarms"]["count"] == 2
    assert s["missed_detections"] == ["rudder"]  # channel names: the results-file form
    assert s["missed_faults"] == [{"channel": "rudder", "onset_s": 30.0}]
    m = missed_detections(recs, faults)[0]
    assert isinstance(m, MissedDetection) and (m.channel, m.onset_s) == ("rudder", 30.0)


def test_second_fault_on_an_alarmed_channel_is_detected_with_zero_delay():
    # bias from 4 s (alarm raised at 4.03 s, never cleared), hard-over from 8 s on the same channel
    faults = {"u_h2": [(8.0, 20.0), (4.0, 20.0)]}
    recs = [DetectionRecord(0, "u_h2", 4.0, 4.03, None)]
    ms = match_faults(recs, faults)["u_h2"]
    assert [m.onset_s for m in ms] == [4.0, 8.0]
    assert ms[0].detected and not ms[0].already_alarmed and ms[0].delay_s == pytest.approx(0.03)
    assert ms[1].detected and ms[1].already_alarmed and ms[1].delay_s == 0.0 and ms[1].detection_s == 4.03
    assert missed_detections(recs, faults) == []
    assert false_alarms(recs, faults, ["u_h2"], 20.0)["count"] == 0
    s = detection_summary(recs, faults, ["u_h2"], 20.0)
    assert s["missed_detections"] == [] and s["detection_delay_s"]["u_h2"] == [pytest.approx(0.03), 0.0]
    assert [d["already_alarmed"] for d in s["fault_detections"]] == [False, True]


def test_consecutive_faults_alarm_cleared_in_between_needs_a_new_alarm():
    faults = {"x": [(2.0, 4.0), (10.0, 12.0)]}
    one = [DetectionRecord(0, "x", 2.0, 2.05, 4.5)]  # cleared before the second fault
    assert missed_detections(one, faults) == [("x", 10.0)]
    two = one + [DetectionRecord(0, "x", 10.0, 10.1, 12.3)]
    assert detection_delays(two, faults)["x"] == [pytest.approx(0.05), pytest.approx(0.1)]
    # an episode detected inside the grace window of the first fault and after the second onset
    # counts for both (the first-match rule used to give it to the first fault only)
    close = {"x": [(2.0, 3.0), (3.5, 8.0)]}
    r = [DetectionRecord(0, "x", 3.5, 3.6, None)]
    d = detection_delays(r, close)["x"]
    assert d == [pytest.approx(1.6), pytest.approx(0.1)]


def test_false_alarm_still_on_at_onset_covers_the_fault_but_stays_false():
    faults = {"x": [(10.0, 15.0)]}
    recs = [DetectionRecord(0, "x", 5.0, 5.05, None)]  # raised with no fault present
    ms = match_faults(recs, faults)["x"]
    assert ms[0].detected and ms[0].already_alarmed and ms[0].delay_s == 0.0
    assert false_alarms(recs, faults, ["x"], 20.0)["count"] == 1
    # cleared exactly at the onset: not covering, and no later alarm -> missed
    cleared = [DetectionRecord(0, "x", 5.0, 5.05, 10.0)]
    assert missed_detections(cleared, faults) == [("x", 10.0)]


def test_isolation_correctness():
    assert isolation_correctness({"aileron"}, {"aileron"})["correct"]
    r = isolation_correctness({"aileron", "rudder"}, {"aileron"})
    assert not r["correct"] and r["wrongly_isolated"] == ["rudder"] and r["not_isolated"] == []


def test_metrics_on_detector_records():
    dt = 0.01
    t = np.arange(0, 20, dt)
    est = np.where((t >= 5) & (t < 10), 0.3, 0.0)
    est[1500:1520] = 0.3  # a spurious excursion at 15 s
    det = Detector(0.1, 0.05, 0.5, dt, names=["x"])
    for ti, e in zip(t, est):
        det.step(ti, [e])
    faults = {"x": [(5.0, 10.0)]}
    assert detection_delays(det.records, faults)["x"][0] == pytest.approx(0.04)
    assert false_alarms(det.records, faults, ["x"], 20.0)["count"] == 1


def test_bad_fault_interval():
    with pytest.raises(ValueError, match="interval"):
        detection_delays([], {"x": [(5.0, 1.0)]})


def test_no_fault_free_time_gives_none_rate():
    fa = false_alarms([], {"x": [(0.0, 100.0)]}, ["x"], duration_s=50.0)
    assert fa["count"] == 0 and fa["per_hour"] is None


def test_summary_names_the_delay_from_the_onset():
    faults = {"x": [(10.0, 15.0)], "y": [(2.0, 3.0)]}
    recs = [DetectionRecord(0, "x", 10.0, 10.25, None)]
    s = detection_summary(recs, faults, ["x", "y"], 20.0)
    assert s["detection_delay_from_onset_s"] == {"x": [pytest.approx(0.25)], "y": [None]}
    assert s["detection_delay_s"] == s["detection_delay_from_onset_s"]  # the older name, same numbers
    (fx, fy) = s["fault_detections"]
    assert fx["detection_delay_from_onset_s"] == fx["delay_s"] == pytest.approx(0.25)
    assert fy["detection_delay_from_onset_s"] is None and not fy["detected"]
