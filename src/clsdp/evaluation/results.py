"""The results file: one JSON per evaluation run of one method on one task (schema `clsdp.eval/2`).

Evaluation writes it with `save_results`; `clsdp report` reads it back with `load_results` /
`load_results_files`, which validate every field and raise `ResultsFileError` naming the file and
the bad field. Only the episodes are stored; rates and intervals are derived by the readers.

Version 2 adds, per episode, RoboFactory's original success check (`success_original_once`) and
the first step at which each of the task's conditions held (`first_steps`), and, per file, the
seed split (`eval`, or `demo` for the labelled training-seed diagnostic). Version-1 files still
load: their episodes have `success_original_once = None` and no `first_steps`. `dataset_fingerprint`
(which demos the policies were trained on) may be absent or null: files written before it existed,
or policies trained before checkpoints recorded it. `trained_config` (the deployed stage's training
config) and `trained_task` (the task whose demos trained the policies) may be absent or null in files
written before they existed; a `trained_task` other than the file's `task` is refused on load.
"""

from __future__ import annotations

import json
from collections.abc import Iterable
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

from clsdp.atomic import atomic_write
from clsdp.envs.registry import TASK_SPECS
from clsdp.seeds import SEED_SPLITS, split_of_seed

SCHEMA = "clsdp.eval/2"
SCHEMA_V1 = "clsdp.eval/1"
_SCHEMA_FAMILY = "clsdp.eval/"


PROVENANCE = ("commit", "command", "dataset_fingerprint", "trained_config", "trained_task", "training_seed")
"""What a results file must record to be a table cell: the code, the `clsdp eval` command, the demos, the
recipe as it trained, the task it trained on and the training seed (`trained_config.stage2.seed`)."""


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
    success_original_once: bool | None = None
    """RoboFactory's original success check at any step (None in version-1 files)."""
    first_steps: dict[str, int] = field(default_factory=dict)
    """Condition name (the task's `evaluate()` keys: success, sub-conditions; and the rollout's
    `<agent>_still_to_end`, `clsdp.evaluation.stillness`) -> first control step (1-based) at which
    it held; conditions that never held are absent."""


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
    seed_split: str = "eval"
    """One of `clsdp.seeds.SEED_SPLITS`; reports refuse `demo` (training-seed) results in their tables."""
    dataset_fingerprint: str | None = None
    """`DatasetStore.fingerprint` of the dataset the policies were trained on (None: not recorded)."""
    trained_config: dict[str, Any] | None = None
    """The deployed stage's training config (`clsdp.config.to_dict` of the first policy's checkpoint),
    so a cell says which recipe trained it (None: evaluated before results recorded it)."""
    trained_task: str | None = None
    """The task whose demos the policies were trained on (their checkpoints' record); must be `task`
    (None: policies or results from before it was recorded)."""
    schema: str = field(default=SCHEMA)

    def missing_provenance(self) -> tuple[str, ...]:
        """The records of `PROVENANCE` this file lacks (docs/results/README.md: what makes a cell valid)."""
        stage_seed = (self.trained_config or {}).get("stage2", {}).get("seed")
        present = {
            "commit": self.commit not in ("", "unknown"),
            "command": isinstance(self.config.get("command"), str),
            "dataset_fingerprint": self.dataset_fingerprint is not None,
            "trained_config": self.trained_config is not None,
            "trained_task": self.trained_task is not None,
            "training_seed": isinstance(stage_seed, int) and not isinstance(stage_seed, bool),
        }
        return tuple(name for name in PROVENANCE if not present[name])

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
    "parameters": dict, "episodes": list, "seed_split": str, "dataset_fingerprint": str,
    "trained_config": dict, "trained_task": str,
}
_OPTIONAL_TOP = ("dataset_fingerprint", "trained_config", "trained_task")
"""Fields that may be absent or null in any version."""
_EPISODE_TYPES: dict[str, type] = {
    "seed": int, "instruction": str, "success_once": bool, "success_at_end": bool, "length": int,
    "success_original_once": bool, "first_steps": dict,
}
_V1_ONLY_MISSING = {"top": ("seed_split",), "episode": ("success_original_once", "first_steps")}
"""Fields a version-1 file lacks (they take their defaults)."""
_PARAMETER_TYPES: dict[str, type] = {"deployment": int, "training_only": int}


def _checked(data: Any, types: dict[str, type], where: str, absent: tuple[str, ...] = (),
             optional: tuple[str, ...] = ()) -> dict[str, Any]:
    """Check that `data` is an object with exactly the keys of `types` (less `absent`), each of its
    type; keys in `optional` may also be missing or null."""
    if isinstance(data, dict):
        absent = (*absent, *(k for k in optional if data.get(k) is None))
    types = {k: v for k, v in types.items() if k not in absent}
    prefix = f"{where}: " if where else ""
    if not isinstance(data, dict):
        raise _FieldError(f"{where or 'file'}: expected an object, got {type(data).__name__}")
    missing = [k for k in types if k not in data]
    if missing:
        raise _FieldError(f"{prefix}missing field {missing[0]!r}")
    unknown = sorted(k for k in data if k not in types and k not in optional)
    if unknown:
        raise _FieldError(f"{prefix}unknown field {unknown[0]!r}")
    for key, kind in types.items():
        value = data[key]
        # bool is a subclass of int in Python; a JSON true is not a count.
        if not isinstance(value, kind) or (kind is int and isinstance(value, bool)):
            name = f"{where}.{key}" if where else key
            raise _FieldError(f"{name}: expected {kind.__name__}, got {type(value).__name__} {value!r:.40}")
    return data


def _parse_episode(data: Any, where: str, v1: bool) -> Episode:
    episode = Episode(**_checked(data, _EPISODE_TYPES, where, _V1_ONLY_MISSING["episode"] if v1 else ()))
    if episode.length < 1:
        raise _FieldError(f"{where}.length: must be >= 1, got {episode.length}")
    if episode.success_at_end and not episode.success_once:
        raise _FieldError(f"{where}: success_at_end is true but success_once is false")
    for name, step in episode.first_steps.items():
        if not isinstance(step, int) or isinstance(step, bool) or not 1 <= step <= episode.length:
            raise _FieldError(f"{where}.first_steps.{name}: must be a step in 1..{episode.length}, got {step!r}")
    if episode.success_once != ("success" in episode.first_steps) and not v1:
        raise _FieldError(f"{where}: success_once disagrees with first_steps.success")
    return episode


def _parse_results(data: Any) -> EvalResults:
    v1 = isinstance(data, dict) and data.get("schema") == SCHEMA_V1
    top = _checked(data, _TOP_TYPES, "", _V1_ONLY_MISSING["top"] if v1 else (), _OPTIONAL_TOP)
    if top["schema"] not in (SCHEMA, SCHEMA_V1):
        raise _FieldError(f"schema: expected {SCHEMA!r}, got {top['schema']!r}")
    if top.get("seed_split", "eval") not in SEED_SPLITS:
        raise _FieldError(f"seed_split: expected one of {SEED_SPLITS}, got {top['seed_split']!r}")
    spec = TASK_SPECS.get(top["task"])
    if spec is None:
        raise _FieldError(f"task: unknown task {top['task']!r}; choose one of: {', '.join(TASK_SPECS)}")
    trained = top.get("trained_task")
    if trained is not None and trained != spec.name:
        raise _FieldError(f"trained_task: the policies were trained on {trained!r} demos, but the file's task "
                          f"is {spec.name!r}")
    if top["num_agents"] != spec.num_agents:
        raise _FieldError(f"num_agents: {spec.name} has {spec.num_agents} agents, got {top['num_agents']}")
    parameters = Parameters(**_checked(top["parameters"], _PARAMETER_TYPES, "parameters"))
    if parameters.deployment <= 0 or parameters.training_only < 0:
        raise _FieldError(f"parameters: need deployment > 0 and training_only >= 0, got {parameters}")
    if not top["episodes"]:
        raise _FieldError("episodes: empty")
    episodes = tuple(_parse_episode(e, f"episodes[{i}]", v1) for i, e in enumerate(top["episodes"]))
    seeds = [e.seed for e in episodes]
    split = top.get("seed_split", "eval")
    outside = next((i for i, seed in enumerate(seeds) if split_of_seed(seed) != split), None)
    if outside is not None:
        raise _FieldError(f"episodes[{outside}].seed: {seeds[outside]} is a {split_of_seed(seeds[outside])} seed, "
                          f"but the file's seed_split is {split!r}")
    if len(set(seeds)) != len(seeds):
        duplicate = next(s for s in seeds if seeds.count(s) > 1)
        raise _FieldError(f"episodes: seed {duplicate} appears more than once")
    # a version-1 file is upgraded in memory: the missing fields take their defaults
    return EvalResults(**{**top, "parameters": parameters, "episodes": episodes, "schema": SCHEMA})


def _read_json(path: Path) -> Any:
    try:
        return json.loads(path.read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as error:
        raise ResultsFileError(f"{path}: cannot read JSON: {error}") from None


def load_results(path: Path) -> EvalResults:
    """Read and validate one results file."""
    return EvalResults.from_dict(_read_json(path), source=str(path))


def _is_results_data(data: Any, path: Path) -> bool:
    """True for a `clsdp.eval/2` (or /1) object; raises for another version of the schema."""
    schema = data.get("schema") if isinstance(data, dict) else None
    if isinstance(schema, str) and schema.startswith(_SCHEMA_FAMILY) and schema not in (SCHEMA, SCHEMA_V1):
        raise ResultsFileError(f"{path}: schema: unsupported version {schema!r}, expected {SCHEMA!r}")
    return schema in (SCHEMA, SCHEMA_V1)


def load_results_files(paths: Iterable[Path]) -> list[tuple[Path, EvalResults]]:
    """Load results from files and directories, sorted by path.

    A directory is searched recursively for `*.json`; JSON files without `"schema": "clsdp.eval/2"` (or /1)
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
