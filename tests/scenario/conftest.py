"""Shared helpers of the scenario tests: the broken corpus and the shipped scenarios."""

from __future__ import annotations

import re
from pathlib import Path

from aftc_flight.scenario import is_family_file

REPO = Path(__file__).resolve().parents[2]
BROKEN_DIR = REPO / "tests" / "broken_scenarios"
SCENARIOS_DIR = REPO / "scenarios"
_EXPECT = re.compile(r"^# expect: (?:(?P<file>\S+\.yaml):)?(?P<line>\d+): (?P<fragment>.+)$")


def broken_cases() -> list[tuple[Path, str | None, int, str]]:
    """``(path, expected_file_or_None, expected_line, fragment)`` from each file's first line."""
    out = []
    for path in sorted(BROKEN_DIR.glob("*.yaml")):
        m = _EXPECT.match(path.read_text(encoding="utf-8").splitlines()[0])
        assert m, f"{path.name}: first line must be '# expect: [FILE:]LINE: fragment'"
        out.append((path, m["file"], int(m["line"]), m["fragment"]))
    return out


def shipped_scenarios() -> list[Path]:
    """Every scenario file under scenarios/ except the partial bases in scenarios/base/ and the families."""
    return sorted(p for p in SCENARIOS_DIR.rglob("*.yaml")
                  if "base" not in p.relative_to(SCENARIOS_DIR).parts and not is_family_file(p))


def shipped_families() -> list[Path]:
    """Every scenario family file under scenarios/ (scenarios/families/)."""
    return sorted(p for p in SCENARIOS_DIR.rglob("*.yaml") if is_family_file(p))
