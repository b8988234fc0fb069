"""Say so while numba compiles the kernels: a first run on a machine is otherwise silent for a minute.

Numba compiles a kernel the first time it is called and keeps the machine code in its on-disk cache;
a later process loads it from there (no ``numba:compile`` event is broadcast for a cache hit). This
module listens to numba's ``numba:compile`` events (``numba.core.event``, numba's public event API):
at the first compilation it prints one line saying what is happening, and when the block ends it
prints how long the compilation took.
"""

from __future__ import annotations

import contextlib
import time
from typing import Callable, Iterator

__all__ = ["announce_compilation"]

START_TEXT = ("compiling the numba kernels (once per machine, and again after an update; about a minute "
              "on 2 cores; later runs load them from numba's cache)...")


@contextlib.contextmanager
def announce_compilation(write: Callable[[str], None]) -> Iterator[dict[str, float]]:
    """While the block runs, ``write`` one line at the first kernel compilation and one at the end.

    Yields a dict that holds ``compile_s``, the wall time spent compiling (outermost compilations
    only; nested callee compilations are inside them), 0 when everything came from the cache.
    """
    from numba.core import event

    stats = {"compile_s": 0.0}

    class _Listener(event.Listener):
        depth = 0
        t0 = 0.0
        announced = False

        def on_start(self, ev: event.Event) -> None:
            if self.depth == 0:
                if not self.announced:
                    self.announced = True
                    write(START_TEXT)
                self.t0 = time.perf_counter()
            self.depth += 1

        def on_end(self, ev: event.Event) -> None:
            self.depth -= 1
            if self.depth == 0:
                stats["compile_s"] += time.perf_counter() - self.t0

    listener = _Listener()
    event.register("numba:compile", listener)
    try:
        yield stats
    finally:
        event.unregister("numba:compile", listener)
        if stats["compile_s"] > 0.0:
            write(f"compiled the kernels in {stats['compile_s']:.0f} s (cached for the next runs)")
