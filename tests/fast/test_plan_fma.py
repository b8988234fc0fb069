"""The guidance plan's fused multiply-add (numpy's BLAS rounding, aftc_flight.fast.plan_kernel): the
compiled llvm.fma and the uncompiled exact-rational form are the same number, so the plan kernels run
uncompiled too (jit.python, NUMBA_DISABLE_JIT)."""

import math

import numpy as np

from aftc_flight import jit
from aftc_flight.fast import plan_kernel as P


def test_fma_compiled_equals_the_exact_rounding():
    rng = np.random.default_rng(0)
    x = np.concatenate([rng.standard_normal((3000, 3)), rng.standard_normal((500, 3)) * 1e150,
                        np.array([[1.0 + 2.0 ** -30, 1.0 - 2.0 ** -30, -1.0]])])
    py = jit.python(P.matvec2)
    for a, b, c in x:
        assert P.matvec2(P.FORM_FMA, a, b, c, a, b, c) == py(P.FORM_FMA, a, b, c, a, b, c)
    # the one rounding is visible: a*b + c rounded twice gives 0 here, the fused form -2^-60
    a, b = 1.0 + 2.0 ** -30, 1.0 - 2.0 ** -30
    assert a * b - 1.0 == 0.0 and P._fma(a, b, -1.0) == -(2.0 ** -60)
    assert math.isnan(P._fma(math.nan, 1.0, 0.0)) and P._fma(math.inf, 1.0, 0.0) == math.inf
