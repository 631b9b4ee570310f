"""Every measurement quoted in README.md and docs/ names the committed file it comes from.

A measurement is a success rate or count, a p-value, a rate or a duration, a speed ratio or an
error in radians. The paragraph, list or table that quotes one must cite an existing file of the
repository (a relative link, or a backticked path under results/, docs/ or benchmarks/ or ending
in .json / .md / .csv / .png, or the .py file of the test that asserts it or the code that sets it),
or an earlier paragraph of its section or of the section around it must, or it must say that it has
"no committed file" (figures read before results were committed, kept as history). Pages written by a command (a `clsdp ...` command line in their first lines: reports,
comparisons, bench pages) are checked by the tests that regenerate them, not here.
"""

from __future__ import annotations

import re
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
PAGES = [REPO / "README.md", *sorted((REPO / "docs").rglob("*.md"))]
MEASUREMENT = re.compile(
    r"\d+(\.\d+)? ?%|\b\d+/\d+\b|\bp = 0\.\d+|\b\d+(\.\d+)? ?(samples/s|steps/s|ms|min)\b"
    r"|\b\d+\.\d+x\b|\b0\.\d+ ?(/ ?0\.\d+ ?)?rad\b|\bof (20|50|100)\b"
)
CITATION = re.compile(
    r"\]\(<?([^)#\s>]+)[^)]*\)|`([^`\s]+\.(?:json|md|csv|png|py))`|`((?:results|docs|benchmarks)/[^`\s]*)`"
)
FENCE = re.compile(r"^(```|~~~).*?^\1[^\n]*$", re.M | re.S)
HEADING = re.compile(r"(#{1,6})\s")


def written_by_a_command(text: str) -> bool:
    head = "\n".join(text.splitlines()[:6])
    return "`clsdp " in head


def cites_a_file(block: str, page: Path) -> bool:
    for found in CITATION.finditer(block):
        target = next(group for group in found.groups() if group)
        if target.startswith(("http:", "https:", "mailto:")):
            continue
        if any(base.joinpath(target).exists() or list(base.glob(target)) for base in (page.parent, REPO)):
            return True
    return False


def uncited_measurements(page: Path) -> list[str]:
    """The blocks of `page` that quote a measurement with no cited file in reach (first 120 characters)."""
    text = FENCE.sub("", page.read_text())
    if written_by_a_command(text):
        return []
    cited_at: dict[int, bool] = {}  # heading level -> a file cited so far in that open section
    uncited = []
    for block in re.split(r"\n\s*\n", text):
        if heading := HEADING.match(block):
            level = len(heading[1])
            cited_at = {k: v for k, v in cited_at.items() if k < level}
            cited_at[level] = cites_a_file(block, page)
            continue
        cites = cites_a_file(block, page)
        if cites and cited_at:
            cited_at[max(cited_at)] = True
        in_reach = any(v for k, v in cited_at.items() if k >= 2)  # a page's title section covers nothing
        admitted = "no committed file" in " ".join(block.split())
        if MEASUREMENT.search(block) and not (cites or in_reach or admitted):
            uncited.append(" ".join(block.split())[:120])
    return uncited


@pytest.mark.parametrize("page", PAGES, ids=lambda p: str(p.relative_to(REPO)))
def test_every_measurement_names_its_file(page: Path) -> None:
    uncited = uncited_measurements(page)
    assert not uncited, f"{page.relative_to(REPO)}: measurements without a cited file:\n" + "\n".join(uncited)


def test_the_check_finds_an_uncited_figure_and_accepts_cited_ones(tmp_path: Path) -> None:
    (tmp_path / "run.json").write_text("{}")
    page = tmp_path / "page.md"
    page.write_text(
        "# Title\n\nA tool that succeeds in 94 % of episodes.\n\n"
        "## Cited\n\nFrom [the run](run.json).\n\nIt succeeds in 9/50 episodes.\n\n"
        "## Uncited\n\nIt runs at 120 samples/s.\n\n### Cited in place\n\n0.02 rad (`run.json`).\n"
    )
    uncited = uncited_measurements(page)
    assert uncited == ["A tool that succeeds in 94 % of episodes.", "It runs at 120 samples/s."]
    page.write_text("# Report\n\n`clsdp report --results r --out x`\n\n9/50\n")
    assert uncited_measurements(page) == []
