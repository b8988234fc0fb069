"""Detection delay of the YF-22 metrics (issue 14 item 9), on hand-built step records whose answer is
known: from the fault's onset (the first sample at which the injected fault acts on the channel) and,
separately, from the moment the true fault first exceeds the detection threshold."""

import numpy as np
import pytest

from aftc_flight.flight.metrics import channel_detection, flight_metrics
from aftc_flight.results import table_rows
from aftc_flight.results.files import detection_records

DT = 0.01
T = np.arange(0.0, 20.0, DT)
TH = 1.5  # detection threshold, deg


def _k(t_s: float) -> int:
    return int(round(t_s / DT))


def _ramp(onset_s: float, rate_dps: float, end_s: float = 1e9) -> np.ndarray:
    """A bias ramp from 0 at onset_s; the runners publish exactly 0 while no fault acts."""
    f = np.where((T >= onset_s - 1e-9) & (T < end_s - 1e-9), rate_dps * (T - onset_s), 0.0)
    f[_k(onset_s)] = 1e-15  # the onset sample: rounding of eff*pos - healthy, not 0 (as in a flight)
    return f


def _alarm(*intervals) -> np.ndarray:
    a = np.zeros_like(T)
    for lo, hi in intervals:
        a[(T >= lo - 1e-9) & (T < hi - 1e-9)] = 1.0
    return a


def _metrics(fault, alarm, channel="rudder"):
    z = np.zeros_like(T)
    sig = {"beta_cmd_deg": z, "true_beta_deg": z, "alpha_cmd_deg": z, "true_alpha_deg": z,
           "mu_cmd_deg": z, "true_mu_deg": z, f"fault_true_{channel}_deg": fault,
           f"fault_est_{channel}_deg": z, f"alarm_{channel}": alarm}
    return flight_metrics(T, sig, (channel,), {channel: TH}, DT)


def test_alarm_before_the_threshold_crossing_is_not_a_zero_delay():
    # ramp of 0.3 deg/s from 5 s: |f| reaches 1.5 deg at 10 s; the alarm comes at 7.9 s (2.9 s after the
    # onset, 2.1 s before the crossing) and stays on
    m = _metrics(_ramp(5.0, 0.3), _alarm((7.9, 20.0)))
    d = m["detection"]["rudder"]
    assert d["onset_s"] == pytest.approx(5.0)
    assert d["threshold_crossing_s"] == pytest.approx(10.0)
    assert d["detection_s"] == pytest.approx(7.9)
    assert d["detection_delay_from_onset_s"] == pytest.approx(2.9)  # used to print 0
    assert d["detection_delay_from_threshold_s"] == pytest.approx(-2.1)
    assert d["delay_s"] == d["detection_delay_from_onset_s"] and not d["already_alarmed"]
    # the alarm that detected the fault is not also a false alarm (the fault was still under half
    # the threshold for the 2 s before it)
    assert m["false_alarms"]["count"] == 0
    assert m["missed_detections"] == [] and m["isolation"]["correct"]


def test_step_fault_alarm_after_the_crossing():
    f = np.where(T >= 12.0 - 1e-9, 5.0, 0.0)  # a 5 deg step at 12 s crosses at its onset
    d = _metrics(f, _alarm((12.25, 20.0)))["detection"]["rudder"]
    assert d["onset_s"] == pytest.approx(12.0) and d["threshold_crossing_s"] == pytest.approx(12.0)
    assert d["detection_delay_from_onset_s"] == pytest.approx(0.25)
    assert d["detection_delay_from_threshold_s"] == pytest.approx(0.25)


def test_alarm_already_on_at_the_onset():
    # raised at 3 s with no fault (a false alarm), still on when a step fault starts at 6 s
    f = np.where(T >= 6.0 - 1e-9, 4.0, 0.0)
    m = _metrics(f, _alarm((3.0, 9.0)))
    d = m["detection"]["rudder"]
    assert d["already_alarmed"] and d["detection_s"] == pytest.approx(6.0)
    assert d["detection_delay_from_onset_s"] == 0.0 and d["detection_delay_from_threshold_s"] == 0.0
    assert m["false_alarms"]["count"] == 1  # its own verdict: raised with no fault present


def test_missed_and_late_alarms():
    # a triangle-like episode from 4 to 8 s; an alarm 1.5 s after its end still belongs to it, one
    # 3 s after it does not (it is then a false alarm, and the fault is missed)
    f = np.where((T >= 4.0 - 1e-9) & (T < 8.0 - 1e-9), 3.0, 0.0)
    late = _metrics(f, _alarm((9.5, 10.0)))["detection"]["rudder"]
    assert late["detection_delay_from_onset_s"] == pytest.approx(5.5)
    m = _metrics(f, _alarm((11.0, 11.5)))
    d = m["detection"]["rudder"]
    assert d["detection_s"] is None and d["detection_delay_from_onset_s"] is None
    assert d["detection_delay_from_threshold_s"] is None
    assert m["missed_detections"] == ["rudder"] and m["false_alarms"]["count"] == 1


def test_a_fault_under_the_threshold_gets_no_record():
    assert channel_detection(T, _ramp(5.0, 0.1, end_s=15.0), _alarm(), TH, DT) is None  # peaks at 1 deg
    m = _metrics(_ramp(5.0, 0.1, end_s=15.0), _alarm())
    assert m["detection"] == {} and m["missed_detections"] == [] and m["isolation"]["faulted"] == []


def test_the_first_episode_that_reaches_the_threshold_is_described():
    # a small episode (0.5 deg, 2-4 s), absent for more than 2 s, then a large one from 10 s
    f = np.where((T >= 2.0 - 1e-9) & (T < 4.0 - 1e-9), 0.5, 0.0)
    f[T >= 10.0 - 1e-9] = 2.0
    d = _metrics(f, _alarm((10.5, 20.0)))["detection"]["rudder"]
    assert d["onset_s"] == pytest.approx(10.0) and d["detection_delay_from_onset_s"] == pytest.approx(0.5)


def test_results_records_and_table_show_both_delays():
    m = _metrics(_ramp(5.0, 0.3), _alarm((7.9, 20.0)))
    (rec,) = detection_records(m)
    assert rec["detection_delay_from_onset_s"] == pytest.approx(2.9)
    assert rec["detection_delay_from_threshold_s"] == pytest.approx(-2.1)
    rows = dict(table_rows({"active-ftc": {"status": "ok", "metrics": m, "detections": [rec]}}))
    assert rows["rudder: detection delay from onset [s]"]["active-ftc"] == pytest.approx(2.9)
    assert rows["rudder: detection delay from threshold [s]"]["active-ftc"] == pytest.approx(-2.1)
    assert "rudder: detection delay [s]" not in rows  # the old row only for files written before


def test_the_core_delay_mapping_fills_a_record_without_one():
    recs = detection_records({"detections": [{"channel": "x3", "onset_s": 3.0, "detection_s": 3.04}],
                              "detection_delay_from_onset_s": {"x3": [0.04]}})
    assert recs[0]["detection_delay_from_onset_s"] == recs[0]["delay_s"] == 0.04
