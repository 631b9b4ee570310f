"""`clsdp analyze attribution`: Integrated Gradients maps along one evaluation rollout, per method.

For every (method, run) pair the team is rolled out on the same evaluation seed (DDIM for a
diffusion method, z = the prior's mean for latent methods, so every chunk is a deterministic
function of the window; the env renders depth for a team that reads it). At each asked control
step, agent `--agent`'s policy window is attributed (`attribution.attribute`); a method whose
policies read no image is refused before anything is loaded.
Writes `<out>/attribution.png` (control steps across, methods down: heat maps over the agent's
camera frames) and `<out>/attribution.json` (every map's target, baseline target, attribution sum
and completeness error, with the command, config and commit).

    clsdp analyze attribution --task LiftBarrier --checkpoint runs/clsdp runs/wo_cls --method clsdp wo_cls \
        --steps 0 60 120 180 --agent 0 --camera-height 128 --camera-width 128 --out docs/analysis/attribution
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch

from clsdp.analysis.attribution import Attribution, Baseline, Target, attribute, check_attributable
from clsdp.analysis.results import write_json
from clsdp.atomic import atomic_output
from clsdp.constants import OBS_IMAGE
from clsdp.envs.make import make_env
from clsdp.envs.registry import task_spec
from clsdp.evaluation.rollout import agent_generators, obs_mode_for
from clsdp.methods import DEFAULT_METHOD, DeploySettings, MethodName, MethodSpec, get_method
from clsdp.runs.team_loader import TeamLoader, check_camera, check_task
from clsdp.seeds import eval_seeds

SCHEMA = "clsdp.attribution/1"


@dataclass
class AttributionArgs:
    """Integrated Gradients of the action chunk with respect to one agent's camera, along a rollout."""

    task: str
    checkpoint: tuple[Path, ...]
    """Run roots (or exported teams), one per --method, in the same order."""
    method: tuple[MethodName, ...] = (DEFAULT_METHOD,)
    seed: int | None = None
    """Evaluation seed of the rollout (default: the first evaluation seed)."""
    steps: tuple[int, ...] = (0, 60, 120, 180)
    """Control steps at which the window is attributed."""
    agent: int = 0
    target: Target = "executed_motion"
    """Scalar of the chunk: how far the agent's executed arm-joint targets move it from its current qpos
    (L2), their L2 norm (`executed_norm`), or its mean gripper command (`gripper`)."""
    baseline: Baseline = "black"
    ig_steps: int = 64
    """Gauss-Legendre points of the IG integral."""
    camera_height: int = 128
    """Must match the demos the policies were trained on."""
    camera_width: int = 128
    instruction_split: str = "heldout"
    out: Path = Path("outputs/analysis/attribution")


@dataclass(frozen=True)
class MapAt:
    step: int
    frame: np.ndarray
    """(H, W, 3) uint8: the agent's camera frame at the step."""
    attribution: Attribution


def check_args(args: AttributionArgs) -> None:
    """Refuse inconsistent options, and runs of another task or camera size, before any rollout."""
    if len(args.checkpoint) != len(args.method):
        raise ValueError(f"give one --method per --checkpoint ({len(args.checkpoint)} runs, {len(args.method)} methods)")
    if not args.steps or min(args.steps) < 0:
        raise ValueError(f"--steps must be control steps >= 0, got {args.steps}")
    if not 0 <= args.agent < task_spec(args.task).num_agents:
        raise ValueError(f"--agent {args.agent}: the task has {task_spec(args.task).num_agents} agents")
    if args.ig_steps < 2:
        raise ValueError(f"--ig-steps must be >= 2, got {args.ig_steps}")
    task = task_spec(args.task)
    for run, method in zip(args.checkpoint, args.method, strict=True):
        spec = get_method(method)
        check_attributable(spec)
        check_task(run, spec, task.num_agents, task.name)
        check_camera(run, spec, task.num_agents, (args.camera_height, args.camera_width))


def deploy_settings(spec: MethodSpec) -> DeploySettings:
    """Deterministic chunks: DDIM for a diffusion method (its own inference otherwise), the prior's mean."""
    return DeploySettings(sampler="ddim" if spec.samples_by_diffusion else None, latent_from="mean")


def rollout_maps(args: AttributionArgs, run: Path, method: str, seed: int) -> list[MapAt]:
    """Roll the team out on `seed` to the last asked step; attribute agent `args.agent`'s window at each."""
    spec, task = get_method(method), task_spec(args.task)
    team = TeamLoader(run, spec.name, task.num_agents, deploy_settings(spec))()
    env = make_env(task.name, obs_mode=obs_mode_for(team), camera_size=(args.camera_height, args.camera_width),
                   instruction_split=args.instruction_split)
    maps = []
    try:
        obs, _ = env.reset(seed=seed)
        team.reset()
        generators = agent_generators(seed, task.num_agents)
        for step in range(max(args.steps) + 1):
            action = team.act(env, obs, generators)  # every policy has now queued the window ending at `step`
            if step in args.steps:
                policy = team.policy_of(args.agent)
                frame = env.unwrapped.local_observation(obs, args.agent)[OBS_IMAGE][0].cpu().numpy()
                result = attribute(policy, policy.observation_window(), args.agent, spec, args.target,
                                   args.baseline, args.ig_steps, noise_seed=seed)
                maps.append(MapAt(step, frame, result))
            obs, *_ = env.step(action)
    finally:
        env.close()
    return maps


def plot_strip(rows: dict[str, list[MapAt]], path: Path, title: str) -> None:
    """Heat maps over the camera frames: one row per method, one column per control step."""
    from matplotlib.figure import Figure

    labels = list(rows)
    cols = max(len(r) for r in rows.values())
    fig = Figure(figsize=(2.4 * cols, 2.6 * len(labels) + 0.4))
    axes = fig.subplots(len(labels), cols, squeeze=False)
    for r, label in enumerate(labels):
        for c, item in enumerate(rows[label]):
            ax = axes[r][c]
            heat = torch.from_numpy(item.attribution.heat)[None, None]
            heat = torch.nn.functional.interpolate(heat, size=item.frame.shape[:2], mode="bilinear")[0, 0].numpy()
            scale = np.percentile(heat, 99) or 1.0
            ax.imshow(item.frame)
            ax.imshow(np.clip(heat / scale, 0, 1), cmap="jet", alpha=0.45)
            ax.set_title(f"{label}, step {item.step}", fontsize=8)
            ax.set_xlabel(f"completeness err {100 * item.attribution.relative_completeness_error:.1f}%", fontsize=7)
            ax.set_xticks([])
            ax.set_yticks([])
        for c in range(len(rows[label]), cols):
            axes[r][c].axis("off")
    fig.suptitle(title, fontsize=8)
    fig.tight_layout()
    with atomic_output(path) as tmp:
        fig.savefig(tmp, format="png", dpi=110)


def run_attribution(args: AttributionArgs) -> Path:
    """Attribute along each method's rollout; write the strip and the JSON; returns the JSON path."""
    check_args(args)
    seed = eval_seeds(1)[0] if args.seed is None else args.seed
    rows: dict[str, list[MapAt]] = {}
    for run, method in zip(args.checkpoint, args.method, strict=True):
        rows[get_method(method).label] = rollout_maps(args, run, method, seed)
    args.out.mkdir(parents=True, exist_ok=True)
    plot_strip(rows, args.out / "attribution.png",
               f"{task_spec(args.task).name}, seed {seed}, agent {args.agent}\nIntegrated Gradients of the chunk's "
               f"{args.target} ({args.baseline} baseline, {args.ig_steps} steps)")
    payload = {"task": task_spec(args.task).name, "seed": seed, "agent": args.agent, "methods": {
        label: [{"step": m.step, "target": m.attribution.target, "baseline_target": m.attribution.baseline_target,
                 "attribution_sum": m.attribution.attribution_sum,
                 "completeness_error": m.attribution.completeness_error,
                 "relative_completeness_error": m.attribution.relative_completeness_error} for m in maps]
        for label, maps in rows.items()}}
    return write_json(args.out / "attribution.json", SCHEMA, payload, args)
