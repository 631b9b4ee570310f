"""`clsdp analyze attention`: how much the contextualizer prior's fused query attends to text vs image.

For every agent of a trained run, the prior reads the agent's first camera frame (at reset) of each
of the first `--seeds` evaluation seeds paired with each of the first `--instructions` held-out
phrasings of the task. The fused query's attention in each fusion layer and head splits into the
mass on the instruction's real tokens and the mass on the image's tokens (they sum to 1,
`PriorAttention.head_masses`). Two readings of the paper's Delta = text - image, both averaged
over heads, layers, frames and phrasings:
- per modality: Delta = text mass - image mass (in [-1, 1]; it counts that there are more image
  tokens than text tokens);
- per token: Delta = the mean weight of one instruction token - that of one image token (the
  masses divided by the token counts of each pair; 0 when the query weighs every token alike).
Writes `<out>/attention.json` (both readings per agent, layer and head, with the command, config
and commit) and `<out>/attention.png`.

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

SCHEMA = "clsdp.attention/2"
READINGS = {
    "delta": "per modality: mass on the instruction's tokens - mass on the image's tokens (they sum to 1)",
    "delta_per_token": "per token: mean weight of one real instruction token - mean weight of one image token",
}
"""The two readings of Delta in every attention.json (means over heads, layers, frames and phrasings)."""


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
    """Mean attention of the fused query per fusion layer (and head), over (frame, phrasing) pairs."""

    text_per_head: np.ndarray
    """(L, heads) mass on the instruction's tokens; the image's is 1 - it."""
    text_per_token: np.ndarray
    """(L, heads) mean weight of one real instruction token."""
    image_per_token: np.ndarray
    """(L, heads) mean weight of one image token."""
    text_tokens: float
    """Mean number of real (unpadded) instruction tokens."""
    image_tokens: int

    @property
    def text(self) -> np.ndarray:
        """(L,) mass on the instruction's tokens, heads averaged."""
        return self.text_per_head.mean(-1)

    @property
    def image(self) -> np.ndarray:
        """(L,) mass on the image's tokens; text + image = 1."""
        return 1.0 - self.text


@torch.no_grad()
def attention_masses(prior: torch.nn.Module, images: torch.Tensor, texts: list[str]) -> Masses:
    """The prior's text and image attention over every (image, text) pair.

    images (F, 3, s, s) in [0, 1]; texts: T phrasings; every frame is read with every phrasing.
    """
    text_sum = text_token_sum = image_token_sum = 0.0
    for image in images:
        batch = image.expand(len(texts), -1, -1, -1)  # (T, 3, s, s)
        attention = prior(batch, texts, return_attention=True)[2]
        text, img = attention.head_masses()  # (L, T, heads) each
        real = attention.text_valid.sum(1).float()[None, :, None]  # (1, T, 1) real tokens per phrasing
        image_tokens = attention.maps[0].shape[-1] - attention.num_text
        text_sum = text_sum + text.sum(1)
        text_token_sum = text_token_sum + (text / real).sum(1)
        image_token_sum = image_token_sum + (img / image_tokens).sum(1)
    pairs = len(images) * len(texts)
    return Masses((text_sum / pairs).numpy(), (text_token_sum / pairs).numpy(), (image_token_sum / pairs).numpy(),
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
    """Per agent, the two readings side by side: text and image mass, and the weight of one token of each."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=(3.4 + 2.4 * len(per_agent), 3.6))
    axes = fig.subplots(1, 2)
    x = np.arange(len(per_agent))
    panels = [("text_mass", "image_mass", "delta", "per modality: attention mass"),
              ("text_weight_per_token", "image_weight_per_token", "delta_per_token", "per token: mean weight")]
    for ax, (text_key, image_key, delta_key, ylabel) in zip(axes, panels, strict=True):
        ax.bar(x - 0.18, [a[text_key] for a in per_agent], 0.36, label="instruction tokens")
        ax.bar(x + 0.18, [a[image_key] for a in per_agent], 0.36, label="image tokens")
        ax.set_xticks(x, [f"agent {a['agent']}\nΔ={a[delta_key]:+.3f}" for a in per_agent])
        ax.set_ylabel(ylabel, fontsize=8)
    axes[0].set_ylim(0, 1)
    axes[0].legend(fontsize=7, loc="center left")
    fig.suptitle(title, fontsize=8)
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
        text_token, image_token = float(m.text_per_token.mean()), float(m.image_per_token.mean())
        per_agent.append({"agent": i, "text_mass": text, "image_mass": image, "delta": text - image,
                          "text_weight_per_token": text_token, "image_weight_per_token": image_token,
                          "delta_per_token": text_token - image_token,
                          "text_mass_per_layer": m.text.tolist(), "text_mass_per_layer_and_head": m.text_per_head.tolist(),
                          "delta_per_token_per_layer_and_head": (m.text_per_token - m.image_per_token).tolist(),
                          "text_tokens": m.text_tokens, "image_tokens": m.image_tokens})
    delta = float(np.mean([a["delta"] for a in per_agent]))
    delta_per_token = float(np.mean([a["delta_per_token"] for a in per_agent]))
    args.out.mkdir(parents=True, exist_ok=True)
    plot_masses(per_agent, args.out / "attention.png",
                f"{task.name}, {spec.label}: prior attention\n{args.seeds} seeds x {args.instructions} held-out "
                f"instructions, Δ = {delta:+.3f} per modality, {delta_per_token:+.4f} per token")
    payload = {"task": task.name, "method": spec.name, "method_label": spec.label, "seeds": args.seeds,
               "instructions": args.instructions, "frames": "each agent's camera frame at reset", "readings": READINGS,
               "delta": delta, "delta_per_token": delta_per_token, "agents": per_agent}
    return write_json(args.out / "attention.json", SCHEMA, payload, args)
