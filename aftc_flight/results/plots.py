"""PNG plots of a comparison (matplotlib, Agg backend, no display needed).

``fault_estimates.png``  per FDI channel: the true additive fault and each FDI controller's estimate, with
                         the alarm threshold, and below it the estimate error true − estimate (seed
                         eq. 6.37; seed Fig. 4.3)
``tracking.png``         command vs the *true* response per tracked signal, one line per controller, the
                         measured signal drawn thin where it differs from the truth (Fig. 4.4)
``surfaces.png``         actuator position and actuator command side by side, per surface (Fig. 4.5)
``rmse.png``             bar chart of the tracking-RMSE table (log scale)

Conventions of the three time plots: every fault of the scenario (and every fault that started at run
time, from the ``fault_onset``/``fault_end`` events) is a shaded span with a solid line at its onset and
a dashed line at its end; a run that ended early (diverged, crashed) has a dotted vertical line in its
colour at that time and its status in the legend; the y-limits come from the commands and the runs that
stayed ``ok``, so a curve that leaves the axes is marked where it leaves (a triangle on the edge with
its status and time); wrapped angles (μ, φ, ψ, heading, course) are unwrapped; one legend per figure.
Each controller keeps its colour, line style, width and z-order in every plot (thick lines under thin
dashed ones, so overlapping controllers stay visible).

Signals are found by name (the step-record convention of ``docs/ARCHITECTURE.md``): ``X_cmd_U`` (or
``X_ref_U``) pairs with ``X_U`` and its truth ``true_X_U``; ``fault_true_C`` with ``fault_est_C``;
``surf_cmd_S_deg``/``surf_pos_S_deg`` (and the PEMFC's ``u_cmd_C``/``u_applied_C``) are actuators.

The ``*_figure`` functions build and return the :class:`matplotlib.figure.Figure` (for tests and
notebooks); :func:`write_plots` saves them.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Mapping, Sequence

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import matplotlib.colors  # noqa: E402
from matplotlib.lines import Line2D  # noqa: E402
from matplotlib.patches import Patch  # noqa: E402

from aftc_flight.runtime import STATUS_OK, RunResult  # noqa: E402
from aftc_flight.scenario.units import split_unit  # noqa: E402

__all__ = ["tracking_pairs", "fault_pairs", "fdi_channel", "actuator_pairs", "fault_windows", "FaultWindow",
           "fault_figure", "tracking_figure", "surface_figure", "rmse_figure", "write_plots"]

_DPI = 110
#: controller colours (purple and brown are kept for the fault marks)
_COLOURS = ("tab:blue", "tab:orange", "tab:green", "tab:red", "tab:cyan", "tab:olive", "tab:pink", "tab:gray")
#: line style, width of the i-th controller: thick solid first (drawn lowest), thinner dashed and thin
#: solid lines later (drawn on top), so a line that coincides with another leaves the other visible
_LINESTYLES = ("-", "-", (0, (5, 2.5)), "-", (0, (6, 1.5, 1.5, 1.5)), (0, (1, 1)))
_WIDTHS = (2.9, 2.0, 1.5, 0.9, 1.0, 0.9)
_FAULT_COLOURS = ("tab:purple", "tab:brown", "darkgoldenrod", "teal")
#: angle signals that wrap: stem -> centre of their natural range (deg)
_WRAPPED = {"mu": 0.0, "phi": 0.0, "psi": 180.0, "heading": 180.0, "course": 180.0, "track": 180.0, "chi": 180.0}
#: response-only panels appended to tracking.png when the signal exists (no command of their own)
_EXTRA_RESPONSES = ("psi_deg",)


# ------------------------------------------------------------------------------------ signal names


def tracking_pairs(signal_names: Sequence[str]) -> list[tuple[str, str]]:
    """``(command, response)`` name pairs, e.g. ``("alpha_cmd_deg", "alpha_deg")``, ``("p_h2_ref_atm",
    "p_h2_atm")``."""
    names = set(signal_names)
    pairs = []
    for name in signal_names:
        for key in ("_cmd_", "_ref_"):
            stem, sep, unit = name.partition(key)
            if sep and stem and f"{stem}_{unit}" in names:
                pairs.append((name, f"{stem}_{unit}"))
                break
    return pairs


def fdi_channel(label: str) -> str:
    """FDI channel of a fault-signal label: ``aileron_deg`` -> ``aileron``, ``x3_pu`` -> ``x3``, ``u_h2`` stays."""
    return split_unit(label)[0]


def fault_pairs(signal_names: Sequence[str]) -> list[tuple[str, str, str]]:
    """``(channel_label, true_name, estimate_name)`` for every channel with both signals."""
    names = set(signal_names)
    out = []
    for name in signal_names:
        if name.startswith("fault_true_"):
            rest = name[len("fault_true_"):]
            if f"fault_est_{rest}" in names:
                out.append((rest, name, f"fault_est_{rest}"))
    return out


def actuator_pairs(signal_names: Sequence[str]) -> list[tuple[str, str, str]]:
    """``(label, command_name, position_name)`` of every actuator: ``surf_cmd_S_deg``/``surf_pos_S_deg``
    (YF-22 surfaces) and ``u_cmd_C``/``u_applied_C`` (PEMFC valves). A position without a command is
    returned with command ``None``."""
    names = set(signal_names)
    out = []
    for name in signal_names:
        if name.startswith("surf_pos_"):
            rest = name[len("surf_pos_"):]
            cmd = f"surf_cmd_{rest}"
            out.append((rest, cmd if cmd in names else None, name))
        elif name.startswith("u_applied_"):
            rest = name[len("u_applied_"):]
            cmd = f"u_cmd_{rest}"
            out.append((rest, cmd if cmd in names else None, name))
    return out


def _label(name: str) -> str:
    for suffix, unit in (("_deg", "deg"), ("_dps", "deg/s"), ("_mps", "m/s"), ("_m", "m"), ("_pu", "pu"),
                         ("_atm", "atm"), ("_rad", "rad"), ("_a", "A")):
        if name.endswith(suffix):
            return f"{name[: -len(suffix)]} [{unit}]"
    return name


def _wrap_centre(name: str) -> float | None:
    """Centre of the natural range of a wrapped angle signal (``mu_deg``, ``true_mu_deg``, ``mu_cmd_deg``,
    ``psi_deg``), None for any other signal."""
    if not name.endswith("_deg"):
        return None
    stem = name[: -len("_deg")]
    if stem.startswith("true_"):
        stem = stem[len("true_"):]
    for key in ("_cmd", "_ref", "_pilot"):
        if stem.endswith(key):
            stem = stem[: -len(key)]
    return _WRAPPED.get(stem)


def _plot_values(name: str, x: np.ndarray, centre: float | None = None) -> np.ndarray:
    """``x`` as plotted: a wrapped angle unwrapped (no ±180°/0-360° jumps) and shifted by whole turns so
    that its median sits within half a turn of ``centre`` (default: the middle of its natural range: 0°
    for μ and φ; for a heading 0° when it stays nearer north than south, else 180°)."""
    x = np.asarray(x, dtype=float)
    c0 = _wrap_centre(name)
    if c0 is None:
        return x
    out = x.copy()
    ok = np.isfinite(out)
    if ok.sum() < 1:
        return out
    out[ok] = np.unwrap(out[ok], period=360.0)
    if centre is None and c0 == 180.0:  # a heading: 0-360, or -180-180 when it stays nearer north than south
        rad = np.deg2rad(out[ok])
        c0 = 0.0 if np.hypot(np.mean(np.cos(rad)), np.mean(np.sin(rad))) > 0 and \
            abs(math.degrees(math.atan2(np.mean(np.sin(rad)), np.mean(np.cos(rad))))) < 90.0 else 180.0
    c = c0 if centre is None else centre
    out[ok] -= 360.0 * np.round((np.median(out[ok]) - c) / 360.0)
    return out


# ------------------------------------------------------------------------------------ faults, styles


@dataclass(frozen=True)
class FaultWindow:
    """A fault as marked on the time plots: ``[start_s, end_s]`` (``end_s`` None: to the end of the run)."""

    label: str
    channel: str | None
    start_s: float
    end_s: float | None


def _scenario_faults(scenario: Any) -> list[Any]:
    if scenario is None:
        return []
    if isinstance(scenario, Mapping):  # the ``resolved`` scenario of a results.json
        try:
            from aftc_flight.scenario.model import validate_scenario

            scenario = validate_scenario(dict(scenario))
        except Exception:
            return []
    return list(getattr(scenario, "faults", None) or [])


def fault_windows(results: Sequence[RunResult], scenario: Any = None) -> list[FaultWindow]:
    """Every fault to mark: the scenario's faults (``scenario`` a validated scenario model or its
    ``resolved`` mapping from ``results.json``), then the faults the runs' ``fault_onset``/``fault_end``
    events report that the scenario does not list (run-time injections; or all of them when no
    scenario is given)."""
    t_end = max((float(r.time_s[-1]) for r in results if len(r.time_s)), default=math.inf)
    out: list[FaultWindow] = []
    for f in _scenario_faults(scenario):
        try:
            start = float(f.shape.first_start_s())
            end = float(f.shape.last_end_s())
        except Exception:
            continue
        if start >= t_end:
            continue
        out.append(FaultWindow(f"{f.mode} on {f.channel}", f.channel, start,
                               end if math.isfinite(end) and end < t_end else None))
    scripted = list(out)
    seen = {(w.channel, round(w.start_s, 2)) for w in out}
    for r in results:
        open_: list[tuple[Any, float, str]] = []
        for ev in sorted(r.events or [], key=lambda e: e.t_s):
            if ev.kind == "fault_onset":
                open_.append((ev.channel, float(ev.t_s), ev.text or f"fault on {ev.channel}"))
            elif ev.kind == "fault_end":
                match = [o for o in open_ if o[0] == ev.channel and o[2] == ev.text] or \
                        [o for o in open_ if o[0] == ev.channel or ev.channel is None]
                if match:
                    open_.remove(match[0])
                    ch, t0, text = match[0]
                    _add_event_window(out, seen, scripted, FaultWindow(text, ch, t0, float(ev.t_s)))
        for ch, t0, text in open_:
            _add_event_window(out, seen, scripted, FaultWindow(text, ch, t0, None))
    return out


def _add_event_window(out: list[FaultWindow], seen: set, scripted: list[FaultWindow], w: FaultWindow) -> None:
    if any(abs(s.start_s - w.start_s) < 0.05 and (s.channel == w.channel or w.channel is None) for s in scripted):
        return  # the scenario's own fault, reported by the runner
    key = (w.channel, round(w.start_s, 2))
    if key not in seen:
        seen.add(key)
        out.append(w)
    elif w.end_s is not None:  # a run that ended early never saw the end: take it from another run
        for i, o in enumerate(out):
            if (o.channel, round(o.start_s, 2)) == key and o.end_s is None:
                out[i] = w


def _window_text(w: FaultWindow) -> str:
    end = f"{w.end_s:.1f} s" if w.end_s is not None else "end"
    return f"fault: {w.label} ({w.start_s:.1f} s – {end})"


def _mark_faults(ax: Any, windows: Sequence[FaultWindow], t_end: float) -> None:
    for i, w in enumerate(windows):
        colour = _FAULT_COLOURS[i % len(_FAULT_COLOURS)]
        end = w.end_s if w.end_s is not None else t_end
        if end > w.start_s:
            ax.axvspan(w.start_s, end, color=colour, alpha=0.07, lw=0, zorder=0.5)
        ax.axvline(w.start_s, color=colour, lw=1.2, ls="-", alpha=0.8, zorder=1)
        if w.end_s is not None:
            ax.axvline(w.end_s, color=colour, lw=1.2, ls="--", alpha=0.8, zorder=1)


def _fault_handles(windows: Sequence[FaultWindow]) -> list[Any]:
    return [Patch(facecolor=matplotlib.colors.to_rgba(_FAULT_COLOURS[i % len(_FAULT_COLOURS)], 0.15),
                  edgecolor=_FAULT_COLOURS[i % len(_FAULT_COLOURS)], label=_window_text(w))
            for i, w in enumerate(windows)]


def _styles(results: Sequence[RunResult]) -> dict[str, dict[str, Any]]:
    """Colour, line style, width and z-order per controller (the same in every plot)."""
    ctrls: list[str] = []
    for r in results:
        if r.controller not in ctrls:
            ctrls.append(r.controller)
    if len(ctrls) == 1:
        return {ctrls[0]: {"color": _COLOURS[0], "ls": "-", "lw": 1.5, "zorder": 3}}
    return {c: {"color": _COLOURS[i % len(_COLOURS)], "ls": _LINESTYLES[min(i, len(_LINESTYLES) - 1)],
                "lw": _WIDTHS[min(i, len(_WIDTHS) - 1)], "zorder": 3 + i}
            for i, c in enumerate(ctrls)}


def _ended_early(r: RunResult) -> bool:
    return r.status != STATUS_OK and r.status_time_s is not None


def _controller_label(r: RunResult) -> str:
    if r.status == STATUS_OK or not r.status:
        return r.controller
    return f"{r.controller} ({r.status}" + (f" at {r.status_time_s:.1f} s)" if r.status_time_s is not None else ")")


def _mark_status(ax: Any, results: Sequence[RunResult], styles: Mapping[str, Mapping[str, Any]]) -> None:
    for r in results:
        if _ended_early(r):
            ax.axvline(r.status_time_s, color=styles[r.controller]["color"], lw=1.0, ls=(0, (1, 2)), zorder=2)


def _mark_events(ax: Any, results: Sequence[RunResult], styles: Mapping[str, Mapping[str, Any]],
                 kinds: Sequence[str] = ("failure_declared", "reconfiguration")) -> bool:
    """A small triangle on the top edge at each ``kinds`` event of each run; True if any was drawn."""
    drawn = False
    for r in results:
        times = sorted({round(float(e.t_s), 6) for e in (r.events or []) if e.kind in kinds})
        if times:
            ax.plot(times, [1.0] * len(times), ls="none", marker="v", ms=7, color=styles[r.controller]["color"],
                    mec="black", mew=0.5, transform=ax.get_xaxis_transform(), clip_on=False, zorder=20)
            drawn = True
    return drawn


def _limits(ref: Sequence[np.ndarray], others: Sequence[np.ndarray]) -> tuple[float, float] | None:
    """y-limits from the ``ref`` series (commands, runs that stayed ok); from the 1st-99th percentile of
    ``others`` when there is nothing else."""
    vals = [v[np.isfinite(v)] for v in ref]
    vals = [v for v in vals if v.size]
    if vals:
        lo, hi = min(float(v.min()) for v in vals), max(float(v.max()) for v in vals)
    else:
        rest = np.concatenate([v[np.isfinite(v)] for v in others]) if others else np.empty(0)
        if not rest.size:
            return None
        lo, hi = float(np.percentile(rest, 1)), float(np.percentile(rest, 99))
    span = hi - lo
    if span <= 1e-12 * max(1.0, abs(hi), abs(lo)):
        half = max(abs(hi) * 0.05, 1e-3)
        return lo - half, hi + half
    return lo - 0.08 * span, hi + 0.08 * span


def _mark_exits(ax: Any, curves: Sequence[tuple[RunResult, np.ndarray, np.ndarray]],
                styles: Mapping[str, Mapping[str, Any]]) -> None:
    """Where a curve first leaves the y-limits: a triangle on the edge and the run's status and time."""
    lo, hi = ax.get_ylim()
    for r, t, y in curves:
        out = np.flatnonzero(np.isfinite(y) & ((y > hi) | (y < lo)))
        if not out.size:
            continue
        i = out[0]
        up = y[i] > hi
        colour = styles[r.controller]["color"]
        edge = 0.985 if up else 0.015
        ax.plot([t[i]], [edge], marker="^" if up else "v", ms=8, color=colour, mec="black", mew=0.5,
                transform=ax.get_xaxis_transform(), clip_on=False, zorder=21)
        what = (f"{r.status} at {r.status_time_s:.1f} s" if _ended_early(r) else f"off scale from {t[i]:.1f} s")
        ax.text(t[i], 0.93 if up else 0.07, f" {r.controller} leaves the axes ({what})", color=colour,
                fontsize=7, ha="right" if t[i] > np.mean(ax.get_xlim()) else "left",
                va="top" if up else "bottom", transform=ax.get_xaxis_transform(), zorder=22,
                bbox={"facecolor": "white", "alpha": 0.7, "lw": 0, "pad": 1})


def _controller_handles(results: Sequence[RunResult], styles: Mapping[str, Mapping[str, Any]]) -> list[Any]:
    seen, out = set(), []
    for r in results:
        if r.controller in seen:
            continue
        seen.add(r.controller)
        s = styles[r.controller]
        out.append(Line2D([], [], color=s["color"], ls=s["ls"], lw=s["lw"], label=_controller_label(r)))
    if any(_ended_early(r) for r in results):
        out.append(Line2D([], [], color="0.3", lw=1.0, ls=(0, (1, 2)), label="run ended (status time)"))
    return out


def _new_figure(rows: int, cols: int, height: float, width: float = 8.5, **kw: Any) -> tuple[plt.Figure, np.ndarray]:
    fig, axes = plt.subplots(rows, cols, figsize=(width, height), sharex=True, squeeze=False,
                             layout="constrained", **kw)
    return fig, axes


def _figure_legend(fig: plt.Figure, handles: Sequence[Any], title: str, ncol: int = 4) -> None:
    """One legend for the whole figure, above the panels, with the figure's title as its title."""
    uniq, labels = [], set()
    for h in handles:
        lab = h.get_label()
        if lab and not lab.startswith("_") and lab not in labels:
            labels.add(lab)
            uniq.append(h)
    if uniq:
        fig.legend(handles=uniq, loc="outside upper center", ncol=min(ncol, len(uniq)), fontsize=8,
                   frameon=False, title=title, title_fontsize=11)
    else:
        fig.suptitle(title)


def _t_end(results: Sequence[RunResult]) -> float:
    return max((float(r.time_s[-1]) for r in results if len(r.time_s)), default=0.0)


def _time_axes(axes: Any, results: Sequence[RunResult], windows: Sequence[FaultWindow],
               styles: Mapping[str, Mapping[str, Any]]) -> None:
    t_end = _t_end(results)
    for ax in np.ravel(axes):
        _mark_faults(ax, windows, t_end)
        _mark_status(ax, results, styles)
        ax.grid(True, alpha=0.3)
        ax.set_xlim(0.0 if t_end > 0 else -1.0, t_end if t_end > 0 else 1.0)


def _save(fig: plt.Figure, path: Path) -> Path:
    if fig.get_layout_engine() is None:
        fig.tight_layout()
    tmp = path.with_name(path.stem + ".tmp.png")
    fig.savefig(tmp, dpi=_DPI, metadata={"Software": None})
    plt.close(fig)
    os.replace(tmp, path)
    return path


def _longest(results: Sequence[RunResult], name: str) -> RunResult | None:
    have = [r for r in results if name in r.signals]
    return max(have, key=lambda r: len(r.time_s)) if have else None


# ------------------------------------------------------------------------------------ fault estimates


def _true_fault_label(plant: str) -> str:
    return {"yf22": "true surface fault (after the actuator)",
            "pemfc": "true valve fault (applied − commanded flow)",
            "lfc": "true false data (injected into the measurement)"}.get(plant, "true fault")


def _estimate_rmse(r: RunResult, label: str, chan: str) -> float | None:
    m = r.metrics or {}
    for key in ("estimate_rmse_deg", "detection_rmse", "estimate_rmse"):
        per = m.get(key)
        if isinstance(per, Mapping):
            for k in (chan, label):
                v = per.get(k)
                if isinstance(v, (int, float)) and math.isfinite(v):
                    return float(v)
    return None


def fault_figure(results: Sequence[RunResult], thresholds: Mapping[str, Mapping[str, float]] | None = None,
                 fdi: Mapping[str, Sequence[str]] | None = None, *, scenario: Any = None) -> plt.Figure | None:
    """Per FDI channel, two panels: the true additive fault and each FDI controller's estimate (dashed),
    the ±threshold (dotted) and the alarm (red shading); below it the error true − estimate (seed
    eq. 6.37, its RMSE in the legend when the run's metrics give it)."""
    thresholds = thresholds or {}
    channels: list[tuple[str, str, str]] = []
    for r in results:
        for pair in fault_pairs(list(r.signals)):
            if pair not in channels:
                channels.append(pair)
    if not channels:
        return None

    def has_fdi(r: RunResult) -> bool:
        return fdi is None or bool(fdi.get(r.controller))

    estimators = [r for r in results if has_fdi(r)]
    styles = _styles(results)
    windows = fault_windows(results, scenario)
    n_rows = 2 * len(channels) if estimators else len(channels)
    ratios = [3.0, 1.5] * len(channels) if estimators else [1.0] * len(channels)
    fig, axes = _new_figure(n_rows, 1, (3.4 if estimators else 2.4) * len(channels) + 1.0,
                            gridspec_kw={"height_ratios": ratios})
    axes = axes[:, 0]
    handles: list[Any] = []
    plant = results[0].plant if results else ""
    true_label = _true_fault_label(plant)
    for k, (label, true_name, est_name) in enumerate(channels):
        chan = fdi_channel(label)
        ax = axes[2 * k] if estimators else axes[k]
        # the truth: each estimating run's own (a stuck surface's fault depends on the controller), once
        # when they agree; the longest run's when no controller estimates
        owners = [r for r in estimators if true_name in r.signals] or [r for r in [_longest(results, true_name)] if r]
        ref = owners[0]
        same = all(len(o.signals[true_name]) == 0 or np.allclose(
            o.signals[true_name][: min(len(o.time_s), len(ref.time_s))],
            ref.signals[true_name][: min(len(o.time_s), len(ref.time_s))], equal_nan=True) for o in owners)
        for o in (owners[:1] if same else owners):
            colour = "black" if same else styles[o.controller]["color"]
            lab = true_label if same else f"{true_label}, {o.controller}"
            ax.plot(o.time_s, o.signals[true_name], color=colour, lw=2.6, alpha=1.0 if same else 0.45,
                    zorder=2, label=lab, solid_capstyle="butt")
        thr_drawn = False
        for r in estimators:
            if est_name not in r.signals:
                continue
            s = styles[r.controller]
            ax.plot(r.time_s, r.signals[est_name], color=s["color"], ls="--", lw=1.4, zorder=s["zorder"] + 2,
                    label=f"estimate ({r.controller})")
            thr = thresholds.get(r.controller, {}).get(chan)
            if thr is not None and not thr_drawn:
                ax.axhline(thr, color="0.45", lw=0.9, ls=":", zorder=1.5, label="± detection threshold")
                ax.axhline(-thr, color="0.45", lw=0.9, ls=":", zorder=1.5)
                thr_drawn = True
            alarm = r.signals.get(f"alarm_{chan}")
            if alarm is not None and np.any(alarm > 0.5):
                ax.fill_between(r.time_s, 0, 1, where=alarm > 0.5, color="tab:red", alpha=0.10, step="post",
                                transform=ax.get_xaxis_transform(), lw=0, zorder=0.6,
                                label=f"alarm raised ({r.controller})")
        ax.set_ylabel(_label(label))
        handles += ax.get_legend_handles_labels()[0]
        if estimators:
            eax = axes[2 * k + 1]
            eax.axhline(0.0, color="0.3", lw=0.6, zorder=1)
            curves, ok_vals, other_vals, rmse_text = [], [], [], []
            for r in estimators:
                if est_name not in r.signals or true_name not in r.signals:
                    continue
                s = styles[r.controller]
                err = np.asarray(r.signals[true_name], float) - np.asarray(r.signals[est_name], float)
                rmse = _estimate_rmse(r, label, chan)
                eax.plot(r.time_s, err, color=s["color"], ls="-", lw=1.1, zorder=s["zorder"],
                         label=f"error true − estimate ({r.controller})")
                if rmse is not None:
                    rmse_text.append(f"{r.controller}: RMSE {rmse:.3g} {split_unit(label)[1] or ''}".rstrip())
                curves.append((r, np.asarray(r.time_s), err))
                (ok_vals if r.status == STATUS_OK else other_vals).append(err)
            lim = _limits(ok_vals, other_vals)
            if lim is not None:
                eax.set_ylim(*lim)
                _mark_exits(eax, curves, styles)
            if rmse_text:
                eax.text(0.005, 0.95, "; ".join(rmse_text), transform=eax.transAxes, fontsize=8, va="top",
                         bbox={"facecolor": "white", "alpha": 0.8, "lw": 0, "pad": 1.5}, zorder=30)
            eax.set_ylabel("error " + (_label(label)[len(chan):].strip() or ""), fontsize=8)
            handles += eax.get_legend_handles_labels()[0]
    _time_axes(axes, estimators or results, windows, styles)
    if any([_mark_events(ax, estimators, styles) for ax in axes]):
        handles.append(Line2D([], [], ls="none", marker="v", ms=7, color="0.5", mec="black", mew=0.5,
                              label="failure declared / reconfigured (controller colour)"))
    handles += _fault_handles(windows)
    if any(_ended_early(r) for r in estimators):
        handles.append(Line2D([], [], color="0.3", lw=1.0, ls=(0, (1, 2)), label="run ended (status time)"))
    axes[-1].set_xlabel("time [s]")
    _figure_legend(fig, handles, "True vs estimated fault, and the estimate error true − estimate "
                                 "(seed Fig. 4.3, eq. 6.37)", ncol=2)
    return fig


# ------------------------------------------------------------------------------------ tracking


def _same_command(results: Sequence[RunResult], cmd: str) -> bool:
    have = [r.signals[cmd] for r in results if cmd in r.signals]
    n = min(len(c) for c in have)
    return all(np.allclose(c[:n], have[0][:n], equal_nan=True) for c in have)


def _differs(truth: np.ndarray, meas: np.ndarray, dt: float) -> bool:
    """Does the measured signal differ from the truth by more than zero-mean noise (a sensor fault, a
    stale or delayed link)? The difference, averaged over 0.25 s, must exceed 3 noise sigmas."""
    d = np.asarray(meas, float) - np.asarray(truth, float)
    d = d[np.isfinite(d)]
    if not d.size:
        return False
    scale = max(1.0, float(np.nanmax(np.abs(truth))) if np.isfinite(truth).any() else 1.0)
    if float(np.max(np.abs(d))) <= 1e-9 * scale:
        return False
    w = max(1, int(round(0.25 / dt))) if dt > 0 else 1
    if w >= d.size:
        w = max(1, d.size // 4)
    smooth = np.convolve(d, np.ones(w) / w, mode="valid")
    noise = float(np.std(d[: smooth.size] - smooth)) if w > 1 else 0.0
    return float(np.max(np.abs(smooth))) > max(3.0 * noise, 1e-9 * scale)


def tracking_figure(results: Sequence[RunResult], *, scenario: Any = None) -> plt.Figure | None:
    """Command vs the true response (the signal the RMSE uses), one line per controller; the measured
    signal thin where it differs from the truth; a shared command in black, per-controller commands
    (inner loops) dotted in the controller's colour. Wrapped angles unwrapped, heading ``psi`` appended."""
    pairs: list[tuple[str | None, str]] = []
    for r in results:
        for p in tracking_pairs(list(r.signals)):
            if p not in pairs:
                pairs.append(p)
    if not pairs:
        return None
    for extra in _EXTRA_RESPONSES:
        if any(extra in r.signals for r in results) and all(resp != extra for _, resp in pairs):
            pairs.append((None, extra))
    styles = _styles(results)
    windows = fault_windows(results, scenario)
    fig, axes = _new_figure(len(pairs), 1, 2.15 * len(pairs) + 1.2)
    axes = axes[:, 0]
    any_truth = any(f"true_{resp}" in r.signals for r in results for _, resp in pairs)
    any_measured = False
    own_commands = False
    for ax, (cmd, resp) in zip(axes, pairs):
        ok_vals: list[np.ndarray] = []
        other_vals: list[np.ndarray] = []
        curves = []
        cmd_centre = None
        shared = cmd is not None and _same_command(results, cmd)
        if shared:
            ref = _longest(results, cmd)
            c = _plot_values(cmd, ref.signals[cmd])
            cmd_centre = float(np.nanmedian(c)) if np.isfinite(c).any() else None
            ax.plot(ref.time_s, c, color="black", ls=(0, (4, 2)), lw=1.3, zorder=30, label="command")
            ok_vals.append(c)
        truth_here = False
        for r in results:
            if resp not in r.signals:
                continue
            s = styles[r.controller]
            t = np.asarray(r.time_s)
            truth_name = f"true_{resp}" if f"true_{resp}" in r.signals else resp
            truth_here |= truth_name != resp
            centre = cmd_centre
            if cmd is not None and not shared:
                c = _plot_values(cmd, r.signals[cmd])
                centre = float(np.nanmedian(c)) if np.isfinite(c).any() else None
                ax.plot(t, c, color=s["color"], ls=":", lw=0.9, zorder=s["zorder"] + 10)
                (ok_vals if r.status == STATUS_OK else other_vals).append(c)
                own_commands = True
            y = _plot_values(truth_name, r.signals[truth_name], centre)
            if cmd is None and centre is None and np.isfinite(y).any():
                cmd_centre = float(np.nanmedian(y))  # later runs unwrap around the first one
            ax.plot(t, y, color=s["color"], ls=s["ls"], lw=s["lw"], zorder=s["zorder"],
                    label=_controller_label(r))
            curves.append((r, t, y))
            (ok_vals if r.status == STATUS_OK else other_vals).append(y)
            if truth_name != resp:
                dt = float(np.median(np.diff(t))) if t.size > 1 else 0.0
                if _differs(r.signals[truth_name], r.signals[resp], dt):
                    ym = _plot_values(resp, r.signals[resp], float(np.nanmedian(y)) if np.isfinite(y).any() else None)
                    ax.plot(t, ym, color=s["color"], ls="-", lw=0.6, alpha=0.75, zorder=s["zorder"] + 0.5)
                    any_measured = True
        lim = _limits(ok_vals, other_vals)
        if lim is not None:
            ax.set_ylim(*lim)
            _mark_exits(ax, curves, styles)
        ylabel = _label(resp) + (" (no command)" if cmd is None else "")
        ax.set_ylabel(ylabel + ("\ntruth" if truth_here else ""), fontsize=9)
    _time_axes(axes, results, windows, styles)
    axes[-1].set_xlabel("time [s]")
    handles: list[Any] = []
    if any(cmd is not None and _same_command(results, cmd) for cmd, _ in pairs):
        handles.append(Line2D([], [], color="black", ls=(0, (4, 2)), lw=1.3, label="command"))
    handles += _controller_handles(results, styles)
    if any_truth:
        handles.append(Line2D([], [], color="0.25", lw=1.8, label="truth: the true response (the one the RMSE uses)"))
    if any_measured:
        handles.append(Line2D([], [], color="0.25", lw=0.6, alpha=0.75,
                              label="thin: measured (where it differs from the truth)"))
    if own_commands:
        handles.append(Line2D([], [], color="0.25", ls=":", lw=0.9, label="dotted: each controller's own command"))
    handles += _fault_handles(windows)
    _figure_legend(fig, handles, ("Command vs true response" if any_truth else "Command vs response")
                   + " (seed Fig. 4.4)", ncol=3)
    return fig


# ------------------------------------------------------------------------------------ surfaces


def surface_figure(results: Sequence[RunResult], *, scenario: Any = None) -> plt.Figure | None:
    """Per actuator: its position (left) and the command it received from the controller (right), one
    line per controller; a gap between the two is the fault and its compensation."""
    acts: list[tuple[str, str | None, str]] = []
    for r in results:
        for a in actuator_pairs(list(r.signals)):
            if a not in acts:
                acts.append(a)
    if not acts:
        return None
    styles = _styles(results)
    windows = fault_windows(results, scenario)
    with_cmd = any(c is not None for _, c, _ in acts)
    cols = 2 if with_cmd else 1
    fig, axes = _new_figure(len(acts), cols, 1.9 * len(acts) + 1.3, width=12.0 if with_cmd else 8.5,
                            sharey="row")
    for row, (label, cmd, pos) in enumerate(acts):
        ok_vals, other_vals = [], []
        per_col: list[list] = [[] for _ in range(cols)]
        for col, name in enumerate([pos, cmd][:cols]):
            ax = axes[row, col]
            if name is None:
                continue
            for r in results:
                if name not in r.signals:
                    continue
                s = styles[r.controller]
                y = np.asarray(r.signals[name], float)
                ax.plot(r.time_s, y, color=s["color"], ls=s["ls"], lw=s["lw"], zorder=s["zorder"],
                        label=_controller_label(r))
                per_col[col].append((r, np.asarray(r.time_s), y))
                (ok_vals if r.status == STATUS_OK else other_vals).append(y)
        lim = _limits(ok_vals, other_vals)
        if lim is not None:
            axes[row, 0].set_ylim(*lim)
            for col in range(cols):
                _mark_exits(axes[row, col], per_col[col], styles)
        axes[row, 0].set_ylabel(_label(label), fontsize=8)
    _time_axes(axes, results, windows, styles)
    drawn = any([_mark_events(ax, results, styles) for ax in np.ravel(axes)])
    axes[0, 0].set_title("position", fontsize=9)
    if with_cmd:
        axes[0, 1].set_title("command (from the controller, before the actuator and the fault)", fontsize=9)
    for ax in axes[-1, :]:
        ax.set_xlabel("time [s]")
    handles = _controller_handles(results, styles)
    if drawn:
        handles.append(Line2D([], [], ls="none", marker="v", ms=7, color="0.5", mec="black", mew=0.5,
                              label="failure declared / reconfigured (controller colour)"))
    handles += _fault_handles(windows)
    _figure_legend(fig, handles, "Actuator positions and commands (seed Fig. 4.5)", ncol=4)
    return fig


# ------------------------------------------------------------------------------------ RMSE bars


def rmse_figure(results: Sequence[RunResult]) -> plt.Figure | None:
    table = {r.controller: (r.metrics or {}).get("tracking_rmse") or {} for r in results}
    signals: list[str] = []
    for per in table.values():
        for k in per:
            if k not in signals:
                signals.append(k)
    if not signals:
        return None
    fig, ax = plt.subplots(figsize=(max(5, 1.6 * len(signals) + 2), 3.6))
    width = 0.8 / max(1, len(table))
    x = np.arange(len(signals))
    styles = _styles(results)
    status = {r.controller: (r.status, r.status_time_s) for r in results}
    for i, (ctrl, per) in enumerate(table.items()):
        vals = [per.get(s) for s in signals]
        heights = [v if isinstance(v, (int, float)) and v is not None and np.isfinite(v) and v > 0 else np.nan for v in vals]
        st, t_st = status[ctrl]
        label = ctrl if st == "ok" else f"{ctrl} ({st}" + (f" at {t_st:.1f} s)" if t_st is not None else ")")
        ax.bar(x + (i - (len(table) - 1) / 2) * width, heights, width, label=label, color=styles[ctrl]["color"],
               hatch=None if st == "ok" else "//", edgecolor="white" if st == "ok" else "black")
    ax.set_xticks(x, [_label(s) for s in signals])
    ax.set_yscale("log")
    ax.set_ylabel("tracking RMSE (signal units)")
    ax.grid(True, axis="y", alpha=0.3, which="both")
    ax.legend(fontsize=8)
    ax.set_title("Tracking RMSE (log scale; hatched: run ended early, RMSE up to that time)")
    return fig


# ------------------------------------------------------------------------------------ entry point


def write_plots(out_dir: str | os.PathLike[str], results: Sequence[RunResult],
                thresholds: Mapping[str, Mapping[str, float]] | None = None,
                fdi_channels: Mapping[str, Sequence[str]] | None = None, *,
                scenario: Any = None) -> list[Path]:
    """Write every plot that the signals allow; returns the files written.

    Parameters
    ----------
    out_dir : path-like
        Run directory.
    results : sequence of RunResult
        One per controller (a partial result plots what it has). Their ``events`` give the run-time
        fault windows and the failure declarations marked on the plots.
    thresholds : mapping, optional
        ``controller -> channel -> threshold`` in plot units (from ``RunMeta.thresholds``).
    fdi_channels : mapping, optional
        ``controller -> RunMeta.fdi_channels``; estimates are drawn only for controllers with FDI
        (all when omitted).
    scenario : scenario model or mapping, optional
        The flown scenario (a validated model, or the ``resolved`` mapping of ``results.json``): its
        faults are marked (onset, end) on every time plot. Without it only the faults the runs'
        ``fault_onset``/``fault_end`` events report are marked.
    """
    out = Path(out_dir)
    figures = (
        (fault_figure(results, thresholds or {}, fdi_channels, scenario=scenario), "fault_estimates.png"),
        (tracking_figure(results, scenario=scenario), "tracking.png"),
        (surface_figure(results, scenario=scenario), "surfaces.png"),
        (rmse_figure(results), "rmse.png"),
    )
    return [_save(fig, out / name) for fig, name in figures if fig is not None]
