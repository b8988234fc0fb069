"""The claims made about the realistic (turbulent, noisy, model-error) cases, on shortened windows.

* Aileron bias step (5° at 12 s): active FTC's plain μ RMSE (seed eq. 4.31) is far below half of
  NDI's (the issue-4 criterion; full 40 s run: 0.54 vs 8.29°).
* Left-rudder hardover (10° at 12 s) and left-stabilator float: the plain RMSE ratio active/NDI
  misses 0.5 because both controllers sit on the same turbulence floor; the fault-attributable part,
  the paired deviation RMSE against a fault-free twin flown with the same seed
  (:func:`aftc_flight.flight.metrics.paired_deviation_rmse`), is at most half of NDI's, and the
  pairing is exact (identical trajectories before the onset, checked by the metric).
* The floor argument itself: active FTC's fault-free floor is more than half of NDI's plain RMSE
  on the hardover's β, so no cancellation of the fault can halve the plain RMSE there.
* Right aileron stuck (5° at 12 s, declared and reallocated): keeping the aileron compensation on
  after the declaration, with the stuck surface's measured position in the residual
  (``FDISettings.compensate_after_declaration``, step 8 of :mod:`aftc_flight.controllers.active_ftc`),
  more than halves active FTC's μ RMSE against the seed's switch-off (full 40 s run: 0.57 vs 1.31°;
  from the declaration on, in the 30 s window of the test: 0.54 vs 1.47°).

* Aileron command-link dropout: the ailerons declared failed during the dropout are re-admitted
  once the link is back; with a permanent declaration the aircraft is lost.
* Left-rudder hardover to the +30° stop: declared, the other rudder driven to its opposite stop, β
  RMSE a fraction of NDI's.

About 5 s on this machine with the compiled loop (sixteen runs of 20-40 s of flight).
"""

from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("jsbsim")

from aftc_flight.flight import runner  # noqa: E402
from aftc_flight.flight.metrics import fault_free_twin, paired_deviation_rmse  # noqa: E402
from aftc_flight.scenario import load_scenario  # noqa: E402

REALISTIC = Path(__file__).resolve().parents[2] / "scenarios" / "realistic"


def _short(name: str, duration_s: float):
    sc = load_scenario(REALISTIC / f"{name}.yaml")
    return sc.model_copy(update={"duration_s": duration_s})


def _paired(sc, ctrl: str, axis: str):
    """(plain RMSE, fault-free floor, paired deviation RMSE) of ``ctrl`` on ``axis``."""
    fault, free = runner.run(sc, ctrl), runner.run(fault_free_twin(sc), ctrl)
    assert fault.status == "ok" and free.status == "ok", (fault.message, free.message)
    onset = min(f.shape.first_start_s() for f in sc.faults)
    pair = paired_deviation_rmse(fault.time_s, fault.signals[f"true_{axis}"], free.time_s,
                                 free.signals[f"true_{axis}"], onset_s=onset)
    return fault.metrics["tracking_rmse"][axis], free.metrics["tracking_rmse"][axis], pair, fault


@pytest.mark.jsbsim
def test_active_ftc_halves_ndi_on_the_aileron_bias_step():
    sc = _short("aileron_bias_step", 20.0)
    ftc, ndi = runner.run(sc, "active-ftc"), runner.run(sc, "ndi")
    assert ftc.status == "ok"
    a, n = ftc.metrics["tracking_rmse"]["mu_deg"], ndi.metrics["tracking_rmse"]["mu_deg"]
    assert a <= 0.25 * n, (a, n)  # measured 20 s: about 0.1x; the claim is "at least halves" with margin
    assert ftc.metrics["detection"]["aileron"]["detection_delay_from_threshold_s"] <= 0.5
    assert ftc.metrics["false_alarms"]["count"] == 0


@pytest.mark.jsbsim
def test_hardover_fault_attributable_deviation_is_at_most_half_of_ndi():
    sc = _short("rudder_hardover", 24.0)
    a_plain, a_floor, a_pair, ftc = _paired(sc, "active-ftc", "beta_deg")
    n_plain, n_floor, n_pair, _ = _paired(sc, "ndi", "beta_deg")
    assert a_pair <= 0.5 * n_pair, (a_pair, n_pair)
    # the plain ratio is bounded below by the floor: a perfect cancellation could not halve it
    assert a_floor > 0.5 * n_plain, (a_floor, n_plain)
    assert a_plain >= a_floor - 0.05  # the fault adds to the floor, it cannot remove turbulence
    assert ftc.metrics["detection"]["rudder"]["detection_delay_from_threshold_s"] <= 0.5
    assert any(e.kind == "failure_declared" and e.text.startswith("rudder_left") for e in ftc.events)


@pytest.mark.jsbsim
def test_hardover_to_the_stop_is_reallocated_and_more_than_halves_ndi():
    """Left rudder to its +30° stop: NDI yaws away (β ≈ 12° RMSE over 40 s); the active FTC declares the
    rudder, drives the other one to its opposite stop (re-ganged allocation clipped and redistributed)
    and keeps β near the turbulence floor (40 s: 1.10° vs NDI 11.95°, INDI 1.10°)."""
    sc = _short("rudder_hardover_stop", 24.0)
    ftc, ndi = runner.run(sc, "active-ftc"), runner.run(sc, "ndi")
    assert ftc.status == "ok", ftc.message
    a, n = ftc.metrics["tracking_rmse"]["beta_deg"], ndi.metrics["tracking_rmse"]["beta_deg"]
    assert a <= 0.25 * n, (a, n)
    assert a < 1.5, a
    assert ftc.metrics["detection"]["rudder"]["detection_delay_from_threshold_s"] <= 0.5
    assert any(e.kind == "failure_declared" and e.text.startswith("rudder_left") for e in ftc.events)
    t = np.asarray(ftc.time_s)
    late = t > 14.0
    # the right rudder sits at (or within a degree of) its -30° stop once reallocated
    assert np.median(ftc.signals["surf_pos_rudder_right_deg"][late]) < -29.0


@pytest.mark.jsbsim
def test_float_fault_attributable_deviation_is_at_most_half_of_ndi():
    sc = _short("stabilator_left_float", 24.0)
    _, _, a_pair, ftc = _paired(sc, "active-ftc", "alpha_deg")
    _, _, n_pair, _ = _paired(sc, "ndi", "alpha_deg")
    assert ftc.status == "ok"
    assert a_pair <= 0.5 * n_pair, (a_pair, n_pair)


@pytest.mark.jsbsim
def test_compensation_after_declaration_more_than_halves_stuck_aileron_error(active_ftc_with):
    sc = _short("aileron_right_stuck", 30.0)
    on = runner.run(sc, "active-ftc")
    active_ftc_with(compensate_after_declaration=False)
    off = runner.run(sc, "active-ftc")
    for r in (on, off):
        assert r.status == "ok"
        assert any(e.kind == "failure_declared" and e.text.startswith("aileron_right") for e in r.events)
        assert r.metrics["false_alarms"]["count"] == 0
    assert not any("re-admitted" in e.text for e in on.events)  # stuck at 5°: never back in band
    t_decl = next(e.t_s for e in on.events if e.kind == "failure_declared")
    assert t_decl == next(e.t_s for e in off.events if e.kind == "failure_declared")  # same flight until then

    def after(r):  # μ tracking RMSE (4.31) from the declaration on
        sel = r.time_s >= t_decl
        err = r.signals["true_mu_deg"][sel] - r.signals["mu_cmd_deg"][sel]
        return float(np.sqrt(np.mean(err ** 2)))

    a_on, a_off = after(on), after(off)
    assert a_on <= 0.5 * a_off, (a_on, a_off)  # measured 30 s: 0.54 vs 1.47 deg (0.37x)
    # the other axes do not pay for it
    for ax in ("beta_deg", "alpha_deg"):
        assert on.metrics["tracking_rmse"][ax] <= 1.05 * off.metrics["tracking_rmse"][ax]


@pytest.mark.jsbsim
def test_declared_ailerons_are_readmitted_once_the_link_recovers(active_ftc_with):
    """90 % aileron command dropout from 10 to 30 s: both ailerons are declared failed, are
    commanded to their trim, follow it, and are re-admitted when the link is back (step 9 of
    :mod:`aftc_flight.controllers.active_ftc`); the bank doublet at 30 s is then flown with ailerons.
    With a permanent declaration (``readmit_s`` = 0, the previous behaviour) the doublet is flown
    without ailerons and the aircraft is lost. (Channel-level declarations, "channel <c>: ...", which
    name no surface and remove none from the allocation, are not part of this claim.)"""
    sc = load_scenario(REALISTIC / "aileron_command_dropout.yaml")
    on = runner.run(sc, "active-ftc")
    assert on.status in ("ok", "left_envelope"), on.message  # not lost (its sideslip does leave the data)
    decl = {e.text.split()[0]: e.t_s for e in on.events if e.kind == "failure_declared"
            and not e.text.startswith("channel ")}
    readm = {e.text.split()[0]: e.t_s for e in on.events if "re-admitted" in e.text}
    assert set(decl) == set(readm) == {"aileron_left", "aileron_right"}
    assert all(readm[s] >= decl[s] + 2.0 for s in decl)  # readmit_s = 2 s in band first
    assert on.signals["failed_aileron"][-1] == 0.0
    t = np.asarray(on.time_s)
    late = t >= 32.0
    mu_rmse = float(np.sqrt(np.mean((on.signals["mu_deg"][late] - on.signals["mu_cmd_deg"][late]) ** 2)))
    assert mu_rmse < 1.0, mu_rmse
    active_ftc_with(readmit_s=0.0)
    off = runner.run(sc, "active-ftc")
    assert off.status != "ok"
    assert not any("re-admitted" in e.text for e in off.events)
