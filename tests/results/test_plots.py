"""The PNG plots of ``aftc_flight.results.plots`` (issue 15, item 5), tested on their matplotlib artists.

The figures are caught by replacing the module's ``_save`` (so ``write_plots``, the entry point the CLI
calls, builds them exactly as it would) and inspected before they are written. Every run here is a
synthetic ``RunResult``: no JSBSim, a few seconds in all.
"""

from __future__ import annotations

import math

import matplotlib
import numpy as np
import pytest

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
from matplotlib.collections import PolyCollection  # noqa: E402
from matplotlib.patches import Polygon, Rectangle  # noqa: E402

from aftc_flight.results import plots  # noqa: E402
from aftc_flight.runtime import Event, RunResult  # noqa: E402
from aftc_flight.scenario.model import validate_scenario  # noqa: E402

DT = 0.05
T_END = 20.0
ONSET, END = 5.0, 15.0  # the scenario's triangle aileron fault
DIVERGED_AT = 15.0
THRESHOLDS = {"active-ftc": {"aileron": 2.0, "elevator": 1.5, "rudder": 1.5}}
FDI = {"ndi": (), "indi": (), "active-ftc": ("aileron", "elevator", "rudder")}
SURFACES = ("aileron_left", "aileron_right")


def _scenario():
    return validate_scenario({
        "name": "synthetic", "plant": "yf22", "duration_s": T_END, "controllers": ["ndi", "indi", "active-ftc"],
        "faults": [{"channel": "aileron", "mode": "bias",
                    "shape": {"type": "triangle", "start_s": ONSET, "rise_s": 5, "fall_s": 5, "amplitude_deg": 10}}],
    })


def _triangle(t):
    return np.clip(10.0 - 2.0 * np.abs(t - 10.0), 0.0, None) * ((t >= ONSET) & (t <= END))


def _wrap180(x):
    return (np.asarray(x) + 180.0) % 360.0 - 180.0


def _yf22_run(controller: str, *, diverge: bool = False, stuck_q: bool = False, events=()) -> RunResult:
    t = np.arange(0.0, (DIVERGED_AT if diverge else T_END) + DT / 2, DT)
    mu_cmd = np.where((t >= 2) & (t < 8), 20.0, 0.0)
    alpha_cmd = np.full_like(t, 2.6)
    fault = _triangle(t)
    sig = {
        "alpha_cmd_deg": alpha_cmd, "beta_cmd_deg": np.zeros_like(t), "mu_cmd_deg": mu_cmd,
        "vt_cmd_mps": np.full_like(t, 41.0),
        "p_cmd_dps": 5 * np.sin(t), "q_cmd_dps": 2 * np.sin(0.5 * t), "r_cmd_dps": np.zeros_like(t),
    }
    # indi and active-ftc respond identically (the case where one hid the other)
    alpha = alpha_cmd + 0.1 * np.sin(t)
    beta = 0.05 * np.sin(0.7 * t)
    # a 360 deg roll through +-180 deg between 11 s and 13 s (and a second one at the end): mu wraps
    roll = np.interp(t, [0, 11, 13, 17, 19, T_END], [0, 0, 360, 360, 720, 720])
    mu = _wrap180(mu_cmd + roll + 0.2 * np.sin(t))
    p = 5 * np.sin(t)
    q = 2 * np.sin(0.5 * t)
    if diverge:
        grow = np.exp(np.clip(t - 12.0, 0.0, None) * 2.0) - 1.0  # up to e^6 ~ 400
        alpha = alpha + grow
        p = p - 3 * grow
    sig.update({
        "true_alpha_deg": alpha, "true_beta_deg": beta, "true_mu_deg": mu, "true_p_dps": p, "true_q_dps": q,
        "true_r_dps": np.zeros_like(t),
        "alpha_deg": alpha.copy(), "beta_deg": beta.copy(), "mu_deg": mu.copy(), "p_dps": p.copy(),
        "q_dps": np.where(t >= 8.0, q[np.searchsorted(t, 8.0)], q) if stuck_q else q.copy(),
        "r_dps": np.zeros_like(t), "vt_mps": np.full_like(t, 41.0) + 0.1 * np.sin(t),
        # heading through north, decreasing: raw 0..360 wraps from 0 to 359.x
        "psi_deg": (10.0 - 2.0 * t) % 360.0,
    })
    est = 0.9 * fault if controller == "active-ftc" else np.zeros_like(t)
    comp = est if controller == "active-ftc" else 0.5 * fault
    for k, s in enumerate(SURFACES):
        sign = 1.0 if k == 0 else -1.0
        nominal = 2.0 * np.sin(0.3 * t)
        sig[f"surf_cmd_{s}_deg"] = sign * (nominal - comp)
        sig[f"surf_pos_{s}_deg"] = sign * (nominal - comp + fault)
    for c in ("aileron", "elevator", "rudder"):
        f = fault if c == "aileron" else np.zeros_like(t)
        e = est if c == "aileron" else np.zeros_like(t)
        sig[f"fault_true_{c}_deg"], sig[f"fault_est_{c}_deg"] = f, e
        sig[f"alarm_{c}"] = (np.abs(e) > 2.0).astype(float)
    status, t_st = ("diverged", float(t[-1])) if diverge else ("ok", None)
    evs = [Event(ONSET, "fault_onset", "bias on aileron", "aileron", "warning"),
           Event(END, "fault_end", "bias on aileron", "aileron")] + list(events)
    if diverge:  # a run that ended early never reports the fault's end
        evs = [e for e in evs if e.kind != "fault_end"]
    metrics = {"tracking_rmse": {"beta_deg": 0.1, "alpha_deg": 0.2, "mu_deg": 0.3},
               "estimate_rmse_deg": {"aileron": 0.5 if controller == "active-ftc" else None}}
    return RunResult("synthetic", "yf22", controller, status, t_st, "", float(t[-1]), 0.0, t, sig, evs, metrics)


def _runs(**kw):
    return [_yf22_run("ndi", diverge=True), _yf22_run("indi", **kw), _yf22_run("active-ftc", **kw)]


@pytest.fixture
def figures(monkeypatch, tmp_path):
    """``figures(results, **write_plots_kwargs) -> {file name: Figure}``, the figures write_plots makes."""
    caught: dict = {}

    def capture(fig, path):
        caught[path.name] = fig
        return path

    monkeypatch.setattr(plots, "_save", capture)

    def make(results, thresholds=THRESHOLDS, fdi=FDI, **kw):
        caught.clear()
        plots.write_plots(tmp_path, results, thresholds, fdi, **kw)
        return dict(caught)

    yield make
    plt.close("all")


# ------------------------------------------------------------------------------------------ helpers


def _time_axes(fig):
    return [ax for ax in fig.axes if ax.get_xlabel() == "time [s]" or ax.get_shared_x_axes().joined(ax, fig.axes[0])]


def _vlines_at(ax, x):
    return [ln for ln in ax.lines if len(ln.get_xdata()) == 2 and np.allclose(np.asarray(ln.get_xdata(), float), x)
            and ln.get_transform().contains_branch_seperately(ax.transData)[0]
            and ln.get_xdata()[0] == ln.get_xdata()[1]]


def _spans(ax, x0, x1):
    out = []
    for p in ax.patches:
        if isinstance(p, (Rectangle, Polygon)):
            xs = p.get_path().transformed(p.get_patch_transform()).vertices[:, 0] if isinstance(p, Rectangle) \
                else np.asarray(p.get_xy())[:, 0]
            if np.isclose(xs.min(), x0) and np.isclose(xs.max(), x1):
                out.append(p)
    return out


def _legend_texts(fig):
    return [t.get_text() for lg in fig.legends for t in lg.get_texts()]


def _data_lines(ax):
    """Lines that carry a time series (not the vertical/horizontal marks)."""
    return [ln for ln in ax.lines if len(ln.get_xdata()) > 10]


def _panel(fig, ylabel_start):
    for ax in fig.axes:
        if ax.get_ylabel().startswith(ylabel_start):
            return ax
    raise AssertionError(f"no panel {ylabel_start!r} in {[a.get_ylabel() for a in fig.axes]}")


# ------------------------------------------------------------------------------------------ 1. fault marks


@pytest.mark.parametrize("source", ["scenario", "events"])
def test_every_time_plot_marks_the_fault_onset_and_end_labelled_once(figures, source):
    runs = _runs()
    if source == "scenario":
        for r in runs:  # the scenario alone must be enough (``show`` has no events to give)
            r.events = []
        figs = figures(runs, scenario=_scenario())
    else:
        figs = figures(runs)
    for name in ("fault_estimates.png", "tracking.png", "surfaces.png"):
        fig = figs[name]
        for ax in fig.axes:
            assert _vlines_at(ax, ONSET), (name, ax.get_ylabel(), "no onset line")
            assert _vlines_at(ax, END), (name, ax.get_ylabel(), "no end line")
            assert _spans(ax, ONSET, END), (name, ax.get_ylabel(), "no shaded fault span")
        labels = [t for t in _legend_texts(fig) if t.startswith("fault:")]
        assert len(labels) == 1 and "bias on aileron" in labels[0] and "5.0 s" in labels[0] and "15.0 s" in labels[0]


def test_a_run_time_fault_from_the_events_is_marked_too(figures):
    extra = [Event(12.0, "fault_onset", "runtime bias on sensor q", "q", "warning")]
    runs = [_yf22_run("indi", events=extra), _yf22_run("active-ftc")]
    fig = figures(runs, scenario=_scenario())["tracking.png"]
    labels = [t for t in _legend_texts(fig) if t.startswith("fault:")]
    assert len(labels) == 2 and any("runtime bias on sensor q" in t and "end" in t for t in labels)
    assert all(_vlines_at(ax, 12.0) for ax in fig.axes)


# ------------------------------------------------------------------------------------------ 2. fault estimates


def test_fault_plot_has_an_error_panel_per_channel_and_names_the_true_fault(figures):
    runs = _runs()
    fig = figures(runs)["fault_estimates.png"]
    active = runs[2]
    texts = _legend_texts(fig)
    assert not any("injected" in t for t in texts)
    assert any(t.startswith("true surface fault") and "after the actuator" in t for t in texts)
    error_axes = [ax for ax in fig.axes if ax.get_ylabel().startswith("error")]
    assert len(error_axes) == 3  # aileron, elevator, rudder
    want = active.signals["fault_true_aileron_deg"] - active.signals["fault_est_aileron_deg"]
    assert any(np.allclose(ln.get_ydata(), want) for ln in _data_lines(error_axes[0]))
    assert any("RMSE 0.5 deg" in t.get_text() for t in error_axes[0].texts)
    main = _panel(fig, "aileron")
    ys = sorted(float(ln.get_ydata()[0]) for ln in main.lines
                if len(ln.get_ydata()) == 2 and ln.get_ydata()[0] == ln.get_ydata()[1] and ln.get_linestyle() == ":")
    assert ys == [-2.0, 2.0]  # the threshold lines are kept


# ------------------------------------------------------------------------------------------ 3. tracking


def test_every_controller_is_visible_and_there_is_one_legend(figures):
    fig = figures(_runs())["tracking.png"]
    assert len(fig.legends) == 1 and all(ax.get_legend() is None for ax in fig.axes)
    ax = _panel(fig, "beta")
    lines = [ln for ln in _data_lines(ax) if ln.get_label() in ("ndi (diverged at 15.0 s)", "indi", "active-ftc")]
    assert len(lines) == 3
    looks = {(ln.get_color(), str(ln.get_linestyle()), ln.get_linewidth()) for ln in lines}
    assert len(looks) == 3 and len({ln.get_color() for ln in lines}) == 3
    indi, active = (next(ln for ln in lines if ln.get_label() == c) for c in ("indi", "active-ftc"))
    assert np.allclose(indi.get_ydata(), active.get_ydata())  # identical flights ...
    thin, thick = sorted((indi, active), key=lambda ln: ln.get_linewidth())
    assert thin.get_zorder() > thick.get_zorder()  # ... and the thinner line lies on top


def test_a_diverged_run_does_not_set_the_y_scale_and_is_marked_where_it_leaves(figures):
    runs = _runs()
    fig = figures(runs)["tracking.png"]
    for label, ok_max in (("alpha", 3.0), ("p", 6.0)):
        ax = _panel(fig, label)
        lo, hi = ax.get_ylim()
        assert hi - lo < 4 * ok_max, (label, lo, hi)  # NDI reaches ~400 (alpha) and ~-1200 (p)
        notes = [t.get_text() for t in ax.texts]
        assert any("ndi" in n and "diverged at 15.0 s" in n for n in notes), notes
    assert "ndi (diverged at 15.0 s)" in _legend_texts(fig)
    assert _vlines_at(_panel(fig, "beta"), DIVERGED_AT)  # its status time is marked


def _max_jump(line):
    y = np.asarray(line.get_ydata(), float)
    y = y[np.isfinite(y)]
    return float(np.max(np.abs(np.diff(y)))) if y.size > 1 else 0.0


def test_wrapped_angles_mu_and_psi_do_not_jump(figures):
    runs = _runs()
    raw_mu = runs[1].signals["true_mu_deg"]
    raw_psi = runs[1].signals["psi_deg"]
    assert np.max(np.abs(np.diff(raw_mu))) > 300 and np.max(np.abs(np.diff(raw_psi))) > 300  # they do wrap
    fig = figures(runs)["tracking.png"]
    for label in ("mu", "psi"):
        ax = _panel(fig, label)
        lines = _data_lines(ax)
        assert lines, label
        for ln in lines:
            assert _max_jump(ln) < 30.0, (label, ln.get_label(), _max_jump(ln))
    psi = next(ln for ln in _data_lines(_panel(fig, "psi")) if ln.get_label() == "indi")
    assert np.allclose(np.diff(psi.get_ydata()), -2.0 * DT)  # a steady turn through north stays steady


def test_tracking_draws_the_truth_and_the_measured_signal_where_it_differs(figures):
    runs = _runs(stuck_q=True)  # indi and active-ftc fly with a q gyro stuck from 8 s
    fig = figures(runs)["tracking.png"]
    texts = _legend_texts(fig)
    assert any(t.startswith("truth") for t in texts) and any("measured" in t for t in texts)
    q = _panel(fig, "q")
    assert "truth" in q.get_ylabel()
    active = runs[2]
    lines = _data_lines(q)
    truth = [ln for ln in lines if ln.get_label() == "active-ftc"
             and np.allclose(ln.get_ydata(), active.signals["true_q_dps"])]
    measured = [ln for ln in lines if len(ln.get_ydata()) == len(active.time_s)
                and np.allclose(ln.get_ydata(), active.signals["q_dps"])]
    assert truth and measured  # the aircraft pitches (truth) while the stuck gyro reads a constant
    assert measured[0].get_linewidth() < truth[0].get_linewidth()
    # where measured and truth agree (beta here) no extra line is drawn
    beta = [ln for ln in _data_lines(_panel(fig, "beta")) if ln.get_label().startswith("_")]
    assert len(beta) == 0


# ------------------------------------------------------------------------------------------ 4. surfaces


def test_surfaces_draw_the_commands_next_to_the_positions(figures):
    runs = _runs()
    fig = figures(runs)["surfaces.png"]
    assert len(fig.legends) == 1 and all(ax.get_legend() is None for ax in fig.axes)
    active = runs[2]
    for s in SURFACES:
        pos, cmd = active.signals[f"surf_pos_{s}_deg"], active.signals[f"surf_cmd_{s}_deg"]
        assert not np.allclose(pos, cmd)  # the compensation: the command differs from the position
        lines = [ln for ax in fig.axes for ln in _data_lines(ax)]
        assert any(np.allclose(ln.get_ydata(), cmd) for ln in lines if len(ln.get_ydata()) == len(cmd)), s
        assert any(np.allclose(ln.get_ydata(), pos) for ln in lines if len(ln.get_ydata()) == len(pos)), s
    ax_cmd = next(ax for ax in fig.axes if ax.get_title().startswith("command"))
    ctrl_lines = [ln for ln in _data_lines(ax_cmd) if not ln.get_label().startswith("_")]
    assert len({(ln.get_color(), str(ln.get_linestyle()), ln.get_linewidth()) for ln in ctrl_lines}) == 3


# ------------------------------------------------------------------------------------------ other plants


def test_pemfc_and_lfc_runs_still_plot(figures, tmp_path):
    t = np.arange(0.0, 10.0 + 1e-9, 0.01)
    f = np.where(t >= 5.0, 0.1, 0.0)
    pem = {"p_h2_atm": 3 + 0.01 * np.sin(t), "true_p_h2_atm": 3 + 0.01 * np.cos(t), "p_h2_ref_atm": np.full_like(t, 3.0),
           "u_cmd_u_h2": 0.5 + f, "u_applied_u_h2": np.full_like(t, 0.5), "fault_true_u_h2": -f,
           "fault_est_u_h2": -0.9 * f, "alarm_u_h2": (f > 0).astype(float)}
    lfc = {"x3_pu": 0.01 * np.sin(t) + f, "true_x3_pu": 0.01 * np.sin(t), "fault_true_x3_pu": f,
           "fault_est_x3_pu": 0.95 * f, "alarm_x3": (f > 0).astype(float), "u1_pu": np.zeros_like(t)}
    sc = validate_scenario({"name": "p", "plant": "pemfc", "duration_s": 10,
                            "faults": [{"channel": "u_h2", "mode": "bias", "shape": {"type": "step", "start_s": 5,
                                                                                     "amplitude": 0.1}}]})
    runs = [RunResult("p", "pemfc", c, "ok", None, "", 10.0, 0.0, t, dict(pem), [], {}) for c in ("fbl", "active-ftc")]
    figs = figures(runs, {"active-ftc": {"u_h2": 0.05}}, {"fbl": (), "active-ftc": ("u_h2",)}, scenario=sc)
    assert {"fault_estimates.png", "tracking.png", "surfaces.png"} <= set(figs)
    assert any(t.startswith("true valve fault") for t in _legend_texts(figs["fault_estimates.png"]))
    assert all(_vlines_at(ax, 5.0) for ax in figs["fault_estimates.png"].axes)
    runs = [RunResult("l", "lfc", c, "ok", None, "", 10.0, 0.0, t, dict(lfc), [], {}) for c in ("lqr", "resilient")]
    figs = figures(runs, {}, None)
    assert "fault_estimates.png" in figs and len([a for a in figs["fault_estimates.png"].axes
                                                   if a.get_ylabel().startswith("error")]) == 1


def test_write_plots_writes_the_pngs(tmp_path):
    written = plots.write_plots(tmp_path, _runs(stuck_q=True), THRESHOLDS, FDI, scenario=_scenario())
    assert sorted(p.name for p in written) == ["fault_estimates.png", "rmse.png", "surfaces.png", "tracking.png"]
    for p in written:
        assert p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and p.stat().st_size > 5000
    # the scenario as results.json holds it (``show``) marks the same fault
    from aftc_flight.scenario.schema import dump_scenario

    assert plots.fault_windows(_runs(), dump_scenario(_scenario())) == plots.fault_windows(_runs(), _scenario())
    assert plots.fault_windows([], None) == []
    assert not math.isnan(plots.fault_windows(_runs(), _scenario())[0].start_s)
