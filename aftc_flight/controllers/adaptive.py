r"""Adaptive neural FTC, the seed's comparison method [178], as reconstructed here.

Source: Q. Shen, B. Jiang, P. Shi, C.-C. Lim, "Novel neural networks-based fault tolerant control
scheme with fault alarm", IEEE Trans. Cybernetics 44(11):2190–2201, 2014 (seed ref. [178]; the seed
also credits Chen et al. [23] for it on p. 4.5). The paper itself was not reachable from this work;
what the seed says of it is: an ANN compensator adapted from the tracking error, no fault isolation,
"works based on the error in the actuation system and tries to damp the error without considering
the system performance". The law below is the standard structure of that family (RBF network,
Lyapunov-based weight law with σ-modification, adaptation switched on by a fault alarm on the tracking
error), applied to the inner loop of the same two-loop NDI:

.. math::
    e &= \omega - \omega_c,\\
    \hat d &= \hat W^T \phi(e),\quad \phi = [1, \exp(-(e_i - c_j)^2 / (2 s^2))]_j \text{ per axis},\\
    \nu &= \dot\omega_d - f_{in} - \hat d,\\
    \dot{\hat W} &= \Gamma\left(\phi(e)\, e - \sigma \hat W\right)\ \text{while the alarm is on},
    \ \text{else } \dot{\hat W} = -\Gamma\sigma\hat W.

With :math:`\dot e = -K e + d - \hat d` and :math:`V = \tfrac12 e^2 + \tfrac1{2\Gamma}\tilde W^2`
this gives :math:`\dot V \le -K e^2 + \sigma \tilde W \hat W`, i.e. uniformly ultimately bounded
errors. The alarm is raised when :math:`\|e\|` exceeds a threshold for a persistence time (the
"fault alarm" of the title). It has no notion of which actuator failed: that is the difference with
the active FTC. Integration is explicit Euler at the control rate. Weights are clipped to ±w_max.

One implementation: :func:`.adaptive_kernel.adaptive_step`; :class:`AdaptiveFTCController` is its shell
(set-up, ``step`` compiled or, ``engine="python"``, uncompiled).
"""

from __future__ import annotations

import numpy as np

from . import adaptive_kernel as ak
from .allocation import AllocatorConfig
from .defaults import DEFAULT_ADAPTIVE, DEFAULT_GAINS, AdaptiveGains, FlightGains
from .interface import ControlOutput, FlightCommand, Measured, OnboardModel
from .ndi import NDIController


class AdaptiveFTCController(NDIController):
    """Two-loop NDI plus the RBF adaptive compensator of ref. [178] (reconstruction).

    ``Pa``, ``Sa``: the adaptive kernel's parameters and state (:mod:`.adaptive_kernel`); :attr:`w` the
    weights, :attr:`alarm` the fault alarm."""

    name = "adaptive-ftc"

    def __init__(self, model: OnboardModel, alloc: AllocatorConfig, dt_s: float,
                 gains: FlightGains = DEFAULT_GAINS, adaptive: AdaptiveGains = DEFAULT_ADAPTIVE, *,
                 engine: str = "compiled") -> None:
        super().__init__(model, alloc, dt_s, gains, engine=engine)
        self.ad = adaptive
        self.centres = np.linspace(-adaptive.centre_span_radps, adaptive.centre_span_radps,
                                   adaptive.centres_per_axis)
        self.Pa, self.Sa = ak.adaptive_buffers(self)
        self.diagnostic_names = self.diagnostic_names + ("adaptive_alarm", "adaptive_comp_p",
                                                         "adaptive_comp_q", "adaptive_comp_r")

    @property
    def w(self) -> np.ndarray:
        """The weights Ŵ (3 × (1 + centres per axis))."""
        return ak.weights(self.Pa, self.Sa).copy()

    @property
    def alarm(self) -> bool:
        """The fault alarm on the tracking error (latches)."""
        return bool(self.Sa[ak.SA_ALARM])

    def reset(self, m: Measured, trim_surf_rad: np.ndarray, trim_throttle: float) -> None:
        super().reset(m, trim_surf_rad, trim_throttle)
        self.Pa, self.Sa = ak.adaptive_buffers(self)

    def step(self, m: Measured, cmd: FlightCommand) -> ControlOutput:
        """NDI with ν reduced by the RBF compensation d̂ (module docstring), through
        :func:`.adaptive_kernel.adaptive_step`."""
        meas, c = self._arrays(m, cmd)
        self.kernel(ak.adaptive_step)(self.P, self.S, self.Pa, self.Sa, meas, c, self.out)
        d_hat = ak.compensation(self.Pa, self.Sa).tolist()
        return self._output({"adaptive_alarm": float(self.Sa[ak.SA_ALARM]), "adaptive_comp_p": d_hat[0],
                             "adaptive_comp_q": d_hat[1], "adaptive_comp_r": d_hat[2]})
