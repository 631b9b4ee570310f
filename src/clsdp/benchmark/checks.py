"""Whether one step's output is complete, read from disk (nothing is written). It is complete when:

* demos: the task's `manifest.json` lists the recipe's number of demos, recorded with its camera size and
  action noise, and every one's h5 + json is there;
* depth: every demo of the manifest has its h5 + json with depth, at the benchmark's camera size;
* dataset: the zarr opens and was built from that many demos, at the recipe's image size and split,
  from the benchmark's cameras, and with geometry when a geometry method still has to train on it
  (a plain store still serves the other methods);
* training: each agent's (or the joint run's) latest checkpoint is at the recipe's final step;
* evaluation: the results file loads and holds the recipe's number of episodes;
* report: its markdown and JSON are what `make_report` would write from the results folder now.

An output that exists but was made with another recipe (more demos, other cameras, a plain dataset
where a geometry method still trains, a checkpoint past the final step, another episode count) is a
*conflict* (`Check.conflict` names what to delete). So is a checkpoint, or a results file, whose
policies were trained on another dataset than the task's on disk (their recorded
`DatasetStore.fingerprint` differs: the demos were recorded again), or with another config than the
recipe gives today (the preset, the method's `configure` and the recipe's overrides) in a field the
stage reads (`MethodSpec.config_sections`; the data's dims and the training cadence aside): a preset
change makes the cells it concerns stale, and only those. Results files written before they recorded
`trained_config` cannot be checked so: their detail says so beside their success.
"""

from __future__ import annotations

import dataclasses
import json
from dataclasses import dataclass
from pathlib import Path

from clsdp.benchmark.config import BenchmarkConfig, TaskRecipe
from clsdp.benchmark.steps import BenchmarkPaths, Step, geometry_methods
from clsdp.config import CADENCE_FIELDS, ExperimentConfig, describe_differences, from_dict
from clsdp.data.store import DatasetStore
from clsdp.evaluation.journal import journal_path, resumable_episodes
from clsdp.evaluation.report import ReportError, build_report, render_markdown, report_command_line, report_dict
from clsdp.evaluation.results import ResultsFileError, load_results, load_results_files
from clsdp.experts.demos import demo_path
from clsdp.methods import MethodSpec
from clsdp.provenance import package_tree
from clsdp.runs.checkpoints import CheckpointError, checkpoint_config, checkpoint_json
from clsdp.runs.layout import DATASET_FINGERPRINT, latest_checkpoint, stage_run_dir
from clsdp.training.early_stop import STOP_RECORD

UNCHECKED_CONFIG = "training config not recorded: unchecked against the recipe"


@dataclass(frozen=True)
class Check:
    """What a step's output says about it."""

    complete: bool
    detail: str = ""
    conflict: str = ""
    """Non-empty: the output exists but was made otherwise than the recipe asks (and how to fix it)."""
    left: float = 1.0
    """Fraction of the work still to do (resumable steps)."""
    rebuild: bool = False
    """The output exists but cannot be read: it is made again (the dataset with --overwrite)."""


def check_demos(config: BenchmarkConfig, recipe: TaskRecipe, paths: BenchmarkPaths) -> Check:
    task_dir = paths.demo_dir(recipe.task)
    have = min(recipe.demos, len([p for p in task_dir.glob("seed_*.h5") if p.with_suffix(".json").exists()]))
    detail = f"{have}/{recipe.demos} demos"
    manifest_path = task_dir / "manifest.json"
    if not manifest_path.is_file():
        if config.demos_from:
            return Check(False, detail, conflict=_borrowed_demos(config, recipe, task_dir))
        return Check(False, detail, left=1 - have / recipe.demos)
    try:
        manifest = json.loads(manifest_path.read_text())
        kept, camera = list(manifest["demo_seeds"]), list(manifest["camera_hw"])
        noise = float(manifest.get("action_noise", 0.0))  # manifests before the option: clean demos
    except (OSError, ValueError, KeyError, TypeError):
        return Check(False, f"{detail}; unreadable manifest", left=1 - have / recipe.demos)
    if noise != recipe.demo_action_noise:
        return Check(False, detail, conflict=f"{task_dir} was recorded with action noise {noise}, the recipe asks "
                     f"{recipe.demo_action_noise} (demo_action_noise): delete it to record again")
    size = config.camera_size
    if camera != [size, size]:
        return Check(False, detail, conflict=f"{task_dir} was recorded with {camera[0]}x{camera[1]} cameras, the "
                     f"benchmark asks {size}x{size}: delete it (or its manifest.json) to record again")
    if len(kept) > recipe.demos:
        if config.demos_from:
            return Check(False, detail, conflict=f"{task_dir} (benchmark {config.demos_from!r}, read-only here) holds "
                         f"{len(kept)} demos, the recipe asks {recipe.demos}: ask the same number")
        return Check(False, detail, conflict=f"{task_dir} holds {len(kept)} demos, the recipe asks {recipe.demos}: "
                     "delete it to record again")
    present = [s for s in kept if demo_path(task_dir, s).exists() and demo_path(task_dir, s).with_suffix(".json").exists()]
    complete = len(kept) == recipe.demos and len(present) == len(kept)
    if config.demos_from and not complete:
        return Check(False, detail, conflict=_borrowed_demos(config, recipe, task_dir))
    return Check(complete, f"{recipe.demos} demos" if complete else detail, left=0.0 if complete else 1 - have / recipe.demos)


def _borrowed_demos(config: BenchmarkConfig, recipe: TaskRecipe, task_dir: Path) -> str:
    """The conflict of demos that come from another benchmark and are not all there (they are made there)."""
    return (f"the demos come from benchmark {config.demos_from!r} ({task_dir}), read-only here, and are incomplete: "
            f"make them there (`clsdp benchmark --config {config.demos_from} --tasks {recipe.task}`) with "
            f"{recipe.demos} demos")


def _manifest_seeds(task_dir: Path) -> list[int] | None:
    """The seeds a task's demo manifest keeps (None: no readable manifest)."""
    try:
        return [int(s) for s in json.loads((task_dir / "manifest.json").read_text())["demo_seeds"]]
    except (OSError, ValueError, KeyError, TypeError):
        return None


def _sidecar_camera(json_path: Path) -> tuple[int, int] | None:
    """(height, width) of the cameras a demo's json sidecar was recorded with (None: not recorded)."""
    try:
        sensors = json.loads(json_path.read_text())["env_info"]["env_kwargs"]["sensor_configs"]
        return int(sensors["height"]), int(sensors["width"])
    except (OSError, ValueError, KeyError, TypeError):
        return None


def check_depth(config: BenchmarkConfig, recipe: TaskRecipe, paths: BenchmarkPaths) -> Check:
    """Complete when every demo of the task's manifest has its depth h5 + json (`clsdp demos depth`
    writes them by rename, json first, so a present h5 is a finished one)."""
    depth_dir = paths.depth_dir(recipe.task)
    done = sorted(p for p in depth_dir.glob("seed_*.h5") if p.with_suffix(".json").exists())
    size = config.camera_size
    for path in done:
        camera = _sidecar_camera(path.with_suffix(".json"))
        if camera is not None and camera != (size, size):
            return Check(False, conflict=f"{path} was rendered with {camera[0]}x{camera[1]} cameras, the "
                         f"benchmark asks {size}x{size}: delete {depth_dir} to render it again")
    if len(done) > recipe.demos:
        return Check(False, conflict=f"{depth_dir} holds {len(done)} demos, the recipe asks {recipe.demos}: "
                     "delete it to render it again")
    seeds = _manifest_seeds(paths.demo_dir(recipe.task))
    if seeds is not None:
        wanted = {demo_path(depth_dir, s) for s in seeds}
        foreign = [p for p in done if p not in wanted]
        if foreign:
            return Check(False, conflict=f"{depth_dir} holds {foreign[0].name}, which is not a demo of "
                         f"{paths.demo_dir(recipe.task)}: delete it to render it again")
    # Without a manifest (demos still recording, or deleted once rendered) the files are counted.
    complete = len(done) == recipe.demos and (seeds is None or len(seeds) == recipe.demos)
    return Check(complete, f"{len(done)}/{recipe.demos} demos with depth", left=0.0 if complete else 1 - len(done) / recipe.demos)


@dataclass(frozen=True)
class FoundDataset:
    """A task's dataset as found on disk: its store, or why it is unreadable (neither: not built yet)."""
    store: DatasetStore | None = None
    error: str = ""

    @property
    def fingerprint(self) -> str | None:
        return self.store.fingerprint if self.store is not None else None


def find_dataset(paths: BenchmarkPaths, task: str) -> FoundDataset:
    """Open the task's dataset once, for both its check and its fingerprint."""
    path = paths.dataset(task)
    if not path.exists():
        return FoundDataset()
    try:
        return FoundDataset(DatasetStore.open(path))
    except (OSError, ValueError, KeyError, TypeError) as error:
        return FoundDataset(error=str(error))


def check_dataset(config: BenchmarkConfig, recipe: TaskRecipe, paths: BenchmarkPaths, found: FoundDataset,
                  geometry: tuple[str, ...] = ()) -> Check:
    """`found`: the dataset on disk; `geometry`: the methods still to train on it that read geometry."""
    path = paths.dataset(recipe.task)
    if found.error:
        return Check(False, f"unreadable ({found.error}); built again", rebuild=True)
    if found.store is None:
        source = "depth demos, --geometry" if geometry_methods(config) else "demos"
        return Check(False, f"from {recipe.demos} {source} at {recipe.image_size} px")
    meta = found.store.meta
    if geometry and meta.geometry is None:
        return Check(False, conflict=f"{path} was built without --geometry, which {', '.join(geometry)} "
                     f"train{'s' * (len(geometry) == 1)} on: delete it to build it again from "
                     f"{paths.depth_dir(recipe.task)} with --geometry")
    want = {"demos": recipe.demos, "image size": recipe.image_size, "val ratio": recipe.val_ratio,
            "cameras": f"{config.camera_size}x{config.camera_size}"}
    built = {"demos": len(meta.episodes), "image size": meta.image_size, "val ratio": meta.val_ratio,
             "cameras": "x".join(map(str, meta.source_image_hw))}
    wrong = [k for k in want if want[k] != built[k]]
    if wrong:
        return Check(False, conflict=f"{path} was built with {wrong[0]} {built[wrong[0]]}, the recipe asks "
                     f"{want[wrong[0]]}: delete it to build it again")
    with_geometry = ", with geometry" if meta.geometry is not None else ""
    return Check(True, f"{len(meta.episodes)} episodes at {meta.image_size} px{with_geometry}", left=0.0)


def _other_demos(what: str, trained_on: object, fingerprint: str | None, paths: BenchmarkPaths, task: str) -> str:
    """The conflict of an output made from another dataset than the task's ("" when it is not)."""
    if trained_on is None or fingerprint is None or trained_on == fingerprint:
        return ""
    return (f"{what}: trained on dataset {trained_on}, but {paths.dataset(task)} is {fingerprint} "
            "(demos recorded again): delete one of them")


def checkpoint_step(run_dir: Path) -> int:
    """The step of a run's latest complete checkpoint (0 when it has none)."""
    ckpt = latest_checkpoint(run_dir)
    return int(ckpt.name.removeprefix("step_")) if ckpt is not None else 0


def final_step(recipe: TaskRecipe, spec: MethodSpec, stage: str) -> int:
    return recipe.stage(spec.train_field(stage)).steps


def check_training(recipe: TaskRecipe, step: Step, agent: int | None, paths: BenchmarkPaths, preset: str,
                   fingerprint: str | None = None) -> Check:
    """`fingerprint`: the task's dataset's (a run trained on another is a conflict)."""
    spec = step.spec
    run_dir = stage_run_dir(paths.run_root(step.task, spec.name), spec, step.stage, agent)
    reached, final = checkpoint_step(run_dir), final_step(recipe, spec, step.stage)
    if reached > final:
        return Check(False, conflict=f"{run_dir} has a checkpoint at step {reached}, past the recipe's {final}: "
                     "delete the run to train it again")
    if reached:
        latest = latest_checkpoint(run_dir)
        try:
            raw = checkpoint_json(latest)
            trained_on = raw.get(DATASET_FINGERPRINT) if isinstance(raw, dict) else None
            trained = checkpoint_config(latest, raw) if _records_sections(raw, spec, step.stage) else None
        except CheckpointError as error:
            return Check(False, conflict=f"{error}: delete the run to train it again")
        stale = _other_demos(str(run_dir), trained_on, fingerprint, paths, step.task) or \
            _other_recipe(str(run_dir), trained, recipe, preset, spec, step.stage, "delete the run to train it again")
        if stale:
            return Check(False, conflict=stale)
    if reached and reached < final and isinstance(raw, dict) and STOP_RECORD in raw:  # its stopping rule ended it
        return Check(True, f"{reached}/{final} (stopped early)", left=0.0)
    return Check(reached == final, f"{reached}/{final}", left=1 - reached / final)


TRAINING_CADENCE = (*CADENCE_FIELDS, "seed")
"""`TrainConfig` fields that do not change what a finished stage learned from the recipe (steps are
checked on their own; the benchmark's seed is the benchmark's)."""


def _records_sections(raw: object, spec: MethodSpec, stage: str) -> bool:
    """Whether a checkpoint's config.json holds the config sections its stage is checked on."""
    return isinstance(raw, dict) and all(s in raw for s in spec.config_sections(stage))


def _other_recipe(what: str, trained: ExperimentConfig | None, recipe: TaskRecipe, preset: str, spec: MethodSpec,
                  stage: str, remedy: str) -> str:
    """Non-empty when `trained` (a stage's training config; None: not recorded) differs from what the
    recipe trains today in a field of the stage's `config_sections` (dims from the data aside)."""
    if trained is None:
        return ""
    dims = {k: v for k, v in dataclasses.asdict(trained.dims).items() if k != "image_size"}
    wanted = recipe.method_config(preset, spec.name, **dims)
    differences = spec.stage_config_differences(stage, trained, wanted, TRAINING_CADENCE)
    if not differences:
        return ""
    return f"{what} was trained with {describe_differences(differences, '{path} = {old!r} (the recipe: {new!r})')}: {remedy}"


def check_results(recipe: TaskRecipe, step: Step, paths: BenchmarkPaths, preset: str,
                  fingerprint: str | None = None, seed_split: str = "eval") -> Check:
    """`fingerprint`: the task's dataset's (results of policies trained on another are a conflict, as
    are those of policies trained with another recipe, where the file records their config);
    `seed_split`: the benchmark's (results on other seeds are a conflict)."""
    path = paths.results_file(step.task, step.method)
    if not path.is_file():
        journal = journal_path(path)
        finished, set_aside = resumable_episodes(journal, package_tree()) if journal.is_file() else (0, "")
        finished = min(finished, recipe.eval_episodes)
        if finished:
            return Check(False, f"episodes {finished}/{recipe.eval_episodes} (resumes)",
                         left=1 - finished / recipe.eval_episodes)
        aside = f" (its journal is set aside: {set_aside})" if set_aside else ""
        return Check(False, f"{recipe.eval_episodes} episode{'s' * (recipe.eval_episodes != 1)}{aside}")
    try:
        results = load_results(path)
    except ResultsFileError as error:
        return Check(False, f"unreadable ({error}); evaluated again")
    if (results.task, results.method) != (step.task, step.method):
        return Check(False, conflict=f"{path} holds {results.task} / {results.method}: move it away")
    if results.seed_split != seed_split:
        return Check(False, conflict=f"{path} was evaluated on the {results.seed_split} seeds, the benchmark "
                     f"asks the {seed_split} seeds: delete it to evaluate again")
    n = len(results.episodes)
    if n != recipe.eval_episodes:
        return Check(False, conflict=f"{path} has {n} episodes, the recipe asks {recipe.eval_episodes}: "
                     "delete it to evaluate again")
    stale = _other_demos(str(path), results.dataset_fingerprint, fingerprint, paths, step.task)
    if not stale and results.trained_config is not None:
        try:
            trained = from_dict(results.trained_config)
        except (AttributeError, KeyError, TypeError, ValueError) as error:  # from_dict on a malformed config
            return Check(False, conflict=f"{path}: trained_config: {error!r}: delete it to evaluate again")
        stale = _other_recipe(str(path), trained, recipe, preset, step.spec, step.spec.policy_stage,
                              "delete it and the runs to train and evaluate again")
    if stale:
        return Check(False, conflict=stale)
    wins = sum(e.success_once for e in results.episodes)
    unchecked = f" ({UNCHECKED_CONFIG})" if results.trained_config is None else ""
    return Check(True, f"success {wins}/{n}{unchecked}", left=0.0)


def report_command(paths: BenchmarkPaths) -> str:
    """The `clsdp report` command line the benchmark's report records (and reproduces it). A benchmark's
    folder gathers cells over many commits, so its report lists the cells made before results recorded
    their whole provenance (`--allow-incomplete`) instead of refusing them; the cells it makes are complete."""
    return report_command_line(paths.report_inputs, paths.report, allow_incomplete=True)


def expected_report(paths: BenchmarkPaths) -> dict[str, str] | None:
    """The markdown and JSON `make_report` would write from the results folders now (None: no results)."""
    if not paths.results_dir.is_dir():
        return None
    loaded = load_results_files(paths.report_inputs)
    if not loaded:
        return None
    report, command = build_report(loaded, allow_incomplete=True), report_command(paths)
    return {".md": render_markdown(report, command), ".json": json.dumps(report_dict(report, command), indent=2) + "\n"}


def check_report(paths: BenchmarkPaths) -> Check:
    try:
        expected = expected_report(paths)
    except (ReportError, ResultsFileError) as error:
        return Check(False, conflict=f"the results in {paths.results_dir} do not make a report: {error}")
    if expected is None:
        return Check(False, "no results yet")
    current = {s: paths.report.with_name(paths.report.name + s) for s in expected}
    fresh = all(p.is_file() and p.read_text() == expected[s] for s, p in current.items())
    count = len(json.loads(expected[".json"])["sources"])
    return Check(fresh, f"{count} results files", left=0.0 if fresh else 1.0)
