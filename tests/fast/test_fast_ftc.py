"""The active FTC (aftc_flight.controllers.active_ftc, one implementation: the kernels of ftc_kernel) on
inputs recorded from real JSBSim flights: compiled and uncompiled runs of the same source agree, and the
behaviour of steps 5, 8 and 9 (analyzer, declared surface modelled, seed switch-off) holds.

The NNAS bank, the detector and the analyzer (``aftc_flight.core``) are checked against ``tests/naive.py``
in ``tests/core``."""

from __future__ import annotations

import math

import numpy as np
import pytest

from aftc_flight.controllers.filters import SyncFilter
from aftc_flight.controllers import sync_kernel as fk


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
# the active FTC on inputs recorded from real JSBSim runs
# ---------------------------------------------------------------------------------------------------
from pathlib import Path  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]
CASES = {  # name: (scenario, window in s) -- alarms; declaration + reallocation; gain monitor
    "paper_aileron": ("scenarios/paper/aileron_triangle.yaml", 14.0),
    "right_aileron_stuck": ("scenarios/realistic/aileron_right_stuck.yaml", 13.5),
    "rudder_loe": ("scenarios/realistic/rudder_loe.yaml", 14.0),
}


def _capture(path: str, duration_s: float):
    """Fly the scenario with the active FTC (compiled) stepped from the loop, recording what it saw.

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


def _make(make_fresh, *, engine="compiled", fdi_changes=None, **kw):
    """A new ActiveFTCController with the recorded run's arguments (FDISettings and constructor changes
    applied), reset with the recorded trim."""
    import dataclasses

    from aftc_flight.controllers.active_ftc import ActiveFTCController

    ref0 = make_fresh()
    args = dict(fdi=dataclasses.replace(ref0.fdi, **(fdi_changes or {})), actuator=ref0.actuator,
                accel_filter=ref0.accel_filter, thresholds_rad=ref0.thresholds_rad)
    args.update(kw)
    c = ActiveFTCController(ref0.model, ref0.allocator.config, ref0.dt_s, engine=engine, **args)
    c.reset(*make_fresh.reset_args)
    return c


def _replay(c, steps):
    """Open-loop replay of the recorded inputs through ``c``: per step the output and the Events."""
    rows = []
    for m, cmd, _, _ in steps:
        o = c.step(m, cmd)
        rows.append((o, c.pop_events(), c.flags.copy(), c.last_residual.copy()))
    return rows


def _compare(a_rows, b_rows):
    """Worst |Δu| (rad), worst diagnostic difference (record units), alarm/failed flag mismatches, and
    whether the Events are the same."""
    du = dd = 0.0
    mism = 0
    for (a, ea, _, _), (b, eb, _, _) in zip(a_rows, b_rows, strict=True):
        du = max(du, float(np.max(np.abs(a.surf_cmd_rad - b.surf_cmd_rad))), abs(a.throttle_cmd - b.throttle_cmd))
        assert a.diagnostics.keys() == b.diagnostics.keys()
        for key, v in a.diagnostics.items():
            if key.startswith(("alarm_", "failed_")):
                mism += v != b.diagnostics[key]
            else:
                dd = max(dd, abs(v - b.diagnostics[key]))
    same_events = [e for r in a_rows for e in r[1]] == [e for r in b_rows for e in r[1]]
    return du, dd, mism, same_events


@pytest.mark.jsbsim
@pytest.mark.parametrize("case", list(CASES))
def test_compiled_and_uncompiled_agree_on_recorded_inputs(recorded, case):
    """The recorded closed-loop outputs (compiled kernel) and an uncompiled replay of the same kernel
    source: |Δu| <= 1e-9 rad, diagnostics 1e-7 deg, the same alarm/failed flags and Events.

    The noise-free paper case's open-loop replay amplifies any difference by ~1.2x per step (the
    compensation's effect on the residual is not fed back by the aircraft in a replay), so it passes
    only because numba's arithmetic and Python's are the same, operation for operation."""
    make_fresh, steps, res = recorded[case]
    assert res.status == "ok" and len(steps) > 1500
    got = _replay(_make(make_fresh, engine="python"), steps)
    ev_rec = [e for _, _, _, evs in steps for e in evs]
    du = dd = 0.0
    mism = 0
    for (m, cmd, ref, _), (o, _, _, _) in zip(steps, got, strict=True):
        du = max(du, float(np.max(np.abs(o.surf_cmd_rad - ref.surf_cmd_rad))), abs(o.throttle_cmd - ref.throttle_cmd))
        for key, v in ref.diagnostics.items():
            if key.startswith(("alarm_", "failed_")):
                mism += v != o.diagnostics[key]
            else:
                dd = max(dd, abs(v - o.diagnostics[key]))
    assert du <= 1e-9
    assert dd <= 1e-7
    assert mism == 0
    assert [e for r in got for e in r[1]] == ev_rec
    kinds = {e.kind for e in ev_rec}
    assert "detection" in kinds and "isolation" in kinds
    if case == "right_aileron_stuck":
        assert {"failure_declared", "reconfiguration"} <= kinds
        assert any("aileron_right declared failed" in e.text for e in ev_rec)
    if case == "rudder_loe":
        assert any("effectiveness" in e.text and e.channel == "rudder" for e in ev_rec)


@pytest.mark.jsbsim
def test_reallocation_state_by_name(recorded):
    """After the right aileron's declaration: the named state says so (surface and channel failed,
    compensation kept on), the same in both engines."""
    make_fresh, steps, _ = recorded["right_aileron_stuck"]
    a, b = _make(make_fresh), _make(make_fresh, engine="python")
    _replay(a, steps)
    _replay(b, steps)
    for c in (a, b):
        assert c.failed_surfaces == ("aileron_right",)
        assert c.failed_channels == ("aileron",) and c.compensation_off == ()
    np.testing.assert_allclose(a.gain_error, b.gain_error, rtol=0, atol=1e-12)
    np.testing.assert_allclose(a.last_residual, b.last_residual, rtol=0, atol=1e-12)


@pytest.mark.jsbsim
def test_python_engine_flies_the_same_closed_loop(recorded):
    """The reference loop (engine="python": every kernel uncompiled) against the compiled run: the same
    status and Events, signals within 1e-6."""
    from aftc_flight.flight import runner
    from aftc_flight.scenario import load_scenario

    path, d = CASES["right_aileron_stuck"]
    ref = recorded["right_aileron_stuck"][2]
    sc = load_scenario(ROOT / path).model_copy(update={"duration_s": d})
    res = runner.run(sc, "active-ftc", engine="python")
    assert res.engine == "python"
    assert res.status == ref.status == "ok"
    assert res.events == ref.events
    worst = max(float(np.max(np.abs(res.signals[k] - ref.signals[k]))) for k in ref.signals)
    assert worst <= 1e-6


@pytest.mark.jsbsim
def test_bad_input_is_one_line_and_no_events(recorded):
    """A NaN surface position: the surface detector's input is not finite; the kernel stops there and
    the controller raises a one-line ValueError naming the surface. No flags: no Events."""
    import dataclasses

    from aftc_flight.controllers import ftc_kernel as F

    make_fresh, steps, _ = recorded["paper_aileron"]
    m, cmd, _, _ = steps[0]
    c = _make(make_fresh)
    assert c.events_from_flags(0.0, np.zeros(F.N_FLAGS)) == []
    pos = m.surf_pos_rad.copy()
    pos[3] = math.nan
    bad = dataclasses.replace(m, surf_pos_rad=pos)
    for engine in ("compiled", "python"):
        with pytest.raises(ValueError) as err:
            _make(make_fresh, engine=engine).step(bad, cmd)
        assert "stabilator_right" in str(err.value) and "\n" not in str(err.value)
    with pytest.raises(ValueError, match="engine"):
        _make(make_fresh, engine="fast")


@pytest.mark.jsbsim
def test_nnas_raise_mode_error_through_the_kernel(recorded):
    """NNAS parameters with nonfinite="raise": a NaN residual (NaN angular acceleration) stops the kernel
    with the core's message, from the flags alone."""
    import dataclasses

    from aftc_flight.core import NNASBank, NNASConfig
    from aftc_flight.controllers import ftc_kernel as F

    make_fresh, steps, _ = recorded["paper_aileron"]
    m, cmd, _, _ = steps[0]
    c = _make(make_fresh)
    fdi = c.fdi
    bank = NNASBank([NNASConfig(m=1, n=1, theta0=fdi.theta0, P0=fdi.P0, R0=fdi.R0, eta=fdi.eta, Q=fdi.Q,
                                nonfinite="raise")] * 3)
    c.Pf[F.PF_NNAS:F.PF_NNAS + F.N_PNNAS] = bank.params_buffer
    acc = m.omega_dot_radps2.copy()
    acc[1] = math.nan
    bad = dataclasses.replace(m, omega_dot_radps2=acc)
    with pytest.raises(ValueError, match=r"^NNASBank.step_estimates: non-finite residual or state on channel \d \(residual nan\)$"):
        c.step(bad, cmd)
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
def test_non_default_settings_both_engines(recorded, case, variant, expect):
    """Settings the shipped scenarios do not use (FDISettings switches, constructor arguments), replayed
    on recorded inputs compiled and uncompiled: |du| <= 1e-9 rad, same flags and Events, and the
    branch the setting selects is taken (its Event)."""
    make_fresh, steps, _ = recorded[case]
    kw = {}
    if "thresholds_deg" in variant:
        kw["thresholds_rad"] = np.full(3, math.radians(variant["thresholds_deg"]))
    if "reallocation" in variant:
        kw["reallocation"] = variant["reallocation"]
    if "analyzer_tol_rad" in variant:
        kw.update(analyzer_tolerance_rad=variant["analyzer_tol_rad"], analyzer_confirmation_s=0.05)
    fdi = {k: v for k, v in variant.items() if k not in ("reallocation", "thresholds_deg", "analyzer_tol_rad")}
    a = _replay(_make(make_fresh, fdi_changes=fdi, **kw), steps)
    b = _replay(_make(make_fresh, engine="python", fdi_changes=fdi, **kw), steps)
    du, _, mism, same_events = _compare(a, b)
    assert du <= 1e-9 and mism == 0 and same_events
    assert any(expect in e.text for r in a for e in r[1])


@pytest.mark.jsbsim
def test_declared_surface_is_modelled_and_compensation_stays_on(recorded):
    """Step 8: after aileron_right is declared, the residual (4.20) uses its measured position, so the
    stuck surface's ~5 deg leave the aileron residual; the aileron compensation stays on (the commands
    differ from the seed's switch-off). With the setting off the residual keeps the stuck fault and the
    channel's compensation is off. Same inputs (recorded), open loop."""
    make_fresh, steps, _ = recorded["right_aileron_stuck"]
    on = _make(make_fresh)
    off = _make(make_fresh, fdi_changes={"compensate_after_declaration": False})
    rows_on = [(m.t_s, r) for (m, *_), r in zip(steps, _replay(on, steps))]
    rows_off = [(m.t_s, r) for (m, *_), r in zip(steps, _replay(off, steps))]
    t_decl = next(e.t_s for _, _, _, evs in steps for e in evs if e.kind == "failure_declared")
    for c in (on, off):
        assert c.failed_surfaces == ("aileron_right",) and c.failed_channels == ("aileron",)
    assert on.compensation_off == () and off.compensation_off == ("aileron",)
    after = [k for k, (t, _) in enumerate(rows_on) if t > t_decl + 0.2]
    assert len(after) > 50
    r_on = np.array([rows_on[k][1][3][0] for k in after])
    r_off = np.array([rows_off[k][1][3][0] for k in after])
    assert np.sqrt(np.mean(r_on ** 2)) < 0.25 * np.sqrt(np.mean(r_off ** 2))
    assert np.sqrt(np.mean(r_off ** 2)) > math.radians(2.0)  # the stuck surface still in the residual
    du = max(float(np.max(np.abs(rows_on[k][1][0].surf_cmd_rad - rows_off[k][1][0].surf_cmd_rad))) for k in after)
    assert du > math.radians(0.1)
    before = [k for k, (t, _) in enumerate(rows_on) if t < t_decl]
    assert all(np.array_equal(rows_on[k][1][0].surf_cmd_rad, rows_off[k][1][0].surf_cmd_rad) for k in before)
    # the reported estimate adds the declared surface's part back: it still shows the whole fault
    late = [k for k, (t, _) in enumerate(rows_on) if t > t_decl + 0.5]
    fe_on = np.array([rows_on[k][1][0].diagnostics["fault_est_aileron_deg"] for k in late])
    fe_off = np.array([rows_off[k][1][0].diagnostics["fault_est_aileron_deg"] for k in late])
    assert np.median(np.abs(fe_off)) > 2.0
    assert np.median(np.abs(fe_on - fe_off)) < 0.2 * np.median(np.abs(fe_off))


@pytest.mark.jsbsim
def test_no_surface_departs_keeps_the_seed_switch_off(recorded):
    """Algorithm 1 declares the aileron channel while no surface departs by the mismatch (1 rad): the
    seed's rule holds with compensate_after_declaration on: compensation off, nothing reallocated."""
    make_fresh, steps, _ = recorded["right_aileron_stuck"]
    c = _make(make_fresh, fdi_changes={"surface_mismatch_rad": 1.0}, analyzer_tolerance_rad=1e-4,
              analyzer_confirmation_s=0.05)
    assert c.fdi.compensate_after_declaration
    _replay(c, steps)
    assert c.failed_channels == ("aileron",) and c.compensation_off == ("aileron",)
    assert c.failed_surfaces == ()


@pytest.mark.jsbsim
@pytest.mark.parametrize("keep", [True, False])
def test_analyzer_on_an_already_declared_surface(recorded, keep):
    """Algorithm 1 (tolerance 1e-9 rad, 1.0 s: later than the position monitor's 0.5 s) declares the
    aileron channel after aileron_right was declared: with compensate_after_declaration the channel
    keeps its compensation (its fault is the declared surface's, now modelled), without it stays off.
    No second declaration Event; both engines the same."""
    from aftc_flight.controllers import ftc_kernel as F

    make_fresh, steps, _ = recorded["right_aileron_stuck"]
    kw = dict(fdi_changes={"compensate_after_declaration": keep}, analyzer_tolerance_rad=1e-9,
              analyzer_confirmation_s=1.0)
    c = _make(make_fresh, **kw)
    a = _replay(c, steps)
    b = _replay(_make(make_fresh, engine="python", **kw), steps)
    hits = [m.t_s for (m, *_), r in zip(steps, a) if r[2][F.F_AN_RESULT] == F.AN_ALREADY]
    t_decl = [e.t_s for r in a for e in r[1] if e.kind == "failure_declared"]
    assert len(t_decl) == 1 and hits and hits[0] > t_decl[0]  # the analyzer came second, no new Event
    assert c.failed_channels == ("aileron",) and c.failed_surfaces == ("aileron_right",)
    assert c.compensation_off == (() if keep else ("aileron",))
    du, _, mism, same_events = _compare(a, b)
    assert du <= 1e-9 and mism == 0 and same_events
