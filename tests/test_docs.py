"""The documentation: the README is a front door, and every reference resolves inside the repository.

Relative links in ``README.md`` and ``docs/`` must name files that exist; the code
and the docs must not point at notes outside the repository (a sibling ``shared``
folder, "DESIGN section N", an issue tracker's "issue N"), which a reader of the
repository cannot open.
"""

from __future__ import annotations

import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
DOCS = sorted([ROOT / "README.md", *(ROOT / "docs").rglob("*.md")])
SOURCES = sorted(
    p
    for folder in ("dele_wbc", "policy", "examples", "benchmarks", "tests", "robots", "docs", ".ci")
    for p in (ROOT / folder).rglob("*")
    if p.is_file() and p.suffix in {".py", ".md", ".toml", ".txt", ""} and "__pycache__" not in p.parts
) + [ROOT / "README.md", ROOT / "pyproject.toml"]
LINK = re.compile(r"\]\(([^)\s]+)\)")
OUTSIDE = {
    "a path to the shared notes": re.compile(r"\.\./shared\b"),
    "a design-notes section": re.compile(r"\bDESIGN(?:\.md)? section\b"),
    "an issue number": re.compile(r"\bissues? #?\d+\b", re.IGNORECASE),
}


def links(path: Path) -> list[str]:
    """The relative link targets of a markdown file, without their #anchors."""
    targets = (m.group(1) for m in LINK.finditer(path.read_text()))
    return [t.split("#", 1)[0] for t in targets if not re.match(r"^(?:[a-z]+:|#)", t)]


@pytest.mark.parametrize("doc", DOCS, ids=lambda p: str(p.relative_to(ROOT)))
def test_every_relative_link_names_a_file_of_the_repository(doc):
    missing = [t for t in links(doc) if not (doc.parent / t).resolve().exists()]
    assert not missing, f"{doc.relative_to(ROOT)} links to files that do not exist: {missing}"
    outside = [t for t in links(doc) if ROOT not in (doc.parent / t).resolve().parents]
    assert not outside, f"{doc.relative_to(ROOT)} links outside the repository: {outside}"


def test_no_reference_leaves_the_repository():
    found = [
        f"{p.relative_to(ROOT)}:{n}: {what}"
        for p in SOURCES
        if p != Path(__file__).resolve()
        for n, line in enumerate(p.read_text(errors="replace").splitlines(), 1)
        for what, pattern in OUTSIDE.items()
        if pattern.search(line)
    ]
    assert not found, "\n".join(found)


def test_the_readme_is_a_front_door():
    text = (ROOT / "README.md").read_text()
    assert len(text.splitlines()) <= 200
    picture = re.search(r"!\[[^\]]*\]\(([^)]+)\)", text)
    assert picture and text.index(picture.group(0)) < text.index("## The commands")
    assert (ROOT / picture.group(1)).stat().st_size <= 2 * 1024 * 1024
    commands = text[text.index("## The commands") :].split("```")[1]
    assert "pip install -e" in commands and "examples/run_door.py" in commands and "pytest" in commands
    assert "python -m pytest -q" in (ROOT / ".ci" / "run").read_text(), "CI runs the README's test command"
