"""The results file: one JSON per evaluation run of one method on one task (schema `clsdp.eval/1`).

Evaluation writes it with `save_results`; `clsdp report` reads it back with `load_results` /
`load_results_files`, which validate every field and raise `ResultsFileError` naming the file and
the bad field. Only the episodes are stored; rates and intervals are derived by the readers.
"""

from __future__ import annotations

import json
from collections.abc import Iterable
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

from clsdp.atomic import atomic_write
from clsdp.envs.registry import TASK_SPECS

SCHEMA = "clsdp.eval/1"
_SCHEMA_FAMILY = "clsdp.eval/"


class ResultsFileError(ValueError):
    """A results file that cannot be read, or that breaks the schema; the message names the file."""


@dataclass(frozen=True)
class Episode:
    """One evaluation episode."""

    seed: int
    instruction: str
    success_once: bool
    """Success at any step of the episode (what RoboFactory reports)."""
    success_at_end: bool
    """Success at the last step."""
    length: int
    """Steps taken (>= 1)."""


@dataclass(frozen=True)
class Parameters:
    """Parameter counts of the method's whole team (summed over agents)."""

    deployment: int
    """All parameters run at test time, frozen ones included (> 0)."""
    training_only: int
    """Parameters used in training only, e.g. CLS-DP's kinematics encoder and decoder (>= 0)."""


@dataclass(frozen=True)
class EvalResults:
    """One evaluation run of one method on one task."""

    task: str
    """A TASK_SPECS name, e.g. "LiftBarrier"."""
    num_agents: int
    method: str
    """Method key: "clsdp", "dp", "large_dp", "wo_cls" or any other string."""
    method_label: str
    """Display name, e.g. "CLS-DP (ours)"."""
    preset: str
    encoder: str
    """Prior encoder name (ExperimentConfig.prior_encoder_name); reports print it."""
    checkpoint: str
    config: dict[str, Any]
    commit: str
    """Git sha of the code that ran, or "unknown"."""
    instruction_split: str
    parameters: Parameters
    episodes: tuple[Episode, ...]
    schema: str = field(default=SCHEMA)

    def to_dict(self) -> dict[str, Any]:
        data = asdict(self)
        data["episodes"] = [asdict(e) for e in self.episodes]
        return {"schema": data.pop("schema"), **data}

    @classmethod
    def from_dict(cls, data: Any, source: str = "<dict>") -> EvalResults:
        """Validate `data` (parsed JSON) and build the results; errors read "<source>: <field>: ..."."""
        try:
            return _parse_results(data)
        except _FieldError as error:
            raise ResultsFileError(f"{source}: {error}") from None


class _FieldError(ValueError):
    pass


_TOP_TYPES: dict[str, type] = {
    "schema": str, "task": str, "num_agents": int, "method": str, "method_label": str, "preset": str,
    "encoder": str, "checkpoint": str, "config": dict, "commit": str, "instruction_split": str,
    "parameters": dict, "episodes": list,
}
_EPISODE_TYPES: dict[str, type] = {
    "seed": int, "instruction": str, "success_once": bool, "success_at_end": bool, "length": int,
}
_PARAMETER_TYPES: dict[str, type] = {"deployment": int, "training_only": int}


def _checked(data: Any, types: dict[str, type], where: str) -> dict[str, Any]:
    """Check that `data` is an object with exactly the keys of `types`, each of its type."""
    prefix = f"{where}: " if where else ""
    if not isinstance(data, dict):
        raise _FieldError(f"{where or 'file'}: expected an object, got {type(data).__name__}")
    missing = [k for k in types if k not in data]
    if missing:
        raise _FieldError(f"{prefix}missing field {missing[0]!r}")
    unknown = sorted(k for k in data if k not in types)
    if unknown:
        raise _FieldError(f"{prefix}unknown field {unknown[0]!r}")
    for key, kind in types.items():
        value = data[key]
        # bool is a subclass of int in Python; a JSON true is not a count.
        if not isinstance(value, kind) or (kind is int and isinstance(value, bool)):
            name = f"{where}.{key}" if where else key
            raise _FieldError(f"{name}: expected {kind.__name__}, got {type(value).__name__} {value!r:.40}")
    return data


def _parse_episode(data: Any, where: str) -> Episode:
    episode = Episode(**_checked(data, _EPISODE_TYPES, where))
    if episode.length < 1:
        raise _FieldError(f"{where}.length: must be >= 1, got {episode.length}")
    if episode.success_at_end and not episode.success_once:
        raise _FieldError(f"{where}: success_at_end is true but success_once is false")
    return episode


def _parse_results(data: Any) -> EvalResults:
    top = _checked(data, _TOP_TYPES, "")
    if top["schema"] != SCHEMA:
        raise _FieldError(f"schema: expected {SCHEMA!r}, got {top['schema']!r}")
    spec = TASK_SPECS.get(top["task"])
    if spec is None:
        raise _FieldError(f"task: unknown task {top['task']!r}; choose one of: {', '.join(TASK_SPECS)}")
    if top["num_agents"] != spec.num_agents:
        raise _FieldError(f"num_agents: {spec.name} has {spec.num_agents} agents, got {top['num_agents']}")
    parameters = Parameters(**_checked(top["parameters"], _PARAMETER_TYPES, "parameters"))
    if parameters.deployment <= 0 or parameters.training_only < 0:
        raise _FieldError(f"parameters: need deployment > 0 and training_only >= 0, got {parameters}")
    if not top["episodes"]:
        raise _FieldError("episodes: empty")
    episodes = tuple(_parse_episode(e, f"episodes[{i}]") for i, e in enumerate(top["episodes"]))
    seeds = [e.seed for e in episodes]
    if len(set(seeds)) != len(seeds):
        duplicate = next(s for s in seeds if seeds.count(s) > 1)
        raise _FieldError(f"episodes: seed {duplicate} appears more than once")
    return EvalResults(**{**top, "parameters": parameters, "episodes": episodes})


def _read_json(path: Path) -> Any:
    try:
        return json.loads(path.read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as error:
        raise ResultsFileError(f"{path}: cannot read JSON: {error}") from None


def load_results(path: Path) -> EvalResults:
    """Read and validate one results file."""
    return EvalResults.from_dict(_read_json(path), source=str(path))


def _is_results_data(data: Any, path: Path) -> bool:
    """True for a `clsdp.eval/1` object; raises for another version of the schema."""
    schema = data.get("schema") if isinstance(data, dict) else None
    if isinstance(schema, str) and schema.startswith(_SCHEMA_FAMILY) and schema != SCHEMA:
        raise ResultsFileError(f"{path}: schema: unsupported version {schema!r}, expected {SCHEMA!r}")
    return schema == SCHEMA


def load_results_files(paths: Iterable[Path]) -> list[tuple[Path, EvalResults]]:
    """Load results from files and directories, sorted by path.

    A directory is searched recursively for `*.json`; JSON files without `"schema": "clsdp.eval/1"`
    are skipped there. A file named directly must be a results file. Raises ResultsFileError.
    """
    found: dict[Path, Any] = {}
    for path in paths:
        if path.is_dir():
            for candidate in sorted(path.rglob("*.json")):
                data = _read_json(candidate)
                if _is_results_data(data, candidate):
                    found[candidate] = data
        elif path.is_file():
            data = _read_json(path)
            if not _is_results_data(data, path):
                raise ResultsFileError(f"{path}: schema: expected {SCHEMA!r} (not a results file)")
            found[path] = data
        else:
            raise ResultsFileError(f"{path}: no such file or directory")
    unique: dict[Path, Path] = {}
    for path in found:
        unique.setdefault(path.resolve(), path)
    ordered = sorted(unique.values(), key=lambda p: p.as_posix())
    return [(p, EvalResults.from_dict(found[p], source=str(p))) for p in ordered]


def save_results(results: EvalResults, path: Path) -> None:
    """Validate `results` against the schema and write them to `path` atomically."""
    data = results.to_dict()
    EvalResults.from_dict(data, source=str(path))
    atomic_write(path, json.dumps(data, indent=2) + "\n")
