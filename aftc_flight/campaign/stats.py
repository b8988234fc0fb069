"""Campaign aggregation: pure functions over run records (no I/O, no flying).

- :func:`summary_stats`: n, mean, sample std (ddof = 1; None for n < 2), min, max, 95th percentile
  (numpy linear interpolation) of finite values;
- :func:`fault_records`: per-fault detection records of a run (``fault_detections`` when the runner gives
  them, else :func:`aftc_flight.results.detection_records`);
- :func:`faulted_axis`: the tracked signal a run's faults hit first (YF-22: aileron/p/phi → μ,
  elevator/stabilator/q/alpha → α, rudder/r/beta → β; other plants: the tracked signal named after the
  faulted channel, ``x3`` → ``x3_pu``, or for a valve the pressure it feeds, ``u_h2`` → ``p_h2_atm``); None for a fault-free run, whose faulted-axis RMSE is then its
  largest tracking RMSE (basis ``worst``);
- :func:`aggregate_runs`: statistics over the ``ok`` runs, with the loss-of-control (diverged or
  crashed), diverged, crashed and error rates over the runs that ended (ok, diverged, crashed, error)
  stated next to every mean; interrupted and not-run runs are counted, never in a rate;
- :func:`paired_comparisons`: controllers compared on the same scenario and seed: distribution of the
  ratio of their faulted-axis RMSE over the pairs where both ended ``ok``, and how many flights one
  lost control in and the other did not.

Runs are grouped by ``group``: a family's members form one group (the family's name), a plain scenario
is its own group.
"""

from __future__ import annotations

import math
from typing import Any, Iterable, Mapping, Sequence

import numpy as np

from aftc_flight.runtime import STATUS_CRASHED, STATUS_DIVERGED, STATUS_ERROR, STATUS_INTERRUPTED, STATUS_OK

#: status of a run that the campaign never started (stopped by Ctrl-C / SIGTERM first, or still missing)
STATUS_NOT_RUN = "not_run"
COUNTED_STATUSES = (STATUS_OK, STATUS_DIVERGED, STATUS_CRASHED, STATUS_ERROR, STATUS_INTERRUPTED, STATUS_NOT_RUN)
#: the statuses of a run that ended known here (the denominator of every rate); a status a runner
#: returns that is not in this list (a newer runner's) also ended: see :func:`is_ended`
ENDED_STATUSES = (STATUS_OK, STATUS_DIVERGED, STATUS_CRASHED, STATUS_ERROR)
#: statuses of a run that did not end: never persisted, flown again by a resume
NOT_ENDED = (STATUS_INTERRUPTED, STATUS_NOT_RUN)
LOST_CONTROL = (STATUS_DIVERGED, STATUS_CRASHED)


def is_ended(status: Any) -> bool:
    """A run that ended: any status but interrupted or not_run (one unknown here included: it is counted
    and stored under its own name, never dropped)."""
    return isinstance(status, str) and bool(status) and status not in NOT_ENDED
#: the controller every other one is compared with when it is in the campaign
BASELINE = "ndi"

__all__ = ["STATUS_NOT_RUN", "COUNTED_STATUSES", "ENDED_STATUSES", "NOT_ENDED", "LOST_CONTROL", "is_ended", "BASELINE", "DEFINITIONS", "summary_stats", "fault_records",
           "fault_free_time_s", "faulted_axis", "faulted_axis_rmse", "status_rates", "aggregate_runs",
           "aggregate_campaign", "controller_order", "paired_comparison", "paired_comparisons", "ratio_stats"]


def _finite(values: Iterable[Any]) -> np.ndarray:
    return np.array([float(v) for v in values if isinstance(v, (int, float)) and not isinstance(v, bool)
                     and math.isfinite(float(v))], dtype=float)


def summary_stats(values: Iterable[Any]) -> dict[str, Any]:
    """Statistics of the finite numbers in ``values`` (None, NaN, Inf are left out).

    Returns
    -------
    dict
        ``n, mean, std, min, max, p95``; every figure None when ``n == 0``, ``std`` None when ``n < 2``
        (sample standard deviation, ddof = 1); ``p95`` by numpy's linear interpolation.
    """
    xs = _finite(values)
    n = int(xs.size)
    if n == 0:
        return {"n": 0, "mean": None, "std": None, "min": None, "max": None, "p95": None}
    return {"n": n, "mean": float(np.mean(xs)), "std": float(np.std(xs, ddof=1)) if n > 1 else None,
            "min": float(np.min(xs)), "max": float(np.max(xs)), "p95": float(np.percentile(xs, 95.0))}


def fault_records(metrics: Mapping[str, Any]) -> list[dict[str, Any]]:
    """One record per injected fault (``channel, detected, delay_s``...) from a run's metrics.

    ``fault_detections`` (the PEMFC/LFC runners: faults matched to alarms) when present, else the
    results module's :func:`~aftc_flight.results.detection_records` (the YF-22 runner's ``detection``
    per faulted channel plus ``missed_detections``).
    """
    raw = metrics.get("fault_detections")
    if isinstance(raw, list):
        return [dict(r) for r in raw if isinstance(r, Mapping)]
    from aftc_flight.results import detection_records

    return detection_records(metrics)


def fault_free_time_s(intervals: Iterable[tuple[float, float]], duration_s: float) -> float:
    """Length of ``[0, duration_s]`` not covered by any ``(start_s, end_s)`` interval (``end_s`` may be inf)."""
    merged: list[list[float]] = []
    for a, b in sorted((max(0.0, float(a)), min(float(duration_s), float(b))) for a, b in intervals):
        if b <= a:
            continue
        if merged and a <= merged[-1][1]:
            merged[-1][1] = max(merged[-1][1], b)
        else:
            merged.append([a, b])
    return max(0.0, float(duration_s) - sum(b - a for a, b in merged))


_YF22_AXES = (
    (("aileron", "p", "phi"), "mu_deg"),
    (("elevator", "stabilator", "q", "alpha", "theta"), "alpha_deg"),
    (("rudder", "r", "beta"), "beta_deg"),
)


def faulted_axis(channels: Sequence[str], tracked: Sequence[str]) -> str | None:
    """The tracked signal (a key of ``tracking_rmse``) that the first mappable fault channel hits.

    YF-22 channels map by name (``aileron_left`` → ``mu_deg``, ``stabilator_right`` → ``alpha_deg``,
    ``rudder`` → ``beta_deg``, sensors p/q/r, phi/alpha/theta, beta likewise); any other channel maps
    to the tracked signal ``<channel>_<unit>`` when there is one (a valve ``u_<gas>`` to ``p_<gas>_<unit>``).
    None when no channel maps.
    """
    for ch in channels:
        for prefixes, axis in _YF22_AXES:
            if axis in tracked and any(ch == p or ch.startswith(p + "_") for p in prefixes):
                return axis
        for t in tracked:
            if t.startswith(ch + "_") or (ch.startswith("u_") and t.startswith("p_" + ch[2:] + "_")):
                return t
    return None


def faulted_axis_rmse(tracking_rmse: Mapping[str, Any], axis: str | None) -> tuple[str | None, float | None, str]:
    """``(signal, RMSE, basis)`` of a run: the faulted axis (basis ``faulted``), or for a run without one
    the tracked signal with the largest finite RMSE (basis ``worst``); ``(None, None, "none")`` if nothing
    is tracked."""
    if axis is not None:
        v = tracking_rmse.get(axis)
        return axis, (float(v) if isinstance(v, (int, float)) and math.isfinite(float(v)) else None), "faulted"
    finite = {k: float(v) for k, v in tracking_rmse.items()
              if isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(float(v))}
    if not finite:
        return None, None, "none"
    k = max(finite, key=lambda s: finite[s])
    return k, finite[k], "worst"


def status_rates(runs: Sequence[Mapping[str, Any]]) -> dict[str, Any]:
    """Loss-of-control, diverged, crashed, error and ok rates over the runs that ended (``ended``)."""
    ended = [r for r in runs if is_ended(r.get("status"))]
    n = len(ended)

    def rate(statuses: Sequence[str]) -> float | None:
        return sum(1 for r in ended if r.get("status") in statuses) / n if n else None

    out = {"ended": n, "loss_of_control_rate": rate(LOST_CONTROL), "diverged_rate": rate((STATUS_DIVERGED,)),
           "crashed_rate": rate((STATUS_CRASHED,)), "error_rate": rate((STATUS_ERROR,)),
           "ok_rate": rate((STATUS_OK,))}
    for other in sorted({str(r.get("status")) for r in ended} - set(ENDED_STATUSES)):
        out[f"{other}_rate"] = rate((other,))
    return out


def _with_rates(stats: dict[str, Any], rates: Mapping[str, Any]) -> dict[str, Any]:
    """A statistics dict with the rates of the runs it leaves out next to its mean."""
    return {**stats, "over": "ok runs", "loss_of_control_rate": rates["loss_of_control_rate"],
            "diverged_rate": rates["diverged_rate"], "error_rate": rates["error_rate"]}


def aggregate_runs(runs: Sequence[Mapping[str, Any]]) -> dict[str, Any]:
    """Aggregate the run records of one group × controller (see the module docstring for the rules)."""
    others = sorted({str(r.get("status")) for r in runs if is_ended(r.get("status"))} - set(COUNTED_STATUSES))
    counts = {s: sum(1 for r in runs if r.get("status") == s) for s in (*COUNTED_STATUSES, *others)}
    rates = status_rates(runs)
    ok = [r for r in runs if r.get("status") == STATUS_OK]
    signals: list[str] = []
    for r in ok:
        for k in ((r.get("metrics") or {}).get("tracking_rmse") or {}):
            if k not in signals:
                signals.append(k)
    rmse = {k: _with_rates(summary_stats(((r.get("metrics") or {}).get("tracking_rmse") or {}).get(k) for r in ok),
                           rates) for k in signals}
    axes = sorted({str(r.get("faulted_axis")) for r in ok if r.get("faulted_axis")})
    faulted = _with_rates(summary_stats(r.get("faulted_axis_rmse") for r in ok), rates)
    faults = [rec for r in ok for rec in fault_records(r.get("metrics") or {})]
    detected = [rec for rec in faults if rec.get("detected")]
    delays = summary_stats(rec.get("delay_s") for rec in detected)
    fa_runs = [r for r in ok if isinstance((r.get("metrics") or {}).get("false_alarms"), Mapping)]
    fa_total = sum(int(r["metrics"]["false_alarms"].get("count") or 0) for r in fa_runs)
    free_s = sum(float(r.get("fault_free_s") or 0.0) for r in fa_runs)
    return {
        "runs": len(runs),
        "status_counts": counts,
        "diverged_or_crashed": counts[STATUS_DIVERGED] + counts[STATUS_CRASHED],
        "rates": rates,
        "faulted_axis": {"signals": axes, "rmse": faulted},
        "tracking_rmse": rmse,
        "detection": {
            "faults": len(faults),
            "detected": len(detected),
            "rate": len(detected) / len(faults) if faults else None,
            "delay_s": _with_rates({"n": delays["n"], "mean": delays["mean"], "p95": delays["p95"],
                                    "max": delays["max"]}, rates),
        },
        "false_alarms": {
            "runs": len(fa_runs),
            "total": fa_total if fa_runs else None,
            "fault_free_s": free_s if fa_runs else None,
            "per_hour": fa_total / (free_s / 3600.0) if fa_runs and free_s > 0 else None,
        },
    }


def _group(r: Mapping[str, Any]) -> Any:
    return r.get("group") or r.get("scenario")


def aggregate_campaign(runs: Sequence[Mapping[str, Any]], groups: Sequence[tuple[str, str]]) -> list[dict[str, Any]]:
    """One aggregate per ``(group, controller)`` in ``groups`` order (a plain scenario is its own group)."""
    by: dict[tuple[Any, Any], list[Mapping[str, Any]]] = {}
    for r in runs:
        by.setdefault((_group(r), r.get("controller")), []).append(r)
    return [{"scenario": g, "controller": c, **aggregate_runs(by.get((g, c), []))} for g, c in groups]


def controller_order(controllers: Sequence[str]) -> list[str]:
    """Controllers with the baseline (NDI) first, the others in the given order."""
    return ([BASELINE] if BASELINE in controllers else []) + [c for c in controllers if c != BASELINE]


def ratio_stats(ratios: Iterable[float]) -> dict[str, Any]:
    """Distribution of positive finite ratios: n, geometric mean, median, p5, p95, min, max, and the
    shares at most 0.5 and below 1."""
    xs = _finite(ratios)
    xs = xs[xs > 0]
    n = int(xs.size)
    if n == 0:
        return {"n": 0, "geometric_mean": None, "median": None, "p5": None, "p95": None, "min": None,
                "max": None, "share_at_most_0_5": None, "share_below_1": None}
    return {"n": n, "geometric_mean": float(np.exp(np.mean(np.log(xs)))), "median": float(np.median(xs)),
            "p5": float(np.percentile(xs, 5.0)), "p95": float(np.percentile(xs, 95.0)),
            "min": float(np.min(xs)), "max": float(np.max(xs)),
            "share_at_most_0_5": float(np.mean(xs <= 0.5)), "share_below_1": float(np.mean(xs < 1.0))}


def paired_comparison(runs: Sequence[Mapping[str, Any]], a: str, b: str) -> dict[str, Any]:
    """Controller ``a`` against ``b`` over the flights (scenario, seed) both flew to an end."""
    by: dict[tuple[Any, Any], dict[str, Mapping[str, Any]]] = {}
    for r in runs:
        if r.get("controller") in (a, b) and is_ended(r.get("status")):
            by.setdefault((r.get("scenario"), r.get("seed")), {})[r["controller"]] = r
    pairs = [(p[a], p[b]) for p in by.values() if a in p and b in p]
    ratios = []
    for ra, rb in pairs:
        if ra["status"] == STATUS_OK and rb["status"] == STATUS_OK:
            x, y = ra.get("faulted_axis_rmse"), rb.get("faulted_axis_rmse")
            if isinstance(x, (int, float)) and isinstance(y, (int, float)) and y > 0 and math.isfinite(x):
                ratios.append(x / y)
    lost = [(ra["status"] in LOST_CONTROL, rb["status"] in LOST_CONTROL) for ra, rb in pairs]
    return {
        "controller": a, "versus": b, "flights": len(pairs),
        "faulted_axis_rmse_ratio": {"of": f"{a} / {b}", "over": "flights both ended ok", **ratio_stats(ratios)},
        "lost_control": {
            f"{a}_only": sum(1 for x, y in lost if x and not y),
            f"{b}_only": sum(1 for x, y in lost if y and not x),
            "both": sum(1 for x, y in lost if x and y),
            "neither": sum(1 for x, y in lost if not x and not y),
        },
        "error_in_either": sum(1 for ra, rb in pairs if STATUS_ERROR in (ra["status"], rb["status"])),
    }


def paired_comparisons(runs: Sequence[Mapping[str, Any]], group_controllers: Sequence[tuple[str, Sequence[str]]]
                       ) -> list[dict[str, Any]]:
    """Per group, and over the whole campaign (group None), every pair of controllers: each one against
    every controller before it in :func:`controller_order` (so always against NDI when it flew)."""
    out: list[dict[str, Any]] = []
    all_ctrls: list[str] = []
    for group, ctrls in group_controllers:
        order = controller_order(list(ctrls))
        rs = [r for r in runs if _group(r) == group]
        for i, a in enumerate(order):
            for b in order[:i]:
                out.append({"group": group, **paired_comparison(rs, a, b)})
        all_ctrls += [c for c in ctrls if c not in all_ctrls]
    if len(group_controllers) > 1:
        order = controller_order(all_ctrls)
        for i, a in enumerate(order):
            for b in order[:i]:
                out.append({"group": None, **paired_comparison(runs, a, b)})
    return out


DEFINITIONS = {
    "statistics": "over the runs with status ok; std is the sample std (ddof=1), p95 numpy's linear "
                  "interpolation; each mean states the loss-of-control, diverged and error rates of its "
                  "group next to it",
    "rates": "over the runs that ended (ok, diverged, crashed, error); loss of control = diverged or crashed; "
             "interrupted and not_run runs are counted only",
    "faulted_axis": "the tracked signal the first fault hits (YF-22: aileron/p/phi -> mu, elevator/stabilator/"
                    "q/alpha -> alpha, rudder/r/beta -> beta; other plants: the signal named after the "
                    "channel); a fault-free run uses its largest tracking RMSE (basis worst)",
    "paired": "controllers on the same scenario and seed: ratio of faulted-axis RMSE over the flights both "
              "ended ok (geometric mean, median, p5, p95, shares <= 0.5 and < 1), and the flights in which "
              "one lost control and the other did not; group null = the whole campaign",
    "detection_rate": "detected faults / injected faults over the ok runs (the runner's per-fault records)",
    "false_alarms_per_hour": "total false alarms / total fault-free time; a run's fault-free time is the "
                             "runner's false_alarms.fault_free_s if it gives one (fault_free_basis runner), "
                             "else the simulated time with no scenario fault active (basis scenario)",
}
