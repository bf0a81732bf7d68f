"""The docs pages that the code, the tests and the README cite exist, and the
docs' relative links resolve (the derivations live in docs/)."""

from __future__ import annotations

import re
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
SOURCES = sorted(
    [p for folder in ("finite_screw", "validation", "tests", "docs") for p in (REPO / folder).rglob("*")
     if p.suffix in (".py", ".md") and "__pycache__" not in p.parts]
    + [REPO / "README.md"])
CITED = re.compile(r"docs/([A-Za-z0-9_]+\.md)")
LINK = re.compile(r"\]\(([^)#\s]+)(?:#[^)]*)?\)")


def _rel(path: Path) -> str:
    return str(path.relative_to(REPO))


def test_cited_docs_exist():
    missing = {}
    for path in SOURCES:
        names = {n for n in CITED.findall(path.read_text(encoding="utf-8")) if not (REPO / "docs" / n).is_file()}
        if names:
            missing[_rel(path)] = sorted(names)
    assert not missing, f"cited docs that do not exist: {missing}"


def test_relative_links_of_the_docs_resolve():
    broken = []
    for path in (p for p in SOURCES if p.suffix == ".md"):
        broken += [f"{_rel(path)}: {t}" for t in LINK.findall(path.read_text(encoding="utf-8"))
                   if "://" not in t and not (path.parent / t).exists()]
    assert not broken, f"broken links: {broken}"
