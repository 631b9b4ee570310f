"""How long a step should take: a per-step model calibrated on measured runs of this CPU.

The constants come from the first run in docs/results/liftbarrier_cpu/timeline.txt
(`scripts/liftbarrier_cpu.sh`, 2026-12-14, this 2-core CPU, 128 x 128 cameras, 64 px policy
images, the cpu preset, 2 workers; each duration is the gap to the next stamp):

    demos      340 s  for 100 demos x 114.66 expert steps (docs/expert_report.json) x 2 agents
    dataset     17 s  for the same 100 x 114.66 x 2 agent-frames

giving the per-unit costs below. The training steps come from the six-task benchmark instead
(docs/results/benchmark_cpu/timeline.txt). A per-agent stage 2 (w/o CLS, CLS-DP): its attempts on
two-agent tasks (one wave: a task with more agents than workers trains its last agent alone, on
every core) that trained from step 0 to the end with no earlier attempt, before 2026-12-21 (before
CLS-DP's prior read shifted frames), seconds over steps (validation every 1000):

    PlaceFood           w/o CLS 0.398 s a step   CLS-DP 0.227
    LiftBarrier         w/o CLS 0.223            CLS-DP 0.202
    TwoRobotsStackCube                           CLS-DP 0.171   (median 0.223)

(the LiftBarrier timeline's first run, 1269 s and 1082 s for 8000 steps of w/o CLS and CLS-DP on
2026-12-14, gave 0.147, two thirds of the benchmark's step). CLS-DP's stage 1: its contextualizer
attempts that trained from step 0 to the end with no earlier attempt, seconds over steps x waves of
agents (validation every 250):

    LiftBarrier         683.6 s  2000 steps, 1 wave   0.342 s a step
    TwoRobotsStackCube  827.6 s  3000 steps, 1 wave   0.276 s
    CameraAlignment    1288.6 s  2000 steps, 2 waves  0.322 s   (median 0.322)

(the LiftBarrier timeline's second run, 1133 s for 2000 steps on 2026-12-15, overstated the
benchmark's stage 1 by 1.8x), and likewise its DP and LargeDP attempts, seconds over steps x the
method's step ratio (below; LargeDP 1.58), one process with two threads:

    LiftBarrier     DP 0.267 s a step   LargeDP 0.161      (2 agents)
    PlaceFood       DP 0.220            LargeDP 0.294      (2 agents)
    CameraAlignment DP 0.236            LargeDP 0.142      (3 agents)   (median 0.228)

The third agent's camera does not show in them, so the joint step is costed per step, not per agent
(the LiftBarrier timeline's first DP run took 1151 s for 8000 steps).

A step's estimate multiplies them by its size: demos, their depth re-render and the dataset by
demos x expert steps x agents (the expert's mean length from the task's demo manifest once recorded,
else docs/expert_report.json, else a quarter of the horizon); a decentralized stage by its steps x
the waves of agents (ceil(agents / workers), one core each; an upper bound where a lone last wave
gets more threads); the joint policy by its steps; an evaluation by episodes x horizon x agents,
an upper bound: a failing episode runs to the horizon, a success ends sooner. A latent policy stage
whose prior reads shifted frames (`latent_image_shift`) adds, per wave, the prior on SHIFTED_VIEWS - 1
more views of every frame (`shifted_prior_frame_view`: the stage-2 step scaled by a measured ratio, below).

The evaluation's cost per executed agent-step comes from the six-task benchmark's first 16 cells
(docs/results/benchmark_cpu/timeline.txt, 2026-12-15 to 12-19, 2 workers, 2-agent tasks): each
evaluation's seconds over its results file's summed episode lengths x agents. They range from
0.0096 (DP3 XYZ on LiftBarrier) to 0.0205 s (LargeDP on PlaceFood); the median is 0.0139 s.
Those evaluations rendered the global camera too, and every step's cameras; evaluation no longer
does either (`clsdp bench env`: an env step with the agents' cameras only is 1.43x faster on
LiftBarrier, 1.30x on TakePhoto; `clsdp bench rollout`: rendering only the steps a policy reads
makes evaluation steps faster, docs/results/bench_rollout/), so the constant overstates the later ones further.

The depth re-render and the other methods' training steps are scaled from those constants by
ratios of runs made side by side on the same CPU:

    depth      `clsdp demos depth` on 2 LiftBarrier demos recorded with `clsdp demos --task LiftBarrier
               --num 2 --camera-height 128 --camera-width 128` (1 worker each, 2026-12-15, while a
               benchmark ran beside them): the second file took 6.54 s to re-render, 7.47 s to record
               (109 steps each), so re-rendering costs 0.88x recording per step; the first file of a
               run also starts the env, ~26 s per worker
    training   benchmarks/step_costs.json, written by `clsdp bench step-costs --out
               benchmarks/step_costs.json` (`clsdp.speed.step_costs`; the file records its command,
               commit, date and every round's seconds): each method's step over its baseline's, DP for a centralized
               method (it scales `joint_step`), w/o CLS for a per-agent one (it scales
               `stage2_step`); in the same rounds, the frozen prior on one frame and one shifted
               view over w/o CLS's step (it scales `stage2_step` into `shifted_prior_frame_view`)

What the model does not know: other camera or image sizes, other machines (the timeline's `run`
lines record each machine's reference seconds since 2026-12-24, `machine.py`, so that a later
calibration can scale by them; the constants above predate them), a different success
rate, reading the real store (zarr images, 512-point clouds) rather than synthetic batches, and
evaluations of the geometry methods, whose env renders depth too (costed as rgb ones). The
`--plan` output puts measured hours next to these estimates.
"""

from __future__ import annotations

import functools
import json
import math
from dataclasses import dataclass, field
from pathlib import Path

from clsdp.benchmark.config import CONFIG_DIR, STEP_COSTS_FILE, BenchmarkConfig
from clsdp.benchmark.plan import TODO, Status
from clsdp.benchmark.steps import BenchmarkPaths, Step
from clsdp.envs.registry import task_spec
from clsdp.methods.prior_cache import SHIFTED_VIEWS

EXPERT_REPORT = Path(__file__).resolve().parents[3] / "docs" / "expert_report.json"
"""`clsdp demos report` of a source checkout: each task's expert mean steps."""
CALIBRATION = "docs/results/liftbarrier_cpu/timeline.txt (LiftBarrier, 2026-12-14)"
DEPTH_VS_DEMOS = 0.88
"""A depth re-render step's seconds over a recorded one's (6.54 s / 7.47 s, 109 steps, 2026-12-15)."""
STEP_COSTS = CONFIG_DIR / STEP_COSTS_FILE
"""benchmarks/step_costs.json, written by `clsdp bench step-costs`: method -> its training step over its
baseline's (DP when centralized, w/o CLS when per agent), and the shifted prior view's cost over w/o
CLS's step. A file rather than a table here, so that no module but a method's own spells its name."""
STEP_COSTS_SCHEMA = "clsdp.benchmark.step_costs/2"


@dataclass(frozen=True)
class StepCosts:
    """What benchmarks/step_costs.json measured."""

    train_step_ratio: dict[str, float]
    """Method -> its training step over its baseline's (a method not listed: 1)."""
    shifted_prior_view_ratio: float
    """The frozen prior on one frame and one shifted view over the per-agent baseline's step."""


@functools.cache
def step_costs(path: Path = STEP_COSTS) -> StepCosts:
    """The measured ratios of `path` (none when it is missing, e.g. an installed package: every method
    is then costed as its baseline and the shifted prior cache as free); ValueError for a file that
    does not parse or check."""
    if not path.is_file():
        return StepCosts({}, 0.0)
    data = json.loads(path.read_text())
    if data.get("schema") != STEP_COSTS_SCHEMA:
        raise ValueError(f"{path}: schema {data.get('schema')!r} is not {STEP_COSTS_SCHEMA!r}")
    ratios = {str(name): float(ratio) for name, ratio in data["train_step_ratio"].items()}
    bad = [f"train_step_ratio.{name}" for name, ratio in ratios.items() if not ratio > 0]
    prior_view = data.get("shifted_prior_view_ratio")
    if not isinstance(prior_view, int | float) or not prior_view > 0:
        bad.append("shifted_prior_view_ratio")
    if bad:
        raise ValueError(f"{path}: {bad[0]} must be a number > 0")
    return StepCosts(ratios, float(prior_view))


@dataclass(frozen=True)
class CostModel:
    demo_agent_step: float = 0.01483
    """Seconds per recorded expert step per agent (2 workers): 340 / (100 x 114.66 x 2)."""
    dataset_agent_frame: float = 0.00074
    """17 / (100 x 114.66 x 2)."""
    depth_agent_step: float = 0.01483 * DEPTH_VS_DEMOS
    """A demo step's depth re-render per agent (2 workers): `demo_agent_step` x `DEPTH_VS_DEMOS`."""
    depth_start: float = 26.0
    """Seconds for `clsdp demos depth` to start its envs (the workers start side by side)."""
    stage1_step: float = 0.322
    """One agent's stage-1 step on one core, validation included: the median of the benchmark's
    uninterrupted contextualizer attempts (1288.6 / 2000 / 2 waves, CameraAlignment)."""
    stage2_step: float = 0.2226
    """One agent's stage-2 step on one core, validation included: the median of the benchmark's
    uninterrupted per-agent stage-2 attempts on two-agent tasks (1780.6 / 8000, w/o CLS on LiftBarrier)."""
    joint_step: float = 0.228
    """A joint policy's step (DP's), all cores, whatever the agent count: the median of the benchmark's
    uninterrupted DP and LargeDP attempts, each over its step ratio."""
    eval_agent_step: float = 0.0139
    """Per agent and executed step of an evaluation episode (2 workers): the benchmark cells' median."""
    report: float = 10.0
    train_step_ratio: dict[str, float] = field(default_factory=lambda: dict(step_costs().train_step_ratio))
    """Method -> its training step over its baseline's (`STEP_COSTS`; 1 for a method not listed)."""
    shifted_prior_view_ratio: float = field(default_factory=lambda: step_costs().shifted_prior_view_ratio)
    """The frozen prior on one frame and one shifted view over `stage2_step` (`STEP_COSTS`)."""

    @property
    def shifted_prior_frame_view(self) -> float:
        """Seconds for the frozen prior on one frame and one shifted view (one core)."""
        return self.stage2_step * self.shifted_prior_view_ratio


def expert_steps(task: str, paths: BenchmarkPaths) -> float:
    """The expert's mean episode length on `task`: the recorded demos', the expert report's, or horizon / 4."""
    for source, key, pick in ((paths.demo_dir(task) / "manifest.json", "mean_steps", None),
                              (EXPERT_REPORT, "mean_steps_successful", task)):
        try:
            data = json.loads(source.read_text())
            if pick is None:
                return float(data[key])
            return float(next(t[key] for t in data["tasks"] if t["task"] == pick))
        except (OSError, ValueError, KeyError, TypeError, StopIteration):
            continue
    return task_spec(task).max_episode_steps / 4


def estimate_seconds(step: Step, config: BenchmarkConfig, paths: BenchmarkPaths, model: CostModel = CostModel(),
                     runs: int | None = None) -> float:
    """The model's wall-clock seconds for the whole step (a training: for `runs` of its agents, default all)."""
    if step.kind == "report":
        return model.report
    recipe = config.recipe(step.task)
    agents = task_spec(step.task).num_agents
    if step.kind in ("demos", "depth", "dataset"):
        frames = recipe.demos * expert_steps(step.task, paths) * agents
        if step.kind == "depth":
            return model.depth_start + frames * model.depth_agent_step
        return frames * (model.demo_agent_step if step.kind == "demos" else model.dataset_agent_frame)
    if step.kind == "eval":
        return recipe.eval_episodes * recipe.episode_horizon() * agents * model.eval_agent_step
    spec = step.spec
    train_field = spec.train_field(step.stage)
    steps = recipe.stage(train_field).steps
    ratio = model.train_step_ratio.get(spec.name, 1.0)
    if spec.centralized:
        return steps * model.joint_step * ratio
    per_step = model.stage2_step if train_field == "stage2" else model.stage1_step
    cache = (SHIFTED_VIEWS - 1) * recipe.demos * expert_steps(step.task, paths) * model.shifted_prior_frame_view \
        if _caches_shifted_views(config, step) else 0.0
    return (steps * per_step * ratio + cache) * math.ceil((runs or len(step.agents)) / max(1, config.workers))


def _caches_shifted_views(config: BenchmarkConfig, step: Step) -> bool:
    """Whether the stage caches the prior on SHIFTED_VIEWS shifted frames (a latent policy stage with
    `latent_image_shift`); the calibrated stage-2 step already holds the one plain view."""
    if step.stage != step.spec.policy_stage:
        return False
    expert = config.recipe(step.task).method_config(config.preset, step.spec.name).action_expert
    return expert.use_latent and expert.latent_image_shift > 0


def remaining_seconds(step: Step, status: Status, config: BenchmarkConfig, paths: BenchmarkPaths,
                      model: CostModel = CostModel()) -> float:
    """The model's seconds for what is left of a step still to do (0 for any other state)."""
    if status.state != TODO:
        return 0.0
    runs = len(status.agents) if step.kind == "train" else None
    return estimate_seconds(step, config, paths, model, runs) * status.left
