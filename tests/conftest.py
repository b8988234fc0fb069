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
