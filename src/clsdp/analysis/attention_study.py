"""`clsdp analyze attention`: how much the contextualizer prior's fused query attends to text vs image.

For every agent of a trained run, the prior reads the agent's first camera frame of each of the
first `--seeds` evaluation seeds paired with each of the first `--instructions` held-out phrasings
of the task. The fused query's attention in each fusion layer splits into the mass on text tokens
and the mass on image tokens (they sum to 1, `PriorAttention.masses`); averaged over frames and
phrasings, per agent and layer, with Delta = text - image (the paper's figure). Writes
`<out>/attention.json` (with the command, config and commit) and `<out>/attention.png`.

    clsdp analyze attention --task LiftBarrier --checkpoint pretrained/LiftBarrier_clsdp \
        --camera-height 128 --camera-width 128 --out docs/analysis/attention_LiftBarrier
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch

from clsdp.analysis.results import write_json
from clsdp.atomic import atomic_output
from clsdp.constants import OBS_IMAGE
from clsdp.envs.instructions import phrasings
from clsdp.envs.make import make_env
from clsdp.envs.registry import task_spec
from clsdp.methods import DEFAULT_METHOD, MethodName, get_method
from clsdp.methods.team import to_policy_image
from clsdp.runs.team_loader import TeamLoader, check_camera, check_task
from clsdp.seeds import eval_seeds

SCHEMA = "clsdp.attention/1"


@dataclass
class AttentionArgs:
    """Text-vs-image attention mass of the contextualizer prior, over held-out instructions and seeds."""

    task: str
    checkpoint: Path
    """Run root (or exported team) of a method with a contextualizer prior."""
    method: MethodName = DEFAULT_METHOD
    seeds: int = 20
    """First evaluation seeds whose first frames are read."""
    instructions: int = 20
    """First held-out phrasings paired with every frame."""
    camera_height: int = 128
    """Must match the demos the policies were trained on."""
    camera_width: int = 128
    out: Path = Path("outputs/analysis/attention")


@dataclass(frozen=True)
class Masses:
    """Mean attention mass of the fused query per fusion layer, over (frame, phrasing) pairs."""

    text: np.ndarray
    """(L,) mass on the instruction's tokens."""
    image: np.ndarray
    """(L,) mass on the image's tokens; text + image = 1."""
    text_tokens: float
    """Mean number of real (unpadded) instruction tokens."""
    image_tokens: int


@torch.no_grad()
def attention_masses(prior: torch.nn.Module, images: torch.Tensor, texts: list[str]) -> Masses:
    """The prior's text and image mass over every (image, text) pair.

    images (F, 3, s, s) in [0, 1]; texts: T phrasings; every frame is read with every phrasing.
    """
    text_sum, image_sum = 0.0, 0.0
    for image in images:
        batch = image.expand(len(texts), -1, -1, -1)  # (T, 3, s, s)
        attention = prior(batch, texts, return_attention=True)[2]
        text, img = attention.masses()  # (L, T) each
        text_sum, image_sum = text_sum + text.sum(1), image_sum + img.sum(1)
    pairs = len(images) * len(texts)
    image_tokens = attention.maps[0].shape[1] - attention.num_text
    return Masses((text_sum / pairs).numpy(), (image_sum / pairs).numpy(),
                  float(attention.text_valid.sum(1).float().mean()), image_tokens)


def first_frames(args: AttentionArgs, image_size: int) -> list[torch.Tensor]:
    """Per agent, (F, 3, s, s): its first camera frame on each of the first `args.seeds` evaluation seeds."""
    spec = task_spec(args.task)
    env = make_env(spec.name, obs_mode="rgb", camera_size=(args.camera_height, args.camera_width))
    frames: list[list[torch.Tensor]] = [[] for _ in range(spec.num_agents)]
    try:
        for seed in eval_seeds(args.seeds):
            obs, _ = env.reset(seed=seed)
            for i in range(spec.num_agents):
                rgb = env.unwrapped.local_observation(obs, i)[OBS_IMAGE]
                frames[i].append(to_policy_image(rgb, image_size)[0])
    finally:
        env.close()
    return [torch.stack(f) for f in frames]


def plot_masses(per_agent: list[dict], path: Path, title: str) -> None:
    """Bars of the text and image mass per agent (mean over layers), Delta in the labels."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=(2.6 + 1.3 * len(per_agent), 3.4))
    ax = fig.subplots()
    x = np.arange(len(per_agent))
    text = [a["text_mass"] for a in per_agent]
    image = [a["image_mass"] for a in per_agent]
    ax.bar(x - 0.18, text, 0.36, label="text tokens")
    ax.bar(x + 0.18, image, 0.36, label="image tokens")
    ax.set_xticks(x, [f"agent {a['agent']}\nΔ={a['delta']:+.3f}" for a in per_agent])
    ax.set_ylim(0, 1)
    ax.set_ylabel("attention mass of the fused query")
    ax.legend(fontsize=7, loc="center left")
    ax.set_title(title, fontsize=8)
    fig.tight_layout()
    with atomic_output(path) as tmp:
        fig.savefig(tmp, format="png", dpi=110)


def run_attention(args: AttentionArgs) -> Path:
    """Measure the masses of every agent's prior; write the JSON and the plot; returns the JSON path."""
    if args.seeds < 1 or args.instructions < 1:
        raise ValueError(f"--seeds and --instructions must be >= 1, got {args.seeds} and {args.instructions}")
    spec, task = get_method(args.method), task_spec(args.task)
    check_task(args.checkpoint, spec, task.num_agents, task.name)
    check_camera(args.checkpoint, spec, task.num_agents, (args.camera_height, args.camera_width))
    team = TeamLoader(args.checkpoint, spec.name, task.num_agents)()
    texts = list(phrasings(task.name, "heldout")[: args.instructions])
    policies = [team.policy_of(i) for i in range(task.num_agents)]
    priors = [getattr(p.model, "prior", None) for p in policies]
    if any(prior is None for prior in priors):
        raise ValueError(f"method {spec.name!r} has no contextualizer prior: nothing to analyze")
    frames = first_frames(args, policies[0].dims.image_size)
    per_agent = []
    for i, (prior, images) in enumerate(zip(priors, frames, strict=True)):
        m = attention_masses(prior, images, texts)
        text, image = float(m.text.mean()), float(m.image.mean())
        per_agent.append({"agent": i, "text_mass_per_layer": m.text.tolist(), "image_mass_per_layer": m.image.tolist(),
                          "text_mass": text, "image_mass": image, "delta": text - image,
                          "text_tokens": m.text_tokens, "image_tokens": m.image_tokens,
                          "text_mass_per_token": text / m.text_tokens, "image_mass_per_token": image / m.image_tokens})
    delta = float(np.mean([a["delta"] for a in per_agent]))
    args.out.mkdir(parents=True, exist_ok=True)
    plot_masses(per_agent, args.out / "attention.png",
                f"{task.name}, {spec.label}: prior attention\n{args.seeds} seeds x {args.instructions} held-out "
                f"instructions, Δ = {delta:+.3f}")
    payload = {"task": task.name, "method": spec.name, "method_label": spec.label, "seeds": args.seeds,
               "instructions": args.instructions, "delta": delta, "agents": per_agent}
    return write_json(args.out / "attention.json", SCHEMA, payload, args)
