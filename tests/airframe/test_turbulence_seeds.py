"""Every run seed flies its own JSBSim gust history (issue 14 item 8).

JSBSim's gust generator is a ``minstd_rand0``, whose seed 0 means state 1: handed over as it is, run
seeds 0 and 1 flew the same turbulence. ``turbulence_generator_seed`` places seed s at
``(s + 1)·2^20`` draws along the generator's cycle.
"""

import itertools
import math

import numpy as np
import pytest

pytest.importorskip("jsbsim")

from aftc_flight.airframe import SURFACES  # noqa: E402
from aftc_flight.airframe.jsbsim_plant import (  # noqa: E402
    MINSTD_MODULUS, MINSTD_MULTIPLIER, TURBULENCE_STREAM_STRIDE, JSBSimPlant, PlantError,
    turbulence_generator_seed)

SEEDS = range(64)
FT = 0.3048


def _trimmed(p: JSBSimPlant):
    p.set_initial(vt_mps=41.0, altitude_m=300.0)
    for s, lim in zip(SURFACES, (25, 25, 25, 25, 30, 30)):
        p.set_limits(s, limit_rad=math.radians(lim), rate_limit_radps=math.radians(250.0))
    return p.trim()


def _flight(seed: int | None, steps: int = 120) -> np.ndarray:
    """One second of moderate turbulence on a fresh trimmed plant, surfaces held at trim:
    columns beta (rad) and the three gust velocities (m/s) the aircraft flew through."""
    with JSBSimPlant() as p:
        tr = _trimmed(p)
        p.set_turbulence("moderate", seed=seed)
        out = np.empty((steps, 4))
        for k in range(steps):
            out[k, 0] = p.step(tr.surface_rad).beta_rad
            out[k, 1:] = [p.get(f"atmosphere/turb-{a}-fps") * FT for a in ("north", "east", "down")]
        return out


def test_generator_states_are_the_cycle_advanced_by_the_stride():
    # the jump-ahead arithmetic against the generator stepped draw by draw (x <- 16807 x mod 2^31 - 1)
    x = 1
    for seed in (0, 1):
        for _ in range(TURBULENCE_STREAM_STRIDE):
            x = MINSTD_MULTIPLIER * x % MINSTD_MODULUS
        assert turbulence_generator_seed(seed) == x
    states = [turbulence_generator_seed(s) for s in range(2047)]
    assert len(set(states)) == len(states)
    assert all(1 <= v <= MINSTD_MODULUS - 1 for v in states)  # never 0 (which JSBSim would make state 1)


def test_the_state_reaches_jsbsim_unchanged():
    with JSBSimPlant() as p:
        for seed in (0, 1, 2046, 10**9):
            p.set_turbulence("moderate", seed=seed)
            assert p.get("atmosphere/randomseed") == turbulence_generator_seed(seed)
        with pytest.raises(PlantError, match=">= 0"):
            p.set_turbulence("moderate", seed=-1)


def test_no_two_seeds_of_0_to_63_fly_the_same_gusts():
    hist = {s: _flight(s) for s in SEEDS}
    np.testing.assert_array_equal(hist[5], _flight(5))  # the same seed: the same flight
    worst_beta = min(np.max(np.abs(hist[a][:, 0] - hist[b][:, 0])) for a, b in itertools.combinations(SEEDS, 2))
    worst_gust = min(np.max(np.abs(hist[a][:, 1:] - hist[b][:, 1:]))
                     for a, b in itertools.combinations(SEEDS, 2))
    # seeds 0 and 1 used to share one history exactly (both 0.0 here)
    assert math.degrees(worst_beta) > 0.01 and worst_gust > 0.05, (math.degrees(worst_beta), worst_gust)
