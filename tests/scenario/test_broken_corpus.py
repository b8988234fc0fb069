"""Every broken scenario gives one line ``file:LINE:COL: key: message`` at the right line, exit 2, no traceback."""

from __future__ import annotations

import os
import subprocess
import sys

import pytest

from aftc_flight import cli
from aftc_flight.scenario import ScenarioError, load_scenario

from .conftest import BROKEN_DIR, REPO, broken_cases

CASES = broken_cases()


def test_corpus_is_large_enough():
    assert len(CASES) >= 30


@pytest.mark.parametrize("path,efile,eline,fragment", CASES, ids=[c[0].stem for c in CASES])
def test_broken_file_points_at_the_line(path, efile, eline, fragment, capsys):
    rel = os.path.relpath(path, REPO)
    cwd = os.getcwd()
    os.chdir(REPO)
    try:
        with pytest.raises(ScenarioError) as info:
            load_scenario(rel)
        code = cli.main(["validate", rel])
    finally:
        os.chdir(cwd)
    issues = info.value.issues
    assert len(issues) == 1, str(info.value)
    issue = issues[0]
    want_file = rel if efile is None else os.path.normpath(os.path.join(os.path.dirname(rel), efile))
    assert issue.file == want_file
    assert issue.line == eline, str(issue)
    assert fragment in str(issue)
    assert str(issue).startswith(f"{want_file}:{eline}:{issue.col}: ")
    assert code == cli.EXIT_BAD_INPUT
    err = capsys.readouterr().err
    assert err.strip() == str(issue)
    assert "Traceback" not in err


def test_validate_whole_corpus_in_a_subprocess():
    """The installed command: exit 2, one line per broken file, never a traceback."""
    files = [os.path.relpath(c[0], REPO) for c in CASES]
    proc = subprocess.run([sys.executable, "-m", "aftc_flight.cli", "validate", *files], cwd=REPO,
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == len(CASES)
    assert "Traceback" not in proc.stderr
    for line, (path, efile, eline, _) in zip(lines, CASES):
        assert f".yaml:{eline}:" in line, line


def test_corpus_directory_has_only_expected_helpers():
    helpers = sorted(p.name for p in (BROKEN_DIR / "bases").glob("*.yaml"))
    assert helpers == ["bad_base.yaml", "loop_b.yaml"]


# ------------------------------------------------------------------ scenario families (tests/broken_scenarios/families)

FAMILY_DIR = BROKEN_DIR / "families"


def _family_cases() -> list[tuple]:
    from .conftest import _EXPECT

    out = []
    for path in sorted(FAMILY_DIR.glob("*.yaml")):
        m = _EXPECT.match(path.read_text(encoding="utf-8").splitlines()[0])
        assert m, f"{path.name}: first line must be '# expect: [FILE:]LINE: fragment'"
        out.append((path, m["file"], int(m["line"]), m["fragment"]))
    return out


FAMILY_CASES = _family_cases()


def test_family_corpus_is_large_enough():
    assert len(FAMILY_CASES) >= 25


@pytest.mark.parametrize("path,efile,eline,fragment", FAMILY_CASES, ids=[c[0].stem for c in FAMILY_CASES])
def test_broken_family_points_at_the_line(path, efile, eline, fragment, capsys):
    from aftc_flight.scenario import is_family_file, load_family

    rel = os.path.relpath(path, REPO)
    cwd = os.getcwd()
    os.chdir(REPO)
    try:
        assert is_family_file(rel)
        with pytest.raises(ScenarioError) as info:
            load_family(rel)
        code = cli.main(["validate", rel])
        run_code = cli.main(["expand", rel, "--out", os.path.join(str(path.parent), "never-written")])
    finally:
        os.chdir(cwd)
    issues = info.value.issues
    assert len(issues) == 1, str(info.value)
    issue = issues[0]
    want_file = rel if efile is None else os.path.normpath(os.path.join(os.path.dirname(rel), efile))
    assert (issue.file, issue.line) == (want_file, eline), str(issue)
    assert fragment in str(issue)
    assert str(issue).startswith(f"{want_file}:{eline}:{issue.col}: ")
    assert code == run_code == cli.EXIT_BAD_INPUT
    err = capsys.readouterr().err
    assert err.strip().splitlines() == [str(issue), str(issue)]  # validate, then expand
    assert "Traceback" not in err
    assert not (path.parent / "never-written").exists()


def test_validate_whole_family_corpus_in_a_subprocess():
    files = [os.path.relpath(c[0], REPO) for c in FAMILY_CASES]
    proc = subprocess.run([sys.executable, "-m", "aftc_flight.cli", "validate", *files], cwd=REPO,
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2
    assert "Traceback" not in proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == len(FAMILY_CASES)
    for line, (path, efile, eline, _) in zip(lines, FAMILY_CASES):
        assert f".yaml:{eline}:" in line, line
