"""Print the realistic-set table: every scenario of ``scenarios/realistic/`` × every controller.

Usage: ``python scripts/realistic_table.py [-j N] [--no-paired] [scenario.yaml ...]`` (default: every file
of scenarios/realistic/, 2 worker processes).

Table 1 (the headline: does the active FTC at least halve NDI's error, act/ndi ≤ 0.5?): per
scenario, status and plain RMSE (deg, seed eq. 4.31, against the command) on the faulted axis for
active FTC / NDI / INDI / adaptive FTC, the active-FTC/NDI ratio, the active FTC's detection delay from
the fault's onset per faulted channel (with the largest true fault in deg: a delay means little for a
fault under 3°), its false alarms, and the surfaces it declared failed. The fault-free flight reports the worst axis.

Table 2 (explains table 1; ``--no-paired`` skips it): each controller also flies the scenario's
fault-free twin (:func:`aftc_flight.flight.metrics.fault_free_twin`: same seed, hence the same gust
and sensor-noise histories). Per controller: the twin's plain RMSE (the turbulence floor) and the
paired deviation RMSE of the faulted axis, RMS of y_fault(t) − y_free(t)
(:func:`aftc_flight.flight.metrics.paired_deviation_rmse`, which also checks that the two runs are
identical before the fault onset), with the active-FTC/NDI ratio. "lower bound" is the smallest
plain ratio any active FTC could reach with a perfect cancellation of the fault: its own floor over
NDI's plain RMSE. Deterministic: each run uses the scenario's own seed.
"""

from __future__ import annotations

import argparse
import math
import sys
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
CONTROLLERS = ("active-ftc", "ndi", "indi", "adaptive-ftc")
SHORT = {"active-ftc": "active", "ndi": "ndi", "indi": "indi", "adaptive-ftc": "adapt"}


def faulted_axis(channel: str | None) -> str | None:
    """Axis a fault on ``channel`` hits first: aileron (or roll-rate sensor p) → μ,
    elevator/stabilator (or q) → α, rudder (or r) → β; None for anything else."""
    if channel is None:
        return None
    if channel.startswith("aileron") or channel == "p":
        return "mu_deg"
    if channel.startswith(("elevator", "stabilator")) or channel == "q":
        return "alpha_deg"
    if channel.startswith("rudder") or channel == "r":
        return "beta_deg"
    return None


def _one(job: tuple[str, str, bool]) -> dict:
    from aftc_flight.flight import runner
    from aftc_flight.flight.metrics import fault_free_twin
    from aftc_flight.scenario import load_scenario

    path, ctrl, twin = job
    sc = load_scenario(path)
    r = runner.run(fault_free_twin(sc) if twin else sc, ctrl)
    out = {"status": r.status, "t": r.status_time_s, "rmse": dict(r.metrics.get("tracking_rmse", {})),
           "message": r.message, "time_s": r.time_s,
           "true": {ax: r.signals[f"true_{ax}"] for ax in ("beta_deg", "alpha_deg", "mu_deg")}}
    if ctrl == "active-ftc" and not twin:
        out["detection"] = {k: v.get("detection_delay_from_onset_s")
                            for k, v in r.metrics.get("detection", {}).items()}
        # largest true fault per detected channel (deg): the "delay <= 0.5 s for faults >= 3 deg" item
        out["max_fault"] = {k: float(np.max(np.abs(r.signals[f"fault_true_{k}_deg"])))
                            for k in out["detection"] if f"fault_true_{k}_deg" in r.signals}
        out["false_alarms"] = r.metrics.get("false_alarms", {}).get("count")
        # a surface ("aileron_right"), or a channel declared without a surface ("rudder (channel)")
        out["failed"] = [(e.text.split(" ")[1].rstrip(":") + " (channel)") if e.text.startswith("channel ")
                         else e.text.split(" ")[0] for e in r.events if e.kind == "failure_declared"]
    return out


def _ratio(a: float, b: float) -> float:
    return a / b if b > 0 and math.isfinite(a) and math.isfinite(b) else math.nan


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("scenarios", nargs="*", help="scenario files (default: scenarios/realistic/*.yaml)")
    ap.add_argument("-j", "--jobs", type=int, default=2, help="worker processes (default 2)")
    ap.add_argument("--no-paired", action="store_true", help="skip the fault-free twins (table 2)")
    a = ap.parse_args(argv)
    from aftc_flight.flight.metrics import paired_deviation_rmse
    from aftc_flight.scenario import load_scenario

    paths = a.scenarios or sorted(str(p) for p in (ROOT / "scenarios" / "realistic").glob("*.yaml"))
    try:
        scs = {p: load_scenario(p) for p in paths}
    except Exception as e:  # the loader's one-line file:line error
        print(f"error: {str(e).splitlines()[0]}", file=sys.stderr)
        return 2
    other = [p for p in paths if scs[p].plant != "yf22"]
    if other:
        print(f"error: {other[0]}: plant {scs[other[0]].plant!r}; this table flies yf22 scenarios only",
              file=sys.stderr)
        return 2
    jobs = [(p, c, False) for p in paths for c in CONTROLLERS]
    if not a.no_paired:
        jobs += [(p, c, True) for p in paths if scs[p].faults for c in CONTROLLERS]
    with ProcessPoolExecutor(max_workers=max(1, a.jobs)) as ex:
        res = dict(zip(jobs, ex.map(_one, jobs)))

    axes = {}
    for p in paths:
        chans = [f.channel for f in scs[p].faults]
        axis = next((faulted_axis(c) for c in chans if faulted_axis(c)), None)
        if axis is None:  # fault-free: worst axis of the active FTC
            rm = res[(p, "active-ftc", False)]["rmse"]
            axis = max(rm, key=lambda k: rm[k])
        axes[p] = axis
    pairs = {} if a.no_paired else {p: _pair_row(p, scs[p], res, axes[p], paired_deviation_rmse)
                                    for p in paths if scs[p].faults}

    print(f"{'scenario':30s} {'axis':5s} {'active':>7s} {'ndi':>7s} {'indi':>7s} {'adapt':>7s} {'act/ndi':>7s} "
          f"{'pair a/n':>8s}  detection delay from onset / false alarms / declared failed (active FTC)")
    notes = []
    for p in paths:
        axis = axes[p]
        rows = {c: res[(p, c, False)] for c in CONTROLLERS}

        def cell(c: str) -> str:
            r = rows[c]
            mark = {"ok": "", "left_envelope": "~"}.get(r["status"], "*")
            return f"{r['rmse'].get(axis, math.nan):7.2f}" + mark

        v = {c: rows[c]["rmse"].get(axis, math.nan) for c in CONTROLLERS}
        ratio = _ratio(v["active-ftc"], v["ndi"])
        pr = pairs.get(p)
        pcell = f"{_ratio(pr[0]['active-ftc'], pr[0]['ndi']):8.2f}" if pr else f"{'-':>8s}"
        af = rows["active-ftc"]
        mf = af.get("max_fault", {})
        det = ", ".join((f"{k} {d:.2f}s" if d is not None else f"{k} missed")
                        + (f" (max {mf[k]:.1f}°)" if k in mf else "")
                        for k, d in af.get("detection", {}).items())
        print(f"{Path(p).stem:30s} {axis[:-4]:5s} {cell('active-ftc')} {cell('ndi')} {cell('indi')} "
              f"{cell('adaptive-ftc')} {ratio:7.2f} {pcell}  {det or '-'} / FA {af.get('false_alarms')} / "
              f"{', '.join(af.get('failed', [])) or '-'}" + ("" if af["status"] == "ok" else f" [{af['status']}]"))
        if v["indi"] < v["active-ftc"]:
            notes.append(f"{Path(p).stem}: INDI beats active FTC on {axis[:-4]} "
                         f"({v['indi']:.4f} < {v['active-ftc']:.4f} deg)")
    print("* = lost control (RMSE up to the loss); ~ = left the aircraft data's envelope (flown to the end, "
          "RMSE over the whole flight). Plain RMSE (4.31) in deg on the faulted axis "
          "(fault-free: worst axis); act/ndi = active FTC's RMSE over NDI's (<= 0.5: the active FTC at least "
          "halves NDI's error). "
          "pair a/n: the same ratio of the paired deviation RMSE (table below).")
    for n in notes:
        print("note: " + n)
    if a.no_paired:
        return 0

    print("\nFault-attributable: paired deviation RMSE, RMS(y_fault - y_free) with the same seed (deg), "
          "and each controller's fault-free floor")
    print(f"{'scenario':30s} {'axis':5s} " + " ".join(f"{SHORT[c]:>7s}" for c in CONTROLLERS)
          + f" {'act/ndi':>7s}   floor " + " ".join(f"{SHORT[c]:>6s}" for c in CONTROLLERS)
          + "   lower bound act/ndi")
    notes = []
    for p, (pair, floor, bound) in pairs.items():
        axis = axes[p]
        print(f"{Path(p).stem:30s} {axis[:-4]:5s} " + " ".join(f"{pair[c]:7.3f}" for c in CONTROLLERS)
              + f" {_ratio(pair['active-ftc'], pair['ndi']):7.2f}         "
              + " ".join(f"{floor[c]:6.3f}" for c in CONTROLLERS) + f"   {bound:7.2f}")
        if pair["indi"] < pair["active-ftc"]:
            notes.append(f"{Path(p).stem}: INDI's fault-attributable deviation is smaller on {axis[:-4]} "
                         f"({pair['indi']:.3f} < {pair['active-ftc']:.3f} deg)")
    print("paired = the same controller's faulted minus fault-free trajectory (true signal); runs that lost "
          "control are compared up to the loss. floor = plain RMSE of the fault-free twin.")
    for n in notes:
        print("note: " + n)
    return 0


def _pair_row(p: str, sc, res: dict, axis: str, paired_deviation_rmse) -> tuple[dict, dict, float]:
    """(paired deviation RMSE per controller, fault-free floor per controller, active floor / NDI plain)."""
    onset = min(f.shape.first_start_s() for f in sc.faults)
    pair, floor = {}, {}
    for c in CONTROLLERS:
        fr, ff = res[(p, c, False)], res[(p, c, True)]
        try:
            pair[c] = paired_deviation_rmse(fr["time_s"], fr["true"][axis], ff["time_s"], ff["true"][axis],
                                            onset_s=onset)
        except ValueError as e:
            print(f"error: {Path(p).stem} {c}: {e}", file=sys.stderr)
            pair[c] = math.nan
        floor[c] = ff["rmse"].get(axis, math.nan)
    return pair, floor, _ratio(floor["active-ftc"], res[(p, "ndi", False)]["rmse"].get(axis, math.nan))


if __name__ == "__main__":
    sys.exit(main())
