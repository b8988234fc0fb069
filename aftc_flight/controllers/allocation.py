r"""Control allocation: map a virtual control (angular-acceleration demand) onto the surfaces.

The inner NDI/INDI loops produce a virtual control :math:`\nu` (rad/s²); the allocator solves
:math:`B u = \nu` for the surface deflections :math:`u` with the effectiveness matrix :math:`B`
(3 × n, rad/s² per rad) of the onboard model, respecting position limits.

Two effector sets are used (see :class:`Allocator`):

* **ganged** (the seed's form, eq. (4.23)): three virtual channels δa, δe, δr with
  :math:`g_{in} = B T`, where :math:`T` (n × 3) maps channel deflections to the individual surfaces.
  With three channels the weighted pseudo-inverse is exactly :math:`g_{in}^{-1}`;
* **surfaces** (after a surface has been declared failed): the remaining individual surfaces, with
  the failed one held at its known (measured or stuck) position as an offset,
  :math:`B_{h} u_{h} \approx \nu - B_f u_f`. While every channel keeps a surface, the seed's ganged
  inversion on the surfaces left (:func:`~.alloc_kernel.reganged`), clipped and redistributed over
  the channels when one saturates (:func:`~.alloc_kernel.reganged_redistribute`: a rudder hardover at the stop leaves
  the other rudder at its opposite stop); when a channel has none left, the axis-prioritised
  bounded least squares of :func:`~.alloc_kernel.priority_wls`.

The solver is the redistributed weighted pseudo-inverse (Virnig & Bodden 1994; Bordignon 1996):
solve the unconstrained weighted minimum-norm problem, clip the surfaces that exceed a limit, freeze
them and re-solve for the remaining demand with the free ones, until none saturates. Not optimal in
general (a bounded least-squares solver can do better in the saturated corner), but cheap, exact when
nothing saturates, and never leaves a limit violated.

One implementation: the kernels of :mod:`.alloc_kernel`. :class:`Allocator` is their shell (its
parameters ``PA`` from the configuration, its state ``SA``: the surfaces declared failed, their held
positions and frozen commands); the NDI controllers run the same kernels on the same arrays inside
their step (an NDI controller's ``allocator.SA`` is a view of its state ``S``). A slow reference lives
in ``tests/naive_control.py``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .. import jit
from . import alloc_kernel as A


@dataclass(frozen=True)
class AllocatorConfig:
    """Static description of the effectors.

    Attributes
    ----------
    surfaces : tuple of str
        Surface names, the columns of the onboard model's B.
    ganging : ndarray (n, 3)
        Map from the seed's channels (δa, δe, δr) to surface deflections.
    u_min_rad, u_max_rad : ndarray (n,)
        Surface limits.
    w_inv : ndarray (n,)
        Inverse weights of the surfaces for the per-surface mode (0 = never used).
    axis_weights : ndarray (3,)
        Priority of roll, pitch, yaw in the per-surface mode (default 1, 1, 0.1: after a failure the
        aircraft keeps roll and pitch control first; yaw is left to its weathercock stability when
        only the rudder could give it).
    reg_rad2 : float
        λ of :func:`~.alloc_kernel.priority_wls`, (rad/s²)² per rad² (default 25: negligible against the ≈100 rad/s²
        per rad of roll authority, dominant against the few rad/s² of yaw the ailerons give).
    """

    surfaces: tuple[str, ...]
    ganging: np.ndarray
    u_min_rad: np.ndarray
    u_max_rad: np.ndarray
    w_inv: np.ndarray
    axis_weights: np.ndarray = field(default_factory=lambda: np.array([1.0, 1.0, 0.1]))
    reg_rad2: float = 25.0


def channel_limits(config: AllocatorConfig) -> np.ndarray:
    """Limit of each channel (rad): the tightest surface limit over the surfaces it drives, in channel
    units (|T_ij| per surface)."""
    t = np.asarray(config.ganging, dtype=float)
    lim = []
    with np.errstate(divide="ignore", invalid="ignore"):
        for j in range(3):
            col = np.abs(t[:, j])
            sel = col > 0
            lim.append(np.min(np.minimum(-np.asarray(config.u_min_rad)[sel], np.asarray(config.u_max_rad)[sel])
                              / col[sel]))
    return np.array(lim)


class Allocator:
    """Ganged allocation until a surface is declared failed, then per surface (module docstring).

    Parameters
    ----------
    config : AllocatorConfig
    engine : {"compiled", "python"}
        How the methods run the kernels: compiled, or their uncompiled twins (same source).

    Raises
    ------
    ValueError
        A ganging that is not n × 3, or a surface count other than the kernels' (6).
    """

    def __init__(self, config: AllocatorConfig, *, engine: str = "compiled") -> None:
        n = len(config.surfaces)
        t = np.asarray(config.ganging, dtype=float)
        if t.shape != (n, 3):
            raise ValueError(f"ganging must be {n}x3, got {t.shape}")
        if n != A.N_SURF:
            raise ValueError(f"the allocator needs {A.N_SURF} surfaces, got {n}")
        if engine not in ("compiled", "python"):
            raise ValueError(f"Allocator: engine must be 'compiled' or 'python', got {engine!r}")
        self.config = config
        self.engine = engine
        self._t = t
        self.PA = A.alloc_params(config, t, channel_limits(config))
        self.SA = np.zeros(A.N_SALLOC)

    def _k(self, fn):
        return fn if self.engine == "compiled" else jit.python(fn)

    @property
    def ganging(self) -> np.ndarray:
        """T (n × 3): channel deflections (δa, δe, δr) to surface deflections."""
        return self._t

    @property
    def channel_limits_rad(self) -> np.ndarray:
        return self.PA[A.PA_CHLIM:A.PA_CHLIM + 3].copy()

    @property
    def failed(self) -> dict[str, float | None]:
        """Failed surfaces and the position they are held at (None = use the measured position)."""
        sa = self.SA
        return {s: (float(sa[A.SA_FPOS + i]) if sa[A.SA_HASPOS + i] else None)
                for i, s in enumerate(self.config.surfaces) if sa[A.SA_FAILED + i]}

    @property
    def reconfigured(self) -> bool:
        """True once a surface is declared failed."""
        return bool(self._k(A.reconfigured)(self.SA))

    def _index(self, surface: str) -> int:
        try:
            return self.config.surfaces.index(surface)
        except ValueError:
            raise ValueError(f"unknown surface {surface!r}; known: {', '.join(self.config.surfaces)}") from None

    def declare_failed(self, surface: str, position_rad: float | None = None,
                       command_rad: float | None = None) -> None:
        """Remove a surface from the allocation; account for it at ``position_rad`` (or its measured one).

        ``command_rad``: the command it then keeps receiving (frozen). Without it the surface is
        commanded to the position it is accounted at, which is right for a stuck surface but feeds
        back on a surface that still responds with an offset (a declared bias: commanding it to its
        measured position walks it to the limit); the active FTC commands it to its trim deflection
        (or freezes the last command with re-admission off).
        """
        self._k(A.declare_failed)(self.SA, self._index(surface), position_rad is not None,
                                  0.0 if position_rad is None else float(position_rad), command_rad is not None,
                                  0.0 if command_rad is None else float(command_rad))

    def readmit(self, surface: str) -> None:
        """Take a declared surface back into the allocation (the inverse of :meth:`declare_failed`)."""
        self._k(A.readmit)(self.SA, self._index(surface))

    def reset(self) -> None:
        """Nothing declared failed, no frozen command."""
        self._k(A.alloc_reset)(self.SA)

    def ganged_virtual(self, b: np.ndarray, nu: np.ndarray) -> np.ndarray:
        r"""Channel deflections of the seed's 3×3 inversion :math:`v = g_{in}^{-1}\nu` (4.23), within the
        channel limits (redistributed when a channel saturates)."""
        v = np.zeros(3)
        self._k(A.ganged_virtual)(self.PA, np.ascontiguousarray(b, dtype=float), np.asarray(nu, dtype=float),
                                  np.zeros((3, 3)), False, v)
        return v

    def to_surfaces(self, v) -> np.ndarray:
        r"""Surface deflections :math:`\mathrm{clip}(T v)` of channel deflections ``v``, within the surface limits."""
        u = np.zeros(A.N_SURF)
        self._k(A.to_surfaces)(self.PA, np.asarray(v, dtype=float), u)
        return u

    def allocate(self, b: np.ndarray, nu: np.ndarray, surf_pos_rad: np.ndarray | None = None,
                 channel_offset: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        r"""Surface commands for the virtual control ``nu``.

        Parameters
        ----------
        b : ndarray (3, n)
            Surface effectiveness at the current state.
        nu : ndarray (3,)
            Angular-acceleration demand (rad/s²).
        surf_pos_rad : ndarray (n,), optional
            Measured surface positions (for failed surfaces held where they are; 0 when not given).
        channel_offset : ndarray (3,), optional
            Additive deflection in channel units added after allocation (the fault compensation
            :math:`-\hat f` of seed eq. (4.29), mapped through the ganging).

        Returns
        -------
        surf_cmd_rad : ndarray (n,)
        channel_rad : ndarray (3,)
            The allocated deflection expressed in the seed's channels (least-squares through the
            ganging), for the FDI and the records.
        """
        u = np.zeros(A.N_SURF)
        ch = np.zeros(3)
        pos = np.zeros(A.N_SURF) if surf_pos_rad is None else np.asarray(surf_pos_rad, dtype=float)
        off = np.zeros(3) if channel_offset is None else np.asarray(channel_offset, dtype=float)
        self._k(A.allocate)(self.PA, self.SA, np.ascontiguousarray(b, dtype=float), np.asarray(nu, dtype=float),
                            pos, off, u, ch)
        return u, ch
