"""Fault injection into JSBSim's FCS (scripted scenario faults and run-time injections).

Channel → surfaces: an individual surface name acts on that surface; the seed's ganged channels act
through the ganging (``aileron``: left −1, right +1 so that a +F fault is +F of δa; ``elevator``: both
stabilators +1; ``rudder``: both rudders +1, e.g. a fault of the shared rudder command path). Modes (core fault library names):

* ``bias`` – additive deflection on the command path (``fcs/<s>/bias-rad``), seed sec. 4.5;
* ``loss_of_effectiveness`` – the surface's aerodynamic effect scaled by ``1 − value``
  (``fcs/<s>/effectiveness``);
* ``stuck`` – pinned (through its clip limits) at its position at onset, or at the shape's value
  when that is non-zero;
* ``hardover`` – pinned at the shape's value (clipped to the limit; 0 → the positive limit);
* ``float`` – zero hinge moment: the surface trails the local flow; modelled [E] as pinned each step
  at the floating angle −α (no downwash or hinge-moment data for this airframe).

Pinning is immediate (the rate limit is bypassed): a conservative (harsher) model of a hardover.
Sensor faults (scenario and run-time) go to the sensor model (:func:`sensor_faults`,
:meth:`FaultInjector.inject`); a scenario sensor ``stuck`` holds the reading like an actuator ``stuck``
holds the surface: at the shape's value at onset, or at the reading at onset when that value is 0.

Link modes (``delay``: the shape's value is the delay in s; ``dropout``: the shape's value is the
probability a sample is lost; semantics in :mod:`aftc_flight.flight.links`): on an actuator channel
they act on the *command link* to the surfaces (:meth:`FaultInjector.command`: what the surfaces
receive; the controller and the healthy reference model keep the command as sent, so
``fault_true_*`` is the deflection error the link causes); on a sensor channel on the *measurement
link* to the controller (:func:`sensor_links`, handed to the sensor model). :func:`unsupported_faults`
refuses what would fly silently wrong: a delay that rounds to zero steps wherever it is on (shorter than
half a step throughout), a negative delay, a dropout probability outside [0, 1] (e.g. a sine shape).

Run-time injections (:class:`aftc_flight.runtime.InjectedFault`) start at the step they arrive, with a
constant magnitude: actuator modes as above; sensor ``bias``/``fdi`` (offset, SI), ``scale`` (gain
error: 0 healthy, −1 reads zero), ``noise`` (1-σ), ``spike`` (spike size), ``stuck`` (holds the
reading at onset), ``drift`` (the magnitude is a rate, SI per second, from the onset on); link
``delay`` (magnitude in s) and ``dropout`` (probability) on an actuator or sensor channel. ``clear``
ends the run-time faults of the channel (all channels when None), actuator, sensor and link alike.
"""

from __future__ import annotations

import math

import numpy as np

from ..airframe.data import SURFACES
from ..controllers.filters import ActuatorModel, clip_float
from ..runtime import Event
from .links import LINK_MODES, LinkBank

R2D = 180.0 / math.pi
_MODES = ("bias", "loss_of_effectiveness", "stuck", "float", "hardover")
_ACTUATOR_CHANNELS = tuple(SURFACES) + ("aileron", "elevator", "rudder")


def channel_vector(channel: str) -> np.ndarray:
    """Sign of the channel's effect on each surface (len(SURFACES),)."""
    v = np.zeros(len(SURFACES))
    if channel in SURFACES:
        v[SURFACES.index(channel)] = 1.0
    elif channel == "aileron":
        v[0], v[1] = -1.0, 1.0
    elif channel == "elevator":
        v[2] = v[3] = 1.0
    elif channel == "rudder":
        v[4] = v[5] = 1.0
    else:
        raise ValueError(f"fault channel {channel!r} is not an actuator channel of the yf22 "
                         f"(sensor channels go to the sensor model)")
    return v


def _convert(sh, default_seed: int):
    from ..core import shapes as cs

    name = type(sh).__name__.replace("Shape", "")
    if name == "Sum":
        return cs.Sum(tuple(_convert(x, default_seed) for x in sh.terms))
    kw = {k: v for k, v in sh.model_dump(by_alias=False).items() if k != "type"}
    if "end_s" in kw and kw["end_s"] is None:
        kw["end_s"] = math.inf
    if name == "Intermittent" and kw.get("seed") is None:
        kw["seed"] = default_seed
    return getattr(cs, name)(**kw)


def core_shape(fault, default_seed: int):
    """The core shape object of a scenario fault (``Fault.shape_object``; falls back to building it
    from :mod:`aftc_flight.core.shapes` while the scenario part still imports ``core.faults``)."""
    try:
        return fault.shape_object(default_seed=default_seed)
    except ImportError:
        return _convert(fault.shape, default_seed)


class _Active:
    def __init__(self, channel, mode, values, onset_s, end_s, label):
        self.vec = channel_vector(channel)
        self.vec_l = self.vec.tolist()
        self.sel = [i for i, x in enumerate(self.vec_l) if x != 0.0]
        self.channel, self.mode, self.values = channel, mode, values
        self.onset_s, self.end_s, self.label = onset_s, end_s, label
        self.on = False
        self.hold: np.ndarray | None = None


def _is_link(f) -> bool:
    return getattr(f, "kind", None) == "link" or f.mode in LINK_MODES


def link_magnitude_issue(mode: str, values: np.ndarray, dt_s: float) -> str | None:
    """Why a link fault's shape values (at the step times) cannot be flown as meant, or None."""
    v = np.asarray(values, dtype=float)
    if not np.all(np.isfinite(v)):
        return f"{mode}: non-finite magnitude"
    if mode == "delay":
        if np.any(v < 0):
            return f"delay: the shape goes negative ({float(v.min()):g} s); a delay is >= 0 s"
        on = v != 0
        if np.any(on) and np.all(np.rint(v[on] / dt_s) == 0):  # (a ramp may pass through short delays)
            return (f"delay: {float(v[on].max()):g} s is shorter than half a step (dt = {dt_s:g} s) "
                    "and would round to no delay")
    elif np.any((v < 0) | (v > 1)):
        return f"dropout: the shape leaves [0, 1] ({float(v.min()):g}..{float(v.max()):g}); it is a probability"
    return None


def unsupported_faults(faults, dt_s: float | None = None, n_steps: int | None = None,
                       seed: int = 0) -> list[tuple[int, str]]:
    """``(index, message)`` for the scenario faults this runner cannot fly: a mode that is not a yf22
    mode, or a link fault whose shape :func:`link_magnitude_issue` rejects at the step times (checked
    when ``dt_s`` and ``n_steps`` are given)."""
    out = []
    for i, f in enumerate(faults):
        if _is_link(f):
            if dt_s is not None and n_steps is not None:
                t = np.arange(int(n_steps) + 1) * float(dt_s)
                msg = link_magnitude_issue(f.mode, core_shape(f, seed * 1000 + i).values(t), float(dt_s))
                if msg is not None:
                    out.append((i, f"{f.mode} on {f.channel}: {msg}"))
            continue
        kind = getattr(f, "kind", None) or ("sensor" if f.channel not in _ACTUATOR_CHANNELS else "actuator")
        if kind == "actuator" and f.mode not in _MODES:
            out.append((i, f"{f.mode} on {f.channel}: not an actuator mode of the yf22 runner"))
    return out


def has_link_faults(faults) -> bool:
    """Whether a fault list holds a link fault (a compiled loop without links dispatches on it)."""
    return any(_is_link(f) for f in faults)


def sensor_links(faults, seed: int, dt_s: float, n_steps: int) -> LinkBank | None:
    """The scenario's measurement-link faults (link modes on sensor channels) as a
    :class:`~aftc_flight.flight.links.LinkBank` over the sensor channels, or None without any. Fault
    ``i`` draws from ``default_rng(seed * 1000 + i)`` (the sensor faults' seeding)."""
    from .sensors import FAULT_CHANNELS

    t = np.arange(int(n_steps) + 1) * float(dt_s)
    bank = None
    for i, f in enumerate(faults):
        if not _is_link(f) or f.channel in _ACTUATOR_CHANNELS:
            continue
        if f.channel not in FAULT_CHANNELS:
            raise ValueError(f"faults[{i}]: link fault on {f.channel!r}: not a measured channel of the yf22")
        if bank is None:
            bank = LinkBank(FAULT_CHANNELS, n_steps, dt_s)
        bank.add(f.channel, f.mode, [FAULT_CHANNELS.index(f.channel)], core_shape(f, seed * 1000 + i).values(t),
                 np.random.default_rng(seed * 1000 + i), label=f"{f.mode} on sensor link {f.channel}")
    return bank


def sensor_faults(faults, seed: int) -> list:
    """``(channel, core SensorFault)`` for the scenario's sensor faults (for the sensor model).

    ``stuck`` is built as on an actuator: over the shape's window (its start to its end; a sum lasts
    to the end of the run, as in :class:`FaultInjector`) the reading is held at the shape's value at
    onset, or, when that value is 0, at the reading at onset (the core ``SensorFault("stuck")`` on a
    unit step over the window). A held value ``v`` is a ``scale`` of −1 (the reading goes to 0)
    followed by a ``bias`` of ``v`` over the window: two core faults, the same arithmetic in the Python
    and the compiled sensor models."""
    from ..core.modes import SensorFault
    from ..core.shapes import Step

    out = []
    for i, f in enumerate(faults):
        if getattr(f, "kind", None) != "sensor":
            continue
        fseed = seed * 1000 + i
        shape = core_shape(f, fseed)
        if f.mode != "stuck":
            out.append((f.channel, SensorFault(f.mode, shape, seed=fseed)))
            continue
        start = float(shape.onset_s)
        end = math.inf if type(shape).__name__ == "Sum" else float(getattr(shape, "end_s", math.inf))
        value = float(shape.value(start))
        if value == 0.0:  # stuck where it is
            out.append((f.channel, SensorFault("stuck", Step(start, 1.0, end), seed=fseed)))
        else:  # stuck at the value
            out.append((f.channel, SensorFault("scale", Step(start, -1.0, end), seed=fseed)))
            out.append((f.channel, SensorFault("bias", Step(start, value, end), seed=fseed)))
    return out


class FaultInjector:
    """Applies the scenario's fault list (and run-time injections) to the JSBSim FCS each step."""

    def __init__(self, faults, io, dt_s: float, n_steps: int, seed: int, data,
                 rate_radps: float | None = None) -> None:
        self.io = io
        self.dt_s = dt_s
        self.t = np.arange(n_steps + 1) * dt_s
        self.items: list[_Active] = []
        self.seed = int(seed)
        #: command links to the six surfaces (None without a command-link fault)
        self.links: LinkBank | None = None
        for i, f in enumerate(faults):
            if getattr(f, "kind", "actuator") == "sensor":
                continue
            if _is_link(f):
                if f.channel in _ACTUATOR_CHANNELS:
                    self._add_link(f.channel, f.mode, core_shape(f, seed * 1000 + i).values(self.t),
                                   np.random.default_rng(seed * 1000 + i), f"{f.mode} on command link {f.channel}")
                continue
            if getattr(f, "kind", "actuator") != "actuator" or f.mode not in _MODES:
                raise ValueError(f"faults[{i}]: {f.mode} on {f.channel} is not supported by the flight runner "
                                 "(actuator modes only: " + ", ".join(_MODES) + ")")
            shape = core_shape(f, seed * 1000 + i)
            vals = np.asarray(shape.values(self.t), dtype=float)
            end = float(getattr(shape, "end_s", math.inf))
            self.items.append(_Active(f.channel, f.mode, vals, float(shape.onset_s), end,
                                      f"{f.mode} on {f.channel}"))
        n = len(SURFACES)
        self.act = ActuatorModel(data.actuator_tau_s, data.actuator_delay_s, dt_s, n,
                                 io.nominal_min, io.nominal_max, io.surf_pos(), rate_radps)
        self._model_pos = io.surf_pos()
        self._model_prev = self._model_pos.copy()
        self._eff = [1.0] * n
        self._bias = [0.0] * n
        self._held = [False] * n
        self._active = self._active_prev = [False] * n
        self._u_last: np.ndarray | None = None

    def _add_link(self, channel: str, mode: str, values: np.ndarray, rng: np.random.Generator, label: str,
                  k: int = 0, runtime: bool = False) -> None:
        cols = [i for i, x in enumerate(channel_vector(channel).tolist()) if x != 0.0]
        if self.links is None:
            self.links = LinkBank(SURFACES, len(self.t) - 1, self.dt_s)
        # added mid-run: a surface new to the links held the last command sent before
        prime = (k, self._u_last.tolist()) if k > 0 and self._u_last is not None else None
        self.links.add(channel, mode, cols, values, rng, label=label, runtime=runtime, prime=prime)

    def command(self, k: int, u_cmd: np.ndarray) -> np.ndarray:
        """What the surfaces receive at step ``k`` for the controller's command ``u_cmd`` (the command
        links; ``u_cmd`` itself without a command-link fault)."""
        if self.links is None:
            return u_cmd
        return self.links.transmit(k, u_cmd)

    def inject(self, f, t_s: float, sensors=None) -> list[Event]:
        """Add a run-time :class:`~aftc_flight.runtime.InjectedFault` from now on (sensor channels go to
        ``sensors``, the sensor model; see the module docstring for the magnitudes)."""
        k = int(round(t_s / self.dt_s))
        if f.clear:
            evs = []
            for it in self.items:
                if it.label.startswith("runtime") and (f.channel is None or it.channel == f.channel) \
                        and it.end_s > t_s:
                    it.end_s = t_s  # apply() reports the fault_end
            if self.links is not None and (f.channel is None or f.channel in _ACTUATOR_CHANNELS):
                self.links.clear_runtime(k, f.channel)  # apply() reports the fault_end
            if sensors is not None and (f.channel is None or f.channel not in _ACTUATOR_CHANNELS):
                for ch in dict.fromkeys(sensors.clear_runtime(f.channel, k)):
                    evs.append(Event(t_s, "fault_end", f"runtime fault on sensor {ch} cleared", ch))
            return evs
        if f.mode in LINK_MODES:
            return self._inject_link(f, k, t_s, sensors)
        if f.channel is not None and f.channel not in _ACTUATOR_CHANNELS:
            if sensors is None:
                return [Event(t_s, "status", f"run-time sensor fault on {f.channel}: no sensor model", f.channel,
                              "warning")]
            from ..core.modes import SENSOR_MODES, SensorFault
            from ..core.shapes import Ramp, Step

            if f.mode not in SENSOR_MODES:
                return [Event(t_s, "status", f"run-time {f.mode} on sensor {f.channel} not supported "
                              f"(sensor modes: {', '.join(SENSOR_MODES)})", f.channel, "warning")]
            mag = float(f.magnitude)
            if not math.isfinite(mag):
                return [Event(t_s, "status", f"run-time {f.mode} on sensor {f.channel}: non-finite magnitude",
                              f.channel, "warning")]
            if f.mode == "drift":  # a rate: the accumulated error grows until the run ends
                span = max(float(self.t[-1]) - t_s, self.dt_s)
                shape = Ramp(t_s, span, mag * span)
            elif f.mode == "stuck":  # holds the reading at onset: the step only marks it active
                shape = Step(t_s, mag if mag != 0.0 else 1.0)
            else:
                shape = Step(t_s, mag)
            try:
                sensors.add_fault(f.channel, SensorFault(f.mode, shape, seed=k), runtime=True)
            except ValueError as e:
                return [Event(t_s, "status", str(e), f.channel, "warning")]
            return [Event(t_s, "fault_onset", f"runtime {f.mode} on sensor {f.channel}", f.channel, "warning")]
        if f.mode not in _MODES:
            return [Event(t_s, "status", f"run-time fault {f.mode} on {f.channel} not supported", f.channel,
                          "warning")]
        vals = np.zeros_like(self.t)
        vals[k:] = f.magnitude
        try:
            self.items.append(_Active(f.channel, f.mode, vals, t_s, math.inf, f"runtime {f.mode} on {f.channel}"))
        except ValueError as e:
            return [Event(t_s, "status", str(e), f.channel, "warning")]
        return []

    def _inject_link(self, f, k: int, t_s: float, sensors) -> list[Event]:
        """A run-time link fault of constant magnitude from step ``k`` on (the measurement link from
        the next measurement on: this step's was taken before the injection arrived)."""
        mag = float(f.magnitude)
        where = "command" if f.channel in _ACTUATOR_CHANNELS else "sensor"
        label = f"runtime {f.mode} on {where} link {f.channel}"
        if f.channel is None:
            return [Event(t_s, "status", f"run-time {f.mode}: needs a channel", None, "warning")]
        if f.channel not in _ACTUATOR_CHANNELS and sensors is None:
            return [Event(t_s, "status", f"run-time {f.mode} on sensor {f.channel}: no sensor model", f.channel,
                          "warning")]
        vals = np.zeros_like(self.t)
        vals[k + (where == "sensor"):] = mag
        msg = link_magnitude_issue(f.mode, vals, self.dt_s)
        if msg is None and mag == 0.0:
            msg = f"{f.mode}: zero magnitude (no fault)"
        if msg is not None:
            return [Event(t_s, "status", f"run-time {f.mode} on {f.channel} refused: {msg}", f.channel, "warning")]
        rng = np.random.default_rng((self.seed, k))
        try:
            if where == "command":
                self._add_link(f.channel, f.mode, vals, rng, label, k=k, runtime=True)
                return []  # apply() reports the onset
            sensors.add_link(f.channel, f.mode, vals, rng, k=k, n_steps=len(self.t) - 1,
                             label=label)
        except ValueError as e:
            return [Event(t_s, "status", str(e), f.channel, "warning")]
        return [Event(t_s, "fault_onset", label, f.channel, "warning")]

    def apply(self, k: int, t_s: float, u_cmd: np.ndarray) -> list[Event]:
        """Write this step's fault properties (only those that change) and advance the healthy
        actuator model. Per-surface arithmetic on plain floats (elementwise: the same numbers as the
        vectorised form)."""
        io = self.io
        events: list[Event] = []
        n = len(SURFACES)
        bias = [0.0] * n
        eff = [1.0] * n
        hold = [math.nan] * n
        act = [False] * n
        for it in self.items:
            active = it.onset_s <= t_s + 1e-12 < it.end_s + 1e-12 if math.isfinite(it.end_s) else \
                it.onset_s <= t_s + 1e-12
            if active and not it.on:
                it.on = True
                events.append(Event(t_s, "fault_onset", it.label, it.channel, "warning"))
                if it.mode == "stuck":
                    v = it.values[min(k, len(it.values) - 1)]
                    it.hold = io.surf_pos() if v == 0.0 else it.vec * v
            elif not active and it.on:
                it.on = False
                events.append(Event(t_s, "fault_end", it.label, it.channel))
            if not it.on:
                continue
            v = float(it.values[min(k, len(it.values) - 1)])
            vec = it.vec_l
            sel = it.sel
            for i in sel:
                act[i] = True
            if it.mode == "bias":
                for i in range(n):
                    bias[i] += vec[i] * v
            elif it.mode == "loss_of_effectiveness":
                for i in sel:
                    eff[i] *= 1.0 - v
            elif it.mode == "stuck":
                for i in sel:
                    hold[i] = float(it.hold[i])
            elif it.mode == "hardover":
                x = v if v != 0.0 else 1e9
                for i in sel:
                    hold[i] = clip_float(vec[i] * x, float(io.nominal_min[i]), float(io.nominal_max[i]))
            elif it.mode == "float":
                alpha = io.alpha_rad
                for i in sel:
                    hold[i] = clip_float(-alpha, float(io.nominal_min[i]), float(io.nominal_max[i]))
        for i in range(n):
            if bias[i] != self._bias[i]:
                io.set_bias(i, bias[i])
            if eff[i] != self._eff[i]:
                io.set_effectiveness(i, eff[i])
            h = hold[i]
            if not math.isnan(h):
                io.hold_at(i, h)
                self._held[i] = True
            elif self._held[i]:
                io.hold_at(i, None)
                self._held[i] = False
        links = self.links
        if links is not None:  # command-link faults: their windows count as faulted surfaces
            for i in links.active(k):
                act[i] = True
            for kind, label, ch in links.events(k):
                events.append(Event(t_s, kind, label, ch, "warning" if kind == "fault_onset" else "info"))
        self._u_last = u_cmd.copy()  # a run-time command link starts from it (the array may be reused)
        self._eff = eff
        self._bias = bias
        self._active_prev, self._active = getattr(self, "_active", act), act
        self._model_prev = self._model_pos
        self._model_pos = self.act.step(u_cmd)
        return events

    def true_deflection_error(self, surf_pos_rad: np.ndarray) -> np.ndarray:
        """Per-surface equivalent deflection error the faults cause now: eff·pos − healthy(cmd), on the
        surfaces with an active fault (exactly 0 elsewhere)."""
        pos = surf_pos_rad.tolist() if type(surf_pos_rad) is np.ndarray else list(surf_pos_rad)
        mp, eff, a, ap = self._model_prev.tolist(), self._eff, self._active, self._active_prev
        return np.array([eff[i] * pos[i] - mp[i] if (a[i] or ap[i]) else 0.0 for i in range(len(pos))])
