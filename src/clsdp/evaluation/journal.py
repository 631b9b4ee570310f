"""The finished episodes of an evaluation that has not written its results file yet, so that a killed
`clsdp eval` resumes where it stopped.

Episodes depend only on their seeds (`clsdp.evaluation.rollout`), so an evaluation can be split
across runs: each finished episode is appended, as one JSON line, to `<out>.partial.jsonl` beside
the results file, after a first line naming the evaluation (its arguments but the worker count,
the package's code version, `provenance.package_tree`, so that a commit of docs or results
leaves it, and the files each deployed policy loads, its config and EMA weights, with their size
and SHA-256, so that checkpoints copied to another machine, or exported by `clsdp export` and put
back in the run's layout, keep it and retrained ones do not). A
later run of the same evaluation reads the episodes back and rolls out only the other seeds; a
journal of another evaluation (other arguments, code or weights) is set aside and the evaluation
starts over, saying which entry differs. The journal is removed once the results file is written.
A line cut short by a kill is ignored.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import os
from pathlib import Path
from typing import Any

from clsdp.config import dict_differences
from clsdp.evaluation.results import Episode
from clsdp.runs.layout import CONFIG_FILE, EMA_FILE

DEPLOYED_FILES = (CONFIG_FILE, EMA_FILE)
"""What evaluation reads from a checkpoint folder: the files `clsdp export` ships."""

SCHEMA = "clsdp.eval_journal/3"
"""/1 named weights files by modification time, /2 every file of a checkpoint folder (training state
included): such a journal is set aside."""


def journal_path(results_file: Path) -> Path:
    """Where the evaluation writing `results_file` keeps its finished episodes."""
    return results_file.with_name(results_file.name + ".partial.jsonl")


def weights_identity(checkpoints: list[Path]) -> dict[str, dict[str, int | str]]:
    """The files a deployed policy loads from each checkpoint folder (config, EMA weights) -> their size
    and content digest (a retrained or replaced checkpoint differs; a copy or an export does not)."""
    return _file_digests([checkpoint / name for checkpoint in checkpoints for name in DEPLOYED_FILES])


def _file_digests(files: list[Path]) -> dict[str, dict[str, int | str]]:
    digests = {}
    for f in files:
        digest = hashlib.sha256()
        with f.open("rb") as handle:
            for block in iter(lambda: handle.read(1 << 20), b""):
                digest.update(block)
        digests[str(f)] = {"bytes": f.stat().st_size, "sha256": digest.hexdigest()}
    return digests


class EvalJournal:
    """The journal of one evaluation, named by `identity` (JSON-ready data)."""

    def __init__(self, path: Path, identity: dict[str, Any]) -> None:
        self.path = path
        self.identity = json.loads(json.dumps(identity))  # as it reads back

    def finished(self) -> tuple[list[Episode], str]:
        """(episodes an earlier run of this evaluation finished, why none are kept: "" when the journal
        is this evaluation's or missing, else what differs)."""
        if not self.path.is_file():
            return [], ""
        lines = self.path.read_text().splitlines()
        try:
            header = json.loads(lines[0])
        except (IndexError, json.JSONDecodeError):
            return [], f"{self.path}: no readable header"
        if header.get("schema") != SCHEMA:
            return [], f"{self.path}: schema {header.get('schema')!r} is not {SCHEMA!r}"
        recorded = header.get("identity")
        differences = dict_differences(recorded if isinstance(recorded, dict) else {}, self.identity)
        if differences:
            path, old, new = differences[0]
            return [], f"{self.path} belongs to another evaluation ({path}: {old!r}, now {new!r})"
        episodes: dict[int, Episode] = {}
        for line in lines[1:]:
            try:
                episode = Episode(**json.loads(line))
            except (json.JSONDecodeError, TypeError):  # a line cut short by a kill
                continue
            episodes[episode.seed] = episode
        return list(episodes.values()), ""

    def start(self, keep: bool) -> None:
        """Begin the journal: keep its episodes (`keep`) or write it anew with this evaluation's header."""
        if keep and self.path.is_file():
            return
        self.path.parent.mkdir(parents=True, exist_ok=True)
        tmp = self.path.with_name(self.path.name + ".tmp")
        tmp.write_text(json.dumps({"schema": SCHEMA, "identity": self.identity}) + "\n")
        os.replace(tmp, self.path)

    def append(self, episode: Any) -> None:
        """Record a finished episode (a dataclass with `Episode`'s fields; flushed to disk before returning)."""
        with self.path.open("a") as f:
            f.write(json.dumps(dataclasses.asdict(episode)) + "\n")
            f.flush()
            os.fsync(f.fileno())

    def remove(self) -> None:
        self.path.unlink(missing_ok=True)


def resumable_episodes(path: Path, code: str) -> tuple[int, str]:
    """(episode lines of a journal that its evaluation run again with package code `code` would keep,
    why it would set them aside: "" when it resumes or there is no journal). What `clsdp benchmark
    --plan` shows; it checks the code version and the recorded weights files, not the arguments
    (the runner's own)."""
    if not path.is_file():
        return 0, ""
    lines = path.read_text().splitlines()
    try:
        identity = json.loads(lines[0])["identity"]
        recorded_weights = dict(identity.get("weights", {}))
    except (IndexError, KeyError, TypeError, ValueError, AttributeError):
        return 0, "no readable header"
    if identity.get("code") != code:
        return 0, f"written by other code (package tree {str(identity.get('code'))[:12]})"
    try:
        current_weights = _file_digests([Path(f) for f in recorded_weights])
    except OSError:
        current_weights = {}
    if current_weights != recorded_weights:
        return 0, "its checkpoints changed since"
    return sum(1 for line in lines[1:] if line.endswith("}")), ""
