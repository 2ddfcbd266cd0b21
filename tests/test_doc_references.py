"""The repository stands alone: every link and file its pages name exists, and nothing cites notes outside it.

README.md and docs/ are checked for markdown links (relative targets must exist, `#anchors` must be
headings of their page) and for repository paths in backticks (`bt_nav/...`, `trees/...`; a glob must
match something). Every `docs/design.md#section` reference anywhere must name a section of that page, and
no file may cite the design notes or the paper by a path a clone of the repository does not have.
"""

from __future__ import annotations

import re
from collections.abc import Iterator
from pathlib import Path

import pytest

ROOT = Path(__file__).parents[1]
PAGES = sorted([ROOT / "README.md", *(ROOT / "docs").rglob("*.md")])
TOP_LEVEL = ("bt_nav", "benchmarks", "docs", "tests", "trees")
"""A path in backticks that starts with one of these names a file of the repository."""
SKIPPED_DIRS = {"__pycache__", "build", "out", "runs"}
"""Folders of build and run outputs (.gitignore's), besides hidden ones and *.egg-info."""
OUTSIDE = re.compile(r"\bDESIGN\b|\.\./shared\b|\bshared/(?:DESIGN|paper|reference)|\bpaper\.tex\b")
"""A citation of the project's design notes or paper by a path outside the repository."""
_LINK = re.compile(r"!?\[[^\]]*\]\(([^)\s]+)(?:\s+\"[^\"]*\")?\)")
_CODE = re.compile(r"`([^`\n]+)`")
_FENCE = re.compile(r"^```.*?^```", flags=re.DOTALL | re.MULTILINE)


def slug(heading: str) -> str:
    """GitHub's anchor for a heading: lower case, punctuation dropped, spaces as hyphens."""
    text = re.sub(r"[`*_]{2,}|[`*]", "", heading.strip().lower())
    return re.sub(r"[^\w\- ]", "", text).replace(" ", "-")


def anchors(page: Path) -> set[str]:
    """The anchors of a markdown page's headings (outside code blocks)."""
    text = _FENCE.sub("", page.read_text(encoding="utf-8"))
    return {slug(line.lstrip("#")) for line in text.splitlines() if re.match(r"#{1,6} ", line)}


def repository_files() -> Iterator[Path]:
    """Every text file of the repository, outside hidden folders and build or run outputs."""
    for path in sorted(ROOT.rglob("*")):
        parts = path.relative_to(ROOT).parts
        if any(p.startswith(".") or p in SKIPPED_DIRS or p.endswith(".egg-info") for p in parts[:-1]):
            continue
        if path.is_file() and path != Path(__file__):
            try:
                path.read_text(encoding="utf-8")
            except UnicodeDecodeError:
                continue  # a binary file: a checkpoint, an image
            yield path


def _prose(page: Path) -> str:
    """The page's text with fenced code blocks blanked (their lines kept, for line numbers)."""
    text = page.read_text(encoding="utf-8")
    return _FENCE.sub(lambda block: "\n" * block.group(0).count("\n"), text)


def _line(text: str, index: int) -> int:
    return text.count("\n", 0, index) + 1


@pytest.mark.parametrize("page", PAGES, ids=lambda page: str(page.relative_to(ROOT)))
def test_every_relative_link_of_a_page_exists(page: Path) -> None:
    text, missing = _prose(page), []
    for match in _LINK.finditer(text):
        target = match.group(1)
        if re.match(r"[a-z]+:", target):
            continue  # https:, mailto:
        path_text, _, anchor = target.partition("#")
        path = (page.parent / path_text).resolve() if path_text else page
        where = f"{page.relative_to(ROOT)}:{_line(text, match.start())}: {target}"
        if not path.exists():
            missing.append(f"{where}: no such file")
        elif anchor and path.suffix == ".md" and anchor not in anchors(path):
            missing.append(f"{where}: no such heading")
    assert missing == []


@pytest.mark.parametrize("page", PAGES, ids=lambda page: str(page.relative_to(ROOT)))
def test_every_repository_path_a_page_names_exists(page: Path) -> None:
    text, missing = _prose(page), []
    for match in _CODE.finditer(text):
        span = match.group(1).strip().split("#")[0].rstrip(":,.")
        named = span.endswith("/") or "." in span.rsplit("/", 1)[-1] or "*" in span  # a file, folder or glob
        if not named or " " in span or span.split("/")[0] not in TOP_LEVEL or re.search(r"[<>{}]", span):
            continue  # not a path (a Gymnasium id), one outside the repository, or one with placeholders
        found = any(ROOT.glob(span)) if "*" in span else (ROOT / span).exists()
        if not found:
            missing.append(f"{page.relative_to(ROOT)}:{_line(text, match.start())}: `{span}` does not exist")
    assert missing == []


def test_every_design_reference_names_a_section_of_docs_design() -> None:
    sections = anchors(ROOT / "docs" / "design.md")
    wrong = [
        f"{path.relative_to(ROOT)}: docs/design.md#{anchor}"
        for path in repository_files()
        for anchor in re.findall(r"docs/design\.md#([\w-]+)", path.read_text(encoding="utf-8"))
        if anchor not in sections
    ]
    assert wrong == []


def test_no_file_cites_notes_outside_the_repository() -> None:
    citing = [
        f"{path.relative_to(ROOT)}:{number}: {line.strip()}"
        for path in repository_files()
        for number, line in enumerate(path.read_text(encoding="utf-8").splitlines(), start=1)
        if OUTSIDE.search(line)
    ]
    assert citing == [], "cite docs/design.md (a section of it) instead"
