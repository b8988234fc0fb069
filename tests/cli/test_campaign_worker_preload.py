"""A Dask worker preload for tests (no tests here): runs whose scenario description says ``kill-worker``
SIGKILL the worker that flies them; every other run goes to the plant's real runner.

Used by test_campaign_dask.py through ``DASK_DISTRIBUTED__WORKER__PRELOAD``; importing this module
changes nothing, only Dask's ``dask_setup(worker)`` hook does, in a worker process.
"""

from __future__ import annotations

import os
import signal


def dask_setup(worker) -> None:
    from aftc_flight import plants

    real = plants.load_runner

    class _Killer:
        def __init__(self, runner) -> None:
            self._runner = runner

        def run(self, scenario, controller, **kwargs):
            if "kill-worker" in scenario.description:
                os.kill(os.getpid(), signal.SIGKILL)
            return self._runner.run(scenario, controller, **kwargs)

        def __getattr__(self, name):
            return getattr(self._runner, name)

    plants.load_runner = lambda name: _Killer(real(name))
