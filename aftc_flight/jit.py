"""Numba compilation of the kernels, in one place: the decorator every kernel uses and a cache that is
never stale.

``kernel`` / ``kernel(**options)`` is ``numba.njit(cache=True, **options)``: every compiled function of
``aftc_flight`` and ``pemfc_lfc`` (and of a researcher's own package) is declared with it.

``python(f)`` is the same source, uncompiled: the kernel's own Python function, with every kernel it
calls (directly, or through a module it imported: ``fk.step(...)``) swapped for that kernel's
uncompiled twin, so nothing is compiled when it runs. This is the ``--engine python`` of one
implementation: for debugging, stepping through with a debugger, and coverage. (With
``NUMBA_DISABLE_JIT=1`` numba itself turns every kernel into plain Python for the whole process.)

Why a cache of our own making
-----------------------------
Numba's on-disk cache checks a compiled function against the source file *it* was defined in. A
kernel that calls (and so inlines) functions of other modules, or reads their module-level
constants, is compiled code of several files; after an edit of one of those other files numba still
serves the old machine code. Importing this module therefore puts three cache locators in front of
numba's own (``numba.core.caching.CacheImpl._locator_classes``, numba's extension point for where a
cache lives and when it is fresh). They place the cache where numba would (``NUMBA_CACHE_DIR``, the
source's ``__pycache__``, or the user-wide cache), and their freshness stamp is a SHA-256 of the
kernel's own file **and of every module of its package (or of aftc_flight) that it imports, directly or not**
(:func:`source_closure`). Any edit of any of them makes numba compile again; nothing has to be deleted
by hand. Functions of other packages (numba's own, numpy's) keep numba's locators.
"""

from __future__ import annotations

import ast
import functools
import hashlib
import os
import sys
import types
from pathlib import Path
from typing import Any, Callable

try:
    import numba
    from numba.core import caching
except ImportError as _exc:  # numba is a dependency; a broken install runs every kernel as Python
    numba = caching = None
    UNAVAILABLE: str | None = f"numba unavailable ({_exc})"
else:
    UNAVAILABLE = None

__all__ = ["kernel", "python", "is_kernel", "source_closure", "sources_stamp", "UNAVAILABLE"]

#: this package's directory: modules of other packages that import from it are followed into it
_FRAMEWORK = Path(__file__).resolve().parent


def _package_root(py_file: Path) -> Path | None:
    """The top-level package directory ``py_file`` belongs to (walking up while ``__init__.py``
    exists), or None for a file outside any package."""
    d = py_file.parent
    if not (d / "__init__.py").exists():
        return None
    while (d.parent / "__init__.py").exists():
        d = d.parent
    return d


def _module_file(root: Path, dotted: str) -> Path | None:
    """The file of module ``dotted`` (``pkg.sub.mod``) if it lies under ``root``'s parent."""
    parts = dotted.split(".")
    base = root.parent.joinpath(*parts)
    for cand in (base.with_suffix(".py"), base / "__init__.py"):
        if cand.is_file():
            return cand
    return None


def _imports(py_file: Path) -> frozenset[Path]:
    """Files of ``py_file``'s own package (and of aftc_flight) that it imports (absolute or relative, any
    depth); each file is parsed once per process and again only when its size or mtime changes."""
    root = _package_root(py_file)
    if root is None:
        return frozenset()
    st = py_file.stat()
    return _parse_imports(str(py_file), st.st_mtime_ns, st.st_size, str(root))


@functools.lru_cache(maxsize=None)
def _parse_imports(path: str, mtime_ns: int, size: int, root_dir: str) -> frozenset[Path]:
    py_file, root = Path(path), Path(root_dir)
    tree = ast.parse(py_file.read_text(encoding="utf-8"), filename=str(py_file))
    package = ".".join(py_file.relative_to(root.parent).with_suffix("").parts)
    if py_file.name != "__init__.py":
        package = package.rpartition(".")[0]
    out: set[Path] = set()
    for node in ast.walk(tree):
        names: list[str] = []
        if isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base_parts = package.split(".")
                base = ".".join(base_parts[: len(base_parts) - (node.level - 1)])
                mod = f"{base}.{node.module}" if node.module else base
            else:
                mod = node.module or ""
            names = [mod] + [f"{mod}.{a.name}" for a in node.names]  # `from pkg import module`
        for name in names:
            top = name.split(".")[0]
            if top == root.name:
                f = _module_file(root, name)
            elif top == _FRAMEWORK.name:  # a kernel of another package may inline aftc_flight's
                f = _module_file(_FRAMEWORK, name)
            else:
                continue
            if f is not None:
                out.add(f)
    return frozenset(out)


def source_closure(py_file: str | os.PathLike[str]) -> tuple[Path, ...]:
    """``py_file`` and every module of its package (and of ``aftc_flight``) that it imports, directly or
    through others (sorted)."""
    start = Path(py_file).resolve()
    seen: set[Path] = set()
    todo = [start]
    while todo:
        f = todo.pop()
        if f in seen:
            continue
        seen.add(f)
        todo.extend(_imports(f) - seen)
    return tuple(sorted(seen))


@functools.lru_cache(maxsize=None)
def _stamp(files_and_stats: tuple[tuple[str, int, int], ...]) -> str:
    h = hashlib.sha256()
    for path, _, _ in files_and_stats:
        h.update(path.encode())
        h.update(Path(path).read_bytes())
    return h.hexdigest()


def sources_stamp(py_file: str | os.PathLike[str]) -> str:
    """SHA-256 over the contents of :func:`source_closure` (re-hashed when a file's size or mtime changes)."""
    files = []
    for f in source_closure(py_file):
        st = f.stat()
        files.append((str(f), st.st_mtime_ns, st.st_size))
    return _stamp(tuple(files))


if caching is not None:
    class _ClosureStampMixin:
        """A numba cache locator whose freshness stamp covers the kernel's whole source closure; it only
        takes functions that live in a package (others fall through to numba's own locators)."""

        _py_file: str

        def get_source_stamp(self) -> Any:
            return sources_stamp(self._py_file)

        @classmethod
        def from_function(cls, py_func, py_file):  # noqa: D401 - numba's signature
            if _package_root(Path(py_file).resolve()) is None:
                return None
            return super().from_function(py_func, py_file)


    class ClosureUserProvidedLocator(_ClosureStampMixin, caching.UserProvidedCacheLocator):
        """``NUMBA_CACHE_DIR``, when set."""


    class ClosureInTreeLocator(_ClosureStampMixin, caching.InTreeCacheLocator):
        """The source's ``__pycache__`` when writable."""


    class ClosureUserWideLocator(_ClosureStampMixin, caching.UserWideCacheLocator):
        """The user-wide cache directory (an installed package in a read-only location)."""


    _LOCATORS = (ClosureUserProvidedLocator, ClosureInTreeLocator, ClosureUserWideLocator)


    def _install_locators() -> None:
        classes = caching.CacheImpl._locator_classes
        for cls in reversed(_LOCATORS):
            if cls not in classes:
                classes.insert(0, cls)


    _install_locators()


#: every dispatcher made by :func:`kernel`, by id (its Python function is ``.py_func``)
_KERNELS: dict[int, Any] = {}


def kernel(fn: Callable | None = None, **options: Any):
    """``numba.njit(cache=True, **options)`` with the package's cache locators (module docstring).

    Use as ``@kernel`` or ``@kernel(_nrt=False)``.
    """
    if fn is None:
        return lambda f: kernel(f, **options)
    if numba is None:  # (UNAVAILABLE says why; the runners then fly their Python engine)
        return fn
    disp = numba.njit(cache=True, **options)(fn)
    if hasattr(disp, "py_func"):  # (with NUMBA_DISABLE_JIT numba hands back the function itself)
        _KERNELS[id(disp)] = disp
    return disp


def is_kernel(obj: Any) -> bool:
    """Whether ``obj`` is a dispatcher made by :func:`kernel`."""
    return obj is not None and _KERNELS.get(id(obj)) is obj


#: uncompiled twins: by id of the dispatcher, and the twin globals of each module, by module name
_TWINS: dict[int, Callable] = {}
_TWIN_GLOBALS: dict[str, dict[str, Any]] = {}
_TWIN_MODULES: dict[str, types.ModuleType] = {}


def _twin_module(mod: types.ModuleType) -> types.ModuleType:
    """A stand-in for ``mod`` whose kernels are their twins (for ``from . import fk; fk.step()``)."""
    twin = _TWIN_MODULES.get(mod.__name__)
    if twin is None:
        twin = types.ModuleType(mod.__name__, mod.__doc__)
        _TWIN_MODULES[mod.__name__] = twin
        twin.__dict__.update(_twin_globals(mod.__name__))
    return twin


def _twin_globals(module_name: str) -> dict[str, Any]:
    """The globals of ``module_name`` with every kernel swapped for its twin (built once, shared by
    every twin function of the module, filled before any twin runs)."""
    g = _TWIN_GLOBALS.get(module_name)
    if g is not None:
        return g
    mod = sys.modules[module_name]
    g = dict(vars(mod))
    _TWIN_GLOBALS[module_name] = g
    for name, value in list(g.items()):
        if is_kernel(value):
            g[name] = python(value)
        elif isinstance(value, types.ModuleType) and any(is_kernel(v) for v in vars(value).values()):
            g[name] = _twin_module(value)
    return g


def python(fn: Any) -> Callable:
    """The uncompiled twin of the kernel ``fn`` (module docstring); a plain function is returned as is."""
    if not is_kernel(fn):
        return fn
    twin = _TWINS.get(id(fn))
    if twin is not None:
        return twin
    f = fn.py_func
    g = _twin_globals(f.__module__)
    twin = types.FunctionType(f.__code__, g, f.__name__, f.__defaults__, f.__closure__)
    twin.__qualname__, twin.__doc__, twin.__wrapped__ = f.__qualname__, f.__doc__, f
    twin.__kwdefaults__ = f.__kwdefaults__
    _TWINS[id(fn)] = twin
    # the module's twin globals may have been built before this kernel existed there (or hold the
    # dispatcher): point its name at the twin
    if g.get(f.__name__) is fn:
        g[f.__name__] = twin
    return twin
