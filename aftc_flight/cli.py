"""The ``aftc-flight`` command.

``aftc-flight run SCENARIO [--controller NAME] [--out DIR] [--seed N] [--duration S] [--no-plots] [--quiet]``
``aftc-flight compare SCENARIO [--controllers a,b,...] [--out DIR] [--seed N] [--duration S] [--no-plots] [--quiet]``
``aftc-flight campaign SCENARIO|FAMILY... [--seeds N | --seed-list 1,2,3] [--controllers a,b] [--workers N |
--scheduler ADDRESS] [--out DIR] [--duration S] [--keep-timeseries] [--envelope K1,K2] [--quiet]``,
``aftc-flight campaign --resume DIR``   (Monte-Carlo on Dask, resumable; see :mod:`aftc_flight.campaign`)
``aftc-flight validate SCENARIO|FAMILY|DIR...``   ``aftc-flight schema [--family] [--out FILE]``   ``aftc-flight list [WHAT] [--json]``
``aftc-flight expand FAMILY --out DIR [--force]``   (a scenario family's members as scenario files; see
:mod:`aftc_flight.scenario.family`)
``aftc-flight show DIR [--plots]``   (the table of a finished run again, plots redrawn from its CSV)

Exit codes: 0 ok; 2 bad input (scenario file or options; one ``file:LINE:COL: key: message`` line per
problem); 3 a run ended abnormally (results still written): for ``run`` a diverged or crashed flight or
a runner error; for ``compare`` a runner error, or with ``--strict`` also any diverged or crashed
controller (without it a baseline that loses control is a result of the comparison, shown in the table's
status row and in results.json); 130 interrupted (Ctrl-C or SIGTERM; results gathered so far written,
marked ``interrupted``).

Plant hook: if the plant's runner module defines ``check_scenario(scenario) -> list[(loc, message)]``
(``loc`` a model path such as ``("faults", 0, "mode")``), ``run``/``compare``/``validate`` report each
item as a ``file:LINE:COL: key: message`` line and exit 2 before flying (e.g. a fault mode the runner
does not implement).

Telemetry hook: if ``aftc_flight.telemetry`` defines ``add_cli_arguments(parser)`` and
``cli_sinks(args, *, out_dir, controller, scenario) -> list[Sink]``, ``run`` and ``compare`` offer its
options and add its sinks to every run.
"""

from __future__ import annotations

import argparse
import contextlib
import importlib
import json
import os
import platform
import signal
import sys
import threading
import time
from datetime import datetime, timezone
from pathlib import Path
from types import FrameType
from typing import Any, Callable, Iterator, Sequence

# Single-threaded BLAS unless the user chose otherwise, before numpy is first imported: every matrix
# here is 3x6 to 10x10, never worth a thread, and OpenBLAS's busy-waiting worker thread otherwise takes
# the second core from the loop (compiled YF-22 loop 24 -> 14 us/step; benchmarks/bench_closed_loop.py).
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

from aftc_flight import plants  # noqa: E402  (after the BLAS setting)
from aftc_flight.errors import BadInput  # noqa: E402
from aftc_flight.runtime import (  # noqa: E402
    STATUS_CRASHED,
    STATUS_DIVERGED,
    STATUS_ERROR,
    STATUS_INTERRUPTED,
    STATUS_OK,
    RunResult,
)

EXIT_OK = 0
EXIT_BAD_INPUT = 2
EXIT_ABNORMAL = 3
EXIT_INTERRUPTED = 130

__all__ = ["main", "BadInput", "EXIT_OK", "EXIT_BAD_INPUT", "EXIT_ABNORMAL", "EXIT_INTERRUPTED", "StopFlag"]


class StopFlag:
    """Set by SIGINT/SIGTERM; a second signal raises :class:`KeyboardInterrupt` at once."""

    def __init__(self) -> None:
        self._event = threading.Event()
        self._holding = False
        self.signal_name: str | None = None
        self._previous: dict[int, Any] = {}

    def is_set(self) -> bool:
        """True once a stop was requested (runners poll this every step)."""
        return self._event.is_set()

    def _handler(self, signum: int, frame: FrameType | None) -> None:
        if self._event.is_set() and not self._holding:
            raise KeyboardInterrupt
        self.signal_name = self.signal_name or signal.Signals(signum).name
        self._event.set()

    @contextlib.contextmanager
    def holding(self) -> Iterator[None]:
        """While results are being written, further signals only set the flag (no half-written run)."""
        self._holding = True
        try:
            yield
        finally:
            self._holding = False

    def __enter__(self) -> "StopFlag":
        for sig in (signal.SIGINT, signal.SIGTERM):
            try:
                self._previous[sig] = signal.signal(sig, self._handler)
            except ValueError:  # not in the main thread (library use): no handler, flag still usable
                pass
        return self

    def __exit__(self, *exc: object) -> None:
        for sig, prev in self._previous.items():
            signal.signal(sig, prev)


# ------------------------------------------------------------------------------------------ helpers


def _err(quiet: bool, text: str) -> None:
    """Errors go to stderr even with --quiet (quiet silences progress and tables only)."""
    print(text, file=sys.stderr)


def _load(path: str) -> Any:
    from aftc_flight.scenario import ScenarioError, is_family_file, load_scenario

    try:
        return load_scenario(path)
    except ScenarioError as exc:
        if is_family_file(path):
            raise BadInput(f"{path}:1:1: family: a scenario family, not a scenario: `aftc-flight expand "
                           f"{path} --out DIR` writes its members as scenario files") from None
        raise BadInput(str(exc)) from None


def _telemetry() -> Any | None:
    """The telemetry package if it imports (its options and sinks are then offered), else None."""
    try:
        return importlib.import_module("aftc_flight.telemetry")
    except ImportError:  # package absent, or rerun-sdk / pymavlink not installed: no telemetry options
        return None


def _default_out_dir(name: str) -> Path:
    stamp = datetime.now(timezone.utc).strftime("%Y%m%dT%H%M%SZ")
    base = Path("runs") / f"{name}-{stamp}"
    out, n = base, 1
    while out.exists():
        n += 1
        out = base.with_name(f"{base.name}-{n}")
    return out


def _worst(statuses: Sequence[str]) -> str:
    """The worst of the controllers' statuses (``ok`` when all are ``ok``)."""
    for s in (STATUS_INTERRUPTED, STATUS_ERROR, STATUS_CRASHED, STATUS_DIVERGED):
        if s in statuses:
            return s
    return STATUS_OK


def _overall(statuses: Sequence[str], interrupted: bool, fail_on: Sequence[str]) -> str:
    """The command's outcome, as its exit code tells it: a status in ``fail_on`` (what makes the command
    exit 3) or ``interrupted``; otherwise ``ok``, also for a ``compare`` whose baseline lost control
    (a result, not a failure: that controller's own status says so)."""
    if interrupted or STATUS_INTERRUPTED in statuses:
        return STATUS_INTERRUPTED
    for s in (STATUS_ERROR, STATUS_CRASHED, STATUS_DIVERGED):
        if s in statuses and s in fail_on:
            return s
    return STATUS_OK


class _Progress:
    """tqdm bar over simulated seconds in a terminal; piped, one line when the flight starts and one
    when it ends (nothing with --quiet)."""

    def __init__(self, duration_s: float, label: str, quiet: bool) -> None:
        from tqdm import tqdm

        tty = sys.stderr.isatty()
        self._bar = tqdm(total=round(duration_s, 3), desc=label, unit="s", disable=quiet or not tty,
                         leave=False, bar_format="{desc}: {percentage:3.0f}%|{bar}| {n:.1f}/{total:.1f} s sim [{elapsed}<{remaining}]")
        self._last = 0.0
        self._lines = not quiet and not tty
        self._label, self._t0 = label, time.perf_counter()
        if self._lines:
            print(f"aftc-flight: {label}: flying {duration_s:g} s of simulated time", file=sys.stderr, flush=True)

    def __call__(self, t_s: float) -> None:
        t = min(float(t_s), self._bar.total)
        if t > self._last:
            self._bar.update(t - self._last)
            self._last = t

    def close(self) -> None:
        self._bar.close()
        if self._lines:
            print(f"aftc-flight: {self._label}: {self._last:.1f} s flown in {time.perf_counter() - self._t0:.1f} s",
                  file=sys.stderr, flush=True)
            self._lines = False


# ------------------------------------------------------------------------------------------ flying


def fly(
    scenario: Any,
    scenario_path: str,
    controllers: Sequence[str],
    *,
    out_dir: Path,
    seed: int,
    quiet: bool,
    plots: bool,
    stop: StopFlag,
    extra_sinks: Callable[[str], list[Any]] | None = None,
    argv: Sequence[str] = (),
    truncated_from_s: float | None = None,
    fail_on: Sequence[str] = (STATUS_DIVERGED, STATUS_CRASHED, STATUS_ERROR),
    engine: str = "auto",
) -> tuple[int, dict[str, Any]]:
    """Run ``controllers`` one after the other on ``scenario`` and write the run directory.

    Returns
    -------
    (int, dict)
        The exit code and the results document as written.
    """
    from aftc_flight.results import (
        SalvageSink,
        controller_entry,
        results_document,
        timeseries_name,
        write_results_json,
        write_timeseries_csv,
    )
    from aftc_flight.scenario import scenario_sha256
    from aftc_flight.scenario.schema import dump_scenario

    runner = _runner(scenario)

    scenario_info = {
        "name": scenario.name,
        "path": scenario_path,
        "sha256": scenario_sha256(scenario_path),
        "plant": scenario.plant,
        "duration_s": scenario.duration_s,
        "dt_s": scenario.dt_s,
        "seed": seed,
        "controllers": list(controllers),
        "truncated_from_s": truncated_from_s,
        "resolved": dump_scenario(scenario),
    }
    run_info: dict[str, Any] = {
        "started_utc": datetime.now(timezone.utc).isoformat(timespec="seconds"),
        "out_dir": str(out_dir),
        "argv": list(argv),
        "python": platform.python_version(),
        "engine": {},
        "wall_time_s": {},
    }
    entries: dict[str, dict[str, Any]] = {}
    results: list[RunResult] = []
    outputs: list[Path] = []  # files the sinks wrote (recordings, tlogs), listed with the results
    scenario_faults = [{**f, "source": "scenario"} for f in scenario_info["resolved"].get("faults") or []]
    thresholds: dict[str, dict[str, float]] = {}
    fdi_channels: dict[str, tuple[str, ...]] = {}
    not_run: list[str] = []

    def write(status: str) -> dict[str, Any]:
        doc = results_document(scenario_info=scenario_info, entries=entries, not_run=not_run,
                               run_info=run_info, status=status, tool_version=_version(),
                               worst_controller_status=_worst([e["status"] for e in entries.values()]))
        write_results_json(out_dir, doc)
        return doc

    created = not out_dir.exists()
    out_dir.mkdir(parents=True, exist_ok=True)
    try:  # bad telemetry options are bad input: find out before anything is written
        first_sinks = extra_sinks(controllers[0]) if extra_sinks else []
    except BaseException:
        if created and not any(out_dir.iterdir()):
            out_dir.rmdir()
        raise
    write("running")
    interrupted = False
    compiling = contextlib.ExitStack()
    if not quiet and engine != "python":  # a first run compiles the kernels: say so while it happens
        from aftc_flight.compile_notice import announce_compilation

        compiling.enter_context(announce_compilation(lambda text: _err(quiet, f"aftc-flight: {text}")))
    with compiling:
        for i, ctrl in enumerate(controllers):
            if stop.is_set() or interrupted:
                not_run.extend(controllers[i:])
                break
            salvage = SalvageSink()
            if i == 0:
                sinks = [salvage] + list(first_sinks)
            else:
                try:
                    sinks = [salvage] + (extra_sinks(ctrl) if extra_sinks else [])
                except Exception as exc:  # a telemetry sink that cannot start must not lose the runs so far
                    _err(quiet, f"aftc-flight: {ctrl}: telemetry off for this run: {exc}")
                    sinks = [salvage]
            bar = _Progress(scenario.duration_s, ctrl, quiet)
            t0 = time.perf_counter()
            try:
                result = runner.run(scenario, ctrl, seed=seed, sinks=sinks, should_stop=stop.is_set, progress=bar,
                                    **engine_kwargs(engine))
            except KeyboardInterrupt:
                interrupted = True
                result = salvage.salvage(scenario_name=scenario.name, plant=scenario.plant, controller=ctrl,
                                         status=STATUS_INTERRUPTED, message="interrupted (second signal)",
                                         wall_time_s=time.perf_counter() - t0)
            except Exception as exc:  # a bug in a plant or controller: keep what it computed
                result = salvage.salvage(scenario_name=scenario.name, plant=scenario.plant, controller=ctrl,
                                         status=STATUS_ERROR, message=f"runner raised {type(exc).__name__}: {exc}",
                                         wall_time_s=time.perf_counter() - t0)
                _err(quiet, f"aftc-flight: {ctrl}: {result.message}")
            finally:
                bar.close()
            wall = time.perf_counter() - t0
            outputs.extend(p for s in sinks for p in _sink_report(s, "written_files"))
            flown_faults = scenario_faults + [f for s in sinks for f in _sink_report(s, "injected_faults")]
            complete = result.sim_time_s >= scenario.duration_s - 1.5 * scenario.dt_s
            if stop.is_set() and result.status == STATUS_OK and not complete:
                result.status, result.message = STATUS_INTERRUPTED, f"stopped by {stop.signal_name}"
                result.status_time_s = result.sim_time_s
            if result.status == STATUS_INTERRUPTED:
                interrupted = True
            with stop.holding():
                ts_file = None
                rows = 0
                if scenario.outputs.timeseries == "csv":
                    ts_file = timeseries_name(ctrl)
                    rows = write_timeseries_csv(out_dir / ts_file, result, scenario.outputs.decimation)
                entries[ctrl] = controller_entry(result, ts_file, rows, salvage.meta, faults=flown_faults)
                run_info["wall_time_s"][ctrl] = round(wall, 3)
                run_info["engine"][ctrl] = getattr(result, "engine", "python")
                if salvage.meta is not None and "controller_engine" in salvage.meta.extra:
                    # e.g. a controller without a kernel flown between the compiled loop's halves
                    run_info.setdefault("controller_engine", {})[ctrl] = salvage.meta.extra["controller_engine"]
                if salvage.meta is not None:
                    thresholds[ctrl] = dict(salvage.meta.thresholds)
                    fdi_channels[ctrl] = tuple(salvage.meta.fdi_channels)
                results.append(result)
                write(_overall([r.status for r in results], False, fail_on) if i + 1 < len(controllers) else "running")
            if not quiet and result.status != STATUS_OK:
                _err(quiet, f"aftc-flight: {ctrl}: {result.status}"
                            + (f" at t = {result.status_time_s:.3f} s" if result.status_time_s is not None else "")
                            + (f": {result.message}" if result.message else ""))

    status = _overall([r.status for r in results], interrupted or bool(not_run), fail_on)
    run_info["wall_time_s"]["total"] = round(sum(v for v in run_info["wall_time_s"].values()), 3)
    with stop.holding():
        doc = write(status)
    if plots and scenario.outputs.plots and results:
        from aftc_flight.results import write_plots

        write_plots(out_dir, results, thresholds, fdi_channels, scenario=scenario)
    if not quiet and entries:
        from aftc_flight.results import print_comparison

        ref = scenario.reference.model_dump() if scenario.reference is not None else None
        print_comparison(entries, f"{scenario.name}  (plant {scenario.plant}, seed {seed})", reference=ref)
        print(f"results: {out_dir}" + (f" (and {', '.join(str(p) for p in outputs)})" if outputs else ""))
    if status == STATUS_INTERRUPTED:
        return EXIT_INTERRUPTED, doc
    if any(r.status in fail_on for r in results):
        return EXIT_ABNORMAL, doc
    return EXIT_OK, doc


def _sink_report(sink: Any, name: str) -> list[Any]:
    """What a sink reports after its run through an optional method (``written_files``: the files it
    wrote; ``injected_faults``: faults it injected at run time, in scenario terms); [] without it."""
    get = getattr(sink, name, None)
    return list(get()) if callable(get) else []


class _RunnerMissing(Exception):
    pass


def _runner(scenario: Any) -> Any:
    try:
        return plants.load_runner(scenario.plant)
    except ImportError as exc:
        raise _RunnerMissing(
            f"aftc-flight: plant {scenario.plant}: its runner ({plants.get_plant(scenario.plant).runner_module}) "
            f"cannot be imported: {exc}"
        ) from None


def _runner_issues(scenario: Any, path: str, runner: Any) -> list[str]:
    """Lines for what the plant runner says it cannot fly (its optional ``check_scenario`` hook)."""
    from aftc_flight.scenario import issue_at

    check = getattr(runner, "check_scenario", None)
    if check is None:
        return []
    return [str(issue_at(path, tuple(loc), str(message))) for loc, message in check(scenario)]


# ------------------------------------------------------------------------------------------ commands


def _print_warnings(path: str, scenario: Any) -> None:
    """``file:LINE:COL: key: warning: ...`` lines (stderr, even with --quiet): where the scenario leaves
    what the plant's data are valid for. They never stop a run."""
    from aftc_flight.scenario import scenario_warnings

    for warning in scenario_warnings(path, scenario):
        print(warning, file=sys.stderr)


def _prepare(args: argparse.Namespace) -> Any:
    scenario = _load(args.scenario)
    _print_warnings(args.scenario, scenario)
    args._truncated_from_s = None
    if args.duration is not None:
        if not args.duration > 0:
            raise BadInput(f"aftc-flight: --duration: must be > 0, got {args.duration:g}")
        if args.duration < scenario.duration_s:
            args._truncated_from_s = scenario.duration_s
            scenario = scenario.model_copy(update={"duration_s": args.duration})
    if args.seed is not None and args.seed < 0:
        raise BadInput(f"aftc-flight: --seed: must be >= 0, got {args.seed}")
    return scenario


def _check_controllers(scenario: Any, names: Sequence[str], option: str) -> None:
    known = scenario.descriptor.controllers
    for n in names:
        if n not in known:
            raise BadInput(f"aftc-flight: {option}: unknown controller {n!r} for plant {scenario.plant}; known: {', '.join(known)}")
    if scenario.plant == "yf22":  # a controller of another distribution: import it now, refuse it if broken
        from aftc_flight.controllers import CONTROLLERS

        for n in names:
            try:
                CONTROLLERS[n]
            except ValueError as exc:
                raise BadInput(f"aftc-flight: {option}: {exc}") from None


def _sinks_factory(args: argparse.Namespace, out_dir: Path, scenario: Any) -> Callable[[str], list[Any]] | None:
    tele = _telemetry()
    if tele is None:
        return None
    return lambda ctrl: list(tele.cli_sinks(args, out_dir=out_dir, controller=ctrl, scenario=scenario))


def _cmd_fly(args: argparse.Namespace, controllers: list[str], argv: Sequence[str],
             fail_on: Sequence[str] = (STATUS_DIVERGED, STATUS_CRASHED, STATUS_ERROR)) -> int:
    scenario = args._scenario
    seed = scenario.seed if args.seed is None else args.seed
    if seed != scenario.seed:  # the runner and results.json then agree on the seed in use
        scenario = scenario.model_copy(update={"seed": seed})
    out_dir = Path(args.out) if args.out else _default_out_dir(scenario.name)
    if out_dir.exists() and not out_dir.is_dir():
        raise BadInput(f"aftc-flight: --out: {out_dir} exists and is not a directory")
    if (out_dir / "results.json").exists() and not args.force:
        raise BadInput(f"aftc-flight: --out: {out_dir} already holds results.json; choose another directory "
                       "or add --force to replace it")
    try:
        issues = _runner_issues(scenario, args.scenario, _runner(scenario))
    except _RunnerMissing as exc:
        print(str(exc), file=sys.stderr)
        return EXIT_ABNORMAL
    if issues:
        raise BadInput("\n".join(issues))
    with StopFlag() as stop:
        try:
            code, _ = fly(scenario, args.scenario, controllers, out_dir=out_dir, seed=seed, quiet=args.quiet,
                          plots=not args.no_plots, stop=stop, extra_sinks=_sinks_factory(args, out_dir, scenario),
                          argv=argv, truncated_from_s=args._truncated_from_s, fail_on=fail_on,
                          engine=args.engine)
        except _RunnerMissing as exc:
            print(str(exc), file=sys.stderr)
            return EXIT_ABNORMAL
    return code


def cmd_run(args: argparse.Namespace, argv: Sequence[str]) -> int:
    """``aftc-flight run``: one controller."""
    args._scenario = _prepare(args)
    ctrl = args.controller or args._scenario.controllers[-1]
    _check_controllers(args._scenario, [ctrl], "--controller")
    return _cmd_fly(args, [ctrl], argv)


def cmd_compare(args: argparse.Namespace, argv: Sequence[str]) -> int:
    """``aftc-flight compare``: several controllers on identical conditions."""
    args._scenario = _prepare(args)
    if args.controllers:
        names = [c.strip() for c in args.controllers.split(",") if c.strip()]
        if not names:
            raise BadInput("aftc-flight: --controllers: give at least one controller name")
        if len(set(names)) != len(names):
            raise BadInput("aftc-flight: --controllers: a controller is listed twice")
        _check_controllers(args._scenario, names, "--controllers")
    else:
        names = list(args._scenario.controllers)
    fail_on = (STATUS_DIVERGED, STATUS_CRASHED, STATUS_ERROR) if args.strict else (STATUS_ERROR,)
    return _cmd_fly(args, names, argv, fail_on)


def _seed_list(args: argparse.Namespace) -> list[int]:
    if args.seeds is not None and args.seed_list is not None:
        raise BadInput("aftc-flight: --seeds and --seed-list: give one of them")
    if args.seed_list is not None:
        try:
            seeds = [int(x) for x in args.seed_list.split(",") if x.strip()]
        except ValueError:
            raise BadInput(f"aftc-flight: --seed-list: integers separated by commas, got {args.seed_list!r}") from None
        if not seeds:
            raise BadInput("aftc-flight: --seed-list: give at least one seed")
        if any(s < 0 for s in seeds):
            raise BadInput("aftc-flight: --seed-list: seeds must be >= 0")
        if len(set(seeds)) != len(seeds):
            raise BadInput("aftc-flight: --seed-list: a seed is listed twice")
        return seeds
    n = 10 if args.seeds is None else args.seeds
    if n < 1:
        raise BadInput(f"aftc-flight: --seeds: must be >= 1, got {n}")
    return list(range(n))


def _family_api() -> tuple[Callable[[str], bool], Callable[[str], Any]] | None:
    """``(is_family_file, load_family)`` of :mod:`aftc_flight.scenario.family`, or None without it."""
    try:
        from aftc_flight.scenario.family import is_family_file, load_family
    except ImportError:
        return None
    return is_family_file, load_family


def _campaign_items(path: str) -> tuple[dict[str, Any], list[tuple[Any, str | None, int | None, dict[str, Any]]]]:
    """A campaign source file: its ``sources`` entry and its (scenario, family, member index, params)
    items: one for a scenario file, one per member for a scenario family."""
    from aftc_flight.scenario import ScenarioError, scenario_sha256

    fam = _family_api()
    if fam is not None and fam[0](path):
        try:
            family = fam[1](path)
        except ScenarioError as exc:
            raise BadInput(str(exc)) from None
        members = family.members()
        if not members:
            raise BadInput(f"{path}:1:1: family: the family has no member")
        check = getattr(_runner(members[0].scenario), "check_scenario", None)
        issues = family.check(check) if check is not None else []
        if issues:
            raise BadInput("\n".join(str(i) for i in issues))
        warnings = family.warnings()
        for w in warnings:
            print(w, file=sys.stderr)
        source = {"path": path, "kind": "family", "name": family.name, "sha256": family.sha256,
                  "members": len(members)}
        return source, [(m.scenario, family.name, m.index, dict(m.params)) for m in members]
    sc = _load(path)
    _print_warnings(path, sc)
    issues = _runner_issues(sc, path, _runner(sc))  # _RunnerMissing: the command exits 3
    if issues:
        raise BadInput("\n".join(issues))
    return {"path": path, "kind": "scenario", "name": sc.name, "sha256": scenario_sha256(path)}, [(sc, None, None, {})]


def _campaign_plan(paths: Sequence[str], seeds: list[int], given: list[str] | None, duration: float | None,
                   engine: str, keep_timeseries: bool, out_dir: Path, envelope: list[list[str]]) -> Any:
    """Every run of a campaign (:class:`aftc_flight.campaign.session.Plan`) from its source files."""
    from aftc_flight.campaign import RunSpec
    from aftc_flight.campaign.session import Plan
    from aftc_flight.results import timeseries_name

    if len({os.path.realpath(p) for p in paths}) != len(paths):
        raise BadInput("aftc-flight: a scenario file is listed twice")
    specs: list[Any] = []
    groups: list[tuple[str, str]] = []
    scen_info: list[dict[str, Any]] = []
    sources: list[dict[str, Any]] = []
    names: set[str] = set()
    for path in paths:
        source, items = _campaign_items(path)
        sources.append(source)
        for sc, family, member, params in items:
            truncated = None
            if duration is not None and duration < sc.duration_s:
                truncated = sc.duration_s
                sc = sc.model_copy(update={"duration_s": duration})
            if given is not None:
                _check_controllers(sc, given, "--controllers")
            if sc.name in names:
                raise BadInput(f"{path}:1:1: name: {sc.name!r} is the name of another scenario of this campaign")
            names.add(sc.name)
            ctrls = list(given) if given is not None else list(sc.controllers)
            group = family or sc.name
            groups += [(group, c) for c in ctrls if (group, c) not in groups]
            scen_info.append({"name": sc.name, "path": path, "sha256": source["sha256"], "plant": sc.plant,
                              "family": family, "member": member, "params": params,
                              "duration_s": sc.duration_s, "dt_s": sc.dt_s, "truncated_from_s": truncated,
                              "controllers": ctrls})
            for seed in seeds:
                for ctrl in ctrls:
                    rel = ts_path = None
                    if keep_timeseries:
                        rel = f"timeseries/{sc.name}/seed-{seed}/{timeseries_name(ctrl)}"
                        ts_path = str(out_dir / rel)
                    specs.append(RunSpec(len(specs), sc, seed, ctrl, ts_path, rel, engine, family, member, params))
    options = {"duration_s": duration, "engine": engine, "keep_timeseries": keep_timeseries,
               "envelope": envelope}
    return Plan(specs, groups, scen_info, seeds, given, sources, options)


def _controllers_option(text: str | None) -> list[str] | None:
    if text is None:
        return None
    given = [c.strip() for c in text.split(",") if c.strip()]
    if not given:
        raise BadInput("aftc-flight: --controllers: give at least one controller name")
    if len(set(given)) != len(given):
        raise BadInput("aftc-flight: --controllers: a controller is listed twice")
    return given


def _envelope_option(values: Sequence[str] | None) -> list[list[str]]:
    out = []
    for text in values or []:
        keys = [k.strip() for k in text.split(",") if k.strip()]
        if not 1 <= len(keys) <= 2:
            raise BadInput(f"aftc-flight: --envelope: one or two key paths separated by a comma, got {text!r}")
        out.append(keys)
    return out


def _resume_plan(args: argparse.Namespace) -> tuple[Any, Path]:
    """The plan of the campaign in ``--resume DIR``, from its campaign.json (sources, seeds, options);
    refused when a source file changed since."""
    from aftc_flight import campaign as cp

    out_dir = Path(args.resume)
    path = out_dir / cp.CAMPAIGN_FILE
    clash = [o for o, v in (("SCENARIO", args.scenarios), ("--seeds", args.seeds), ("--seed-list", args.seed_list),
                            ("--controllers", args.controllers), ("--duration", args.duration),
                            ("--out", args.out), ("--envelope", args.envelope)) if v]
    if args.keep_timeseries or args.engine != "auto" or args.force:
        clash.append("--keep-timeseries/--engine/--force")
    if clash:
        raise BadInput(f"aftc-flight: --resume: takes the scenarios and options from {path}; drop {', '.join(clash)}")
    try:
        doc = json.loads(path.read_text(encoding="utf-8"))
        sources, seeds, opts = doc["sources"], [int(s) for s in doc["seeds"]], doc["options"]
        controllers = doc.get("controllers")
    except FileNotFoundError:
        raise BadInput(f"{path}:1:1: no campaign here to resume (is {out_dir} a campaign directory?)") from None
    except (json.JSONDecodeError, KeyError, TypeError, ValueError) as exc:
        raise BadInput(f"{path}:1:1: not a resumable campaign of aftc-flight ({type(exc).__name__}: {exc})") from None
    plan = _campaign_plan([s["path"] for s in sources], seeds, controllers, opts.get("duration_s"),
                          opts.get("engine", "auto"), bool(opts.get("keep_timeseries")), out_dir,
                          opts.get("envelope") or [])
    for old, new in zip(sources, plan.sources):
        if old.get("sha256") != new["sha256"]:
            raise BadInput(f"{new['path']}:1:1: changed since the campaign in {out_dir} started (sha256 differs); "
                           "start a new campaign for it")
    return plan, out_dir


def _campaign_from_args(args: argparse.Namespace) -> tuple[Any, Path]:
    """The plan and directory of ``campaign`` (a new campaign from its files and options, or ``--resume``)."""
    from aftc_flight import campaign as cp

    if args.resume:
        return _resume_plan(args)
    if not args.scenarios:
        raise BadInput("aftc-flight: campaign: give scenario or family files (or --resume DIR)")
    seeds = _seed_list(args)
    if args.duration is not None and not args.duration > 0:
        raise BadInput(f"aftc-flight: --duration: must be > 0, got {args.duration:g}")
    given = _controllers_option(args.controllers)
    envelope = _envelope_option(args.envelope)
    out_dir = Path(args.out) if args.out else _default_out_dir("campaign")
    plan = _campaign_plan(args.scenarios, seeds, given, args.duration, args.engine, args.keep_timeseries,
                          out_dir, envelope)
    if out_dir.exists() and not out_dir.is_dir():
        raise BadInput(f"aftc-flight: --out: {out_dir} exists and is not a directory")
    held = [f for f in (cp.CAMPAIGN_FILE, cp.RUNS_FILE) if (out_dir / f).exists()]
    if held and not args.force:
        raise BadInput(f"aftc-flight: --out: {out_dir} already holds {held[0]}; resume it with --resume "
                       f"{out_dir}, choose another directory, or add --force to replace it")
    if args.force:
        for f in (cp.CAMPAIGN_FILE, cp.RUNS_FILE, cp.PARQUET_FILE):
            with contextlib.suppress(FileNotFoundError):
                (out_dir / f).unlink()
    return plan, out_dir


def _campaign_warm_guess(args: argparse.Namespace) -> list[tuple[str, str, str]]:
    """What the local workers should load before their first run (plant, controller, engine), guessed
    from the command line (or the campaign.json of ``--resume``) without loading the scenarios."""
    from aftc_flight.campaign.warmup import guess_items

    try:
        if args.resume:
            doc = json.loads((Path(args.resume) / "campaign.json").read_text(encoding="utf-8"))
            return guess_items([s["path"] for s in doc["sources"]], doc.get("controllers"),
                               (doc.get("options") or {}).get("engine", "auto"))
        return guess_items(list(args.scenarios), _controllers_option(args.controllers), args.engine)
    except (OSError, ValueError, KeyError, TypeError, BadInput):
        return []  # the plan reports what is wrong with these


def cmd_campaign(args: argparse.Namespace, argv: Sequence[str]) -> int:
    """``aftc-flight campaign``: every scenario (or family member) × seed × controller, in this process or
    on a Dask cluster, persisted as each run ends, aggregated (:mod:`aftc_flight.campaign`)."""
    from aftc_flight import campaign as cp
    from aftc_flight.campaign.execute import LocalClusterStart, configured_scheduler, start_forkserver
    from aftc_flight.campaign.session import fly_campaign

    if args.workers is not None and args.workers < 1:
        raise BadInput(f"aftc-flight: --workers: must be >= 1, got {args.workers}")
    if args.scheduler is not None and args.workers is not None:
        raise BadInput("aftc-flight: --scheduler and --workers: give one of them (the cluster has its own workers)")
    if not args.progress_interval > 0:
        raise BadInput(f"aftc-flight: --progress-interval: must be > 0, got {args.progress_interval:g}")
    scheduler = args.scheduler or (configured_scheduler() if args.workers is None else None)
    workers = 1 if args.workers is None else args.workers
    mode = "scheduler" if scheduler else ("local" if workers > 1 else "process")
    cluster = None
    if mode == "local":  # the workers' imports and kernels load, and the cluster starts, while the scenarios load
        start_forkserver(_campaign_warm_guess(args))
        cluster = LocalClusterStart(workers)
    try:
        try:
            plan, out_dir = _campaign_from_args(args)
        except _RunnerMissing as exc:
            print(str(exc), file=sys.stderr)
            return EXIT_ABNORMAL
        with StopFlag() as stop:
            outcome = fly_campaign(plan, out_dir, mode=mode, workers=workers, scheduler=scheduler,
                                   should_stop=stop.is_set, holding=stop.holding, quiet=args.quiet,
                                   progress_interval_s=args.progress_interval, argv=argv, tool_version=_version(),
                                   plots=not args.no_plots, on_note=lambda text: print(text, file=sys.stderr),
                                   cluster=cluster)
    finally:
        if cluster is not None:  # bad input, or a runner missing: no worker stays behind
            cluster.close()
    if outcome.failure:
        _err(args.quiet, outcome.failure)
    doc = outcome.document
    if not args.quiet:
        cp.print_campaign(doc)
    where = "in-process" if mode == "process" else (f"{workers} local workers" if mode == "local"
                                                     else f"scheduler {scheduler}")
    resumed = f", {outcome.reused} resumed" if outcome.reused else ""
    print(f"campaign: {out_dir / cp.CAMPAIGN_FILE}  ({len(plan.specs)} runs{resumed}, {where}, "
          f"{doc['run_info']['wall_time_s']['total']:.1f} s, status {outcome.status}); "
          f"{cp.PARQUET_FILE}" + (f", {len(outcome.written) - 1} plot(s)" if len(outcome.written) > 1 else ""))
    if outcome.status == STATUS_INTERRUPTED:
        return EXIT_INTERRUPTED
    return EXIT_ABNORMAL if outcome.status == STATUS_ERROR else EXIT_OK


def _bases_of(paths: Sequence[str]) -> dict[str, int]:
    """Real paths of the files that the given files extend (directly or not), with how many extend each."""
    from aftc_flight.scenario import ScenarioError
    from aftc_flight.scenario.loader import resolve

    from aftc_flight.scenario import family_files, is_family_file

    count: dict[str, int] = {}
    for path in paths:
        if is_family_file(path):  # a family's base file (and what it extends) is a base too
            files = family_files(path) + [path]
        else:
            try:
                files = resolve(path).files
            except ScenarioError:
                continue
        for f in files[:-1]:
            real = os.path.realpath(f)
            count[real] = count.get(real, 0) + 1
    return count


def cmd_validate(args: argparse.Namespace, argv: Sequence[str]) -> int:
    """``aftc-flight validate``: check files, one line per problem.

    A file that other given files extend is a *base*: it may leave required keys to the files that
    extend it, and everything it does give is checked. A family file has every member checked (one ok
    line with the member count).
    """
    from aftc_flight.scenario import ScenarioError, is_family_file, load_scenario

    paths: list[str] = []
    for arg in args.scenarios:  # a directory means every *.yaml below it
        paths.extend(sorted(str(p) for p in Path(arg).rglob("*.yaml")) if Path(arg).is_dir() else [arg])
    bases = _bases_of(paths)
    bad = 0
    for path in paths:
        if is_family_file(path):
            bad += _validate_family(path, args.quiet)
            continue
        try:
            sc = load_scenario(path)
        except ScenarioError as exc:
            n_children = bases.get(os.path.realpath(path), 0)
            real = [i for i in exc.issues if not (n_children and i.message == "required key is missing"
                                                  and i.file == path)]
            if real:
                bad += 1
                print("\n".join(str(i) for i in real), file=sys.stderr)
            elif not args.quiet:
                print(f"ok  {path}  (base of {n_children} scenario(s); leaves "
                      f"{', '.join(i.key for i in exc.issues)} to them)")
            continue
        try:
            issues = _runner_issues(sc, path, _runner(sc))
        except _RunnerMissing:
            issues = []  # the runner cannot be imported here: only the format is checked
        if issues:
            bad += 1
            print("\n".join(issues), file=sys.stderr)
            continue
        _print_warnings(path, sc)
        if not args.quiet:
            print(f"ok  {path}  (plant {sc.plant}, {sc.duration_s:g} s, {len(sc.faults)} fault(s), "
                  f"controllers {', '.join(sc.controllers)})")
    return EXIT_BAD_INPUT if bad else EXIT_OK


def _validate_family(path: str, quiet: bool) -> int:
    """Check a family file and every member (model, runner's ``check_scenario``, warnings): 1 if bad."""
    from aftc_flight.scenario import ScenarioError, load_family

    try:
        family = load_family(path)
    except ScenarioError as exc:
        print(str(exc), file=sys.stderr)
        return 1
    members = family.members()
    first = members[0].scenario
    try:
        check = getattr(_runner(first), "check_scenario", None)
    except _RunnerMissing:
        check = None  # the runner cannot be imported here: only the format is checked
    issues = family.check(check) if check is not None else []
    if issues:
        print("\n".join(str(i) for i in issues), file=sys.stderr)
        return 1
    for warning in family.warnings():
        print(warning, file=sys.stderr)
    if not quiet:
        plants_ = sorted({m.scenario.plant for m in members})
        print(f"ok  {path}  (family {family.name}: {len(members)} member(s), plant {', '.join(plants_)}, "
              f"{family.grid_points} grid point(s) x {family.samples} sample(s), varies {', '.join(family.vary_keys)})")
    return 0


def cmd_expand(args: argparse.Namespace, argv: Sequence[str]) -> int:
    """``aftc-flight expand FAMILY --out DIR``: write each member as ``DIR/<member>.yaml`` (an ordinary
    scenario file that stands alone) and ``DIR/family.json`` (members and their values)."""
    from aftc_flight.data import SCHEMA_DIR
    from aftc_flight.scenario import ScenarioError, is_family_file, load_family
    from aftc_flight.scenario.family import family_index, member_yaml

    path = _shipped(args.family)
    if not os.path.isfile(path):
        raise BadInput(f"{path}:1:1: file not found")
    if not is_family_file(path):
        raise BadInput(f"{path}:1:1: family: not a scenario family (a family file has a top-level `family:` "
                       "key; a scenario is run as it is)")
    try:
        family = load_family(path)
    except ScenarioError as exc:
        raise BadInput(str(exc)) from None
    out = Path(args.out)
    if out.exists() and not out.is_dir():
        raise BadInput(f"aftc-flight: --out: {out} exists and is not a directory")
    index_file = out / "family.json"
    files = {m.name: f"{m.name}.yaml" for m in family.members()}
    clash = [out / f for f in files.values() if (out / f).exists()]
    if (index_file.exists() or clash) and not args.force:
        what = index_file if index_file.exists() else clash[0]
        raise BadInput(f"aftc-flight: --out: {what} exists; choose another directory or add --force to replace "
                       "the expansion there")
    if index_file.exists():  # --force: the files of the expansion it replaces go, so no stale member stays
        with contextlib.suppress(OSError, ValueError, KeyError, TypeError):
            old = json.loads(index_file.read_text(encoding="utf-8"))
            for m in old["members"]:
                stale = out / Path(str(m["file"])).name
                if stale.suffix == ".yaml" and stale.name not in files.values():
                    stale.unlink(missing_ok=True)
    out.mkdir(parents=True, exist_ok=True)
    for m in family.members():
        (out / files[m.name]).write_text(member_yaml(family, m, SCHEMA_DIR, out), encoding="utf-8")
    index_file.write_text(json.dumps(family_index(family, files), indent=2, allow_nan=False) + "\n", encoding="utf-8")
    print(f"expanded family {family.name}: {len(family)} member(s) in {out} ({index_file})")
    return EXIT_OK


def cmd_schema(args: argparse.Namespace, argv: Sequence[str]) -> int:
    """``aftc-flight schema [--family]``: print (or write) the JSON Schema of scenario (or family) files."""
    from aftc_flight.scenario import family_json_schema, scenario_json_schema

    text = json.dumps(family_json_schema() if args.family else scenario_json_schema(), indent=2) + "\n"
    if args.out:
        Path(args.out).parent.mkdir(parents=True, exist_ok=True)
        Path(args.out).write_text(text, encoding="utf-8")
    else:
        sys.stdout.write(text)
    return EXIT_OK


def _show_campaign(args: argparse.Namespace, out: Path) -> int:
    """``aftc-flight show DIR`` on a campaign directory: its tables again, and with ``--plots`` its box
    plots and envelopes redrawn from campaign.json (no simulation)."""
    from aftc_flight import campaign as cp
    from aftc_flight.campaign.plots import write_campaign_plots
    from aftc_flight.campaign.stats import is_ended

    path = out / cp.CAMPAIGN_FILE
    try:
        doc = json.loads(path.read_text(encoding="utf-8"))
        runs, _ = doc["runs"], doc["aggregates"]
    except (json.JSONDecodeError, KeyError, TypeError) as exc:
        raise BadInput(f"{path}:1:1: not a campaign file of aftc-flight ({type(exc).__name__}: {exc})") from None
    if not args.quiet:
        cp.print_campaign(doc)
    if args.plots:
        done = [r for r in runs if is_ended(r.get("status"))]
        written = write_campaign_plots(out, done, (doc.get("options") or {}).get("envelope"))
        if not args.quiet:
            print("plots: " + (", ".join(p.name for p in written) or "none (no run ended)"))
    return EXIT_OK


def cmd_show(args: argparse.Namespace, argv: Sequence[str]) -> int:
    """``aftc-flight show DIR``: print a run directory's table again and redraw its plots (no simulation)."""
    from aftc_flight.results import RESULTS_FILE, print_comparison, read_timeseries_csv, write_plots

    out = Path(args.run_dir)
    path = out / RESULTS_FILE
    if not path.exists() and (out / "campaign.json").exists():
        return _show_campaign(args, out)
    try:
        doc = json.loads(path.read_text(encoding="utf-8"))
        scen, entries = doc["scenario"], doc["controllers"]
    except FileNotFoundError:
        raise BadInput(f"{path}:1:1: no results here (is {out} a run directory?)") from None
    except (json.JSONDecodeError, KeyError, TypeError) as exc:
        raise BadInput(f"{path}:1:1: not a results file of aftc-flight ({type(exc).__name__}: {exc})") from None
    if not args.quiet:
        print_comparison(entries, f"{scen.get('name')}  (plant {scen.get('plant')}, seed {scen.get('seed')})"
                         + (f"  [{doc.get('status')}]" if doc.get("status") != STATUS_OK else ""),
                         reference=(scen.get("resolved") or {}).get("reference"))
    if args.plots:
        results = []
        for ctrl, e in entries.items():
            if not e.get("timeseries"):
                continue
            ts = read_timeseries_csv(out / e["timeseries"])
            t = ts.pop("time_s")
            results.append(RunResult(scen.get("name", ""), scen.get("plant", ""), ctrl, e.get("status", ""),
                                     e.get("status_time_s"), e.get("message", ""), e.get("sim_time_s") or 0.0,
                                     0.0, t, ts, _events_of(e), e.get("metrics") or {}))
        written = write_plots(out, results, {c: e.get("thresholds") or {} for c, e in entries.items()},
                              {c: e.get("fdi_channels") or () for c, e in entries.items()},
                              scenario=scen.get("resolved"))
        if not args.quiet:
            print("plots: " + ", ".join(p.name for p in written))
    return EXIT_OK


def _events_of(entry: dict[str, Any]) -> list[Any]:
    """The events of a controller's ``results.json`` entry as :class:`~aftc_flight.runtime.Event` s."""
    from aftc_flight.runtime import Event

    return [Event(float(ev["t_s"]), str(ev["kind"]), str(ev.get("text", "")), ev.get("channel"),
                  str(ev.get("severity", "info"))) for ev in entry.get("events") or []]


def _aircraft() -> list[str]:
    from aftc_flight.data import AIRCRAFT_DIR as root

    if not root.is_dir():
        return []
    return sorted(p.name for p in root.iterdir() if p.is_dir() and any(p.glob("*.xml")))


def _list_lines(info: dict[str, Any], indent: str = "") -> Iterator[str]:
    """``section`` / ``  key: a, b, c`` lines of a nested listing (dicts nest, lists join with commas)."""
    for key, value in info.items():
        if isinstance(value, dict):
            yield f"{indent}{key}"
            yield from _list_lines(value, indent + "  ")
        elif isinstance(value, list):
            yield f"{indent}{key}: {', '.join(map(str, value)) or '(none)'}"
        else:
            yield f"{indent}{key}: {value}"


def _unit_keys(si_unit: str) -> str:
    """How a fault's magnitude on a channel of this unit is spelled in a scenario (``amplitude_deg``...)."""
    from aftc_flight.scenario.units import SI_SUFFIX_ALIASES

    if not si_unit:
        return "amplitude (plain number)"
    return " or ".join(f"amplitude_{u}" for u in sorted(SI_SUFFIX_ALIASES.get(si_unit, (si_unit,)),
                                                          key=lambda u: u == si_unit))


def cmd_list(args: argparse.Namespace, argv: Sequence[str]) -> int:
    """``aftc-flight list``: plants, controllers, channels, fault modes, shapes, aircraft, shipped scenarios."""
    from aftc_flight.data import SCENARIOS_DIR, shipped_scenario_names
    from aftc_flight.scenario import ACTUATOR_MODES, CHANNEL_UNITS, LINK_MODES, SENSOR_MODES
    from aftc_flight.scenario.commands import SEGMENT_TYPES
    from aftc_flight.scenario.shapes import SHAPE_TYPES

    info = {
        "plants": {
            name: {
                "title": d.title,
                "controllers": list(d.controllers),
                "default_controllers": list(d.default_controllers),
                "actuator_channels": list(d.actuator_channels),
                "sensor_channels": list(d.sensor_channels),
                "command_signals": list(d.command_signals),
                "channel_units": {c: _unit_keys(u) for c, (u, _) in CHANNEL_UNITS[name].items()},
                "default_dt_s": d.default_dt_s,
            }
            for name, d in plants.PLANTS.items()
        },
        "fault_modes": {"actuator": list(ACTUATOR_MODES), "sensor": list(SENSOR_MODES), "link": list(LINK_MODES)},
        "fault_shapes": list(SHAPE_TYPES),
        "command_segments": list(SEGMENT_TYPES),
        "aircraft": _aircraft(),
        "scenarios": {"directory": str(SCENARIOS_DIR), "names": shipped_scenario_names()},
    }
    what = args.what
    if what in ("controllers", "channels"):
        key = {"controllers": ("controllers",),
               "channels": ("actuator_channels", "sensor_channels", "channel_units")}[what]
        info = {n: {k: p[k] for k in key} for n, p in info["plants"].items()}
    elif what != "all":
        info = {what: info[what]}
    if args.json:
        print(json.dumps(info, indent=2))
        return EXIT_OK
    for line in _list_lines(info):  # plain lines, never wrapped: the output is read by eye and by grep
        print(line)
    return EXIT_OK


# ------------------------------------------------------------------------------------------ parser


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # one line, exit 2 (argparse prints usage + message)
        self.exit(EXIT_BAD_INPUT, f"{self.prog}: {message} (see {self.prog} --help)\n")


def _version() -> str:
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("aftc-flight")
    except PackageNotFoundError:
        return "unknown"


#: ``--engine`` choices: ``auto`` = the runner's default (compiled kernels where they cover the run,
#: else the Python reference), ``compiled`` (the same, named), ``python`` (always the reference).
ENGINES = ("auto", "compiled", "python")
ENGINE_HELP = ("auto (default): compiled numba kernels where they cover the run, else the Python reference; "
               "python: always the reference implementation")


def engine_kwargs(engine: str) -> dict[str, str]:
    """Keyword arguments for a runner's ``run``: none for ``auto`` (the runner's own default)."""
    return {} if engine == "auto" else {"engine": engine}


def build_parser() -> argparse.ArgumentParser:
    """The argument parser (telemetry options added when the telemetry package provides them)."""
    p = _Parser(prog="aftc-flight", description="Fly fault-injection scenarios with active fault-tolerant control.")
    p.add_argument("--version", action="version", version=f"aftc-flight {_version()}")
    sub = p.add_subparsers(dest="command", required=True, parser_class=_Parser)
    tele = _telemetry()
    add_tele = tele.add_cli_arguments if tele is not None else None

    def flying(sp: argparse.ArgumentParser) -> None:
        sp.add_argument("scenario", help="scenario YAML file, or a shipped scenario's name (aftc-flight list scenarios)")
        sp.add_argument("--out", metavar="DIR", help="run directory (default runs/<scenario>-<UTC time>/)")
        sp.add_argument("--seed", type=int, help="override the scenario's seed")
        sp.add_argument("--duration", type=float, metavar="S", help="stop after S simulated seconds (shorter runs only)")
        sp.add_argument("--force", action="store_true", help="replace the results already in --out DIR")
        sp.add_argument("--no-plots", action="store_true", help="skip the PNG plots")
        sp.add_argument("--quiet", "-q", action="store_true", help="no progress bar, no table")
        sp.add_argument("--engine", choices=ENGINES, default="auto", help=ENGINE_HELP)
        if add_tele is not None:
            add_tele(sp)

    r = sub.add_parser("run", help="run one controller on a scenario")
    flying(r)
    r.add_argument("--controller", metavar="NAME", help="controller (default: the scenario's last listed)")
    r.set_defaults(func=cmd_run)
    c = sub.add_parser("compare", help="run several controllers on identical conditions, print the table")
    flying(c)
    c.add_argument("--controllers", metavar="A,B,...", help="comma-separated (default: the scenario's list)")
    c.add_argument("--strict", action="store_true",
                   help="exit 3 when any controller diverged or crashed (default: only on a runner error)")
    c.set_defaults(func=cmd_compare)
    ca = sub.add_parser("campaign", help="Monte-Carlo runs of scenarios x seeds x controllers in parallel, aggregated")
    ca.add_argument("scenarios", nargs="*", metavar="SCENARIO", help="scenario or scenario family YAML files")
    ca.add_argument("--seeds", type=int, metavar="N", help="seeds 0..N-1 (default 10)")
    ca.add_argument("--seed-list", metavar="1,2,3", help="explicit comma-separated seeds")
    ca.add_argument("--controllers", metavar="A,B,...", help="comma-separated (default: each scenario's list)")
    ca.add_argument("--workers", type=int, metavar="N",
                    help="1 = in-process (default); N >= 2 = a local Dask cluster of N worker processes")
    ca.add_argument("--scheduler", metavar="ADDRESS",
                    help="run on an existing Dask cluster (tcp://host:8786; default: Dask's scheduler-address "
                         "configuration, e.g. DASK_SCHEDULER_ADDRESS, when --workers is not given)")
    ca.add_argument("--resume", metavar="DIR", help="fly only the runs missing from the campaign in DIR")
    ca.add_argument("--out", metavar="DIR", help="campaign directory (default runs/campaign-<UTC time>/)")
    ca.add_argument("--duration", type=float, metavar="S", help="stop every run after S simulated seconds")
    ca.add_argument("--keep-timeseries", action="store_true",
                    help="also write each run's time series CSV under DIR/timeseries/")
    ca.add_argument("--envelope", action="append", metavar="KEY[,KEY]",
                    help="family parameters of an envelope plot (repeatable; default: the first two that vary)")
    ca.add_argument("--no-plots", action="store_true", help="skip the PNG plots")
    ca.add_argument("--progress-interval", type=float, default=5.0, metavar="S",
                    help="seconds between progress lines when stderr is not a terminal (default 5)")
    ca.add_argument("--force", action="store_true", help="replace the campaign already in --out DIR")
    ca.add_argument("--quiet", "-q", action="store_true", help="no progress, no table (the results line stays)")
    ca.add_argument("--engine", choices=ENGINES, default="auto", help=ENGINE_HELP)
    ca.set_defaults(func=cmd_campaign)
    v = sub.add_parser("validate", help="check scenario and scenario family files")
    v.add_argument("scenarios", nargs="+", metavar="SCENARIO",
                   help="scenario or family files, or directories (every *.yaml below)")
    v.add_argument("--quiet", "-q", action="store_true")
    v.set_defaults(func=cmd_validate)
    e = sub.add_parser("expand", help="write a scenario family's members as scenario files")
    e.add_argument("family", metavar="FAMILY", help="family YAML file, or a shipped family's name (families/...)")
    e.add_argument("--out", metavar="DIR", required=True, help="directory for <member>.yaml and family.json")
    e.add_argument("--force", action="store_true", help="replace an expansion already in --out DIR")
    e.set_defaults(func=cmd_expand)
    s = sub.add_parser("schema", help="print the scenario (or --family: the family) JSON Schema")
    s.add_argument("--family", action="store_true", help="the JSON Schema of scenario family files")
    s.add_argument("--out", metavar="FILE", help="write to FILE instead of stdout")
    s.set_defaults(func=cmd_schema)
    sh = sub.add_parser("show", help="print a run directory's table again (and --plots: redraw its plots)")
    sh.add_argument("run_dir", metavar="DIR")
    sh.add_argument("--plots", action="store_true", help="redraw the PNG plots from the time series")
    sh.add_argument("--quiet", "-q", action="store_true")
    sh.set_defaults(func=cmd_show)
    li = sub.add_parser("list", help="plants, controllers, channels, fault modes, aircraft")
    li.add_argument("what", nargs="?", default="all",
                    choices=["all", "plants", "controllers", "channels", "fault_modes", "fault_shapes",
                             "command_segments", "aircraft", "scenarios"])
    li.add_argument("--json", action="store_true", help="machine-readable output")
    li.set_defaults(func=cmd_list)
    return p


def _shipped(arg: str) -> str:
    """A scenario argument as given, or the shipped scenario it names when no such file exists
    (``paper/aileron_triangle`` works from an installed wheel; ``aftc-flight list scenarios``)."""
    from aftc_flight.data import shipped_scenario

    if os.path.exists(arg):
        return arg
    found = shipped_scenario(arg)
    return str(found) if found is not None else arg


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point; returns the exit code."""
    argv = list(sys.argv[1:] if argv is None else argv)
    parser = build_parser()
    args = parser.parse_args(argv)
    if getattr(args, "scenario", None) is not None:
        args.scenario = _shipped(args.scenario)
    if getattr(args, "scenarios", None) is not None:
        args.scenarios = [_shipped(a) for a in args.scenarios]
    try:
        return int(args.func(args, argv))
    except BadInput as exc:
        print(str(exc), file=sys.stderr)
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        print("aftc-flight: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
    except BrokenPipeError:
        return EXIT_OK
    except Exception as exc:  # never a traceback at the user's edge unless asked for
        if os.environ.get("AFTC_DEBUG"):
            raise
        print(f"aftc-flight: internal error: {type(exc).__name__}: {exc} (AFTC_DEBUG=1 shows the traceback)",
              file=sys.stderr)
        return EXIT_ABNORMAL


if __name__ == "__main__":
    sys.exit(main())
