"""The compiled YF-22 loop (aftc_flight.fast.loop) against the reference runner (flight.runner.run).

Each case flies the same scenario, controller and seed through both and requires the same signals (to
1e-6 in record units; in practice bit-identical), events, status (and the step it happens at), metrics and
RunMeta. Durations are shortened with ``scenario.model_copy`` so that the whole file stays well under a
minute including the kernels' first compile.
"""

from __future__ import annotations

import inspect
import math
from pathlib import Path

import numpy as np
import pytest

from aftc_flight.fast import loop
from aftc_flight.fast.loop_kernel import REC_NAMES
from aftc_flight.flight import runner
from aftc_flight.runtime import InjectedFault
from aftc_flight.scenario.model import validate_scenario
from aftc_flight.scenario import load_scenario

ROOT = Path(__file__).resolve().parents[2]
pytestmark = pytest.mark.jsbsim
#: the reference loop, whether or not runner.run dispatches to the compiled loop by default
_REF_KW = {"engine": "python"} if "engine" in inspect.signature(runner.run).parameters else {}


def _ref(sc, controller, **kw):
    return runner.run(sc, controller, **kw, **_REF_KW)


def _sc(rel: str, duration_s: float, **update):
    sc = load_scenario(ROOT / "scenarios" / rel)
    return sc.model_copy(update={"duration_s": duration_s, **update})


class _Capture:
    """A sink with step_row (copies rows), keeps the meta, the events and the finish result."""

    def __init__(self):
        self.rows, self.t, self.events, self.meta, self.result = [], [], [], None, None

    def start(self, meta):
        self.meta = meta

    def step(self, t_s, values):  # pragma: no cover - step_row is used
        raise AssertionError("step_row expected")

    def step_row(self, t_s, row):
        self.t.append(t_s)
        self.rows.append(list(row))

    def event(self, ev):
        self.events.append(ev)

    def finish(self, res):
        self.result = res


class _BlockCapture(_Capture):
    def __init__(self):
        super().__init__()
        self.blocks = []

    def step_block(self, t_s, rows):
        self.blocks.append((np.array(t_s), np.array(rows)))


def _events(r):
    return [(e.t_s, e.kind, e.text, e.channel, e.severity) for e in r.events]


def _assert_same(ref, fast, tol=1e-6):
    assert fast.engine == "compiled" and ref.engine == "python"
    assert (fast.status, fast.status_time_s, fast.message) == (ref.status, ref.status_time_s, ref.message)
    assert np.array_equal(fast.time_s, ref.time_s)
    assert list(fast.signals) == list(ref.signals)
    worst = max(float(np.max(np.abs(fast.signals[k] - ref.signals[k]), initial=0.0)) for k in ref.signals)
    assert worst <= tol, worst
    assert _events(fast) == _events(ref)
    assert fast.metrics.keys() == ref.metrics.keys()
    _assert_close(fast.metrics, ref.metrics)
    return worst


def _assert_close(a, b, path="metrics"):
    if isinstance(b, dict):
        assert a.keys() == b.keys(), path
        for k in b:
            _assert_close(a[k], b[k], f"{path}.{k}")
    elif isinstance(b, (list, tuple)):
        assert len(a) == len(b), path
        for i, (x, y) in enumerate(zip(a, b)):
            _assert_close(x, y, f"{path}[{i}]")
    elif isinstance(b, float):
        assert (math.isnan(a) and math.isnan(b)) or a == pytest.approx(b, rel=1e-6, abs=1e-9), path
    else:
        assert a == b, path


def _py_ctrl(sc, controller):
    """Use the Python controller inside the compiled loop only where no kernel covers it."""
    return loop.covers(sc, controller) is not None


@pytest.mark.parametrize("controller", ["ndi", "active-ftc"])
def test_paper_aileron_equals_reference(controller):
    sc = _sc("paper/aileron_triangle.yaml", 14.0)  # the triangle fault is active from 10 s
    ref_sink, fast_sink = _Capture(), _Capture()
    ref = _ref(sc, controller, seed=1, sinks=[ref_sink])
    fast = loop.run(sc, controller, seed=1, sinks=[fast_sink], python_controller=_py_ctrl(sc, controller))
    worst = _assert_same(ref, fast)
    assert worst == 0.0 or worst <= 1e-9
    assert ref.status == "ok" and np.max(np.abs(ref.signals["fault_true_aileron_deg"])) > 15.0
    # sinks: same rows, same events delivered, meta equal but for the engine tag
    assert fast_sink.t == ref_sink.t and np.array_equal(np.array(fast_sink.rows), np.array(ref_sink.rows))
    assert _events(fast_sink.result) == _events(ref_sink.result)
    assert [e.text for e in fast_sink.events] == [e.text for e in ref_sink.events]
    extra = dict(fast_sink.meta.extra)
    assert extra.pop("engine") == "compiled" and extra.pop("controller_engine") == "kernel"
    assert extra == dict(ref_sink.meta.extra)
    assert fast_sink.meta.signal_names == ref_sink.meta.signal_names == REC_NAMES
    assert (fast_sink.meta.fdi_channels, fast_sink.meta.thresholds) == (ref_sink.meta.fdi_channels,
                                                                        ref_sink.meta.thresholds)


def test_realistic_turbulent_filtered_derivative_equals_reference():
    sc = _sc("realistic/aileron_bias_step.yaml", 13.0)  # noise, Dryden, filtered gyro, 20 % model error
    assert sc.sensors.angular_accel == "filtered_gyro" and sc.environment.turbulence == "moderate"
    ref = _ref(sc, "active-ftc", seed=3)
    fast = loop.run(sc, "active-ftc", seed=3, python_controller=_py_ctrl(sc, "active-ftc"))
    _assert_same(ref, fast)
    assert any(e.kind == "detection" for e in ref.events)


def test_right_aileron_stuck_reallocation_events_equal():
    sc = _sc("realistic/aileron_right_stuck.yaml", 13.5)
    ref = _ref(sc, "active-ftc", seed=7)
    fast = loop.run(sc, "active-ftc", seed=7, python_controller=_py_ctrl(sc, "active-ftc"))
    _assert_same(ref, fast)
    kinds = [e.kind for e in fast.events]
    assert "failure_declared" in kinds and "reconfiguration" in kinds and "fault_onset" in kinds


def test_ndi_loss_of_control_same_status_at_the_same_step():
    sc = _sc("paper/aileron_triangle.yaml", 18.0)
    ref = _ref(sc, "ndi", seed=1)
    fast = loop.run(sc, "ndi", seed=1)
    assert ref.status == "diverged" and "loss of control" in ref.message
    _assert_same(ref, fast)
    assert fast.time_s.size == ref.time_s.size


@pytest.mark.parametrize("rel", ["realistic/stabilator_left_float.yaml", "realistic/rudder_hardover.yaml",
                                 "realistic/aileron_intermittent.yaml", "realistic/rudder_loe.yaml"])
def test_other_fault_modes_equal_reference_with_ndi(rel):
    sc = _sc(rel, 14.0)
    ref = _ref(sc, "ndi", seed=2)
    fast = loop.run(sc, "ndi", seed=2)
    _assert_same(ref, fast)
    assert any(e.kind == "fault_onset" for e in fast.events)


def test_nonfinite_controller_output_diverges_like_the_reference(monkeypatch):
    from aftc_flight import controllers
    from aftc_flight.controllers.ndi import NDIController

    class NaNAfterOneSecond(NDIController):
        def step(self, m, cmd):
            out = super().step(m, cmd)
            if m.t_s > 1.0:
                u = out.surf_cmd_rad.copy()
                u[1], u[3] = math.nan, math.inf
                return type(out)(u, out.throttle_cmd, out.diagnostics)
            return out

    monkeypatch.setitem(controllers.CONTROLLERS, "ndi", NaNAfterOneSecond)
    sc = _sc("paper/aileron_triangle.yaml", 3.0)
    ref = _ref(sc, "ndi", seed=1)
    fast = loop.run(sc, "ndi", seed=1, python_controller=True)
    assert ref.status == "diverged" and ref.message == "non-finite controller output"
    _assert_same(ref, fast)


def test_sensor_faults_of_every_mode_equal_reference():
    base = _sc("realistic/gyro_p_bias.yaml", 3.0)  # noise, filtered gyro: a gyro fault reaches pdot
    data = base.model_dump(by_alias=True)
    step = {"type": "step", "start_s": 1.0}
    data["faults"] = [
        {"channel": "p", "mode": "bias", "shape": dict(step, amplitude_dps=2.0)},
        {"channel": "p", "mode": "scale", "shape": dict(step, start_s=1.5, amplitude=0.3)},
        {"channel": "q", "mode": "noise", "shape": dict(step, amplitude_dps=1.0)},
        {"channel": "r", "mode": "spike", "shape": dict(step, amplitude_dps=5.0)},
        {"channel": "alpha", "mode": "stuck", "shape": dict(step, start_s=2.0, amplitude_deg=1.0)},
        {"channel": "beta", "mode": "fdi", "shape": {"type": "sine", "start_s": 0.5, "amplitude_deg": 0.5,
                                                     "frequency_hz": 1.0}},
        {"channel": "phi", "mode": "drift", "shape": {"type": "ramp", "start_s": 1.0, "duration_s": 1.5,
                                                      "amplitude_deg": 3.0}},
        {"channel": "theta", "mode": "stuck", "shape": dict(step, amplitude_deg=1.0)},
        {"channel": "vt", "mode": "noise", "shape": dict(step, amplitude_mps=0.5)},
        {"channel": "aileron", "mode": "bias", "shape": dict(step, amplitude_deg=3.0)},
    ]
    sc = validate_scenario(data)
    for controller in ("ndi", "active-ftc"):
        ref = _ref(sc, controller, seed=4)
        fast = loop.run(sc, controller, seed=4, python_controller=_py_ctrl(sc, controller))
        _assert_same(ref, fast)
        for c in ("p_dps", "q_dps", "r_dps", "alpha_deg", "beta_deg", "phi_deg", "theta_deg", "vt_mps"):
            assert np.any(fast.signals[f"sensor_fault_{c}"] != 0.0), c


@pytest.mark.parametrize("rel,controller", [("realistic/rudder_command_delay.yaml", "active-ftc"),
                                            ("realistic/q_sensor_dropout.yaml", "active-ftc"),
                                            ("realistic/aileron_command_dropout.yaml", "ndi")])
def test_link_faults_equal_reference(rel, controller):
    sc = _sc(rel, 12.5)  # the links open at 10 s
    ref = _ref(sc, controller, seed=2)
    fast = loop.run(sc, controller, seed=2, python_controller=_py_ctrl(sc, controller))
    _assert_same(ref, fast)
    assert any(e.kind == "fault_onset" for e in ref.events) or "sensor" in rel
    assert any(np.any(fast.signals[k] != 0.0) for k in ("fault_true_rudder_deg", "sensor_fault_q_dps",
                                                        "fault_true_aileron_deg"))


@pytest.mark.parametrize("rel,duration_s,needle", [
    ("realistic/aileron_command_dropout.yaml", 32.0, "re-admitted"),  # declared 27.4 s, re-admitted 30.0 s
    ("realistic/rudder_hardover_stop.yaml", 16.0, "removed from allocation")])  # re-ganged, redistributed
def test_readmission_and_saturated_reallocation_equal_reference(rel, duration_s, needle):
    sc = _sc(rel, duration_s)
    ref = _ref(sc, "active-ftc", seed=7)
    fast = loop.run(sc, "active-ftc", seed=7)
    _assert_same(ref, fast)
    assert any(needle in e.text for e in fast.events), [e.text for e in fast.events]


def test_stale_gyro_hold_equals_reference():
    """Active FTC step 10 in the kernel: a p measurement delay (lateral channels held) and a q
    dropout (elevator held, in and out of the stale window) give the reference's numbers."""
    base = _sc("realistic/q_sensor_dropout.yaml", 14.0)
    data = base.model_dump(by_alias=True)
    data["faults"] = [
        {"channel": "q", "mode": "dropout", "shape": {"type": "step", "start_s": 10.0, "amplitude": 0.5}},
        {"channel": "p", "mode": "delay", "shape": {"type": "step", "start_s": 11.0, "amplitude_s": 0.05,
                                                    "end_s": 12.5}}]
    sc = validate_scenario(data)
    ref = _ref(sc, "active-ftc", seed=3)
    fast = loop.run(sc, "active-ftc", seed=3)
    _assert_same(ref, fast)


def test_command_delay_identification_equals_reference():
    """Active FTC step 11 in the kernel: a 50 ms rudder command delay identified at 11.0 s; the same
    signals and Events (the identification's detection Events included) as the reference."""
    sc = _sc("realistic/rudder_command_delay.yaml", 14.0)
    f = sc.faults[0]
    sc = sc.model_copy(update={"faults": [f.model_copy(update={"shape": f.shape.model_copy(update={"amplitude": 0.05})})]})
    ref = _ref(sc, "active-ftc", seed=7)
    fast = loop.run(sc, "active-ftc", seed=7)
    _assert_same(ref, fast)
    assert any("command path delayed" in e.text for e in fast.events)


def test_deterministic_and_block_sinks():
    sc = _sc("realistic/aileron_bias_step.yaml", 2.0)
    a = loop.run(sc, "ndi", seed=5)
    blk = _BlockCapture()
    b = loop.run(sc, "ndi", seed=5, sinks=[blk])
    assert all(np.array_equal(a.signals[k], b.signals[k]) for k in a.signals) and _events(a) == _events(b)
    t = np.concatenate([x for x, _ in blk.blocks])
    rows = np.concatenate([r for _, r in blk.blocks])
    assert np.array_equal(t, a.time_s) and not blk.rows
    assert np.array_equal(rows, np.stack([a.signals[n] for n in REC_NAMES], axis=1))
    assert max(x[-1] - x[0] for x, _ in blk.blocks) <= 0.1 + 1e-9
    c = loop.run(sc, "ndi", seed=6)
    assert not np.array_equal(a.signals["p_dps"], c.signals["p_dps"])  # the seed matters (noise, gusts)


def test_noise_block_is_the_sequential_stream():
    from aftc_flight.fast.sensor_kernel import noise_columns

    noisy, cols = noise_columns({"p": 0.1, "q": 0.1, "r": 0.1, "alpha": 0.0, "beta": 0.0, "mu": 0.0,
                                 "phi": 0.2, "theta": 0.0, "psi": 0.0, "vt": 0.5, "alt": 0.0})
    assert noisy and cols == ["p", "q", "r", "beta", "alpha", "mu", "phi", "vt"]
    r1, r2 = np.random.default_rng(11), np.random.default_rng(11)
    seq = []
    for _ in range(50):  # what SensorModel.measure draws per call
        seq += list(r1.standard_normal(3)) + list(r1.standard_normal(3))
        seq += [float(r1.normal(0.0, 0.2)) / 0.2, float(r1.normal(0.0, 0.5)) / 0.5]
    block = r2.standard_normal((50, len(cols))).ravel()
    assert np.allclose(block, seq, rtol=1e-15, atol=0)


def test_covers_reasons():
    sc = _sc("paper/aileron_triangle.yaml", 1.0)
    assert loop.covers(sc, "ndi") is None
    assert loop.covers(sc, "indi") is None and loop.covers(sc, "adaptive-ftc") is None
    assert "unknown controller" in loop.covers(sc, "pid")

    class Poller:
        def poll_injections(self, t_s):
            return [InjectedFault("aileron", "bias", 0.1)]

    assert loop.covers(sc, "ndi", [Poller()]) is None  # polled by the compiled loop (test_fast_loop_injections)
    from aftc_flight.flight import sensors

    with pytest.MonkeyPatch.context() as mp:  # a replaced reference piece: the reference flies it
        mp.setattr(sensors.SensorModel, "measure", lambda self, truth, t_s=None: None)
        assert "SensorModel.measure was replaced" in loop.covers(sc, "ndi")
    assert loop.covers(sc, "ndi") is None
    data = sc.model_dump(by_alias=True)
    short = dict(data, faults=[{"channel": "aileron", "mode": "delay",  # below half a step: refused
                                "shape": {"type": "step", "start_s": 0.5, "amplitude_s": 0.001}}])
    s2 = validate_scenario(short)
    assert "unsupported" in loop.covers(s2, "ndi")
    r, ref = loop.run(s2, "ndi"), _ref(s2, "ndi")
    assert r.status == ref.status == "error" and r.message == ref.message and r.engine == "compiled"
    ok = dict(data, faults=[{"channel": "aileron", "mode": "delay",
                             "shape": {"type": "step", "start_s": 0.5, "amplitude_s": 0.05}}])
    assert loop.covers(validate_scenario(ok), "ndi") is None


@pytest.mark.parametrize("rel", ["paper/aileron_triangle.yaml", "paper/rudder_triangle.yaml",
                                 "realistic/aileron_bias_step.yaml", "realistic/fault_free_120s.yaml"])
def test_compiled_plan_equals_build_plan(rel):
    from aftc_flight.fast.plan_kernel import build_plan_fast
    from aftc_flight.flight.guidance import build_plan

    sc = load_scenario(ROOT / "scenarios" / rel)
    trim = {"alpha_deg": 2.6, "beta_deg": 0.0, "mu_deg": 0.0, "vt_mps": 41.0}

    def profile(sig, t, tv):
        return np.full(np.shape(t), tv) if sig not in sc.commands else sc.command_values(sig, t, tv)

    a = build_plan(profile, sc.duration_s, sc.dt_s, trim)
    b = build_plan_fast(profile, sc.duration_s, sc.dt_s, trim)
    for k in ("t_s", "pilot_rad", "cmd_rad", "cmd_dot_radps", "vt_cmd_mps", "cmd_ddot_radps2"):
        assert np.array_equal(getattr(a, k), getattr(b, k)), k
    assert np.ptp(a.cmd_rad[:, 2]) > 0.1  # a real bank command went through the prefilter


def test_plan_product_form_reproduces_numpy():
    from aftc_flight.fast.plan_kernel import FORM_FMA, FORM_PLAIN, product_form
    from aftc_flight.flight.guidance import prefilter_matrices

    ad, _ = prefilter_matrices(1.0 / 120.0)
    assert product_form(ad) in (FORM_FMA, FORM_PLAIN)
    assert product_form(np.array([[0.1, 0.2], [0.3, 0.4]])) in (FORM_FMA, FORM_PLAIN)


def test_crash_is_the_same_status_at_the_same_step():
    data = _sc("paper/aileron_triangle.yaml", 3.0).model_dump(by_alias=True)
    data["initial"] = dict(data["initial"], altitude_m=12.0)
    data["faults"] = [{"channel": "elevator", "mode": "bias",
                       "shape": {"type": "step", "start_s": 0.5, "amplitude_deg": 5.0}}]
    sc = validate_scenario(data)
    ref = _ref(sc, "ndi", seed=1)
    fast = loop.run(sc, "ndi", seed=1)
    assert ref.status == "crashed" and "reached the ground" in ref.message
    _assert_same(ref, fast)


def test_plug_in_on_a_users_fgfdmexec():
    import jsbsim

    from aftc_flight.flight.plant import AIRCRAFT_DIR

    fdms = []
    for _ in range(2):
        fdm = jsbsim.FGFDMExec(None)
        fdm.set_debug_level(0)
        fdm.set_aircraft_path(str(AIRCRAFT_DIR))
        fdm.set_dt(1 / 120)
        assert fdm.load_model("wvu_yf22")
        fdms.append(fdm)
    sc = _sc("paper/aileron_triangle.yaml", 11.0)
    ref = _ref(sc, "ndi", seed=3, fdm=fdms[0])
    fast = loop.run(sc, "ndi", seed=3, fdm=fdms[1])
    _assert_same(ref, fast)
    assert fdms[1]["simulation/sim-time-sec"] == pytest.approx(11.0, abs=0.02)


def test_interrupted_and_progress_like_the_reference():
    sc = _sc("paper/aileron_triangle.yaml", 3.0)

    def stopper():
        calls = []
        return lambda: calls.append(1) or len(calls) > 150

    prog_ref, prog_fast = [], []
    ref = _ref(sc, "ndi", seed=1, should_stop=stopper(), progress=prog_ref.append)
    fast = loop.run(sc, "ndi", seed=1, should_stop=stopper(), progress=prog_fast.append)
    assert ref.status == "interrupted" and ref.time_s.size == 151
    _assert_same(ref, fast)
    assert prog_fast == prog_ref and len(prog_ref) == 13


def test_a_replaced_controller_method_is_flown_by_python_not_by_the_kernel(monkeypatch):
    from aftc_flight.controllers import ndi as ndi_mod

    real = ndi_mod.NDIController.step

    def bad(self, m, cmd):
        out = real(self, m, cmd)
        if m.t_s > 1.0:
            return type(out)(np.full_like(out.surf_cmd_rad, np.nan), out.throttle_cmd, out.diagnostics)
        return out

    sc = _sc("paper/aileron_triangle.yaml", 2.0)
    monkeypatch.setattr(ndi_mod.NDIController, "step", bad)
    ref = _ref(sc, "ndi", seed=3)
    sink = _Capture()
    fast = loop.run(sc, "ndi", seed=3, sinks=[sink])  # not python_controller: the loop notices the patch
    assert sink.meta.extra["controller_engine"] == "python"
    assert ref.status == "diverged" and 1.0 < ref.status_time_s < 1.1
    _assert_same(ref, fast)
    assert fast.metrics["status"] == "diverged"


@pytest.mark.parametrize("controller", ["indi", "adaptive-ftc"])
def test_python_controllers_between_the_compiled_halves_equal_reference(controller):
    sc = _sc("realistic/aileron_bias_step.yaml", 12.5)  # noise, gusts, filtered gyro, a fault at 12 s
    assert loop.covers(sc, controller) is None  # both have kernels; python_controller flies the class
    sink = _Capture()
    ref = _ref(sc, controller, seed=5)
    fast = loop.run(sc, controller, seed=5, sinks=[sink], python_controller=True)
    _assert_same(ref, fast)
    assert sink.meta.extra["controller_engine"] == "python"
