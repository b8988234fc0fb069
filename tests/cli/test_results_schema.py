"""schema/results.schema.json describes what the CLI writes: real results files validate, broken ones do not."""

from __future__ import annotations

import copy
import json
from pathlib import Path

import jsonschema
import pytest

from aftc_flight import cli

REPO = Path(__file__).resolve().parents[2]
SCHEMA = json.loads((REPO / "schema" / "results.schema.json").read_text(encoding="utf-8"))


def _validator():
    jsonschema.Draft202012Validator.check_schema(SCHEMA)
    return jsonschema.Draft202012Validator(SCHEMA)


def _results(tmp_path, scenario: str, duration: str, *extra: str) -> dict:
    out = tmp_path / Path(scenario).stem
    code = cli.main(["compare", str(REPO / "scenarios" / scenario), "--duration", duration, "--out", str(out),
                     "--quiet", *extra])
    assert code == 0
    return json.loads((out / "results.json").read_text(encoding="utf-8"))


@pytest.fixture(scope="module")
def lfc_doc(tmp_path_factory):
    return _results(tmp_path_factory.mktemp("lfc"), "lfc/attack_step.yaml", "5")


def test_lfc_and_pemfc_results_validate(tmp_path, lfc_doc):
    v = _validator()
    assert not list(v.iter_errors(lfc_doc))
    pem = _results(tmp_path, "pemfc/valve_faults_h2_failure.yaml", "9")
    assert not list(v.iter_errors(pem))
    # the documents carry what the schema promises: events with kinds, detections per fault
    assert any(e["kind"] == "detection" for c in pem["controllers"].values() for e in c["events"])
    assert lfc_doc["controllers"]["resilient"]["detections"][0]["detected"] is True


@pytest.mark.jsbsim
def test_yf22_results_validate(tmp_path):
    doc = _results(tmp_path, "paper/aileron_triangle.yaml", "1.0")
    assert not list(_validator().iter_errors(doc))
    assert set(doc["controllers"]) >= {"active-ftc", "ndi"}


@pytest.mark.parametrize("break_it, where", [
    (lambda d: d.pop("run_info"), "run_info"),
    (lambda d: d.__setitem__("schema_version", "0.9"), "schema_version"),
    (lambda d: d["controllers"]["lqr"].__setitem__("status", "fine"), "status"),
    (lambda d: d["controllers"]["lqr"]["events"][0].__setitem__("kind", "boom"), "kind"),
    (lambda d: d["controllers"]["lqr"].__setitem__("steps", -1), "steps"),
    (lambda d: d["controllers"]["lqr"].__setitem__("surprise", 1), "surprise"),
    (lambda d: d["scenario"].__setitem__("sha256", "xyz"), "sha256"),
    (lambda d: d["controllers"]["resilient"]["detections"][0].__setitem__("detected", "yes"), "detected"),
])
def test_broken_results_are_rejected(lfc_doc, break_it, where):
    doc = copy.deepcopy(lfc_doc)
    break_it(doc)
    errors = list(_validator().iter_errors(doc))
    assert errors, f"a results file with a broken {where} validated"
    assert any(where in (str(e.path) + e.message) or where in str(list(e.absolute_path)) for e in errors)
