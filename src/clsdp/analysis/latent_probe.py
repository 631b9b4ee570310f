"""`clsdp analyze latent-probe`: what an agent's latent z tells it about the other agents.

CLS-DP's z is meant to carry what an agent cannot see for itself: the team's state. This study
fits linear probes (ridge regression, its penalty chosen by `RidgeCV`'s leave-one-out on the
training frames) from what agent i has at frame t to what the other agents are doing then, on the
store's training episodes, and scores them (R²) on its validation episodes, which neither the
policies nor the probes were fitted on:

- targets: every other agent's measured qpos at t (9 values each: the other arm's pose and gripper,
  its phase in a pick-and-place), and the episode's progress t / T;
- features: agent i's own qpos at t (what its proprioception gives it), the prior's mean mu_p of z
  from its own camera frame and the instruction (what CLS-DP adds), and both.

R² of [own qpos + z] above [own qpos] is what z says about the team beyond the agent's own joints.
Writes `<out>/latent_probe.json` (R² per agent, target and feature set, with the command, config and
commit) and `<out>/latent_probe.png`.

    clsdp analyze latent-probe --checkpoint pretrained/LiftBarrier_clsdp --dataset data/LiftBarrier.zarr \
        --out docs/analysis/latent_probe_LiftBarrier
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch

from clsdp.analysis.results import write_json
from clsdp.atomic import atomic_output
from clsdp.data.images import resize_frames
from clsdp.data.store import DatasetStore
from clsdp.envs.registry import task_spec
from clsdp.methods import DEFAULT_METHOD, MethodName, get_method
from clsdp.runs.team_loader import TeamLoader, check_task

SCHEMA = "clsdp.latent_probe/1"
FEATURE_SETS = ("own_qpos", "z", "own_qpos+z")
PROGRESS = "progress"
RIDGE_ALPHAS = tuple(10.0 ** k for k in range(-3, 4))


@dataclass
class LatentProbeArgs:
    """Linear probes from an agent's own qpos and its latent z to the other agents' state."""

    checkpoint: Path
    """Run root (or exported team) of a method with a contextualizer prior (CLS-DP)."""
    dataset: Path
    """A store of the task's demos (`clsdp data build`, with validation episodes): the probes are fitted
    on its training episodes and scored on its validation episodes."""
    method: MethodName = DEFAULT_METHOD
    stride: int = 2
    """Every stride-th frame of each episode."""
    out: Path = Path("outputs/analysis/latent_probe")


def probe_r2(train_x: np.ndarray, train_y: np.ndarray, val_x: np.ndarray, val_y: np.ndarray) -> float:
    """R² on the validation frames of a ridge regression fitted on the training frames (features and
    targets standardized with the training statistics; R² averaged over the target's columns)."""
    from sklearn.linear_model import RidgeCV
    from sklearn.metrics import r2_score

    mean, std = train_x.mean(0), train_x.std(0) + 1e-8
    y_mean, y_std = train_y.mean(0), train_y.std(0) + 1e-8
    model = RidgeCV(alphas=RIDGE_ALPHAS).fit((train_x - mean) / std, (train_y - y_mean) / y_std)
    predicted = model.predict((val_x - mean) / std)
    return float(r2_score((val_y - y_mean) / y_std, predicted, multioutput="uniform_average"))


@dataclass(frozen=True)
class Frames:
    """The frames a probe reads, of one split: store steps, their episode progress, and each agent's qpos."""

    steps: np.ndarray
    """(F,) store steps."""
    progress: np.ndarray
    """(F, 1) t / T within the episode, in [0, 1)."""
    qpos: np.ndarray
    """(F, N, 9) every agent's measured qpos."""
    instructions: list[str]


def split_frames(store: DatasetStore, val: bool, stride: int) -> Frames:
    """Every `stride`-th frame of the store's validation (or training) episodes."""
    ends = store.episode_ends
    starts = np.concatenate([[0], ends[:-1]])
    steps, progress, texts = [], [], []
    for episode in np.flatnonzero(store.is_val == val):
        start, end = int(starts[episode]), int(ends[episode])
        t = np.arange(start, end, stride)
        steps.append(t)
        progress.append((t - start) / (end - start))
        texts += [store.meta.instructions[int(store.instruction_id[episode])]] * len(t)
    if not steps:
        raise ValueError(f"{store.path} has no {'validation' if val else 'training'} episodes: build it with "
                         "--val-ratio > 0 so that the probes are scored on episodes they were not fitted on")
    at = np.concatenate(steps)
    return Frames(at, np.concatenate(progress)[:, None].astype(np.float32), store.qpos[at], texts)


@torch.no_grad()
def prior_means(prior: torch.nn.Module, store: DatasetStore, agent: int, frames: Frames, image_size: int,
                batch: int = 64) -> np.ndarray:
    """(F, Z) the prior's mean of z from agent `agent`'s camera frame and the instruction at each frame."""
    rgb = store.rgb(agent)
    means = []
    for lo in range(0, len(frames.steps), batch):
        steps = frames.steps[lo : lo + batch]
        images = np.asarray(rgb.get_orthogonal_selection((steps,)))  # (b, 3, s, s) uint8
        if images.shape[-1] != image_size:
            images = resize_frames(images.transpose(0, 2, 3, 1), image_size).transpose(0, 3, 1, 2)
        x = torch.from_numpy(np.ascontiguousarray(images)).float().div_(255.0)
        means.append(prior(x, frames.instructions[lo : lo + batch])[0].numpy())
    return np.concatenate(means)


def agent_probes(prior: torch.nn.Module, store: DatasetStore, agent: int, image_size: int, stride: int) -> dict:
    """R² of every (target, feature set) for agent `agent`, fitted on the training frames, scored on the val ones."""
    splits = {name: split_frames(store, name == "val", stride) for name in ("train", "val")}
    z = {name: prior_means(prior, store, agent, f, image_size) for name, f in splits.items()}
    features = {name: {"own_qpos": f.qpos[:, agent], "z": z[name], "own_qpos+z": np.concatenate([f.qpos[:, agent], z[name]], 1)}
                for name, f in splits.items()}
    others = [j for j in range(store.meta.num_agents) if j != agent]
    targets = {name: {**{f"qpos of agent {j}": f.qpos[:, j] for j in others}, PROGRESS: f.progress}
               for name, f in splits.items()}
    r2 = {target: {fs: probe_r2(features["train"][fs], targets["train"][target], features["val"][fs], targets["val"][target])
                   for fs in FEATURE_SETS} for target in targets["train"]}
    return {"agent": agent, "frames": {name: len(f.steps) for name, f in splits.items()}, "r2": r2,
            "z_gain": {target: row["own_qpos+z"] - row["own_qpos"] for target, row in r2.items()}}


def plot_probes(per_agent: list[dict], path: Path, title: str) -> None:
    """Per agent, grouped bars: R² of each target from each feature set."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=(3.0 + 3.2 * len(per_agent), 3.6), layout="constrained")
    axes = fig.subplots(1, len(per_agent), squeeze=False)[0]
    for ax, agent in zip(axes, per_agent, strict=True):
        targets = list(agent["r2"])
        x = np.arange(len(targets))
        for k, fs in enumerate(FEATURE_SETS):
            ax.bar(x + (k - 1) * 0.27, [agent["r2"][t][fs] for t in targets], 0.27, label=fs)
        ax.set_xticks(x, targets, fontsize=7)
        ax.set_ylim(min(0.0, *(agent["r2"][t][fs] for t in targets for fs in FEATURE_SETS)), 1.0)
        ax.set_title(f"agent {agent['agent']}", fontsize=8)
        ax.set_ylabel("validation R²", fontsize=8)
    axes[0].legend(fontsize=7)
    fig.suptitle(title, fontsize=8)
    with atomic_output(path) as tmp:
        fig.savefig(tmp, format="png", dpi=110)


def run_latent_probe(args: LatentProbeArgs) -> Path:
    """Probe every agent's z; write the JSON and the plot; returns the JSON path."""
    if args.stride < 1:
        raise ValueError(f"--stride must be >= 1, got {args.stride}")
    store = DatasetStore.open(args.dataset)
    spec, n, task = get_method(args.method), store.meta.num_agents, task_spec(store.meta.env_id).name
    check_task(args.checkpoint, spec, n, task)
    team = TeamLoader(args.checkpoint, spec.name, n)()
    policies = [team.policy_of(i) for i in range(n)]
    priors = [getattr(p.model, "prior", None) for p in policies]
    if any(prior is None for prior in priors):
        raise ValueError(f"method {spec.name!r} has no contextualizer prior: it has no z to probe")
    image_size = policies[0].dims.image_size
    if image_size > store.meta.image_size:
        raise ValueError(f"{args.dataset} holds {store.meta.image_size} px images, the policies read {image_size} px")
    per_agent = [agent_probes(prior.eval(), store, i, image_size, args.stride) for i, prior in enumerate(priors)]
    args.out.mkdir(parents=True, exist_ok=True)
    gains = ", ".join(f"agent {a['agent']}: " + ", ".join(f"{t} {g:+.2f}" for t, g in a["z_gain"].items()) for a in per_agent)
    plot_probes(per_agent, args.out / "latent_probe.png",
                f"{task}, {spec.label}: linear probes, validation R²\nz beyond own qpos: {gains}")
    payload = {"task": task, "method": spec.name, "method_label": spec.label, "dataset": str(args.dataset),
               "dataset_fingerprint": store.fingerprint, "features": list(FEATURE_SETS),
               "z": "the prior's mean mu_p from the agent's own camera frame and the instruction",
               "probe": f"ridge regression (RidgeCV, alphas {list(RIDGE_ALPHAS)}), standardized, fitted on the training "
                        "episodes, R² on the validation episodes (mean over a target's columns)",
               "agents": per_agent}
    return write_json(args.out / "latent_probe.json", SCHEMA, payload, args)
