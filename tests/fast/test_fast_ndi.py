"""The NDI kernels (aftc_flight.controllers.ndi_kernel, the one implementation) against the slow
references of tests/naive_control.py (NaiveNDI: seed eqs. (4.22)-(4.27)).

Every block on >= 200 seeded random realistic inputs (tolerance ~1e-12), and ndi_step against
NaiveNDI.step over Measured/FlightCommand sequences recorded from real JSBSim runs; the controller class
(NDIController) compiled and uncompiled.
"""

import math
from pathlib import Path

import numpy as np
import pytest

from aftc_flight.airframe.data import GANGED_TO_SURFACES, SURFACES
from aftc_flight.controllers.allocation import Allocator, AllocatorConfig
from aftc_flight.controllers.defaults import FlightGains
from aftc_flight.controllers.filters import ActuatorModel
from aftc_flight.controllers.interface import FlightCommand, Measured
from aftc_flight.controllers.ndi import NDIController
from naive_control import NaiveAllocator, NaiveNDI, alloc_arrays, inner_ndi_virtual, ndi_arrays
from naive_control import inv3 as py_inv3
from naive_control import mul3 as py_mul3
from naive_control import priority_wls as py_priority_wls
from naive_control import redistributed_pinv as py_redistributed_pinv
from aftc_flight.controllers import layout as L
from aftc_flight.controllers import ndi_kernel as K
from aftc_flight.flight.onboard import AirframeOnboard

D2R = math.pi / 180.0
ROOT = Path(__file__).resolve().parents[2]
N = 240  # random samples per block
DT = 1.0 / 120.0


def close(a, b, rtol=1e-12, atol=1e-12):
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    return a.shape == b.shape and bool(np.all(np.abs(a - b) <= atol + rtol * np.abs(b)))


def rand_measured(rng, t_s=0.0, big=False):
    vt = rng.uniform(28.0, 62.0)
    qbar = 0.5 * rng.uniform(1.05, 1.23) * vt * vt
    s = 3.0 if big else 1.0
    return Measured(
        t_s=t_s,
        omega_radps=rng.normal(0.0, 0.4 * s, 3),
        omega_dot_radps2=rng.normal(0.0, 2.0 * s, 3),
        x_out_rad=np.array([rng.normal(0.0, 0.05 * s), rng.uniform(-0.05, 0.25), rng.uniform(-1.2, 1.2)]),
        phi_rad=rng.uniform(-1.2, 1.2), theta_rad=rng.uniform(-0.4, 0.5), psi_rad=rng.uniform(-3, 3),
        gamma_rad=rng.uniform(-0.3, 0.3), vt_mps=vt, alt_m=rng.uniform(100, 1500), qbar_pa=qbar,
        surf_pos_rad=rng.uniform(-0.4, 0.4, 6), throttle=rng.uniform(0.0, 1.0))


def rand_command(rng, ddot=True, big=False):
    s = 4.0 if big else 1.0
    return FlightCommand(
        x_out_cmd_rad=np.array([rng.normal(0, 0.03 * s), rng.uniform(-0.05, 0.25), rng.uniform(-1.2, 1.2)]),
        x_out_cmd_dot_radps=rng.normal(0.0, 0.2 * s, 3),
        vt_cmd_mps=rng.uniform(30.0, 60.0),
        x_out_cmd_ddot_radps2=rng.normal(0.0, 0.5 * s, 3) if ddot else None)


def alloc_config(lim_deg=25.0):
    lo = np.array([-lim_deg, -lim_deg, -lim_deg, -lim_deg, -30.0, -30.0]) * D2R
    return AllocatorConfig(SURFACES, GANGED_TO_SURFACES, lo, -lo, np.ones(6))


MODELS = {"exact": {}, "error": {"control_effectiveness": 0.8, "aero_moments": 1.2, "inertia": 1.1}}


@pytest.fixture(scope="module", params=sorted(MODELS))
def model(request):
    return AirframeOnboard(**MODELS[request.param])


# ------------------------------------------------------------------ onboard model
def test_onboard_inner_and_outer_f_match_reference(model):
    rng = np.random.default_rng(11)
    pm = K.pack_onboard(model)
    f = np.empty(3)
    b = np.empty((3, 6))
    fo = np.empty(3)
    for _ in range(N):
        m = rand_measured(rng)
        meas = K.pack_measured(m)
        K.onboard_inner(pm, meas, f, b)
        f_ref, b_ref = model.inner(m)
        assert close(f, f_ref) and close(b, b_ref)
        K.onboard_outer_f(pm, meas, fo)
        assert close(fo, model.outer_f(m))


def test_model_error_reaches_the_kernel():
    rng = np.random.default_rng(12)
    m = rand_measured(rng)
    meas = K.pack_measured(m)
    b1, b2 = np.empty((3, 6)), np.empty((3, 6))
    f = np.empty(3)
    K.onboard_inner(K.pack_onboard(AirframeOnboard()), meas, f, b1)
    K.onboard_inner(K.pack_onboard(AirframeOnboard(control_effectiveness=0.8)), meas, f, b2)
    assert close(b2, 0.8 * b1, rtol=1e-14)


def test_pack_onboard_rejects_other_models():
    class Fake:
        surfaces = SURFACES
    with pytest.raises(TypeError, match="OnboardModel"):
        K.pack_onboard(Fake())
    with pytest.raises(TypeError, match="NDIController"):
        K.pack_ndi(object())


# ------------------------------------------------------------------ control laws
def make_pair(model, gains=None, alloc=None, trim_thr=0.42):
    ref = NaiveNDI(model, alloc or alloc_config(), DT, gains or FlightGains())
    rng = np.random.default_rng(0)
    ref.reset(rand_measured(rng), np.zeros(6), trim_thr)
    p, s = ndi_arrays(ref)
    return ref, p, s


@pytest.mark.parametrize("gains", [FlightGains(), FlightGains(feedforward=False, outer_integral=False),
                                   FlightGains(outer_integ_max_rad_s=0.01, vt_integ_max_mps_s=0.5)],
                         ids=["default", "seed-literal", "tight-clamps"])
def test_rate_command_accel_demand_throttle_sequence(model, gains):
    rng = np.random.default_rng(21)
    ref, p, s = make_pair(model, gains)
    wc = np.empty(3)
    wd = np.empty(3)
    wd0 = np.empty(3)
    nu = np.empty(3)
    f_in = np.empty(3)
    b = np.empty((3, 6))
    clamped = 0
    for k in range(N):
        m = rand_measured(rng, k * DT, big=(k % 3 == 0))
        cmd = rand_command(rng, ddot=(k % 4 != 0), big=(k % 5 == 0))
        meas, c = K.pack_measured(m), K.pack_command(cmd)
        wc_ref = ref.rate_command(m, cmd)
        K.rate_command(p, s, meas, c, wc)
        assert close(wc, wc_ref), k
        assert close(s[K.S_XI:K.S_XI + 3], ref._x_integ)
        clamped += int(np.any(np.abs(wc_ref) >= ref.gains.rate_cmd_max_radps * (1 - 1e-15)))
        wd_ref = ref.accel_demand(m, wc_ref, cmd)
        K.accel_demand(p, meas, wc, c, True, wd)
        assert close(wd, wd_ref)
        K.accel_demand(p, meas, wc, c, False, wd0)
        assert close(wd0, ref.accel_demand(m, wc_ref))
        f_ref, _ = model.inner(m)
        K.onboard_inner(p, meas, f_in, b)
        K.inner_virtual(wd, f_in, nu)
        assert close(nu, inner_ndi_virtual(wd_ref, f_ref))
        thr = K.throttle(p, s, meas, c)
        assert close(thr, ref.throttle(m, cmd))
        assert close(s[K.S_VT_INTEG], ref._vt_integ)
    assert clamped > 10  # the rate-command limits were exercised


def test_throttle_nan_follows_python_min_max(model):
    ref, p, s = make_pair(model)
    rng = np.random.default_rng(3)
    m = rand_measured(rng)
    bad = Measured(**{**m.__dict__, "vt_mps": math.nan})
    cmd = rand_command(rng)
    assert K.throttle(p, s, K.pack_measured(bad), K.pack_command(cmd)) == ref.throttle(bad, cmd)
    assert s[K.S_VT_INTEG] == ref._vt_integ


# ------------------------------------------------------------------ 3x3 helpers and allocation
def test_inv3_mul3():
    rng = np.random.default_rng(31)
    out = np.empty((3, 3))
    y = np.empty(3)
    for _ in range(N):
        a = rng.normal(0, 50.0, (3, 3))
        v = rng.normal(0, 10.0, 3)
        assert K.inv3(a, out)
        ref = np.array(py_inv3(a.tolist()))
        assert close(out, ref)
        K.mul3(out, v, y)
        assert close(y, py_mul3(ref.tolist(), v.tolist()))
    assert not K.inv3(np.zeros((3, 3)), out)


def rand_b(rng, model):
    m = rand_measured(rng)
    return model.inner(m)[1], m


def test_ganged_virtual_and_to_surfaces(model):
    rng = np.random.default_rng(41)
    alloc = NaiveAllocator(alloc_config())
    pa, _ = alloc_arrays(alloc)
    v = np.empty(3)
    vi = np.empty(3)
    u = np.empty(6)
    gin = np.empty((3, 3))
    ginv = np.empty((3, 3))
    saturated = 0
    for k in range(N):
        b, _ = rand_b(rng, model)
        nu = rng.normal(0.0, 40.0 if k % 2 else 5.0, 3)  # every other one saturates some channel
        v_ref = alloc.ganged_virtual(b, nu)
        K.ganged_virtual(pa, b, nu, ginv, False, v)
        assert close(v, v_ref), k
        K.ganged_gin(pa, b, gin)
        assert close(gin, b @ alloc.ganging)
        assert K.inv3(gin, ginv)
        K.ganged_virtual(pa, b, nu, ginv, True, vi)
        assert close(vi, alloc.ganged_virtual(b, nu, py_inv3((b @ alloc.ganging).tolist())))
        saturated += int(np.any(np.abs(v_ref) >= alloc._ch_lim * (1 - 1e-12)))
        K.to_surfaces(pa, v * 1.3, u)
        assert close(u, alloc.to_surfaces((v * 1.3).tolist()))
    assert saturated > 60


def test_solvers_match_reference():
    rng = np.random.default_rng(51)
    u = np.empty(6)
    for k in range(N):
        b = rng.normal(0.0, 60.0, (3, 6))
        nu = rng.normal(0.0, 30.0, 3)
        lo, hi = -rng.uniform(0.1, 0.5, 6), rng.uniform(0.1, 0.5, 6)
        w_inv = rng.uniform(0.2, 2.0, 6)
        w_inv[k % 6] = 0.0
        pref = rng.uniform(-0.1, 0.1, 6)
        ref, _ = py_redistributed_pinv(b, nu, lo, hi, w_inv, pref)
        K.redistributed_pinv(b, nu, lo, hi, w_inv, pref, u)
        assert close(u, ref, atol=1e-11), k
        free = w_inv > 0
        ref = py_priority_wls(b, nu, lo, hi, np.array([1.0, 1.0, 0.1]), 25.0, free, pref)
        K.priority_wls(b, nu, lo, hi, np.array([1.0, 1.0, 0.1]), 25.0, free, pref, u)
        assert close(u, ref, atol=1e-11), k


def test_small_linear_algebra_matches_numpy():
    """pinv_psd / lstsq_min_norm vs numpy's SVD-based pinv / lstsq, full-rank and rank-deficient;
    the error bound is a few eps x the condition number (both are backward stable)."""
    from aftc_flight.controllers import alloc_kernel as A
    rng = np.random.default_rng(55)
    eps = np.finfo(float).eps
    for k in range(N):
        b = rng.normal(0.0, 60.0, (3, 1 + k % 6))  # 1 or 2 columns: rank-deficient B W B^T
        w = rng.uniform(0.2, 2.0, b.shape[1])
        g = (b * w) @ b.T
        sv = np.linalg.svd(g, compute_uv=False)
        sv = sv[sv > 1e-9 * sv[0]]
        ref = np.linalg.pinv(g, rcond=1e-9)
        assert np.max(np.abs(A.pinv_psd(g, 1e-9) - ref)) <= 50 * eps * sv[0] / sv[-1] * np.max(np.abs(ref))
        nf = 1 + k % 6
        a = np.vstack([rng.normal(0.0, 60.0, (3, nf)), 5.0 * np.eye(nf)])
        y = np.concatenate([rng.normal(0.0, 30.0, 3), np.zeros(nf)])
        assert close(A.lstsq_min_norm(a, y), np.linalg.lstsq(a, y, rcond=None)[0], rtol=1e-11, atol=1e-13)
        a = rng.normal(0.0, 60.0, (3, nf))  # under-determined: minimum-norm solution
        y = rng.normal(0.0, 30.0, 3)
        x_ref = np.linalg.lstsq(a, y, rcond=None)[0]
        assert close(A.lstsq_min_norm(a, y), x_ref, rtol=1e-9, atol=1e-12 * np.max(np.abs(x_ref)))
    t = np.asarray(GANGED_TO_SURFACES, dtype=float)
    u = rng.normal(0.0, 0.2, 6)
    assert close(A.lstsq_min_norm(t, u), np.linalg.lstsq(t, u, rcond=None)[0], rtol=1e-14, atol=1e-16)


# failed-surface sets: re-ganged path (one rudder, one aileron) and the bounded least squares
# (both rudders: the yaw channel has no surface left)
FAILED_SETS = {"rudder_left": [(4, None, 0.05)], "aileron_right_at": [(1, 0.087, None)],
               "both_rudders": [(4, None, 0.1), (5, -0.05, None)], "aileron_and_stab": [(0, None, None), (3, 0.02, 0.03)]}


@pytest.mark.parametrize("failed", sorted(FAILED_SETS))
def test_allocate_reconfigured(model, failed):
    rng = np.random.default_rng(61)
    alloc = NaiveAllocator(alloc_config())
    for j, pos, c in FAILED_SETS[failed]:
        alloc.declare_failed(SURFACES[j], pos, command_rad=c)
    pa, sa = alloc_arrays(alloc)
    # declare_failed on the kernel state gives the same state as packing the declared Allocator
    sa2 = np.zeros(sa.size)
    for j, pos, c in FAILED_SETS[failed]:
        K.declare_failed(sa2, j, pos is not None, 0.0 if pos is None else pos, c is not None, 0.0 if c is None else c)
    assert np.array_equal(sa, sa2)
    assert K.reconfigured(sa)
    u = np.empty(6)
    ch = np.empty(3)
    at_limit = redistributed = 0
    for k in range(N):
        b, m = rand_b(rng, model)
        nu = rng.normal(0.0, 40.0 if k % 2 else 4.0, 3)
        off = rng.normal(0.0, 0.05, 3) if k % 3 else np.zeros(3)
        u_ref, ch_ref = alloc.allocate(b, nu, m.surf_pos_rad, channel_offset=off)
        K.allocate(pa, sa, b, nu, m.surf_pos_rad, off, u, ch)
        assert close(u, u_ref, atol=1e-11), (k, u, u_ref)
        assert close(ch, ch_ref, atol=1e-11), k
        at_limit += int(np.any(np.isclose(np.abs(u_ref), alloc.config.u_max_rad)))
        regang = alloc._reganged(b, nu, m.surf_pos_rad, off)
        healthy = np.array([j not in alloc._failed for j in range(6)])
        redistributed += int(regang is not None and bool(np.any(np.isclose(
            np.abs(regang[0][healthy]), alloc.config.u_max_rad[healthy]))))
    assert at_limit > 20  # saturated allocations were exercised
    if failed in ("rudder_left", "aileron_right_at"):  # the re-ganged clip-and-redistribute too
        assert redistributed > 10, redistributed


def test_readmit_clears_the_kernel_state_like_the_allocator():
    alloc = NaiveAllocator(alloc_config())
    alloc.declare_failed(SURFACES[4], None, command_rad=0.05)
    alloc.declare_failed(SURFACES[1], 0.087)
    _, sa = alloc_arrays(alloc)
    alloc.readmit(SURFACES[4])
    K.readmit(sa, 4)
    assert np.array_equal(sa, alloc_arrays(alloc)[1])
    alloc.readmit(SURFACES[1])
    K.readmit(sa, 1)
    assert np.array_equal(sa, alloc_arrays(alloc)[1])
    assert not K.reconfigured(sa)


def test_allocate_ganged_with_offset(model):
    rng = np.random.default_rng(71)
    alloc = NaiveAllocator(alloc_config())
    pa, sa = alloc_arrays(alloc)
    assert not K.reconfigured(sa)
    u = np.empty(6)
    ch = np.empty(3)
    for k in range(N):
        b, m = rand_b(rng, model)
        nu = rng.normal(0.0, 30.0, 3)
        off = rng.normal(0.0, 0.1, 3)
        u_ref, ch_ref = alloc.allocate(b, nu, m.surf_pos_rad, channel_offset=off)
        K.allocate(pa, sa, b, nu, m.surf_pos_rad, off, u, ch)
        assert close(u, u_ref) and close(ch, ch_ref)


# ------------------------------------------------------------------ actuator model (4.30)
@pytest.mark.parametrize("delay_s,rate_dps", [(0.02, 250.0), (0.0, None), (0.025, 60.0)])
def test_actuator_step_matches_actuator_model(delay_s, rate_dps):
    rng = np.random.default_rng(81)
    lo, hi = np.full(6, -25 * D2R), np.full(6, 25 * D2R)
    u0 = rng.uniform(-0.05, 0.05, 6)
    rate = None if rate_dps is None else rate_dps * D2R
    ref = ActuatorModel(0.0424, delay_s, DT, 6, lo, hi, u0, rate)
    pa, sa = K.pack_actuator(ref)
    y = np.empty(6)
    for k in range(N):
        x = rng.normal(0.0, 0.5, 6)  # beyond the limits and the rate limit at times
        y_ref = ref.step(x)
        K.actuator_step(pa, sa, x, y)
        assert close(y, y_ref, rtol=1e-13, atol=1e-15), k
    # the state packed now equals the state advanced by the kernel
    assert np.allclose(K.pack_actuator(ref)[1], sa, rtol=1e-13, atol=1e-15)


# ------------------------------------------------------------------ whole step
def test_ndi_step_random_inputs(model):
    rng = np.random.default_rng(91)
    ref, p, s = make_pair(model)
    out = np.zeros(L.N_OUT)
    for k in range(N):
        m = rand_measured(rng, k * DT, big=(k % 4 == 0))
        cmd = rand_command(rng, ddot=bool(k % 2))
        o = ref.step(m, cmd)
        out[:] = 0.0
        K.ndi_step(p, s, K.pack_measured(m), K.pack_command(cmd), out)
        assert close(out[L.O_SURF:L.O_SURF + 6], o.surf_cmd_rad)
        assert close(out[L.O_THROTTLE], o.throttle_cmd)
        assert close(out[L.O_WCMD:L.O_WCMD + 3] / D2R,
                     [o.diagnostics[k_] for k_ in ("p_cmd_dps", "q_cmd_dps", "r_cmd_dps")])
        assert np.all(out[L.O_FAULT_EST:] == 0.0)


@pytest.mark.parametrize("engine", ["compiled", "python"])
def test_ndi_controller_equals_the_reference(model, engine):
    rng = np.random.default_rng(101)
    alloc = alloc_config()
    ref = NaiveNDI(model, alloc, DT)
    comp = NDIController(model, alloc, DT, engine=engine)
    m0 = rand_measured(rng)
    trim = rng.uniform(-0.02, 0.02, 6)
    ref.reset(m0, trim, 0.4)
    comp.reset(m0, trim, 0.4)
    assert comp.name == ref.name and comp.diagnostic_names == ref.diagnostic_names
    for k in range(50):
        m, cmd = rand_measured(rng, k * DT), rand_command(rng)
        a, b = ref.step(m, cmd), comp.step(m, cmd)
        assert close(b.surf_cmd_rad, a.surf_cmd_rad) and close(b.throttle_cmd, a.throttle_cmd)
        assert a.diagnostics.keys() == b.diagnostics.keys()
        assert close(list(b.diagnostics.values()), list(a.diagnostics.values()))


# ------------------------------------------------------------------ recorded JSBSim runs
class _Recording:
    """Wraps the runner's controller and records what it saw."""

    def __init__(self, inner):
        self.inner = inner
        self.name = inner.name
        self.diagnostic_names = inner.diagnostic_names
        self.seen = []
        self.reset_args = None

    def reset(self, m, trim_surf_rad, trim_throttle):
        self.reset_args = (m, np.array(trim_surf_rad), float(trim_throttle))
        self.inner.reset(m, trim_surf_rad, trim_throttle)

    def step(self, m, cmd):
        self.seen.append((m, cmd))
        return self.inner.step(m, cmd)


def _python_engine():
    """``engine="python"`` where the runner has engines (it would otherwise fly the compiled loop)."""
    import inspect
    from aftc_flight.flight import runner
    return {"engine": "python"} if "engine" in inspect.signature(runner.run).parameters else {}


_PYTHON_ENGINE = _python_engine()


def _record(path, duration_s, monkeypatch, status="ok"):
    from aftc_flight.flight import runner
    from aftc_flight.flight import setup as flight_setup
    from aftc_flight.scenario.loader import load_scenario_file
    sc = load_scenario_file(path)
    sc = sc.model_copy(update={"duration_s": duration_s})
    made = {}
    orig = flight_setup.build_controller

    def build(name, model, alloc, dt_s, *a, **kw):
        rec = _Recording(orig(name, model, alloc, dt_s, *a, **kw))
        made.update(rec=rec, model=model, alloc=alloc, dt=dt_s)
        return rec

    with monkeypatch.context() as mp:
        mp.setattr(flight_setup, "build_controller", build)
        res = runner.run(sc, "ndi", **_PYTHON_ENGINE)
    assert res.status == status, res.message
    return made, res


@pytest.fixture(scope="module")
def recorded():
    pytest.importorskip("jsbsim")
    mp = pytest.MonkeyPatch()
    try:
        return {"paper": _record(ROOT / "scenarios/paper/aileron_triangle.yaml", 3.0, mp),
                "realistic": _record(ROOT / "scenarios/realistic/aileron_right_stuck.yaml", 3.0, mp)}
    finally:
        mp.undo()


def _replay(made, declare=()):
    """ndi_step vs a fresh NaiveNDI over the recorded sequence; ``declare``: (step, j, pos, cmd)."""
    rec = made["rec"]
    ref = NaiveNDI(made["model"], made["alloc"], made["dt"])
    ref.reset(*rec.reset_args)
    p, s = ndi_arrays(ref)
    out = np.zeros(L.N_OUT)
    worst_u = worst_thr = 0.0
    sat = 0
    for k, (m, cmd) in enumerate(rec.seen):
        for k_d, j, pos, c in declare:
            if k == k_d:
                ref.allocator.declare_failed(SURFACES[j], pos, command_rad=c)
                K.declare_failed(s[K.S_ALLOC:K.S_ALLOC_END], j, pos is not None, pos or 0.0, c is not None, c or 0.0)
        o = ref.step(m, cmd)
        K.ndi_step(p, s, K.pack_measured(m), K.pack_command(cmd), out)
        worst_u = max(worst_u, float(np.max(np.abs(out[L.O_SURF:L.O_SURF + 6] - o.surf_cmd_rad))))
        worst_thr = max(worst_thr, abs(out[L.O_THROTTLE] - o.throttle_cmd))
        sat += int(np.any(np.isclose(np.abs(o.surf_cmd_rad), ref.allocator.config.u_max_rad)))
    return worst_u, worst_thr, len(rec.seen), sat


@pytest.mark.jsbsim
@pytest.mark.parametrize("case", ["paper", "realistic"])
def test_ndi_step_over_recorded_jsbsim_run(recorded, case):
    made, _ = recorded[case]
    du, dthr, n, _ = _replay(made)
    assert n == 361
    assert du <= 1e-10 and dthr <= 1e-12


@pytest.mark.jsbsim
@pytest.mark.parametrize("declare", [[(120, 1, None, 0.02)], [(60, 4, None, None), (200, 5, 0.01, 0.0)]],
                         ids=["right-aileron", "both-rudders"])
def test_ndi_step_recorded_with_declared_failures(recorded, declare):
    made, _ = recorded["realistic"]
    du, dthr, n, _ = _replay(made, declare)
    assert du <= 1e-10 and dthr <= 1e-12


@pytest.mark.jsbsim
def test_compiled_ndi_flies_the_same_run(recorded, monkeypatch):
    """The runner flying the reference NaiveNDI (a Python controller) gives the NDIController's run's
    surface commands (closed loop)."""
    from aftc_flight.flight import runner
    from aftc_flight.flight import setup as flight_setup
    from aftc_flight.scenario.loader import load_scenario_file
    _, res_ref = recorded["paper"]
    sc = load_scenario_file(ROOT / "scenarios/paper/aileron_triangle.yaml").model_copy(update={"duration_s": 3.0})
    orig = flight_setup.build_controller

    def build(name, model, alloc, dt_s, *a, **kw):
        return NaiveNDI(model, alloc, dt_s) if name == "ndi" else orig(name, model, alloc, dt_s, *a, **kw)

    monkeypatch.setattr(flight_setup, "build_controller", build)
    res = runner.run(sc, "ndi", **_PYTHON_ENGINE)
    assert res.status == "ok"
    for s_ in SURFACES:
        a, b = res.signals[f"surf_cmd_{s_}_deg"], res_ref.signals[f"surf_cmd_{s_}_deg"]
        assert a.shape == b.shape and np.max(np.abs(a - b)) <= 1e-8  # deg


@pytest.mark.parametrize("field,value", [("x_out_rad", [0.01, math.nan, 0.2]), ("vt_mps", math.nan),
                                         ("omega_radps", [math.inf, 0.0, 0.0]), ("surf_pos_rad", [math.nan] * 6),
                                         ("qbar_pa", 0.0)])
@pytest.mark.parametrize("declared", [False, True])
def test_non_finite_inputs_propagate_like_the_reference(model, field, value, declared):
    """Non-finite measurements give the reference's non-finite (or finite) outputs, never an exception."""
    rng = np.random.default_rng(121)
    m0 = rand_measured(rng)
    m = Measured(**{**m0.__dict__, field: np.array(value) if isinstance(value, list) else value})
    cmd = rand_command(rng)
    ref, p, s = make_pair(model)
    if declared:
        ref.allocator.declare_failed("rudder_left", None, command_rad=0.0)
        p, s = ndi_arrays(ref)
    o = ref.step(m, cmd)
    out = np.zeros(L.N_OUT)
    K.ndi_step(p, s, K.pack_measured(m), K.pack_command(cmd), out)
    u = out[L.O_SURF:L.O_SURF + 6]
    assert np.array_equal(np.isfinite(u), np.isfinite(o.surf_cmd_rad))
    fin = np.isfinite(u)
    assert close(u[fin], o.surf_cmd_rad[fin]) and close(out[L.O_THROTTLE], o.throttle_cmd)


def test_nan_effectiveness_gives_nan_not_an_exception(model):
    """NaN dynamic pressure: numpy's SVD raises inside the reference; the kernel returns NaN commands."""
    rng = np.random.default_rng(131)
    m0 = rand_measured(rng)
    m = Measured(**{**m0.__dict__, "qbar_pa": math.nan})
    _, p, s = make_pair(model)
    out = np.zeros(L.N_OUT)
    K.ndi_step(p, s, K.pack_measured(m), K.pack_command(rand_command(rng)), out)
    assert np.all(np.isnan(out[L.O_SURF:L.O_SURF + 6]))


@pytest.mark.jsbsim
def test_ndi_step_over_recorded_loss_of_control():
    """17 s of the paper aileron case: NDI loses control at ~16 s; the kernel follows the reference
    through the large-fault part and the departure (1900+ recorded steps)."""
    pytest.importorskip("jsbsim")
    mp = pytest.MonkeyPatch()
    try:
        made, res = _record(ROOT / "scenarios/paper/aileron_triangle.yaml", 17.0, mp, status="diverged")
    finally:
        mp.undo()
    du, dthr, n, _ = _replay(made)
    assert n > 1900 and du <= 1e-10 and dthr <= 1e-12


def test_pack_ndi_of_active_ftc_gives_its_ndi_part(model):
    """pack_ndi on an ActiveFTCController (subclass): its NDI arrays, whose rate command and throttle are
    the reference's."""
    from aftc_flight.controllers.active_ftc import ActiveFTCController
    rng = np.random.default_rng(141)
    act = ActiveFTCController(model, alloc_config(), DT, actuator=(0.0424, 0.02, 250 * D2R))
    m0 = rand_measured(rng)
    act.reset(m0, np.zeros(6), 0.37)
    ref = NaiveNDI(model, alloc_config(), DT)
    ref.reset(m0, np.zeros(6), 0.37)
    p, s = K.pack_ndi(act)
    assert s[K.S_THR_TRIM] == 0.37 and s is not act.S and act.Sn is act.S
    wc = np.empty(3)
    for k in range(60):
        m, cmd = rand_measured(rng, k * DT), rand_command(rng)
        K.rate_command(p, s, K.pack_measured(m), K.pack_command(cmd), wc)
        assert close(wc, ref.rate_command(m, cmd))
        assert close(K.throttle(p, s, K.pack_measured(m), K.pack_command(cmd)), ref.throttle(m, cmd))


def test_ndi_reset_equals_packing_a_reset_controller(model):
    rng = np.random.default_rng(151)
    ref, p, s = make_pair(model)
    for k in range(20):
        K.ndi_step(p, s, K.pack_measured(rand_measured(rng, k * DT)), K.pack_command(rand_command(rng)),
                   np.zeros(L.N_OUT))
    K.declare_failed(s[K.S_ALLOC:K.S_ALLOC_END], 2, True, 0.1, True, 0.05)
    K.ndi_reset(p, s, 0.55)
    ref.reset(rand_measured(rng), np.zeros(6), 0.55)
    p2, s2 = ndi_arrays(ref)
    assert np.array_equal(p, p2)
    assert np.array_equal(s[:K.S_ALLOC_END], s2[:K.S_ALLOC_END]) and not K.reconfigured(s[K.S_ALLOC:K.S_ALLOC_END])


def test_pack_ndi_copies_the_controllers_state(model):
    rng = np.random.default_rng(161)
    comp = NDIController(model, alloc_config(), DT)
    comp.reset(rand_measured(rng), np.zeros(6), 0.4)
    comp.step(rand_measured(rng), rand_command(rng))
    p, s = K.pack_ndi(comp)
    assert np.array_equal(p, comp.P) and np.array_equal(s, comp.S) and s is not comp.S


def test_declared_surface_through_the_controller(model):
    """NDIController.declare_failed acts on the kernel's allocator: the surface is reported failed and
    held at the frozen command, as the reference's allocator does."""
    rng = np.random.default_rng(171)
    ref, _, _ = make_pair(model)
    comp = NDIController(model, alloc_config(), DT)
    m0 = rand_measured(rng)
    ref.reset(m0, np.zeros(6), 0.4)
    comp.reset(m0, np.zeros(6), 0.4)
    ref.allocator.declare_failed("rudder_right", 0.03, command_rad=0.01)
    comp.declare_failed("rudder_right", 0.03, command_rad=0.01)
    assert comp.failed_surfaces == ("rudder_right",)
    for k in range(40):
        m, cmd = rand_measured(rng, k * DT), rand_command(rng)
        a, b = ref.step(m, cmd), comp.step(m, cmd)
        assert close(b.surf_cmd_rad, a.surf_cmd_rad, atol=1e-11) and b.surf_cmd_rad[5] == 0.01
    with pytest.raises(ValueError, match="unknown surface"):
        comp.declare_failed("flap")


@pytest.mark.parametrize("engine", ["compiled", "python"])
def test_allocator_equals_the_reference(model, engine):
    """The package's Allocator (the allocation kernels) against NaiveAllocator: ganged, with failed
    surfaces (re-ganged and the bounded least squares), re-admission, reset, and its reports."""
    rng = np.random.default_rng(181)
    cfg = alloc_config()
    got, ref = Allocator(cfg, engine=engine), NaiveAllocator(cfg)
    assert np.array_equal(got.ganging, ref.ganging) and np.array_equal(got.channel_limits_rad, ref._ch_lim)
    plan = {40: ("declare", "aileron_left", 0.05, None), 80: ("declare", "rudder_right", None, 0.01),
            120: ("readmit", "aileron_left"), 160: ("declare", "rudder_left", None, None), 200: ("reset",)}
    for k in range(240):
        if k in plan:
            act = plan[k]
            for a in (got, ref):
                if act[0] == "declare":
                    a.declare_failed(act[1], act[2], command_rad=act[3])
                elif act[0] == "readmit":
                    a.readmit(act[1])
                else:
                    a.reset()
            assert got.failed == ref.failed and got.reconfigured == ref.reconfigured
        m = rand_measured(rng, k * DT, big=k % 9 == 0)
        f, b = model.inner(m)
        nu = rng.normal(0.0, 40.0 if k % 7 == 0 else 8.0, 3)
        off = rng.normal(0.0, 0.02, 3)
        u_ref, ch_ref = ref.allocate(b, nu, m.surf_pos_rad, channel_offset=off)
        u, ch = got.allocate(b, nu, m.surf_pos_rad, channel_offset=off)
        assert close(u, u_ref, rtol=1e-9, atol=1e-11) and close(ch, ch_ref, rtol=1e-9, atol=1e-11), k
        if not ref.reconfigured:
            assert close(got.ganged_virtual(b, nu), ref.ganged_virtual(b, nu), rtol=1e-11, atol=1e-12)
            v = rng.normal(0.0, 0.3, 3)
            assert close(got.to_surfaces(v), ref.to_surfaces(v.tolist()))
    with pytest.raises(ValueError, match="unknown surface"):
        got.declare_failed("flap")
    with pytest.raises(ValueError, match="6 surfaces"):
        Allocator(AllocatorConfig(SURFACES[:5], GANGED_TO_SURFACES[:5], cfg.u_min_rad[:5], cfg.u_max_rad[:5],
                                  np.ones(5)))

