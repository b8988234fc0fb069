"""A test-only plant runner (never used by the product): exercises the CLI's mechanics.

It follows the runner contract of ``aftc_flight.plants`` on an ``lfc`` scenario: publishes a fixed set
of signals per step to the sinks, polls ``should_stop``, calls ``progress``, returns a RunResult with
metrics. What it does is chosen by words in the scenario's ``description``:

``diverge``  status ``diverged`` at t = duration/2;  ``raise``  raises RuntimeError at t = duration/2;
``slow``     sleeps 2 ms per step (to be interrupted by a signal in a test);
``newstatus`` ends with status ``left_the_test_envelope``, one the campaign does not know (a newer runner's);
``compile``  compiles a new numba function before flying (as a first run compiles the kernels).
"""

from __future__ import annotations

import time

import numpy as np

from aftc_flight.runtime import STATUS_DIVERGED, STATUS_INTERRUPTED, STATUS_OK, Event, Recorder, RunMeta, RunResult

NAMES = ("alpha_deg", "alpha_cmd_deg", "fault_true_aileron_deg", "fault_est_aileron_deg", "alarm_aileron",
         "surf_pos_rudder_deg")


def run(scenario, controller, *, seed, sinks=(), should_stop=lambda: False, progress=None, engine=None):
    if "compile" in scenario.description:
        import numba

        numba.njit(cache=False)(lambda x: x + 1.0)(1.0)  # a fresh function: numba compiles it now
    rng = np.random.default_rng(seed)
    dt = scenario.dt_s
    n = int(round(scenario.duration_s / dt)) + 1
    meta = RunMeta(scenario.name, scenario.plant, controller, dt, scenario.duration_s, NAMES,
                   fdi_channels=("aileron",), thresholds={"aileron": 2.0})
    for s in sinks:
        s.start(meta)
    rec = Recorder(NAMES, n)
    gain = 0.5 if controller == "resilient" else 2.0
    status, status_t, message = STATUS_OK, None, ""
    events = []
    for k in range(n):
        t = k * dt
        if should_stop():
            status, status_t, message = STATUS_INTERRUPTED, t, "stopped on request"
            break
        if "raise" in scenario.description and t >= scenario.duration_s / 2:
            raise RuntimeError("fake runner failure")
        if "slow" in scenario.description:
            time.sleep(0.002)
        cmd = 5.0 if t >= 1.0 else 0.0
        fault = 10.0 if t >= 2.0 else 0.0
        est = fault * (1 - np.exp(-max(t - 2.0, 0.0) * 3))
        row = [cmd + gain * rng.standard_normal() * 0.1, cmd, fault, est, float(abs(est) > 2.0), 0.3 * t]
        rec.append_row(t, row)
        values = dict(zip(NAMES, row))
        for s in sinks:
            s.step(t, values)
        if k == int(2.5 / dt):
            ev = Event(t, "detection", "alarm on aileron", channel="aileron", severity="warning")
            events.append(ev)
            for s in sinks:
                s.event(ev)
        if "diverge" in scenario.description and t >= scenario.duration_s / 2:
            status, status_t, message = STATUS_DIVERGED, t, "state left its envelope"
            break
        if "newstatus" in scenario.description and t >= scenario.duration_s / 2:
            status, status_t, message = "left_the_test_envelope", t, "a status of a newer runner"
            break
        if progress is not None and k % 10 == 0:
            progress(t)
    sig = rec.signals()
    err = sig["alpha_deg"] - sig["alpha_cmd_deg"]
    metrics = {
        "tracking_rmse": {"alpha_deg": float(np.sqrt(np.mean(err**2)))},
        "detections": [{"channel": "aileron", "onset_s": 2.0, "detection_s": 2.5, "delay_s": 0.5}],
        "false_alarms": {"count": 0, "per_hour": 0.0},
    }
    result = RunResult(scenario.name, scenario.plant, controller, status, status_t, message,
                       float(rec.time_s[-1]), 0.0, rec.time_s, sig, events, metrics)
    for s in sinks:
        s.finish(result)
    return result
