"""The committed benchmark config: one `TaskRecipe` per task, the same for every method of the task.

A benchmark is a JSON file (`benchmarks/<name>.json` at the repository root, or any path), read
into `BenchmarkConfig` with every field type-checked, so that the recipe a result was made with is
a reviewed, committed file rather than a command line:

    {
      "schema": "clsdp.benchmark/1",
      "name": "cpu",
      "preset": "cpu",                 # the model / optimizer preset (clsdp.config.PRESETS)
      "methods": "all",                # or a list of method names (registry order is kept)
      "workers": 2,                    # demo and evaluation workers; per-agent trainings side by side
      "camera_size": 128,              # square head cameras of the demos and the evaluation
      "report_training_seeds": [1],    # optional: the report pools the trainings of --training-seed 1
      "tasks": [
        {"task": "LiftBarrier", "demos": 100, "image_size": 64, "val_ratio": 0.1,
         "stage1": {"steps": 2000, "eval_every": 250},   # the stage before the deployed policy
         "stage2": {"steps": 8000},                      # the deployed policy (every method)
         "eval_episodes": 100, "horizon": null,          # null: the task's max_episode_steps
         "tuned": true, "note": "..."}
      ]
    }

A task may record how each method's recipe was chosen (`"tuning"`, issue 49): per method, the
validation-seed trials (other benchmark configs, `"seed_split": "val"`, on the same task) and the
preset fields they chose for that method alone. Every method of the benchmark then gets the same
number of trials on that task, or the config is refused:

        "tuning": [{"method": "clsdp", "trials": ["variants/PlaceFood_latent_unshifted"],
                    "overrides": ["action_expert.latent_image_shift=0"]}, ...]

`"methods": "all"` is every registered method that is neither a diagnostic (`MethodSpec.diagnostic`)
nor an ablation (`MethodSpec.ablation`), so a baseline registered later joins the benchmark. `stage1` / `stage2` name the `TrainConfig` a
stage trains with (`MethodSpec.train_field`): a one-stage method uses `stage2` only. Fields left
out of a stage recipe (`eval_every`, `checkpoint_every`) keep the preset's. Relative paths
(`output_root`, `results_dir`, `report`) are resolved against the `--root` folder (default: the
current directory, i.e. run from the repository root).
"""

from __future__ import annotations

import dataclasses
import json
import types
import typing
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from clsdp.config import PRESETS, ExperimentConfig, apply_overrides
from clsdp.envs.registry import task_spec
from clsdp.methods import METHODS, MethodSpec, configure, get_method

SCHEMA = "clsdp.benchmark/1"
CONFIG_DIR = Path(__file__).resolve().parents[3] / "benchmarks"
"""The committed benchmark configs of a source checkout: <repo>/benchmarks/<name>.json."""
STEP_COSTS_FILE = "step_costs.json"
"""benchmarks/step_costs.json is the cost model's measured per-method step times, not a config (cost.py)."""
ALL = "all"


class BenchmarkConfigError(ValueError):
    """A benchmark config that cannot be used (the message names the file and the field)."""


@dataclass(frozen=True)
class StageRecipe:
    """How long one training stage runs (per agent, or the joint policy)."""

    steps: int
    """Optimizer steps (the checkpoint at this step completes the stage)."""
    eval_every: int | None = None
    """Validation loss + open-loop error every this many steps (0 = off; None = the preset's)."""
    checkpoint_every: int | None = None
    """None = the preset's; the last step is always saved."""


@dataclass(frozen=True)
class MethodTuning:
    """How one method's recipe for one task was chosen: its validation-seed trials and their choice."""

    method: str
    trials: tuple[str, ...]
    """Benchmark configs (committed names, e.g. `variants/<name>`, or .json paths) evaluated on the
    validation seeds, each training this method on this task once with one candidate recipe."""
    overrides: tuple[str, ...] = ()
    """The chosen preset fields, for this method only (after the task's `overrides`)."""
    note: str = ""


@dataclass(frozen=True)
class TaskRecipe:
    """Everything about one task's cells that is the same for every method."""

    task: str
    demos: int
    """Successful expert demos (seeds 0, 1, ...; failed seeds are skipped)."""
    image_size: int
    """Policy image side (the dataset's and the model's `dims.image_size`)."""
    stage1: StageRecipe
    """The stage before the deployed policy (CLS-DP's contextualizer)."""
    stage2: StageRecipe
    """The deployed policy's stage (every method)."""
    eval_episodes: int
    """Held-out episodes per method, on the benchmark's `seed_split` (1 000 000, ... for `eval`)."""
    val_ratio: float = 0.1
    demo_action_noise: float = 0.0
    """DART noise of the demos (rad, `clsdp demos --action-noise`; 0 = clean demos); recorded in the
    demos' manifest, and demos recorded with another value are a conflict."""
    horizon: int | None = None
    """Evaluation episode limit; None = the task's max_episode_steps."""
    tuned: bool = False
    """True only where the recipe was shown to learn the task (the plan and report say which are not)."""
    note: str = ""
    overrides: tuple[str, ...] = ()
    """Preset fields changed for every method of the task, as `clsdp train --override` dotted paths
    (e.g. `contextualizer.prior_random_shift=4`; a method that does not read a field is unchanged).
    Image size and training steps have their own fields and are refused here."""
    tuning: tuple[MethodTuning, ...] = ()
    """Per method, the trials that chose its recipe; when given, one entry per method of the benchmark,
    each with as many trials as the others."""

    def method_overrides(self, method: str) -> tuple[str, ...]:
        """The overrides the tuning chose for `method` alone (none without a tuning entry)."""
        return next((t.overrides for t in self.tuning if t.method == method), ())

    def stage(self, train_field: str) -> StageRecipe:
        """The recipe of a `TrainConfig` field (`stage1` or `stage2`, see `MethodSpec.train_field`)."""
        return getattr(self, train_field)

    def episode_horizon(self) -> int:
        return self.horizon if self.horizon is not None else task_spec(self.task).max_episode_steps

    def config_overrides(self, preset: str, method: str | None = None) -> list[str]:
        """The `clsdp train --override` items that turn `preset` into this recipe (for `method`):
        `overrides`, the method's tuned overrides, and the image size of both models where it is not
        the preset's."""
        items = [*self.overrides, *(self.method_overrides(method) if method else ())]
        if self.image_size == PRESETS[preset]().dims.image_size:  # both models' dims (ExperimentConfig.dims)
            return items
        return [*items, *(f"{part}.dims.image_size={self.image_size}" for part in ("contextualizer", "action_expert"))]

    def method_config(self, preset: str, method: str, **dims: int) -> ExperimentConfig:
        """The config this recipe trains `method` with (`clsdp train`'s: the preset with the data's
        `dims`, configured as the method, with `config_overrides`), training cadence aside."""
        return apply_overrides(configure(PRESETS[preset]().with_dims(**dims), method), self.config_overrides(preset, method))


@dataclass(frozen=True)
class BenchmarkConfig:
    """A benchmark: which tasks and methods, each task's recipe, and where everything goes."""

    name: str
    preset: str
    tasks: tuple[TaskRecipe, ...]
    methods: tuple[str, ...] | None = None
    """None (JSON "all"): every registered method that is not a diagnostic, in registry order."""
    description: str = ""
    workers: int = 2
    """Demo and evaluation worker processes; per-agent trainings run this many at a time (one thread each)."""
    camera_size: int = 128
    seed: int = 0
    """Training seed of every run."""
    report_training_seeds: tuple[int, ...] = ()
    """Further trainings (`clsdp benchmark --training-seed N`) whose results the benchmark's own report
    pools with its cells, training seed by training seed (the clean table's two trainings a cell)."""
    video_episodes: tuple[int, ...] = ()
    """Evaluation episodes saved as mp4 beside each results file."""
    output_root: str = ""
    """Demos, datasets, runs and logs (default outputs/benchmark_<name>)."""
    results_dir: str = ""
    """One results file per cell, <task>_<method>.json, and timeline.txt (default docs/results/benchmark_<name>)."""
    report: str = ""
    """Report prefix: <report>.md/.json/.png (default docs/results/benchmark_<name>_report)."""
    demos_from: str = ""
    """Another benchmark (a committed name or a .json path) whose demos this one reads, read-only: a
    recipe variant on the same demos. They are made there; "" = this benchmark records its own."""
    seed_split: str = "eval"
    """The seeds every cell is evaluated on: `eval` (the tables) or `val` (held-out validation seeds,
    for a recipe variant that chooses between recipes without peeking at the evaluation seeds)."""
    schema: str = SCHEMA
    source: str = field(default="<config>", compare=False)
    """The file it was read from."""

    def __post_init__(self) -> None:
        defaults = {"output_root": f"outputs/benchmark_{self.name}", "results_dir": f"docs/results/benchmark_{self.name}",
                    "report": f"docs/results/benchmark_{self.name}_report"}
        for key, value in defaults.items():
            if not getattr(self, key):
                object.__setattr__(self, key, value)

    def method_specs(self) -> list[MethodSpec]:
        """The benchmark's methods, in registry order."""
        names = set(self.methods) if self.methods is not None else None
        return [s for s in METHODS.values()
                if (names is None and not (s.diagnostic or s.ablation)) or (names and s.name in names)]

    def recipe(self, task: str) -> TaskRecipe:
        name = task_spec(task).name
        for recipe in self.tasks:
            if recipe.task == name:
                return recipe
        raise BenchmarkConfigError(f"task {name!r} is not in benchmark {self.name!r} ({', '.join(r.task for r in self.tasks)})")

    def select(self, tasks: tuple[str, ...] = (ALL,), methods: tuple[str, ...] = (ALL,)) -> BenchmarkConfig:
        """This benchmark restricted to some tasks and methods (`all` keeps every one); ValueError/KeyError
        name the first unknown or foreign one."""
        if ALL not in tasks:
            wanted = {self.recipe(t).task for t in tasks}  # KeyError for an unknown task
            keep = tuple(r for r in self.tasks if r.task in wanted)
        else:
            keep = self.tasks
        if ALL not in methods:
            own = {s.name for s in self.method_specs()}
            for name in methods:
                spec = get_method(name)  # ValueError for an unknown method
                if spec.name not in own:
                    raise BenchmarkConfigError(f"method {name!r} is not in benchmark {self.name!r} "
                                               f"({', '.join(sorted(own))})")
            chosen: tuple[str, ...] | None = tuple(s.name for s in self.method_specs() if s.name in methods)
        else:
            chosen = self.methods
        return dataclasses.replace(self, tasks=keep, methods=chosen)


# --- reading and checking --------------------------------------------------------------------------------------


def available_configs() -> list[str]:
    return sorted(p.stem for p in CONFIG_DIR.glob("*.json") if p.name != STEP_COSTS_FILE) if CONFIG_DIR.is_dir() else []


def config_path(name: str) -> Path:
    """A committed benchmark name (`cpu` -> benchmarks/cpu.json) or a path to a JSON file."""
    path = Path(name)
    if path.suffix == ".json" or path.is_file():
        if not path.is_file():
            raise BenchmarkConfigError(f"{path}: no such benchmark config file")
        return path
    committed = CONFIG_DIR / f"{name}.json"
    if not committed.is_file() or committed.name == STEP_COSTS_FILE:
        raise BenchmarkConfigError(f"unknown benchmark config {name!r}; choose one of: {', '.join(available_configs())} "
                                   f"({CONFIG_DIR}) or give a .json file")
    return committed


def load_config(name: str, check: bool = True) -> BenchmarkConfig:
    """Read and check a benchmark config; BenchmarkConfigError names the file and the field.
    `check=False` checks the fields' types only (a tuning trial read from another config)."""
    path = config_path(name)
    try:
        data = json.loads(path.read_text())
    except json.JSONDecodeError as error:
        raise BenchmarkConfigError(f"{path}: not valid JSON ({error})") from None
    except (OSError, UnicodeDecodeError) as error:
        raise BenchmarkConfigError(f"{path}: cannot read it ({error})") from None
    try:
        config = parse_config(data, source=_shown(path))
        if check:
            check_config(config)
    except (_FieldError, ValueError, KeyError) as error:
        message = error.args[0] if isinstance(error, KeyError) and error.args else error
        raise BenchmarkConfigError(f"{path}: {message}") from None
    return config


class _FieldError(ValueError):
    pass


def parse_config(data: Any, source: str = "<config>") -> BenchmarkConfig:
    """`BenchmarkConfig` from parsed JSON (types checked, unknown fields refused)."""
    if not isinstance(data, dict):
        raise _FieldError("the config must be a JSON object")
    if data.get("schema", SCHEMA) != SCHEMA:
        raise _FieldError(f"schema: {data.get('schema')!r} is not {SCHEMA!r}")
    data = dict(data)
    if data.get("methods", ALL) == ALL:
        data["methods"] = None
    elif not isinstance(data["methods"], list):
        raise _FieldError(f'methods: give "{ALL}" or a list of method names, got {json.dumps(data["methods"])}')
    config = _build(BenchmarkConfig, data, "")
    return dataclasses.replace(config, source=source)


def _shown(path: Path) -> str:
    """`path` relative to the current directory when it lies below it."""
    try:
        return str(path.resolve().relative_to(Path.cwd().resolve()))
    except ValueError:
        return str(path)


def _build(tp: Any, value: Any, where: str) -> Any:
    """A value of annotated type `tp` from JSON, or _FieldError naming `where`."""
    label = where or "the config"
    if dataclasses.is_dataclass(tp):
        if not isinstance(value, dict):
            raise _FieldError(f"{label}: expected an object, got {type(value).__name__}")
        hints = typing.get_type_hints(tp)
        fields = {f.name: f for f in dataclasses.fields(tp) if f.name != "source"}
        unknown = sorted(set(value) - set(fields))
        if unknown:
            raise _FieldError(f"{label}: unknown field {unknown[0]!r} (fields: {', '.join(fields)})")
        missing = [n for n, f in fields.items() if n not in value
                   and f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING]
        if missing:
            raise _FieldError(f"{label}: missing field {missing[0]!r}")
        prefix = f"{where}." if where else ""
        return tp(**{k: _build(hints[k], v, f"{prefix}{k}") for k, v in value.items()})
    origin, args = typing.get_origin(tp), typing.get_args(tp)
    if origin in (typing.Union, types.UnionType):
        if value is None and type(None) in args:
            return None
        (inner,) = [a for a in args if a is not type(None)]
        return _build(inner, value, where)
    if origin is tuple:
        if not isinstance(value, list):
            raise _FieldError(f"{label}: expected a list, got {type(value).__name__}")
        return tuple(_build(args[0], v, f"{where}[{i}]") for i, v in enumerate(value))
    ok = isinstance(value, tp) and not (tp in (int, float) and isinstance(value, bool)) or \
        (tp is float and isinstance(value, int) and not isinstance(value, bool))
    if not ok:
        raise _FieldError(f"{label}: expected {tp.__name__}, got {json.dumps(value)}")
    return float(value) if tp is float else value


def check_config(config: BenchmarkConfig) -> None:
    """Raise ValueError / KeyError naming the first field that cannot run."""
    if config.preset not in PRESETS:
        raise ValueError(f"preset: {config.preset!r} is not one of {', '.join(PRESETS)}")
    if not config.tasks:
        raise ValueError("tasks: give at least one task recipe")
    for name in ("workers", "camera_size"):
        if getattr(config, name) < 1:
            raise ValueError(f"{name}: must be >= 1, got {getattr(config, name)}")
    if config.methods is not None:
        if not config.methods:
            raise ValueError('methods: give "all" or at least one method')
        for name in config.methods:
            if get_method(name).diagnostic:
                raise ValueError(f"methods: {name!r} is a diagnostic (it reads simulator state); reports refuse it")
    if config.demos_from:
        source = load_config(config.demos_from)  # BenchmarkConfigError names its file
        if source.camera_size != config.camera_size:
            raise ValueError(f"demos_from: benchmark {config.demos_from!r} records {source.camera_size}x"
                             f"{source.camera_size} cameras, this one asks {config.camera_size}")
    if config.seed_split not in ("eval", "val"):
        raise ValueError(f"seed_split: {config.seed_split!r} is not 'eval' or 'val' (demo seeds are a diagnostic)")
    further = config.report_training_seeds
    if len(set(further)) != len(further) or config.seed in further or any(s < 0 for s in further):
        raise ValueError(f"report_training_seeds: {list(further)} must be distinct seeds >= 0 other than the "
                         f"benchmark's own seed {config.seed}")
    if any(e < 0 for e in config.video_episodes):
        raise ValueError("video_episodes: episode indices must be >= 0")
    seen: set[str] = set()
    for i, recipe in enumerate(config.tasks):
        where = f"tasks[{i}]"
        spec = task_spec(recipe.task)
        if spec.name != recipe.task:
            raise ValueError(f"{where}.task: write the task name {spec.name!r}, not {recipe.task!r}")
        if recipe.task in seen:
            raise ValueError(f"{where}.task: {recipe.task!r} has two recipes")
        seen.add(recipe.task)
        for name in ("demos", "eval_episodes"):
            if getattr(recipe, name) < 1:
                raise ValueError(f"{where}.{name}: must be >= 1, got {getattr(recipe, name)}")
        preset_size = PRESETS[config.preset]().dims.image_size
        if recipe.image_size < preset_size:  # `clsdp train` opens the dataset at the preset's size first
            raise ValueError(f"{where}.image_size: {recipe.image_size} is below the {config.preset} preset's "
                             f"{preset_size} px, which `clsdp train` cannot read from a smaller dataset")
        if recipe.demo_action_noise < 0:
            raise ValueError(f"{where}.demo_action_noise: must be >= 0, got {recipe.demo_action_noise}")
        if not 0 <= recipe.val_ratio < 1:
            raise ValueError(f"{where}.val_ratio: must be in [0, 1), got {recipe.val_ratio}")
        if recipe.horizon is not None and recipe.horizon < 1:
            raise ValueError(f"{where}.horizon: must be >= 1 or null, got {recipe.horizon}")
        _check_overrides(recipe.overrides, config.preset, f"{where}.overrides")
        _check_tuning(recipe, config, where)
        for stage in ("stage1", "stage2"):
            r = recipe.stage(stage)
            if r.steps < 1:
                raise ValueError(f"{where}.{stage}.steps: must be >= 1, got {r.steps}")
            for name in ("eval_every", "checkpoint_every"):
                value = getattr(r, name)
                if value is not None and value < (0 if name == "eval_every" else 1):
                    raise ValueError(f"{where}.{stage}.{name}: must be >= {0 if name == 'eval_every' else 1}, got {value}")
            eval_every = r.eval_every if r.eval_every is not None else getattr(PRESETS[config.preset](), stage).eval_every
            if eval_every and recipe.val_ratio == 0:
                raise ValueError(f"{where}.{stage}.eval_every: validation every {eval_every} steps needs "
                                 "val_ratio > 0 (or set eval_every to 0)")


def _check_overrides(overrides: tuple[str, ...], preset: str, where: str) -> None:
    """Each override names a preset field and a valid value, and none is one the recipe sets itself."""
    for i, item in enumerate(overrides):
        path = item.partition("=")[0].split(".")
        if path[0] in ("stage1", "stage2") or "dims" in path:
            raise ValueError(f"{where}[{i}]: {item!r}: set image size and training steps with the "
                             "recipe's own fields")
        try:
            apply_overrides(PRESETS[preset](), [item])
        except (ValueError, TypeError) as error:
            raise ValueError(f"{where}[{i}]: {error}") from None


def _check_tuning(recipe: TaskRecipe, config: BenchmarkConfig, where: str) -> None:
    """Each entry is one of the benchmark's methods, once; its trials are validation-seed configs that
    train it on this task; every method has an entry with the same number of trials."""
    if not recipe.tuning:
        return
    methods = [s.name for s in config.method_specs()]
    budgets: dict[str, int] = {}
    for i, tuning in enumerate(recipe.tuning):
        at = f"{where}.tuning[{i}]"
        if tuning.method not in methods:
            raise ValueError(f"{at}.method: {tuning.method!r} is not a method of this benchmark ({', '.join(methods)})")
        if tuning.method in budgets:
            raise ValueError(f"{at}.method: {tuning.method!r} has two tuning entries")
        budgets[tuning.method] = len(tuning.trials)
        _check_overrides(tuning.overrides, config.preset, f"{at}.overrides")
        for k, name in enumerate(tuning.trials):
            trial = load_config(name, check=False)  # BenchmarkConfigError names the trial's file
            if trial.seed_split != "val":
                raise ValueError(f"{at}.trials[{k}]: {name!r} is evaluated on the {trial.seed_split!r} seeds; "
                                 "a recipe is chosen on the validation seeds (\"seed_split\": \"val\")")
            if tuning.method not in {s.name for s in trial.method_specs()}:
                raise ValueError(f"{at}.trials[{k}]: {name!r} does not train {tuning.method!r}")
            if recipe.task not in {r.task for r in trial.tasks}:
                raise ValueError(f"{at}.trials[{k}]: {name!r} has no {recipe.task} recipe")
    counts = {m: budgets.get(m, 0) for m in methods}
    if len(set(counts.values())) > 1:
        shown = ", ".join(f"{m} {n}" for m, n in counts.items())
        raise ValueError(f"{where}.tuning: unequal tuning budgets (trials: {shown}); every method of the benchmark "
                         "gets as many validation-seed trials as the others")
