"""Numba's cache never serves stale code after an edit (aftc_flight.jit): a kernel that inlines a
function of another module is compiled again when that module changes, and is loaded from the cache
when nothing changed. Each step runs in a fresh interpreter, as a new ``aftc-flight`` process would."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap
from pathlib import Path

PROBE = textwrap.dedent("""
    import json, sys
    sys.path.insert(0, sys.argv[1])
    from mykernels.caller import twice_plus
    value = twice_plus(1.0)
    print(json.dumps({"value": value, "hits": sum(twice_plus.stats.cache_hits.values()),
                      "misses": sum(twice_plus.stats.cache_misses.values())}))
""")


def _package(root: Path, increment: float, scale: float = 2.0) -> None:
    pkg = root / "mykernels"
    pkg.mkdir(exist_ok=True)
    (pkg / "__init__.py").write_text("", encoding="utf-8")
    (pkg / "constants.py").write_text(f"SCALE = {scale!r}\n", encoding="utf-8")
    (pkg / "callee.py").write_text(textwrap.dedent(f"""
        from aftc_flight.jit import kernel

        @kernel
        def plus(x):
            return x + {increment!r}
    """), encoding="utf-8")
    (pkg / "caller.py").write_text(textwrap.dedent("""
        from aftc_flight.jit import kernel

        from .callee import plus
        from .constants import SCALE

        @kernel
        def twice_plus(x):
            return SCALE * plus(x)
    """), encoding="utf-8")


def _probe(root: Path) -> dict:
    env = {k: v for k, v in os.environ.items() if k != "NUMBA_CACHE_DIR"}
    env["NUMBA_DISABLE_JIT"] = "0"
    out = subprocess.run([sys.executable, "-c", PROBE, str(root)], env=env, capture_output=True, text=True,
                         timeout=300, check=True).stdout
    return json.loads(out.strip().splitlines()[-1])


def test_editing_an_inlined_module_recompiles_the_caller(tmp_path):
    _package(tmp_path, 1.0)
    first = _probe(tmp_path)
    assert first == {"value": 4.0, "hits": 0, "misses": 1}
    again = _probe(tmp_path)  # nothing changed: served from the cache
    assert again == {"value": 4.0, "hits": 1, "misses": 0}
    assert list((tmp_path / "mykernels" / "__pycache__").glob("caller.twice_plus-*.nbi"))
    _package(tmp_path, 10.0)  # edit the inlined callee only: caller.py is byte-identical
    edited = _probe(tmp_path)
    assert edited["value"] == 22.0 and edited["misses"] == 1  # plain numba would still say 4.0
    _package(tmp_path, 10.0, scale=3.0)  # a module-level constant the caller reads
    assert _probe(tmp_path)["value"] == 33.0
