"""What is committed stays small: a size per file, a budget for docs/, at most two videos per results cell.

The budget is stated in docs/results/README.md ("Size budget"); raise it there and here together.
"""

from __future__ import annotations

import shutil
import subprocess
from collections import Counter
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
MAX_FILE_BYTES = 1_000_000
"""Any committed file but shipped weights."""
MAX_WEIGHTS_BYTES = 8_000_000
"""One `*.safetensors` file of a shipped team under pretrained/."""
MAX_DOCS_BYTES = 30_000_000
"""Everything committed under docs/ together."""
MAX_VIDEOS_PER_CELL = 2


def _tracked() -> dict[str, int]:
    """Committed (tracked) path -> size in bytes, files deleted in the working tree left out."""
    if shutil.which("git") is None or not (REPO / ".git").exists():
        pytest.skip("needs a git checkout (the budget is about committed files)")
    names = subprocess.run(["git", "-C", str(REPO), "ls-files", "-z"], capture_output=True, check=True).stdout
    paths = [p for p in names.decode().split("\0") if p]
    return {p: (REPO / p).stat().st_size for p in paths if (REPO / p).is_file()}


def test_no_committed_file_is_over_its_size() -> None:
    tracked = _tracked()
    too_big = {p: s for p, s in tracked.items()
               if s > (MAX_WEIGHTS_BYTES if p.startswith("pretrained/") and p.endswith(".safetensors") else MAX_FILE_BYTES)}
    assert not too_big, f"committed files over the size budget (docs/results/README.md): {too_big}"


def test_docs_stay_within_their_budget() -> None:
    docs = sum(s for p, s in _tracked().items() if p.startswith("docs/"))
    assert docs <= MAX_DOCS_BYTES, f"docs/ holds {docs / 1e6:.1f} MB, over its {MAX_DOCS_BYTES / 1e6:.0f} MB budget"


def test_results_cells_keep_at_most_two_videos() -> None:
    cells = Counter(str(Path(p).parent) for p in _tracked() if p.startswith("docs/") and p.endswith(".mp4"))
    crowded = {cell: n for cell, n in cells.items() if n > MAX_VIDEOS_PER_CELL}
    assert not crowded, f"results cells with more than {MAX_VIDEOS_PER_CELL} committed videos: {crowded}"
