"""``--engine``: the compiled kernels and the Python reference give the same results file; run_info says which ran."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from aftc_flight import cli
from aftc_flight.results import comparable_part

REPO = Path(__file__).resolve().parents[2]


def _compare(tmp_path, scenario: str, duration: str, engine: str | None) -> dict:
    out = tmp_path / (engine or "default")
    args = ["compare", str(REPO / "scenarios" / scenario), "--duration", duration, "--out", str(out), "--quiet", "--no-plots"]
    if engine is not None:
        args += ["--engine", engine]
    assert cli.main(args) == 0
    return json.loads((out / "results.json").read_text(encoding="utf-8"))


@pytest.mark.parametrize("scenario, duration", [("lfc/attack_sine.yaml", "6"),
                                                pytest.param("paper/aileron_triangle.yaml", "3",
                                                             marks=pytest.mark.jsbsim)])
def test_engines_write_the_same_results(tmp_path, scenario, duration):
    default = _compare(tmp_path, scenario, duration, None)
    python = _compare(tmp_path, scenario, duration, "python")
    assert set(python["run_info"]["engine"].values()) == {"python"}
    assert default["run_info"]["engine"]["active-ftc" if "paper" in scenario else "resilient"] == "compiled"
    assert comparable_part(default) == comparable_part(python)


def test_unknown_engine_is_bad_input(tmp_path, capsys):
    with pytest.raises(SystemExit) as exc:
        cli.main(["compare", str(REPO / "scenarios" / "lfc" / "attack_step.yaml"), "--engine", "fortran",
                  "--out", str(tmp_path / "x"), "--quiet"])
    assert exc.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--engine" in err[0] and "fortran" in err[0]


@pytest.mark.jsbsim
def test_yf22_runner_engine_choice_and_fallback_reason(monkeypatch):
    from aftc_flight.flight import runner
    from aftc_flight.flight.sensors import SensorModel
    from aftc_flight.scenario import load_scenario

    sc = load_scenario(REPO / "scenarios" / "paper" / "aileron_triangle.yaml").model_copy(update={"duration_s": 0.5})
    assert runner.run(sc, "active-ftc").engine == "compiled"
    assert runner.run(sc, "active-ftc", engine="python").engine == "python"

    class Meta:
        def start(self, meta):
            self.meta = meta

        def step(self, t_s, values):
            pass

        def event(self, ev):
            pass

        def finish(self, res):
            pass

    # every shipped controller has its kernel
    for name in ("indi", "adaptive-ftc"):
        sink = Meta()
        res = runner.run(sc, name, sinks=[sink])
        assert res.engine == "compiled" and sink.meta.extra["controller_engine"] == "kernel"
    # a wrapped controller flies its Python class inside the compiled loop, same numbers
    from aftc_flight.fast import loop as fast_loop

    sink = Meta()
    res = fast_loop.run(sc, "adaptive-ftc", sinks=[sink], python_controller=True)
    ref = runner.run(sc, "adaptive-ftc", engine="python")
    assert res.engine == "compiled" and sink.meta.extra["controller_engine"] == "python"
    assert all(np.array_equal(res.signals[k], ref.signals[k], equal_nan=True) for k in ref.signals)
    # a replaced reference piece the compiled loop re-implements: the reference flies, and says why
    original = SensorModel.measure
    monkeypatch.setattr(SensorModel, "measure", lambda self, *a, **k: original(self, *a, **k))
    sink = Meta()
    res = runner.run(sc, "ndi", sinks=[sink])
    assert res.engine == "python" and res.status == "ok"
    assert "SensorModel" in sink.meta.extra["engine_fallback"]
    with pytest.raises(ValueError, match="engine must be one of"):
        runner.run(sc, "ndi", engine="fortran")


@pytest.mark.parametrize("given, expected", [(None, "1"), ("3", "3")])
def test_cli_defaults_to_single_threaded_blas_unless_set(given, expected):
    import os
    import subprocess
    import sys

    env = {k: v for k, v in os.environ.items() if k != "OPENBLAS_NUM_THREADS"}
    if given is not None:
        env["OPENBLAS_NUM_THREADS"] = given
    code = ("import os, sys; import aftc_flight.cli; "
            "assert 'numpy' in sys.modules; print(os.environ['OPENBLAS_NUM_THREADS'])")
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True)
    assert out.stdout.strip() == expected
