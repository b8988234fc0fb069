"""Feed step records to sinks outside a plant runner: replay of a finished run, and a synthetic stream.

``replay_result`` sends a :class:`RunResult` (e.g. loaded from a results file) through sinks, so a run
can be watched in Rerun or a ground station after the fact. ``SyntheticFlight`` is a kinematic
stand-in that publishes the YF-22 step-record names of docs/ARCHITECTURE.md (a banked turn, a triangle
aileron fault, a lagged estimate and threshold alarms); the telemetry tests and the benchmark use it
as recorded input when no flight runner is involved. It is not a flight model.
"""

from __future__ import annotations

import math
import time
from typing import Iterable, Sequence

import numpy as np

from ..runtime import Event, InjectedFault, Recorder, RunMeta, RunResult, Sink

SURFACES = ("aileron_left", "aileron_right", "stabilator_left", "stabilator_right", "rudder_left", "rudder_right")
FDI = ("aileron", "elevator", "rudder")
_STATE = ("alpha_deg", "beta_deg", "mu_deg", "phi_deg", "theta_deg", "psi_deg", "p_dps", "q_dps",
          "r_dps", "vt_mps", "alt_m", "lat_deg", "lon_deg", "n_m", "e_m", "d_m", "gamma_deg", "throttle")
_CMDS = ("alpha_cmd_deg", "beta_cmd_deg", "mu_cmd_deg", "vt_cmd_mps", "p_cmd_dps", "q_cmd_dps", "r_cmd_dps")
_EARTH_R_M = 6_371_000.0


def yf22_signal_names() -> tuple[str, ...]:
    """The YF-22 step-record names of docs/ARCHITECTURE.md."""
    names = list(_STATE) + list(_CMDS)
    for s in SURFACES:
        names += [f"surf_cmd_{s}_deg", f"surf_pos_{s}_deg"]
    for c in FDI:
        names += [f"fault_true_{c}_deg", f"fault_est_{c}_deg", f"alarm_{c}", f"failed_{c}"]
    return tuple(names)


class SyntheticFlight:
    """Kinematic banked-turn stream with a triangle aileron fault (test and benchmark input).

    Parameters
    ----------
    duration_s, dt_s : float
        Length and step of the stream.
    fault_start_s, fault_peak_deg : float
        Triangle fault on the aileron channel: 2 s rise, 2 s fall.
    threshold_deg : float
        Alarm threshold on the estimate.
    controller : str
        Name carried in the run metadata.
    """

    def __init__(self, duration_s: float = 10.0, dt_s: float = 1.0 / 120.0, *, fault_start_s: float = 3.0,
                 fault_peak_deg: float = 10.0, threshold_deg: float = 2.0, controller: str = "active-ftc",
                 lat0_deg: float = 39.65, lon0_deg: float = -79.95, alt0_m: float = 300.0) -> None:
        self.duration_s, self.dt_s = float(duration_s), float(dt_s)
        self.fault_start_s, self.fault_peak_deg = fault_start_s, fault_peak_deg
        self.threshold_deg = threshold_deg
        self.lat0_deg, self.lon0_deg, self.alt0_m = lat0_deg, lon0_deg, alt0_m
        self.meta = RunMeta(
            scenario_name="synthetic-turn", plant="yf22", controller=controller, dt_s=self.dt_s,
            duration_s=self.duration_s, signal_names=yf22_signal_names(), fdi_channels=FDI,
            thresholds={c: threshold_deg for c in FDI},
        )
        self.n_steps = int(round(self.duration_s / self.dt_s)) + 1

    def _triangle(self, t: float) -> float:
        x = t - self.fault_start_s
        if x < 0 or x > 4.0:
            return 0.0
        return self.fault_peak_deg * (x / 2.0 if x <= 2.0 else (4.0 - x) / 2.0)

    def run(self, sinks: Sequence[Sink] = (), *, poll_every: int = 1) -> RunResult:
        """Publish the stream to ``sinks``, polling ``poll_injections`` like a runner; return the result.

        Injected faults are honoured in the synthetic sense: a non-clear injection on a surface adds a
        bias of its magnitude (rad, converted to deg; 5 deg for modes without a magnitude) to the
        matching FDI channel's true fault from the step it is received; a clear removes it.
        """
        meta = self.meta
        rec = Recorder(meta.signal_names, self.n_steps)
        events: list[Event] = []
        for s in sinks:
            s.start(meta)
        pollers = [s for s in sinks if hasattr(s, "poll_injections")]
        injected: dict[str, float] = {}
        n = e = d = 0.0
        psi = 0.0
        est = {c: 0.0 for c in FDI}
        alarm = {c: 0.0 for c in FDI}
        g = 9.80665
        wall0 = time.perf_counter()
        t = 0.0
        for k in range(self.n_steps):
            t = k * self.dt_s
            if pollers and k % poll_every == 0:
                for s in pollers:
                    for f in s.poll_injections(t):
                        events.extend(self._apply(t, f, injected, sinks))
            mu_cmd = 30.0 if 1.0 <= t < 6.0 else 0.0
            phi = mu_cmd * (1.0 - math.exp(-max(0.0, t - 1.0) / 0.5)) if t >= 1.0 else 0.0
            if t >= 6.0:
                phi = 30.0 * math.exp(-(t - 6.0) / 0.5)
            vt = 41.0
            gamma = 2.0 * math.sin(0.3 * t)
            psi_dot = g * math.tan(math.radians(phi)) / vt
            psi += psi_dot * self.dt_s
            vh = vt * math.cos(math.radians(gamma))
            n += vh * math.cos(psi) * self.dt_s
            e += vh * math.sin(psi) * self.dt_s
            d -= vt * math.sin(math.radians(gamma)) * self.dt_s
            true = {"aileron": self._triangle(t) + injected.get("aileron", 0.0),
                    "elevator": injected.get("elevator", 0.0), "rudder": injected.get("rudder", 0.0)}
            row: dict[str, float] = {}
            for c in FDI:
                est[c] += (true[c] - est[c]) * self.dt_s / 0.3
                new_alarm = 1.0 if abs(est[c]) > self.threshold_deg else 0.0
                if new_alarm != alarm[c]:
                    ev = Event(t, "detection" if new_alarm else "clear",
                               f"{c} fault {'detected' if new_alarm else 'cleared'}, estimate {est[c]:.1f} deg",
                               channel=c, severity="warning" if new_alarm else "info")
                    events.append(ev)
                    for s in sinks:
                        s.event(ev)
                alarm[c] = new_alarm
                row[f"fault_true_{c}_deg"] = true[c]
                row[f"fault_est_{c}_deg"] = est[c]
                row[f"alarm_{c}"] = alarm[c]
                row[f"failed_{c}"] = 0.0
            alt = self.alt0_m - d
            row.update({
                "alpha_deg": 4.0 + 0.5 * math.sin(t), "beta_deg": 0.2 * math.sin(2 * t), "mu_deg": phi,
                "phi_deg": phi, "theta_deg": 4.0 + gamma, "psi_deg": math.degrees(psi) % 360.0,
                "p_dps": 0.0, "q_dps": 0.5 * math.cos(t), "r_dps": math.degrees(psi_dot), "vt_mps": vt,
                "alt_m": alt, "lat_deg": self.lat0_deg + math.degrees(n / _EARTH_R_M),
                "lon_deg": self.lon0_deg + math.degrees(e / (_EARTH_R_M * math.cos(math.radians(self.lat0_deg)))),
                "n_m": n, "e_m": e, "d_m": d, "gamma_deg": gamma, "throttle": 0.6,
                "alpha_cmd_deg": 4.0, "beta_cmd_deg": 0.0, "mu_cmd_deg": mu_cmd, "vt_cmd_mps": 41.0,
                "p_cmd_dps": 0.0, "q_cmd_dps": 0.0, "r_cmd_dps": math.degrees(psi_dot),
            })
            for i, s in enumerate(SURFACES):
                cmd = 3.0 * math.sin(0.5 * t + i)
                row[f"surf_cmd_{s}_deg"] = cmd
                row[f"surf_pos_{s}_deg"] = cmd + (true["aileron"] if s.startswith("aileron") else 0.0)
            rec.append(t, row)
            for s in sinks:
                s.step(t, row)
        result = RunResult(meta.scenario_name, meta.plant, meta.controller, "ok", None, "", t,
                           time.perf_counter() - wall0, rec.time_s, rec.signals(), events, {})
        for s in sinks:
            s.finish(result)
        return result

    @staticmethod
    def _apply(t: float, f: InjectedFault, injected: dict[str, float], sinks: Sequence[Sink]) -> list[Event]:
        targets = [c for c in FDI if f.channel is None or (f.channel or "").startswith(c[:4])]
        if f.channel == "rudder":
            targets = ["rudder"]
        for c in targets:
            if f.clear:
                injected.pop(c, None)
            else:
                mag = math.degrees(f.magnitude) if f.mode == "bias" and f.magnitude else 5.0
                injected[c] = injected.get(c, 0.0) + mag
        ev = Event(t, "fault_end" if f.clear else "fault_onset",
                   f"injected {f.mode} on {f.channel or 'all'}" + (" cleared" if f.clear else ""),
                   channel=f.channel, severity="info" if f.clear else "warning")
        for s in sinks:
            s.event(ev)
        return [ev]


def replay_result(result: RunResult, meta: RunMeta, sinks: Iterable[Sink]) -> None:
    """Send a finished run's step records and events, in time order, through ``sinks``."""
    sinks = list(sinks)
    names = list(result.signals)
    cols = np.column_stack([result.signals[n] for n in names]) if names else np.empty((len(result.time_s), 0))
    events = sorted(result.events, key=lambda ev: ev.t_s)
    j = 0
    for s in sinks:
        s.start(meta)
    for i, t in enumerate(result.time_s):
        while j < len(events) and events[j].t_s <= t:
            for s in sinks:
                s.event(events[j])
            j += 1
        row = dict(zip(names, cols[i].tolist()))
        for s in sinks:
            s.step(float(t), row)
    for ev in events[j:]:
        for s in sinks:
            s.event(ev)
    for s in sinks:
        s.finish(result)
