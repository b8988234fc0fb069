"""Independent seeds (issue 14 item 8): every run seed flies its own turbulence and sensor-noise
history, the same seed the same flight, in both engines."""

import itertools

import numpy as np
import pytest

pytest.importorskip("jsbsim")

from aftc_flight.flight.runner import run  # noqa: E402
from aftc_flight.flight.setup import sensor_noise_rng  # noqa: E402
from aftc_flight.scenario import load_scenario  # noqa: E402

REALISTIC = "scenarios/realistic/fault_free_120s.yaml"  # moderate turbulence, gyro and air-data noise


def test_sensor_noise_streams_differ_between_seeds_and_from_the_fault_streams():
    draws = {s: sensor_noise_rng(s).standard_normal(32) for s in range(64)}
    np.testing.assert_array_equal(draws[3], sensor_noise_rng(3).standard_normal(32))
    assert min(np.max(np.abs(draws[a] - draws[b])) for a, b in itertools.combinations(range(64), 2)) > 0.1
    # the faults draw from default_rng(seed * 1000 + i): none of those may be a sensor-noise stream
    for seed, i in itertools.product(range(64), range(4)):
        fault = np.random.default_rng(seed * 1000 + i).standard_normal(32)
        assert not any(np.array_equal(fault, d) for d in draws.values()), (seed, i)


@pytest.fixture(scope="module")
def short_flights():
    sc = load_scenario(REALISTIC).model_copy(update={"duration_s": 1.0})
    return {(seed, engine): run(sc, "ndi", seed=seed, engine=engine)
            for seed in (0, 1, 2) for engine in ("compiled", "python")}


def _noise(r):
    return r.signals["p_dps"] - r.signals["true_p_dps"]


def test_each_seed_flies_its_own_gusts_and_noise(short_flights):
    for engine in ("compiled", "python"):
        for a, b in itertools.combinations((0, 1, 2), 2):
            ra, rb = short_flights[(a, engine)], short_flights[(b, engine)]
            assert ra.status == rb.status == "ok"
            assert np.max(np.abs(ra.signals["true_beta_deg"] - rb.signals["true_beta_deg"])) > 0.01, (a, b)
            assert np.max(np.abs(_noise(ra) - _noise(rb))) > 0.1, (a, b)


def test_the_same_seed_flies_the_same_flight(short_flights):
    sc = load_scenario(REALISTIC).model_copy(update={"duration_s": 1.0})
    again = run(sc, "ndi", seed=1, engine="compiled")
    for name, v in short_flights[(1, "compiled")].signals.items():
        np.testing.assert_array_equal(v, again.signals[name], err_msg=name)
    for name in ("true_beta_deg", "p_dps", "alpha_deg"):  # the engines agree to rounding
        np.testing.assert_allclose(short_flights[(1, "compiled")].signals[name],
                                   short_flights[(1, "python")].signals[name], rtol=0, atol=1e-7)
