"""Load what the first run of a process would otherwise load: the runner modules, the compiled kernels
(from numba's on-disk cache) and JSBSim's aircraft, by flying two steps of a shipped scenario.

Three ways in, all optional (a run that is not warmed loads the same things itself, once per process):

- the forkserver of a local cluster imports this module (:func:`aftc_flight.campaign.execute.start_forkserver`
  puts it last in the preload list and names what to warm in the environment variable :data:`WARM_ENV`):
  the worker processes forked from it start with everything loaded, and the forkserver does it while the
  campaign process is still loading and validating the scenarios;
- a ``dask worker`` of your own cluster: ``dask worker tcp://HOST:8786 --preload aftc_flight.campaign.warmup``
  (Dask calls :func:`dask_setup`; with :data:`WARM_ENV` unset it warms every YF-22 controller);
- :func:`warm_items` from Python.

Nothing here raises: warming is an optimisation, the real run reports any error.
"""

from __future__ import annotations

import json
import os
import re
import time
from typing import Any, Iterable, Sequence

__all__ = ["WARM_ENV", "WARM_SCENARIOS", "warm_items", "warm_spec", "guess_items", "dask_setup"]

#: environment variable naming what to warm: JSON list of [plant, controller, engine]
WARM_ENV = "AFTC_FLIGHT_CAMPAIGN_WARM"

#: the shipped scenario each plant is warmed with (its faults dropped, two steps flown)
WARM_SCENARIOS = {"yf22": "realistic/fault_free_120s", "lfc": "lfc/attack_step", "pemfc": "pemfc/valve_step_faults"}

_PLANT_RE = re.compile(r"^\s*plant:\s*['\"]?([A-Za-z0-9_-]+)", re.M)


def warm_spec(items: Iterable[tuple[str, str, str]]) -> str:
    """The value of :data:`WARM_ENV` for ``(plant, controller, engine)`` items."""
    return json.dumps([list(i) for i in items])


def _from_env() -> list[tuple[str, str, str]] | None:
    text = os.environ.get(WARM_ENV)
    if not text:
        return None
    try:
        return [(str(p), str(c), str(e)) for p, c, e in json.loads(text)]
    except (ValueError, TypeError):
        return []


def guess_items(paths: Sequence[str], controllers: Sequence[str] | None, engine: str) -> list[tuple[str, str, str]]:
    """What a campaign of these files will fly, guessed without loading them: each file's ``plant:`` line
    (files without one: the YF-22, whose base files name it), and ``controllers`` (or each plant's
    defaults). A wrong guess only costs the time of warming what is not flown."""
    from aftc_flight.plants import PLANTS

    plants: list[str] = []
    for path in paths:
        try:
            with open(path, encoding="utf-8") as f:
                text = f.read(65536)
        except OSError:
            continue
        m = _PLANT_RE.search(text)
        name = m.group(1) if m else "yf22"
        if name in PLANTS and name not in plants:
            plants.append(name)
    out = []
    for plant in plants:
        desc = PLANTS[plant]
        ctrls = [c for c in controllers if c in desc.controllers] if controllers else list(desc.default_controllers)
        out += [(plant, c, engine) for c in ctrls]
    return out


def warm_items(items: Iterable[tuple[str, str, str]]) -> float:
    """Fly two steps of the plant's warm-up scenario with each ``(plant, controller, engine)``, once per
    process (:func:`aftc_flight.campaign.runs.warm`); the seconds it took."""
    t0 = time.perf_counter()
    try:
        from aftc_flight.data import shipped_scenario
        from aftc_flight.scenario import load_scenario

        from .runs import warm

        by_plant: dict[tuple[str, str], list[str]] = {}
        for plant, ctrl, engine in items:
            by_plant.setdefault((plant, engine), []).append(ctrl)
        for (plant, engine), ctrls in by_plant.items():
            name = WARM_SCENARIOS.get(plant)
            if name is None:
                continue
            try:
                sc = load_scenario(shipped_scenario(name))
            except Exception:
                continue
            warm([sc], lambda _sc, c=tuple(ctrls): c, engine)
    except Exception:
        pass
    return time.perf_counter() - t0


def dask_setup(worker: Any = None) -> None:
    """Dask's preload hook (``dask worker ... --preload aftc_flight.campaign.warmup``)."""
    items = _from_env()
    if items is None:
        from aftc_flight.plants import PLANTS

        items = [("yf22", c, "auto") for c in PLANTS["yf22"].default_controllers]
    warm_items(items)


# imported with WARM_ENV set (the forkserver of a local cluster, see start_forkserver): warm now, before
# any worker is forked from this process
if os.environ.get(WARM_ENV):
    warm_items(_from_env() or [])
