r"""Compiled guidance plan: :func:`aftc_flight.flight.guidance.build_plan` without its per-step Python loop.

The reference evaluates the command profiles (vectorised), then runs the critically damped second-order
prefilter :math:`\omega_c^2/(s+\omega_c)^2` (zero-order-hold discretisation, ``guidance.prefilter``)
step by step in Python with ``z = Ad @ z + bd * x[k]``, and calls ``scipy.linalg.expm`` once per axis;
together ≈ 0.1 s of a run's set-up on this machine. :func:`build_plan_fast` gives the same
:class:`~aftc_flight.flight.guidance.GuidancePlan` (bit for bit) with one ``expm`` and the recursion in
numba.

The 2×2 product ``Ad @ z`` in numpy goes through BLAS ``dgemv``, whose rounding depends on the BLAS
kernel (with FMA: :math:`t_r = \mathrm{fma}(A_{r0}, z_0, A_{r1} z_1)`; without:
:math:`A_{r0} z_0 + A_{r1} z_1`). The kernel implements both; :func:`product_form` probes numpy's
product on 64 vectors at each call and picks the form that reproduces it exactly, and
:func:`build_plan_fast` falls back to the reference ``build_plan`` when neither does.
"""

from __future__ import annotations

import math
from fractions import Fraction

import numpy as np
from llvmlite import ir
from numba.core import types
from numba.extending import intrinsic, overload

from ..jit import kernel

FORM_FMA, FORM_PLAIN = 1, 2


def _fma(a: float, b: float, c: float) -> float:
    """a·b + c with one rounding (exact rational arithmetic, then one rounding to float: what
    ``llvm.fma.f64`` gives compiled, where this function is :func:`_fma_llvm`; ``math.fma`` is
    Python 3.13's). Non-finite operands: IEEE's a·b + c (the same NaN and infinities)."""
    if not (math.isfinite(a) and math.isfinite(b) and math.isfinite(c)):
        return a * b + c
    exact = Fraction(a) * Fraction(b) + Fraction(c)
    try:
        return float(exact)
    except OverflowError:
        return math.inf if exact > 0 else -math.inf


@intrinsic
def _fma_llvm(typingctx, a, b, c):
    """LLVM ``llvm.fma.f64``: a·b + c with one rounding (software fallback where the CPU has none)."""
    sig = types.float64(types.float64, types.float64, types.float64)

    def codegen(context, builder, signature, args):
        d = ir.DoubleType()
        fn = builder.module.declare_intrinsic("llvm.fma", [d], ir.FunctionType(d, [d, d, d]))
        return builder.call(fn, args)

    return sig, codegen


@overload(_fma, jit_options={"cache": True})
def _fma_compiled(a, b, c):
    return lambda a, b, c: _fma_llvm(a, b, c)


@kernel
def matvec2(form, a00, a01, a10, a11, z0, z1):
    """``A @ z`` for 2×2 ``A`` in one of the two BLAS rounding forms."""
    if form == FORM_FMA:
        return _fma(a00, z0, a01 * z1), _fma(a10, z0, a11 * z1)
    return a00 * z0 + a01 * z1, a10 * z0 + a11 * z1


@kernel
def prefilter_k(form, x, ad, bd, xc_out, xd_out):
    r"""``guidance.prefilter``: :math:`z_{k+1} = A_d z_k + b_d x_k`, :math:`z_0 = [x_0, 0]`, output
    :math:`z_k` (shaped command and its derivative; seed (4.24)'s feed-forward inputs)."""
    z0 = x[0]
    z1 = 0.0
    a00, a01, a10, a11 = ad[0, 0], ad[0, 1], ad[1, 0], ad[1, 1]
    b0, b1 = bd[0], bd[1]
    for k in range(x.shape[0]):
        xc_out[k] = z0
        xd_out[k] = z1
        t0, t1 = matvec2(form, a00, a01, a10, a11, z0, z1)
        z0 = t0 + b0 * x[k]
        z1 = t1 + b1 * x[k]


@kernel
def _probe_products(form, ad, zs, out):
    for i in range(zs.shape[0]):
        t0, t1 = matvec2(form, ad[0, 0], ad[0, 1], ad[1, 0], ad[1, 1], zs[i, 0], zs[i, 1])
        out[i, 0] = t0
        out[i, 1] = t1


def product_form(ad: np.ndarray) -> int | None:
    """The form (``FORM_FMA``/``FORM_PLAIN``) whose products equal numpy's ``ad @ z`` exactly on 64
    vectors spanning the magnitudes of a command profile, or None."""
    rng = np.random.default_rng(12345)
    zs = rng.standard_normal((64, 2)) * np.exp(rng.uniform(-8.0, 2.0, (64, 1)))
    ref = np.array([ad @ np.array([z[0], z[1]]) for z in zs])
    got = np.empty_like(ref)
    for form in (FORM_FMA, FORM_PLAIN):
        _probe_products(form, ad, zs, got)
        if np.array_equal(got, ref):
            return form
    return None


def build_plan_fast(profile, duration_s: float, dt_s: float, trim: dict[str, float]):
    """:func:`aftc_flight.flight.guidance.build_plan` (same arguments, same result bit for bit)."""
    from ..flight import guidance as G

    ad, bd = G.prefilter_matrices(dt_s)
    form = product_form(ad)
    if form is None:
        return G.build_plan(profile, duration_s, dt_s, trim)
    n = int(round(duration_s / dt_s)) + 1
    t = np.arange(n) * dt_s
    cols = []
    for sig in ("beta_deg", "alpha_deg", "mu_deg"):
        v = np.asarray(profile(sig, t, trim[sig]), dtype=float)
        cols.append(v * G.DEG)
    pilot = np.stack(cols, axis=1)
    vt = np.asarray(profile("vt_mps", t, trim["vt_mps"]), dtype=float)
    cmd = np.empty_like(pilot)
    dcmd = np.empty_like(pilot)
    xc, xd = np.empty(n), np.empty(n)
    for j in range(3):
        prefilter_k(form, np.ascontiguousarray(pilot[:, j]), ad, bd, xc, xd)
        cmd[:, j], dcmd[:, j] = xc, xd
    ddcmd = G.PREFILTER_RADPS ** 2 * (pilot - cmd) - 2.0 * G.PREFILTER_RADPS * dcmd
    return G.GuidancePlan(t, pilot, cmd, dcmd, vt, ddcmd)


__all__ = ["build_plan_fast", "prefilter_k", "product_form", "FORM_FMA", "FORM_PLAIN"]
