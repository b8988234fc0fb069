"""A first run says what it is doing: compiling (once, how long), and piped, a line per flight."""

from __future__ import annotations

import numba

from aftc_flight import cli
from aftc_flight.compile_notice import START_TEXT, announce_compilation


def test_announce_compilation_only_when_numba_compiles():
    lines: list[str] = []
    with announce_compilation(lines.append) as stats:
        numba.njit(cache=False)(lambda x: 2.0 * x)(1.0)
        numba.njit(cache=False)(lambda x: 3.0 * x)(1.0)
    assert lines[0] == START_TEXT and len(lines) == 2  # announced once, then the time it took
    assert lines[1].startswith("compiled the kernels in") and stats["compile_s"] > 0.0
    ready = numba.njit(cache=False)(lambda x: x)
    ready(1.0)
    quiet: list[str] = []
    with announce_compilation(quiet.append) as stats:
        ready(2.0)  # already compiled: nothing to say
    assert quiet == [] and stats["compile_s"] == 0.0


def test_piped_run_says_compiling_and_each_flight(fake, make_scenario, tmp_path, capsys):
    sc = make_scenario("compile")
    assert cli.main(["compare", str(sc), "--out", str(tmp_path / "o")]) == 0
    err = capsys.readouterr().err  # capsys: stderr is not a terminal, as when piped
    assert "aftc-flight: " + START_TEXT in err and "compiled the kernels in" in err
    assert "aftc-flight: lqr: flying 4 s of simulated time" in err and "aftc-flight: resilient: " in err
    assert cli.main(["compare", str(sc), "--out", str(tmp_path / "q"), "--quiet"]) == 0
    assert capsys.readouterr().err == ""
    assert cli.main(["compare", str(sc), "--out", str(tmp_path / "p"), "--engine", "python"]) == 0
    assert START_TEXT not in capsys.readouterr().err  # the reference engine compiles nothing
