"""What the YF-22 can be trimmed at and where its data are valid, from the aircraft data (no JSBSim).

The scenario checks (:mod:`aftc_flight.scenario.checks`) use this to refuse initial conditions JSBSim's
trim cannot reach and to warn where a scenario leaves the aircraft data's validity. The numbers come
from ``aircraft/wvu_yf22/yf22_data.json`` (:func:`aftc_flight.airframe.data.load_airframe_data`; the
file is read once per process) and from ``aircraft/wvu_yf22/README.md``:

* **Trim** (straight, wings-level, level flight; what ``JSBSimPlant.trim`` asks JSBSim for):
  lift + thrust·sin α = weight, thrust·cos α = drag, pitching moment 0 through the stabilators, with the
  aircraft's linear coefficients (``CL = CL0 + CLα α + CLδe δe``, ``CD = CD0 + K CL²``,
  ``Cm = Cm0 + Cmα α + Cmδe δe``; the rate terms vanish in steady flight). JSBSim's trim searches α in
  [−5°, 20°] (FGTrim's default range: the aircraft has no ``<alphalimits>``), the elevator through the
  normalised pitch trim command (±1 = ±20°, ``xmlgen.PILOT_RANGE_RAD``; and the stabilators' clip) and
  the throttle in [0, 1] (125 N maximum thrust). Thrust does not depend on altitude, so the envelope is
  a dynamic-pressure (equivalent-airspeed) band: about 18–65 m/s at sea level, 26–100 m/s at 10 km.
  The estimate reproduces JSBSim's trimmed α and throttle to about 0.1° and 0.01 (the test
  ``tests/scenario/test_validation_items.py`` compares it with JSBSim); the YF-22 runner's
  pre-flight hook (``aftc_flight.flight.runner.check_scenario``) settles the last percent by trimming.
* **Validity** (README "What is modelled"): the linear aerodynamics are valid for |α| ≲ 12° and
  |β| ≲ 10°, and they have no Mach effects (taken here as valid below Mach 0.3).

Atmosphere: the U.S. Standard Atmosphere 1976 (JSBSim's standard atmosphere), layers to 84.852 km
geopotential.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from typing import Any

__all__ = ["TRIM_ALPHA_MAX_RAD", "TRIM_ELEVATOR_MAX_RAD", "VALID_ALPHA_RAD", "VALID_BETA_RAD", "VALID_MACH",
           "CRASH_ALTITUDE_M", "MAX_DT_S", "TrimEstimate", "isa", "trim_estimate", "trimmable_airspeeds",
           "airframe_data"]

G0 = 9.80665
#: JSBSim's trim searches alpha up to this (FGTrim default, no <alphalimits> in the aircraft)
TRIM_ALPHA_MAX_RAD = math.radians(20.0)
TRIM_ALPHA_MIN_RAD = math.radians(-5.0)
#: JSBSim's trim moves the stabilators through the pitch trim command, +-1 = +-20 deg
TRIM_ELEVATOR_MAX_RAD = math.radians(20.0)
#: the aerodynamic data are valid for |alpha| <~ 12 deg, |beta| <~ 10 deg (aircraft README)
VALID_ALPHA_RAD = math.radians(12.0)
VALID_BETA_RAD = math.radians(10.0)
#: no Mach effects in the data: incompressible, taken as valid below this Mach number
VALID_MACH = 0.3
#: the YF-22 runner ends a flight below this altitude as ``crashed`` (flight/runner.py)
CRASH_ALTITUDE_M = 5.0
#: the largest step the YF-22 plant accepts (``JSBSimPlant``: dt_s in (0, 0.05] s)
MAX_DT_S = 0.05

# U.S. Standard Atmosphere 1976: base geopotential altitude m, base temperature K, lapse rate K/m
_LAYERS = ((0.0, 288.15, -0.0065), (11000.0, 216.65, 0.0), (20000.0, 216.65, 0.001),
           (32000.0, 228.65, 0.0028), (47000.0, 270.65, 0.0), (51000.0, 270.65, -0.0028),
           (71000.0, 214.65, -0.002), (84852.0, 186.946, 0.0))
_R_AIR = 287.05287
_P0 = 101325.0
_R_EARTH_M = 6356766.0


def _layer_pressures() -> list[float]:
    out = [_P0]
    for (h0, t0, lapse), (h1, _, _) in zip(_LAYERS, _LAYERS[1:]):
        out.append(_pressure(out[-1], h0, t0, lapse, h1))
    return out


def _pressure(p0: float, h0: float, t0: float, lapse: float, h: float) -> float:
    if lapse == 0.0:
        return p0 * math.exp(-G0 * (h - h0) / (_R_AIR * t0))
    return p0 * ((t0 + lapse * (h - h0)) / t0) ** (-G0 / (_R_AIR * lapse))


_P_BASE = _layer_pressures()


def isa(altitude_m: float) -> tuple[float, float]:
    """``(density kg/m^3, speed of sound m/s)`` at a geometric altitude (US 1976; constant above 84.852 km)."""
    h = _R_EARTH_M * altitude_m / (_R_EARTH_M + altitude_m)  # geopotential
    h = min(max(h, 0.0), _LAYERS[-1][0])
    i = max(j for j, layer in enumerate(_LAYERS) if layer[0] <= h)
    h0, t0, lapse = _LAYERS[i]
    temp = t0 + lapse * (h - h0)
    p = _pressure(_P_BASE[i], h0, t0, lapse, h)
    return p / (_R_AIR * temp), math.sqrt(1.4 * _R_AIR * temp)


@functools.lru_cache(maxsize=1)
def airframe_data() -> Any:
    """The aircraft data (``aftc_flight.airframe.data.AirframeData``), read once."""
    from aftc_flight.airframe.data import load_airframe_data

    return load_airframe_data()


@dataclass(frozen=True)
class _Aero:
    weight_n: float
    area_m2: float
    thrust_n: float
    cl0: float
    cla: float
    clde: float
    cd0: float
    cdk: float
    cm0: float
    cma: float
    cmde: float

    def elevator(self, alpha: float) -> float:
        return -(self.cm0 + self.cma * alpha) / self.cmde

    def coefficients(self, alpha: float) -> tuple[float, float]:
        cl = self.cl0 + self.cla * alpha + self.clde * self.elevator(alpha)
        return cl, self.cd0 + self.cdk * cl * cl

    def lift_factor(self, alpha: float) -> float:
        """Weight carried per unit qbar·S at ``alpha`` (lift plus the thrust that balances drag)."""
        cl, cd = self.coefficients(alpha)
        return cl + cd * math.tan(alpha)


@functools.lru_cache(maxsize=1)
def _aero() -> _Aero:
    d = airframe_data()
    c = {t.name: float(t.value) for t in d.aero}
    return _Aero(d.mass_kg * G0, d.wing_area_m2, d.max_thrust_n, c.get("CL0", 0.0), c["CLalpha"],
                 c.get("CLde", 0.0), c["CD0"], c.get("CDK", 0.0), c.get("Cm0", 0.0), c["Cmalpha"], c["Cmde"])


@dataclass(frozen=True)
class TrimEstimate:
    """Steady level flight at one airspeed and altitude, as JSBSim's trim would find it.

    ``alpha_rad`` is capped at the search range's upper end (the trim fails beyond); ``throttle`` may
    exceed 1 (the trim fails there); ``mach`` from the ISA speed of sound.
    """

    airspeed_mps: float
    altitude_m: float
    qbar_pa: float
    alpha_rad: float
    elevator_rad: float
    throttle: float
    mach: float


def _alpha_for(q: float, a: _Aero) -> float:
    """Alpha that carries the weight at dynamic pressure ``q`` (bisection; capped at the search range)."""
    need = a.weight_n / (q * a.area_m2)
    lo, hi = TRIM_ALPHA_MIN_RAD, math.radians(40.0)
    if a.lift_factor(hi) < need:
        return hi
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        if a.lift_factor(mid) < need:
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)


def trim_estimate(airspeed_mps: float, altitude_m: float) -> TrimEstimate:
    """Estimate the level-flight trim at ``airspeed_mps`` (true) and ``altitude_m`` (see module docstring)."""
    a = _aero()
    rho, sound = isa(altitude_m)
    q = 0.5 * rho * airspeed_mps ** 2
    alpha = _alpha_for(q, a)
    _, cd = a.coefficients(alpha)
    throttle = q * a.area_m2 * cd / math.cos(alpha) / a.thrust_n
    return TrimEstimate(airspeed_mps, altitude_m, q, alpha, a.elevator(alpha), throttle, airspeed_mps / sound)


def _alpha_max(elevator_limit_rad: float | None) -> float:
    """Largest alpha the trim can reach: the search range, the elevator trim range and the stabilator clip."""
    a = _aero()
    de_max = TRIM_ELEVATOR_MAX_RAD if elevator_limit_rad is None else min(TRIM_ELEVATOR_MAX_RAD, elevator_limit_rad)
    slope = -a.cma / a.cmde
    alpha = TRIM_ALPHA_MAX_RAD
    if slope != 0.0:
        bounds = sorted(((-de_max + a.cm0 / a.cmde) / slope, (de_max + a.cm0 / a.cmde) / slope))
        alpha = min(alpha, bounds[1])
    return alpha


def trimmable_airspeeds(altitude_m: float, elevator_limit_rad: float | None = None) -> tuple[float, float]:
    """``(lowest, highest)`` true airspeed, m/s, at which the trim can hold level flight at ``altitude_m``.

    Lowest: the weight carried at the largest trimmable alpha (:func:`_alpha_max`); highest: full
    throttle balances the drag. ``(nan, nan)`` when no airspeed can be trimmed (e.g. a stabilator clip
    too small for any trim alpha).
    """
    a = _aero()
    rho, _ = isa(altitude_m)
    alpha_hi = _alpha_max(elevator_limit_rad)
    if alpha_hi <= TRIM_ALPHA_MIN_RAD or a.lift_factor(alpha_hi) <= 0.0:
        return math.nan, math.nan
    q_min = a.weight_n / (a.area_m2 * a.lift_factor(alpha_hi))

    def throttle(q: float) -> float:
        alpha = _alpha_for(q, a)
        return q * a.area_m2 * a.coefficients(alpha)[1] / math.cos(alpha) / a.thrust_n

    if throttle(q_min) > 1.0:
        return math.nan, math.nan
    lo, hi = q_min, 2.0 * q_min
    while throttle(hi) <= 1.0:
        lo, hi = hi, 2.0 * hi
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        if throttle(mid) <= 1.0:
            lo = mid
        else:
            hi = mid
    return math.sqrt(2.0 * q_min / rho), math.sqrt(2.0 * lo / rho)
