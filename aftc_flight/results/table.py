"""The seed-style comparison table (rows: tracked signals and detection figures; columns: controllers)."""

from __future__ import annotations

from typing import Any, Mapping, Sequence

from rich.console import Console
from rich.table import Table
from rich.text import Text

__all__ = ["table_rows", "comparison_table", "print_comparison"]


def _fmt(value: Any) -> str:
    if value is None:
        return "—"
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, (int, float)):
        v = float(value)
        if v == 0.0:
            return "0"
        if abs(v) >= 1e4 or abs(v) < 1e-3:
            return f"{v:.3e}"
        return f"{v:.4g}"
    return str(value)


def _detection_rows(entries: Mapping[str, Mapping[str, Any]]) -> list[tuple[str, dict[str, Any]]]:
    rows: dict[str, dict[str, Any]] = {}
    for ctrl, entry in entries.items():
        for det in entry.get("detections") or []:
            if not isinstance(det, Mapping):
                continue
            ch = det.get("channel", "?")
            keys = [("detection_delay_from_onset_s", "detection delay from onset [s]"),
                    ("detection_delay_from_threshold_s", "detection delay from threshold [s]")]
            if "detection_delay_from_onset_s" not in det:  # a results.json written before the two delays
                keys.append(("delay_s", "detection delay [s]"))
            for key, label in keys + [("estimate_rmse", "estimate RMSE"), ("isolation_correct", "isolated correctly")]:
                matches = [k for k in det if k == key or k.startswith(key + "_")]
                for k in matches:
                    unit = k[len(key):].lstrip("_")
                    name = f"{ch}: {label}" + (f" [{unit}]" if unit else "")
                    rows.setdefault(name, {})[ctrl] = det[k]
            rows.setdefault(f"{ch}: detected", {})[ctrl] = det.get("detected", True)
        fa = entry.get("false_alarms")
        if isinstance(fa, Mapping) and "count" in fa:
            rows.setdefault("false alarms", {})[ctrl] = fa["count"]
    return list(rows.items())


def _other_rmse_rows(entries: Mapping[str, Mapping[str, Any]]) -> list[tuple[str, dict[str, Any]]]:
    """Plant-specific RMSE tables (e.g. the LFC's ``attacked_state_rmse``, seed Table 6.1)."""
    rows: dict[str, dict[str, Any]] = {}
    for ctrl, entry in entries.items():
        for key, per in (entry.get("metrics") or {}).items():
            if (not key.endswith("_rmse") or key in ("tracking_rmse", "detection_rmse")
                    or key.startswith("estimate_rmse") or not isinstance(per, Mapping)):
                continue
            for sig, value in per.items():
                rows.setdefault(f"{key.replace('_', ' ')} {sig}", {})[ctrl] = value
    return list(rows.items())


def _status(entry: Mapping[str, Any]) -> str:
    status = str(entry.get("status"))
    t = entry.get("status_time_s")
    return f"{status} at {t:.1f} s" if status != "ok" and isinstance(t, (int, float)) else status


def table_rows(entries: Mapping[str, Mapping[str, Any]],
               reference: Mapping[str, Any] | None = None) -> list[tuple[str, dict[str, Any]]]:
    """``[(row label, {controller: value})]``: tracking RMSE per signal, detection figures, status.

    ``reference`` (a scenario's ``reference`` section as a mapping) adds, under each RMSE row, a row of
    the published values labelled with their source.
    """
    rows: list[tuple[str, dict[str, Any]]] = []
    signals: list[str] = []
    for entry in entries.values():
        for k in (entry.get("metrics") or {}).get("tracking_rmse") or {}:
            if k not in signals:
                signals.append(k)
    ref = (reference or {}).get("tracking_rmse") or {}
    for s in signals:
        rows.append((f"RMSE {s}", {c: ((e.get("metrics") or {}).get("tracking_rmse") or {}).get(s) for c, e in entries.items()}))
        published = {c: ref[c][s] for c in entries if s in ref.get(c, {})}
        if published:
            rows.append((f"  {reference.get('source')}", published))
    rows.extend(_other_rmse_rows(entries))
    rows.extend(_detection_rows(entries))
    rows.append(("status", {c: _status(e) for c, e in entries.items()}))
    return rows


def comparison_table(entries: Mapping[str, Mapping[str, Any]], title: str,
                     reference: Mapping[str, Any] | None = None) -> Table:
    """A :class:`rich.table.Table` of :func:`table_rows`."""
    table = Table(title=Text(title), show_lines=False)
    table.add_column("", style="bold", no_wrap=True)
    controllers: Sequence[str] = list(entries)
    for c in controllers:
        table.add_column(c, justify="right", no_wrap=True)
    for label, values in table_rows(entries, reference):
        table.add_row(Text(label), *[Text(_fmt(values.get(c))) for c in controllers])  # no markup: "[s]" is a unit
    return table


def print_comparison(entries: Mapping[str, Mapping[str, Any]], title: str, console: Console | None = None,
                     reference: Mapping[str, Any] | None = None) -> None:
    """Print the comparison table to ``console`` (stdout by default), with published values if given."""
    if console is None:  # a pipe or a file gets the whole table, not one cut to 80 columns
        import sys

        console = Console() if sys.stdout.isatty() else Console(width=160)
    console.print(comparison_table(entries, title, reference))
    if reference and reference.get("note"):
        console.print(Text(f"{reference.get('source')}: {reference['note']}"))
