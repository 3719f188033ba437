"""Citations in the repository point at files it holds.

* No tracked text file names the physics notes or the paper's text file that lived outside
  the repository; what the docstrings need from them is in ``docs/physics.md``.
* Every ``docs/<page>.md`` a module, test or script names exists, and every
  ``docs/<page>.md, section "<heading>"`` names a heading of that page.
"""

from __future__ import annotations

import re
import subprocess
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
#: Files outside the repository that docstrings once cited (spelled in two parts so that this
#: test does not name them itself).
EXTERNAL = ("PHYSICS" + "_NOTES", "nlg_free_play_shimmy" + "_paper")
#: ``docs/<page>.md`` optionally followed by ``, section "<heading>"`` (across line breaks).
CITATION = re.compile(r'docs/([\w./-]+?\.md)(?:,\s+section\s+"([^"]+)")?')
#: The old numbered references into the notes ("notes 4.3", "notes section 5", "PHYSICS ... 4.1").
NUMBERED = re.compile(r"(?i)\bnotes'?\s+(?:section\s+)?\d")


def _tracked() -> list[Path]:
    try:
        out = subprocess.run(["git", "ls-files", "-z"], cwd=REPO, capture_output=True, check=True, timeout=60)
    except (OSError, subprocess.CalledProcessError):
        pytest.skip("not a git checkout")
    # this file holds the patterns it looks for, and pages made up for the checker's own tests
    return [REPO / p for p in out.stdout.decode().split("\0") if p and REPO / p != Path(__file__).resolve()]


def _text(path: Path) -> str | None:
    try:
        data = path.read_bytes()
    except OSError:  # listed but deleted in the work tree
        return None
    if b"\0" in data:
        return None
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError:
        return None


def headings(markdown: str) -> set[str]:
    """The ATX headings of a markdown page (outside code fences), whitespace-normalised."""
    out, fence = set(), False
    for line in markdown.splitlines():
        if line.lstrip().startswith("```"):
            fence = not fence
        elif not fence and (m := re.match(r"#{1,6}\s+(.+?)\s*#*\s*$", line)):
            out.add(" ".join(m.group(1).split()))
    return out


def bad_citations(text: str, docs: Path) -> list[str]:
    """The ``docs/...`` citations of ``text`` whose page or section does not exist under ``docs``."""
    bad = []
    for m in CITATION.finditer(text):
        page = docs / m.group(1)
        if not page.is_file():
            bad.append(f"docs/{m.group(1)}: no such page")
            continue
        if m.group(2) is not None:
            section = " ".join(m.group(2).replace("#", " ").split())  # a section name may wrap in a comment
            if section not in headings(page.read_text(encoding="utf-8")):
                bad.append(f'docs/{m.group(1)}, section "{section}": no such heading')
    return bad


def test_no_tracked_file_names_a_file_outside_the_repository() -> None:
    files = _tracked()
    assert any(p.name == "physics.md" for p in files)
    hits = [f"{p.relative_to(REPO)}: {name}" for p in files if (t := _text(p)) is not None
            for name in EXTERNAL if name in t]
    assert hits == []


def test_no_numbered_references_into_the_old_notes() -> None:
    hits = [f"{p.relative_to(REPO)}: {m.group(0)!r}" for p in _tracked() if p.suffix == ".py"
            and (t := _text(p)) is not None for m in NUMBERED.finditer(t)]
    assert hits == []


def test_cited_docs_pages_and_sections_exist() -> None:
    sources = [p for p in _tracked() if p.suffix == ".py"]
    cited = [(p, t) for p in sources if (t := _text(p)) is not None and "docs/" in t]
    assert any(p.name == "newmark.py" for p, _ in cited)  # the scan sees the physics' citations
    bad = [f"{p.relative_to(REPO)}: {b}" for p, t in cited for b in bad_citations(t, REPO / "docs")]
    assert bad == []


def test_the_citation_check_finds_a_missing_page_or_heading(tmp_path: Path) -> None:
    (tmp_path / "page.md").write_text("# Title\n\n## A section\n\n```\n## not a heading\n```\n")
    assert headings((tmp_path / "page.md").read_text()) == {"Title", "A section"}
    text = ('see docs/page.md, section "A section"; docs/page.md, section\n    "A\n    section";\n'
            '# docs/page.md, section "A\n# section"\n'
            'docs/page.md, section "not a heading"; docs/missing.md; docs/page.md')
    assert bad_citations(text, tmp_path) == ['docs/page.md, section "not a heading": no such heading',
                                             "docs/missing.md: no such page"]
