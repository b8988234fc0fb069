"""``aftc_flight.jit.python``: the same kernel source, uncompiled, calls its callees uncompiled too."""

from __future__ import annotations

import importlib
import sys
import textwrap

import numpy as np
import pytest

from aftc_flight import jit


@pytest.fixture
def kernels(tmp_path, monkeypatch):
    pkg = tmp_path / "twinpkg"
    pkg.mkdir()
    (pkg / "__init__.py").write_text("", encoding="utf-8")
    (pkg / "low.py").write_text(textwrap.dedent("""
        import math
        from aftc_flight.jit import kernel

        @kernel
        def scaled(x, k):
            return k * math.tanh(x)

        @kernel
        def fill(out, v):
            for i in range(out.shape[0]):
                out[i] = scaled(v, i + 1.0)
    """), encoding="utf-8")
    (pkg / "high.py").write_text(textwrap.dedent("""
        import numpy as np
        from aftc_flight.jit import kernel

        from . import low
        from .low import scaled

        @kernel
        def combined(x):
            out = np.empty(3)
            low.fill(out, x)             # through the module
            return scaled(x, 2.0) + out.sum()   # imported by name
    """), encoding="utf-8")
    monkeypatch.syspath_prepend(str(tmp_path))
    high = importlib.import_module("twinpkg.high")
    yield high, sys.modules["twinpkg.low"]
    for name in ("twinpkg.high", "twinpkg.low", "twinpkg"):
        sys.modules.pop(name, None)


def test_python_twin_compiles_nothing_and_agrees(kernels):
    high, low = kernels
    twin = jit.python(high.combined)
    expected = 2 * np.tanh(0.3) + (1 + 2 + 3) * np.tanh(0.3)
    assert twin(0.3) == pytest.approx(expected, rel=1e-15)
    assert high.combined.signatures == [] and low.fill.signatures == [] and low.scaled.signatures == []
    assert high.combined(0.3) == pytest.approx(twin(0.3), rel=1e-12)  # the compiled kernel, same source
    assert high.combined.signatures != []


def test_python_of_a_plain_function_is_itself():
    def f(x):
        return x
    assert jit.python(f) is f and not jit.is_kernel(f)
