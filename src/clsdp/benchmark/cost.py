"""How long a step should take: a per-step model calibrated on one measured LiftBarrier run.

The constants come from the first run in docs/results/liftbarrier_cpu/timeline.txt
(`scripts/liftbarrier_cpu.sh`, 2026-12-14, this 2-core CPU, 128 x 128 cameras, 64 px policy
images, the cpu preset, 2 workers; each duration is the gap to the next stamp):

    demos      340 s  for 100 demos x 114.66 expert steps (docs/expert_report.json) x 2 agents
    dataset     17 s  for the same 100 x 114.66 x 2 agent-frames
    w/o CLS   1269 s  stage 2, 8000 steps, both agents side by side (one process and core each)
    CLS-DP     330 s  stage 1, 2000 steps (validation every 250), both agents side by side
              1082 s  stage 2, 8000 steps, both agents side by side
    DP        1151 s  the joint policy, 8000 steps, one process with two threads
    eval       446, 302, 531 s  (w/o CLS, CLS-DP, DP) for 100 episodes of horizon 500, 2 workers;
               these include the script's 10-episode open-loop diagnosis, which the benchmark
               does not run, so evaluation estimates are a little high

giving the per-unit costs below. A step's estimate multiplies them by its size: demos and the
dataset by demos x expert steps x agents (the expert's mean length from the task's demo manifest
once recorded, else docs/expert_report.json, else a quarter of the horizon); a decentralized
stage by its steps x the waves of agents (ceil(agents / workers), one core each); the joint
policy by its steps x agents; an evaluation by episodes x horizon x agents (LiftBarrier's mix of
short successes and full-length failures is inside the constant). What the model does not know:
other camera or image sizes, a bigger model (LargeDP is costed as DP), other machines, and a
different success rate. The `--plan` output puts measured hours next to these estimates.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path

from clsdp.benchmark.config import BenchmarkConfig
from clsdp.benchmark.plan import TODO, BenchmarkPaths, Status, Step
from clsdp.envs.registry import task_spec

EXPERT_REPORT = Path(__file__).resolve().parents[3] / "docs" / "expert_report.json"
"""`clsdp demos report` of a source checkout: each task's expert mean steps."""
CALIBRATION = "docs/results/liftbarrier_cpu/timeline.txt (LiftBarrier, 2026-12-14)"


@dataclass(frozen=True)
class CostModel:
    demo_agent_step: float = 0.01483
    """Seconds per recorded expert step per agent (2 workers): 340 / (100 x 114.66 x 2)."""
    dataset_agent_frame: float = 0.00074
    """17 / (100 x 114.66 x 2)."""
    stage1_step: float = 0.165
    """One agent's stage-1 step on one core, validation included: 330 / 2000."""
    stage2_step: float = 0.147
    """One agent's stage-2 step on one core: (1269 + 1082) / 2 / 8000."""
    joint_step_agent: float = 0.0719
    """A joint policy's step per agent, all cores: 1151 / 8000 / 2."""
    eval_agent_step: float = 0.00426
    """Per agent and step of the horizon of an evaluation episode (2 workers): mean(446, 302, 531) / (100 x 500 x 2)."""
    report: float = 10.0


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
    if step.kind in ("demos", "dataset"):
        frames = recipe.demos * expert_steps(step.task, paths) * agents
        return frames * (model.demo_agent_step if step.kind == "demos" else model.dataset_agent_frame)
    if step.kind == "eval":
        return recipe.eval_episodes * recipe.episode_horizon() * agents * model.eval_agent_step
    spec = step.spec
    train_field = spec.train_field(step.stage)
    steps = recipe.stage(train_field).steps
    if spec.centralized:
        return steps * agents * model.joint_step_agent
    per_step = model.stage2_step if train_field == "stage2" else model.stage1_step
    return steps * per_step * math.ceil((runs or len(step.agents)) / max(1, config.workers))


def remaining_seconds(step: Step, status: Status, config: BenchmarkConfig, paths: BenchmarkPaths,
                      model: CostModel = CostModel()) -> float:
    """The model's seconds for what is left of a step still to do (0 for any other state)."""
    if status.state != TODO:
        return 0.0
    runs = len(status.agents) if step.kind == "train" else None
    return estimate_seconds(step, config, paths, model, runs) * status.left
