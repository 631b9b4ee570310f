"""`clsdp analyze trace`: one evaluation episode, step by step, to see how a policy fails.

The progress table says which phase an episode never reached; the trace says what the arms did
instead. It rolls a trained team out on one seed exactly as `clsdp eval` does (same reset, same
diffusion noise per (seed, agent), same deployment settings), and records at every control step
each agent's TCP position, gripper command and joints, each task object's position, and the
first step of every task condition. Writes `<out>/trace.json` (with the command, config and
commit; `series` holds one list per quantity, step by step) and `<out>/trace.png` (TCP and object
heights, and their distance to the goal where the task has one, against the step).

    clsdp analyze trace --task TwoRobotsStackCube --method state_dp --seed-split val --episode 0 \
        --checkpoint outputs/experiments/state_only/TwoRobotsStackCube_async_seed1 --out docs/learning/x/trace
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from clsdp.analysis.results import write_json
from clsdp.atomic import atomic_output
from clsdp.constants import agent_uid
from clsdp.envs.episode import reset_episode
from clsdp.envs.make import make_env
from clsdp.envs.registry import task_spec
from clsdp.evaluation.rollout import TeamInEnv, condition_flags, obs_mode_for
from clsdp.methods import DEFAULT_METHOD, MethodName, get_method
from clsdp.runs.team_loader import TeamLoader, check_camera, check_task
from clsdp.seeds import SeedSplit, split_seeds

SCHEMA = "clsdp.trace/1"
DIGITS = 4
"""Decimals kept in the JSON (0.1 mm, 1e-4 rad)."""
GOAL = "goal_region"


@dataclass
class TraceArgs:
    """One episode of a trained team, step by step: TCPs, grippers, joints, objects, conditions."""

    task: str
    checkpoint: Path
    """Run root (or exported team)."""
    method: MethodName = DEFAULT_METHOD
    seed_split: SeedSplit = "val"
    """`val` (the recipe choices' seeds), `eval` or `demo`."""
    episode: int = 0
    """Index of the seed in the split (the episode index of `clsdp eval --seed-split` on it)."""
    camera_height: int = 128
    """Must match the demos the policies were trained on."""
    camera_width: int = 128
    max_steps: int | None = None
    """Override the task's max_episode_steps."""
    out: Path = Path("outputs/analysis/trace")


def trace_episode(args: TraceArgs) -> dict:
    """Roll the team out on the episode's seed; the per-step record."""
    spec, task = get_method(args.method), task_spec(args.task)
    check_task(args.checkpoint, spec, task.num_agents, task.name)
    check_camera(args.checkpoint, spec, task.num_agents, (args.camera_height, args.camera_width))
    if args.episode < 0:
        raise ValueError(f"--episode must be >= 0, got {args.episode}")
    (seed,) = split_seeds(args.seed_split, 1, args.episode)
    team = TeamLoader(args.checkpoint, spec.name, task.num_agents)()
    env = make_env(task.name, obs_mode=obs_mode_for(team), camera_size=(args.camera_height, args.camera_width),
                   instruction_split="train" if args.seed_split == "demo" else "heldout")  # as `clsdp eval`
    limit = args.max_steps or task.max_episode_steps
    agents = [agent_uid(i) for i in range(task.num_agents)]
    series: dict = {"step": [], "tcp": {a: [] for a in agents}, "gripper": {a: [] for a in agents},
                    "qpos": {a: [] for a in agents}, "objects": {}}
    first_steps: dict[str, int] = {}
    try:
        obs, _ = reset_episode(env, seed)
        acting = TeamInEnv(team, env)
        acting.reset(seed)
        base = env.unwrapped
        objects = base.task_actors()
        series["objects"] = {name: [] for name in objects}
        for step in range(1, limit + 1):
            action = acting.act(obs)
            obs, _, _, _, info = env.step(action)
            series["step"].append(step)
            for agent, arm in zip(agents, base.agent.agents, strict=True):
                series["tcp"][agent].append(_rounded(arm.tcp.pose.p[0]))
                series["gripper"][agent].append(round(float(action[agent][..., -1].item()), DIGITS))
                series["qpos"][agent].append(_rounded(arm.robot.get_qpos()[0]))
            for name, actor in objects.items():
                series["objects"][name].append(_rounded(actor.pose.p[0]))
            for name, held in condition_flags(info).items():
                if held:
                    first_steps.setdefault(name, step)
            if "success" in first_steps:
                break
    finally:
        env.close()
    return {"task": task.name, "method": spec.name, "method_label": spec.label, "seed": seed,
            "seed_split": args.seed_split, "first_steps": first_steps, "series": series}


def _rounded(values) -> list[float]:
    return [round(float(v), DIGITS) for v in np.asarray(values.cpu() if hasattr(values, "cpu") else values)]


def plot_trace(trace: dict, path: Path) -> None:
    """Heights of every TCP and object against the step, and their xy distance to the goal where there is one."""
    from matplotlib.figure import Figure

    series = trace["series"]
    steps = series["step"]
    has_goal = GOAL in series["objects"]
    fig = Figure(figsize=(7.5, 5.0 if has_goal else 2.8))
    axes = fig.subplots(2 if has_goal else 1, 1, sharex=True, squeeze=False)[:, 0]
    lines = {f"TCP {a}": points for a, points in series["tcp"].items()}
    lines |= {name: points for name, points in series["objects"].items() if name != GOAL}
    for label, points in lines.items():
        xyz = np.asarray(points)
        style = "-" if label.startswith("TCP") else "--"
        axes[0].plot(steps, xyz[:, 2], style, label=label, linewidth=1)
        if has_goal:
            goal = np.asarray(series["objects"][GOAL])
            axes[1].plot(steps, np.linalg.norm(xyz[:, :2] - goal[:, :2], axis=1), style, label=label, linewidth=1)
    axes[0].set_ylabel("height (m)")
    if has_goal:
        axes[1].set_ylabel("xy distance to the goal (m)")
    axes[-1].set_xlabel("control step")
    axes[0].legend(fontsize=7, ncol=2)
    reached = ", ".join(f"{k} {v}" for k, v in sorted(trace["first_steps"].items(), key=lambda kv: kv[1])
                        if not k.endswith("released"))
    fig.suptitle(f"{trace['task']}, {trace['method_label']}, seed {trace['seed']}\n{reached or 'no condition held'}",
                 fontsize=7)
    fig.tight_layout()
    with atomic_output(path) as tmp:
        fig.savefig(tmp, format="png", dpi=70)


def run_trace(args: TraceArgs) -> Path:
    """Trace the episode; write the JSON and the plot; returns the JSON path."""
    trace = trace_episode(args)
    args.out.mkdir(parents=True, exist_ok=True)
    plot_trace(trace, args.out / "trace.png")
    return write_json(args.out / "trace.json", SCHEMA, trace, args, indent=None)  # one line: hundreds of steps
