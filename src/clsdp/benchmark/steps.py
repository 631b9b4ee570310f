"""The benchmark's steps, in the order they run, and where their files go.

For each task: demos -> [depth] -> dataset -> for each method: each training stage (all agents of a
decentralized method side by side, or the one joint run of a centralized method) -> evaluation;
then the report. The depth step is there only when a method of the benchmark trains on geometry
(its spec's `dataset_keys` hold a `GEOMETRY_OBS_KEYS` key: depth, cameras, point clouds): it
re-renders the demos with depth (`clsdp demos depth`, into <output_root>/demos_depth/<task>/), and
the task's one dataset, which every method of the task trains on, is built from those files with
`--geometry`. Without such a method the benchmark has no depth step and builds plain datasets.
`step_needs` says which steps each one reads the outputs of (the order above, as a graph), for an
executor that runs independent steps at the same time (`clsdp.benchmark.ray_runner`).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Literal

from clsdp.benchmark.config import BenchmarkConfig, load_config
from clsdp.constants import GEOMETRY_OBS_KEYS
from clsdp.envs.registry import task_spec
from clsdp.methods import MethodSpec, get_method

Kind = Literal["demos", "depth", "dataset", "train", "eval", "report"]
REPORT_STEP = "report"
TIMELINE_FILE = "timeline.txt"


@dataclass(frozen=True)
class BenchmarkPaths:
    """Where a benchmark's files live (config paths resolved against `root`)."""

    output_root: Path
    """demos/<task>/, demos_depth/<task>/, data/<task>.zarr, runs/<task>/<method><run_suffix>/, logs/."""
    results_dir: Path
    """<task>_<method>.json per cell, videos/, timeline.txt."""
    report: Path
    """<report>.md / .json / .png."""
    run_suffix: str = ""
    """"" for the config's training seed; "_seed<N>" for a further training (`of(..., training_seed=N)`)."""
    demos_root: Path | None = None
    """Where the demos are when they come from another benchmark (`demos_from`); None: <output_root>/demos."""
    further_results: tuple[Path, ...] = ()
    """The results folders of the further trainings the report pools (`report_training_seeds`)."""

    @classmethod
    def of(cls, config: BenchmarkConfig, root: Path = Path("."), training_seed: int | None = None) -> BenchmarkPaths:
        """The config's paths; with a `training_seed` other than the config's, those of a further training
        of every run: the same demos and datasets, runs/<task>/<method>_seed<N>/, and results, timeline
        and report in <results_dir>_seed<N> / <report>_seed<N>."""
        suffix = "" if training_seed is None or training_seed == config.seed else f"_seed{training_seed}"
        root = Path(root)
        demos_root = root / load_config(config.demos_from).output_root / "demos" if config.demos_from else None
        further = () if suffix else tuple(root / f"{config.results_dir}_seed{n}" for n in config.report_training_seeds)
        return cls(root / config.output_root, root / f"{config.results_dir}{suffix}", root / f"{config.report}{suffix}",
                   suffix, demos_root, further)

    @property
    def report_inputs(self) -> list[Path]:
        """The results folders the report reads: this training's, then each further one that exists."""
        return [self.results_dir, *(p for p in self.further_results if p.is_dir())]

    @property
    def demos_out(self) -> Path:
        return self.demos_root or self.output_root / "demos"

    def demo_dir(self, task: str) -> Path:
        return self.demos_out / task

    def depth_dir(self, task: str) -> Path:
        """The task's demos re-rendered with depth (`clsdp demos depth`; same file names)."""
        return self.output_root / "demos_depth" / task

    def dataset(self, task: str) -> Path:
        return self.output_root / "data" / f"{task}.zarr"

    def run_root(self, task: str, method: str) -> Path:
        return self.output_root / "runs" / task / f"{method}{self.run_suffix}"

    def results_file(self, task: str, method: str) -> Path:
        return self.results_dir / f"{task}_{method}.json"

    def eval_parts_dir(self, task: str, method: str) -> Path:
        """Where an evaluation split into parts (`clsdp.benchmark.eval_parts`) keeps its parts' results
        files (and their videos) until they are merged into `results_file`."""
        return self.output_root / "eval_parts" / f"{task}_{method}{self.run_suffix}"

    def eval_part_file(self, task: str, method: str, part: Part) -> Path:
        return self.eval_parts_dir(task, method) / f"part{part.label}.json"

    @property
    def timeline(self) -> Path:
        return self.results_dir / TIMELINE_FILE

    def log(self, step: Step, agent: int | None = None, part: Part | None = None) -> Path:
        name = "_".join(filter(None, (step.method, step.stage or step.kind)))
        suffix = ("" if agent is None else f"_agent{agent}") + ("" if part is None else f"_part{part.label}")
        return self.output_root / "logs" / (step.task or "all") / f"{name}{self.run_suffix}{suffix}.log"


@dataclass(frozen=True)
class Part:
    """One block of an evaluation's seeds, evaluated on its own (`split_episodes`)."""

    index: int
    """0-based."""
    count: int
    offset: int
    """Its first episode's index among the evaluation's seeds (`clsdp eval --seed-offset`)."""
    episodes: int

    @property
    def label(self) -> str:
        """`1of2`: how the part's files and timeline lines are named."""
        return f"{self.index + 1}of{self.count}"


def split_episodes(episodes: int, parts: int) -> list[Part]:
    """`episodes` cut into `parts` contiguous blocks (at most one per episode), the first ones one
    longer where they do not divide: split_episodes(5, 2) -> 3 from 0, 2 from 3."""
    count = max(1, min(parts, episodes))
    size, longer = divmod(episodes, count)
    blocks, offset = [], 0
    for index in range(count):
        n = size + (index < longer)
        blocks.append(Part(index, count, offset, n))
        offset += n
    return blocks


@dataclass(frozen=True)
class Step:
    """One step of the plan; `agents` are a training's runs (None: the joint run of a centralized method)."""

    kind: Kind
    task: str = ""
    method: str = ""
    stage: str = ""
    agents: tuple[int | None, ...] = ()

    @property
    def id(self) -> str:
        """`LiftBarrier/demos`, `LiftBarrier/depth`, `LiftBarrier/dataset`, `LiftBarrier/<method>/<stage>`,
        `LiftBarrier/<method>/eval`, `report`."""
        last = self.stage if self.kind == "train" else self.kind
        return "/".join(filter(None, (self.task, self.method, last)))

    @property
    def label(self) -> str:
        if self.kind != "train":
            return self.id
        who = "joint" if self.agents == (None,) else f"agents {self.agents[0]}-{self.agents[-1]}"
        return f"{self.id} ({who})"

    @property
    def spec(self) -> MethodSpec:
        return get_method(self.method)


def needs_geometry(spec: MethodSpec) -> bool:
    """Whether the method trains on a geometry key (depth, cameras, point clouds): a `--geometry` store."""
    return bool(set(spec.dataset_keys) & set(GEOMETRY_OBS_KEYS))


def geometry_methods(config: BenchmarkConfig) -> list[str]:
    """The benchmark's methods that train on geometry (none: no depth step, plain datasets)."""
    return [spec.name for spec in config.method_specs() if needs_geometry(spec)]


def build_steps(config: BenchmarkConfig) -> list[Step]:
    """Every step of the benchmark, in the order they run."""
    steps: list[Step] = []
    data_kinds: tuple[Kind, ...] = ("demos", "depth", "dataset") if geometry_methods(config) else ("demos", "dataset")
    for recipe in config.tasks:
        agents: tuple[int | None, ...] = tuple(range(task_spec(recipe.task).num_agents))
        steps += [Step(kind, recipe.task) for kind in data_kinds]
        for spec in config.method_specs():
            runs = (None,) if spec.centralized else agents
            steps += [Step("train", recipe.task, spec.name, stage, runs) for stage in spec.stages]
            steps.append(Step("eval", recipe.task, spec.name))
    steps.append(Step("report"))
    return steps


def step_needs(steps: list[Step]) -> dict[str, tuple[str, ...]]:
    """Step id -> the ids of the steps whose outputs it reads, for `steps` in `build_steps` order: a
    task's demos -> [depth] -> dataset chain, each method's first stage reads the dataset and every
    later stage (then the evaluation) the one before it, and the report reads every evaluation."""
    needs: dict[str, tuple[str, ...]] = {}
    data: dict[str, str] = {}  # task -> its last data step so far
    previous: dict[tuple[str, str], str] = {}  # (task, method) -> its last stage so far
    evaluations: list[str] = []
    for step in steps:
        if step.kind in ("demos", "depth", "dataset"):
            needs[step.id] = (data[step.task],) if step.task in data else ()
            data[step.task] = step.id
        elif step.kind in ("train", "eval"):
            needs[step.id] = (previous.get((step.task, step.method), data[step.task]),)
            previous[step.task, step.method] = step.id
            if step.kind == "eval":
                evaluations.append(step.id)
        else:
            needs[step.id] = tuple(evaluations)
    return needs
