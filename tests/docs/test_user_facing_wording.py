"""What a user reads (printed tables, help texts, error messages) speaks of the product, never of our
issue tracker ("issue-4 target"): every string literal that reaches ``print``/``argparse`` help in the
scripts, benchmarks and CLI is checked."""

from __future__ import annotations

import ast
import re
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
FILES = sorted([*REPO.glob("scripts/*.py"), *REPO.glob("benchmarks/*.py"), REPO / "aftc_flight" / "cli.py",
                REPO / "pemfc_lfc" / "table61.py"])
INTERNAL = re.compile(r"\bissues?[- ]?\d+\b|\bthe issue\b|\bissue's\b", re.I)


def _user_strings(tree: ast.AST) -> list[tuple[int, str]]:
    out = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Call):
            name = getattr(node.func, "id", getattr(node.func, "attr", ""))
            if name in ("print", "add_argument", "add_parser", "ArgumentParser", "_err", "BadInput", "write"):
                for sub in ast.walk(node):
                    if isinstance(sub, ast.Constant) and isinstance(sub.value, str):
                        out.append((sub.lineno, sub.value))
    return out


@pytest.mark.parametrize("path", FILES, ids=lambda p: p.relative_to(REPO).as_posix())
def test_no_tracker_wording_in_output(path):
    tree = ast.parse(path.read_text(encoding="utf-8"))
    bad = [(ln, s) for ln, s in _user_strings(tree) if INTERNAL.search(s)]
    doc = ast.get_docstring(tree) or ""  # a script's docstring is its --help / usage text
    if INTERNAL.search(doc):
        bad.append((1, INTERNAL.search(doc).group(0)))
    assert not bad, f"{path.name}: {bad}"
