"""YAML loading with line numbers (ruamel.yaml), ``extends`` merging, and validation errors mapped to lines."""

from __future__ import annotations

import difflib
import functools
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from pydantic import ValidationError
from ruamel.yaml import YAML
from ruamel.yaml.comments import CommentedMap, CommentedSeq
from ruamel.yaml.error import MarkedYAMLError, YAMLError

from aftc_flight.plants import PLANTS

from ._base import KeyedError
from .errors import ScenarioError, ScenarioIssue
from .units import UNITS, split_unit

__all__ = ["Located", "read_yaml", "resolve", "load_scenario", "load_scenario_file", "scenario_warnings", "scenario_sha256",
           "format_key", "issue_at"]

Path_ = tuple[str | int, ...]


@dataclass(frozen=True)
class Loc:
    """Where a key (or list item) sits: file and 1-based line/column."""

    file: str
    line: int
    col: int


@dataclass
class Located:
    """A plain data tree and, for each path in it, where that key or item was written."""

    data: Any
    locs: dict[Path_, Loc]
    files: list[str]


#: Largest number of keys and items a scenario may expand to (YAML aliases can multiply a small file).
MAX_NODES = 50_000


def _plain(node: Any, path: Path_, file: str, locs: dict[Path_, Loc]) -> Any:
    """Convert a ruamel round-trip tree into plain dict/list/scalars, recording positions."""
    if isinstance(node, (CommentedMap, CommentedSeq)):
        loc = locs.get(path, Loc(file, 1, 1))
        if len(locs) > MAX_NODES:
            raise ScenarioError([ScenarioIssue(file, loc.line, loc.col, _format(path),
                                               f"expands to more than {MAX_NODES} keys and items (YAML aliases?)")])
        if len(path) > 64:
            raise ScenarioError([ScenarioIssue(file, loc.line, loc.col, _format(path[:3]) + "...",
                                               "nested more than 64 levels deep (a YAML alias that contains itself?)")])
    tag = getattr(getattr(node, "tag", None), "value", None)
    if tag is not None and isinstance(node, (CommentedMap, CommentedSeq)):
        raise ScenarioError([ScenarioIssue(file, *_node_pos(node), _format(path), f"YAML tag {tag!r} is not allowed")])
    if isinstance(node, CommentedMap):
        out: dict[str, Any] = {}
        for key, value in node.items():
            try:
                line, col = node.lc.key(key)
            except KeyError:  # a key brought in by a YAML merge (<<: *anchor): point at this mapping
                line, col = (node.lc.line or 0), (node.lc.col or 0)
            if not isinstance(key, str):
                raise ScenarioError(
                    [ScenarioIssue(file, line + 1, col + 1, _format(path + (str(key),)), "keys must be text")]
                )
            locs[path + (key,)] = Loc(file, line + 1, col + 1)
            out[key] = _plain(value, path + (key,), file, locs)
        return out
    if isinstance(node, CommentedSeq):
        items = []
        for i, value in enumerate(node):
            line, col = node.lc.item(i)
            locs[path + (i,)] = Loc(file, line + 1, col + 1)
            items.append(_plain(value, path + (i,), file, locs))
        return items
    if isinstance(node, bool) or node is None:
        return node
    if isinstance(node, int):
        return int(node)
    if isinstance(node, float):
        return float(node)
    if isinstance(node, str):
        return str(node)
    loc = locs.get(path, Loc(file, 1, 1))
    kind = type(node).__name__
    hint = "YAML tags are not allowed" if "Tagged" in kind else f"unsupported YAML value of type {kind}"
    raise ScenarioError([ScenarioIssue(file, loc.line, loc.col, _format(path), hint)])


def _node_pos(node: Any) -> tuple[int, int]:
    lc = getattr(node, "lc", None)
    if lc is None or lc.line is None:
        return 1, 1
    return lc.line + 1, lc.col + 1


def read_yaml(path: str) -> Located:
    """Parse one YAML file (no ``extends`` processing).

    Raises
    ------
    ScenarioError
        On a missing file, a syntax error, duplicate keys, tags, or a top level that is not a mapping.
    """
    try:
        text = Path(path).read_text(encoding="utf-8")
    except FileNotFoundError:
        raise ScenarioError([ScenarioIssue(path, 1, 1, "", "file not found")]) from None
    except (OSError, UnicodeDecodeError) as exc:
        raise ScenarioError([ScenarioIssue(path, 1, 1, "", f"cannot read: {exc}")]) from None
    yaml = YAML(typ="rt")
    yaml.allow_duplicate_keys = False
    try:
        tree = yaml.load(text)
    except MarkedYAMLError as exc:
        mark = exc.problem_mark or exc.context_mark
        line, col = (mark.line + 1, mark.column + 1) if mark is not None else (1, 1)
        problem = " ".join(str(exc.problem or exc.context or "invalid YAML").split())
        if "duplicate key" in problem or "found duplicate key" in str(exc):
            problem = "duplicate key" + (f" {exc.problem.split('key')[-1].strip()}" if exc.problem else "")
        raise ScenarioError([ScenarioIssue(path, line, col, "", f"YAML syntax error: {problem}")]) from None
    except YAMLError as exc:
        raise ScenarioError([ScenarioIssue(path, 1, 1, "", f"YAML error: {' '.join(str(exc).split())}")]) from None
    if tree is None:
        raise ScenarioError([ScenarioIssue(path, 1, 1, "", "file is empty; a scenario is a YAML mapping")])
    if not isinstance(tree, CommentedMap):
        raise ScenarioError([ScenarioIssue(path, 1, 1, "", "top level must be a mapping of keys to values")])
    locs: dict[Path_, Loc] = {}
    data = _plain(tree, (), path, locs)
    return Located(data, locs, [path])


def _quantity_key(key: Any) -> Any:
    """What a key names regardless of its unit spelling: ``airspeed_kts``, ``airspeed_mps`` -> ``airspeed``;
    ``amplitude``, ``amplitude_deg`` -> ``amplitude``; keys without a unit suffix name themselves."""
    return split_unit(key)[0] if isinstance(key, str) else key


def _merge(base: Located, child: Located) -> Located:
    """Mappings merge key by key, anything else (lists included) is replaced by the child's value.

    A child key replaces the base's spellings of the same quantity in other units (``airspeed_kts`` in
    the child over ``airspeed_mps`` in the base): what the child says wins, as for the same key. (Two
    spellings in one file stay an error, reported by validation.)
    """
    locs = dict(base.locs)

    def merge(b: Any, c: Any, path: Path_) -> Any:
        if isinstance(b, dict) and isinstance(c, dict):
            out = dict(b)
            for k, v in c.items():
                if k in b:
                    out[k] = merge(b[k], v, path + (k,))
                else:
                    q = _quantity_key(k)
                    for other in [o for o in b if o != k and o not in c and _quantity_key(o) == q]:
                        del out[other]  # the base's spelling in another unit: replaced by the child's
                        _drop(path + (other,))
                    out[k] = v
                    _take(path + (k,))
            return out
        _take(path)
        return c

    def _drop(prefix: Path_) -> None:
        n = len(prefix)
        for p in [p for p in locs if p[:n] == prefix]:
            del locs[p]

    def _take(prefix: Path_) -> None:
        n = len(prefix)
        for p in [p for p in locs if p[:n] == prefix]:
            del locs[p]
        for p, loc in child.locs.items():
            if p[:n] == prefix:
                locs[p] = loc

    data = merge(base.data, child.data, ())
    for p, loc in child.locs.items():  # child keys that merged into base mappings point at the child
        if p in locs and isinstance(_get(child.data, p), dict):
            locs[p] = loc
    return Located(data, locs, base.files + child.files)


def _get(data: Any, path: Path_) -> Any:
    for p in path:
        data = data[p]
    return data


def resolve(path: str, _chain: tuple[str, ...] = ()) -> Located:
    """Read ``path`` and everything it ``extends``, merged (the file itself wins); ``extends`` removed."""
    here = read_yaml(path)
    real = os.path.realpath(path)
    ext = here.data.pop("extends", None)
    if ext is None:
        if ("extends",) in here.locs:
            loc = here.locs[("extends",)]
            raise ScenarioError([ScenarioIssue(path, loc.line, loc.col, "extends", "expected a file path, got nothing")])
        return here
    loc = here.locs.pop(("extends",))
    if not isinstance(ext, str) or not ext.strip():
        raise ScenarioError([ScenarioIssue(path, loc.line, loc.col, "extends", f"expected a file path, got {ext!r}")])
    base_path = os.path.normpath(os.path.join(os.path.dirname(path), ext))
    if not os.path.isfile(base_path):
        raise ScenarioError([ScenarioIssue(path, loc.line, loc.col, "extends", f"base file {base_path!r} not found")])
    if os.path.realpath(base_path) in _chain + (real,):
        raise ScenarioError([ScenarioIssue(path, loc.line, loc.col, "extends", f"circular extends: {base_path!r} is already being extended")])
    base = resolve(base_path, _chain + (real,))
    return _merge(base, here)


def format_key(path: Path_) -> str:
    """``("faults", 0, "shape", "amplitude_deg")`` -> ``"faults[0].shape.amplitude_deg"``."""
    return _format(path)


def _format(path: Path_) -> str:
    out = ""
    for p in path:
        if isinstance(p, int):
            out += f"[{p}]"
        else:
            out += ("." if out else "") + str(p)
    return out


def _locate(located: Located, path: Path_) -> tuple[Loc, Path_]:
    """Best known position for ``path``: the key itself, its unit-suffixed spelling, or the closest parent."""
    locs = located.locs
    top = Loc(located.files[-1], 1, 1)
    p = tuple(path)
    while p:
        if p in locs:
            return locs[p], p
        parent, last = p[:-1], p[-1]
        if isinstance(last, str):
            for cand in locs:
                if (len(cand) == len(p) and cand[:-1] == parent and isinstance(cand[-1], str)
                        and last in (_si_name(cand[-1]), split_unit(cand[-1])[0])):
                    return locs[cand], cand
        p = parent
    return top, ()


def _si_name(key: str) -> str:
    stem, unit = split_unit(key)
    if unit is None:
        return key
    si = f"{stem}_{UNITS[unit].si_suffix}"
    return si if si != key else stem


@functools.lru_cache(maxsize=1)
def _known_keys() -> tuple[str, ...]:
    """Every key spelling the format knows (for "did you mean")."""
    from .schema import scenario_json_schema

    keys: set[str] = set()

    def walk(node: Any) -> None:
        if isinstance(node, dict):
            props = node.get("properties")
            if isinstance(props, dict):
                keys.update(props)
            for v in node.values():
                walk(v)
        elif isinstance(node, list):
            for v in node:
                walk(v)

    walk(scenario_json_schema())
    return tuple(sorted(keys))


def _message(err: dict[str, Any]) -> str:
    kind = err["type"]
    ctx = err.get("ctx") or {}
    value = err.get("input")
    if kind == "extra_forbidden":
        key = err["loc"][-1] if err["loc"] else ""
        close = difflib.get_close_matches(str(key), _known_keys(), n=1, cutoff=0.75)
        return "unknown key" + (f" (did you mean {close[0]!r}?)" if close else "")
    if kind == "missing":
        return "required key is missing"
    if kind in ("finite_number",):
        return f"must be a finite number, got {value!r}"
    if kind in ("float_type", "int_type", "float_parsing", "int_parsing"):
        want = "an integer" if kind.startswith("int") else "a number"
        return f"expected {want}, got {type(value).__name__} {value!r}"
    if kind == "int_from_float":
        return f"expected an integer, got {value!r}"
    if kind == "string_type":
        return f"expected text, got {type(value).__name__} {value!r}"
    if kind == "bool_type":
        return f"expected true or false, got {value!r}"
    if kind in ("dict_type", "model_type", "model_attributes_type"):
        return f"expected a mapping of keys to values, got {type(value).__name__} {value!r}"
    if kind == "list_type":
        return f"expected a list, got {type(value).__name__} {value!r}"
    if kind == "literal_error":
        return f"got {value!r}; expected one of {ctx.get('expected', '')}"
    if kind == "union_tag_invalid":
        return f"unknown type {ctx.get('tag')!r}; expected one of {ctx.get('expected_tags')}"
    if kind == "union_tag_not_found":
        return f"required key {ctx.get('discriminator', '')!s} is missing".replace("'", "")
    if kind in ("greater_than", "greater_than_equal", "less_than", "less_than_equal"):
        op = {"greater_than": ">", "greater_than_equal": ">=", "less_than": "<", "less_than_equal": "<="}[kind]
        bound = next(iter(ctx.values()))
        return f"must be {op} {bound}, got {value!r}"
    if kind == "string_pattern_mismatch":
        return f"{value!r} may only contain letters, digits, '-', '_' and '.' (and start with a letter or digit)"
    if kind in ("too_short", "too_long"):
        return err["msg"].replace("List", "list").replace("Value", "value")
    if kind == "value_error":
        exc = ctx.get("error")
        return getattr(exc, "message", None) or str(exc)
    return err["msg"]


def _issues_from_validation(located: Located, exc: ValidationError) -> list[ScenarioIssue]:
    issues: list[ScenarioIssue] = []
    seen: dict[tuple[str, int, int, str], list[dict[str, Any]]] = {}
    for err in _drop_shadowed_missing(exc.errors()):
        path = tuple(err["loc"])
        if path and path[0] in PLANTS:  # discriminator tag of the scenario union
            path = path[1:]
        top_tag_missing = err["type"] == "union_tag_not_found" and not path
        if top_tag_missing:
            path = ("plant",)
        if err["type"] == "union_tag_invalid" and not path:
            path = ("plant",)
            err = {**err, "type": "literal_error", "ctx": {"expected": ", ".join(PLANTS)},
                   "input": (err.get("ctx") or {}).get("tag")}
        path = tuple(p for p in path if not (isinstance(p, str) and p in _SHAPE_TAGS and _is_tag(located.data, path, p)))
        path = _strip_union_members(located.data, path)
        exc_obj = (err.get("ctx") or {}).get("error")
        if isinstance(exc_obj, KeyedError):
            path = path + exc_obj.subloc
        if err["type"] == "union_tag_not_found":
            if not top_tag_missing:
                path = path + ("type",)
            err = {**err, "type": "missing"}
        loc, found = _locate(located, path)
        if err["type"] == "missing" and found != path:
            key = _format(path)
        else:
            key = _format(found if found and len(found) == len(path) else path)
        if found and len(found) == len(path) and found != path and err["type"] != "value_error":
            err = {**err, "input": _get(located.data, found)}  # the value as the user wrote it
        where = (loc.file, loc.line, loc.col, key)
        if where in seen:  # several members of a union rejected the same value: one line
            seen[where].append(err)
            continue
        seen[where] = [err]
    for (file, line, col, key), errs in seen.items():
        issues.append(ScenarioIssue(file, line, col, key, _message(errs[0]) if len(errs) == 1 else _union_message(errs)))
    issues.sort(key=lambda i: (i.file != located.files[-1], i.line, i.col))
    return issues


_TYPE_WORDS = {"float_type": "a number", "float_parsing": "a number", "int_type": "an integer",
               "int_parsing": "an integer", "int_from_float": "an integer", "string_type": "text",
               "bool_type": "true or false", "list_type": "a list", "dict_type": "a mapping",
               "model_type": "a mapping", "model_attributes_type": "a mapping", "none_required": "nothing (null)"}


def _union_message(errs: list[dict[str, Any]]) -> str:
    """One message for a value that no member of a union accepted: ``got X; expected A or B``."""
    wants = []
    for e in errs:
        if e["type"] == "literal_error":
            wants.append(f"one of {(e.get('ctx') or {}).get('expected', '')}")
        elif e["type"] in _TYPE_WORDS:
            wants.append(_TYPE_WORDS[e["type"]])
        else:
            wants.append(_message(e))
    return f"got {errs[0].get('input')!r}; expected " + " or ".join(dict.fromkeys(wants))


def _strip_union_members(data: Any, path: Path_) -> Path_:
    """Drop the member names pydantic puts in a loc for a plain union (``float``, ``literal['trim']``)."""
    out: list[str | int] = []
    node = data
    for p in path:
        if isinstance(p, str) and not isinstance(node, dict):
            continue  # a scalar or a list has no keys: this is a union member's name
        if isinstance(p, str) and p not in node and ("[" in p or p in _UNION_WORDS):
            continue
        out.append(p)
        try:
            node = node[p]
        except (KeyError, IndexError, TypeError):
            node = None
    return tuple(out)


_UNION_WORDS = {"float", "int", "str", "bool", "none", "dict", "list", "tuple"}


def _drop_shadowed_missing(errors: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """A "missing" key next to an unknown key is usually a misspelling of it: report only the unknown key."""
    extra_parents = {tuple(e["loc"][:-1]) for e in errors if e["type"] == "extra_forbidden"}
    return [e for e in errors if not (e["type"] == "missing" and tuple(e["loc"][:-1]) in extra_parents)]


from .commands import SEGMENT_TYPES  # noqa: E402
from .shapes import SHAPE_TYPES  # noqa: E402

_SHAPE_TAGS = set(SHAPE_TYPES) | set(SEGMENT_TYPES)


def _is_tag(data: Any, loc: Path_, part: str) -> bool:
    """Whether ``part`` in a pydantic loc is a discriminated-union tag rather than a real key."""
    node = data
    for p in loc:
        if p == part:
            return isinstance(node, dict) and node.get("type") == part and part not in node
        try:
            node = node[p]
        except (KeyError, IndexError, TypeError):
            return False
    return False


#: Top-level keys with this prefix are ignored (a place for YAML anchors shared by several entries).
EXTENSION_PREFIX = "x-"


def load_scenario_file(path: str | os.PathLike[str]) -> Any:
    """Load, merge and validate a scenario file; see :func:`aftc_flight.scenario.load_scenario`."""
    from .model import SCENARIO_ADAPTER

    located = resolve(os.fspath(path))
    located.data = {k: v for k, v in located.data.items() if not k.startswith(EXTENSION_PREFIX)}
    try:
        return SCENARIO_ADAPTER.validate_python(located.data)
    except ValidationError as exc:
        raise ScenarioError(_issues_from_validation(located, exc)) from None


def issue_at(path: str | os.PathLike[str], loc: Path_, message: str, severity: str = "error") -> ScenarioIssue:
    """A :class:`ScenarioIssue` for the key at ``loc`` (model path, e.g. ``("faults", 0, "channel")``) of a file.

    For checks made after validation (e.g. a plant runner that does not support a fault mode) and for
    warnings (``severity="warning"``): the position is found the same way as for validation errors
    (unit spellings, closest parent).
    """
    located = resolve(os.fspath(path))
    found_loc, found = _locate(located, tuple(loc))
    key = _format(found if found and len(found) == len(loc) else tuple(loc))
    return ScenarioIssue(found_loc.file, found_loc.line, found_loc.col, key, message, severity)


def scenario_sha256(path: str | os.PathLike[str]) -> str:
    """SHA-256 of the scenario file and every file it extends (in extends order), hex."""
    import hashlib

    located = resolve(os.fspath(path))
    h = hashlib.sha256()
    for f in located.files:
        h.update(Path(f).read_bytes())
    return h.hexdigest()


def load_scenario(path: str | os.PathLike[str]) -> Any:
    """Load, merge (``extends``) and validate a scenario YAML file.

    Parameters
    ----------
    path : str or pathlib.Path
        The YAML file.

    Returns
    -------
    ScenarioBase
        A :class:`YF22Scenario`, :class:`PEMFCScenario` or :class:`LFCScenario`.

    Raises
    ------
    aftc_flight.scenario.errors.ScenarioError
        With one ``file:LINE:COL: key: message`` line per problem (``str(err)``).
    """
    return load_scenario_file(path)


def scenario_warnings(path: str | os.PathLike[str], scenario: Any = None) -> list[ScenarioIssue]:
    """Warnings for a scenario file that loads (``scenario``: the loaded model, loaded from ``path`` when
    omitted): ``ScenarioIssue`` with ``severity="warning"``, ``str()`` gives
    ``file:LINE:COL: key: warning: message``. They never stop a run; print them and carry on.

    Raises
    ------
    ScenarioError
        When ``scenario`` is omitted and the file does not load.
    """
    from .checks import _plant_warnings

    if scenario is None:
        scenario = load_scenario(path)
    return [issue_at(path, loc, msg, severity="warning") for loc, msg in _plant_warnings(scenario)]
