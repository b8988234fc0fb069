"""Compiled active-FTC kernels (aftc_flight.fast.fdi_kernel / ftc_kernel) against the Python reference."""

from __future__ import annotations

import math

import numpy as np
import pytest

from aftc_flight.core import Detector, NNASBank, NNASConfig
from aftc_flight.core.analyzer import FaultAnalyzer
from aftc_flight.controllers.filters import SyncFilter
from aftc_flight.fast import fdi_kernel as fk


def _residuals(seed: int, n_steps: int, n_ch: int) -> np.ndarray:
    """Seeded residual sequences: noise, a step and a triangle fault, NaN/Inf samples."""
    rng = np.random.default_rng(seed)
    t = np.arange(n_steps) * 0.01
    r = 0.003 * rng.standard_normal((n_steps, n_ch))
    r[t > 1.0, 0] += 0.5
    r[:, 1 % n_ch] += np.clip(1.0 - np.abs(t - 3.0), 0.0, None) * 0.8
    nan_idx = rng.choice(n_steps, 25, replace=False)
    r[nan_idx, rng.integers(0, n_ch, 25)] = np.nan
    r[rng.choice(n_steps, 5, replace=False), 0] = np.inf
    return r


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_nnas_bank_kernel_equals_core(seed):
    cfgs = [NNASConfig(theta0=(2.0, 2.0, 2.0), P0=15.0, R0=2e-5, Q=1e-3),
            NNASConfig(theta0=(1.0, 0.5, 1.5), P0=10.0, R0=1e-4, Q=0.0, eta=0.8),
            NNASConfig(Q=(1e-3, 0.0, 2e-3))]
    bank = NNASBank(cfgs)
    p, s = fk.pack_nnas(bank)
    est = np.zeros(3)
    r = _residuals(seed, 600, 3)
    worst = 0.0
    for row in r:
        ref = bank.step_estimates(row.tolist())
        assert fk.nnas_bank_step(p, s, row, est) == 0
        worst = max(worst, float(np.max(np.abs(np.array(ref) - est))))
    assert worst <= 1e-12
    p2, s2 = fk.pack_nnas(bank)  # the whole state, incl. the rejected counters, follows the core
    np.testing.assert_allclose(s, s2, rtol=1e-12, atol=1e-12)
    assert s[18::19].tolist() == list(bank.rejected) and sum(bank.rejected) > 0


def test_nnas_kernel_raise_mode_reports_channel():
    bank = NNASBank([NNASConfig(), NNASConfig(nonfinite="raise")])
    p, s = fk.pack_nnas(bank)
    est = np.zeros(2)
    assert fk.nnas_bank_step(p, s, np.array([0.1, 0.2]), est) == 0
    assert fk.nnas_bank_step(p, s, np.array([0.1, math.nan]), est) == 2
    with pytest.raises(ValueError):
        bank.step_estimates([0.1, 0.2])
        bank.step_estimates([0.1, math.nan])


def test_pack_nnas_refuses_general_channels():
    with pytest.raises(ValueError, match="m = n = 1"):
        fk.pack_nnas(NNASBank([NNASConfig(m=3, n=1)]))


@pytest.mark.parametrize("seed", [4, 5])
def test_detector_kernel_equals_core(seed):
    rng = np.random.default_rng(seed)
    dt = 0.01
    det = Detector([0.3, 0.2, 0.5], 0.05, 0.5, dt, names=("a", "b", "c"))
    p, s = fk.pack_detector(det)
    al = np.zeros(3)
    # a random walk that crosses the thresholds and the clear levels many times
    x = np.cumsum(0.05 * rng.standard_normal((3000, 3)), axis=0)
    x = 0.6 * np.sin(x)
    n_changes = 0
    for k, row in enumerate(x):
        t = k * dt
        ref = det.step(t, row)
        assert fk.detector_step(p, s, t, row, al) == 0
        assert al.tolist() == ref.astype(float).tolist(), k
        n_changes += len(det.changes)
    assert n_changes > 20
    # onset times of the open records = the kernel's run starts
    for rec in det.records:
        if rec.clear_s is None:
            assert s[6 + rec.channel] == rec.onset_s
    assert fk.detector_step(p, s, 1.0, np.array([0.0, math.nan, 0.0]), al) == 2


def test_analyzer_kernel_equals_core():
    rng = np.random.default_rng(9)
    dt = 0.01
    declared = []
    an = FaultAnalyzer([0.1, 0.2, 0.1], 0.2, dt, on_failure=lambda i, t: declared.append((i, t)))
    p, s = fk.pack_analyzer(an)
    newly = np.zeros(3)
    got = []
    for k in range(2000):
        t = k * dt
        al = (rng.random(3) < 0.97).astype(float)
        rho = 0.15 * np.abs(rng.standard_normal(3)) * (1.0 + (k > 1000))
        ref = an.step(t, al.astype(bool), rho)
        assert fk.analyzer_step(p, s, t, al, rho, newly) == 0
        got += [(i, t) for i in range(3) if newly[i]]
        assert s[6:9].tolist() == ref.astype(float).tolist()
    assert got == declared and len(declared) >= 2


def test_sync_filter_kernel_equals_reference():
    rng = np.random.default_rng(3)
    sf = SyncFilter((40.0, 0.7), 1 / 120, 6)
    x = rng.standard_normal((400, 6))
    p, s = fk.pack_sync(sf, 6)
    sf.reset(x[0])
    fk.sync_reset(p, s, x[0])
    out = np.zeros(6)
    for row in x:
        ref = sf.step(row)
        fk.sync_step(p, s, row, out)
        np.testing.assert_allclose(out, ref, rtol=0, atol=1e-14)
