"""Grouping of step-record signal names into the panels and messages the sinks publish.

Pure functions over ``RunMeta.signal_names`` (docs/ARCHITECTURE.md, "The step record"). Nothing here
imports Rerun or pymavlink.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from typing import Mapping, Sequence

_CMD_RE = re.compile(r"^(?P<base>[a-z][a-z0-9]*)_cmd_(?P<unit>[a-z]+)$")
_SURF_CMD_RE = re.compile(r"^surf_cmd_(?P<surface>.+)_deg$")
_FAULT_EST_RE = re.compile(r"^fault_est_(?P<channel>.+?)_(?P<unit>deg|rad|dps|mps|pu|atm|[a-z0-9]+)$")

#: Order in which YF-22 tracking panels are shown (others follow alphabetically).
_TRACKING_ORDER = ("alpha", "beta", "mu", "p", "q", "r", "vt")


@dataclass(frozen=True)
class SeriesGroup:
    """Several signals drawn in one panel (one Rerun entity with one series per signal).

    Attributes
    ----------
    key : str
        Short group name (``alpha``, ``aileron_left``, ...).
    signals : tuple of str
        Step-record names, in series order.
    labels : tuple of str
        Legend label per signal.
    unit : str
        Unit suffix shared by the signals, for the panel title.
    """

    key: str
    signals: tuple[str, ...]
    labels: tuple[str, ...]
    unit: str = ""


@dataclass(frozen=True)
class SignalLayout:
    """Signal names of one run sorted into panels."""

    tracking: tuple[SeriesGroup, ...]
    surfaces: tuple[SeriesGroup, ...]
    #: FDI channel -> group (injected, estimate); thresholds are added by the Rerun sink
    fdi: tuple[SeriesGroup, ...]
    alarms: tuple[SeriesGroup, ...]
    other: tuple[str, ...]

    def used(self) -> set[str]:
        """Names that appear in one of the panel groups."""
        out: set[str] = set()
        for groups in (self.tracking, self.surfaces, self.fdi, self.alarms):
            for g in groups:
                out.update(g.signals)
        return out


def _fdi_unit(names: set[str], channel: str) -> str | None:
    for n in names:
        m = _FAULT_EST_RE.match(n)
        if m and m.group("channel") == channel:
            return m.group("unit")
    return None


def fdi_channels(signal_names: Sequence[str], declared: Sequence[str] = ()) -> tuple[str, ...]:
    """FDI channels of a run: the declared ones, else those with an ``fault_est_<c>_<unit>`` signal.

    Parameters
    ----------
    signal_names : sequence of str
        The run's step-record names.
    declared : sequence of str
        ``RunMeta.fdi_channels``.

    Returns
    -------
    tuple of str
    """
    if declared:
        return tuple(declared)
    found: list[str] = []
    for n in signal_names:
        m = _FAULT_EST_RE.match(n)
        if m and m.group("channel") not in found:
            found.append(m.group("channel"))
    return tuple(found)


def fault_signal(signal_names: Sequence[str], kind: str, channel: str) -> str | None:
    """Name of ``fault_<kind>_<channel>_<unit>`` in the run (kind ``est`` or ``true``), or None."""
    prefix = f"fault_{kind}_{channel}_"
    for n in signal_names:
        if n.startswith(prefix) and "_" not in n[len(prefix):]:
            return n
    return None


def layout_signals(signal_names: Sequence[str], declared_fdi: Sequence[str] = ()) -> SignalLayout:
    """Sort a run's step-record names into the panels of the default view.

    Parameters
    ----------
    signal_names : sequence of str
        ``RunMeta.signal_names``.
    declared_fdi : sequence of str
        ``RunMeta.fdi_channels`` (empty: discovered from ``fault_est_*`` names).

    Returns
    -------
    SignalLayout
        Commands vs response (``X_cmd_U`` with ``X_U``, plus ``true_X_U`` when present), surface
        command vs position, injected fault vs estimate and alarm/failed flags per FDI channel, and
        every remaining name.
    """
    names = set(signal_names)
    tracking: list[SeriesGroup] = []
    for n in signal_names:
        m = _CMD_RE.match(n)
        if not m:
            continue
        base, unit = m.group("base"), m.group("unit")
        resp = f"{base}_{unit}"
        if resp not in names:
            continue
        sigs, labels = [n, resp], ["command", "measured"]
        if f"true_{resp}" in names:
            sigs.append(f"true_{resp}")
            labels.append("true")
        tracking.append(SeriesGroup(base, tuple(sigs), tuple(labels), unit))
    order = {k: i for i, k in enumerate(_TRACKING_ORDER)}
    tracking.sort(key=lambda g: (order.get(g.key, len(order)), g.key))

    surfaces: list[SeriesGroup] = []
    for n in signal_names:
        m = _SURF_CMD_RE.match(n)
        if m and f"surf_pos_{m.group('surface')}_deg" in names:
            s = m.group("surface")
            surfaces.append(SeriesGroup(s, (n, f"surf_pos_{s}_deg"), ("command", "position"), "deg"))

    fdi: list[SeriesGroup] = []
    alarms: list[SeriesGroup] = []
    for c in fdi_channels(signal_names, declared_fdi):
        est = fault_signal(signal_names, "est", c)
        true = fault_signal(signal_names, "true", c)
        sigs = tuple(s for s in (true, est) if s is not None)
        labels = tuple(lab for s, lab in ((true, "injected"), (est, "estimate")) if s is not None)
        if sigs:
            fdi.append(SeriesGroup(c, sigs, labels, _fdi_unit(names, c) or ""))
        flags = tuple(s for s in (f"alarm_{c}", f"failed_{c}") if s in names)
        if flags:
            alarms.append(SeriesGroup(c, flags, tuple(f.split("_")[0] for f in flags)))

    layout = SignalLayout(tuple(tracking), tuple(surfaces), tuple(fdi), tuple(alarms), ())
    used = layout.used()
    other = tuple(n for n in signal_names if n not in used)
    return SignalLayout(layout.tracking, layout.surfaces, layout.fdi, layout.alarms, other)


def active_flags(values: Mapping[str, float], channels: Sequence[str], prefix: str) -> list[str]:
    """Channels whose ``<prefix>_<channel>`` flag is set (> 0.5) in one step record."""
    out = []
    for c in channels:
        v = values.get(f"{prefix}_{c}")
        if v is not None and v > 0.5:
            out.append(c)
    return out
