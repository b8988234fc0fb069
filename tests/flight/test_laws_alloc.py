"""Unit tests of the control-law maths, the allocator, the filters and the guidance (no JSBSim)."""

import math

import numpy as np
import pytest

import naive_control as laws
from aftc_flight.controllers.allocation import AllocatorConfig
from naive_control import NaiveAllocator as Allocator, redistributed_pinv
from naive_control import rbf_features, weight_update
from aftc_flight.controllers.filters import ActuatorModel, IIR, lag_coeffs, lowpass2_coeffs
from aftc_flight.flight.guidance import prefilter

DEG = math.pi / 180


@pytest.mark.parametrize("alpha,beta", [(0.05, 0.0), (0.3, -0.2), (-0.1, 0.4), (1.2, 0.7)])
def test_g_out_inverse(alpha, beta):
    g = laws.g_out_matrix(alpha, beta)
    gi = laws.g_out_inverse(alpha, beta)
    np.testing.assert_allclose(g @ gi, np.eye(3), atol=1e-12)
    assert np.linalg.det(g) == pytest.approx(1.0 / math.cos(beta))


def test_g_out_matches_wind_axis_kinematics():
    # mu_dot for a pure stability-axis roll p_s = p cos a + r sin a at beta = 0 is p_s
    a = 0.2
    g = laws.g_out_matrix(a, 0.0)
    p, r = math.cos(a), math.sin(a)  # unit stability-axis roll rate, no yaw about the wind axis
    xdot = g @ np.array([p, 0.0, r])
    np.testing.assert_allclose(xdot, [0.0, 0.0, 1.0], atol=1e-12)


def test_outer_f_level_flight_balance():
    # level, wings-level, lift = weight - thrust sin(alpha): alpha_dot has no f term
    m, v, a = 21.0, 41.0, 0.05
    thrust = 20.0
    lift = m * laws.G0_MPS2 - thrust * math.sin(a)
    f = laws.outer_f_terms(a, 0.0, 0.0, 0.0, v, lift, 0.0, thrust, m)
    np.testing.assert_allclose(f, 0.0, atol=1e-12)
    # banked at mu: gravity enters beta_dot with cos(gamma) sin(mu) (the seed prints sin(gamma))
    f2 = laws.outer_f_terms(a, 0.0, 0.3, 0.0, v, lift, 0.0, thrust, m)
    assert f2[0] == pytest.approx(laws.G0_MPS2 * math.sin(0.3) / v)


def test_ndi_inverts_affine_rate_model():
    rng = np.random.default_rng(0)
    b = rng.normal(size=(3, 5)) * 50
    t = np.array([[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, 1, 0], [0, 0, 1]], float)
    f = rng.normal(size=3)
    wd = laws.inner_desired_accel(np.array([0.2, 0.1, 0.0]), np.zeros(3), np.array([10.0, 10, 10]))
    nu = laws.inner_ndi_virtual(wd, f)
    cfg = AllocatorConfig(("a", "b", "c", "d", "e"), t, -np.full(5, 2.0), np.full(5, 2.0), np.ones(5))
    u, v = Allocator(cfg).allocate(b, nu)
    np.testing.assert_allclose(f + b @ u, wd, atol=1e-9)  # closed loop gets exactly omega_dot_d
    np.testing.assert_allclose(u, t @ v, atol=1e-12)


def test_redistributed_pinv_respects_limits_and_redistributes():
    b = np.array([[1.0, 1.0, 0.0], [0.0, 0.0, 1.0]])
    lo, hi = -np.ones(3) * 0.5, np.ones(3) * 0.5
    u, ach = redistributed_pinv(b, np.array([0.8, 0.2]), lo, hi, np.array([1.0, 0.25, 1.0]))
    assert np.all(u <= hi + 1e-12) and np.all(u >= lo - 1e-12)
    np.testing.assert_allclose(ach, [0.8, 0.2], atol=1e-12)  # first surface saturates, second takes over
    assert u[0] == pytest.approx(0.5)
    # unattainable demand: stays at the limits
    u2, ach2 = redistributed_pinv(b, np.array([5.0, 0.0]), lo, hi, np.ones(3))
    np.testing.assert_allclose(u2[:2], [0.5, 0.5])


def test_failed_surface_held_and_others_take_over():
    b = np.array([[-40.0, 40.0, -10.0, 10.0, 2.0],
                  [1.0, 1.0, -30.0, -30.0, 0.0],
                  [-3.0, 3.0, -1.0, 1.0, -20.0]])
    t = np.array([[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, 1, 0], [0, 0, 1]], float)
    lim = np.full(5, 25 * DEG)
    alloc = Allocator(AllocatorConfig(("al", "ar", "sl", "sr", "r"), t, -lim, lim, np.ones(5)))
    nu = np.array([-3.0, 0.5, 0.2])
    stuck = 5 * DEG
    alloc.declare_failed("ar", stuck)
    u, _ = alloc.allocate(b, nu)
    assert u[1] == pytest.approx(stuck)
    assert np.all(np.abs(u) <= lim + 1e-12)
    np.testing.assert_allclose((b @ u)[:2], nu[:2], rtol=0.05)  # roll and pitch kept (λ costs a few %)
    # the rudder fails: yaw is given up rather than bought with large aileron deflections
    alloc.reset()
    alloc.declare_failed("r", 10 * DEG)
    u2, _ = alloc.allocate(b, np.array([-3.0, 0.5, 0.2]))
    assert u2[4] == pytest.approx(10 * DEG)
    np.testing.assert_allclose((b @ u2)[:2], [-3.0, 0.5], rtol=0.08)
    assert np.max(np.abs(u2[:4])) < 10 * DEG
    with pytest.raises(ValueError, match="unknown surface"):
        alloc.declare_failed("nope")
    # re-admission: back to the ganged allocation of a fresh allocator, bit for bit
    alloc.reset()
    alloc.declare_failed("ar", stuck, command_rad=0.0)
    alloc.readmit("ar")
    assert not alloc.reconfigured
    fresh = Allocator(alloc.config)
    np.testing.assert_array_equal(alloc.allocate(b, nu)[0], fresh.allocate(b, nu)[0])


def test_rudder_at_its_stop_drives_the_other_to_the_opposite_stop():
    """Re-ganged allocation past a limit (left rudder hardover at +30°): the right rudder goes to its
    -30° stop (cancelling the hardover's yaw and roll), ailerons and stabilators keep roll and pitch
    exactly, and only the yaw the surfaces cannot give is lost. Before the redistribution the
    regularised fallback left the right rudder near -4° and the aircraft yawing away (β 10.8°)."""
    # B of the YF-22 onboard model at the 41 m/s trim (rad/s² per rad), surfaces as in the aircraft
    b = np.array([[67.69, -67.69, 26.86, -26.86, 22.3, 22.3],
                  [0.0, 0.0, -59.24, -59.24, 0.0, 0.0],
                  [4.17, -4.17, 0.0, 0.0, -16.2, -16.2]])
    t = np.array([[-1, 0, 0], [1, 0, 0], [0, 1, 0], [0, 1, 0], [0, 0, 1], [0, 0, 1]], float)
    lim = np.array([25, 25, 25, 25, 30, 30]) * DEG
    alloc = Allocator(AllocatorConfig(("al", "ar", "sl", "sr", "rl", "rr"), t, -lim, lim, np.ones(6)))
    alloc.declare_failed("rl", 30 * DEG)
    nu = np.array([1.0, -2.0, 3.0])  # a yaw demand on top of cancelling the hardover
    u, ch = alloc.allocate(b, nu)
    assert u[4] == pytest.approx(30 * DEG)
    assert u[5] == pytest.approx(-30 * DEG, abs=1e-12)  # the other rudder at its opposite stop
    assert np.all(np.abs(u) <= lim + 1e-12)
    ach = b @ u
    # roll and pitch met to a few percent (the least squares weighs yaw 0.1: the ailerons give a
    # little of the missing yaw at a small roll cost)
    np.testing.assert_allclose(ach[:2], nu[:2], atol=0.05)
    assert abs(ach[2] - nu[2]) > 2.0  # the yaw demand is not attainable with both rudders at a stop
    assert ch[2] == pytest.approx(-15 * DEG)  # channel units: the one rudder left moves 2 δr
    # an attainable demand is met exactly, without touching a limit (the unconstrained solve)
    u2, _ = alloc.allocate(b, np.array([1.0, -2.0, -7.0]))
    np.testing.assert_allclose(b @ u2, [1.0, -2.0, -7.0], atol=1e-9)
    assert abs(u2[5]) < 30 * DEG


def test_lowpass_and_lag_dc_gain_and_steady_reset():
    for b, a in (lowpass2_coeffs(40.0, 0.7, 1 / 120), lag_coeffs(0.0424, 1 / 120)):
        assert b.sum() / a.sum() == pytest.approx(1.0)
        f = IIR(b, a, 2, np.array([1.0, -2.0]))
        for _ in range(5):
            y = f.step(np.array([1.0, -2.0]))
        np.testing.assert_allclose(y, [1.0, -2.0], atol=1e-12)
    with pytest.raises(ValueError):
        lowpass2_coeffs(500.0, 0.7, 1 / 120)


def test_actuator_model_delay_and_lag():
    dt = 1 / 120
    act = ActuatorModel(0.0424, 0.02, dt, 1, np.array([-1.0]), np.array([1.0]))
    out = [float(act.step(np.array([0.5]))[0]) for _ in range(200)]
    assert out[0] == 0.0 and out[1] == 0.0  # two frames of delay at 120 Hz
    assert out[2] > 0.0
    # after one time constant past the delay ≈ 63 % (Tustin, 120 Hz: within 3 %)
    k = 2 + int(round(0.0424 / dt))
    assert out[k] / 0.5 == pytest.approx(1 - math.exp(-1), abs=0.05)
    assert out[-1] == pytest.approx(0.5, abs=1e-6)


def test_prefilter_tracks_and_derivative_consistent():
    dt = 1 / 120
    x = np.where(np.arange(1200) * dt > 1.0, 0.3, 0.0)
    xc, xd = prefilter(x, dt)
    assert xc[-1] == pytest.approx(0.3, abs=1e-4)
    np.testing.assert_allclose(np.diff(xc) / dt, 0.5 * (xd[1:] + xd[:-1]), atol=2e-3)
    assert np.max(xc) <= 0.3 + 1e-9  # critically damped: no overshoot


def test_adaptive_weights_learn_a_constant_disturbance():
    # scalar rate loop e_dot = -K e + d - d_hat; the law must drive e to ~0
    dt, k, d = 0.005, 10.0, np.array([2.0, -1.0, 0.5])
    w = np.zeros((3, 6))
    e = np.zeros(3)
    c = np.linspace(-0.5, 0.5, 5)
    for _ in range(4000):
        phi = rbf_features(e, c, 0.2)
        dh = np.sum(w * phi, axis=1)
        e = e + dt * (-k * e + d - dh)
        w = weight_update(w, phi, e, 50.0, 0.0, True, dt, 100.0)
    assert np.all(np.abs(e) < 0.02)


def test_false_alarm_rule_looks_back_two_seconds():
    from aftc_flight.flight.metrics import flight_metrics

    dt = 0.01
    t = np.arange(0, 20, dt)
    z = np.zeros_like(t)

    def count(fault, alarm_at):
        a = (t >= alarm_at) & (t < alarm_at + 0.5)
        sig = {"beta_cmd_deg": z, "true_beta_deg": z, "alpha_cmd_deg": z, "true_alpha_deg": z,
               "mu_cmd_deg": z, "true_mu_deg": z, "fault_true_rudder_deg": fault,
               "fault_est_rudder_deg": z, "alarm_rudder": a.astype(float)}
        return flight_metrics(t, sig, ("rudder",), {"rudder": 1.5}, dt)["false_alarms"]["count"]

    assert count(z, 5.0) == 1  # no fault at all
    passing = np.where((t > 3.0) & (t < 4.0), 2.0, 0.0)  # a deflection-proportional fault through zero
    assert count(passing, 5.0) == 0  # 1 s after the fault was large: not false
    assert count(passing, 7.0) == 1  # 3 s after: false
