"""NNAS bank: convergence, sign convention, robustness, determinism, the kernels against the naive
references of tests/naive.py (several (m, n)), compiled against uncompiled."""

import math

import numpy as np
import pytest

from aftc_flight.core import TRACKING_Q, Detector, NNASBank, NNASConfig, sigma, tracking_q
from naive import NaiveNNAS, ekf_update, eta_bound, nnas_forward, noise_update, stability_margin

DT = 0.01  # 100 Hz
SIG = 0.01


def _estimate(fault, seed, Q=TRACKING_Q):
    rng = np.random.default_rng(seed)
    r = fault + SIG * rng.standard_normal(fault.size)
    return NNASBank([NNASConfig(Q=Q)]).run(r[:, None])["estimate"][:, 0]


def test_sigma_is_seed_activation():
    x = np.linspace(-30, 30, 101)
    with np.errstate(over="ignore"):
        seed_form = (1 - np.exp(-x)) / (1 + np.exp(-x))
    assert np.allclose(sigma(x), seed_form, atol=1e-12)


def test_sign_convention_positive_fault_gives_positive_estimate():
    """Residual = measured - predicted = +fault: M converges to +fault (and -fault to -fault)."""
    t = np.arange(0, 10, DT)
    for amp in (0.3, -0.3):
        f = np.where(t >= 2, amp, 0.0)
        M = _estimate(f, seed=3)
        assert abs(np.mean(M[t > 4]) - amp) < 0.01 * abs(amp) + 0.002


def test_step_within_5_percent_by_half_a_second():
    """0.5 step, sigma = 0.01 at 100 Hz, seed ch.-5 init: within 5 % by 0.5 s after onset.

    Measured over 10 noise seeds and 40 s of fault: the error at onset + 0.5 s is inside 5 % for every
    seed, and at most 0.1 % of the samples after it leave the band (the estimate carries the residual
    noise, std ≈ 0.006; a few seeds have 1-2 samples at 5-6 %). The worst sample stays within 7 %.
    """
    t = np.arange(0, 45, DT)
    f = np.where(t >= 5, 0.5, 0.0)
    after = t >= 5.5 - 1e-9
    for seed in range(10):
        M = _estimate(f, seed)
        err = np.abs(M - f)
        k = np.argmax(after)
        assert err[k] <= 0.025, (seed, err[k])
        assert np.mean(err[after] > 0.025) <= 1e-3, seed
        assert err[after].max() <= 0.035, seed


def test_triangle_tracked_within_2_percent_rmse():
    """Triangle of peak 0.96, 10 s up, 10 s down: RMSE over the fault <= 2 % of the peak."""
    t = np.arange(0, 40, DT)
    f = np.interp(t, [0, 5, 15, 25, 40], [0, 0, 0.96, 0, 0])
    on = (t >= 5) & (t < 25)
    for seed in range(3):
        M = _estimate(f, seed)
        rmse = math.sqrt(np.mean((M - f)[on] ** 2))
        assert rmse <= 0.02 * 0.96, (seed, rmse)


def test_seed_update_without_process_noise_loses_a_changing_fault():
    """With Q = 0 (exactly the seed) P collapses: the same triangle is tracked much worse."""
    t = np.arange(0, 40, DT)
    f = np.interp(t, [0, 5, 15, 25, 40], [0, 0, 0.96, 0, 0])
    on = (t >= 5) & (t < 25)
    M0 = _estimate(f, 0, Q=0.0)
    Mq = _estimate(f, 0)
    assert math.sqrt(np.mean((M0 - f)[on] ** 2)) > 5 * math.sqrt(np.mean((Mq - f)[on] ** 2))


def test_fault_free_noise_raises_no_alarm_at_5_sigma():
    """60 s of noise, threshold 5 sigma, persistence 0.05 s: no alarm.

    The start-up transient of θ0 = [2, 2, 2] reaches up to ~7 sigma for a few samples in the first
    0.2 s on some seeds (3 of 20 measured), hence the persistence; after 0.2 s |M| stays < 2.5 sigma.
    """
    t = np.arange(0, 60, DT)
    for seed in range(6):
        M = _estimate(np.zeros_like(t), seed)
        det = Detector(5 * SIG, 0.05, 0.5, DT)
        for ti, m in zip(t, M):
            det.step(ti, [m])
        assert det.records == [], seed
        assert np.abs(M[t >= 0.2]).max() < 2.5 * SIG, seed


def test_noise_free_fault_free_stays_finite_1e5_steps():
    bank = NNASBank([NNASConfig(), NNASConfig(Q=TRACKING_Q), NNASConfig(m=2, n=2)])
    z = np.zeros(3)
    for _ in range(100_000 // 10):
        for _ in range(10):
            s = bank.step(z)
        assert np.all(np.isfinite(s.estimate)) and np.all(np.isfinite(s.innovation))
    for th, P in zip(bank.theta, bank.P):
        assert np.all(np.isfinite(th)) and np.all(np.isfinite(P))
    assert np.all(bank.estimate == 0.0)


def test_noise_free_step_converges_exactly():
    bank = NNASBank([NNASConfig()])
    for _ in range(2000):
        s = bank.step([0.2])
    assert abs(s.estimate[0] - 0.2) < 1e-4 and np.all(np.isfinite(bank.P[0]))


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_nonfinite_residual_is_held_and_never_reaches_state(bad):
    bank = NNASBank([NNASConfig(), NNASConfig(m=3, n=1)])
    for _ in range(50):
        bank.step([0.1, 0.1])
    snap = bank.snapshot()
    s = bank.step([bad, bad])
    assert not s.valid.any() and np.all(np.isnan(s.innovation))
    assert np.allclose(s.estimate, bank.estimate)
    after = bank.snapshot()
    for a, b in zip(snap.channels, after.channels):
        for x, y in zip(a, b):
            assert np.array_equal(np.asarray(x), np.asarray(y))
    assert bank.rejected == (1, 1)
    s2 = bank.step([0.1, 0.1])
    assert s2.valid.all()


def test_nonfinite_raise_mode_gives_clear_error():
    bank = NNASBank([NNASConfig(nonfinite="raise")])
    with pytest.raises(ValueError, match="non-finite residual"):
        bank.step([np.nan])


def test_huge_residual_does_not_poison_state():
    bank = NNASBank([NNASConfig()])
    bank.step([0.1])
    bank.step([1e300])
    assert all(np.all(np.isfinite(x)) for x in bank.theta + bank.P)


def test_eta_outside_bound_is_reported():
    t = np.arange(0, 2, DT)
    r = np.where(t > 0.5, 0.3, 0.0)
    ok = NNASBank([NNASConfig(eta=1.0)]).run(r[:, None])
    bad = NNASBank([NNASConfig(eta=5.0)]).run(r[:, None])
    active = np.isfinite(ok["eta_bound"][:, 0]) & (t > 0.6)
    assert ok["eta_ok"][:, 0].all()
    assert not bad["eta_ok"][:, 0][active].all()
    assert np.all(bad["eta_bound"][:, 0][active] >= 2.0)


def test_theorem_2_2_violation_is_reported():
    # theta0 = [2, 2, 2] at Z = 0: |W Δ V1| = 2 * 0.5 * 2 = 2 > 1 -> reported as violated
    s = NNASBank([NNASConfig()]).step([0.0])
    assert s.margin[0] == pytest.approx(2.0) and not s.margin_ok[0]
    s = NNASBank([NNASConfig(theta0=[0.5, 0.5, 1.0])]).step([0.0])
    assert s.margin[0] == pytest.approx(0.125) and s.margin_ok[0]


def test_pure_functions_closed_form():
    theta = np.array([2.0, 0.5, -1.0])
    M, z, H = nnas_forward(theta, np.array([0.3]), np.array([0.1]))
    zz = 0.5 * 0.3 - 1.0 * 0.1
    s = math.tanh(zz / 2)
    assert z == pytest.approx(zz) and M == pytest.approx(2 * s)
    ds = (1 - s * s) / 2
    assert np.allclose(H, [s, 2 * 0.3 * ds, 2 * 0.1 * ds])
    # finite-difference check of H = dM/dtheta (non-recurrent part)
    for j in range(3):
        d = np.zeros(3); d[j] = 1e-6
        Mp, _, _ = nnas_forward(theta + d, np.array([0.3]), np.array([0.1]))
        assert (Mp - M) / 1e-6 == pytest.approx(H[j], rel=1e-4)
    assert noise_update(2e-5, 0.1, 1) == pytest.approx(0.01)
    P = 15 * np.eye(3)
    th2, P2, hph = ekf_update(theta, P, H, 0.05, 1e-4, 1.0)
    K = P @ H / (H @ P @ H + 1e-4)
    assert np.allclose(th2, theta + K * 0.05)
    assert np.allclose(P2, P - np.outer(K, H) @ P) and np.allclose(P2, P2.T)
    assert eta_bound(H, P, 1e-4) == pytest.approx(2 + 2e-4 / (H @ H * 15))
    assert eta_bound(np.zeros(3), P, 1e-4) == math.inf
    assert stability_margin(theta, zz, 1) == pytest.approx(abs(2 * ds * 0.5))


_CFGS = {
    "m1n1": [NNASConfig(), NNASConfig(Q=TRACKING_Q), NNASConfig(theta0=[1.0, -0.5, 0.7], P0=3.0, eta=1.5)],
    "m2n1": [NNASConfig(m=2, n=1, Q=tracking_q(2, 1)), NNASConfig(m=2, n=1, theta0=[1.0, 0.3, -0.2, 0.5])],
    "m1n3": [NNASConfig(m=1, n=3, Q=tracking_q(1, 3)), NNASConfig(m=1, n=3, eta=0.7, P0=5.0)],
    "mixed": [NNASConfig(), NNASConfig(m=3, n=2, Q=tracking_q(3, 2)), NNASConfig(m=2, n=2)],
}


def _residuals(n, nc, seed):
    rng = np.random.default_rng(seed)
    r = np.cumsum(rng.standard_normal((n, nc)) * 0.01, axis=0) + 0.01 * rng.standard_normal((n, nc))
    r[100, min(1, nc - 1)] = np.nan
    r[200, 0] = np.inf
    return r


@pytest.mark.parametrize("case", sorted(_CFGS))
def test_kernels_equal_the_naive_reference(case):
    """M and e to 1e-12 at every step, the margin to 1e-10, the η bound to 1e-8 (closed-form λmax for 3×3 against
    eigvalsh), held samples where the reference holds them, for several (m, n); θ and P after 1300
    recursive steps to 1e-10 (the kernels sum in another order than numpy's matrix products, and
    the last-bit differences grow through the recursion to a few 1e-12). 1300 steps: beyond them the
    m=3, n=2 network of the "mixed" bank turns locally unstable on this residual, and the reference
    itself, with θ perturbed by one part in 1e15, then differs from itself by 1e-10 within 30 steps."""
    cfgs = _CFGS[case]
    r = _residuals(1300, len(cfgs), 7)
    bank = NNASBank(cfgs)
    refs = [NaiveNNAS(c) for c in cfgs]
    for k in range(r.shape[0]):
        s = bank.step(r[k])
        for i, ref in enumerate(refs):
            out = ref.step(float(r[k, i]))
            if out is None:
                assert not s.valid[i] and math.isnan(s.innovation[i]), (k, i)
                assert s.estimate[i] == pytest.approx(ref.M, rel=1e-12, abs=1e-12), (k, i)
                continue
            M, e, margin, bound = out
            assert s.valid[i]
            assert s.estimate[i] == pytest.approx(M, rel=1e-12, abs=1e-12), (k, i)
            assert s.innovation[i] == pytest.approx(e, rel=1e-12, abs=1e-12), (k, i)
            assert s.margin[i] == pytest.approx(margin, rel=1e-10, abs=1e-12), (k, i)
            assert s.eta_bound[i] == pytest.approx(bound, rel=1e-8), (k, i)
    for i, ref in enumerate(refs):
        assert np.allclose(bank.theta[i], ref.theta, rtol=1e-10, atol=1e-10)
        assert np.allclose(bank.P[i], ref.P, rtol=1e-10, atol=1e-10)
        assert bank.R[i] == pytest.approx(ref.R, rel=1e-12)
    assert bank.rejected == tuple(int(np.sum(~np.isfinite(r[:, i]))) for i in range(len(cfgs)))


@pytest.mark.parametrize("case", sorted(_CFGS))
def test_compiled_and_uncompiled_kernels_are_bit_identical(case):
    cfgs = _CFGS[case]
    r = _residuals(600, len(cfgs), 3)
    a, b = NNASBank(cfgs), NNASBank(cfgs, engine="python")
    ra, rb = a.run(r), b.run(r)
    for key in ra:
        assert np.array_equal(ra[key], rb[key], equal_nan=True), key
    assert np.array_equal(a.state_buffer, b.state_buffer, equal_nan=True)
    for k in range(50):
        assert a.step_estimates(r[k]) == b.step_estimates(r[k])
    assert np.array_equal(a.state_buffer, b.state_buffer, equal_nan=True)
    with pytest.raises(ValueError, match="engine"):
        NNASBank(cfgs, engine="fast")


def test_deterministic_and_snapshot_restore_reproduces_exactly():
    rng = np.random.default_rng(11)
    r = 0.3 + 0.01 * rng.standard_normal((800, 2))
    cfgs = [NNASConfig(Q=TRACKING_Q), NNASConfig(m=3, n=1, Q=tracking_q(3, 1))]
    full = NNASBank(cfgs).run(r)
    again = NNASBank(cfgs).run(r)
    for k in full:
        assert np.array_equal(full[k], again[k], equal_nan=True)
    bank = NNASBank(cfgs)
    bank.run(r[:400])
    snap = bank.snapshot()
    tail1 = bank.run(r[400:])
    bank.restore(snap)
    tail2 = bank.run(r[400:])
    for k in full:
        assert np.array_equal(tail1[k], full[k][400:], equal_nan=True)
        assert np.array_equal(tail2[k], full[k][400:], equal_nan=True)
    bank.reset()
    assert np.array_equal(bank.run(r)["estimate"], full["estimate"])


@pytest.mark.parametrize("kw", [dict(m=0), dict(n=1.5), dict(theta0=[1, 2]), dict(P0=-1.0), dict(R0=0.0),
                                dict(eta=float("nan")), dict(Q=-1.0), dict(Q=[1, 2]), dict(nonfinite="x"),
                                dict(P0=[[1, 2, 0], [0, 1, 0], [0, 0, 1]])])
def test_bad_config_gives_clear_error(kw):
    with pytest.raises(ValueError, match="NNASConfig"):
        NNASConfig(**kw)


def test_bank_input_errors():
    with pytest.raises(ValueError, match="expected 2 residuals"):
        NNASBank([NNASConfig()] * 2).step([0.0])
    with pytest.raises(ValueError):
        NNASBank([])
    b1, b3 = NNASBank([NNASConfig()]), NNASBank([NNASConfig(m=3)])
    with pytest.raises(ValueError, match="restore"):
        b1.restore(b3.snapshot())


def _seed_transcription(r, theta0, P0, R0, eta, m, n):
    """Direct transcription of seed eqs. (3.4)-(3.6), (3.10)-(3.12), (3.22), with e = r - M."""
    theta = np.array(theta0, dtype=float)
    P = P0 * np.eye(1 + m + n)
    R = R0
    Mh, eh = [0.0] * m, [0.0] * n           # M(k-1..k-m), e(k-1..k-n)
    out = []
    for k, rk in enumerate(r, start=1):
        W, V = theta[0], theta[1:]
        Z = sum(V[j] * Mh[j] for j in range(m)) + sum(V[m + j] * eh[j] for j in range(n))   # (3.6)
        sig = (1 - math.exp(-Z)) / (1 + math.exp(-Z))                                         # (3.4)
        M = W * sig                                                                            # (3.5)
        e = rk - M
        dsig = 0.5 * (1 - sig ** 2)
        H = np.array([sig] + [W * Mh[j] * dsig for j in range(m)] + [W * eh[j] * dsig for j in range(n)])  # (3.12)
        R = R + (e * e - R) / k                                                                # (3.11)
        K = P @ H * (1.0 / (H @ P @ H + R))                                                    # (3.10)
        theta = theta + eta * K * e
        P = P - np.outer(K, H) @ P
        Mh, eh = [M] + Mh[:-1], [e] + eh[:-1]
        W, V = theta[0], theta[1:]
        Zn = sum(V[j] * Mh[j] for j in range(m)) + sum(V[m + j] * eh[j] for j in range(n))
        out.append(W * (1 - math.exp(-Zn)) / (1 + math.exp(-Zn)))                              # (3.22)
    return np.array(out), theta, P


@pytest.mark.parametrize("mn", [(1, 1), (3, 1)])
def test_q0_is_exactly_the_seed_recursion(mn):
    """With Q = 0 (and the floor inactive) the bank is the seed's printed recursion."""
    m, n = mn
    rng = np.random.default_rng(21)
    t = np.arange(0, 6, DT)
    r = np.where(t > 1.0, 0.4, 0.0) + 0.01 * rng.standard_normal(t.size)
    th0 = [2.0] * (1 + m + n)
    ref, th_ref, P_ref = _seed_transcription(r, th0, 15.0, 2e-5, 1.0, m, n)
    bank = NNASBank([NNASConfig(m=m, n=n, theta0=th0, P0=15.0, R0=2e-5, eta=1.0, Q=0.0, r_floor=1e-300)])
    got = bank.run(r[:, None])["estimate"][:, 0]
    assert np.allclose(got, ref, rtol=1e-9, atol=1e-12)
    assert np.allclose(bank.theta[0], th_ref, rtol=1e-9) and np.allclose(bank.P[0], P_ref, rtol=1e-7, atol=1e-12)


def test_reset_channel_restarts_only_that_channel():
    cfgs = [NNASConfig(), NNASConfig(m=3, n=1)]
    bank = NNASBank(cfgs)
    for _ in range(200):
        bank.step([0.3, -0.2])
    before = bank.estimate.copy()
    bank.reset_channel(1)
    fresh = NNASBank(cfgs)
    assert bank.estimate[0] == before[0] and bank.estimate[1] == fresh.estimate[1]
    assert np.array_equal(bank.theta[1], fresh.theta[1]) and np.array_equal(bank.P[1], fresh.P[1])
    with pytest.raises(ValueError, match="reset_channel"):
        bank.reset_channel(2)


def test_step_estimates_is_step_without_diagnostics_bit_identical():
    rng = np.random.default_rng(11)
    n = 2000
    r = np.cumsum(rng.standard_normal((n, 4)) * 0.01, axis=0) + 0.01 * rng.standard_normal((n, 4))
    r[50, 0] = np.nan
    r[70, 3] = np.inf
    cfgs = [NNASConfig(), NNASConfig(Q=TRACKING_Q), NNASConfig(theta0=[1.0, -0.5, 0.7], P0=3.0, eta=1.5),
            NNASConfig(m=2, n=1, Q=tracking_q(2, 1))]  # a bank of mixed (m, n)
    ref, fast = NNASBank(cfgs), NNASBank(cfgs)
    for k in range(n):
        a = ref.step(r[k]).estimate
        b = fast.step_estimates(r[k].tolist() if k % 2 else r[k])  # list or ndarray input
        assert isinstance(b, list) and np.array_equal(a, np.array(b)), k
    assert all(np.array_equal(x, y) for x, y in zip(ref.theta + ref.P, fast.theta + fast.P))
    assert np.array_equal(ref.R, fast.R) and ref.rejected == fast.rejected == (1, 0, 0, 1)
    with pytest.raises(ValueError, match="expected 4"):
        fast.step_estimates([0.0])
    strict = NNASBank([NNASConfig(nonfinite="raise")])
    with pytest.raises(ValueError, match="non-finite"):
        strict.step_estimates([math.nan])
