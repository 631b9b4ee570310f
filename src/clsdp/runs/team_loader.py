"""Load a trained (or exported) run's deployed policies as the `Team` its method's spec drives.

`TeamLoader` is picklable, so each evaluation worker process loads the team once; `describe`
loads it in the parent first, so a bad run fails before any worker starts. `TeamLoader.from_run`
reads the method and the team size from the run's own checkpoints (`deployed_method`), for
callers that are given a run folder only (`clsdp.api.load_team`).
"""

from __future__ import annotations

import dataclasses
import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from clsdp.config import to_dict
from clsdp.config.dims import TaskDims
from clsdp.constants import ACTION_DIM
from clsdp.envs.registry import task_spec
from clsdp.methods import DeploySettings, MethodSpec, get_method, method_of
from clsdp.methods.team import Team
from clsdp.models.policy import ChunkedPolicy
from clsdp.runs.checkpoints import (
    check_compatible,
    checkpoint_entry,
    latest_method_checkpoint,
    load_stage_model,
    read_checkpoint_config,
)
from clsdp.runs.layout import (
    CAMERA_HW,
    DATASET_FINGERPRINT,
    DEPLOYMENT_MANIFEST,
    TRAINED_TASK,
    latest_checkpoint,
    policy_run_dirs,
    stage_run_dirs,
)


def load_policies(run_root: Path, spec: MethodSpec, num_agents: int, settings: DeploySettings = DeploySettings(),
                  action_dim: int = ACTION_DIM, use_ema: bool = True) -> list[ChunkedPolicy]:
    """The deployed policies of a run root for a task with `num_agents` arms: one per agent
    (<root>/agent<i>/<policy stage>) or the centralized one (<root>/joint/<policy stage>), each
    from its latest checkpoint. Raises when a checkpoint's method, agent count or action dim differ."""
    policies = []
    for run_dir in policy_run_dirs(run_root, spec, num_agents):
        ckpt = latest_method_checkpoint(run_dir, spec.name)
        model = load_stage_model(ckpt, spec.policy_stage, num_agents, action_dim, use_ema)
        policy = spec.make_policy(model, settings)
        if settings.n_action_steps is not None:
            policy.dims = executing(policy.dims, settings.n_action_steps, ckpt)
        policies.append(policy)
    return policies


def executing(dims: TaskDims, n_action_steps: int, ckpt: Path) -> TaskDims:
    """`dims` with another executed length; ValueError naming the checkpoint when its chunk is too short."""
    longest = dims.horizon - dims.history + 1
    if not 1 <= n_action_steps <= longest:
        raise ValueError(f"--n-action-steps {n_action_steps}: {ckpt} predicts chunks of {dims.horizon} steps from "
                         f"{dims.history} observations, so 1..{longest} of them can be executed")
    return dataclasses.replace(dims, n_action_steps=n_action_steps)


def training_only_parameters(run_root: Path, spec: MethodSpec, num_agents: int) -> int:
    """Parameters trained but not deployed, summed over the team (sizes from each policy's config)."""
    total = 0
    for run_dir in policy_run_dirs(run_root, spec, num_agents):
        ckpt = latest_method_checkpoint(run_dir, spec.name)
        cfg = read_checkpoint_config(ckpt)[0]
        check_compatible(cfg, ckpt, num_agents, None)
        total += spec.training_only_parameters(cfg)
    return total


def _recorded(run_root: Path, spec: MethodSpec, num_agents: int, key: str, what: str) -> Any:
    """The value every policy checkpoint's config records under `key` (None when none records it);
    raises when the policies disagree."""
    values = set()
    for run_dir in policy_run_dirs(run_root, spec, num_agents):
        value = checkpoint_entry(latest_method_checkpoint(run_dir, spec.name), key)
        if value is not None:
            values.add(tuple(value) if isinstance(value, list) else value)
    if len(values) > 1:
        raise ValueError(f"{run_root}: the policies were trained on different {what} {sorted(values)}")
    return next(iter(values), None)


def trained_camera_hw(run_root: Path, spec: MethodSpec, num_agents: int) -> tuple[int, int] | None:
    """[height, width] of the demo cameras the run's policies were trained on, or None when unrecorded.

    Read from each policy checkpoint's config (runs trained since the entry exists; all must
    agree), else from an exported team's deployment manifest.
    """
    hw = _recorded(run_root, spec, num_agents, CAMERA_HW, "camera sizes")
    manifest = Path(run_root) / DEPLOYMENT_MANIFEST
    if hw is None and manifest.is_file():
        hw = json.loads(manifest.read_text()).get(CAMERA_HW)
    return None if hw is None else tuple(hw)


def trained_task(run_root: Path, spec: MethodSpec, num_agents: int) -> str | None:
    """The gym id of the task the run's policies were trained on (all must agree; an exported team's
    manifest when its checkpoints do not record it), or None for runs trained before the entry existed."""
    task = _recorded(run_root, spec, num_agents, TRAINED_TASK, "tasks")
    manifest = Path(run_root) / DEPLOYMENT_MANIFEST
    if task is None and manifest.is_file():
        task = json.loads(manifest.read_text()).get(TRAINED_TASK)
    return task


def check_task(run_root: Path, spec: MethodSpec, num_agents: int, task: str) -> None:
    """Refuse to deploy a team on another task than the one whose demos it was trained on."""
    refuse_other_task(trained_task(run_root, spec, num_agents), task,
                      f"--task {task_spec(task).name}: the policies of {run_root}")


def refuse_other_task(trained: str | None, task: str, what: str) -> None:
    """Raise ValueError when `trained` (a recorded task; None: unrecorded) is not `task`; `what` opens the message."""
    if trained is not None and task_spec(trained).name != task_spec(task).name:
        raise ValueError(f"{what} were trained on {task_spec(trained).name} demos")


def trained_dataset_fingerprint(run_root: Path, spec: MethodSpec, num_agents: int) -> str | None:
    """The fingerprint of the dataset the run's policies were trained on (all must agree), or None
    for runs trained before checkpoints recorded it."""
    return _recorded(run_root, spec, num_agents, DATASET_FINGERPRINT, "datasets")


def check_camera(run_root: Path, spec: MethodSpec, num_agents: int, camera_hw: tuple[int, int]) -> None:
    """Refuse an evaluation camera size that differs from the one the policies were trained on."""
    refuse_other_camera(trained_camera_hw(run_root, spec, num_agents), camera_hw, run_root,
                        f"camera {camera_hw[0]}x{camera_hw[1]} (--camera-height/--camera-width)")


def refuse_other_camera(trained: tuple[int, int] | None, camera_hw: tuple[int, int], run_root: Path, what: str) -> None:
    """Raise ValueError when `camera_hw` is not `trained` (the run's recorded demo cameras; None:
    unrecorded); `what` opens the message."""
    if trained is not None and tuple(camera_hw) != tuple(trained):
        raise ValueError(f"{what} differs from the {trained[0]}x{trained[1]} demo cameras the policies of {run_root} "
                         "were trained on")


def deployed_method(run_root: Path) -> tuple[str, int]:
    """(method name, number of agents) of the deployed policies under a run root (`clsdp train
    --out` or `clsdp export --out`), read from the configs of their latest checkpoints.

    Raises FileNotFoundError naming `run_root` when it holds no deployed policy's checkpoint, and
    ValueError when its policies are of several methods or team sizes.
    """
    root = Path(run_root)
    if not root.is_dir():
        raise FileNotFoundError(f"{root}: no such run folder")
    found = set()
    for run_dir in stage_run_dirs(root):
        ckpt = latest_checkpoint(run_dir)
        if ckpt is None:
            continue
        cfg, raw = read_checkpoint_config(ckpt)
        spec = method_of(cfg)
        if raw.get("stage") == spec.policy_stage:
            found.add((spec.name, cfg.dims.num_agents))
    if not found:
        raise FileNotFoundError(f"{root} is not a trained run: it holds no deployed policy's checkpoint "
                                "(agent<i>/<stage>/checkpoints/step_*/ or joint/<stage>/checkpoints/step_*/, "
                                "as `clsdp train --out` and `clsdp export --out` write them)")
    if len(found) > 1:
        raise ValueError(f"{root} holds policies of several methods or team sizes {sorted(found)}: one run per folder")
    return found.pop()


@dataclass(frozen=True)
class TeamLoader:
    """Calling it loads the run's deployed policies into their method's `Team`."""

    run_dir: Path
    method: str
    num_agents: int
    settings: DeploySettings = DeploySettings()

    @classmethod
    def from_run(cls, run_dir: Path, settings: DeploySettings = DeploySettings()) -> TeamLoader:
        """The loader of a run folder's team, with the method and team size its checkpoints record."""
        method, num_agents = deployed_method(run_dir)
        return cls(Path(run_dir), method, num_agents, settings)

    @property
    def spec(self) -> MethodSpec:
        return get_method(self.method)

    def __call__(self) -> Team:
        return self.spec.make_team(load_policies(self.run_dir, self.spec, self.num_agents, self.settings), self.num_agents)

    def deployed_checkpoints(self) -> list[Path]:
        """The checkpoint folder each deployed policy loads (the latest of its run)."""
        return [latest_method_checkpoint(d, self.method) for d in policy_run_dirs(self.run_dir, self.spec, self.num_agents)]

    def describe(self) -> dict[str, Any]:
        """Preset, encoder name, parameter counts, training data and the deployed stage's config (the
        first policy's) of the run; loads it, so a bad run fails early."""
        team = self()
        cfg = read_checkpoint_config(self.deployed_checkpoints()[0])[0]
        return {
            "preset": cfg.preset,
            "encoder": self.spec.encoder_description(cfg),
            "deployment_parameters": team.parameter_count(),
            "training_only_parameters": training_only_parameters(self.run_dir, self.spec, self.num_agents),
            "dataset_fingerprint": trained_dataset_fingerprint(self.run_dir, self.spec, self.num_agents),
            "trained_config": to_dict(cfg),
            "trained_task": self.trained_task(),
        }

    def trained_task(self) -> str | None:
        """The task name (a TASK_SPECS key) whose demos trained the policies; None when unrecorded."""
        trained = trained_task(self.run_dir, self.spec, self.num_agents)
        return None if trained is None else task_spec(trained).name
