"""The README and the docs hold together: every relative link in README.md and docs/**/*.md resolves (to a
file or folder of the repository and, into a Markdown page, to one of its headings), and every `clsdp`
command has a usage page under docs/usage/."""

from __future__ import annotations

import re
from pathlib import Path
from urllib.parse import unquote

import pytest

from clsdp.cli import COMMANDS

REPO = Path(__file__).resolve().parents[1]
PAGES = [REPO / "README.md", *sorted((REPO / "docs").rglob("*.md"))]
LINK = re.compile(r"\[[^\]]*\]\(\s*<?([^)\s>]+)>?(?:\s+\"[^\"]*\")?\s*\)")
"""Inline Markdown links and images: the target, without an optional title."""
FENCE = re.compile(r"^(```|~~~).*?^\1[^\n]*$", re.M | re.S)


def _links(page: Path) -> list[str]:
    """Relative link targets of `page` outside fenced code blocks (http(s), mailto and `#anchor` left out)."""
    text = FENCE.sub("", page.read_text())
    return [t for t in LINK.findall(text) if not re.match(r"[a-z][a-z0-9+.-]*:|#", t)]


def _slug(heading: str) -> str:
    """GitHub's anchor of a heading: its text lower-cased, punctuation dropped, spaces to hyphens."""
    text = re.sub(r"\[([^\]]*)\]\([^)]*\)", r"\1", heading)  # a link in a heading keeps its text
    text = re.sub(r"[^\w\- ]", "", text.replace("`", "").strip().lower())
    return text.replace(" ", "-")


def _anchors(page: Path) -> set[str]:
    """Every heading anchor of a Markdown page, repeated headings numbered as GitHub does (-1, -2, ...)."""
    seen: dict[str, int] = {}
    anchors = set()
    for line in FENCE.sub("", page.read_text()).splitlines():
        if found := re.match(r"#{1,6}\s+(.*?)\s*#*\s*$", line):
            slug = _slug(found[1])
            anchors.add(f"{slug}-{seen[slug]}" if slug in seen else slug)
            seen[slug] = seen.get(slug, 0) + 1
    return anchors


@pytest.mark.parametrize("page", PAGES, ids=lambda p: str(p.relative_to(REPO)))
def test_every_relative_link_resolves(page: Path) -> None:
    broken = []
    for target in _links(page):
        path, _, anchor = unquote(target).partition("#")
        resolved = (page.parent / path).resolve() if path else page
        if not resolved.exists():
            broken.append(f"{target} (no {resolved.relative_to(REPO) if resolved.is_relative_to(REPO) else resolved})")
        elif anchor and resolved.suffix == ".md" and anchor not in _anchors(resolved):
            broken.append(f"{target} (no heading #{anchor} in {resolved.relative_to(REPO)})")
    assert not broken, f"{page.relative_to(REPO)}: broken links:\n" + "\n".join(broken)


def test_the_link_check_sees_links_and_skips_code_and_urls(tmp_path: Path) -> None:
    page = tmp_path / "page.md"
    page.write_text("# A `code` heading: here\n[a](b.md) ![c](d/e.png \"title\") [u](https://x.org/y) [s](#top)\n"
                    "```bash\n[not](a-link.md)\n```\n## Again\n## Again\n")
    assert _links(page) == ["b.md", "d/e.png"]
    assert _anchors(page) == {"a-code-heading-here", "again", "again-1"}


def test_every_command_has_a_usage_page() -> None:
    usage = " ".join(p.read_text() for p in sorted((REPO / "docs" / "usage").glob("*.md")))
    missing = [name for name in COMMANDS if f"clsdp {name}" not in usage]
    assert not missing, f"commands no page of docs/usage/ mentions: {missing}"


TEST_REFERENCE = re.compile(r"\b(tests/[\w/]+\.py)(?:::(\w+))?")


@pytest.mark.parametrize("page", PAGES, ids=lambda p: str(p.relative_to(REPO)))
def test_every_test_the_docs_name_exists(page: Path) -> None:
    """`tests/x/test_y.py[::test_name]` in a page names a test file (and a test in it) that exists."""
    missing = []
    for path, name in TEST_REFERENCE.findall(page.read_text()):
        file = REPO / path
        if not file.is_file() or (name and not re.search(rf"^\s*(async )?def {name}\b|^class {name}\b",
                                                         file.read_text(), re.M)):
            missing.append(f"{path}::{name}" if name else path)
    assert not missing, f"{page.relative_to(REPO)} names tests that do not exist: {missing}"
