"""Compiled active-FTC kernels (aftc_flight.fast.fdi_kernel / ftc_kernel) against the Python reference.

The NNAS bank, the detector and the analyzer have one implementation (``aftc_flight.core``), checked
against ``tests/naive.py`` in ``tests/core``."""

from __future__ import annotations

import math

import numpy as np
import pytest

from aftc_flight.core.analyzer import FaultAnalyzer
from aftc_flight.controllers.filters import SyncFilter
from aftc_flight.fast import fdi_kernel as fk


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


# ---------------------------------------------------------------------------------------------------
# active_ftc_step vs ActiveFTCController.step on inputs recorded from real JSBSim runs
# ---------------------------------------------------------------------------------------------------
from pathlib import Path  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]
CASES = {  # name: (scenario, window in s) -- alarms; declaration + reallocation; gain monitor
    "paper_aileron": ("scenarios/paper/aileron_triangle.yaml", 14.0),
    "right_aileron_stuck": ("scenarios/realistic/aileron_right_stuck.yaml", 13.5),
    "rudder_loe": ("scenarios/realistic/rudder_loe.yaml", 14.0),
}


def _capture(path: str, duration_s: float):
    """Fly the scenario with the Python runner and active FTC, recording what the controller saw.

    Returns ``(make_fresh, steps, result)``: ``make_fresh()`` builds an ActiveFTCController with the same
    arguments, reset with the same trim (the state the run started from); the per-step ``(Measured, FlightCommand,
    ControlOutput, events raised in the step)``, and the RunResult.
    """
    from aftc_flight.flight import runner
    from aftc_flight.flight import setup as flight_setup
    from aftc_flight.scenario import load_scenario

    sc = load_scenario(ROOT / path).model_copy(update={"duration_s": duration_s})
    box: dict = {}
    build = flight_setup.build_controller

    class Recording:
        def __init__(self, inner):
            self.inner = inner
            self.steps = []

        def __getattr__(self, k):
            return getattr(self.inner, k)

        def reset(self, m, trim_surf_rad, trim_throttle):
            self.inner.reset(m, trim_surf_rad, trim_throttle)
            box["reset"] = (m, np.array(trim_surf_rad, dtype=float), float(trim_throttle))

        def step(self, m, cmd):
            out = self.inner.step(m, cmd)
            self.steps.append((m, cmd, out, list(self.inner.events)))
            return out

        def pop_events(self):
            return self.inner.pop_events()

    def recording_build(*a, **k):
        box["args"] = (a, k)
        box["rec"] = Recording(build(*a, **k))
        return box["rec"]

    flight_setup.build_controller = recording_build
    try:
        res = runner.run(sc, "active-ftc")
    finally:
        flight_setup.build_controller = build
    a, k = box["args"]

    def make_fresh():
        c = build(*a, **k)
        c.reset(*box["reset"])
        return c

    make_fresh.build_args = (a, k)
    make_fresh.reset_args = box["reset"]
    return make_fresh, box["rec"].steps, res


@pytest.fixture(scope="module")
def recorded():
    return {name: _capture(path, d) for name, (path, d) in CASES.items()}


def _replay(fresh, steps):
    """Open-loop replay of the recorded inputs through CompiledActiveFTC; returns the worst |Δu|, the
    worst diagnostic difference, the alarm/failed flag mismatches and both Event lists."""
    from aftc_flight.fast.ftc_kernel import CompiledActiveFTC

    c = CompiledActiveFTC.from_controller(fresh)
    du = dd = 0.0
    flag_mismatch = 0
    ev_ref, ev_got = [], []
    for m, cmd, ref, evs in steps:
        o = c.step(m, cmd)
        du = max(du, float(np.max(np.abs(o.surf_cmd_rad - ref.surf_cmd_rad))), abs(o.throttle_cmd - ref.throttle_cmd))
        assert o.diagnostics.keys() == ref.diagnostics.keys()
        for key, v in ref.diagnostics.items():
            if key.startswith(("alarm_", "failed_")):
                flag_mismatch += v != o.diagnostics[key]
            else:
                dd = max(dd, abs(v - o.diagnostics[key]))
        ev_ref += evs
        ev_got += c.pop_events()
    return du, dd, flag_mismatch, ev_ref, ev_got, c


@pytest.mark.jsbsim
@pytest.mark.parametrize("case", list(CASES))
def test_active_ftc_step_replays_the_reference(recorded, case):
    """Same recorded inputs to both: |Δu| <= 1e-9 rad, same alarm/failed flags, the same Events.

    Note: the noise-free paper case's open-loop replay amplifies any difference by ~1.2x per step
    (the compensation's effect on the residual is not fed back by the aircraft in a replay), so it
    passes only because the kernel's arithmetic is the reference's, bit for bit (the matrix products
    use the same BLAS call as numpy's ``@``).
    """
    make_fresh, steps, res = recorded[case]
    assert res.status == "ok" and len(steps) > 1500
    du, dd, flags, ev_ref, ev_got, _ = _replay(make_fresh(), steps)
    assert du <= 1e-9
    assert dd <= 1e-7  # deg (record units)
    assert flags == 0
    assert ev_got == ev_ref
    kinds = {e.kind for e in ev_ref}
    assert "detection" in kinds and "isolation" in kinds
    if case == "right_aileron_stuck":
        assert {"failure_declared", "reconfiguration"} <= kinds
        assert any("aileron_right declared failed" in e.text for e in ev_ref)
    if case == "rudder_loe":
        assert any("effectiveness" in e.text and e.channel == "rudder" for e in ev_ref)


@pytest.mark.jsbsim
def test_reallocation_state_follows_the_reference(recorded):
    from aftc_flight.fast import ftc_kernel as F

    make_fresh, steps, _ = recorded["right_aileron_stuck"]
    ref = make_fresh()  # advanced by the Python replay below, next to the kernel
    c = F.CompiledActiveFTC.from_controller(ref)
    for m, cmd, _, _ in steps:
        ref.step(m, cmd)
        c.step(m, cmd)
    assert c.failed_surfaces == ("aileron_right",)
    assert [s for s in ref.allocator.failed] == ["aileron_right"]
    np.testing.assert_allclose(c.gain_error, ref.gain_error, rtol=0, atol=1e-12)
    np.testing.assert_allclose(c.last_residual, ref.last_residual, rtol=0, atol=1e-12)


@pytest.mark.jsbsim
def test_compiled_active_ftc_flies_the_same_closed_loop(recorded):
    """CompiledActiveFTC as the runner's controller: the same signals and Events as the reference run."""
    from aftc_flight.fast.ftc_kernel import CompiledActiveFTC
    from aftc_flight.flight import runner
    from aftc_flight.flight import setup as flight_setup
    from aftc_flight.scenario import load_scenario

    path, d = CASES["right_aileron_stuck"]
    ref = recorded["right_aileron_stuck"][2]
    sc = load_scenario(ROOT / path).model_copy(update={"duration_s": d})
    build = flight_setup.build_controller
    flight_setup.build_controller = lambda *a, **k: CompiledActiveFTC.from_controller(build(*a, **k))
    try:
        res = runner.run(sc, "active-ftc")
    finally:
        flight_setup.build_controller = build
    assert res.status == ref.status == "ok"
    assert res.events == ref.events
    worst = max(float(np.max(np.abs(res.signals[k] - ref.signals[k]))) for k in ref.signals)
    assert worst <= 1e-6


@pytest.mark.jsbsim
def test_bad_input_gives_the_reference_error(recorded):
    """A NaN surface position: the reference's surface detector raises; the kernel stops there and
    CompiledActiveFTC raises the same one-line ValueError. No flags: no Events."""
    import dataclasses

    from aftc_flight.fast import ftc_kernel as F

    make_fresh, steps, _ = recorded["paper_aileron"]
    m, cmd, _, _ = steps[0]
    c = F.CompiledActiveFTC.from_controller(make_fresh())
    assert c.events_from_flags(0.0, None, None, np.zeros(F.N_FLAGS)) == []
    pos = m.surf_pos_rad.copy()
    pos[3] = math.nan
    bad = dataclasses.replace(m, surf_pos_rad=pos)
    with pytest.raises(ValueError) as ref_err:
        make_fresh().step(bad, cmd)
    with pytest.raises(ValueError) as got_err:
        c.step(bad, cmd)
    assert str(got_err.value) == str(ref_err.value)
    assert "stabilator_right" in str(ref_err.value)
    with pytest.raises(TypeError, match="ActiveFTCController"):
        F.pack_active_ftc(object())


@pytest.mark.jsbsim
def test_nnas_raise_mode_error_through_the_kernel(recorded):
    """NNASConfig(nonfinite="raise") in the controller: a singular-free NaN residual (NaN angular
    acceleration) stops the kernel with the core's message, from the flags alone."""
    import dataclasses

    from aftc_flight.core import NNASBank, NNASConfig
    from aftc_flight.fast import ftc_kernel as F

    make_fresh, steps, _ = recorded["paper_aileron"]
    m, cmd, _, _ = steps[0]
    ref = make_fresh()
    ref.nnas = NNASBank([NNASConfig(**{**ref._nnas_cfg.__dict__, "nonfinite": "raise"})] * 3)
    c = F.CompiledActiveFTC.from_controller(ref)
    acc = m.omega_dot_radps2.copy()
    acc[1] = math.nan
    bad = dataclasses.replace(m, omega_dot_radps2=acc)
    with pytest.raises(ValueError) as ref_err:
        ref.step(bad, cmd)
    with pytest.raises(ValueError) as got_err:
        c.step(bad, cmd)
    assert str(got_err.value) == str(ref_err.value)
    assert c.flags[F.F_ERROR] == F.ERR_NNAS


@pytest.mark.jsbsim
@pytest.mark.parametrize("case, variant, expect", [
    ("right_aileron_stuck", {"compensate": "isolated", "actuator_lead": False}, "declared failed"),
    ("right_aileron_stuck", {"surface_monitor": False, "gain_window_s": 0.0}, "fault alarm on aileron"),
    ("right_aileron_stuck", {"reallocation": False}, "fault alarm on aileron"),
    # Algorithm 1 made eager (tolerance 1e-4 rad, 0.05 s; with the shipped settings its tolerance of
    # 2 x threshold is never held by the remaining fault in these windows, the position monitor
    # declares): declaration with reallocation before the position monitor's ...
    ("right_aileron_stuck", {"analyzer_tol_rad": 1e-4}, "compensation did not cancel it"),
    # ... and, with a huge mismatch, none: compensation switched off, no reallocation
    ("right_aileron_stuck", {"analyzer_tol_rad": 1e-4, "surface_mismatch_rad": 1.0},
     "no surface departs from its command"),
    ("rudder_loe", {"analyzer_tol_rad": 1e-4, "thresholds_deg": 0.3}, "no surface departs from its command"),
    # step 8 switched off (the seed's switch-off after a declaration): position-monitor and Algorithm 1
    # declarations, and the "no surface departs" branch, each with the setting off
    ("right_aileron_stuck", {"compensate_after_declaration": False}, "declared failed"),
    ("right_aileron_stuck", {"analyzer_tol_rad": 1e-4, "compensate_after_declaration": False},
     "compensation did not cancel it"),
    ("right_aileron_stuck", {"analyzer_tol_rad": 1e-4, "surface_mismatch_rad": 1.0,
                             "compensate_after_declaration": False}, "no surface departs from its command"),
    # thresholds 0.3 deg: alarms raised and cleared many times in turbulence
    ("rudder_loe", {"thresholds_deg": 0.3}, "alarm cleared on aileron"),
])
def test_non_default_settings_replay(recorded, case, variant, expect):
    """Settings the shipped scenarios do not use (FDISettings switches, constructor arguments), replayed
    on recorded inputs through both controllers: |du| <= 1e-9 rad, same flags and Events."""
    import dataclasses

    from aftc_flight.controllers.active_ftc import ActiveFTCController
    from aftc_flight.controllers.defaults import DEFAULT_FDI
    from aftc_flight.fast.ftc_kernel import CompiledActiveFTC

    make_fresh, steps, _ = recorded[case]
    ref0 = make_fresh()
    th = ref0.thresholds_rad if "thresholds_deg" not in variant else np.full(3, math.radians(variant["thresholds_deg"]))
    kw = dict(actuator=ref0.actuator, accel_filter=ref0.accel_filter, thresholds_rad=th,
              reallocation=variant.get("reallocation", True))
    fdi = dataclasses.replace(DEFAULT_FDI, **{k: v for k, v in variant.items()
                                              if k not in ("reallocation", "thresholds_deg", "analyzer_tol_rad")})
    args = (ref0.model, ref0.allocator.config, ref0.dt_s)
    ref = ActiveFTCController(*args, fdi=fdi, **kw)
    ref.reset(*make_fresh.reset_args)
    if "analyzer_tol_rad" in variant:
        twin = ActiveFTCController(*args, fdi=fdi, **kw)
        twin.reset(*make_fresh.reset_args)
        for c in (ref, twin):
            c.analyzer = FaultAnalyzer(np.full(3, variant["analyzer_tol_rad"]), 0.05, c.dt_s,
                                       on_failure=lambda i, t, c=c: c._pending.append(i), names=c.channels)
        got = CompiledActiveFTC.from_controller(twin)
    else:
        got = CompiledActiveFTC(*args, fdi=fdi, **kw)  # the drop-in's own constructor
        got.reset(*make_fresh.reset_args)
    du = 0.0
    ev_ref, ev_got = [], []
    for m, cmd, _, _ in steps:
        a, b = ref.step(m, cmd), got.step(m, cmd)
        du = max(du, float(np.max(np.abs(a.surf_cmd_rad - b.surf_cmd_rad))))
        assert [a.diagnostics[k] for k in a.diagnostics if k.startswith(("alarm_", "failed_"))] == \
            [b.diagnostics[k] for k in a.diagnostics if k.startswith(("alarm_", "failed_"))]
        ev_ref += ref.pop_events()
        ev_got += got.pop_events()
    assert du <= 1e-9
    assert ev_got == ev_ref
    assert any(expect in e.text for e in ev_ref)


@pytest.mark.jsbsim
def test_pack_mid_run_continues_like_the_reference(recorded):
    """pack_active_ftc of a controller in the middle of a run (alarms on, a surface declared, the
    re-ganged allocator active) carries every state: both continue with the same outputs and Events."""
    from aftc_flight.fast.ftc_kernel import CompiledActiveFTC

    make_fresh, steps, _ = recorded["right_aileron_stuck"]
    ref = make_fresh()
    t_decl = next(e.t_s for _, _, _, evs in steps for e in evs if e.kind == "failure_declared")
    k0 = next(k for k, (m, _, _, _) in enumerate(steps) if m.t_s > t_decl + 0.2)
    for m, cmd, _, _ in steps[:k0]:
        ref.step(m, cmd)
    ref.pop_events()
    assert ref.allocator.reconfigured and any(ref._prev_alarm)
    got = CompiledActiveFTC.from_controller(ref)  # packed copies: the reference itself continues
    du = 0.0
    for m, cmd, _, _ in steps[k0:]:
        a, b = ref.step(m, cmd), got.step(m, cmd)
        du = max(du, float(np.max(np.abs(a.surf_cmd_rad - b.surf_cmd_rad))))
        assert a.diagnostics == pytest.approx(b.diagnostics, abs=1e-9)
        assert ref.pop_events() == got.pop_events()
    assert du <= 1e-12


def _replay_reference(make_fresh, steps, **fdi_changes):
    """The Python reference on the recorded inputs with FDISettings changes; returns the controller and
    per step (t, residual, surface command, reported aileron fault estimate in deg)."""
    import dataclasses

    from aftc_flight.controllers.active_ftc import ActiveFTCController
    from aftc_flight.controllers.defaults import DEFAULT_FDI

    ref0 = make_fresh()
    ref = ActiveFTCController(ref0.model, ref0.allocator.config, ref0.dt_s,
                              fdi=dataclasses.replace(DEFAULT_FDI, **fdi_changes), actuator=ref0.actuator,
                              accel_filter=ref0.accel_filter, thresholds_rad=ref0.thresholds_rad)
    ref.reset(*make_fresh.reset_args)
    rows = []
    for m, cmd, _, _ in steps:
        o = ref.step(m, cmd)
        rows.append((m.t_s, ref.last_residual.copy(), o.surf_cmd_rad.copy(), o.diagnostics["fault_est_aileron_deg"]))
    return ref, rows


@pytest.mark.jsbsim
def test_declared_surface_is_modelled_and_compensation_stays_on(recorded):
    """Step 8: after aileron_right is declared, the residual (4.20) uses its measured position, so the
    stuck surface's ~5 deg leave the aileron residual; the aileron compensation stays on (the commands
    differ from the seed's switch-off). With the setting off the residual keeps the stuck fault and the
    channel's compensation is off. Same inputs (recorded), open loop."""
    make_fresh, steps, _ = recorded["right_aileron_stuck"]
    on, rows_on = _replay_reference(make_fresh, steps)
    off, rows_off = _replay_reference(make_fresh, steps, compensate_after_declaration=False)
    t_decl = next(e.t_s for _, _, _, evs in steps for e in evs if e.kind == "failure_declared")
    for c in (on, off):
        assert c._surf_failed == [False, True, False, False, False, False] and c._failed_ch[0]
    assert on._comp_off == [False, False, False] and off._comp_off == [True, False, False]
    after = [k for k, row in enumerate(rows_on) if row[0] > t_decl + 0.2]
    assert len(after) > 50
    r_on = np.array([rows_on[k][1][0] for k in after])
    r_off = np.array([rows_off[k][1][0] for k in after])
    assert np.sqrt(np.mean(r_on ** 2)) < 0.25 * np.sqrt(np.mean(r_off ** 2))
    assert np.sqrt(np.mean(r_off ** 2)) > math.radians(2.0)  # the stuck surface still in the residual
    du = max(float(np.max(np.abs(rows_on[k][2] - rows_off[k][2]))) for k in after)
    assert du > math.radians(0.1)
    before = [k for k, row in enumerate(rows_on) if row[0] < t_decl]
    assert all(np.array_equal(rows_on[k][2], rows_off[k][2]) for k in before)  # identical until then
    # the reported estimate adds the declared surface's part back: it still shows the whole fault
    late = [k for k, row in enumerate(rows_on) if row[0] > t_decl + 0.5]
    fe_on = np.array([rows_on[k][3] for k in late])
    fe_off = np.array([rows_off[k][3] for k in late])
    assert np.median(np.abs(fe_off)) > 2.0
    assert np.median(np.abs(fe_on - fe_off)) < 0.2 * np.median(np.abs(fe_off))


@pytest.mark.jsbsim
def test_no_surface_departs_keeps_the_seed_switch_off(recorded):
    """Algorithm 1 declares the aileron channel while no surface departs by the mismatch (1 rad): the
    seed's rule holds with compensate_after_declaration on: compensation off, nothing reallocated."""
    make_fresh, steps, _ = recorded["right_aileron_stuck"]
    ref0 = make_fresh()
    import dataclasses

    from aftc_flight.controllers.active_ftc import ActiveFTCController
    from aftc_flight.controllers.defaults import DEFAULT_FDI

    fdi = dataclasses.replace(DEFAULT_FDI, surface_mismatch_rad=1.0)
    assert fdi.compensate_after_declaration
    ref = ActiveFTCController(ref0.model, ref0.allocator.config, ref0.dt_s, fdi=fdi, actuator=ref0.actuator,
                              accel_filter=ref0.accel_filter, thresholds_rad=ref0.thresholds_rad)
    ref.reset(*make_fresh.reset_args)
    ref.analyzer = FaultAnalyzer(np.full(3, 1e-4), 0.05, ref.dt_s,
                                 on_failure=lambda i, t: ref._pending.append(i), names=ref.channels)
    for m, cmd, _, _ in steps:
        ref.step(m, cmd)
    assert ref._failed_ch[0] and ref._comp_off[0]
    assert not any(ref._surf_failed) and not ref.allocator.reconfigured


@pytest.mark.jsbsim

@pytest.mark.jsbsim
@pytest.mark.parametrize("keep", [True, False])
def test_analyzer_on_an_already_declared_surface(recorded, keep):
    """Algorithm 1 (tolerance 1e-9 rad, 1.0 s: later than the position monitor's 0.5 s) declares the
    aileron channel after aileron_right was declared: with compensate_after_declaration the channel
    keeps its compensation (its fault is the declared surface's, now modelled), without it stays off.
    Kernel and reference: same commands, flags and Events."""
    import dataclasses

    from aftc_flight.controllers.active_ftc import ActiveFTCController
    from aftc_flight.controllers.defaults import DEFAULT_FDI
    from aftc_flight.fast.ftc_kernel import CompiledActiveFTC

    make_fresh, steps, _ = recorded["right_aileron_stuck"]
    ref0 = make_fresh()
    fdi = dataclasses.replace(DEFAULT_FDI, compensate_after_declaration=keep)
    kw = dict(fdi=fdi, actuator=ref0.actuator, accel_filter=ref0.accel_filter, thresholds_rad=ref0.thresholds_rad)
    ctrls = []
    for _ in range(2):
        c = ActiveFTCController(ref0.model, ref0.allocator.config, ref0.dt_s, **kw)
        c.reset(*make_fresh.reset_args)
        c.analyzer = FaultAnalyzer(np.full(3, 1e-9), 1.0, c.dt_s,
                                   on_failure=lambda i, t, c=c: (c._pending.append(i), hits.append(t)),
                                   names=c.channels)
        ctrls.append(c)
    hits: list = []
    ref, got = ctrls[0], CompiledActiveFTC.from_controller(ctrls[1])
    du = 0.0
    ev_ref, ev_got = [], []
    for m, cmd, _, _ in steps:
        a, b = ref.step(m, cmd), got.step(m, cmd)
        du = max(du, float(np.max(np.abs(a.surf_cmd_rad - b.surf_cmd_rad))))
        ev_ref += ref.pop_events()
        ev_got += got.pop_events()
    t_decl = [e.t_s for e in ev_ref if e.kind == "failure_declared"]
    assert len(t_decl) == 1 and hits and hits[0] > t_decl[0]  # the analyzer came second, no new Event
    assert ref._failed_ch[0] and ref._surf_failed[1]
    assert ref._comp_off == [not keep, False, False]
    assert du <= 1e-9 and ev_got == ev_ref
