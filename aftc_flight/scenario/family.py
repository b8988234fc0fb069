"""Scenario families: one YAML file that expands deterministically into many validated scenarios.

A family file names a base scenario and how to vary it::

    family: aileron-bias-envelope          # members are aileron-bias-envelope-000, -001, ...
    base: ../realistic/aileron_bias_step.yaml   # a scenario file (relative to this file) or a mapping
    samples: 200                           # random draws per grid point (default 1)
    seed: 1                                # seed of the draws (default 0)
    vary:
      faults[0].shape.amplitude_deg: {uniform: [1, 25]}
      faults[0].shape.start_s: {uniform: [5, 30]}
      initial.airspeed_mps: {grid: [30, 40, 50, 60]}
      environment.turbulence: {choice: [none, light, moderate]}

Key paths
    address any key of the scenario document: mapping keys joined by ``.``, list items as ``[i]``
    (``commands.mu_deg[0].amplitude``). Every list item on the way must exist in the base; a missing
    mapping key is created (the scenario model then says whether it is a real key). A value is written
    into the scenario document as the user would write it, before validation, so a key in a unit
    (``amplitude_deg``, ``airspeed_kts``) is converted and checked by the scenario model; as with
    ``extends``, a key in one unit replaces the base's spelling of it in another (``airspeed_kts`` over
    ``airspeed_mps``). Two entries may not set the same key (in any spelling) or one inside the other.

Distributions (the value of each ``vary`` key)
    ``{grid: [a, b, ...]}``         every item, one after the other (members are the cartesian product
                                    of all grids, the first ``vary`` key varying slowest);
    ``{choice: [a, b, ...]}``       one item at random, equally likely or by ``weights: [w_a, w_b, ...]``;
    ``{uniform: [lo, hi]}``         a number in ``[lo, hi)``;
    ``{log_uniform: [lo, hi]}``     a number whose logarithm is uniform (``0 < lo``);
    ``{integer: [lo, hi]}``         an integer from ``lo`` to ``hi``, both included.

    An item of a grid or a choice is a value, a distribution (``{choice: [{uniform: [-25, -1]},
    {uniform: [1, 25]}]}``: a size of either sign), or a *case*: a mapping that sets several keys at
    once, its keys being paths below the varied key, its values values or distributions. Cases make one
    key depend on another: the size of a fault in the unit of its mode::

        faults[0]:
          grid:
            - {mode: bias, shape.amplitude_deg: {uniform: [1, 25]}}
            - {mode: loss_of_effectiveness, shape.amplitude: {uniform: [0.1, 1.0]}}
            - {mode: float, shape.amplitude: 0}

    A case's keys are merged into the base (``shape.type`` changes one key of the shape); to replace a
    whole mapping, name it in the case (``{shape: {type: ramp, ...}}``). A grid inside a grid's case
    multiplies that case; a grid cannot sit inside a choice (a choice is drawn at random).

Members
    ``grid points x samples`` of them, in order (grid point by grid point, its samples one after the
    other); ``samples`` is required when there is a random distribution and must be 1 when there is
    none. Member ``k`` is named ``<family>-<k>`` (zero-padded) and its draws come from
    ``numpy.random.default_rng([seed, grid point, sample])``, each draw from one ``random()`` double:
    the same file and seed give the same members on every platform, and more samples keep the draws of
    the first ones. Each member is validated by the scenario model; its problems are reported as
    ``file:LINE:COL: key: member NAME (its values): message`` at the family's line of the ``vary`` entry
    (or case key) that set the offending key, else where the base wrote it.

Top-level keys starting with ``x-`` are ignored (YAML anchors), as in a scenario file.
"""

from __future__ import annotations

import copy
import difflib
import hashlib
import itertools
import math
import os
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Iterator

import numpy as np
from pydantic import ValidationError

from .errors import ScenarioError, ScenarioIssue
from .loader import (EXTENSION_PREFIX, Loc, Located, _issues_from_validation, _locate, _merge, _quantity_key,
                     format_key, read_yaml, resolve)

__all__ = ["Family", "FamilyMember", "load_family", "is_family_file", "family_files", "member_yaml",
           "family_index", "DISTRIBUTIONS", "MAX_MEMBERS", "MAX_REPORTED", "RANDOM_DISTRIBUTIONS"]

Path_ = tuple[str | int, ...]

#: Distribution names of a ``vary`` entry.
DISTRIBUTIONS = ("grid", "choice", "uniform", "log_uniform", "integer")
#: The distributions that draw at random (a family with one of them needs ``samples``).
RANDOM_DISTRIBUTIONS = ("choice", "uniform", "log_uniform", "integer")
#: Most members a family may expand to (each is a validated scenario held in memory).
MAX_MEMBERS = 100_000
#: Most problem lines reported for the members of one family (then one line says how many more).
MAX_REPORTED = 20

_TOP_KEYS = ("family", "description", "base", "samples", "seed", "vary")
_NAME = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.-]*$")
_KEY = r"[A-Za-z0-9_][A-Za-z0-9_-]*"
_PATH = re.compile(rf"^{_KEY}(?:\.{_KEY}|\[\d+\])*$")
_TOKEN = re.compile(rf"\.?({_KEY})|\[(\d+)\]")
_NAME_MAX = 80  # the scenario model's name length


# ------------------------------------------------------------------------------------ parsed form


@dataclass(frozen=True)
class _Dist:
    """One parsed distribution: ``kind`` in DISTRIBUTIONS; ``items`` (grid/choice, as _Item) or ``bounds``."""

    kind: str
    loc: Loc
    key: str  # where it is written in the family file (``vary.faults[0].mode``), for messages
    items: tuple["_Item", ...] = ()
    weights: tuple[float, ...] | None = None
    bounds: tuple[float, float] = (0.0, 0.0)


@dataclass(frozen=True)
class _Set:
    """Write ``value`` (a plain value or a :class:`_Dist`) at ``rel`` below the varied key."""

    rel: Path_
    value: Any
    loc: Loc


@dataclass(frozen=True)
class _Item:
    """A grid or choice item: a value, a distribution (``dist``) or a case (``sets``)."""

    value: Any = None
    dist: _Dist | None = None
    sets: tuple[_Set, ...] | None = None


@dataclass(frozen=True)
class _Assign:
    """A resolved assignment: ``value`` (plain, or a random :class:`_Dist` still to draw) at ``path``."""

    path: Path_
    value: Any
    loc: Loc


class _Problems:
    """Issues gathered while reading a family file."""

    def __init__(self) -> None:
        self.issues: list[ScenarioIssue] = []

    def add(self, loc: Loc, key: str, message: str) -> None:
        self.issues.append(ScenarioIssue(loc.file, loc.line, loc.col, key, message))

    def raise_if_any(self) -> None:
        if self.issues:
            raise ScenarioError(self.issues)


# ------------------------------------------------------------------------------------- public API


@dataclass(frozen=True)
class FamilyMember:
    """One concrete scenario of a family.

    Attributes
    ----------
    index : int
        Position in the family (0-based).
    name : str
        ``<family>-<index>``, zero-padded to the width of the largest index; also ``scenario.name``.
    scenario : ScenarioBase
        The validated scenario model (SI inside), as :func:`~aftc_flight.scenario.load_scenario` returns it.
    params : dict
        Key path (``faults[0].shape.amplitude_deg``) -> the value the family set there, as written in
        the family (the user's unit), in ``vary`` order.
    document : dict
        The scenario mapping in the user's spellings, its base resolved (no ``extends``) and ``name``
        set: written as YAML it is an ordinary scenario file that loads to ``scenario``.
    family : str
        The family's name.
    """

    index: int
    name: str
    scenario: Any
    params: dict[str, Any]
    document: dict[str, Any]
    family: str
    _locs: dict[Path_, Loc] = field(repr=False, compare=False, default_factory=dict)
    _files: tuple[str, ...] = field(repr=False, compare=False, default=())

    def issue_at(self, loc: Path_, message: str, severity: str = "error") -> ScenarioIssue:
        """A :class:`ScenarioIssue` for the key at model path ``loc`` of this member (for checks made
        after validation, e.g. a plant runner's ``check_scenario``): at the family's line of the
        ``vary`` entry that set it, else where the base wrote it; the message names the member and its
        values."""
        located = Located(self.document, self._locs, list(self._files))
        found_loc, found = _locate(located, tuple(loc))
        key = format_key(found if found and len(found) == len(loc) else tuple(loc))
        return ScenarioIssue(found_loc.file, found_loc.line, found_loc.col, key,
                             f"{self.label()}: {message}", severity)

    def label(self) -> str:
        """``member NAME (key=value, ...)``: which member and which values, for messages."""
        vals = ", ".join(f"{k}={_short(v)}" for k, v in self.params.items())
        return f"member {self.name} ({vals})" if vals else f"member {self.name}"

    def warnings(self) -> list[ScenarioIssue]:
        """Where this member leaves what the plant data are valid for (``severity="warning"``), located
        as :meth:`issue_at` does; as :func:`~aftc_flight.scenario.scenario_warnings` for a file."""
        from .checks import _plant_warnings

        return [self.issue_at(loc, msg, severity="warning") for loc, msg in _plant_warnings(self.scenario)]


@dataclass(frozen=True)
class Family:
    """A validated scenario family (see the module docstring for the format).

    Attributes
    ----------
    name : str
        The ``family:`` name; members are ``<name>-<index>``.
    path : str
        The family file, as given.
    description : str
        The family's ``description`` (free text).
    seed : int
        Seed of the random draws.
    samples : int
        Random draws per grid point.
    grid_points : int
        Number of grid points (1 without a grid).
    vary_keys : tuple of str
        The ``vary`` key paths, in file order.
    files : tuple of str
        The family file and the scenario files its base reads (base file and its ``extends`` chain).
    """

    name: str
    path: str
    description: str
    seed: int
    samples: int
    grid_points: int
    vary_keys: tuple[str, ...]
    files: tuple[str, ...]
    _members: tuple[FamilyMember, ...] = field(repr=False, compare=False, default=())
    _vary_loc: Loc = field(repr=False, compare=False, default=Loc("", 1, 1))

    def members(self) -> list[FamilyMember]:
        """Every member, in index order (all validated when the family was loaded)."""
        return list(self._members)

    def check(self, check: Callable[[Any], list[tuple[tuple, str]]], severity: str = "error") -> list[ScenarioIssue]:
        """Run ``check(scenario) -> [(model path, message)]`` (e.g. a plant runner's ``check_scenario``)
        on every member: one issue per distinct problem, located and labelled as
        :meth:`FamilyMember.issue_at` does, naming the first member that has it and how many more do
        (at most :data:`MAX_REPORTED` lines, then one with the count of the rest)."""
        found: dict[tuple[str, int, int, str, str], list[str]] = {}
        for m in self._members:
            for loc, message in check(m.scenario):
                i = m.issue_at(tuple(loc), str(message), severity)
                raw = i.message[len(m.label()) + 2:]
                found.setdefault((i.file, i.line, i.col, i.key, raw), []).append(m.label())
        return _grouped(found, self.path, self._vary_loc, severity)

    def warnings(self) -> list[ScenarioIssue]:
        """Where members leave what the plant data are valid for (``severity="warning"``), grouped as
        :meth:`check` groups problems."""
        from .checks import _plant_warnings

        return self.check(_plant_warnings, severity="warning")

    def __len__(self) -> int:
        return len(self._members)

    @property
    def sha256(self) -> str:
        """SHA-256 of the family file and the base files it reads (in :attr:`files` order), hex."""
        h = hashlib.sha256()
        for f in self.files:
            h.update(Path(f).read_bytes())
        return h.hexdigest()


def is_family_file(path: str | os.PathLike[str]) -> bool:
    """True when ``path`` is a YAML file whose top-level mapping has a ``family:`` key (False for a
    scenario, a file that does not parse, or a missing file)."""
    try:
        return "family" in read_yaml(os.fspath(path)).data
    except ScenarioError:
        return False


def family_files(path: str | os.PathLike[str]) -> list[str]:
    """The scenario files a family's base reads (base file and its ``extends`` chain, base first; an
    inline base's ``extends`` chain); [] when the family file or its base does not load."""
    path = os.fspath(path)
    try:
        top = read_yaml(path)
        base = top.data.get("base")
        if isinstance(base, str):
            return resolve(_base_path(path, base)).files
        if isinstance(base, dict) and isinstance(base.get("extends"), str):
            return resolve(_base_path(path, base["extends"])).files
    except ScenarioError:
        pass
    return []


def load_family(path: str | os.PathLike[str]) -> Family:
    """Read, check and expand a family file; every member is validated by the scenario model.

    Raises
    ------
    ScenarioError
        With one ``file:LINE:COL: key: message`` line per problem: in the family file (unknown key,
        bad key path, unknown distribution, bad bounds, ...), in its base, or in a member (named, with
        its values; at most :data:`MAX_REPORTED` member lines, then one line with the count).
    """
    path = os.fspath(path)
    top = read_yaml(path)
    data = {k: v for k, v in top.data.items() if not (isinstance(k, str) and k.startswith(EXTENSION_PREFIX))}
    locs = top.locs
    problems = _Problems()
    here = Loc(path, 1, 1)

    meant = set()  # required keys an unknown key probably misspells: reported as the unknown key only
    for key in data:
        if key not in _TOP_KEYS:
            close = difflib.get_close_matches(str(key), _TOP_KEYS, n=1, cutoff=0.6)
            meant.update(close)
            problems.add(locs[(key,)], key, "unknown key" + (f" (did you mean {close[0]!r}?)" if close else "")
                         + f"; a family file has {', '.join(_TOP_KEYS)}")
    for key in ("family", "base", "vary"):
        if key not in data and key not in meant:
            problems.add(here, key, "required key is missing")

    name = data.get("family")
    if "family" in data:
        name = _check_name(name, locs[("family",)], problems)
    description = data.get("description", "")
    if not isinstance(description, str):
        problems.add(locs[("description",)], "description", f"expected text, got {_kind(description)} {description!r}")
    seed = _check_int(data, "seed", 0, 0, locs, problems)
    samples_given = "samples" in data
    samples = _check_int(data, "samples", 1, 1, locs, problems)

    base: Located | None = None
    if "base" in data:
        base = _read_base(path, data["base"], locs, problems)

    entries: list[tuple[Path_, _Dist, Loc, str]] = []
    vary = data.get("vary")
    if "vary" in data:
        vloc = locs[("vary",)]
        if not isinstance(vary, dict):
            problems.add(vloc, "vary", f"expected a mapping of key paths to distributions, got {_kind(vary)} {vary!r}")
        elif not vary:
            problems.add(vloc, "vary", "give at least one key path to vary")
        else:
            for key, spec in vary.items():
                kloc = locs[("vary", key)]
                kpath = _parse_path(key, kloc, f"vary.{key}", problems)
                if kpath is None:
                    continue
                if kpath[0] in ("name", "extends"):
                    why = ("the family names its members (<family>-<index>)" if kpath[0] == "name"
                           else "a member has its base resolved; vary the keys the base file sets")
                    problems.add(kloc, f"vary.{key}", f"cannot be varied: {why}")
                    continue
                dist = _parse_dist(spec, kloc, f"vary.{key}", ("vary", key), locs, problems, in_choice=False)
                if dist is not None:
                    entries.append((kpath, dist, kloc, key))
    problems.raise_if_any()
    assert base is not None and isinstance(name, str)

    _check_overlaps(entries, problems)
    _check_paths(entries, base.data, problems)
    has_random = any(_has_random(d) for _, d, _, _ in entries)
    if has_random and not samples_given:
        problems.add(here, "samples", "required key is missing: vary has a random distribution "
                                      f"({', '.join(RANDOM_DISTRIBUTIONS)}); say how many draws per grid point")
    if not has_random and samples > 1:
        problems.add(locs[("samples",)], "samples",
                     f"vary has only grids (no random draws): {samples} samples would repeat each member; "
                     "omit samples or use 1")
    problems.raise_if_any()

    points = [list(_expand_grid(path_, dist)) for path_, dist, _, _ in entries]
    n_points = math.prod(len(p) for p in points)
    total = n_points * samples
    if total > MAX_MEMBERS:
        problems.add(locs[("vary",)] if samples <= 1 or n_points > MAX_MEMBERS else locs[("samples",)],
                     "vary" if samples <= 1 or n_points > MAX_MEMBERS else "samples",
                     f"expands to {total:,} members ({n_points:,} grid points x {samples} samples); "
                     f"a family holds at most {MAX_MEMBERS:,}")
        problems.raise_if_any()
    width = len(str(max(total - 1, 0)))
    if len(name) + 1 + width > _NAME_MAX:
        problems.add(locs[("family",)], "family",
                     f"{name!r} is too long: member names <family>-<index> must fit in {_NAME_MAX} characters "
                     f"(at most {_NAME_MAX - 1 - width} here)")
        problems.raise_if_any()

    members: list[FamilyMember] = []
    failures: dict[tuple[str, int, int, str, str], list[str]] = {}
    name_loc = locs[("family",)]
    for p_index, point in enumerate(itertools.product(*points)):
        assigns = [a for part in point for a in part]
        for s in range(samples):
            index = p_index * samples + s
            rng = np.random.default_rng([seed, p_index, s])
            drawn = [_Assign(p, v, loc) for a in assigns for (p, v), loc in _draws(a.path, a.value, a.loc, rng)]
            member, issues = _build_member(name, index, width, base, drawn, name_loc, path)
            if member is not None:
                members.append(member)
                continue
            label, issues = issues
            for issue in issues:
                failures.setdefault((issue.file, issue.line, issue.col, issue.key, issue.message), []).append(label)
    if failures:
        raise ScenarioError(_grouped(failures, path, locs[("vary",)]))
    return Family(name=name, path=path, description=description if isinstance(description, str) else "",
                  seed=seed, samples=samples, grid_points=n_points, vary_keys=tuple(k for *_, k in entries),
                  files=(path,) + tuple(f for f in base.files if f != path), _members=tuple(members),
                  _vary_loc=locs[("vary",)])


def _grouped(found: dict[tuple[str, int, int, str, str], list[str]], path: str, vary_loc: Loc,
             severity: str = "error") -> list[ScenarioIssue]:
    """One issue per distinct problem (file, position, key, message), naming its first member and how
    many more have it; at most :data:`MAX_REPORTED`, then one line with the count of the rest."""
    out = []
    for (file, line, col, key, msg), labels in found.items():
        more = f" (and {len(labels) - 1} more member{'s' if len(labels) > 2 else ''})" if len(labels) > 1 else ""
        out.append(ScenarioIssue(file, line, col, key, f"{labels[0]}: {msg}{more}", severity))
    out.sort(key=lambda i: (i.file != path, i.line, i.col))
    if len(out) > MAX_REPORTED:
        rest = len(out) - MAX_REPORTED
        out = out[:MAX_REPORTED] + [ScenarioIssue(path, vary_loc.line, vary_loc.col, "vary",
                                                  f"and {rest} more problem{'s' if rest > 1 else ''} in members",
                                                  severity)]
    return out


# ------------------------------------------------------------------------------------ writing


def member_yaml(family: Family, member: FamilyMember, schema_dir: str | os.PathLike[str] | None = None,
                out_dir: str | os.PathLike[str] = ".") -> str:
    """The text of an ordinary scenario file for ``member``: a comment header naming the family, the
    member's index and the values the family set, then :attr:`FamilyMember.document` (the base
    resolved, so the file stands alone and loads to ``member.scenario``). With ``schema_dir``, the
    first line points editors at ``scenario.schema.json`` there (relative to ``out_dir``)."""
    import io

    from ruamel.yaml import YAML

    lines = []
    if schema_dir is not None:
        rel = os.path.relpath(os.path.join(os.fspath(schema_dir), "scenario.schema.json"), os.fspath(out_dir))
        lines.append(f"# yaml-language-server: $schema={Path(rel).as_posix()}")
    lines += [f"# Member {member.index} of {len(family)} of the scenario family {family.name} "
              f"({family.path}, seed {family.seed}),",
              "# written by `aftc-flight expand`: its base is resolved, so this file stands alone."]
    if member.params:
        lines.append("# Values set by the family:")
        lines += [f"#   {k}: {v}" for k, v in member.params.items()]
    yaml = YAML(typ="rt")
    yaml.default_flow_style = None  # leaf mappings and lists on one line, as scenarios are written
    yaml.width = 4096
    buf = io.StringIO()
    yaml.dump(member.document, buf)
    return "\n".join(lines) + "\n" + buf.getvalue()


def family_index(family: Family, files: dict[str, str] | None = None) -> dict[str, Any]:
    """What ``family.json`` holds: the family (name, path, sha256, seed, samples, grid points, vary keys)
    and each member's index, name, file (``files``: member name -> file name) and params."""
    return {
        "family": family.name,
        "description": family.description,
        "path": family.path,
        "sha256": family.sha256,
        "seed": family.seed,
        "samples": family.samples,
        "grid_points": family.grid_points,
        "count": len(family),
        "vary": list(family.vary_keys),
        "members": [{"index": m.index, "name": m.name, **({"file": files[m.name]} if files else {}),
                     "params": m.params} for m in family.members()],
    }


# ------------------------------------------------------------------------------------ reading


def _kind(value: Any) -> str:
    return type(value).__name__


def _short(value: Any) -> str:
    if isinstance(value, float):
        return f"{value:.6g}"
    return str(value)


def _is_number(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def _check_name(name: Any, loc: Loc, problems: _Problems) -> Any:
    if not isinstance(name, str):
        problems.add(loc, "family", f"expected text (the family's name), got {_kind(name)} {name!r}")
    elif not _NAME.match(name):
        problems.add(loc, "family", f"{name!r} may only contain letters, digits, '-', '_' and '.' "
                                    "(and start with a letter or digit)")
    return name


def _check_int(data: dict[str, Any], key: str, default: int, low: int, locs: dict[Path_, Loc],
               problems: _Problems) -> int:
    if key not in data:
        return default
    value = data[key]
    if not isinstance(value, int) or isinstance(value, bool):
        problems.add(locs[(key,)], key, f"expected an integer, got {_kind(value)} {value!r}")
        return default
    if value < low:
        problems.add(locs[(key,)], key, f"must be >= {low}, got {value!r}")
        return default
    return value


def _base_path(family_path: str, rel: str) -> str:
    return os.path.normpath(os.path.join(os.path.dirname(family_path), rel))


def _read_base(path: str, base: Any, locs: dict[Path_, Loc], problems: _Problems) -> Located | None:
    """The base scenario document with positions: a file (and its extends chain) or the inline mapping."""
    bloc = locs[("base",)]
    if isinstance(base, str):
        if not base.strip():
            problems.add(bloc, "base", "expected a scenario file path or a mapping, got ''")
            return None
        bpath = _base_path(path, base)
        if not os.path.isfile(bpath):
            problems.add(bloc, "base", f"base file {bpath!r} not found")
            return None
        if os.path.realpath(bpath) == os.path.realpath(path) or is_family_file(bpath):
            problems.add(bloc, "base", f"{bpath!r} is a family file; a family's base is a scenario")
            return None
        try:
            return resolve(bpath)
        except ScenarioError as exc:
            problems.issues.extend(exc.issues)
            return None
    if not isinstance(base, dict):
        problems.add(bloc, "base", f"expected a scenario file path or a mapping, got {_kind(base)} {base!r}")
        return None
    inline = Located(copy.deepcopy(base), {p[1:]: loc for p, loc in locs.items() if p[:1] == ("base",) and len(p) > 1},
                     [path])
    ext = inline.data.pop("extends", None)
    if ext is None and ("extends",) in inline.locs:
        problems.add(inline.locs[("extends",)], "base.extends", "expected a file path, got nothing")
        return None
    if ext is None:
        return inline
    eloc = inline.locs.pop(("extends",))
    if not isinstance(ext, str) or not ext.strip():
        problems.add(eloc, "base.extends", f"expected a file path, got {ext!r}")
        return None
    bpath = _base_path(path, ext)
    if not os.path.isfile(bpath):
        problems.add(eloc, "base.extends", f"base file {bpath!r} not found")
        return None
    try:
        return _merge(resolve(bpath), inline)
    except ScenarioError as exc:
        problems.issues.extend(exc.issues)
        return None


def _parse_path(text: Any, loc: Loc, key: str, problems: _Problems) -> Path_ | None:
    """``faults[0].shape.start_s`` -> ``("faults", 0, "shape", "start_s")``."""
    if not isinstance(text, str) or not _PATH.match(text):
        problems.add(loc, key, f"bad key path {text!r}: give mapping keys joined by '.' and list items as [i], "
                               "e.g. faults[0].shape.start_s")
        return None
    return tuple(m[1] if m[1] is not None else int(m[2]) for m in _TOKEN.finditer(text))


def _dist_word(value: Any) -> str | None:
    """The distribution a mapping names (``{uniform: ...}``), None for any other value."""
    if isinstance(value, dict):
        words = [k for k in value if k in DISTRIBUTIONS]
        if words:
            return words[0]
    return None


def _parse_dist(spec: Any, loc: Loc, key: str, fpath: Path_, locs: dict[Path_, Loc], problems: _Problems,
                in_choice: bool) -> _Dist | None:
    """Parse one distribution mapping written at ``fpath`` of the family file (``key`` for messages)."""
    want = "a distribution: {grid: [...]}, {choice: [...]}, {uniform: [lo, hi]}, {log_uniform: [lo, hi]} or {integer: [lo, hi]}"
    if not isinstance(spec, dict):
        problems.add(loc, key, f"expected {want}, got {_kind(spec)} {spec!r}; a fixed value belongs in the base")
        return None
    words = [k for k in spec if k in DISTRIBUTIONS]
    if not words:
        close = [difflib.get_close_matches(str(k), DISTRIBUTIONS, n=1, cutoff=0.6) for k in spec]
        hint = next((f" (did you mean {c[0]!r}?)" for c in close if c), "")
        names = ", ".join(repr(k) for k in spec) or "nothing"
        problems.add(loc, key, f"unknown distribution {names}{hint}; expected one of {', '.join(DISTRIBUTIONS)}")
        return None
    if len(words) > 1:
        problems.add(loc, key, f"give one distribution, got {', '.join(words)}")
        return None
    kind = words[0]
    ok = True
    for extra in spec:
        if extra == kind or (extra == "weights" and kind == "choice"):
            continue
        where = locs.get(fpath + (extra,), loc)
        problems.add(where, f"{key}.{extra}", f"unknown key next to {kind}"
                     + (" (weights go with choice)" if extra == "weights" else ""))
        ok = False
    if kind == "grid" and in_choice:
        problems.add(loc, key, "a grid cannot sit inside a choice (a choice is drawn at random); "
                               "use a choice here, or move the grid out")
        return None
    arg = spec[kind]
    aloc = locs.get(fpath + (kind,), loc)
    akey = f"{key}.{kind}"
    if kind in ("grid", "choice"):
        if not isinstance(arg, list) or not arg:
            problems.add(aloc, akey, f"expected a non-empty list of items, got {_kind(arg)} {arg!r}")
            return None
        items = []
        seen: list[Any] = []
        for i, item in enumerate(arg):
            iloc = locs.get(fpath + (kind, i), aloc)
            ikey = f"{akey}[{i}]"
            parsed = _parse_item(item, iloc, ikey, fpath + (kind, i), locs, problems,
                                 in_choice=in_choice or kind == "choice")
            if parsed is None:
                ok = False
                continue
            if parsed.dist is None and parsed.sets is None:
                if any(item == s and type(item) is type(s) for s in seen):
                    problems.add(iloc, ikey, f"{item!r} is listed twice" + ("; use weights to make it likelier"
                                                                           if kind == "choice" else ""))
                    ok = False
                seen.append(item)
            items.append(parsed)
        weights = None
        if "weights" in spec and kind == "choice":
            w = spec["weights"]
            wloc = locs.get(fpath + ("weights",), loc)
            if (not isinstance(w, list) or not all(_is_number(x) and math.isfinite(x) and x >= 0 for x in w)
                    or not any(x > 0 for x in w)):
                problems.add(wloc, f"{key}.weights", f"expected a list of finite numbers >= 0, not all 0, got {w!r}")
                ok = False
            elif len(w) != len(arg):
                problems.add(wloc, f"{key}.weights", f"gives {len(w)} weights for {len(arg)} choices")
                ok = False
            else:
                weights = tuple(float(x) for x in w)
        if not ok:
            return None
        return _Dist(kind, loc, key, items=tuple(items), weights=weights)
    # ranges
    if not (isinstance(arg, list) and len(arg) == 2 and all(_is_number(x) for x in arg)):
        problems.add(aloc, akey, f"expected [lo, hi] (two numbers), got {arg!r}")
        return None
    lo, hi = arg
    if not all(math.isfinite(x) for x in (lo, hi)):
        problems.add(aloc, akey, f"bounds must be finite numbers, got {arg!r}")
        return None
    if kind == "integer" and not all(isinstance(x, int) for x in (lo, hi)):
        problems.add(aloc, akey, f"integer bounds must be integers, got {arg!r}")
        return None
    if not lo < hi:
        problems.add(aloc, akey, f"lo must be below hi, got [{lo!r}, {hi!r}]; a fixed value belongs in the base")
        return None
    if kind == "log_uniform" and lo <= 0:
        problems.add(aloc, akey, f"log_uniform needs 0 < lo, got [{lo!r}, {hi!r}]")
        return None
    if not ok:
        return None
    return _Dist(kind, loc, key, bounds=(lo, hi))


def _parse_item(item: Any, loc: Loc, key: str, fpath: Path_, locs: dict[Path_, Loc], problems: _Problems,
                in_choice: bool) -> _Item | None:
    """A grid/choice item: a plain value, a distribution, or a case (a mapping of key paths to values)."""
    if _dist_word(item) is not None:
        dist = _parse_dist(item, loc, key, fpath, locs, problems, in_choice)
        return None if dist is None else _Item(dist=dist)
    if not isinstance(item, dict):
        return _Item(value=item)
    if not item:
        problems.add(loc, key, "an empty case sets nothing")
        return None
    sets = []
    ok = True
    for k, v in item.items():
        kloc = locs.get(fpath + (k,), loc)
        kkey = f"{key}.{k}"
        rel = _parse_path(k, kloc, kkey, problems)
        if rel is None:
            ok = False
            continue
        if _dist_word(v) is not None:
            dist = _parse_dist(v, kloc, kkey, fpath + (k,), locs, problems, in_choice)
            if dist is None:
                ok = False
                continue
            sets.append(_Set(rel, dist, kloc))
        else:
            sets.append(_Set(rel, v, kloc))
    if not ok:
        return None
    for i, a in enumerate(sets):  # one key (any spelling) set twice in one case, or one inside another
        for b in sets[:i]:
            if _clash(a.rel, b.rel):
                problems.add(a.loc, f"{key}.{format_key(a.rel)}",
                             f"sets {format_key(a.rel)}, which this case also sets as {format_key(b.rel)}")
                return None
    return _Item(sets=tuple(sets))


# ------------------------------------------------------------------------------------ checks


def _clash(a: Path_, b: Path_) -> bool:
    """True when ``a`` and ``b`` name the same key (in any unit spelling) or one lies inside the other."""
    n = min(len(a), len(b))
    if a[:n - 1] != b[:n - 1]:
        return False
    if len(a) == len(b):
        return _quantity_key(a[-1]) == _quantity_key(b[-1])
    return a[n - 1] == b[n - 1]


def _paths_set(path: Path_, dist: _Dist) -> Iterator[tuple[Path_, Loc]]:
    """Every full key path an entry may set (over all its items), with where it is written."""
    if not dist.items:
        yield path, dist.loc
        return
    for item in dist.items:
        if item.sets is None:
            if item.dist is not None:
                yield from _paths_set(path, item.dist)
            else:
                yield path, dist.loc
            continue
        for s in item.sets:
            if isinstance(s.value, _Dist):
                yield from ((p, s.loc) for p, _ in _paths_set(path + s.rel, s.value))
            else:
                yield path + s.rel, s.loc


def _check_overlaps(entries: list[tuple[Path_, _Dist, Loc, str]], problems: _Problems) -> None:
    """Two ``vary`` entries may not set the same key or one inside the other (which would win?)."""
    sets = [(key, loc, {p for p, _ in _paths_set(path, dist)}) for path, dist, loc, key in entries]
    for j, (kj, lj, pj) in enumerate(sets):
        for ki, li, pi in sets[:j]:
            both = next(((a, b) for a in sorted(pj, key=str) for b in sorted(pi, key=str) if _clash(a, b)), None)
            if both is not None:
                problems.add(lj, f"vary.{kj}", f"sets {format_key(both[0])}, which vary.{ki} (line {li.line}) also sets "
                                     f"as {format_key(both[1])}; vary each key in one entry")
                break
    problems.raise_if_any()


def _check_paths(entries: list[tuple[Path_, _Dist, Loc, str]], base: Any, problems: _Problems) -> None:
    """Every list item on a path must exist in the base, and nothing may index into a plain value."""
    done: set[Path_] = set()
    for path, dist, _, _ in entries:
        for full, loc in _paths_set(path, dist):
            if full in done:
                continue
            done.add(full)
            why = _path_problem(base, full)
            if why is not None:
                problems.add(loc, f"vary.{format_key(full)}", why)
    problems.raise_if_any()


def _path_problem(doc: Any, path: Path_) -> str | None:
    node = doc
    for i, p in enumerate(path):
        here = format_key(path[:i]) or "the scenario"
        if isinstance(p, int):
            if not isinstance(node, list):
                return (f"{here} is not a list in the base (it is {_kind(node)} {_clip(node)}); "
                        f"[{p}] addresses a list item")
            if p >= len(node):
                return (f"{here} has {len(node)} item{'s' if len(node) != 1 else ''} in the base; "
                        f"[{p}] does not exist (vary the items the base gives)")
            node = node[p]
        else:
            if node is None:  # a missing mapping on the way is created
                return None
            if not isinstance(node, dict):
                return f"{here} is {_kind(node)} {_clip(node)} in the base, not a mapping; it has no key {p!r}"
            node = node.get(p)
    return None


def _clip(value: Any) -> str:
    text = repr(value)
    return text if len(text) <= 40 else text[:37] + "..."


def _has_random(dist: _Dist) -> bool:
    if dist.kind in RANDOM_DISTRIBUTIONS:
        return True
    for item in dist.items:
        if item.dist is not None and _has_random(item.dist):
            return True
        if item.sets and any(isinstance(s.value, _Dist) and _has_random(s.value) for s in item.sets):
            return True
    return False


# ------------------------------------------------------------------------------------ expansion


def _expand_grid(path: Path_, dist: _Dist) -> Iterator[list[_Assign]]:
    """The grid points of one entry: each a list of assignments (random distributions left to draw)."""
    if dist.kind != "grid":
        yield [_Assign(path, dist, dist.loc)]
        return
    for item in dist.items:
        if item.dist is not None:
            yield from _expand_grid(path, item.dist)
        elif item.sets is None:
            yield [_Assign(path, item.value, dist.loc)]
        else:
            parts = []
            for s in item.sets:
                if isinstance(s.value, _Dist):
                    parts.append(list(_expand_grid(path + s.rel, s.value)))
                else:
                    parts.append([[_Assign(path + s.rel, s.value, s.loc)]])
            for combo in itertools.product(*parts):
                yield [a for part in combo for a in part]


def _draws(path: Path_, value: Any, loc: Loc, rng: np.random.Generator) -> Iterator[Any]:
    """``((path, value), loc)`` for each key one assignment sets: a plain value as it is, a random
    distribution drawn (a choice of a case sets each of the case's keys). Every draw takes one
    ``rng.random()`` double, so the values depend on the generator's stream of doubles only."""
    if not isinstance(value, _Dist):
        yield (path, value), loc
        return
    d = value
    if d.kind == "uniform":
        lo, hi = d.bounds
        yield (path, float(lo + (hi - lo) * rng.random())), loc
    elif d.kind == "log_uniform":
        lo, hi = d.bounds
        v = math.exp(math.log(lo) + (math.log(hi) - math.log(lo)) * rng.random())
        yield (path, float(min(max(v, lo), hi))), loc
    elif d.kind == "integer":
        lo, hi = int(d.bounds[0]), int(d.bounds[1])
        yield (path, lo + min(int(rng.random() * (hi - lo + 1)), hi - lo)), loc
    elif d.kind == "choice":
        u = rng.random()
        if d.weights is None:
            k = min(int(u * len(d.items)), len(d.items) - 1)
        else:
            cum = np.cumsum(d.weights)
            k = min(int(np.searchsorted(cum, u * cum[-1], side="right")), len(d.items) - 1)
        item = d.items[k]
        if item.dist is not None:
            yield from _draws(path, item.dist, loc, rng)
        elif item.sets is None:
            yield (path, item.value), loc
        else:
            for s in item.sets:
                yield from _draws(path + s.rel, s.value, s.loc, rng)
    else:  # a grid is expanded before drawing; _expand_grid never leaves one
        raise AssertionError(f"undrawn {d.kind}")


def _set(doc: Any, locs: dict[Path_, Loc], path: Path_, value: Any, loc: Loc) -> str | None:
    """Write ``value`` at ``path`` of ``doc`` (creating missing mappings), pointing ``locs`` at ``loc``;
    a key in another unit spelling of the same quantity is replaced. Returns why it cannot, or None."""
    why = _path_problem(doc, path)
    if why is not None:
        return why
    node = doc
    for i, p in enumerate(path[:-1]):
        nxt = node[p] if isinstance(p, int) else node.get(p)
        if nxt is None:
            nxt = {}
            node[p] = nxt
            locs.setdefault(path[:i + 1], loc)
        node = nxt
    last = path[-1]
    if isinstance(last, str):
        q = _quantity_key(last)
        others = [k for k in node if k != last and _quantity_key(k) == q]
        for other in others:
            _drop(locs, path[:-1] + (other,))
        if others:  # the new spelling takes the old one's place in the mapping
            items = [(last if k == others[0] else k, v) for k, v in node.items() if k == others[0] or k not in others]
            node.clear()
            node.update(items)
    node[last] = copy.deepcopy(value)
    _drop(locs, path)
    locs[path] = loc
    return None


def _drop(locs: dict[Path_, Loc], prefix: Path_) -> None:
    n = len(prefix)
    for p in [p for p in locs if p[:n] == prefix]:
        del locs[p]


def _build_member(family: str, index: int, width: int, base: Located, drawn: list[_Assign], name_loc: Loc,
                  path: str) -> tuple[FamilyMember | None, Any]:
    """Write the drawn values into a copy of the base and validate it: (member, None) or (None, (label, issues))."""
    from .model import SCENARIO_ADAPTER

    name = f"{family}-{index:0{width}d}"
    doc = copy.deepcopy(base.data)
    locs = dict(base.locs)
    params: dict[str, Any] = {}
    problems: list[ScenarioIssue] = []
    for a in drawn:
        params[format_key(a.path)] = a.value
        why = _set(doc, locs, a.path, a.value, a.loc)
        if why is not None:
            problems.append(ScenarioIssue(a.loc.file, a.loc.line, a.loc.col, format_key(a.path), why))
    claimed: set[Path_] = set()
    for a in drawn:  # a mapping or list holding a varied key points at the first such key of the family
        for k in range(1, len(a.path)):
            if a.path[:k] not in claimed:
                claimed.add(a.path[:k])
                locs[a.path[:k]] = a.loc
    doc = {"name": name, **{k: v for k, v in doc.items() if k != "name"}}
    locs[("name",)] = name_loc
    files = tuple(f for f in base.files if f != path) + (path,)
    label = FamilyMember(index, name, None, params, doc, family).label()
    if problems:
        return None, (label, problems)
    data = {k: v for k, v in doc.items() if not (isinstance(k, str) and k.startswith(EXTENSION_PREFIX))}
    try:
        scenario = SCENARIO_ADAPTER.validate_python(data)
    except ValidationError as exc:
        return None, (label, _issues_from_validation(Located(data, locs, list(files)), exc))
    return FamilyMember(index, name, scenario, params, data, family, locs, files), None


def family_json_schema() -> dict[str, Any]:
    """The JSON Schema (draft 2020-12) of a scenario family file (:mod:`aftc_flight.scenario.family`).

    It holds the scenario schema's definitions, so an inline ``base`` is checked as a scenario file is.
    What needs the base or the plant (a key path that the base does not have, a member that fails
    validation, a grid inside a choice, two entries setting one key) is the loader's.
    """
    from .schema import FAMILY_SCHEMA_ID, scenario_json_schema

    scen = scenario_json_schema()
    defs = copy.deepcopy(scen["$defs"])
    defs["Scenario"] = {"description": "a scenario mapping, as in a scenario file (extends relative to the family file)",
                        "anyOf": scen["anyOf"]}
    path = {"pattern": _PATH.pattern}

    def pair(item: dict[str, Any], what: str) -> dict[str, Any]:
        return {"type": "array", "prefixItems": [item, item], "items": False, "minItems": 2, "maxItems": 2,
                "description": what}

    def one(key: str, value: dict[str, Any], **extra: Any) -> dict[str, Any]:
        return {"type": "object", "properties": {key: value, **extra}, "required": [key],
                "additionalProperties": False}

    items = {"type": "array", "minItems": 1, "items": {"$ref": "#/$defs/FamilyItem"}}
    defs["FamilyDistribution"] = {
        "description": "how a key varies: " + ", ".join(DISTRIBUTIONS),
        "oneOf": [
            one("grid", {**items, "description": "every item in turn (members: the cartesian product of the grids)"}),
            one("choice", {**items, "description": "one item at random"},
                weights={"type": "array", "items": {"type": "number", "minimum": 0},
                         "description": "relative likelihood of each item (default: equal)"}),
            one("uniform", pair({"type": "number"}, "[lo, hi): uniform")),
            one("log_uniform", pair({"type": "number", "exclusiveMinimum": 0}, "[lo, hi): log-uniform, 0 < lo")),
            one("integer", pair({"type": "integer"}, "[lo, hi], both included")),
        ],
    }
    defs["FamilyCase"] = {
        "description": "a case: sets several keys at once (key paths below the varied key; values or distributions)",
        "type": "object", "minProperties": 1, "propertyNames": path,
        "not": {"anyOf": [{"required": [d]} for d in DISTRIBUTIONS]},
    }
    defs["FamilyItem"] = {
        "description": "a value, a distribution, or a case",
        "anyOf": [{"$ref": "#/$defs/FamilyDistribution"}, {"$ref": "#/$defs/FamilyCase"}, {"not": {"type": "object"}}],
    }
    return {
        "$schema": "https://json-schema.org/draft/2020-12/schema",
        "$id": FAMILY_SCHEMA_ID,
        "title": "aftc-flight scenario family",
        "description": "A base scenario and the keys to vary (grids and seeded distributions); expands into "
                       "validated scenarios <family>-<index>.",
        "type": "object",
        "properties": {
            "family": {"type": "string", "pattern": _NAME.pattern, "maxLength": _NAME_MAX,
                       "description": "the family's name; members are <family>-<index>"},
            "description": {"type": "string"},
            "base": {"description": "the base scenario: a file relative to this one, or a scenario mapping",
                     "anyOf": [{"type": "string", "minLength": 1}, {"$ref": "#/$defs/Scenario"}]},
            "samples": {"type": "integer", "minimum": 1, "default": 1,
                        "description": "random draws per grid point (required with a random distribution)"},
            "seed": {"type": "integer", "minimum": 0, "default": 0, "description": "seed of the draws"},
            "vary": {"type": "object", "minProperties": 1, "propertyNames": path,
                     "additionalProperties": {"$ref": "#/$defs/FamilyDistribution"},
                     "description": "key path of the scenario (a.b[0].c) -> distribution"},
        },
        "required": ["family", "base", "vary"],
        "patternProperties": {"^x-": {"description": "ignored: a place for YAML anchors"}},
        "additionalProperties": False,
        "$defs": defs,
    }
