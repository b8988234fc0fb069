"""The validated scenario model (pydantic v2); files are read by :func:`aftc_flight.scenario.loader.load_scenario`.

One schema for all plants: the ``plant`` key selects :class:`YF22Scenario`, :class:`PEMFCScenario` or
:class:`LFCScenario` (a discriminated union, :data:`Scenario`). Every model is frozen, strict (a quoted
``"20"`` is not a number) and rejects unknown keys. Values are SI inside; YAML keys carry units and are
converted once (``heading_deg`` -> ``heading_rad``, ``amplitude_deg`` -> ``amplitude`` in rad, ``start_ms``
-> ``start_s``). Channels, command signals and controllers are checked against the plant descriptors in
:mod:`aftc_flight.plants`.
"""

from __future__ import annotations

import math
from typing import Annotated, Any, ClassVar, Literal, Union

from pydantic import Field, TypeAdapter, field_serializer, field_validator, model_serializer, model_validator

from aftc_flight.plants import PLANTS, PlantDescriptor

from ._base import KeyedError, Section, convert_number, is_number
from .checks import check_pemfc_lfc, check_samples, check_yf22
from .commands import Segment, profile_values
from .shapes import IntermittentShape, Shape, SumShape, iter_leaf_shapes
from .units import UNITS, split_unit

__all__ = [
    "ACTUATOR_MODES",
    "SENSOR_MODES",
    "LINK_MODES",
    "FAULT_MODES",
    "CHANNEL_UNITS",
    "DIMENSIONAL_UNITS",
    "Fault",
    "Detector",
    "Outputs",
    "Reference",
    "YF22Initial",
    "YF22Limits",
    "YF22Environment",
    "YF22Sensors",
    "YF22ModelError",
    "PEMFCInitial",
    "LFCInitial",
    "PlantSensors",
    "ScenarioBase",
    "YF22Scenario",
    "PEMFCScenario",
    "LFCScenario",
    "Scenario",
    "SCENARIO_ADAPTER",
    "validate_scenario",
]

#: Actuator fault modes (core fault library names).
ACTUATOR_MODES = ("bias", "loss_of_effectiveness", "stuck", "float", "hardover")
#: Sensor fault modes.
SENSOR_MODES = ("bias", "drift", "noise", "stuck", "spike", "scale", "fdi")
#: Communication-link fault modes (on an actuator command path or a sensor measurement path).
LINK_MODES = ("delay", "dropout")
#: Every mode name.
FAULT_MODES = tuple(dict.fromkeys(ACTUATOR_MODES + SENSOR_MODES + LINK_MODES))

#: Native SI unit and quantity of each plant channel: plant -> channel -> (unit suffix, quantity).
CHANNEL_UNITS: dict[str, dict[str, tuple[str, str]]] = {
    "yf22": {
        **{c: ("rad", "angle") for c in PLANTS["yf22"].actuator_channels},
        "p": ("radps", "angular_rate"),
        "q": ("radps", "angular_rate"),
        "r": ("radps", "angular_rate"),
        **{c: ("rad", "angle") for c in ("alpha", "beta", "phi", "theta", "psi")},
        "vt": ("mps", "speed"),
    },
    "pemfc": {"u_h2": ("", "native"), "u_o2": ("", "native"), "p_h2": ("atm", "pressure_atm"), "p_o2": ("atm", "pressure_atm")},
    "lfc": {f"x{i}": ("pu", "per_unit") for i in range(1, 11)},
}

#: Native units that must be spelled in a key (a bare number would silently be read as rad, rad/s, m/s).
DIMENSIONAL_UNITS = ("rad", "radps", "mps")
_USER_UNIT = {"rad": "deg", "radps": "dps", "mps": "kts"}


def _magnitude_unit(plant: str, channel: str, mode: str) -> str:
    """SI unit suffix of a fault's magnitude ("" for a pure number or the channel's plain native unit)."""
    if mode in _DIMENSIONLESS_MODES:
        return ""
    if mode in _TIME_MODES:
        return "s"
    unit = CHANNEL_UNITS[plant][channel][0]
    return unit if unit in DIMENSIONAL_UNITS else ""


def _suffix_magnitudes(shape: dict[str, Any], unit: str) -> dict[str, Any]:
    """Dumped shape with ``amplitude``/``offset`` renamed ``amplitude_<unit>`` (recursively through sums)."""
    out = {}
    for k, v in shape.items():
        if k == "terms" and isinstance(v, list):
            v = [_suffix_magnitudes(t, unit) if isinstance(t, dict) else t for t in v]
        out[f"{k}_{unit}" if k in ("amplitude", "offset") else k] = v
    return out


#: Modes whose magnitude is a pure number (gain, fraction, probability), whatever the channel.
_DIMENSIONLESS_MODES = ("loss_of_effectiveness", "scale", "dropout", "float")
#: Modes whose magnitude is a time.
_TIME_MODES = ("delay",)

PositiveFloat = Annotated[float, Field(gt=0.0)]
PositiveSeconds = Annotated[float, Field(gt=0.0)]


def _channel_kind(plant: PlantDescriptor, channel: str, mode: str) -> str:
    if mode in LINK_MODES:
        return "link"
    return "actuator" if channel in plant.actuator_channels else "sensor"


def _check_magnitude_unit(plant: str, channel: str, mode: str, shape: Any, path: tuple) -> None:
    """Raise if a unit suffix on a shape's amplitude/offset does not fit the channel and mode."""
    if not isinstance(shape, dict):
        return
    if shape.get("type") == "sum" and isinstance(shape.get("terms"), list):
        for i, term in enumerate(shape["terms"]):
            _check_magnitude_unit(plant, channel, mode, term, path + ("terms", i))
        return
    native_unit, quantity = CHANNEL_UNITS[plant][channel]
    if mode in _DIMENSIONLESS_MODES:
        native_unit, quantity = "", "dimensionless"
    elif mode in _TIME_MODES:
        native_unit, quantity = "s", "time"
    for key in shape:
        if not isinstance(key, str):
            continue
        stem, unit = split_unit(key)
        if stem not in ("amplitude", "offset"):
            continue
        if unit is None:
            value = shape[key]
            if native_unit in DIMENSIONAL_UNITS and not (is_number(value) and value == 0):
                raise KeyedError(
                    path + (key,),
                    f"give the unit in the key, e.g. '{stem}_{_USER_UNIT[native_unit]}' or '{stem}_{native_unit}' "
                    f"(channel {channel!r} is in {native_unit})",
                )
            continue
        if UNITS[unit].quantity != quantity:
            want = f"'{stem}'" if quantity == "dimensionless" else f"'{stem}' ({native_unit or 'native unit'})"
            units_ok = [u for u, spec in UNITS.items() if spec.quantity == quantity]
            if units_ok:
                want += " or " + ", ".join(f"'{stem}_{u}'" for u in units_ok)
            raise KeyedError(
                path + (key,),
                f"unit '{unit}' does not fit mode {mode!r} on channel {channel!r}; use {want}",
            )


class Fault(Section):
    """One scripted fault.

    Attributes
    ----------
    channel : str
        An actuator or sensor channel of the plant (``aftc_flight.plants``).
    mode : str
        Actuator channel: ``bias`` (additive deflection), ``loss_of_effectiveness`` (fraction of
        effectiveness lost, 0..1), ``stuck`` (held at its position at onset, or at the shape's value when
        that is non-zero), ``float`` (free-floating, zero hinge moment; the shape gives only the timing),
        ``hardover`` (driven to the shape's value; the plant runner documents what 0 means).
        Sensor channel: ``bias``, ``drift`` (shape gives the accumulated error), ``noise`` (1-sigma),
        ``stuck``, ``spike``, ``scale`` (gain error, dimensionless), ``fdi`` (false data added).
        Either: ``delay`` (transport delay, s), ``dropout`` (probability a sample is lost, 0..1).
    shape : Shape
        Time profile of the fault's magnitude, in SI (see :mod:`aftc_flight.scenario.shapes`).
    kind : str
        ``actuator``, ``sensor`` or ``link``; filled in from the channel and mode when omitted.
    """

    channel: str
    mode: Literal[FAULT_MODES]  # type: ignore[valid-type]
    shape: Shape
    kind: Literal["actuator", "sensor", "link"] | None = None

    plant_name: ClassVar[str | None] = None

    @model_validator(mode="before")
    @classmethod
    def _check_channel(cls, data: Any) -> Any:
        if cls.plant_name is None or not isinstance(data, dict):
            return data
        plant = PLANTS[cls.plant_name]
        channel, mode = data.get("channel"), data.get("mode")
        if not isinstance(channel, str):
            return data
        known = plant.actuator_channels + plant.sensor_channels
        if channel not in known:
            raise KeyedError(
                ("channel",), f"unknown channel {channel!r} for plant {plant.name}; known: {', '.join(known)}"
            )
        if not isinstance(mode, str) or mode not in FAULT_MODES:
            return data
        is_actuator = channel in plant.actuator_channels
        allowed = (ACTUATOR_MODES if is_actuator else SENSOR_MODES) + LINK_MODES
        if mode not in allowed:
            what = "actuator" if is_actuator else "sensor"
            raise KeyedError(
                ("mode",), f"mode {mode!r} does not apply to {what} channel {channel!r}; use one of {', '.join(allowed)}"
            )
        _check_magnitude_unit(plant.name, channel, mode, data.get("shape"), ("shape",))
        kind = _channel_kind(plant, channel, mode)
        if data.get("kind") is None:
            data = {**data, "kind": kind}
        elif data["kind"] != kind:
            raise KeyedError(("kind",), f"must be {kind!r} for mode {mode!r} on channel {channel!r}")
        return data

    @model_validator(mode="after")
    def _check_magnitude(self) -> "Fault":
        if self.mode in ("loss_of_effectiveness", "dropout"):
            for leaf in iter_leaf_shapes(self.shape):
                amp = getattr(leaf, "amplitude", None)
                if amp is not None and not 0.0 <= amp <= 1.0:
                    raise KeyedError(("shape", "amplitude"), f"{self.mode} is a fraction in [0, 1], got {amp:g}")
        return self

    @model_serializer(mode="wrap")
    def _dump_with_units(self, handler: Any) -> Any:
        data = handler(self)
        unit = _magnitude_unit(self.plant_name, self.channel, self.mode) if self.plant_name else ""
        if unit in DIMENSIONAL_UNITS and isinstance(data.get("shape"), dict):
            data = {**data, "shape": _suffix_magnitudes(data["shape"], unit)}
        return data

    def shape_object(self, default_seed: int = 0) -> Any:
        """Build the core fault shape object (``aftc_flight.core``) of this fault's magnitude.

        Parameters
        ----------
        default_seed : int
            Seed for intermittent shapes that do not give their own (runners pass a value derived from
            the run seed and the fault's index).
        """
        if isinstance(self.shape, (IntermittentShape, SumShape)):
            return self.shape.to_core(default_seed)
        return self.shape.to_core()


def _dump_channel_map(plant: str, values: dict[str, float]) -> dict[str, float]:
    """``{p: rad/s}`` -> ``{p_radps: ...}`` for dimensional channels (what :func:`_channel_map` reads back)."""
    out = {}
    for ch, v in values.items():
        unit = CHANNEL_UNITS[plant][ch][0]
        out[f"{ch}_{unit}" if unit in DIMENSIONAL_UNITS else ch] = v
    return out


def _channel_map(plant: str, channels: tuple[str, ...], data: Any) -> Any:
    """Normalise ``{p_dps: 0.1, alpha_deg: 0.2}`` into ``{p: rad/s, alpha: rad}`` (SI, channel keys).

    Channels in rad, rad/s or m/s need the unit in the key; pu, atm and unitless channels may be bare.
    """
    if not isinstance(data, dict):
        return data
    out: dict[str, Any] = {}
    for key, value in data.items():
        if not isinstance(key, str):
            raise KeyedError((key,), "keys must be channel names")
        channel, unit = (key, None) if key in channels else split_unit(key)
        if channel not in channels:
            raise KeyedError((key,), f"unknown channel {channel!r}; known: {', '.join(channels)}")
        native_unit, quantity = CHANNEL_UNITS[plant][channel]
        if unit is None:
            if native_unit in DIMENSIONAL_UNITS:
                raise KeyedError((key,), f"give the unit in the key, e.g. '{channel}_{_USER_UNIT[native_unit]}' "
                                         f"or '{channel}_{native_unit}'")
            if not is_number(value):
                raise KeyedError((key,), f"expected a number, got {type(value).__name__} {value!r}")
            value = convert_number(key, value, native_unit) if native_unit else float(value)
        else:
            if UNITS[unit].quantity != quantity:
                raise KeyedError((key,), f"unit '{unit}' does not fit channel {channel!r} ({native_unit or 'native unit'})")
            value = convert_number(key, value, unit)
        if channel in out:
            raise KeyedError((key,), f"channel {channel!r} given twice")
        out[channel] = value
    return out


class Detector(Section):
    """Overrides of the plant's documented detector defaults (omit to use them).

    Attributes
    ----------
    thresholds : dict of str to float
        Detection threshold per FDI channel, SI (YAML keys ``aileron_deg``, ``x3`` ...).
    persistence_s : float or None
        Time the estimate must stay above threshold before an alarm.
    clear_fraction : float or None
        The alarm clears when the estimate falls below this fraction of the threshold.
    """

    thresholds: dict[str, Annotated[float, Field(gt=0.0)]] = Field(default_factory=dict)
    persistence_s: Annotated[float, Field(ge=0.0)] | None = None
    clear_fraction: Annotated[float, Field(gt=0.0, lt=1.0)] | None = None

    plant_name: ClassVar[str | None] = None

    @field_validator("thresholds", mode="before")
    @classmethod
    def _thresholds(cls, value: Any) -> Any:
        if cls.plant_name is None:
            return value
        return _channel_map(cls.plant_name, tuple(CHANNEL_UNITS[cls.plant_name]), value)

    @field_serializer("thresholds")
    def _dump_thresholds(self, value: dict[str, float]) -> dict[str, float]:
        return _dump_channel_map(self.plant_name, value) if self.plant_name else dict(value)


class Outputs(Section):
    """What a run writes besides ``results.json``.

    Attributes
    ----------
    timeseries : {"csv", "none"}
        Time-series file (``timeseries.csv``, one column per signal, unit in the name).
    plots : bool
        PNG plots (fault estimates, tracking, surfaces, RMSE bars).
    decimation : int
        Write every n-th step of the time series (metrics always use every step).
    """

    timeseries: Literal["csv", "none"] = "csv"
    plots: bool = True
    decimation: Annotated[int, Field(ge=1)] = 1


class Reference(Section):
    """Published numbers to print beside this run's (e.g. the seed's Table 4.1), never used to compute.

    Attributes
    ----------
    source : str
        Where the numbers come from (``"seed Table 4.1"``).
    tracking_rmse : dict
        ``controller -> signal (with unit) -> value``, as in ``results.json``'s ``tracking_rmse``.
    note : str
        Caveats (units not stated, different timing, ...).
    """

    source: Annotated[str, Field(min_length=1)]
    tracking_rmse: dict[str, dict[str, float]] = Field(default_factory=dict)
    note: str = ""


# ---------------------------------------------------------------- YF-22 sections


class YF22Initial(Section):
    """Initial condition; the aircraft is trimmed there when ``trim`` is true (wings-level, straight)."""

    airspeed_mps: PositiveFloat = 41.0
    altitude_m: Annotated[float, Field(gt=0.0)] = 300.0
    heading_rad: float = 0.0
    #: default: Morgantown Municipal Airport, WV (KMGW), home of the WVU YF-22 flights
    latitude_rad: Annotated[float, Field(ge=-math.pi / 2, le=math.pi / 2)] = math.radians(39.6429)
    longitude_rad: Annotated[float, Field(ge=-math.pi, le=math.pi)] = math.radians(-79.9163)
    trim: bool = True


class YF22Limits(Section):
    """Surface position and rate limits; omitted = the aircraft data file's values."""

    aileron_rad: PositiveFloat | None = None
    stabilator_rad: PositiveFloat | None = None
    rudder_rad: PositiveFloat | None = None
    rate_radps: PositiveFloat | None = None


class YF22Environment(Section):
    """Atmosphere: JSBSim turbulence level (Milspec/Dryden) and a steady wind (NED, m/s)."""

    turbulence: Literal["none", "light", "moderate", "severe"] = "none"
    wind_ned_mps: Annotated[list[float], Field(min_length=3, max_length=3)] = Field(default_factory=lambda: [0.0, 0.0, 0.0])


class PlantSensors(Section):
    """Sensor model: 1-sigma white noise and constant bias per measured channel, SI, keyed by channel.

    YAML keys carry their unit (``p_dps: 0.1``, ``alpha_deg: 0.2``); the model holds ``{"p": rad/s}``.
    """

    noise: dict[str, Annotated[float, Field(ge=0.0)]] = Field(default_factory=dict)
    bias: dict[str, float] = Field(default_factory=dict)

    plant_name: ClassVar[str | None] = None

    @field_validator("noise", "bias", mode="before")
    @classmethod
    def _channels(cls, value: Any) -> Any:
        if cls.plant_name is None:
            return value
        return _channel_map(cls.plant_name, PLANTS[cls.plant_name].sensor_channels, value)

    @field_serializer("noise", "bias")
    def _dump_channels(self, value: dict[str, float]) -> dict[str, float]:
        return _dump_channel_map(self.plant_name, value) if self.plant_name else dict(value)


class YF22Sensors(PlantSensors):
    """YF-22 sensors; ``angular_accel`` says how the FDI gets body angular accelerations."""

    plant_name = "yf22"
    angular_accel: Literal["ideal", "filtered_gyro"] = "ideal"


class YF22ModelError(Section):
    """Multiplicative error of the onboard (controller's) model relative to the JSBSim truth model."""

    control_effectiveness: PositiveFloat = 1.0
    aero_moments: PositiveFloat = 1.0
    inertia: PositiveFloat = 1.0


# ---------------------------------------------------------------- PEMFC / LFC sections


class PEMFCInitial(Section):
    """Initial partial pressures, atm; omitted = the plant's steady state at the initial load."""

    p_h2_atm: PositiveFloat | None = None
    p_o2_atm: PositiveFloat | None = None
    p_n2_atm: PositiveFloat | None = None
    p_h2o_anode_atm: PositiveFloat | None = None
    p_h2o_cathode_atm: PositiveFloat | None = None


class LFCInitial(Section):
    """Initial state of the 10-state two-area model, pu; omitted = zeros (nominal operating point)."""

    x_pu: Annotated[list[float], Field(min_length=10, max_length=10)] | None = None


class _PEMFCSensors(PlantSensors):
    plant_name = "pemfc"


class _LFCSensors(PlantSensors):
    plant_name = "lfc"


# ---------------------------------------------------------------- scenarios


class ScenarioBase(Section):
    """Fields common to every plant.

    Attributes
    ----------
    name : str
        Short name (letters, digits, ``-_.``); used in the results directory name.
    description : str
        Free text.
    plant : str
        ``yf22``, ``pemfc`` or ``lfc``.
    duration_s : float
        Simulated time, s (> 0).
    dt_s : float
        Step, s; omitted = the plant's ``default_dt_s``.
    seed : int
        Seed of every random draw in the run (noise, turbulence, intermittent faults).
    commands : dict
        Command signal (from the plant's ``command_signals``) -> list of segments, summed.
    faults : list of Fault
        Scripted faults; several at once and overlapping allowed.
    controllers : list of str
        Controllers to run (``compare``); omitted = the plant's default list.
    detector : Detector
        Detector overrides.
    outputs : Outputs
        Output options.
    reference : Reference or None
        Published numbers printed beside this run's in the comparison table.
    """

    plant_name: ClassVar[str] = ""

    name: Annotated[str, Field(min_length=1, max_length=80, pattern=r"^[A-Za-z0-9][A-Za-z0-9_.-]*$")]
    description: str = ""
    duration_s: PositiveSeconds
    dt_s: PositiveSeconds | None = Field(default=None, validate_default=True)
    seed: Annotated[int, Field(ge=0)] = 0
    commands: dict[str, list[Segment]] = Field(default_factory=dict)
    faults: list[Fault] = Field(default_factory=list)
    controllers: Annotated[list[str], Field(min_length=1)] | None = Field(default=None, validate_default=True)
    detector: Detector = Field(default_factory=Detector)
    outputs: Outputs = Field(default_factory=Outputs)
    reference: Reference | None = None

    @property
    def descriptor(self) -> PlantDescriptor:
        """The plant's static descriptor."""
        return PLANTS[self.plant_name]

    @field_validator("dt_s", mode="after")
    @classmethod
    def _default_dt(cls, value: float | None) -> float:
        return PLANTS[cls.plant_name].default_dt_s if value is None else value

    @field_validator("controllers", mode="after")
    @classmethod
    def _controllers(cls, value: list[str] | None) -> list[str]:
        plant = PLANTS[cls.plant_name]
        if value is None:
            return list(plant.default_controllers)
        for i, name in enumerate(value):
            if name not in plant.controllers:
                raise KeyedError((i,), f"unknown controller {name!r} for plant {plant.name}; known: {', '.join(plant.controllers)}")
            if name in value[:i]:
                raise KeyedError((i,), f"controller {name!r} listed twice")
        return value

    @field_validator("commands", mode="before")
    @classmethod
    def _command_signals(cls, value: Any) -> Any:
        if isinstance(value, dict):
            plant = PLANTS[cls.plant_name]
            for key in value:
                if key not in plant.command_signals:
                    raise KeyedError((key,), f"unknown command signal {key!r} for plant {plant.name}; known: {', '.join(plant.command_signals)}")
        return value

    @field_validator("reference", mode="after")
    @classmethod
    def _reference_controllers(cls, value: Reference | None) -> Reference | None:
        if value is not None:
            known = PLANTS[cls.plant_name].controllers
            for name in value.tracking_rmse:
                if name not in known:
                    raise KeyedError(("tracking_rmse", name),
                                     f"unknown controller {name!r} for plant {cls.plant_name}; known: {', '.join(known)}")
        return value

    @model_validator(mode="after")
    def _check_timing(self) -> "ScenarioBase":
        if self.dt_s is not None and self.dt_s > self.duration_s:
            raise KeyedError(("dt_s",), f"step {self.dt_s:g} s is longer than the run ({self.duration_s:g} s)")
        check_samples(self.duration_s, self.dt_s)
        for i, fault in enumerate(self.faults):
            start = fault.shape.first_start_s()
            if start >= self.duration_s:
                raise KeyedError(
                    ("faults", i, "shape", "start_s"),
                    f"fault starts at {start:g} s, at or after the end of the run ({self.duration_s:g} s)",
                )
        return self

    def command_values(self, signal: str, t_s: Any, trim_value: float = 0.0) -> Any:
        """Command profile of ``signal`` at times ``t_s`` (signal units; 0 when the signal has no segments)."""
        return profile_values(self.commands.get(signal, ()), t_s, trim_value)


class _YF22Fault(Fault):
    plant_name = "yf22"
    channel: Literal[PLANTS["yf22"].actuator_channels + PLANTS["yf22"].sensor_channels]  # type: ignore[valid-type]


class _PEMFCFault(Fault):
    plant_name = "pemfc"
    channel: Literal[PLANTS["pemfc"].actuator_channels + PLANTS["pemfc"].sensor_channels]  # type: ignore[valid-type]


class _LFCFault(Fault):
    plant_name = "lfc"
    channel: Literal[PLANTS["lfc"].sensor_channels]  # type: ignore[valid-type]


class _YF22Detector(Detector):
    plant_name = "yf22"


class _PEMFCDetector(Detector):
    plant_name = "pemfc"


class _LFCDetector(Detector):
    plant_name = "lfc"


class YF22Scenario(ScenarioBase):
    """A YF-22 flight in JSBSim."""

    plant_name = "yf22"
    plant: Literal["yf22"]
    commands: dict[Literal[PLANTS["yf22"].command_signals], list[Segment]] = Field(default_factory=dict)  # type: ignore[valid-type]
    faults: list[_YF22Fault] = Field(default_factory=list)
    controllers: Annotated[list[Literal[PLANTS["yf22"].controllers]], Field(min_length=1)] | None = Field(default=None, validate_default=True)  # type: ignore[valid-type]
    detector: _YF22Detector = Field(default_factory=_YF22Detector)
    initial: YF22Initial = Field(default_factory=YF22Initial)
    limits: YF22Limits = Field(default_factory=YF22Limits)
    environment: YF22Environment = Field(default_factory=YF22Environment)
    sensors: YF22Sensors = Field(default_factory=YF22Sensors)
    model_error: YF22ModelError = Field(default_factory=YF22ModelError)

    @model_validator(mode="after")
    def _check_flyable(self) -> "YF22Scenario":
        check_yf22(self)  # step, trim envelope, fault sizes vs the stops, overlapping faults (checks.py)
        return self


class PEMFCScenario(ScenarioBase):
    """A PEM fuel-cell run (seed chapter 5)."""

    plant_name = "pemfc"
    plant: Literal["pemfc"]
    commands: dict[Literal[PLANTS["pemfc"].command_signals], list[Segment]] = Field(default_factory=dict)  # type: ignore[valid-type]
    faults: list[_PEMFCFault] = Field(default_factory=list)
    controllers: Annotated[list[Literal[PLANTS["pemfc"].controllers]], Field(min_length=1)] | None = Field(default=None, validate_default=True)  # type: ignore[valid-type]
    detector: _PEMFCDetector = Field(default_factory=_PEMFCDetector)
    initial: PEMFCInitial = Field(default_factory=PEMFCInitial)
    sensors: _PEMFCSensors = Field(default_factory=_PEMFCSensors)

    @model_validator(mode="after")
    def _check_flyable(self) -> "PEMFCScenario":
        check_pemfc_lfc(self)  # link faults, partial initial state, thresholds (checks.py)
        return self


class LFCScenario(ScenarioBase):
    """A two-area load-frequency-control run under false-data injection (seed chapter 6)."""

    plant_name = "lfc"
    plant: Literal["lfc"]
    commands: dict[Literal[PLANTS["lfc"].command_signals], list[Segment]] = Field(default_factory=dict)  # type: ignore[valid-type]
    faults: list[_LFCFault] = Field(default_factory=list)
    controllers: Annotated[list[Literal[PLANTS["lfc"].controllers]], Field(min_length=1)] | None = Field(default=None, validate_default=True)  # type: ignore[valid-type]
    detector: _LFCDetector = Field(default_factory=_LFCDetector)
    initial: LFCInitial = Field(default_factory=LFCInitial)
    sensors: _LFCSensors = Field(default_factory=_LFCSensors)

    @model_validator(mode="after")
    def _check_flyable(self) -> "LFCScenario":
        check_pemfc_lfc(self)  # link faults, stuck sensors that inject nothing (checks.py)
        return self


#: The scenario type: one of the plant scenarios, selected by the ``plant`` key.
Scenario = Annotated[Union[YF22Scenario, PEMFCScenario, LFCScenario], Field(discriminator="plant")]

#: Validator/serialiser of :data:`Scenario` (``SCENARIO_ADAPTER.validate_python(mapping)``).
SCENARIO_ADAPTER: TypeAdapter = TypeAdapter(Scenario)


def validate_scenario(data: dict[str, Any]) -> ScenarioBase:
    """Validate a plain mapping (already merged, without ``extends``) into a scenario.

    Raises
    ------
    pydantic.ValidationError
        On invalid data (use :func:`load_scenario` for file-and-line errors).
    """
    return SCENARIO_ADAPTER.validate_python(data)
