"""The detector and the fault analyzer (one kernel each, ``aftc_flight.core``) against the slow,
obviously-correct references of ``tests/naive.py``, compiled and uncompiled."""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np
import pytest

from aftc_flight.core import Detector
from aftc_flight.core.analyzer import FaultAnalyzer

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from naive import NaiveAnalyzer, NaiveDetector  # noqa: E402


@pytest.mark.parametrize("engine", ["compiled", "python"])
@pytest.mark.parametrize("seed", [4, 5])
def test_detector_equals_the_naive_reference(engine, seed):
    rng = np.random.default_rng(seed)
    dt = 0.01
    th = [0.3, 0.2, 0.5]
    det = Detector(th, [0.05, 0.02, 0.1], 0.5, dt, names=("a", "b", "c"), engine=engine)
    need = [math.ceil(p / dt - 1e-9) for p in (0.05, 0.02, 0.1)]
    ref = NaiveDetector(th, [0.5 * v for v in th], need)
    # a random walk that crosses the thresholds and the clear levels many times
    x = 0.6 * np.sin(np.cumsum(0.05 * rng.standard_normal((3000, 3)), axis=0))
    n_changes = 0
    for k, row in enumerate(x):
        t = k * dt
        alarms = det.step(t, row)
        ref_alarms, ref_changes = ref.step(t, row)
        assert alarms.tolist() == ref_alarms, k
        assert [(i, kind) for i, kind, _ in det.changes] == [(i, kind) for i, kind, _ in ref_changes], k
        n_changes += len(ref_changes)
    assert n_changes > 20
    # every record's onset is the first sample of the run of exceedances that raised it
    assert len(det.records) * 2 >= n_changes - 3
    for r in det.records:
        assert r.onset_s == pytest.approx(r.detection_s - (need[r.channel] - 1) * dt, abs=1e-9)
    with pytest.raises(ValueError, match="non-finite estimate on channel 'b'"):
        det.step(30.0, [0.0, math.nan, 0.0])


@pytest.mark.parametrize("engine", ["compiled", "python"])
def test_analyzer_equals_the_naive_reference(engine):
    rng = np.random.default_rng(9)
    dt = 0.01
    declared = []
    tol = [0.1, 0.2, 0.1]
    an = FaultAnalyzer(tol, 0.2, dt, on_failure=lambda i, t: declared.append((i, t)), engine=engine)
    ref = NaiveAnalyzer(tol, math.ceil(0.2 / dt - 1e-9))
    ref_declared = []
    for k in range(2000):
        t = k * dt
        al = rng.random(3) < 0.97
        rho = 0.15 * np.abs(rng.standard_normal(3)) * (1.0 + (k > 1000))
        failed = an.step(t, al, rho)
        ref_declared += [(i, t) for i in ref.step(t, al.tolist(), rho.tolist())]
        assert failed.tolist() == ref.failed, k
    assert declared == ref_declared and len(declared) >= 2
    assert [(r.channel, r.t_s) for r in an.records] == declared


def test_the_two_engines_hold_the_same_state():
    rng = np.random.default_rng(2)
    dets = [Detector(0.2, 0.03, 0.5, 0.01, n_channels=2, engine=e) for e in ("compiled", "python")]
    walk = 0.4 * np.sin(np.cumsum(0.1 * rng.standard_normal((800, 2)), axis=0))
    for k, row in enumerate(walk):
        for d in dets:
            d.step(k * 0.01, row)
        assert dets[0].snapshot()[:2] == dets[1].snapshot()[:2]
        np.testing.assert_array_equal(dets[0].snapshot()[2], dets[1].snapshot()[2])  # (NaN == NaN here)
    assert len(dets[0].records) >= 3 and dets[0].records == dets[1].records
