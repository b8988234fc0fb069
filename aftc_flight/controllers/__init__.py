"""Flight controllers for the YF-22 (issue 4): NDI, active FTC, adaptive FTC, INDI, control allocation.

Public API
----------
Measured, FlightCommand, ControlOutput     per-step inputs/outputs of every controller (interface)
OnboardModel, Controller                   protocols: the onboard model (airframe part) and controllers
NDIController                              two-loop NDI, seed eqs. (4.22)–(4.27)
ActiveFTCController                        NDI + NNAS FDI (4.20) + compensation (4.29) + reallocation
AdaptiveFTCController                      RBF adaptive compensator, reconstruction of seed ref. [178]
INDIController                             incremental NDI inner loop (Sieberling et al. 2010)
Allocator, AllocatorConfig                 ganged (seed 3x3) allocation; after a declared failure, per-surface
                                           bounded axis-prioritised WLS with the failed surface as an offset
ndi_kernel, indi_kernel, adaptive_kernel,  the numba kernels of the controllers (their one implementation;
ftc_kernel, alloc_kernel, onboard_kernel   the classes above set them up and step them, compiled or with
                                           ``engine="python"`` uncompiled); ``layout`` their array layout
filters                                    lowpass2_coeffs, lag_coeffs, IIR, Delay, SyncFilter,
                                           ActuatorModel (4.30, with JSBSim's rate limit and order)
defaults                                   FlightGains, AdaptiveGains, FDISettings: the plant's gains,
                                           chosen once, with the reasoning
CONTROLLERS                                name -> class ("ndi", "active-ftc", "adaptive-ftc", "indi", and
                                           controllers other distributions declare: see below)

Every controller: ``reset(measured, trim_surf_rad, trim_throttle)``, then per step
``step(measured, command) -> ControlOutput(surf_cmd_rad (n,), throttle_cmd, diagnostics)``; the
active FTC also has ``pop_events()`` (detection, isolation, failure_declared, reconfiguration).
All share the outer loop (4.26)–(4.27) with feed-forward and the PI term, and the gains of
``defaults`` (chosen once for the plant, see its docstring).

A controller of one's own is a class with that interface and the constructor
``(model, alloc, dt_s)`` (the onboard model, the :class:`AllocatorConfig` of the surfaces and their
limits, the step), declared as an entry point of the group ``aftc_flight.controllers``
(:mod:`aftc_flight.plants`). ``CONTROLLERS`` lists it by name and imports it on first use. The
compiled loop flies it between its compiled halves (its ``step`` is Python; the kernels it calls, if
any, are compiled); ``RunMeta.extra["controller_engine"]`` says ``python``.
"""

from collections.abc import MutableMapping
from typing import Any, Iterator

from .active_ftc import ActiveFTCController
from .adaptive import AdaptiveFTCController
from .allocation import Allocator, AllocatorConfig
from .defaults import DEFAULT_ADAPTIVE, DEFAULT_FDI, DEFAULT_GAINS, AdaptiveGains, FDISettings, FlightGains
from .indi import INDIController
from .interface import ControlOutput, Controller, FlightCommand, Measured, OnboardModel
from .ndi import NDIController

class _Registry(MutableMapping):
    """name -> controller class: the built-ins, then the entry-point controllers (imported on first use).

    ``CONTROLLERS[name] = cls`` registers a class in this process (a notebook, a test) ahead of the
    entry points; ``del`` removes it again.
    """

    def __init__(self, builtin: dict[str, type]) -> None:
        self._builtin = builtin
        self._loaded: dict[str, Any] = {}

    def _entry_points(self) -> dict[str, Any]:
        from ..plants import controller_entry_points

        return controller_entry_points()

    def __getitem__(self, name: str) -> type:
        if name in self._builtin:
            return self._builtin[name]
        if name not in self._loaded:
            ep = self._entry_points().get(name)
            if ep is None:
                raise KeyError(name)
            try:
                self._loaded[name] = ep.load()
            except Exception as exc:  # the user's module: say which entry point failed and why
                raise ValueError(f"controller {name!r} (entry point {ep.value}) could not be loaded: "
                                 f"{type(exc).__name__}: {exc}") from None
        return self._loaded[name]

    def __setitem__(self, name: str, cls: type) -> None:
        self._builtin[name] = cls

    def __delitem__(self, name: str) -> None:
        del self._builtin[name]

    def __iter__(self) -> Iterator[str]:
        yield from self._builtin
        yield from (n for n in self._entry_points() if n not in self._builtin)

    def __len__(self) -> int:
        return sum(1 for _ in self)

    def __contains__(self, name: object) -> bool:
        return name in self._builtin or name in self._entry_points()


CONTROLLERS: MutableMapping[str, type] = _Registry({
    "ndi": NDIController,
    "active-ftc": ActiveFTCController,
    "adaptive-ftc": AdaptiveFTCController,
    "indi": INDIController,
})

__all__ = [
    "ActiveFTCController", "AdaptiveFTCController", "Allocator", "AllocatorConfig", "CONTROLLERS",
    "ControlOutput", "Controller", "DEFAULT_ADAPTIVE", "DEFAULT_FDI", "DEFAULT_GAINS", "AdaptiveGains",
    "FDISettings", "FlightCommand", "FlightGains", "INDIController", "Measured", "NDIController",
    "OnboardModel",
]
