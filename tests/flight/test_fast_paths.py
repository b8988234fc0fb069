"""The per-step fast paths (plain floats) give the same numbers as the vectorised reference forms."""

from __future__ import annotations

import math

import numpy as np
import pytest

from aftc_flight.controllers.filters import IIR, ActuatorModel, Delay, clip_float, lag_coeffs


class _VectorActuator:
    """The vectorised reference of ActuatorModel (lag → rate limit → delay → clip, numpy ufuncs)."""

    def __init__(self, tau_s, delay_s, dt_s, n, u_min, u_max, u0, rate_radps):
        self.delay = Delay(int(round(delay_s / dt_s)), n, u0)
        b, a = lag_coeffs(tau_s, dt_s)
        self.lag = IIR(b, a, n, u0)
        self.u_min, self.u_max = np.asarray(u_min, float), np.asarray(u_max, float)
        self.max_step = None if rate_radps is None else float(rate_radps) * dt_s
        self._prev = np.asarray(u0, float).copy()

    def step(self, u):
        y = self.lag.step(np.asarray(u, dtype=float))
        if self.max_step is not None:
            y = np.minimum(np.maximum(y, self._prev - self.max_step), self._prev + self.max_step)
            self._prev = y
        return np.minimum(np.maximum(self.delay.step(y), self.u_min), self.u_max)


@pytest.mark.parametrize("delay_s, rate", [(0.02, 250 * math.pi / 180), (0.0, None), (0.05, 1.0)])
def test_actuator_model_equals_vectorised_form_bit_for_bit(delay_s, rate):
    rng = np.random.default_rng(4)
    n, dt = 6, 1 / 120
    lim = np.full(n, 0.4)
    u0 = rng.uniform(-0.3, 0.3, n)
    fast = ActuatorModel(0.0424, delay_s, dt, n, -lim, lim, u0, rate)
    ref = _VectorActuator(0.0424, delay_s, dt, n, -lim, lim, u0, rate)
    for k in range(600):
        u = rng.normal(0.0, 0.5, n) if k % 50 < 40 else np.full(n, 2.0)
        if k == 555:
            u[2] = np.nan
        a, b = fast.step(u), ref.step(u)
        assert np.array_equal(a, b, equal_nan=True), k


def test_clip_float_matches_numpy_including_nan():
    vals = [-2.0, -1.0, 0.0, 0.5, 1.0, 3.0, math.nan, math.inf, -math.inf]
    for y in vals:
        for lo in vals:
            for hi in vals:
                ref = float(np.minimum(np.maximum(y, lo), hi))
                got = clip_float(y, lo, hi)
                assert (math.isnan(ref) and math.isnan(got)) or ref == got, (y, lo, hi)


def test_inv3_and_mul3_match_numpy_solve():
    from naive_control import inv3, mul3

    rng = np.random.default_rng(5)
    for _ in range(200):
        a = rng.normal(size=(3, 3)) * rng.uniform(1, 500) + np.diag(rng.uniform(1, 50, 3))
        x = rng.normal(size=3)
        ref = np.linalg.solve(a, x)
        got = np.array(mul3(inv3(a.tolist()), x.tolist()))
        assert np.allclose(got, ref, rtol=1e-10, atol=1e-13 * np.abs(ref).max())
    with pytest.raises(np.linalg.LinAlgError):
        inv3(np.zeros((3, 3)).tolist())
    assert all(math.isnan(v) for v in mul3(inv3(np.full((3, 3), np.nan).tolist()), [1.0, 2.0, 3.0]))


@pytest.mark.parametrize("alpha, beta", [(0.05, 0.0), (0.3, -0.2), (-0.4, 0.6)])
def test_apply_g_out_inverse_equals_the_matrix_form(alpha, beta):
    from naive_control import apply_g_out_inverse, g_out_inverse

    v = np.array([0.3, -1.2, 0.7])
    assert np.allclose(apply_g_out_inverse(alpha, beta, v.tolist()), g_out_inverse(alpha, beta) @ v,
                       rtol=1e-14, atol=1e-15)


def test_onboard_model_float_path_equals_the_matrix_form():
    from aftc_flight.airframe.data import SURFACES
    from aftc_flight.airframe.onboard import OnboardModel, rigid_body_rates, state_vector

    om = OnboardModel(model_error={"control_effectiveness": 1.2, "damping": 0.8})
    d = om.data
    rng = np.random.default_rng(6)
    for _ in range(50):
        vt, al, be = rng.uniform(30, 60), rng.uniform(-0.1, 0.3), rng.uniform(-0.2, 0.2)
        w = rng.normal(0.0, 0.5, 3)
        qbar = 0.5 * 1.2 * vt ** 2
        surf = rng.uniform(-0.3, 0.3, len(SURFACES))
        x = state_vector(vt, al, be, w, d.span_m, d.chord_m)
        m0 = qbar * (om._dm_dx @ x)
        f_ref = rigid_body_rates(om.inertia_kgm2, w, m0)
        assert np.allclose(om.inner(vt, al, be, w, qbar).f_radps2, f_ref, rtol=1e-12, atol=1e-12)
        lift, _, side = om.forces_wind_n(vt, al, be, w, qbar, surf)  # array form of the forces
        phi, th = rng.uniform(-0.5, 0.5), rng.uniform(-0.2, 0.3)
        out = om.outer(vt, al, be, phi, th, w, qbar, surf, 0.5)
        gamma, mu = out.gamma_rad, out.mu_rad
        t, m, g0 = om.thrust_n(0.5), om.mass_kg, 9.80665
        ay = (side - t * math.cos(al) * math.sin(be)) / m + g0 * math.cos(gamma) * math.sin(mu)
        az = (-lift - t * math.sin(al)) / m + g0 * math.cos(gamma) * math.cos(mu)
        ref = [ay / vt, az / (vt * math.cos(be)),
               -math.tan(be) * az / vt + math.tan(gamma) * (math.cos(mu) * ay - math.sin(mu) * az) / vt]
        assert np.allclose(out.f_out, ref, rtol=1e-12, atol=1e-14)
        assert om.f_out(vt, al, be, phi, th, w, qbar, surf, 0.5) == out.f_out.tolist()


def test_wind_angles_float_form_equals_the_matrix_product():
    from aftc_flight.airframe.kinematics import body_from_ned, wind_angles, wind_from_body

    rng = np.random.default_rng(7)
    for _ in range(300):
        a, b, f, t, p = rng.uniform(-0.6, 0.6), rng.uniform(-0.5, 0.5), rng.uniform(-3, 3), \
            rng.uniform(-1.4, 1.4), rng.uniform(-3, 3)
        c = wind_from_body(a, b) @ body_from_ned(f, t, p)
        ref = (math.atan2(c[0, 1], c[0, 0]), -math.asin(max(-1.0, min(1.0, c[0, 2]))), math.atan2(c[1, 2], c[2, 2]))
        assert np.allclose(wind_angles(a, b, f, t, p), ref, rtol=0, atol=1e-13)


@pytest.mark.parametrize("order", [1, 2])
def test_iir_bank_equals_vectorised_form_bit_for_bit(order):
    from aftc_flight.controllers.filters import lowpass2_coeffs

    b, a = lag_coeffs(0.05, 1 / 120) if order == 1 else lowpass2_coeffs(40.0, 0.7, 1 / 120)
    rng = np.random.default_rng(8)
    x0 = rng.normal(size=4)
    f = IIR(b, a, 4, x0)
    z = f.z.copy()  # the vectorised reference, from the same steady state
    for _ in range(300):
        x = rng.normal(size=4)
        y_ref = b[0] * x + z[0]
        for i in range(order - 1):
            z[i] = b[i + 1] * x - a[i + 1] * y_ref + z[i + 1]
        z[order - 1] = b[order] * x - a[order] * y_ref
        assert np.array_equal(f.step(x), y_ref)
    assert np.array_equal(f.z, z)


@pytest.mark.parametrize("engine", ["compiled", "python"])
def test_indi_unsaturated_step_equals_redistributed_pinv(engine):
    """The INDI kernel's first pass (an invertible, well-conditioned g_in, nothing saturated) is the
    redistributed pseudo-inverse's answer; it declines only when that pass leaves a limit."""
    from aftc_flight import jit
    from naive_control import redistributed_pinv
    from aftc_flight.controllers.indi_kernel import _unsaturated_step as kern

    step = kern if engine == "compiled" else jit.python(kern)

    rng = np.random.default_rng(9)
    lim = np.array([0.4, 0.3, 0.5])
    hits = 0
    for _ in range(300):
        g = rng.normal(size=(3, 3)) * 20 + np.diag([150.0, -80.0, 30.0])
        v_pref = rng.uniform(-0.3, 0.3, 3)
        nu = g @ v_pref + rng.normal(0, 5, 3)
        ref, _ = redistributed_pinv(g, nu, -lim, lim, np.ones(3), u_pref=v_pref)
        v = np.zeros(3)
        got = v if step(g, np.linalg.inv(g), nu, lim, v_pref, v) else None
        if got is not None:
            hits += 1
            assert np.allclose(got, ref, rtol=1e-10, atol=1e-12)
        else:  # only when the first pass leaves a limit
            assert np.any(np.abs(v_pref + np.linalg.solve(g, nu - g @ v_pref)) > lim - 1e-9)
    assert hits > 100
