"""Registry of plants: static descriptors (no heavy imports) and lazy access to each plant's runner.

Each plant's runner module exposes

``run(scenario, controller, *, seed, sinks=(), should_stop=lambda: False, progress=None,
engine="auto") -> RunResult``

where ``scenario`` is the validated :class:`aftc_flight.scenario` model, ``controller`` one of the
descriptor's controllers, ``sinks`` a sequence of :class:`aftc_flight.runtime.Sink`, ``should_stop`` is
polled at least every 0.1 s of simulated time (every step by the Python reference loops, every
0.1 s chunk by the compiled PEMFC/LFC kernels; Ctrl-C / SIGTERM handling lives in the CLI),
``progress(t_s)`` is called at most ~10 times per simulated second, and ``engine`` chooses the
compiled numba kernels (``"auto"``/``"compiled"``: where they cover the run) or the Python reference
(``"python"``); ``RunResult.engine`` says which flew. The runner never raises for a diverged or interrupted run: it
returns a :class:`RunResult` with the right status and everything gathered so far.

The descriptors below are read by the scenario schema (to validate channels, command signals and
controllers) and by ``aftc-flight list``. The owner of each plant keeps its descriptor true.

Controllers of one's own (YF-22): a distribution that declares an entry point in the group
:data:`CONTROLLER_ENTRY_POINTS` (``aftc_flight.controllers``), ``my-ndi = mypackage.module:MyController``,
adds ``my-ndi`` to the YF-22 controllers: scenarios, ``run``, ``compare``, ``campaign`` and the plug-in
accept it. The class is imported only when a run builds it (see :mod:`aftc_flight.controllers`); a
name of a built-in controller cannot be taken.
"""

from __future__ import annotations

import functools
import importlib
from dataclasses import dataclass, replace
from importlib.metadata import EntryPoint, entry_points
from types import ModuleType


@dataclass(frozen=True)
class PlantDescriptor:
    name: str
    title: str
    runner_module: str
    controllers: tuple[str, ...]
    default_controllers: tuple[str, ...]
    #: actuator channels that faults can be injected on (surfaces, valves, ...)
    actuator_channels: tuple[str, ...]
    #: sensor channels that sensor faults can be injected on
    sensor_channels: tuple[str, ...]
    #: command signals a scenario may profile, with their unit suffix
    command_signals: tuple[str, ...]
    default_dt_s: float
    needs: tuple[str, ...] = ()  # extra python packages the runner imports


PLANTS: dict[str, PlantDescriptor] = {
    "yf22": PlantDescriptor(
        name="yf22",
        title="WVU YF-22-class research UAV in JSBSim (aircraft/wvu_yf22)",
        runner_module="aftc_flight.flight.runner",
        controllers=("ndi", "adaptive-ftc", "indi", "active-ftc"),
        default_controllers=("ndi", "adaptive-ftc", "indi", "active-ftc"),
        actuator_channels=(
            # individual surfaces
            "aileron_left", "aileron_right", "stabilator_left", "stabilator_right", "rudder_left",
            "rudder_right",
            # ganged groups of the seed's 3-channel form: δa, δe, δr
            "aileron", "elevator", "rudder",
        ),
        sensor_channels=("p", "q", "r", "alpha", "beta", "phi", "theta", "psi", "vt"),
        command_signals=("alpha_deg", "beta_deg", "mu_deg", "vt_mps"),
        default_dt_s=1.0 / 120.0,
        needs=("jsbsim",),
    ),
    "pemfc": PlantDescriptor(
        name="pemfc",
        title="PEM fuel cell, 5-state anode/cathode pressure model (seed ch. 5)",
        runner_module="pemfc_lfc.pemfc_runner",
        controllers=("fbl", "active-ftc"),
        default_controllers=("fbl", "active-ftc"),
        actuator_channels=("u_h2", "u_o2"),
        sensor_channels=("p_h2", "p_o2"),
        command_signals=("i_load_a", "p_h2_ref_atm", "p_o2_ref_atm"),
        default_dt_s=1.0e-2,  # 100 Hz: Algorithm 1 counts 0.01 s; slowest PI pole 5 rad/s
    ),
    "lfc": PlantDescriptor(
        name="lfc",
        title="Two-area load-frequency control under false-data injection (seed ch. 6)",
        runner_module="pemfc_lfc.lfc_runner",
        controllers=("lqr", "resilient"),
        default_controllers=("lqr", "resilient"),
        actuator_channels=(),
        sensor_channels=tuple(f"x{i}" for i in range(1, 11)),
        command_signals=("load_area1_pu", "load_area2_pu"),
        default_dt_s=1.0e-2,
    ),
}


#: entry-point group of YF-22 controllers from other distributions (module docstring)
CONTROLLER_ENTRY_POINTS = "aftc_flight.controllers"


@functools.lru_cache(maxsize=1)
def controller_entry_points() -> dict[str, EntryPoint]:
    """The YF-22 controllers other installed distributions declare, by name (not imported), built-in
    names excluded."""
    builtin = set(PLANTS["yf22"].controllers)
    return {ep.name: ep for ep in entry_points(group=CONTROLLER_ENTRY_POINTS) if ep.name not in builtin}


PLANTS["yf22"] = replace(PLANTS["yf22"],
                         controllers=PLANTS["yf22"].controllers + tuple(sorted(controller_entry_points())))


def get_plant(name: str) -> PlantDescriptor:
    try:
        return PLANTS[name]
    except KeyError:
        raise KeyError(f"unknown plant {name!r}; known: {', '.join(PLANTS)}") from None


def load_runner(name: str) -> ModuleType:
    """Import the plant's runner module (imports JSBSim only for the flight plant)."""
    return importlib.import_module(get_plant(name).runner_module)
