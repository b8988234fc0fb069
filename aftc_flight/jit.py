"""Numba compilation of the kernels, in one place: the decorator every kernel uses and a cache that is
never stale.

``kernel`` / ``kernel(**options)`` is ``numba.njit(cache=True, **options)``: every compiled function of
``aftc_flight`` and ``pemfc_lfc`` (and of a researcher's own package) is declared with it.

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
from pathlib import Path
from typing import Any, Callable

import numba
from numba.core import caching

__all__ = ["kernel", "source_closure", "sources_stamp"]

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


def kernel(fn: Callable | None = None, **options: Any):
    """``numba.njit(cache=True, **options)`` with the package's cache locators (module docstring).

    Use as ``@kernel`` or ``@kernel(_nrt=False)``.
    """
    if fn is None:
        return lambda f: numba.njit(cache=True, **options)(f)
    return numba.njit(cache=True, **options)(fn)
