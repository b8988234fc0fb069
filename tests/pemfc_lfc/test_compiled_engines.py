"""The compiled engines (numba kernels) against the Python reference loops of both runners.

Every shipped PEMFC/LFC scenario and controller, plus noisy, faulted and diverging variants: all
signals within 1e-9 of their scale, the same Event objects in the same order, the same metrics, the
same rows and events to the sinks, the same progress calls; the kernel building blocks against the
core classes on seeded random inputs. (Measured: the engines agree bit for bit on all of them.)
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest

from aftc_flight.core import TRACKING_Q, Detector, NNASBank, NNASConfig
from aftc_flight.runtime import STATUS_DIVERGED, STATUS_OK
from aftc_flight.scenario.model import validate_scenario
from aftc_flight.scenario import load_scenario
from pemfc_lfc import lfc_runner, pemfc_runner

ROOT = Path(__file__).resolve().parents[2] / "scenarios"
SHIPPED = ([("pemfc", p, c) for p in sorted((ROOT / "pemfc").glob("*.yaml")) for c in ("fbl", "active-ftc")]
           + [("lfc", p, c) for p in sorted((ROOT / "lfc").glob("*.yaml")) for c in ("lqr", "resilient")])
RUNNERS = {"pemfc": pemfc_runner, "lfc": lfc_runner}


def _close(a, b, rel=1e-9, path="metrics"):
    """Recursive equality of metrics: floats to ``rel`` of their size (NaN == NaN), the rest exactly."""
    if isinstance(a, dict):
        assert isinstance(b, dict) and set(a) == set(b), path
        for k in a:
            _close(a[k], b[k], rel, f"{path}.{k}")
    elif isinstance(a, (list, tuple)):
        assert isinstance(b, (list, tuple)) and len(a) == len(b), path
        for i, (x, y) in enumerate(zip(a, b)):
            _close(x, y, rel, f"{path}[{i}]")
    elif isinstance(a, float) and not isinstance(a, bool):
        assert isinstance(b, float), path
        assert (math.isnan(a) and math.isnan(b)) or abs(a - b) <= rel * max(1.0, abs(a)), (path, a, b)
    else:
        assert a == b, (path, a, b)


def assert_same_run(py, cp):
    """The two engines' results agree (signals to 1e-9 of their scale, events and metrics)."""
    assert cp.status == py.status and cp.status_time_s == py.status_time_s and cp.message == py.message
    assert np.array_equal(cp.time_s, py.time_s)
    assert set(cp.signals) == set(py.signals)
    for name, ref in py.signals.items():
        scale = max(1.0, float(np.max(np.abs(ref)))) if ref.size else 1.0
        assert np.max(np.abs(cp.signals[name] - ref), initial=0.0) <= 1e-9 * scale, name
    assert cp.events == py.events
    _close(py.metrics, cp.metrics)


class Tape:
    """A sink that records every call (to compare what the sinks see under both engines)."""

    def __init__(self):
        self.calls, self.meta = [], None

    def start(self, meta):
        self.meta = meta

    def step(self, t_s, values):
        self.calls.append(("step", t_s, tuple(values.values())))

    def event(self, ev):
        self.calls.append(("event", ev))

    def finish(self, result):
        self.calls.append(("finish", result.status))


@pytest.mark.parametrize("plant,path,controller", SHIPPED, ids=lambda v: getattr(v, "stem", v))
def test_compiled_equals_python_on_every_shipped_scenario(plant, path, controller):
    sc = load_scenario(path)
    runner = RUNNERS[plant]
    tp, tc = Tape(), Tape()
    py = runner.run(sc, controller, seed=sc.seed, engine="python", sinks=[tp])
    cp = runner.run(sc, controller, seed=sc.seed, sinks=[tc])  # compiled is the default
    assert tp.meta.extra["engine"] == "python" and tc.meta.extra["engine"] == "compiled"
    assert tc.meta.extra["engine_fallback"] is None
    assert_same_run(py, cp)
    assert py.engine == "python" and cp.engine == "compiled"
    assert tc.calls == tp.calls  # same rows, same events, same order, to the sinks
    # without sinks (one kernel call for the whole run): the same numbers again
    assert_same_run(py, runner.run(sc, controller, seed=sc.seed))


class RowTape(Tape):
    """A sink with ``step_row`` (called instead of ``step``)."""

    def step(self, t_s, values):
        raise AssertionError("step_row sinks get step_row")

    def step_row(self, t_s, row):
        self.calls.append(("step", t_s, tuple(float(v) for v in row)))


@pytest.mark.parametrize("plant,path,controller", [SHIPPED[3], SHIPPED[-3]], ids=lambda v: getattr(v, "stem", v))
def test_step_row_and_step_block_sinks_see_the_same_run(plant, path, controller):
    """step_row sinks: the same calls under both engines; step_block sinks (the CLI's SalvageSink):
    blocks of <= 0.1 s under the compiled engine that add up to the same record and events."""
    from aftc_flight.results.recording import SalvageSink

    sc = load_scenario(path)
    runner = RUNNERS[plant]
    rp, rc = RowTape(), RowTape()
    py = runner.run(sc, controller, seed=sc.seed, engine="python", sinks=[rp])
    runner.run(sc, controller, seed=sc.seed, sinks=[rc])
    assert rc.calls == rp.calls and len(rc.calls) > len(py.time_s)

    class Blocks(SalvageSink):
        def step_block(self, t_s, rows):
            assert 1 <= len(t_s) <= 10 and rows.shape == (len(t_s), len(self.meta.signal_names))
            self.n_blocks = getattr(self, "n_blocks", 0) + 1
            super().step_block(t_s, rows)

    sp, sc_ = SalvageSink(), Blocks()
    runner.run(sc, controller, seed=sc.seed, engine="python", sinks=[sp])
    cp = runner.run(sc, controller, seed=sc.seed, sinks=[sc_])
    assert sc_.n_blocks == 1 + (len(cp.time_s) - 2) // 10 + 1
    assert np.array_equal(sp.recorder.time_s, sc_.recorder.time_s)
    a, b = sp.recorder.signals(), sc_.recorder.signals()
    assert all(np.array_equal(a[n], b[n]) for n in a)
    assert sp.events == sc_.events == cp.events


def _pemfc_cfg(name="valve_faults_h2_failure.yaml", **changes):
    sc = load_scenario(ROOT / "pemfc" / name)
    return sc, dataclasses.replace(pemfc_runner.config_from_scenario(sc, sc.seed), **changes)


def test_pemfc_noisy_sensors_and_the_switch_over_agree():
    """Scenario 2 with 1e-3 atm noise on both pressures (low-passed FD residual, pre-drawn noise)."""
    sc, cfg = _pemfc_cfg()
    cfg = dataclasses.replace(cfg, noise_sigma_atm=np.array([1e-3, 1e-3]), bias_atm=np.array([2e-4, -1e-4]),
                              fdi=dataclasses.replace(cfg.fdi, residual_tau_s=pemfc_runner.NOISY_RESIDUAL_TAU_S))
    for controller in ("fbl", "active-ftc"):
        py = pemfc_runner.simulate(cfg, controller, seed=sc.seed)
        cp = pemfc_runner.simulate_compiled(cfg, controller, seed=sc.seed)
        assert_same_run(py, cp)
    assert cp.metrics["failures"] and cp.metrics["failures"][0]["channel"] == "u_h2"
    # a separate (shorter) low-pass on the remaining fault ρ (NOTES.md, switch-over under noise)
    short = dataclasses.replace(cfg, fdi=dataclasses.replace(cfg.fdi, remaining_tau_s=0.2))
    py = pemfc_runner.simulate(short, "active-ftc", seed=sc.seed)
    assert_same_run(py, pemfc_runner.simulate_compiled(short, "active-ftc", seed=sc.seed))
    assert py.metrics["failures"][0]["t_s"] != cp.metrics["failures"][0]["t_s"]  # the option acts
    with pytest.raises(ValueError, match="remaining_tau_s must be >= 0"):
        pemfc_runner.simulate(dataclasses.replace(cfg, fdi=dataclasses.replace(cfg.fdi, remaining_tau_s=-1.0)),
                              "fbl", seed=1)


@pytest.mark.parametrize("mode,amplitude", [("stuck", 1.0), ("float", 1.0), ("loss_of_effectiveness", 0.6),
                                            ("hardover", 0.05)])
def test_pemfc_latching_valve_faults_and_sensor_faults_agree(mode, amplitude):
    """Latching actuator modes (onset latch, redundant switch) and additive sensor faults."""
    from aftc_flight.core import Square, Step

    sc, cfg = _pemfc_cfg("valve_step_faults.yaml")
    limit = amplitude if mode == "hardover" else None
    act = cfg.actuator_faults + ((1, mode, Step(start_s=6.0, amplitude=amplitude, end_s=12.0), limit),)
    sens = ((0, "bias", Step(start_s=3.0, amplitude=0.01), 0),
            (1, "fdi", Square(start_s=9.0, amplitude=0.004, period_s=2.0), 0))
    cfg = dataclasses.replace(cfg, actuator_faults=act, sensor_faults=sens)
    assert pemfc_runner.compiled_unsupported(cfg) is None
    for controller in ("fbl", "active-ftc"):
        assert_same_run(pemfc_runner.simulate(cfg, controller, seed=sc.seed),
                        pemfc_runner.simulate_compiled(cfg, controller, seed=sc.seed))


def test_pemfc_divergence_agrees():
    from pemfc_lfc.pemfc_model import PEMFCParams

    sc, cfg = _pemfc_cfg("valve_step_faults.yaml")
    cfg = dataclasses.replace(cfg, params=dataclasses.replace(PEMFCParams(), drag_fraction=1.0, flow_h2_full_molps=2.0,
                                                              flow_air_full_molps=1.0))
    seen_py, seen_cp = [], []
    py = pemfc_runner.simulate(cfg, "fbl", seed=sc.seed, progress=seen_py.append)
    cp = pemfc_runner.simulate_compiled(cfg, "fbl", seed=sc.seed, progress=seen_cp.append)
    assert py.status == STATUS_DIVERGED
    assert_same_run(py, cp)
    assert seen_cp == seen_py


def test_lfc_noise_bias_drift_initial_state_and_progress_agree():
    from aftc_flight.core import Ramp

    sc = load_scenario(ROOT / "lfc" / "attack_square.yaml")
    cfg = lfc_runner.config_from_scenario(sc, sc.seed)
    sigma = np.full(10, 0.005)
    cfg = dataclasses.replace(cfg, noise_sigma_pu=sigma, bias_pu=np.linspace(0.0, 0.01, 10),
                              x0=np.linspace(-0.01, 0.01, 10),
                              sensor_faults=cfg.sensor_faults
                              + ((5, "drift", Ramp(start_s=6.0, duration_s=4.0, amplitude=0.5), 0),))
    for controller in ("lqr", "resilient"):
        seen_py, seen_cp = [], []
        py = lfc_runner.simulate(cfg, controller, seed=7, progress=seen_py.append)
        cp = lfc_runner.simulate_compiled(cfg, controller, seed=7, progress=seen_cp.append)
        assert py.status == STATUS_OK
        assert_same_run(py, cp)
        assert seen_cp == seen_py and len(seen_cp) == 201


def test_lfc_kernel_with_a_non_identity_output_matrix():
    """The kernel's ``C != I`` residual branch (the shipped model has C = I) against the same
    residual computed the Python way, on one step from a random observer state."""
    from pemfc_lfc.lfc_kernel import N_ROW, lfc_run_steps

    rng = np.random.default_rng(3)
    cfg = NNASConfig(m=1, n=1, theta0=(2.0, 0.5, 0.5), Q=TRACKING_Q, r_floor=2e-5)
    C = np.eye(10) + 0.1 * rng.standard_normal((10, 10))
    x, x_hat = rng.standard_normal(10) * 0.1, rng.standard_normal(10) * 0.1
    mon = np.arange(10, dtype=np.int64)
    outs = []
    for c_identity, Cm in ((False, C), (True, np.eye(10))):
        bank = NNASBank([cfg] * 10)
        det = Detector(0.3, 0.05, 0.5, 0.01, n_channels=10)
        rows = np.zeros((2, N_ROW))
        lfc_run_steps(0, 1, np.array([0.0, 0.01]), x.copy(), x_hat.copy(), np.zeros(10), np.zeros(0, np.int64),
                      np.zeros((0, 2)), np.zeros(10), False, np.zeros((1, 10)), False, Cm, c_identity, mon,
                      bank.dims, bank.params_buffer.copy(), bank.state_buffer.copy(), det.params_buffer.copy(),
                      det.state_buffer.copy(), np.zeros((2, 10)), True, np.eye(10), np.zeros((10, 4)), np.eye(10),
                      np.zeros((10, 2)), np.zeros((10, 10)), np.zeros((2, 2)), 1e9, rows,
                      np.zeros((2, 10), np.int8), np.zeros((2, 10)))
        outs.append(rows[0, 30:40].copy())
    bank = NNASBank([cfg] * 10)
    ref = bank.step_estimates((x - C @ x_hat).tolist())
    assert np.array_equal(outs[0], np.array(ref))
    assert not np.array_equal(outs[0], outs[1])  # the branch matters


def test_lfc_divergence_agrees():
    sc = validate_scenario({"name": "big", "plant": "lfc", "duration_s": 5.0, "seed": 1,
                            "faults": [{"channel": "x3", "mode": "fdi",
                                        "shape": {"type": "step", "start_s": 1.0, "amplitude": 1e5}}]})
    py = lfc_runner.run(sc, "lqr", seed=1, engine="python")
    cp = lfc_runner.run(sc, "lqr", seed=1)
    assert py.status == STATUS_DIVERGED
    assert_same_run(py, cp)


def test_fallbacks_are_recorded_and_unknown_engine_is_refused():
    class Poller(Tape):
        def poll_injections(self, t_s):
            return []

    sc = validate_scenario({"name": "p", "plant": "lfc", "duration_s": 0.5, "seed": 1})
    tape = Poller()
    lfc_runner.run(sc, "lqr", seed=1, sinks=[tape])
    assert tape.meta.extra["engine"] == "python" and "poll" in tape.meta.extra["engine_fallback"]
    noisy = validate_scenario({"name": "n", "plant": "pemfc", "duration_s": 0.5, "seed": 1,
                               "faults": [{"channel": "p_h2", "mode": "noise",
                                           "shape": {"type": "step", "start_s": 0.1, "amplitude": 0.001}}]})
    tape = Tape()
    pemfc_runner.run(noisy, "fbl", seed=1, sinks=[tape])
    assert tape.meta.extra["engine"] == "python" and "noise" in tape.meta.extra["engine_fallback"]
    for runner, ctrl in ((lfc_runner, "lqr"), (pemfc_runner, "fbl")):
        with pytest.raises(ValueError, match="unknown engine 'fast'; known: compiled, python"):
            runner.run(sc if runner is lfc_runner else noisy, ctrl, seed=1, engine="fast")


# The NNAS bank, detector and analyzer the run kernels call are those of aftc_flight.core (one
# implementation, checked against tests/naive.py in tests/core).


def test_without_numba_the_runners_fall_back_to_python():
    import subprocess
    import sys
    import textwrap

    code = textwrap.dedent("""
        import sys
        sys.modules["numba"] = None  # any import of numba raises ImportError
        from aftc_flight.scenario.model import validate_scenario
        from pemfc_lfc import lfc_runner, pemfc_runner
        for runner, plant, ctrl in ((lfc_runner, "lfc", "resilient"), (pemfc_runner, "pemfc", "active-ftc")):
            sc = validate_scenario({"name": "x", "plant": plant, "duration_s": 0.5})
            cfg = runner.config_from_scenario(sc, 0)
            assert "numba unavailable" in runner.compiled_unsupported(cfg), plant
            r = runner.run(sc, ctrl, seed=0)
            assert r.status == "ok" and r.engine == "python", (plant, r.engine)
        print("OK")
    """)
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert "OK" in out.stdout
