"""Load and check the one data file both the JSBSim XML and the onboard model are built from.

The file is ``aircraft/wvu_yf22/yf22_data.json``. Every number in it carries a source tag
(``V`` verbatim, ``D`` derived, ``E`` estimate, ``R`` recalled; see ``PLANT_DATA.md``) and a source text.

Surface and sign conventions (used everywhere in aftc_flight)
--------------------------------------------------------------
Every surface deflection is positive *trailing edge down* (ailerons, stabilators) or *trailing edge
left* (rudders), in rad. The twin rudders of the YF-22 are on separate actuators (surfaces
``rudder_left`` and ``rudder_right``), so one can fail and the other take over. The seed's ganged
three-channel form (eq. 4.18) is

.. math::

    \\delta_a = (\\delta_{a,R} - \\delta_{a,L})/2,\\quad
    \\delta_e = (\\delta_{s,L} + \\delta_{s,R})/2,\\quad
    \\delta_r = (\\delta_{r,L} + \\delta_{r,R})/2,

and the aerodynamic rudder derivatives (CYdr, Cldr, Cndr, per unit of δr) are unchanged: each rudder
gives half of the side force, roll and yaw of the pair [E: symmetric twin-tail layout, both fins at the
same height and moment arm; the small differences a toed-in or canted fin pair would give, and the
fin-to-fin interference, are not modelled].

With these signs positive :math:`\\delta_a` rolls the aircraft left (negative :math:`L_{\\delta_a}`), the sign
used by the flight-identified model of Gu et al. (2006). Differential stabilator
:math:`\\delta_s = (\\delta_{s,R} - \\delta_{s,L})/2` also rolls (same sign as :math:`\\delta_a`); it is
not part of the ganged form (the ganged stabilators move together).
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType
from typing import Mapping

import numpy as np

from ..data import AIRCRAFT_DIR

SURFACES: tuple[str, ...] = (
    "aileron_left",
    "aileron_right",
    "stabilator_left",
    "stabilator_right",
    "rudder_left",
    "rudder_right",
)
#: ganged channels of the seed's eq. (4.18)
GANGED: tuple[str, ...] = ("aileron", "elevator", "rudder")

#: d(ganged variable)/d(surface deflection): rows da, de, ds, dr; columns SURFACES.
#: da = (aR - aL)/2, de = (sL + sR)/2, ds = (sR - sL)/2, dr = (rL + rR)/2.
SURFACE_TO_VARS = np.array(
    [
        [-0.5, 0.5, 0.0, 0.0, 0.0, 0.0],
        [0.0, 0.0, 0.5, 0.5, 0.0, 0.0],
        [0.0, 0.0, -0.5, 0.5, 0.0, 0.0],
        [0.0, 0.0, 0.0, 0.0, 0.5, 0.5],
    ]
)
CONTROL_VARS: tuple[str, ...] = ("da", "de", "ds", "dr")

#: Surface deflections produced by unit ganged commands (6x3): aileron moves aL = -da, aR = +da,
#: elevator moves both stabilators by +de, rudder moves both rudders by +dr. ``SURFACE_TO_VARS[[0,1,3]] @
#: GANGED_TO_SURFACES`` is the identity.
GANGED_TO_SURFACES = np.array(
    [
        [-1.0, 0.0, 0.0],
        [1.0, 0.0, 0.0],
        [0.0, 1.0, 0.0],
        [0.0, 1.0, 0.0],
        [0.0, 0.0, 1.0],
        [0.0, 0.0, 1.0],
    ]
)

AXES: tuple[str, ...] = ("LIFT", "DRAG", "SIDE", "ROLL", "PITCH", "YAW")
STATE_VARS: tuple[str, ...] = ("one", "alpha", "beta", "phat", "qhat", "rhat", "CL2")
#: derivative groups a model-error factor can scale in the onboard model
GROUPS: tuple[str, ...] = (
    "lift",
    "drag",
    "side_force",
    "static_stability",
    "damping",
    "control_effectiveness",
    "zero_moment",
)
TAGS = ("V", "D", "E", "R")

DEFAULT_DATA_PATH = AIRCRAFT_DIR / "wvu_yf22" / "yf22_data.json"


class AirframeDataError(ValueError):
    """The aircraft data file is missing, malformed or inconsistent."""


@dataclass(frozen=True)
class AeroTerm:
    """One aerodynamic derivative: ``C_axis += value * var``."""

    axis: str
    name: str
    var: str
    value: float
    group: str
    tag: str
    source: str


@dataclass(frozen=True)
class AirframeData:
    """Numbers of the aircraft in SI units (see module docstring for the conventions)."""

    name: str
    wing_area_m2: float
    span_m: float
    chord_m: float
    mass_kg: float
    inertia_kgm2: np.ndarray  # 3x3 body inertia tensor (Ixz with the usual sign: J[0,2] = -Ixz)
    ixz_kgm2: float
    cg_m: tuple[float, float, float]
    max_thrust_n: float
    spool_tau_s: float
    actuator_tau_s: float
    actuator_delay_s: float
    rate_limit_dps: float
    limit_deg: Mapping[str, float]  # per surface
    reference_airspeed_mps: float
    reference_altitude_m: float
    aero: tuple[AeroTerm, ...]
    gear: tuple[Mapping, ...]
    raw: Mapping
    #: where the aerodynamic data are valid: ``(min, max)`` of ``alpha_deg``, ``beta_deg``,
    #: ``airspeed_mps`` (true), ``altitude_m`` (above mean sea level) (the file's ``validity`` section)
    validity: Mapping[str, tuple[float, float]] = field(default_factory=lambda: MappingProxyType({}))
    #: the highest Mach number the data are valid at (no compressibility terms)
    valid_mach_max: float = math.inf

    def terms(self, axis: str) -> tuple[AeroTerm, ...]:
        """The aerodynamic terms of one axis, in file order."""
        return tuple(t for t in self.aero if t.axis == axis)


def _num(section: Mapping, key: str, where: str) -> float:
    try:
        entry = section[key]
    except KeyError:
        raise AirframeDataError(f"{where}: missing entry {key!r}") from None
    if not isinstance(entry, Mapping) or "value" not in entry:
        raise AirframeDataError(f"{where}.{key}: expected {{value, tag, source}}")
    _check_tag(entry, f"{where}.{key}")
    value = entry["value"]
    if not isinstance(value, (int, float)) or not math.isfinite(value):
        raise AirframeDataError(f"{where}.{key}: value {value!r} is not a finite number")
    return float(value)


def _check_tag(entry: Mapping, where: str) -> None:
    if entry.get("tag") not in TAGS:
        raise AirframeDataError(f"{where}: tag must be one of {TAGS}, got {entry.get('tag')!r}")
    if not str(entry.get("source", "")).strip():
        raise AirframeDataError(f"{where}: every number needs a source text")


#: signals the ``validity`` section bounds, each ``{"min", "max", "tag", "source"}``
VALIDITY_SIGNALS: tuple[str, ...] = ("alpha_deg", "beta_deg", "airspeed_mps", "altitude_m")


def _validity(raw: Mapping) -> tuple[dict[str, tuple[float, float]], float]:
    section = raw.get("validity")
    if not isinstance(section, Mapping):
        raise AirframeDataError("aircraft data: missing section 'validity' (where the aerodynamic data are valid)")
    out = {}
    for key in VALIDITY_SIGNALS:
        entry = section.get(key)
        where = f"validity.{key}"
        if not isinstance(entry, Mapping):
            raise AirframeDataError(f"{where}: missing entry {{min, max, tag, source}}")
        _check_tag(entry, where)
        lo, hi = entry.get("min"), entry.get("max")
        if not all(isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) for v in (lo, hi)):
            raise AirframeDataError(f"{where}: min and max must be finite numbers, got {lo!r}, {hi!r}")
        if not lo < hi:
            raise AirframeDataError(f"{where}: min {lo:g} must be below max {hi:g}")
        out[key] = (float(lo), float(hi))
    mach = section.get("mach")
    if not isinstance(mach, Mapping):
        raise AirframeDataError("validity.mach: missing entry {max, tag, source}")
    _check_tag(mach, "validity.mach")
    m = mach.get("max")
    if not (isinstance(m, (int, float)) and not isinstance(m, bool) and math.isfinite(m) and m > 0):
        raise AirframeDataError(f"validity.mach: max must be a positive number, got {m!r}")
    unknown = sorted(set(section) - set(VALIDITY_SIGNALS) - {"mach"})
    if unknown:
        raise AirframeDataError(f"validity: unknown entries {', '.join(unknown)}; known: "
                                f"{', '.join(VALIDITY_SIGNALS + ('mach',))}")
    return out, float(m)


def parse_airframe_data(raw: Mapping) -> AirframeData:
    """Validate a decoded data file and return :class:`AirframeData`.

    Raises
    ------
    AirframeDataError
        With a one-line message naming the bad entry.
    """
    try:
        geo, mass, prop, act, ref = (
            raw["geometry"], raw["mass"], raw["propulsion"], raw["actuators"], raw["reference_condition"],
        )
        aero_raw, gear_raw = raw["aero"], raw["gear"]
    except (KeyError, TypeError) as exc:
        raise AirframeDataError(f"aircraft data: missing section {exc}") from None
    aero = []
    seen = set()
    for i, t in enumerate(aero_raw):
        where = f"aero[{i}]"
        for key in ("axis", "name", "var", "value", "group"):
            if key not in t:
                raise AirframeDataError(f"{where}: missing {key!r}")
        _check_tag(t, f"{where} ({t['name']})")
        if t["axis"] not in AXES:
            raise AirframeDataError(f"{where}: unknown axis {t['axis']!r}; known {AXES}")
        if t["var"] not in STATE_VARS + CONTROL_VARS:
            raise AirframeDataError(f"{where}: unknown variable {t['var']!r}")
        if t["group"] not in GROUPS:
            raise AirframeDataError(f"{where}: unknown group {t['group']!r}; known {GROUPS}")
        if t["var"] == "CL2" and t["axis"] != "DRAG":
            raise AirframeDataError(f"{where}: CL2 (induced drag) only allowed on the DRAG axis")
        if t["name"] in seen:
            raise AirframeDataError(f"{where}: duplicate coefficient {t['name']!r}")
        seen.add(t["name"])
        aero.append(AeroTerm(t["axis"], t["name"], t["var"], float(t["value"]), t["group"], t["tag"], t["source"]))
    for i, g in enumerate(gear_raw):
        _check_tag(g, f"gear[{i}]")
    ixx, iyy, izz = (_num(mass, k, "mass") for k in ("ixx_kgm2", "iyy_kgm2", "izz_kgm2"))
    ixz = _num(mass, "ixz_kgm2", "mass")
    if min(ixx, iyy, izz) <= 0 or ixx * izz - ixz**2 <= 0:
        raise AirframeDataError("mass: inertia tensor is not positive definite")
    inertia = np.array([[ixx, 0.0, -ixz], [0.0, iyy, 0.0], [-ixz, 0.0, izz]])
    if _num(prop, "thrust_line", "propulsion") != 0.0:
        raise AirframeDataError("propulsion.thrust_line: only a thrust line through the CG is modelled")
    limits = {
        "aileron_left": _num(act, "aileron_limit_deg", "actuators"),
        "aileron_right": _num(act, "aileron_limit_deg", "actuators"),
        "stabilator_left": _num(act, "stabilator_limit_deg", "actuators"),
        "stabilator_right": _num(act, "stabilator_limit_deg", "actuators"),
        "rudder_left": _num(act, "rudder_limit_deg", "actuators"),
        "rudder_right": _num(act, "rudder_limit_deg", "actuators"),
    }
    validity, mach_max = _validity(raw)
    data = AirframeData(
        name=str(raw.get("name", "wvu_yf22")),
        wing_area_m2=_num(geo, "wing_area_m2", "geometry"),
        span_m=_num(geo, "span_m", "geometry"),
        chord_m=_num(geo, "chord_m", "geometry"),
        mass_kg=_num(mass, "mass_kg", "mass"),
        inertia_kgm2=inertia,
        ixz_kgm2=ixz,
        cg_m=(_num(mass, "cg_x_m", "mass"), 0.0, _num(mass, "cg_z_m", "mass")),
        max_thrust_n=_num(prop, "max_thrust_n", "propulsion"),
        spool_tau_s=_num(prop, "spool_tau_s", "propulsion"),
        actuator_tau_s=_num(act, "tau_s", "actuators"),
        actuator_delay_s=_num(act, "delay_s", "actuators"),
        rate_limit_dps=_num(act, "rate_limit_dps", "actuators"),
        limit_deg=MappingProxyType(limits),
        reference_airspeed_mps=_num(ref, "airspeed_mps", "reference_condition"),
        reference_altitude_m=_num(ref, "altitude_m", "reference_condition"),
        aero=tuple(aero),
        gear=tuple(MappingProxyType(dict(g)) for g in gear_raw),
        raw=MappingProxyType(dict(raw)),
        validity=MappingProxyType(validity),
        valid_mach_max=mach_max,
    )
    for k in ("wing_area_m2", "span_m", "chord_m", "mass_kg", "max_thrust_n", "spool_tau_s", "actuator_tau_s"):
        if getattr(data, k) <= 0:
            raise AirframeDataError(f"aircraft data: {k} must be positive")
    return data


def load_airframe_data(path: str | Path | None = None) -> AirframeData:
    """Read and validate the aircraft data file (default: the committed ``yf22_data.json``)."""
    p = Path(path) if path is not None else DEFAULT_DATA_PATH
    try:
        raw = json.loads(p.read_text())
    except FileNotFoundError:
        raise AirframeDataError(f"aircraft data file not found: {p}") from None
    except json.JSONDecodeError as exc:
        raise AirframeDataError(f"{p}: not valid JSON ({exc.msg} at line {exc.lineno})") from None
    return parse_airframe_data(raw)
