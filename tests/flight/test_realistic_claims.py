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

About 15 s on this machine (ten runs of 20-24 s of flight).
"""

from pathlib import Path

import pytest

pytest.importorskip("jsbsim")

from aftc_flight.flight import runner  # noqa: E402
from aftc_flight.flight.metrics import fault_free_twin, paired_deviation_rmse  # noqa: E402
from aftc_flight.scenario.model import load_scenario  # noqa: E402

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
    assert ftc.metrics["detection"]["aileron"]["delay_s"] <= 0.5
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
    assert ftc.metrics["detection"]["rudder"]["delay_s"] <= 0.5
    assert any(e.kind == "failure_declared" and e.text.startswith("rudder_left") for e in ftc.events)


@pytest.mark.jsbsim
def test_float_fault_attributable_deviation_is_at_most_half_of_ndi():
    sc = _short("stabilator_left_float", 24.0)
    _, _, a_pair, ftc = _paired(sc, "active-ftc", "alpha_deg")
    _, _, n_pair, _ = _paired(sc, "ndi", "alpha_deg")
    assert ftc.status == "ok"
    assert a_pair <= 0.5 * n_pair, (a_pair, n_pair)
