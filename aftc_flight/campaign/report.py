"""What a campaign prints: its tables (never cut when piped) and its progress.

- :func:`campaign_tables` / :func:`print_campaign`: runs and rates, tracking RMSE statistics, and paired
  comparisons, as rich tables. In a terminal they fit its width; piped (not a tty) the console is
  given a width wide enough for any row, so no table is cut or wrapped at 80 columns.
- :class:`Progress`: a tqdm bar on a terminal; piped, one line every ``interval_s`` seconds
  (``done/total``, runs/s, ETA) and one at the end; nothing with ``quiet``.
"""

from __future__ import annotations

import sys
import time
from typing import Any, Mapping, TextIO

from aftc_flight.runtime import STATUS_ERROR, STATUS_INTERRUPTED, STATUS_OK

from .stats import COUNTED_STATUSES, STATUS_NOT_RUN

__all__ = ["campaign_tables", "print_campaign", "Progress", "PIPED_WIDTH"]

#: console width when stdout is not a terminal: rows are never wrapped or cut
PIPED_WIDTH = 1000


def _fmt(value: Any) -> str:
    if value is None:
        return "—"
    v = float(value)
    if v == 0.0:
        return "0"
    if abs(v) >= 1e4 or abs(v) < 1e-3:
        return f"{v:.2e}"
    return f"{v:.4g}"


def _pct(value: Any) -> str:
    return "—" if value is None else f"{100.0 * float(value):.0f} %"


def campaign_tables(document: Mapping[str, Any]) -> list[Any]:
    """Rich tables: runs, rates, detection and false alarms per group × controller; the tracking RMSE
    statistics per group × controller × signal, with the rates they leave out next to the mean; the
    paired comparisons."""
    from rich.markup import escape
    from rich.table import Table

    aggs = document.get("aggregates") or []
    n_seeds = len(document.get("seeds") or [])
    runs = Table(title=f"campaign: {n_seeds} seed(s), status {document.get('status')}", title_justify="left")
    # statuses of a newer runner that this table has no column of: one more column, with their names
    others = any(v for a in aggs for k, v in a["status_counts"].items() if k not in COUNTED_STATUSES)
    for col in ("scenario", "controller", "ok/runs", "lost control", "error", *(("other",) if others else ()),
                "intr/not run", "faulted axis", "RMSE mean", "detected", "delay mean s", "delay p95 s",
                "false alarms", "per h"):
        runs.add_column(col, justify="left" if col in ("scenario", "controller", "faulted axis", "other") else "right")
    for a in aggs:
        c, d, fa, r = a["status_counts"], a["detection"], a["false_alarms"], a.get("rates") or {}
        fx = a.get("faulted_axis") or {}
        other = [escape(", ".join(f"{k} {v} ({_pct(r.get(f'{k}_rate'))})" for k, v in c.items()
                                  if k not in COUNTED_STATUSES and v) or "—")] if others else []
        runs.add_row(escape(str(a["scenario"])), escape(str(a["controller"])), f"{c[STATUS_OK]} / {a['runs']}",
                     f"{a['diverged_or_crashed']} ({_pct(r.get('loss_of_control_rate'))})",
                     f"{c[STATUS_ERROR]} ({_pct(r.get('error_rate'))})", *other,
                     f"{c[STATUS_INTERRUPTED]} / {c[STATUS_NOT_RUN]}",
                     escape(", ".join(fx.get("signals") or [])) or "—", _fmt((fx.get("rmse") or {}).get("mean")),
                     "—" if d["rate"] is None else f"{d['detected']}/{d['faults']} ({100 * d['rate']:.0f} %)",
                     _fmt(d["delay_s"]["mean"]), _fmt(d["delay_s"]["p95"]),
                     "—" if fa["total"] is None else str(fa["total"]), _fmt(fa["per_hour"]))
    rmse = Table(title="tracking RMSE over the ok runs (lost control / error: the share of runs left out)",
                 title_justify="left")
    for col in ("scenario", "controller", "signal", "n", "mean", "lost control", "error", "std", "min", "max", "p95"):
        rmse.add_column(col, justify="left" if col in ("scenario", "controller", "signal") else "right")
    for a in aggs:
        for k, st in a["tracking_rmse"].items():
            rmse.add_row(escape(str(a["scenario"])), escape(str(a["controller"])), escape(str(k)), str(st["n"]),
                         _fmt(st["mean"]), _pct(st.get("loss_of_control_rate")), _pct(st.get("error_rate")),
                         *(_fmt(st[f]) for f in ("std", "min", "max", "p95")))
    tables = [runs, rmse]
    pairs = document.get("paired") or []
    if pairs:
        pt = Table(title="paired: same scenario and seed; ratio of faulted-axis RMSE over the flights both ended ok",
                   title_justify="left")
        for col in ("scenario", "controller", "vs", "flights", "n ok", "geo mean", "median", "p5", "p95",
                    "<= 0.5", "< 1", "lost: only it", "only vs", "both"):
            pt.add_column(col, justify="left" if col in ("scenario", "controller", "vs") else "right")
        for p in pairs:
            q, lost = p["faulted_axis_rmse_ratio"], p["lost_control"]
            a, b = p["controller"], p["versus"]
            pt.add_row(escape("(all)" if p["group"] is None else str(p["group"])), escape(a), escape(b),
                       str(p["flights"]), str(q["n"]), _fmt(q["geometric_mean"]), _fmt(q["median"]), _fmt(q["p5"]),
                       _fmt(q["p95"]), _pct(q["share_at_most_0_5"]), _pct(q["share_below_1"]),
                       str(lost[f"{a}_only"]), str(lost[f"{b}_only"]), str(lost["both"]))
        tables.append(pt)
    return tables


def print_campaign(document: Mapping[str, Any], file: TextIO | None = None) -> None:
    """Print :func:`campaign_tables` (to stdout unless ``file``), full width when not a terminal."""
    from rich.console import Console

    out = file or sys.stdout
    tty = bool(getattr(out, "isatty", lambda: False)())
    if tty:
        console = Console(file=out, soft_wrap=False)
        for t in campaign_tables(document):
            console.print(t)
        return
    wide = Console(file=out, width=PIPED_WIDTH)
    for t in campaign_tables(document):  # each table as wide as its widest row, never cut
        width = wide.measure(t).maximum
        Console(file=out, width=max(width, 20), soft_wrap=False).print(t)


class Progress:
    """Campaign progress on stderr: a bar in a terminal, a line every ``interval_s`` when piped."""

    def __init__(self, total: int, *, quiet: bool, interval_s: float = 5.0, done: int = 0,
                 label: str = "campaign", stream: TextIO | None = None) -> None:
        from tqdm import tqdm

        self.stream = stream or sys.stderr
        tty = bool(getattr(self.stream, "isatty", lambda: False)())
        self.total, self.done0, self.done = total, done, done
        self.interval_s, self.label = float(interval_s), label
        self._lines = not quiet and not tty
        self._bar = tqdm(total=total, initial=done, desc=label, unit="run", leave=False,
                         disable=quiet or not tty, file=self.stream)
        self._t0 = time.perf_counter()
        self._next = self._t0 + self.interval_s

    def write(self, text: str) -> None:
        """A message line that does not break the bar."""
        if self._bar.disable:
            print(text, file=self.stream, flush=True)
        else:
            self._bar.write(text, file=self.stream)

    def line(self) -> str:
        """``campaign: done/total runs (p %), r runs/s, ETA s`` (rate over the runs of this session)."""
        el = max(time.perf_counter() - self._t0, 1e-9)
        rate = (self.done - self.done0) / el
        left = self.total - self.done
        eta = f"{left / rate:.0f} s" if rate > 0 else "—"
        pct = 100.0 * self.done / self.total if self.total else 100.0
        return (f"aftc-flight: {self.label}: {self.done}/{self.total} runs ({pct:.0f} %), "
                f"{rate:.2f} runs/s, ETA {eta}")

    def update(self, n: int = 1) -> None:
        self.done += n
        self._bar.update(n)
        now = time.perf_counter()
        if self._lines and now >= self._next:
            print(self.line(), file=self.stream, flush=True)
            self._next = now + self.interval_s

    def close(self) -> None:
        self._bar.close()
        if self._lines:
            el = time.perf_counter() - self._t0
            rate = (self.done - self.done0) / el if el > 0 else 0.0
            print(f"aftc-flight: {self.label}: {self.done}/{self.total} runs, {self.done - self.done0} in "
                  f"{el:.1f} s ({rate:.2f} runs/s)", file=self.stream, flush=True)
            self._lines = False
