"""Pure-function tests of aftc_flight.flight.metrics: the paired (fault-attributable) deviation RMSE."""

import math

import numpy as np
import pytest

from aftc_flight.flight.metrics import fault_free_twin, paired_deviation_rmse


def _grid(n=1201, dt=1 / 120):
    return np.arange(n) * dt


def test_paired_rmse_is_the_rms_of_the_difference():
    rng = np.random.default_rng(3)
    t = _grid()
    floor = rng.normal(0.0, 0.8, t.size)  # the shared gust/noise floor
    effect = np.where(t >= 5.0, 0.3 * np.sin(2 * np.pi * 0.5 * t), 0.0)
    got = paired_deviation_rmse(t, floor + effect, t, floor, onset_s=5.0)
    assert got == pytest.approx(float(np.sqrt(np.mean(effect ** 2))), rel=1e-12)
    # the floor does not enter at all: same figure with a floor ten times larger
    big = 10.0 * floor
    assert paired_deviation_rmse(t, big + effect, t, big, onset_s=5.0) == pytest.approx(got, rel=1e-9)
    # a fault that changes nothing scores 0 whatever the turbulence
    assert paired_deviation_rmse(t, floor, t, floor, onset_s=5.0) == 0.0


def test_window_and_common_prefix():
    t = _grid()
    y_free = np.zeros(t.size)
    y_fault = np.where(t >= 6.0, 2.0, 0.0)
    assert paired_deviation_rmse(t, y_fault, t, y_free, from_s=6.0) == pytest.approx(2.0)
    full = paired_deviation_rmse(t, y_fault, t, y_free)
    assert full == pytest.approx(2.0 * math.sqrt(np.mean(t >= 6.0)))
    # a faulted run that ended early (diverged) is compared up to its end
    k = 900
    assert paired_deviation_rmse(t[:k], y_fault[:k], t, y_free) == pytest.approx(
        2.0 * math.sqrt(np.mean(t[:k] >= 6.0)))


def test_non_finite_is_nan_not_a_number():
    t = _grid(100)
    y = np.zeros(t.size)
    bad = y.copy()
    bad[50] = math.nan
    assert math.isnan(paired_deviation_rmse(t, bad, t, y))


@pytest.mark.parametrize("args, msg", [
    ((_grid(10), np.zeros(9), _grid(10), np.zeros(10)), "lengths differ"),
    ((_grid(0), np.zeros(0), _grid(10), np.zeros(10)), "no common samples"),
    ((_grid(10), np.zeros(10), _grid(10) + 0.5, np.zeros(10)), "different time grids"),
])
def test_bad_input_is_a_one_line_error(args, msg):
    with pytest.raises(ValueError, match=msg):
        paired_deviation_rmse(*args)


def test_broken_pairing_is_refused():
    t = _grid()
    y_free = np.zeros(t.size)
    y_fault = y_free.copy()
    y_fault[100] = 1e-6  # differs at 0.83 s, before the 5 s onset: not the same gust/noise history
    with pytest.raises(ValueError, match="differ by 1e-06 before the fault onset"):
        paired_deviation_rmse(t, y_fault, t, y_free, onset_s=5.0)
    # after the onset any difference is the fault's
    y_fault[100] = 0.0
    y_fault[700] = 1.0
    assert paired_deviation_rmse(t, y_fault, t, y_free, onset_s=5.0) > 0


def test_fault_free_twin_keeps_everything_but_the_faults():
    from pathlib import Path

    from aftc_flight.scenario import load_scenario

    root = Path(__file__).resolve().parents[2]
    sc = load_scenario(root / "scenarios" / "realistic" / "rudder_hardover.yaml")
    twin = fault_free_twin(sc)
    assert sc.faults and twin.faults == []
    assert twin.seed == sc.seed and twin.duration_s == sc.duration_s
    assert twin.environment == sc.environment and twin.sensors == sc.sensors
    assert twin.model_error == sc.model_error and twin.commands == sc.commands
    assert len(sc.faults) == 1  # the original is not mutated


def _table_module():
    import importlib.util
    from pathlib import Path

    path = Path(__file__).resolve().parents[2] / "scripts" / "realistic_table.py"
    spec = importlib.util.spec_from_file_location("realistic_table_script", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_realistic_table_pair_row_from_recorded_runs(capsys):
    """scripts/realistic_table.py's paired row on synthetic run records: paired RMSE per controller,
    the twin's floor, the floor bound; a broken pairing is reported (stderr) and gives NaN."""
    from types import SimpleNamespace

    rt = _table_module()
    t = _grid(2401)
    rng = np.random.default_rng(5)
    floor = rng.normal(0.0, 0.7, t.size)
    step = np.where(t >= 12.0, 1.0, 0.0)
    res = {}
    for k, c in enumerate(rt.CONTROLLERS):
        gain = {"active-ftc": 0.2, "ndi": 2.0, "indi": 0.3, "adaptive-ftc": 0.5}[c]
        fault = floor + gain * step
        if c == "adaptive-ftc":
            fault = fault.copy()
            fault[10] += 0.5  # differs before the onset: the pairing is broken
        res[("x", c, False)] = {"time_s": t, "true": {"beta_deg": fault},
                                "rmse": {"beta_deg": float(np.sqrt(np.mean(fault ** 2)))}}
        res[("x", c, True)] = {"time_s": t, "true": {"beta_deg": floor},
                               "rmse": {"beta_deg": float(np.sqrt(np.mean(floor ** 2)))}}
    sc = SimpleNamespace(faults=[SimpleNamespace(shape=SimpleNamespace(first_start_s=lambda: 12.0))])
    pair, fl, bound = rt._pair_row("x", sc, res, "beta_deg", paired_deviation_rmse)
    frac = math.sqrt(np.mean(t >= 12.0))
    assert pair["active-ftc"] == pytest.approx(0.2 * frac) and pair["ndi"] == pytest.approx(2.0 * frac)
    assert pair["indi"] == pytest.approx(0.3 * frac)
    assert math.isnan(pair["adaptive-ftc"])
    assert "adaptive-ftc: paired_deviation_rmse: the paired runs differ by 0.5" in capsys.readouterr().err
    assert fl["ndi"] == pytest.approx(float(np.sqrt(np.mean(floor ** 2))))
    assert bound == pytest.approx(fl["active-ftc"] / res[("x", "ndi", False)]["rmse"]["beta_deg"])


def test_faulted_axis_of_each_channel():
    rt = _table_module()
    assert [rt.faulted_axis(c) for c in ("aileron_right", "stabilator_left", "elevator", "rudder", "p", "vt", None)] \
        == ["mu_deg", "alpha_deg", "alpha_deg", "beta_deg", "mu_deg", None, None]


def _script(name: str):
    import importlib.util
    import sys
    from pathlib import Path

    scripts = Path(__file__).resolve().parents[2] / "scripts"
    sys.path.insert(0, str(scripts))
    try:
        spec = importlib.util.spec_from_file_location(f"{name}_script", scripts / f"{name}.py")
        mod = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(mod)
    finally:
        sys.path.remove(str(scripts))
    return mod


def test_severity_sweep_changes_only_the_fault_size(capsys):
    """scripts/severity_sweep.py: a family's scenario with its fault resized (SI amplitude), all else
    equal; unknown families and bad seed lists exit 2 with a one-line error."""
    from pathlib import Path

    from aftc_flight.scenario import load_scenario

    sw = _script("severity_sweep")
    root = Path(__file__).resolve().parents[2] / "scenarios" / "realistic"
    for fam, (stem, _unit, sizes, k) in sw.FAMILIES.items():
        sc = load_scenario(root / f"{stem}.yaml")
        big = sw.sized(sc, sizes[-1] * k)
        assert big.faults[0].shape.amplitude == pytest.approx(sizes[-1] * k), fam
        assert big.faults[0].channel == sc.faults[0].channel and big.faults[0].mode == sc.faults[0].mode
        assert big.model_dump(exclude={"faults"}) == sc.model_dump(exclude={"faults"})
        assert sc.faults[0].shape.amplitude != big.faults[0].shape.amplitude or len(sizes) == 1
    assert sw.main(["nope"]) == 2
    assert "unknown family 'nope'" in capsys.readouterr().err
    assert sw.main(["--seeds", "1,x"]) == 2
    assert "comma-separated integers" in capsys.readouterr().err
