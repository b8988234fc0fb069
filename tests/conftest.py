import importlib.util
import os

# single-threaded BLAS as the CLI sets it (aftc_flight/cli.py): tiny matrices, and OpenBLAS's
# busy-waiting worker thread would take the second core from the tests
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import pytest


def pytest_collection_modifyitems(config, items):
    if importlib.util.find_spec("jsbsim") is None:
        skip = pytest.mark.skip(reason="jsbsim is not installed")
        for item in items:
            if "jsbsim" in item.keywords:
                item.add_marker(skip)


@pytest.fixture
def active_ftc_with(monkeypatch):
    """``active_ftc_with(**changes)``: from then on (this test) the flight runner builds the active FTC
    with ``FDISettings`` changes, everything else as shipped (the compiled loop packs the same
    settings, so both engines fly the changed controller)."""

    def apply(**fdi_changes):
        import dataclasses

        from aftc_flight.controllers.active_ftc import ActiveFTCController
        from aftc_flight.controllers.defaults import DEFAULT_FDI
        from aftc_flight.flight import setup as flight_setup

        build = flight_setup.build_controller

        def patched(name, *a, **k):
            c = build(name, *a, **k)
            if name != "active-ftc":
                return c
            return ActiveFTCController(c.model, c.allocator.config, c.dt_s,
                                       fdi=dataclasses.replace(DEFAULT_FDI, **fdi_changes), actuator=c.actuator,
                                       accel_filter=c.accel_filter, thresholds_rad=c.thresholds_rad,
                                       persistence_s=c.persistence_s, clear_fraction=c.clear_fraction)

        monkeypatch.setattr(flight_setup, "build_controller", patched)

    return apply
