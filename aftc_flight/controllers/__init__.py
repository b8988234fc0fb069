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
redistributed_pinv, weighted_pinv,         the allocation maths (pure functions)
priority_wls, reganged_redistribute
laws                                       module of pure NDI law functions (4.23)–(4.27), g_out, f_out
filters                                    lowpass2_coeffs, lag_coeffs, IIR, Delay, SyncFilter,
                                           ActuatorModel (4.30, with JSBSim's rate limit and order)
defaults                                   FlightGains, AdaptiveGains, FDISettings: the plant's gains,
                                           chosen once, with the reasoning
CONTROLLERS                                name -> class ("ndi", "active-ftc", "adaptive-ftc", "indi")

Every controller: ``reset(measured, trim_surf_rad, trim_throttle)``, then per step
``step(measured, command) -> ControlOutput(surf_cmd_rad (n,), throttle_cmd, diagnostics)``; the
active FTC also has ``pop_events()`` (detection, isolation, failure_declared, reconfiguration).
All share the outer loop (4.26)–(4.27) with feed-forward and the PI term, and the gains of
``defaults`` (chosen once for the plant, see its docstring).
"""

from .active_ftc import ActiveFTCController
from .adaptive import AdaptiveFTCController
from .allocation import (Allocator, AllocatorConfig, priority_wls, reganged_redistribute, redistributed_pinv,
                         weighted_pinv)
from .defaults import DEFAULT_ADAPTIVE, DEFAULT_FDI, DEFAULT_GAINS, AdaptiveGains, FDISettings, FlightGains
from .indi import INDIController
from .interface import ControlOutput, Controller, FlightCommand, Measured, OnboardModel
from .ndi import NDIController

CONTROLLERS = {
    "ndi": NDIController,
    "active-ftc": ActiveFTCController,
    "adaptive-ftc": AdaptiveFTCController,
    "indi": INDIController,
}

__all__ = [
    "ActiveFTCController", "AdaptiveFTCController", "Allocator", "AllocatorConfig", "CONTROLLERS",
    "ControlOutput", "Controller", "DEFAULT_ADAPTIVE", "DEFAULT_FDI", "DEFAULT_GAINS", "AdaptiveGains",
    "FDISettings", "FlightCommand", "FlightGains", "INDIController", "Measured", "NDIController",
    "OnboardModel", "priority_wls", "reganged_redistribute", "redistributed_pinv", "weighted_pinv",
]
