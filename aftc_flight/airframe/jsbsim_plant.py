"""Thin JSBSim adapter for the WVU YF-22-class aircraft: load, initial conditions, trim, step, truth.

No plotting, pacing or sleeping here. All values in SI units and rad. Every property the adapter reads
or writes is checked against JSBSim's property catalog when the plant is built (JSBSim silently
creates a misspelled property on write and reads 0.0 from it).

Timing of a :class:`Truth` snapshot
-----------------------------------
JSBSim evaluates forces and accelerations on the state at the start of a step, then integrates. The
snapshot therefore gives the aerodynamic state (``alpha``, ``beta``, ``vt``, ``qbar``, ``p, q, r``
as ``velocities/*-aero-rad_sec``), the surface positions, the thrust and the angular accelerations
``pdot, qdot, rdot`` *as JSBSim used them in the step just taken* (mutually consistent, so that
``f(x) + g(x) u`` of the onboard model can be compared with ``pdot`` exactly), while attitude and
position are those after the step. The difference is one frame (8.3 ms at 120 Hz).

Measured with this aircraft at 1/120 s: the inertial body rates read after step k+1 equal those after
step k plus dt times the ``pdot, qdot, rdot`` read after step k (to 1e-8 rad/s), so a backward
difference of gyro rates at step k is exactly the angular acceleration snapshot of step k−1 (one
frame late). ``p_body_radps`` etc. are the inertial body rates a gyro measures; in turbulence they
differ from the air-relative ``p_radps`` (JSBSim adds the Dryden rotational gusts to the latter, a few
deg/s in moderate turbulence, with a derivative of several rad/s² that no moment produces).
"""

from __future__ import annotations

import contextlib
import ctypes
import math
import os
import sys
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import Mapping, Sequence

import numpy as np

from .data import GANGED_TO_SURFACES, SURFACE_TO_VARS, SURFACES, AirframeData, load_airframe_data
from .kinematics import wind_angles
from .xmlgen import AIRCRAFT_DIR, DESIGN_DT_S, delay_frames, write_aircraft

FT = 0.3048
LBF = 4.4482216152605
SLUG_FT3 = 515.378818  # kg/m^3 per slug/ft^3
PSF = 47.880258889  # Pa per lbf/ft^2

STATUS_OK = "ok"
STATUS_DIVERGED = "diverged"
STATUS_CRASHED = "crashed"

#: JSBSim's normalised pilot/trim commands folded into the surface commands after a trim
PILOT_PROPS = (
    "fcs/aileron-cmd-norm", "fcs/roll-trim-cmd-norm", "fcs/elevator-cmd-norm",
    "fcs/pitch-trim-cmd-norm", "fcs/rudder-cmd-norm", "fcs/yaw-trim-cmd-norm",
)
#: MIL-F-8785C turbulence: (wind speed at 20 ft in kt, probability-of-exceedance index)
TURBULENCE = {"none": (0.0, 0), "light": (15.0, 3), "moderate": (30.0, 4), "severe": (45.0, 6)}

#: JSBSim's gust generator (``FGWinds``, reseeded through ``atmosphere/randomseed``) is a
#: ``RandomNumberGenerator`` over ``std::default_random_engine`` (JSBSim ``src/FGJSBBase.h``), which is
#: ``minstd_rand0`` in libstdc++ and libc++: x <- 16807 x mod (2^31 - 1), a single cycle through the
#: states 1 .. 2^31 - 2. A seed that is 0 modulo 2^31 - 1 starts it at state 1, as seed 1 does (C++
#: standard, [rand.eng.lcong]: "if c mod m is 0 and s mod m is 0, x0 = 1"), so handing the run seed over
#: as it is makes seeds 0 and 1 fly the same gusts (and s, s + 2^31 - 1 too).
MINSTD_MODULUS = 2**31 - 1
MINSTD_MULTIPLIER = 16807
#: engine draws between the first states of consecutive run seeds (:func:`turbulence_generator_seed`).
#: A frame of Milspec/Tustin turbulence takes four normal deviates (``FGWinds::Turbulence``), each
#: about 2.5 engine draws (libstdc++'s polar method: two ``generate_canonical<double>`` of two 31-bit
#: draws per attempt, accepted with probability pi/4, two deviates per accepted pair), so about 10
#: draws a frame: 2^20 draws are about 14 minutes of flight at 120 Hz.
TURBULENCE_STREAM_STRIDE = 2**20


def turbulence_generator_seed(seed: int) -> int:
    """The state JSBSim's gust generator starts from for run seed ``seed`` (an integer >= 0).

    ``16807^((seed + 1)·2^20) mod (2^31 - 1)``: the generator's single cycle advanced
    ``(seed + 1)·TURBULENCE_STREAM_STRIDE`` draws from state 1 (:data:`MINSTD_MODULUS`). Seeds
    ``0 .. 2046`` therefore start 2^20 draws apart on the cycle: their gust histories are different and
    do not share a stretch for flights shorter than the stride (about 14 minutes at 120 Hz; a longer
    flight of seed s runs into the start of seed s + 1's history). The value is in 1 .. 2^31 - 2, so it
    reaches ``FGWinds::SetRandomSeed(int)`` unchanged. On a standard library whose
    ``default_random_engine`` is another engine (MSVC: ``mt19937``) distinct values still give
    distinct streams.
    """
    s = int(seed)
    if s < 0:
        raise ValueError(f"turbulence seed must be >= 0, got {seed!r}")
    return pow(MINSTD_MULTIPLIER, (s + 1) * TURBULENCE_STREAM_STRIDE, MINSTD_MODULUS)


#: residual accelerations accepted after a trim (JSBSim sometimes prints a failure without raising)
TRIM_TOL_MPS2 = 0.05
TRIM_TOL_RADPS2 = 0.01
_WGS84_A_M = 6378137.0
_WGS84_E2 = 6.69437999014e-3


def ned_from_origin(lat_deg: float, lon_deg: float, alt_m: float, lat0_deg: float, lon0_deg: float,
                    alt0_m: float) -> tuple[float, float, float]:
    """Flat-earth north, east, down (m) from an origin, with the WGS84 radii of curvature at the origin."""
    phi0 = math.radians(lat0_deg)
    w = 1.0 - _WGS84_E2 * math.sin(phi0) ** 2
    r_meridian = _WGS84_A_M * (1.0 - _WGS84_E2) / w**1.5 + alt0_m
    r_normal = _WGS84_A_M / math.sqrt(w) + alt0_m
    dlon = (lon_deg - lon0_deg + 180.0) % 360.0 - 180.0
    return (math.radians(lat_deg - lat0_deg) * r_meridian,
            math.radians(dlon) * r_normal * math.cos(phi0),
            alt0_m - alt_m)


class TrimFailureError(RuntimeError):
    """JSBSim's trim did not converge; the message says at which condition and what was left."""


class PlantError(RuntimeError):
    """Misuse of the plant (unknown surface, bad value, stepping a stopped run)."""


@dataclass(frozen=True)
class Truth:
    """Frozen true state after one JSBSim step (SI, rad). See the module docstring for timing."""

    t_s: float
    alpha_rad: float
    beta_rad: float
    mu_rad: float
    gamma_rad: float
    chi_rad: float
    phi_rad: float
    theta_rad: float
    psi_rad: float
    p_radps: float
    q_radps: float
    r_radps: float
    pdot_radps2: float
    qdot_radps2: float
    rdot_radps2: float
    #: inertial body rates (what a gyro measures); p/q/r_radps above are the air-relative rates the
    #: aerodynamics use (they differ by the Dryden rotational gusts in turbulence, equal without wind)
    p_body_radps: float
    q_body_radps: float
    r_body_radps: float
    vt_mps: float
    qbar_pa: float
    rho_kgpm3: float
    alt_m: float
    alt_agl_m: float
    lat_deg: float
    lon_deg: float
    n_m: float
    e_m: float
    d_m: float
    surface_pos_rad: np.ndarray  # per SURFACES
    surface_cmd_rad: np.ndarray  # commanded (before bias/actuator), per SURFACES
    throttle: float  # spooled throttle position 0..1
    throttle_cmd: float
    thrust_n: float
    gravity_mps2: float

    @property
    def pqr_radps(self) -> np.ndarray:
        return np.array([self.p_radps, self.q_radps, self.r_radps])

    @property
    def pqr_dot_radps2(self) -> np.ndarray:
        return np.array([self.pdot_radps2, self.qdot_radps2, self.rdot_radps2])

    def finite(self) -> bool:
        vals = (self.alpha_rad, self.beta_rad, self.phi_rad, self.theta_rad, self.p_radps, self.q_radps,
                self.r_radps, self.pdot_radps2, self.qdot_radps2, self.rdot_radps2, self.vt_mps, self.alt_m)
        return all(map(math.isfinite, vals))


@dataclass(frozen=True)
class TrimResult:
    """Trimmed condition (surfaces per SURFACES; ganged aileron/elevator/rudder per seed eq. 4.18)."""

    vt_mps: float
    alt_m: float
    gamma_rad: float
    alpha_rad: float
    theta_rad: float
    throttle: float
    surface_rad: np.ndarray
    aileron_rad: float
    elevator_rad: float
    rudder_rad: float
    residual_accel: np.ndarray  # [udot, vdot, wdot] m/s^2 and [pdot, qdot, rdot] rad/s^2 after trim


# property names (validated against the catalog)
_READ = {
    "t": "simulation/sim-time-sec",
    "alpha": "aero/alpha-rad",
    "beta": "aero/beta-rad",
    "phi": "attitude/phi-rad",
    "theta": "attitude/theta-rad",
    "psi": "attitude/psi-rad",
    "p": "velocities/p-aero-rad_sec",
    "q": "velocities/q-aero-rad_sec",
    "r": "velocities/r-aero-rad_sec",
    "pb": "velocities/p-rad_sec",
    "qb": "velocities/q-rad_sec",
    "rb": "velocities/r-rad_sec",
    "pdot": "accelerations/pdot-rad_sec2",
    "qdot": "accelerations/qdot-rad_sec2",
    "rdot": "accelerations/rdot-rad_sec2",
    "udot": "accelerations/udot-ft_sec2",
    "vdot": "accelerations/vdot-ft_sec2",
    "wdot": "accelerations/wdot-ft_sec2",
    "vt": "velocities/vt-fps",
    "qbar": "aero/qbar-psf",
    "rho": "atmosphere/rho-slugs_ft3",
    "h": "position/h-sl-ft",
    "hagl": "position/h-agl-ft",
    "lat": "position/lat-geod-deg",
    "lon": "position/long-gc-deg",
    "thr": "fcs/throttle-pos-norm",
    "thr_cmd": "fcs/throttle-cmd-norm",
    "thrust": "propulsion/engine/thrust-lbs",
    "g": "accelerations/gravity-ft_sec2",
}
_FAULT_FLAGS = ("fail_stuck", "fail_zero", "fail_hardover")


def _surface_props(s: str) -> dict[str, str]:
    return {
        "cmd": f"fcs/{s}/cmd-rad",
        "bias": f"fcs/{s}/bias-rad",
        "eff": f"fcs/{s}/effectiveness",
        "min": f"fcs/{s}/min-rad",
        "max": f"fcs/{s}/max-rad",
        "rate": f"fcs/{s}/rate-limit-radps",
        "pos": f"fcs/{s}/pos-rad",
        "total": f"fcs/{s}/cmd-total-rad",
        "saturated": f"fcs/{s}/actuator/saturated",
        **{flag: f"fcs/{s}/actuator/malfunction/{flag}" for flag in _FAULT_FLAGS},
    }


def _import_jsbsim():
    try:
        import jsbsim
    except ImportError:  # pragma: no cover
        raise PlantError("the yf22 plant needs the 'jsbsim' package (pip install jsbsim==1.3.3)") from None
    return jsbsim


def _set_static_debug_level(jsbsim, level: int) -> None:
    """JSBSim's process-wide debug level, read by the FGFDMExec constructor (start-up banner)."""
    try:
        jsbsim.FGJSBBase().debug_lvl = int(level)
    except Exception:  # pragma: no cover - a binding without it: the banner stays, nothing else changes
        pass


def _flush_c_stdio() -> None:
    """Flush the C library's stdio buffers (JSBSim's ``std::cout`` writes through them)."""
    try:
        ctypes.CDLL(None).fflush(None)
    except (OSError, AttributeError, TypeError):  # pragma: no cover - no libc handle (e.g. Windows)
        pass


def _quiet_logger(jsbsim):
    """A JSBSim logger that drops every record (None when the binding has no logger API)."""
    base = getattr(jsbsim, "FGLogger", None)
    if base is None or not callable(getattr(jsbsim, "set_logger", None)):
        return None

    class _Quiet(base):
        def set_level(self, level):
            pass

        def file_location(self, filename, line):
            pass

        def message(self, message):
            pass

        def format(self, format):
            pass

        def flush(self):
            pass

    return _Quiet()


@contextlib.contextmanager
def _quiet_fd1():
    """Point file descriptor 1 at the null device (C and Python buffers flushed around it)."""
    try:
        fd = sys.__stdout__.fileno() if sys.__stdout__ is not None else 1
        saved = os.dup(fd)
    except (OSError, ValueError, AttributeError):
        yield
        return
    try:
        for stream in (sys.stdout, sys.__stdout__):
            try:
                if stream is not None:
                    stream.flush()
            except (OSError, ValueError):
                pass
        _flush_c_stdio()
        null = os.open(os.devnull, os.O_WRONLY)
        try:
            os.dup2(null, fd)
        finally:
            os.close(null)
        try:
            yield
        finally:
            _flush_c_stdio()  # what JSBSim left in the C buffer goes to the null device
            os.dup2(saved, fd)
    finally:
        os.close(saved)


@contextlib.contextmanager
def quiet_jsbsim(jsbsim=None):
    """Silence what JSBSim prints (e.g. its trim's "Sorry, udot doesn't appear to be trimmable").

    JSBSim 1.3.3 routes its console messages through a per-thread logger (``jsbsim.set_logger``; the
    Python binding's default ``DefaultLogger`` prints to stdout whatever the debug level): for the
    duration a logger that drops every record is installed in this thread, and the previous one is put
    back afterwards. A binding without that API writes to ``std::cout`` directly: then file descriptor
    1 itself is pointed at the null device for the duration (process-wide for that short time). Errors
    are raised as exceptions by this adapter, never printed, so nothing of ours is lost.
    """
    if jsbsim is None:
        jsbsim = _import_jsbsim()
    quiet = _quiet_logger(jsbsim)
    if quiet is None:
        with _quiet_fd1():
            yield
        return
    previous = jsbsim.get_logger()
    jsbsim.set_logger(quiet)
    try:
        yield
    finally:
        jsbsim.set_logger(previous)


class JSBSimPlant:
    """The YF-22 in JSBSim.

    Parameters
    ----------
    dt_s
        Frame time, set before the model is loaded (actuator lag and delay are fixed at load time).
        For ``dt_s`` other than :data:`~aftc_flight.airframe.xmlgen.DESIGN_DT_S` a private copy of the
        aircraft with the right delay frame count is generated in a temporary directory.
    data
        Aircraft numbers (default: the committed ``yf22_data.json``). Non-default data is always
        generated into a temporary directory.
    fdm
        Internal: an already loaded ``jsbsim.FGFDMExec`` (use :meth:`from_fdm`).
    debug_level
        JSBSim's debug level once the model is loaded (0: silent).
    verbose
        Print JSBSim's start-up banner and model-loading messages. Off by default: JSBSim's static
        debug level (``jsbsim.FGJSBBase().debug_lvl``) is set to 0 before the FDM is created, which is
        the only way to silence the banner (``set_debug_level`` comes too late); with ``verbose`` it is
        set to 1 (JSBSim's own default) instead. The level is process-wide in JSBSim.
    """

    def __init__(self, dt_s: float = DESIGN_DT_S, *, data: AirframeData | None = None, fdm=None,
                 debug_level: int = 0, verbose: bool = False):
        if not (isinstance(dt_s, (int, float)) and math.isfinite(dt_s) and 0 < dt_s <= 0.05):
            raise PlantError(f"dt_s must be in (0, 0.05] s, got {dt_s!r}")
        self.data = data if data is not None else load_airframe_data()
        self._tmp = None
        jsbsim = _import_jsbsim()
        self._jsbsim = jsbsim
        if fdm is None:
            if data is None and abs(dt_s - DESIGN_DT_S) < 1e-12:
                root = AIRCRAFT_DIR
            else:
                self._tmp = tempfile.TemporaryDirectory(prefix="aftc_yf22_")
                root = write_aircraft(self._tmp.name, self.data, dt_s)
            _set_static_debug_level(jsbsim, 1 if verbose else 0)
            # the aircraft directory is JSBSim's root too: nothing is read from jsbsim's own package data
            fdm = jsbsim.FGFDMExec(str(root))
            fdm.set_debug_level(max(int(debug_level), 1) if verbose else int(debug_level))
            fdm.set_aircraft_path(str(root))
            fdm.set_dt(float(dt_s))
            if not fdm.load_model(self.data.name):
                raise PlantError(f"JSBSim could not load aircraft {self.data.name!r} from {root}")
        self.fdm = fdm
        self.dt_s = float(fdm.get_delta_t())
        self._pm = fdm.get_property_manager()
        self._nodes = {}
        self._check_and_cache(list(_READ.values()) + list(PILOT_PROPS)
                              + [v for s in SURFACES for v in _surface_props(s).values()]
                              + ["propulsion/set-running", "simulation/do_simple_trim"])
        self._r = {k: self._nodes[v] for k, v in _READ.items()}
        self._s = [{k: self._nodes[v] for k, v in _surface_props(s).items()} for s in SURFACES]
        self.status = STATUS_OK
        self.status_text = ""
        self._initial = None
        self._origin = None

    @classmethod
    def from_fdm(cls, fdm, *, data: AirframeData | None = None) -> "JSBSimPlant":
        """Wrap a user's FGFDMExec that has already loaded this aircraft (plug-in use).

        The delay frame count was fixed when the user loaded the model: generate the aircraft for the
        user's dt with :func:`~aftc_flight.airframe.xmlgen.write_aircraft` before loading.
        """
        return cls(float(fdm.get_delta_t()), data=data, fdm=fdm)

    # ------------------------------------------------------------------ properties
    def _check_and_cache(self, names: Sequence[str]) -> None:
        missing = [n for n in names if not self._pm.hasNode(n)]
        if missing:
            raise PlantError(
                f"JSBSim model lacks {len(missing)} expected properties (first: {missing[0]!r}); "
                "is this the wvu_yf22 aircraft generated by aftc_flight.airframe.xmlgen?"
            )
        for n in names:
            self._nodes[n] = self._pm.get_node(n)

    def node(self, name: str):
        """Cached property node for ``name`` (checked against the catalog)."""
        if name not in self._nodes:
            self._check_and_cache([name])
        return self._nodes[name]

    def get(self, name: str) -> float:
        """Read any existing property (checked); for diagnostics, not for the step loop."""
        return self.node(name).get_double_value()

    def set(self, name: str, value: float) -> None:
        """Write an existing property (checked, finite values only)."""
        value = float(value)
        if not math.isfinite(value):
            raise PlantError(f"refusing to write non-finite value {value!r} to {name}")
        self.node(name).set_double_value(value)

    # ------------------------------------------------------------------ set-up
    def close(self) -> None:
        if self._tmp is not None:
            self._tmp.cleanup()
            self._tmp = None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def set_initial(self, *, vt_mps: float, altitude_m: float, heading_deg: float = 0.0,
                    gamma_deg: float = 0.0, lat_deg: float = 39.65, lon_deg: float = -79.92,
                    alpha_deg: float = 2.5, beta_deg: float = 0.0, phi_deg: float = 0.0,
                    pqr_dps: Sequence[float] = (0.0, 0.0, 0.0), throttle: float = 0.4,
                    surface_cmd_rad: Sequence[float] | None = None, terrain_m: float = 0.0) -> Truth:
        """Set the initial conditions and run JSBSim's IC (no trim). Returns the first snapshot.

        Every FCS state (actuator lag, delay buffer, spool lag) is reset and starts at its input:
        the surfaces at ``surface_cmd_rad`` (default zeros), the engine at ``throttle``; JSBSim's pilot
        commands are zeroed; fault properties and limits are left as they are.

        Default position: Morgantown, WV (WVU's flight-test area).
        """
        for name, v in (("vt_mps", vt_mps), ("altitude_m", altitude_m)):
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise PlantError(f"initial {name} must be a positive number, got {v!r}")
        if not 0.0 <= throttle <= 1.0:
            raise PlantError(f"initial throttle must be in [0, 1], got {throttle!r}")
        f = self.fdm
        f["ic/terrain-elevation-ft"] = terrain_m / FT
        f["ic/lat-geod-deg"] = lat_deg
        f["ic/long-gc-deg"] = lon_deg
        f["ic/h-sl-ft"] = altitude_m / FT
        # order matters: JSBSim can only set alpha/beta once the airspeed is non-zero
        f["ic/vt-fps"] = vt_mps / FT
        f["ic/alpha-deg"] = alpha_deg
        f["ic/beta-deg"] = beta_deg
        f["ic/phi-deg"] = phi_deg
        f["ic/psi-true-deg"] = heading_deg
        f["ic/gamma-deg"] = gamma_deg
        f["ic/p-rad_sec"] = math.radians(pqr_dps[0])
        f["ic/q-rad_sec"] = math.radians(pqr_dps[1])
        f["ic/r-rad_sec"] = math.radians(pqr_dps[2])
        # a reset without its own IC run (mode 2 = DONT_EXECUTE_RUN_IC) clears the lag and delay
        # states of every FCS component and zeroes the throttle; the first FCS pass of run_ic then
        # starts every actuator and the spool lag at its input
        # JSBSim's reset reloads every FCS <property value=...> default of the XML, i.e. the clip and
        # rate limits and the fault properties: keep the ones this adapter was given (set_limits,
        # set_fault, or any write through set()) by restoring them after the reset
        kept = self._surface_settings()
        f.reset_to_initial_conditions(2)
        self._restore_surface_settings(kept)
        self.set("fcs/throttle-cmd-norm", throttle)
        for prop in PILOT_PROPS:
            self.set(prop, 0.0)
        self.set_surface_commands(np.zeros(len(SURFACES)) if surface_cmd_rad is None else surface_cmd_rad)
        if not f.run_ic():
            raise PlantError("JSBSim rejected the initial conditions")
        self.set("propulsion/set-running", -1)
        self._settle_fcs()
        self.status, self.status_text = STATUS_OK, ""
        self._initial = (vt_mps, altitude_m, gamma_deg)
        self._origin = (self.get("position/lat-geod-deg"), self.get("position/long-gc-deg"),
                        self.get("position/h-sl-ft") * FT)
        return self.truth()

    _KEPT = ("min", "max", "rate", "bias", "eff") + _FAULT_FLAGS

    def _surface_settings(self) -> list[tuple[float, ...]]:
        """Clip/rate limits and fault properties of every surface (what a reset must not undo)."""
        return [tuple(sp[k].get_double_value() for k in self._KEPT) for sp in self._s]

    def _restore_surface_settings(self, kept: list[tuple[float, ...]]) -> None:
        for sp, vals in zip(self._s, kept):
            for k, v in zip(self._KEPT, vals):
                sp[k].set_double_value(v)

    def _settle_fcs(self, max_frames: int = 5000) -> None:
        """Bring every actuator, delay buffer and the spool lag to its current input without moving the
        aircraft: run frames with integration suspended (dt = 0 for the state; the FCS filters keep
        their load-time coefficients). JSBSim only re-initialises these states itself during a trim.
        """
        f = self.fdm
        targets = np.clip([sp["total"].get_double_value() for sp in self._s],
                          [sp["min"].get_double_value() for sp in self._s],
                          [sp["max"].get_double_value() for sp in self._s])
        thr = min(max(self._nodes["fcs/throttle-cmd-norm"].get_double_value(), 0.0), 1.0)
        f.suspend_integration()
        try:
            for _ in range(max_frames):
                f.run()
                pos = np.array([sp["pos"].get_double_value() for sp in self._s])
                if (np.max(np.abs(pos - targets)) < 1e-10
                        and abs(self._r["thr"].get_double_value() - thr) < 1e-10):
                    break
            for _ in range(delay_frames(self.data.actuator_delay_s, self.dt_s) + 2):
                f.run()  # flush the delay buffers with the settled values
        finally:
            f.resume_integration()

    def trim(self) -> TrimResult:
        """Full trim (JSBSim ``do_simple_trim = 1``) at the current initial conditions.

        JSBSim's own console output during the trim (its "Sorry, ... doesn't appear to be trimmable"
        lines on stdout) is silenced (:func:`quiet_jsbsim`); a failure is reported only by the
        exception below.

        After the trim the trimmed surface deflections are moved into the per-surface commands
        ``fcs/<s>/cmd-rad`` and JSBSim's normalised trim commands are zeroed, so the controller owns
        the surfaces. Raises :class:`TrimFailureError` with the condition and the residuals.
        """
        if self._initial is None:
            raise PlantError("call set_initial(...) before trim()")
        jsbsim = self._jsbsim
        for p in PILOT_PROPS:
            self.set(p, 0.0)
        kept = self._surface_settings()
        try:
            with quiet_jsbsim(jsbsim):  # JSBSim prints "Sorry, ... doesn't appear to be trimmable"
                self.fdm["simulation/do_simple_trim"] = 1
        except jsbsim.TrimFailureError:
            vt, h, gam = self._initial
            acc = self._residuals()
            raise TrimFailureError(
                f"JSBSim full trim failed at {vt:.1f} m/s, {h:.0f} m, gamma {gam:.1f} deg "
                f"(alpha {math.degrees(self.get('aero/alpha-rad')):.1f} deg, throttle "
                f"{self.get('fcs/throttle-cmd-norm'):.2f}; residual udot/wdot {acc[0]:.2f}/{acc[2]:.2f} m/s2, "
                f"qdot {acc[4]:.3f} rad/s2): outside the trimmable envelope?"
            ) from None
        self._restore_surface_settings(kept)  # the limits and faults the adapter was given stay
        acc = self._residuals()
        if not (np.all(np.abs(acc[:3]) < TRIM_TOL_MPS2) and np.all(np.abs(acc[3:]) < TRIM_TOL_RADPS2)):
            vt, h, gam = self._initial
            raise TrimFailureError(
                f"JSBSim full trim did not converge at {vt:.1f} m/s, {h:.0f} m, gamma {gam:.1f} deg "
                f"(alpha {math.degrees(self.get('aero/alpha-rad')):.1f} deg, throttle "
                f"{self.get('fcs/throttle-cmd-norm'):.2f}; residual udot/wdot {acc[0]:.2f}/{acc[2]:.2f} m/s2, "
                f"qdot {acc[4]:.3f} rad/s2): outside the trimmable envelope (about 25-65 m/s)?"
            )
        total = np.array([sp["total"].get_double_value() - sp["bias"].get_double_value() for sp in self._s])
        for p in PILOT_PROPS:
            self.set(p, 0.0)
        for sp, v in zip(self._s, total):
            sp["cmd"].set_double_value(float(v))
        pos = np.array([sp["pos"].get_double_value() for sp in self._s])
        ganged = SURFACE_TO_VARS[[0, 1, 3]] @ pos
        return TrimResult(
            vt_mps=self.get("velocities/vt-fps") * FT, alt_m=self.get("position/h-sl-ft") * FT,
            gamma_rad=self.get("flight-path/gamma-rad"), alpha_rad=self.get("aero/alpha-rad"),
            theta_rad=self.get("attitude/theta-rad"), throttle=self.get("fcs/throttle-cmd-norm"),
            surface_rad=pos, aileron_rad=float(ganged[0]), elevator_rad=float(ganged[1]),
            rudder_rad=float(ganged[2]), residual_accel=self._residuals(),
        )

    def _residuals(self) -> np.ndarray:
        r = self._r
        return np.array([r["udot"].get_double_value() * FT, r["vdot"].get_double_value() * FT,
                         r["wdot"].get_double_value() * FT, r["pdot"].get_double_value(),
                         r["qdot"].get_double_value(), r["rdot"].get_double_value()])

    # ------------------------------------------------------------------ commands and faults
    def _surface_index(self, surface: str) -> int:
        try:
            return SURFACES.index(surface)
        except ValueError:
            raise PlantError(f"unknown surface {surface!r}; known: {', '.join(SURFACES)}") from None

    def set_surface_commands(self, cmd_rad: Sequence[float] | Mapping[str, float]) -> None:
        """Write surface commands in rad: a vector in SURFACES order or a mapping surface -> rad."""
        if isinstance(cmd_rad, Mapping):
            for s, v in cmd_rad.items():
                self._write(self._s[self._surface_index(s)]["cmd"], v, f"command of {s}")
            return
        arr = np.asarray(cmd_rad, dtype=float)
        if arr.shape != (len(SURFACES),):
            raise PlantError(f"surface commands must have {len(SURFACES)} entries ({', '.join(SURFACES)}), got shape {arr.shape}")
        if getattr(self, "_cmd_set", None) is None:  # bound setters of the cached command nodes, built once
            self._cmd_set = tuple(sp["cmd"].set_double_value for sp in self._s)
        isfinite = math.isfinite
        for set_value, v in zip(self._cmd_set, arr.tolist()):  # what _write does, per surface in order
            if not isfinite(v):
                raise PlantError(f"surface command is not finite ({v!r})")
            set_value(v)

    def set_ganged_commands(self, aileron_rad: float, elevator_rad: float, rudder_rad: float,
                            base_rad: Sequence[float] | None = None) -> None:
        """Write the seed's ganged δa, δe, δr (eq. 4.18) on top of ``base_rad`` (default zeros)."""
        base = np.zeros(len(SURFACES)) if base_rad is None else np.asarray(base_rad, dtype=float)
        self.set_surface_commands(base + GANGED_TO_SURFACES @ np.array([aileron_rad, elevator_rad, rudder_rad]))

    def set_throttle(self, throttle: float) -> None:
        """Throttle command in [0, 1] (values outside are an error)."""
        if not (math.isfinite(throttle) and 0.0 <= throttle <= 1.0):
            raise PlantError(f"throttle must be in [0, 1], got {throttle!r}")
        self._nodes["fcs/throttle-cmd-norm"].set_double_value(float(throttle))

    @staticmethod
    def _write(node, value: float, what: str) -> None:
        value = float(value)
        if not math.isfinite(value):
            raise PlantError(f"{what} is not finite ({value!r})")
        node.set_double_value(value)

    def set_fault(self, surface: str, *, bias_rad: float | None = None, effectiveness: float | None = None,
                  stuck: bool | None = None, zero: bool | None = None, hardover: bool | None = None) -> None:
        """Set fault properties of one surface; arguments left as None are unchanged.

        ``bias_rad`` is added to the command before the actuator; ``effectiveness`` scales the
        aerodynamic effect of the surface position (loss of effectiveness, 1 = healthy); ``stuck``,
        ``zero`` (float to zero) and ``hardover`` are JSBSim's actuator malfunctions.
        """
        sp = self._s[self._surface_index(surface)]
        if bias_rad is not None:
            self._write(sp["bias"], bias_rad, f"bias of {surface}")
        if effectiveness is not None:
            if not (math.isfinite(effectiveness) and -1.0 <= effectiveness <= 2.0):
                raise PlantError(f"effectiveness of {surface} must be in [-1, 2], got {effectiveness!r}")
            sp["eff"].set_double_value(float(effectiveness))
        for flag, val in (("fail_stuck", stuck), ("fail_zero", zero), ("fail_hardover", hardover)):
            if val is not None:
                sp[flag].set_double_value(1.0 if val else 0.0)

    def clear_faults(self, surface: str | None = None) -> None:
        """Remove every fault of ``surface`` (or of all surfaces)."""
        for s in (SURFACES if surface is None else (surface,)):
            self.set_fault(s, bias_rad=0.0, effectiveness=1.0, stuck=False, zero=False, hardover=False)

    def set_limits(self, surface: str | None = None, *, limit_rad: float | None = None,
                   rate_limit_radps: float | None = None) -> None:
        """Symmetric clip limit and rate limit of one surface or all (e.g. ±90° for the paper runs)."""
        for s in (SURFACES if surface is None else (surface,)):
            sp = self._s[self._surface_index(s)]
            if limit_rad is not None:
                if not (math.isfinite(limit_rad) and 0 < limit_rad <= math.pi / 2 + 1e-9):
                    raise PlantError(f"clip limit of {s} must be in (0, 90] deg, got {math.degrees(limit_rad):.1f} deg")
                sp["min"].set_double_value(-float(limit_rad))
                sp["max"].set_double_value(float(limit_rad))
            if rate_limit_radps is not None:
                if not (math.isfinite(rate_limit_radps) and rate_limit_radps > 0):
                    raise PlantError(f"rate limit of {s} must be positive, got {rate_limit_radps!r}")
                sp["rate"].set_double_value(float(rate_limit_radps))

    def set_wind_ned(self, wind_ned_mps: Sequence[float]) -> None:
        """Steady wind (the direction the air moves to), NED, m/s."""
        n, e, d = (float(v) for v in wind_ned_mps)
        self.set("atmosphere/wind-north-fps", n / FT)
        self.set("atmosphere/wind-east-fps", e / FT)
        self.set("atmosphere/wind-down-fps", d / FT)

    def set_turbulence(self, level: str, seed: int | None = None) -> None:
        """JSBSim MIL-F-8785C (Dryden) turbulence: none | light | moderate | severe.

        ``seed`` (an integer >= 0) reseeds JSBSim's turbulence generator (``atmosphere/randomseed``)
        at the state :func:`turbulence_generator_seed` gives, so that every seed flies its own gust
        history and the same seed the same one; None keeps the generator as it is (JSBSim's own
        default is one fixed history).
        """
        if level not in TURBULENCE:
            raise PlantError(f"unknown turbulence level {level!r}; known: {', '.join(TURBULENCE)}")
        if seed is not None:
            try:
                state = turbulence_generator_seed(seed)
            except (TypeError, ValueError) as e:
                raise PlantError(str(e)) from None
            self.set("atmosphere/randomseed", float(state))
        kt, sev = TURBULENCE[level]
        self.set("atmosphere/turb-type", 3.0 if level != "none" else 0.0)
        self.set("atmosphere/turbulence/milspec/windspeed_at_20ft_AGL-fps", kt * 1852.0 / 3600.0 / FT)
        self.set("atmosphere/turbulence/milspec/severity", float(sev))

    # ------------------------------------------------------------------ stepping
    def step(self, surface_cmd_rad: Sequence[float] | Mapping[str, float] | None = None,
             throttle: float | None = None) -> Truth:
        """Write commands (optional), advance one frame, return the snapshot and update ``status``.

        A NaN/Inf state ends the run with ``status == 'diverged'``, ground contact of the CG with
        ``'crashed'``; stepping a stopped plant raises :class:`PlantError`.
        """
        if self.status != STATUS_OK:
            raise PlantError(f"the run has stopped ({self.status}: {self.status_text})")
        if surface_cmd_rad is not None:
            self.set_surface_commands(surface_cmd_rad)
        if throttle is not None:
            self.set_throttle(throttle)
        ok = self.fdm.run()
        truth = self.truth()
        if not ok or not truth.finite():
            self.status, self.status_text = STATUS_DIVERGED, f"non-finite state at t = {truth.t_s:.3f} s"
        elif truth.alt_agl_m <= 0.0:
            self.status, self.status_text = STATUS_CRASHED, f"ground contact at t = {truth.t_s:.3f} s"
        return truth

    def truth(self) -> Truth:
        """Frozen snapshot of the current JSBSim state (SI)."""
        if getattr(self, "_r_get", None) is None:  # bound getters of the cached nodes, built once
            self._r_get = (tuple(self._r), tuple(n.get_double_value for n in self._r.values()),
                           tuple(sp["pos"].get_double_value for sp in self._s),
                           tuple(sp["cmd"].get_double_value for sp in self._s))
        keys, getters, pos_get, cmd_get = self._r_get
        g = dict(zip(keys, [f() for f in getters]))
        alpha, beta = g["alpha"], g["beta"]
        if all(map(math.isfinite, (alpha, beta, g["phi"], g["theta"], g["psi"]))):
            chi, gamma, mu = wind_angles(alpha, beta, g["phi"], g["theta"], g["psi"])
        else:
            chi = gamma = mu = math.nan
        h_m = g["h"] * FT
        if self._origin is None:
            n_m = e_m = d_m = 0.0
        else:
            n_m, e_m, d_m = ned_from_origin(g["lat"], g["lon"], h_m, *self._origin)
        return Truth(
            t_s=g["t"], alpha_rad=alpha, beta_rad=beta, mu_rad=mu, gamma_rad=gamma, chi_rad=chi,
            phi_rad=g["phi"], theta_rad=g["theta"], psi_rad=g["psi"],
            p_radps=g["p"], q_radps=g["q"], r_radps=g["r"],
            pdot_radps2=g["pdot"], qdot_radps2=g["qdot"], rdot_radps2=g["rdot"],
            p_body_radps=g["pb"], q_body_radps=g["qb"], r_body_radps=g["rb"],
            vt_mps=g["vt"] * FT, qbar_pa=g["qbar"] * PSF, rho_kgpm3=g["rho"] * SLUG_FT3,
            alt_m=h_m, alt_agl_m=g["hagl"] * FT, lat_deg=g["lat"], lon_deg=g["lon"],
            n_m=n_m, e_m=e_m, d_m=d_m,
            surface_pos_rad=np.array([f() for f in pos_get]),
            surface_cmd_rad=np.array([f() for f in cmd_get]),
            throttle=g["thr"], throttle_cmd=g["thr_cmd"], thrust_n=g["thrust"] * LBF,
            gravity_mps2=g["g"] * FT,
        )

