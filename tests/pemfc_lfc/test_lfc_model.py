"""Two-area LFC model and designs (seed 6.1-6.23, PLANT_DATA.md)."""

import numpy as np
import pytest

from pemfc_lfc.lfc_model import (
    AREA1,
    LFCDesign,
    controllable_basis,
    discretize,
    lfc_matrices,
    lqr_gain,
    observer_gain,
    uncontrollable_zero_modes,
)


def test_open_loop_eigenvalues_match_plant_data():
    A, _, _, _ = lfc_matrices()
    ev = np.linalg.eigvals(A)
    expected = [0, 0, 0, -5.880, -4.317, -0.533 + 1.800j, -0.533 - 1.800j, -0.355 + 1.672j, -0.355 - 1.672j, -0.199]
    for e in expected:
        assert np.min(np.abs(ev - e)) < 2e-3, e


def test_area_block_entries():
    A, B, _, D = lfc_matrices()
    assert A[0, 0] == pytest.approx(-AREA1.damping_d_pu / 10.0)  # J = 2H = 10
    assert A[2, 0] == pytest.approx(-1.0 / (0.05 * 0.2))
    assert A[3, 0] == 2.0 and A[3, 5] == -2.0 and A[8, 0] == -2.0
    assert A[4, 0] == 20.6 and A[9, 5] == 16.9
    assert B[2, 0] == pytest.approx(5.0) and B[7, 1] == pytest.approx(1.0 / 0.3)
    assert D[0, 0] == pytest.approx(-0.1) and D[5, 1] == pytest.approx(-0.125)


def test_two_conserved_uncontrollable_quantities():
    A, B, _, _ = lfc_matrices()
    W = uncontrollable_zero_modes(A, B)
    assert W.shape == (10, 2)
    # the tie-line sum and dPpf1 - T12 (e1/b1 - e2/b2) lie in span(W)
    s = np.zeros(10); s[3] = 1; s[8] = 1
    c = np.zeros(10); c[3] = 1; c[4] = -2.0 / 20.6; c[9] = 2.0 / 16.9
    for v in (s, c):
        v = v / np.linalg.norm(v)
        assert np.linalg.norm(v - W @ (W.T @ v)) < 1e-9
    assert controllable_basis(A, B).shape == (10, 8)


def test_lqr_solves_riccati_on_reduced_realization_and_stabilizes():
    A, B, _, _ = lfc_matrices()
    Q, R = np.eye(10), np.eye(2)
    K, P = lqr_gain(A, B, Q, R)
    V = controllable_basis(A, B)
    Ar, Br, Qr = V.T @ A @ V, V.T @ B, V.T @ Q @ V
    res = P @ Ar + Ar.T @ P + Qr - P @ Br @ np.linalg.solve(R, Br.T) @ P  # (6.23) with its P
    assert np.max(np.abs(res)) < 1e-8
    assert np.max(np.linalg.eigvals(Ar - Br @ K @ V).real) < -0.5
    # no feedback on the conserved directions
    assert np.max(np.abs(K @ uncontrollable_zero_modes(A, B))) < 1e-10
    # the 10-state closed loop: the two conserved modes stay at 0, all others stable
    ev = np.sort(np.linalg.eigvals(A - B @ K).real)
    assert np.all(ev[:-2] < -0.5) and np.all(np.abs(ev[-2:]) < 1e-8)
    # why the design is on the reduced realization: the 10-state pair (A, B) is not stabilizable,
    # so no feedback whatever stabilizes it (PBH test at the uncontrollable eigenvalue s = 0). This is a
    # property of the model, not of a library: SciPy < 1.17 raised for the 10-state Riccati equation,
    # SciPy 1.17 returns a matrix; either way no gain can move the conserved modes off s = 0.
    W = uncontrollable_zero_modes(A, B)
    assert W.shape[1] == 2
    assert np.max(np.abs(W.T @ A)) < 1e-10 and np.max(np.abs(W.T @ B)) < 1e-10
    assert np.linalg.matrix_rank(np.hstack([A, B]), tol=1e-9) == 8  # rank [A - 0 I, B] < 10
    rng = np.random.default_rng(0)
    for _ in range(5):  # any gain leaves the two modes at s = 0: w^T (A - B K) = 0
        Kany = rng.standard_normal((2, 10))
        ev_any = np.linalg.eigvals(A - B @ Kany)
        assert np.sum(np.abs(ev_any) < 1e-8) >= 2


def test_observer_poles_placed():
    d = LFCDesign()
    A, _, C, L = d.observer()
    ev = np.sort(np.linalg.eigvals(A - L @ C).real)
    assert np.allclose(ev, np.sort(d.observer_poles), atol=1e-6)
    assert np.allclose(observer_gain(A, C, np.array(d.observer_poles)), L)


def test_exact_discretization_matches_fine_rk4():
    A, B, _, _ = lfc_matrices()
    K, _ = LFCDesign().gains()
    dt = 0.01
    phi, gam = discretize(A, B, dt)
    rng = np.random.default_rng(0)
    x = rng.standard_normal(10)
    u = rng.standard_normal(2)
    h = dt / 200
    z = x.copy()
    f = lambda z: A @ z + B @ u  # noqa: E731
    for _ in range(200):
        k1 = f(z); k2 = f(z + h / 2 * k1); k3 = f(z + h / 2 * k2); k4 = f(z + h * k3)
        z = z + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    assert np.allclose(phi @ x + gam @ u, z, atol=1e-12)
    del K
