"""What every flight controller sees and returns, and the onboard-model protocol it needs.

A controller only sees :class:`Measured` (the sensor model's output, never JSBSim internals) and a
:class:`FlightCommand` (the guidance output). It returns a :class:`ControlOutput`.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Mapping, Protocol

import numpy as np


@dataclass(frozen=True)
class Measured:
    """Measured aircraft state at one step (SI, rad).

    Attributes
    ----------
    t_s : float
    omega_radps : ndarray (3,)
        Gyro rates [p, q, r].
    omega_dot_radps2 : ndarray (3,)
        Angular accelerations [ṗ, q̇, ṙ] (ideal sensor or filtered gyro derivative).
    x_out_rad : ndarray (3,)
        Wind-axis angles [β, α, μ] (seed ordering).
    phi_rad, theta_rad, psi_rad, gamma_rad : float
    vt_mps, alt_m, qbar_pa : float
    surf_pos_rad : ndarray (n,)
        Surface position feedback (servo potentiometers); used by the fault analyzer to tell which
        surface of a ganged pair failed, never by the control laws.
    throttle : float
        Current throttle setting 0..1.
    omega_age_s : ndarray (3,)
        Age of the gyro samples [p, q, r] the controller received (s): 0 for this step's sample; the
        time since it was sent when a measurement link delivered an older one (a delayed or held
        sample; a real sensor bus stamps its samples). Zeros by default.
    """

    t_s: float
    omega_radps: np.ndarray
    omega_dot_radps2: np.ndarray
    x_out_rad: np.ndarray
    phi_rad: float
    theta_rad: float
    psi_rad: float
    gamma_rad: float
    vt_mps: float
    alt_m: float
    qbar_pa: float
    surf_pos_rad: np.ndarray
    throttle: float
    omega_age_s: np.ndarray = field(default_factory=lambda: np.zeros(3))

    @property
    def alpha_rad(self) -> float:
        return float(self.x_out_rad[1])

    @property
    def beta_rad(self) -> float:
        return float(self.x_out_rad[0])

    @property
    def mu_rad(self) -> float:
        return float(self.x_out_rad[2])


@dataclass(frozen=True)
class FlightCommand:
    """Guidance output for one step: [β, α, μ] commands with their time derivatives, and airspeed."""

    x_out_cmd_rad: np.ndarray
    x_out_cmd_dot_radps: np.ndarray
    vt_cmd_mps: float
    #: second derivative of the shaped command (for the inner-loop feed-forward); None = not known
    x_out_cmd_ddot_radps2: np.ndarray | None = None


@dataclass(frozen=True)
class ControlOutput:
    """Controller output: individual surface commands, throttle, and named diagnostics.

    ``diagnostics`` uses step-record names (docs/ARCHITECTURE.md) in record units where they exist
    (``p_cmd_dps``, ``fault_est_aileron_deg``, ``alarm_aileron``...).
    """

    surf_cmd_rad: np.ndarray
    throttle_cmd: float
    diagnostics: Mapping[str, float] = field(default_factory=dict)


class OnboardModel(Protocol):
    """The controller's model of the aircraft (the airframe part provides the implementation).

    ``inner(m)`` returns ``(f_in, B)``: the rate dynamics ṗ,q̇,ṙ = f_in + B u of seed eq. (4.22) with
    B the per-surface 3×n effectiveness (rad/s² per rad); ``outer_f(m)`` returns [f_β, f_α, f_μ] of
    eq. (4.25) in rad/s.
    """

    surfaces: tuple[str, ...]

    def inner(self, m: Measured, surf_pos_rad: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]: ...

    def outer_f(self, m: Measured) -> np.ndarray: ...


class Controller(Protocol):
    """One interface for ndi, active-ftc, adaptive-ftc and indi."""

    name: str
    #: names (without unit-bearing prefixes) of the diagnostics it emits
    diagnostic_names: tuple[str, ...]

    def reset(self, m: Measured, trim_surf_rad: np.ndarray, trim_throttle: float) -> None: ...

    def step(self, m: Measured, cmd: FlightCommand) -> ControlOutput: ...
