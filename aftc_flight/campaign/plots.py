"""Campaign plots (matplotlib, Agg backend): envelopes over a family's parameters, and box plots.

- ``envelope_<group>.png`` for each group whose runs vary at least one family parameter: over the two
  envelope parameters (``x`` across, ``y`` up; by default the first two parameters of the family that
  take more than one value), one row per controller: the geometric mean, per cell, of the faulted-axis
  RMSE ratio to NDI on the same scenario and seed (flights where both ended ok; log colour scale, blue =
  better than NDI), and the loss-of-control rate (diverged or crashed over the runs that ended). A
  numeric parameter with more than :data:`MAX_LEVELS` distinct values is cut into equal-width bins
  (equal-ratio bins when it spans a decade or more and they share the flights more evenly, as for
  log-uniform samples); each cell prints its value and how many flights it holds.
- ``boxplots.png``: per group, one box per controller of the faulted-axis RMSE over the ok runs (log
  scale), with how many runs lost control written under each box; ``boxplots_<group>.png`` the same
  for a family, per level (or bin) of its first envelope parameter.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np

from .stats import BASELINE, LOST_CONTROL, controller_order, is_ended

__all__ = ["MAX_LEVELS", "envelope_params", "envelope_figure", "boxplot_figure", "write_campaign_plots"]

MAX_LEVELS = 8
N_BINS = 6


def _group(r: Mapping[str, Any]) -> Any:
    return r.get("group") or r.get("scenario")


def envelope_params(runs: Sequence[Mapping[str, Any]], chosen: Sequence[str] | None = None) -> list[str]:
    """The (at most two) parameters an envelope is drawn over: ``chosen`` where given, else the first two
    parameters (in the family's order) that take more than one value among ``runs``."""
    if chosen:
        return list(chosen)[:2]
    order: list[str] = []
    values: dict[str, set[str]] = {}
    for r in runs:
        for k, v in (r.get("params") or {}).items():
            if k not in values:
                order.append(k)
                values[k] = set()
            values[k].add(repr(v))
    return [k for k in order if len(values[k]) > 1][:2]


def _is_number(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(float(v))


def _tick(v: float) -> str:
    """A bin edge as a short plain number: 2990, 581, 33.4, 0.25."""
    return f"{v:.0f}" if abs(v) >= 100 else f"{v:.3g}"


def _levels(values: Sequence[Any]) -> tuple[list[str], Any]:
    """Tick labels of a parameter's levels, and a function from a value to its level (None if absent)."""
    present = [v for v in values if v is not None]
    distinct = sorted({repr(v): v for v in present}.values(), key=lambda v: (not _is_number(v), v if _is_number(v) else str(v)))
    if present and all(_is_number(v) for v in present) and len(distinct) > MAX_LEVELS:
        lo, hi = float(min(present)), float(max(present))
        edges = np.linspace(lo, hi, N_BINS + 1)
        if lo > 0 and hi / lo >= 10.0:  # over a decade or more: bins of equal ratio where they share the
            geo = np.geomspace(lo, hi, N_BINS + 1)  # flights more evenly (log-uniform samples)
            xs = np.array(present, dtype=float)
            if np.histogram(xs, geo)[0].max() < np.histogram(xs, edges)[0].max():
                edges = geo
        labels = [f"{_tick(edges[i])}–{_tick(edges[i + 1])}" for i in range(N_BINS)]

        def level(v: Any) -> int | None:
            if not _is_number(v):
                return None
            return int(min(N_BINS - 1, max(0, np.searchsorted(edges, float(v), side="right") - 1)))

        return labels, level
    labels = [f"{v:.4g}" if _is_number(v) else str(v) for v in distinct]
    index = {repr(v): i for i, v in enumerate(distinct)}
    return labels, lambda v: index.get(repr(v))


def _short(key: str) -> str:
    return key if len(key) <= 40 else "…" + key[-39:]


#: unit suffixes of scenario keys and signal names, and how an axis label writes them
UNITS = (("_mps", "m/s"), ("_kts", "kt"), ("_dps", "deg/s"), ("_deg", "deg"), ("_rad", "rad"), ("_pu", "pu"),
         ("_atm", "atm"), ("_m", "m"), ("_ft", "ft"), ("_s", "s"), ("_a", "A"), ("_hz", "Hz"))


def unit_of(name: str) -> str | None:
    """The unit a key path or signal name states by its suffix (``initial.airspeed_mps`` -> ``m/s``)."""
    low = name.lower()
    for suffix, unit in UNITS:
        if low.endswith(suffix):
            return unit
    return None


def axis_label(key: str) -> str:
    """``initial.airspeed_mps [m/s]``; a key without a unit suffix as it is."""
    unit = unit_of(key)
    return _short(key) + (f" [{unit}]" if unit else "")


def _common_prefix(names: Sequence[str]) -> str:
    """The prefix up to a ``-`` or ``_`` that all of (two or more) ``names`` share, or ''."""
    if len(names) < 2:
        return ""
    pre = names[0]
    for n in names[1:]:
        while not n.startswith(pre):
            pre = pre[:-1]
    cut = max(pre.rfind("-"), pre.rfind("_"))
    return pre[:cut + 1] if cut > 0 and all(len(n) > cut + 1 for n in names) else ""


def envelope_figure(runs: Sequence[Mapping[str, Any]], params: Sequence[str], title: str) -> Any:
    """The envelope figure of one group's runs over ``params`` (one or two key paths)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.colors import LogNorm

    px = params[0]
    py = params[1] if len(params) > 1 else None
    xs_labels, xl = _levels([(r.get("params") or {}).get(px) for r in runs])
    ys_labels, yl = (_levels([(r.get("params") or {}).get(py) for r in runs]) if py else (["all"], lambda v: 0))
    ctrls = controller_order(list(dict.fromkeys(r["controller"] for r in runs)))
    base = {(r.get("scenario"), r.get("seed")): r for r in runs if r.get("controller") == BASELINE}
    nx, ny = len(xs_labels), len(ys_labels)
    has_ratio = bool(base) and len(ctrls) > 1
    ncols = 2 if has_ratio else 1
    cell_w = max(0.55, min(1.1, 9.0 / max(nx, 1)))
    fig_w = max(6.0, 1.8 + ncols * (nx * cell_w + 2.2))
    fig_h = max(3.0, 1.0 + len(ctrls) * (ny * 0.5 + 1.3))
    fig, axes = plt.subplots(len(ctrls), ncols, figsize=(fig_w, fig_h), squeeze=False, constrained_layout=True)
    fig.suptitle(title + ("\nratio: geometric mean per cell over the flights where both ended ok (n; grey: none); "
                          "loss of control: lost / runs ended (grey: no flight)" if has_ratio else
                          "\nloss of control: lost / runs ended per cell (grey: no flight)"), fontsize=10)
    norm = LogNorm(vmin=0.1, vmax=10.0)
    for i, c in enumerate(ctrls):
        mine = [r for r in runs if r.get("controller") == c]
        loc_k = np.zeros((ny, nx))
        loc_n = np.zeros((ny, nx))
        logs: list[list[list[float]]] = [[[] for _ in range(nx)] for _ in range(ny)]
        for r in mine:
            p = r.get("params") or {}
            ix, iy = xl(p.get(px)), (yl(p.get(py)) if py else 0)
            if ix is None or iy is None or not is_ended(r.get("status")):
                continue
            loc_n[iy, ix] += 1
            loc_k[iy, ix] += r.get("status") in LOST_CONTROL
            b = base.get((r.get("scenario"), r.get("seed")))
            if c != BASELINE and b is not None and r.get("status") == "ok" and b.get("status") == "ok":
                x, y = r.get("faulted_axis_rmse"), b.get("faulted_axis_rmse")
                if _is_number(x) and _is_number(y) and x > 0 and y > 0:
                    logs[iy][ix].append(math.log(x / y))
        ax_ratio = axes[i][0] if has_ratio else None
        ax_loc = axes[i][1] if has_ratio else axes[i][0]
        if ax_ratio is not None:
            if c == BASELINE:
                ax_ratio.set_axis_off()
                ax_ratio.text(0.5, 0.5, f"{c}: the baseline of the ratios", ha="center", va="center",
                              transform=ax_ratio.transAxes, fontsize=9)
            else:
                gm = np.array([[math.exp(float(np.mean(v))) if v else np.nan for v in row] for row in logs])
                im = ax_ratio.imshow(np.clip(gm, 0.1, 10.0), origin="lower", aspect="auto", cmap="RdBu_r", norm=norm)
                ax_ratio.set_facecolor("0.88")  # grey: no flight of that cell where both ended ok
                for iy in range(ny):
                    for ix in range(nx):
                        n = len(logs[iy][ix])
                        if not n and loc_n[iy, ix]:
                            ax_ratio.text(ix, iy, "no ok\npair", ha="center", va="center", fontsize=6, color="0.35")
                        if n:
                            v = gm[iy, ix]
                            dark = v < 0.25 or v > 4.0
                            ax_ratio.text(ix, iy, f"{v:.2g}\nn={n}", ha="center", va="center", fontsize=7,
                                          color="white" if dark else "black")
                ax_ratio.set_title(f"{c} / {BASELINE}: faulted-axis RMSE ratio", fontsize=9)
                cb = fig.colorbar(im, ax=ax_ratio, shrink=0.9)
                cb.set_label(f"RMSE ratio {c} / {BASELINE} (< 1: better)", fontsize=8)
                cb.set_ticks([0.1, 0.2, 0.5, 1.0, 2.0, 5.0, 10.0])
                cb.set_ticklabels(["≤ 0.1", "0.2", "0.5", "1", "2", "5", "≥ 10"])
                cb.ax.tick_params(labelsize=7)
        with np.errstate(invalid="ignore", divide="ignore"):
            rate = np.where(loc_n > 0, loc_k / np.maximum(loc_n, 1), np.nan)
        im2 = ax_loc.imshow(rate, origin="lower", aspect="auto", cmap="Reds", vmin=0.0, vmax=1.0)
        ax_loc.set_facecolor("0.88")  # grey: no flight in that cell
        for iy in range(ny):
            for ix in range(nx):
                if loc_n[iy, ix]:
                    ax_loc.text(ix, iy, f"{int(loc_k[iy, ix])}/{int(loc_n[iy, ix])}", ha="center", va="center",
                                fontsize=7, color="white" if rate[iy, ix] > 0.6 else "black")
        ax_loc.set_title(f"{c}: loss-of-control rate", fontsize=9)
        cb2 = fig.colorbar(im2, ax=ax_loc, shrink=0.9)
        cb2.set_label("lost control / runs ended", fontsize=8)
        cb2.ax.tick_params(labelsize=7)
        for ax in ([ax_ratio] if ax_ratio is not None and c != BASELINE else []) + [ax_loc]:
            slant = nx * max(map(len, xs_labels)) > 48
            ax.set_xticks(range(nx))
            ax.set_xticklabels(xs_labels, rotation=35 if slant else 0, ha="right" if slant else "center",
                               rotation_mode="anchor", fontsize=8)
            ax.set_yticks(range(ny))
            ax.set_yticklabels(ys_labels, fontsize=8)
            ax.set_xlabel(axis_label(px), fontsize=9)
            ax.set_ylabel(axis_label(py) if py else "", fontsize=9)
    return fig


def _log_ticks(axis: Any) -> None:
    """Ticks at 1, 2 and 5 of each decade of a log axis, written as plain numbers (0.5, 2, 10)."""
    from matplotlib.ticker import FuncFormatter, LogLocator, NullFormatter

    axis.set_major_locator(LogLocator(base=10, subs=(1.0, 2.0, 5.0)))
    axis.set_major_formatter(FuncFormatter(lambda v, _pos: f"{v:g}"))
    axis.set_minor_formatter(NullFormatter())


def boxplot_figure(runs: Sequence[Mapping[str, Any]], title: str, by: Any = None, xlabel: str | None = None) -> Any:
    """Per group (or per value of ``by(run)``, in the order first met), one box per controller of the
    faulted-axis RMSE of the ok runs (log scale), with "lost control / runs ended" under each box."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    key = by or _group
    runs = [r for r in runs if key(r) is not None]
    groups = list(dict.fromkeys(key(r) for r in runs))
    ctrls = controller_order(list(dict.fromkeys(r["controller"] for r in runs)))
    colours = plt.get_cmap("tab10")
    width = 0.8 / max(len(ctrls), 1)
    n_max = max((sum(1 for r in runs if key(r) == g and r.get("controller") == c) for g in groups for c in ctrls),
                default=1)
    names = [str(g) for g in groups]
    prefix = _common_prefix(names)
    labels = [n[len(prefix):] for n in names]
    longest = max((len(x) for x in labels), default=1)
    slanted = len(groups) > 3 and longest > 8
    fig_w = min(30.0, max(7.5, 2.5 + len(groups) * (0.3 + 0.42 * len(ctrls))))
    fig_h = 4.8 + (min(longest, 40) * 0.055 if slanted else 0.3)
    fig, ax = plt.subplots(figsize=(fig_w, fig_h), constrained_layout=True)
    # "lost/runs" under each box: across when it fits in a box's width, else upright
    upright = (fig_w - 2.5) / max(len(groups), 1) * width * 72 < 4.2 * (2 * len(str(n_max)) + 1)
    axis_names: set[str] = set()
    for j, c in enumerate(ctrls):
        data, pos, notes = [], [], []
        for g_i, g in enumerate(groups):
            rs = [r for r in runs if key(r) == g and r.get("controller") == c]
            ok = [float(r["faulted_axis_rmse"]) for r in rs if r.get("status") == "ok"
                  and _is_number(r.get("faulted_axis_rmse")) and r["faulted_axis_rmse"] > 0]
            axis_names.update(str(r["faulted_axis"]) for r in rs if r.get("faulted_axis"))
            ended = [r for r in rs if is_ended(r.get("status"))]
            lost = sum(1 for r in ended if r.get("status") in LOST_CONTROL)
            x = g_i + (j - (len(ctrls) - 1) / 2) * width
            if ok:
                data.append(ok)
                pos.append(x)
            if ended:
                notes.append((x, f"{lost}/{len(ended)}", lost > 0))
        if data:
            bp = ax.boxplot(data, positions=pos, widths=width * 0.85, patch_artist=True, manage_ticks=False,
                            flierprops={"markersize": 3, "markeredgecolor": colours(j % 10)},
                            medianprops={"color": "black", "linewidth": 1.2})
            for patch in bp["boxes"]:
                patch.set_facecolor(colours(j % 10))
                patch.set_alpha(0.6)
        for x, text, bad in notes:
            ax.annotate(text, (x, 0.0), xycoords=("data", "axes fraction"), xytext=(0, -3), textcoords="offset points",
                        ha="center", va="top", fontsize=7, color="tab:red" if bad else "0.3",
                        rotation=90 if upright else 0)
        ax.plot([], [], color=colours(j % 10), lw=6, alpha=0.6, label=c)
    ax.set_yscale("log")
    _log_ticks(ax.yaxis)
    ax.set_xticks(range(len(groups)))
    ax.set_xticklabels(labels, rotation=30 if slanted else 0, ha="right" if slanted else "center",
                       rotation_mode="anchor", fontsize=8)
    ax.tick_params(axis="x", length=0, pad=6 + (4.2 * (2 * len(str(n_max)) + 1) if upright else 10))
    ax.set_xlim(-0.6, len(groups) - 0.4)
    units = {unit_of(n) for n in axis_names}
    unit = f" [{units.pop()}]" if len(units) == 1 and None not in units else ""
    ax.set_ylabel(f"faulted-axis RMSE{unit}, ok runs (log scale)", fontsize=9)
    if xlabel is not None:
        ax.set_xlabel(xlabel, fontsize=9)
    elif prefix:
        ax.set_xlabel(f"scenario ({prefix}…)", fontsize=9)
    ax.grid(axis="y", which="both", alpha=0.3)
    ax.legend(loc="upper left", bbox_to_anchor=(1.005, 1.0), fontsize=8, title="controller", title_fontsize=8,
              frameon=False)
    ax.text(1.005, 0.0, "under each box:\nlost control / runs\n(red: some lost)" +
            (f"\n\nfaulted axes:\n" + "\n".join(sorted(axis_names)) if axis_names else ""),
            transform=ax.transAxes, fontsize=7, va="bottom", ha="left", color="0.3")
    ax.set_title(title, fontsize=11)
    return fig


def _safe(name: str) -> str:
    return "".join(ch if ch.isalnum() or ch in "-_." else "_" for ch in name)


def write_campaign_plots(out_dir: str | Path, runs: Sequence[Mapping[str, Any]],
                         envelopes: Sequence[Sequence[str]] | None = None) -> list[Path]:
    """Write ``boxplots.png`` and, per group that varies a family parameter, one envelope plot per entry
    of ``envelopes`` (default: one over :func:`envelope_params`): ``envelope_<group>.png``, or
    ``envelope_<group>_<x>_<y>.png`` when several are asked for. Returns the paths written."""
    import matplotlib.pyplot as plt

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    written: list[Path] = []
    if not runs:
        return written
    fig = boxplot_figure(runs, "faulted-axis RMSE per scenario group and controller")
    written.append(out / "boxplots.png")
    fig.savefig(written[-1], dpi=110)
    plt.close(fig)
    asked = [list(e) for e in envelopes or [] if e]
    for g in dict.fromkeys(_group(r) for r in runs):
        rs = [r for r in runs if _group(r) == g]
        first = envelope_params(rs, asked[0] if asked else None)[:1]
        if first and any(first[0] in (r.get("params") or {}) for r in rs):
            labels, level = _levels([(r.get("params") or {}).get(first[0]) for r in rs])

            def by(r: Mapping[str, Any], _k: str = first[0]) -> Any:
                i = level((r.get("params") or {}).get(_k))
                return None if i is None else labels[i]

            ordered = sorted(rs, key=lambda r: labels.index(by(r)) if by(r) is not None else -1)
            fig = boxplot_figure(ordered, f"{g}: faulted-axis RMSE per {first[0]} and controller", by=by,
                                 xlabel=axis_label(first[0]))
            written.append(out / f"boxplots_{_safe(str(g))}.png")
            fig.savefig(written[-1], dpi=110)
            plt.close(fig)
        for chosen in asked or [None]:
            params = envelope_params(rs, chosen)
            if not params or not all(any(p in (r.get("params") or {}) for r in rs) for p in params):
                continue
            name = f"envelope_{_safe(str(g))}" + ("_" + "_".join(_safe(p) for p in params) if len(asked) > 1 else "")
            fig = envelope_figure(rs, params, f"{g}: envelope over {' × '.join(params)}")
            written.append(out / f"{name}.png")
            fig.savefig(written[-1], dpi=110)
            plt.close(fig)
    return written
