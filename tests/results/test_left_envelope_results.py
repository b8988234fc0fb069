"""results.json, the table and ``show`` carry the left_envelope status and the envelope metrics."""

import json
from pathlib import Path

import jsonschema
import numpy as np

from aftc_flight.flight.envelope import envelope_limits, envelope_signals, envelope_summary
from aftc_flight.results import controller_entry, results_document, table_rows
from aftc_flight.runtime import STATUS_LEFT_ENVELOPE, STATUSES, RunResult

REPO = Path(__file__).resolve().parents[2]
SCHEMA = json.loads((REPO / "schema" / "results.schema.json").read_text(encoding="utf-8"))
DT = 0.01


def _result():
    t = np.arange(0, 10, DT)
    beta = np.where((t >= 3.0) & (t < 6.0), 12.0, 0.0)
    z = np.zeros_like(t)
    sig = {"true_alpha_deg": z + 3.0, "true_beta_deg": beta, "vt_mps": z + 41.0, "alt_m": z + 300.0, "d_m": z,
           "sensor_fault_vt_mps": z}
    env = envelope_summary(t, envelope_signals(sig), envelope_limits(), DT)
    metrics = {"tracking_rmse": {"beta_deg": 4.2}, "status": STATUS_LEFT_ENVELOPE, "envelope": env}
    return RunResult("s", "yf22", "ndi", STATUS_LEFT_ENVELOPE, env["t_s"], "left the envelope: ...", 10.0, 0.1,
                     t, sig, [], metrics)


def test_the_status_is_known():
    assert STATUS_LEFT_ENVELOPE == "left_envelope" and STATUS_LEFT_ENVELOPE in STATUSES


def test_results_json_with_left_envelope_validates():
    r = _result()
    assert r.metrics["envelope"]["t_s"] == 3.49  # 50 samples of 0.01 s beyond, from 3.00 s
    entry = controller_entry(r, "timeseries_ndi.csv", len(r.time_s))
    doc = results_document(scenario_info={"name": "s", "plant": "yf22"}, entries={"ndi": entry},
                           run_info={}, status="ok", worst_controller_status=STATUS_LEFT_ENVELOPE)
    doc = json.loads(json.dumps(doc))  # what the file holds
    controller = jsonschema.Draft202012Validator({"$ref": "#/$defs/controller", "$defs": SCHEMA["$defs"]})
    errors = list(controller.iter_errors(doc["controllers"]["ndi"]))
    assert not errors, errors[0].message
    worst = jsonschema.Draft202012Validator(SCHEMA["properties"]["worst_controller_status"])
    assert not list(worst.iter_errors(doc["worst_controller_status"]))
    env = doc["controllers"]["ndi"]["metrics"]["envelope"]
    assert env["left"] and env["signal"] == "beta_deg" and env["limit"] == 10.0 and env["value"] == 12.0
    bad = json.loads(json.dumps(doc["controllers"]["ndi"]))
    bad["status"] = "left_the_building"
    assert list(controller.iter_errors(bad))


def test_the_table_shows_when_it_left():
    entry = controller_entry(_result(), None, 0)
    rows = dict(table_rows({"ndi": entry, "indi": {"status": "ok", "metrics": {}}}))
    assert rows["status"] == {"ndi": "left_envelope at 3.5 s", "indi": "ok"}
