"""Envelope honesty (issue 14 item 7): a flight that leaves the aircraft data's validity ends
``left_envelope`` in both loops at the same time, flown on to the end; a short gust excursion does not;
loss-of-control messages name the signal that tripped, with the same limits in both loops."""

import math
import textwrap

import numpy as np
import pytest

from aftc_flight.flight.envelope import (LOSS_ALPHA_DEG, LOSS_BETA_DEG, LOSS_RATE_DPS, PERSISTENCE_S, WINDOW_S,
                                         envelope_exit, envelope_limits, envelope_summary,
                                         loss_of_control_message)

DT = 1 / 120
LIMITS = envelope_limits()


def _env(n, **over):
    t = np.arange(n) * DT
    env = {"alpha_deg": np.full(n, 3.0), "beta_deg": np.zeros(n), "airspeed_mps": np.full(n, 41.0),
           "altitude_m": np.full(n, 300.0)}
    env.update(over)
    return t, env


def test_the_limits_are_the_aircraft_datas():
    assert LIMITS == {"alpha_deg": (-12.0, 12.0), "beta_deg": (-10.0, 10.0), "airspeed_mps": (20.0, 98.5),
                      "altitude_m": (0.0, 3000.0)}


def test_persistence_counts_time_beyond_within_the_window():
    n = 1200
    need = int(math.ceil(PERSISTENCE_S / DT - 1e-9))  # 60 samples at 120 Hz
    k0 = 300
    a = np.full(n, 3.0)
    a[k0:k0 + need - 1] = 13.0  # one sample short of 0.5 s: a gust excursion
    t, env = _env(n, alpha_deg=a)
    assert envelope_exit(t, env, LIMITS, DT) is None
    a[k0 + need - 1] = 14.2  # now 0.5 s beyond: left at that sample, with the peak value
    ex = envelope_exit(t, {**env, "alpha_deg": a}, LIMITS, DT)
    assert ex.signal == "alpha_deg" and ex.limit == 12.0 and ex.value == 14.2
    assert ex.t_s == pytest.approx((k0 + need - 1) * DT) and ex.first_beyond_s == pytest.approx(k0 * DT)
    assert "alpha 14.2 deg, above the aircraft data's 12 deg" in ex.text() and f"t = {ex.t_s:.2f} s" in ex.text()


def test_an_oscillation_across_the_limit_is_caught_a_rare_gust_is_not():
    n = 2400
    t = np.arange(n) * DT
    cycle = 30.0 * np.sin(2 * np.pi * t / 1.2)  # +-30 deg beta limit cycle: beyond 10 deg ~0.26 s per swing
    ex = envelope_exit(*_env(n, beta_deg=cycle)[:2], LIMITS, DT)
    assert ex is not None and ex.signal == "beta_deg" and ex.t_s < 2.0
    gusts = np.zeros(n)
    for k in (200, 500, 800, 1100, 1400):  # 0.1 s spikes to 11 deg, 2.5 s apart
        gusts[k:k + 12] = -11.0
    s = envelope_summary(*_env(n, beta_deg=gusts)[:2], LIMITS, DT)
    assert not s["left"] and s["signals"]["beta_deg"]["time_beyond_s"] == pytest.approx(60 * DT)
    assert s["signals"]["beta_deg"]["min"] == -11.0 and s["persistence_s"] == PERSISTENCE_S
    assert s["window_s"] == WINDOW_S


def test_airspeed_and_altitude_and_the_earliest_signal():
    n = 600
    t, env = _env(n, airspeed_mps=np.where(np.arange(n) >= 100, 19.0, 41.0),
                  altitude_m=np.where(np.arange(n) >= 50, 3100.0, 2990.0))
    ex = envelope_exit(t, env, LIMITS, DT)
    assert ex.signal == "altitude_m" and ex.value == 3100.0 and ex.t_s == pytest.approx((50 + 59) * DT)
    del env["altitude_m"]
    env["altitude_m"] = np.full(n, 300.0)
    ex = envelope_exit(t, env, LIMITS, DT)
    assert ex.signal == "airspeed_mps" and ex.limit == 20.0 and "below the aircraft data's 20 m/s" in ex.text()


def test_loss_of_control_names_the_signal():
    d = math.pi / 180
    msg = loss_of_control_message(15.72, -13 * d, 45.3 * d, 0.0, 0.0, 0.0)
    assert msg == "loss of control at t = 15.72 s: beta 45.3 deg beyond 45 deg (alpha -13 deg, beta 45 deg)"
    assert "r -512.0 deg/s beyond 500 deg/s" in loss_of_control_message(3.0, 0.0, 0.0, 0.0, 0.0, -512 * d)


def test_the_compiled_status_check_uses_the_same_limits():
    from aftc_flight.fast import loop_kernel as K
    from aftc_flight.fast import sensor_kernel as SK

    d = math.pi / 180

    def code(alpha_deg=2.0, beta_deg=0.0, r_dps=0.0):
        tr = np.zeros(SK.N_TR)
        tr[SK.T_ALPHA], tr[SK.T_BETA], tr[SK.T_R] = alpha_deg * d, beta_deg * d, r_dps * d
        tr[SK.T_VT], tr[SK.T_ALT], tr[SK.T_AGL] = 41.0, 300.0, 300.0
        return K.status_check(tr, True)

    assert code() == 0 and code(alpha_deg=LOSS_ALPHA_DEG - 0.01) == 0 and code(beta_deg=-LOSS_BETA_DEG + 0.01) == 0
    assert code(alpha_deg=LOSS_ALPHA_DEG + 0.01) == code(beta_deg=-LOSS_BETA_DEG - 0.01) == K.STOP_LOSS
    assert code(r_dps=LOSS_RATE_DPS - 0.1) == 0 and code(r_dps=LOSS_RATE_DPS + 0.1) == K.STOP_LOSS


# ------------------------------------------------------------------------- flights (JSBSim)

SIDESLIP = """\
    name: sideslip-beyond-the-data
    extends: {base}
    duration_s: 8
    environment: {{turbulence: none}}
    commands:
      beta_deg: [{{type: step, start_s: 2, amplitude: 12}}, {{type: step, start_s: 5, amplitude: -12}}]
    controllers: [ndi, active-ftc]
    """


@pytest.fixture(scope="module")
def sideslip(tmp_path_factory):
    pytest.importorskip("jsbsim")
    from pathlib import Path

    from aftc_flight.scenario import load_scenario

    base = Path(__file__).resolve().parents[2] / "scenarios" / "base" / "yf22_realistic.yaml"
    p = tmp_path_factory.mktemp("env") / "sideslip.yaml"
    p.write_text(textwrap.dedent(SIDESLIP.format(base=base)))
    return p, load_scenario(p)


class _Finish:
    def __init__(self):
        self.result = None

    def start(self, meta): pass

    def step(self, t_s, values): pass

    def event(self, ev): pass

    def finish(self, result):
        self.result = result


@pytest.mark.parametrize("controller", ["ndi", "active-ftc"])
def test_a_sideslip_beyond_the_data_ends_left_envelope_in_both_engines(sideslip, controller):
    from aftc_flight.flight.runner import run

    path, sc = sideslip
    sinks = {e: _Finish() for e in ("compiled", "python")}
    runs = {e: run(sc, controller, engine=e, sinks=[sinks[e]]) for e in ("compiled", "python")}
    c, p = runs["compiled"], runs["python"]
    assert c.engine == "compiled" and p.engine == "python"
    for r in (c, p):
        assert r.status == "left_envelope" and r.metrics["status"] == "left_envelope"
        assert r.sim_time_s == pytest.approx(8.0)  # flown on to the end
        env = r.metrics["envelope"]
        assert env["left"] and env["signal"] == "beta_deg" and env["limit"] == 10.0 and env["value"] > 10.0
        assert 2.0 < env["first_beyond_s"] < env["t_s"] == r.status_time_s < 5.0
        assert "left the envelope: beta" in r.message and "above the aircraft data's 10 deg" in r.message
    assert c.status_time_s == p.status_time_s and c.message == p.message
    # the sinks are told the judged status, the compiled loop's too
    assert sinks["compiled"].result is c and sinks["compiled"].result.status == "left_envelope"
    assert sinks["python"].result is p
    # the scenario is warned about at validation
    from aftc_flight.scenario import scenario_warnings

    assert any(w.key == "commands.beta_deg" for w in scenario_warnings(path))


def test_a_flight_inside_the_data_stays_ok(sideslip):
    from aftc_flight.flight.runner import run

    _, sc = sideslip
    calm = sc.model_copy(update={"commands": {}})
    r = run(calm, "ndi")
    assert r.status == "ok" and not r.metrics["envelope"]["left"] and r.metrics["envelope"]["t_s"] is None
    assert r.metrics["envelope"]["signals"]["beta_deg"]["time_beyond_s"] == 0.0


def test_the_record_gives_true_altitude_and_faulted_airspeed():
    from aftc_flight.flight.envelope import envelope_signals

    n = 5
    d = np.array([0.0, -1.0, -2.0, -3.0, -4.0])  # climbing 1 m a step
    noise = np.array([0.3, -0.3, 0.2, -0.2, 0.0])
    sig = {"true_alpha_deg": np.zeros(n), "true_beta_deg": np.zeros(n), "alt_m": 2999.0 - d + noise, "d_m": d,
           "vt_mps": np.full(n, 45.0), "sensor_fault_vt_mps": np.array([0.0, 0.0, -30.0, -30.0, 0.0])}
    env = envelope_signals(sig)
    np.testing.assert_allclose(env["altitude_m"], 2999.0 - d)  # the altimeter noise averaged out
    np.testing.assert_allclose(env["airspeed_mps"], [45.0, 45.0, 75.0, 75.0, 45.0])  # a faulted pitot is not the aircraft


def test_a_result_flown_to_the_end_outside_the_data_reports_left_envelope():
    from aftc_flight.runtime import RunResult

    n = 240
    t, env = _env(n, beta_deg=np.where(np.arange(n) >= 30, 11.0, 0.0))
    s = envelope_summary(t, env, LIMITS, DT)
    r = RunResult("s", "yf22", "ndi", "ok", None, "completed", 2.0, 0.0, t, {}, [], {"envelope": s, "status": "ok"})
    assert r.status == "left_envelope" and r.metrics["status"] == "left_envelope"
    assert r.status_time_s == pytest.approx((30 + 59) * DT)
    assert r.message == f"left the envelope: {s['text']}; flown on to the end"
    lost = RunResult("s", "yf22", "ndi", "diverged", 1.5, "loss of control", 1.5, 0.0, t, {}, [], {"envelope": s})
    assert lost.status == "diverged" and lost.message == "loss of control"  # a worse end keeps its status
    inside = envelope_summary(*_env(n)[:2], LIMITS, DT)
    ok = RunResult("s", "yf22", "ndi", "ok", None, "completed", 2.0, 0.0, t, {}, [], {"envelope": inside})
    assert ok.status == "ok" and ok.message == "completed"
