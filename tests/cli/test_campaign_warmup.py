"""Workers reuse what is expensive to set up: a local cluster's workers are forked from a forkserver that
has already flown two steps of each (plant, controller) the campaign will fly, so their kernels and
aircraft are loaded before their first run; a ``dask worker --preload aftc_flight.campaign.warmup`` does
the same on a cluster of one's own."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from aftc_flight.campaign.warmup import WARM_ENV, guess_items

REPO = Path(__file__).resolve().parents[2]
ENV = {**os.environ, "OPENBLAS_NUM_THREADS": "1"}
ENV.pop(WARM_ENV, None)
ENV.pop("DASK_SCHEDULER_ADDRESS", None)


def test_guess_items_from_the_plant_lines_and_the_controllers():
    realistic = str(REPO / "scenarios" / "realistic" / "rudder_hardover.yaml")  # plant only in its base
    lfc = str(REPO / "scenarios" / "lfc" / "attack_step.yaml")
    family = str(REPO / "scenarios" / "families" / "actuator_envelope.yaml")
    assert guess_items([realistic], ["indi", "active-ftc"], "auto") == [("yf22", "indi", "auto"),
                                                                       ("yf22", "active-ftc", "auto")]
    assert guess_items([family], None, "python") == [("yf22", c, "python")
                                                      for c in ("ndi", "adaptive-ftc", "indi", "active-ftc")]
    assert guess_items([lfc, realistic], ["lqr"], "auto") == [("lfc", "lqr", "auto")]
    assert guess_items([str(REPO / "no" / "such.yaml")], None, "auto") == []


def test_importing_the_warmup_with_the_variable_set_flies_each_item_once():
    code = ("import aftc_flight.campaign.warmup, aftc_flight.campaign.runs as r; "
            "print(sorted(r._warmed))")
    env = {**ENV, WARM_ENV: json.dumps([["lfc", "lqr", "python"], ["lfc", "resilient", "python"]])}
    proc = subprocess.run([sys.executable, "-c", code], cwd=REPO, env=env, capture_output=True, text=True,
                          timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip() == str([("lfc", "lqr", "python"), ("lfc", "resilient", "python")])


_CLUSTER = """
import os, json
from aftc_flight.campaign import execute, runs
from aftc_flight.campaign.warmup import WARM_ENV

def warmed():
    from aftc_flight.campaign import runs
    return sorted(runs._warmed)

if __name__ == "__main__":
    assert execute.start_forkserver([("lfc", "lqr", "python")])
    assert WARM_ENV not in os.environ  # only the forkserver's environment had it
    assert runs._warmed == set()  # this process loaded nothing
    with execute.local_cluster(2) as client:
        print(json.dumps(sorted(map(list, (tuple(v) for w in client.run(warmed).values() for v in w)))))
"""


def test_local_workers_start_warm(tmp_path):
    pytest.importorskip("distributed")
    script = tmp_path / "cluster.py"
    script.write_text(_CLUSTER, encoding="utf-8")
    proc = subprocess.run([sys.executable, str(script)], cwd=REPO, env=ENV, capture_output=True, text=True,
                          timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert json.loads(proc.stdout.strip().splitlines()[-1]) == [["lfc", "lqr", "python"]] * 2  # both workers
