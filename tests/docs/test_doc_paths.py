"""The README and docs/ARCHITECTURE.md name files that exist: every `path/like/this.py` (or `.md`,
`.yaml`, `.json`, or a directory ending in `/`) in backticks, and every relative Markdown link."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
DOCS = [REPO / "README.md", REPO / "docs" / "ARCHITECTURE.md"]
PATH_RE = re.compile(r"`([A-Za-z0-9_./-]+/[A-Za-z0-9_./*-]*)(?:::[A-Za-z_.]+)?`")
LINK_RE = re.compile(r"\]\(([^)#:]+)\)")


def _named_paths(text: str) -> list[str]:
    out = []
    for m in PATH_RE.finditer(text):
        p = m.group(1)
        if p.startswith(("runs/", "DIR/", "/")) or "<" in p or p.count("/") == 0:
            continue
        if p.endswith((".py", ".md", ".yaml", ".json", ".toml", ".txt")) or p.endswith("/"):
            out.append(p)
    out += [m.group(1) for m in LINK_RE.finditer(text)]
    return out


@pytest.mark.parametrize("doc", DOCS, ids=lambda p: p.name)
def test_named_paths_exist(doc):
    text = doc.read_text(encoding="utf-8")
    missing = []
    for p in _named_paths(text):
        bases = [REPO, doc.parent, REPO / "aftc_flight"]
        if "*" in p:
            if not any(list(b.glob(p)) for b in bases):
                missing.append(p)
        elif not any((b / p).exists() for b in bases):
            missing.append(p)
    assert not missing, f"{doc.name} names paths that do not exist: {missing}"
