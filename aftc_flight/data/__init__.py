"""The data files that ship inside the package (wheel and checkout alike).

``AIRCRAFT_DIR``   JSBSim aircraft directory (``aircraft/wvu_yf22/``: XML, engines, ``yf22_data.json``)
``SCENARIOS_DIR``  the shipped scenarios (``paper/``, ``realistic/``, ``pemfc/``, ``lfc/``, ``base/``)
``SCHEMA_DIR``     the JSON Schemas of the scenario and results formats

In a checkout, the top-level ``aircraft``, ``scenarios`` and ``schema`` are links to these directories,
so the README's paths work there; from an installed wheel, :func:`shipped_scenario` finds a shipped
scenario by its name (``paper/aileron_triangle``).
"""

from __future__ import annotations

from pathlib import Path

__all__ = ["AIRCRAFT_DIR", "SCENARIOS_DIR", "SCHEMA_DIR", "shipped_scenario", "shipped_scenario_names"]

DATA_DIR = Path(__file__).resolve().parent
AIRCRAFT_DIR = DATA_DIR / "aircraft"
SCENARIOS_DIR = DATA_DIR / "scenarios"
SCHEMA_DIR = DATA_DIR / "schema"


def shipped_scenario_names() -> list[str]:
    """Names of the shipped runnable scenarios (``group/stem``; the ``base/`` files are not runnable)."""
    return sorted(p.relative_to(SCENARIOS_DIR).with_suffix("").as_posix()
                  for p in SCENARIOS_DIR.glob("*/*.yaml") if p.parent.name != "base")


def shipped_scenario(name: str) -> Path | None:
    """The shipped scenario file called ``name`` (``paper/aileron_triangle``, with or without ``.yaml``,
    optionally prefixed ``scenarios/``), or None."""
    stem = name[:-5] if name.endswith(".yaml") else name
    stem = stem.removeprefix("scenarios/")
    path = SCENARIOS_DIR / f"{stem}.yaml"
    if ".." in Path(stem).parts or not path.is_file():
        return None
    return path
