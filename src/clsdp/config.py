"""Experiment presets (`cpu`, `paper`) and their JSON form, saved next to every checkpoint.

`paper` follows the CLS-DP paper: frozen SigLIP ViT-B/16 prior encoders, latent 256, feature
768, K=100, H=8, L=3, 6 executed steps, Adam 1e-4 with warm-up + cosine, batch 32 (512 for the
contextualizer), 100 epochs. `cpu` shrinks everything to run on a 2-core CPU; its prior encoders
are NOT SigLIP (frozen offline MiniLM-L6 text + a ResNet-18-GN trained from scratch), which
`ExperimentConfig.prior_encoder_name` states in every checkpoint and results file.

Methods (`ExperimentConfig.method`, recorded in every checkpoint's config.json; `apply_method`
derives each from a preset, so all share its encoders, U-Net, diffusion and optimizer settings):

* `clsdp`    decentralized: per-agent contextualizer prior + latent-conditioned action-expert.
* `wo_cls`   decentralized "Ours w/o CLS": the same action-expert with `use_latent=False` (no prior,
             no cross-attention); needs no stage-1 run.
* `dp`       centralized Diffusion Policy: one `CentralizedDP` over all N cameras + qpos, joint
             action (H, N * 8); the preset's action-expert sizes, no latent.
* `state_dp` diagnostic, never in a table: the decentralized "w/o CLS" expert with the image replaced
             by the task objects' privileged poses (+ own qpos). It trains in minutes and tells a
             vision problem from a control problem; it reads the simulator's state at run time.
* `large_dp` DP scaled up by `LARGE_DP_SCALE` = 2 on the U-Net channels and the image feature:
             cpu   U-Net down_dims (64, 128) -> (128, 256), image feature 64 -> 128;
             paper U-Net down_dims (256, 512, 1024) -> (512, 1024, 2048) (diffusion_policy's own
             image U-Net width), image feature 768 -> 1536. `clsdp info` prints the counts.
"""

from __future__ import annotations

import dataclasses
import json
import types
import typing
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable

from clsdp.models.action_expert import ActionExpertConfig, DiffusionConfig
from clsdp.models.contextualizer import ContextualizerConfig
from clsdp.models.dims import TaskDims
from clsdp.models.encoders import MINILM_PACKAGE, ImageHeadConfig, PriorEncoderConfig, ResNetConfig
from clsdp.models.unet import UNetConfig
from clsdp.training.config import TrainConfig


@dataclass
class ExperimentConfig:
    """Everything needed to rebuild both stages of one agent's CLS-DP model."""

    preset: str
    contextualizer: ContextualizerConfig
    action_expert: ActionExpertConfig
    stage1: TrainConfig = field(default_factory=lambda: TrainConfig(batch_size=512))
    stage2: TrainConfig = field(default_factory=TrainConfig)
    method: str = "clsdp"
    """One of `METHODS`; checkpoints written before this field existed read as `clsdp`."""

    def __post_init__(self) -> None:
        if self.method not in METHODS:
            raise ValueError(f"unknown method {self.method!r}; choose one of {METHODS}")
        if self.method != "clsdp" and self.action_expert.use_latent:
            raise ValueError(f"method {self.method!r} has no latent: build it with apply_method (use_latent=False)")
        if self.contextualizer.dims != self.action_expert.dims:
            raise ValueError("contextualizer.dims and action_expert.dims must be equal")
        if self.action_expert.use_latent and self.contextualizer.latent_dim != self.action_expert.latent_dim:
            raise ValueError("contextualizer.latent_dim and action_expert.latent_dim must be equal")

    @property
    def dims(self) -> TaskDims:
        return self.action_expert.dims

    @property
    def prior_encoder_name(self) -> str:
        """The contextualizer prior's encoders, or `none` for the methods that have no prior."""
        return self.contextualizer.prior_encoders.name if self.method == "clsdp" else "none"

    def with_dims(self, **changes: int) -> ExperimentConfig:
        """Copy with TaskDims fields replaced in both model configs (e.g. num_agents from the data)."""
        dims = dataclasses.replace(self.dims, **changes)
        return dataclasses.replace(
            self,
            contextualizer=dataclasses.replace(self.contextualizer, dims=dims),
            action_expert=dataclasses.replace(self.action_expert, dims=dims),
        )


METHODS = ("clsdp", "wo_cls", "dp", "large_dp", "state_dp")
"""Method names used by the CLI, checkpoints, evaluation and benchmarks."""
DECENTRALIZED_METHODS = ("clsdp", "wo_cls", "state_dp")
"""One policy per agent on its local view (runs under <run>/agent<i>/)."""
CENTRALIZED_METHODS = ("dp", "large_dp")
"""One policy over the joint observation and action (runs under <run>/joint/)."""
DIAGNOSTIC_METHODS = ("state_dp",)
"""Methods that read privileged simulator state at run time: diagnostics, refused by reports."""
LARGE_DP_SCALE = 2
"""LargeDP multiplies DP's U-Net channels and image feature width by this."""


def is_centralized(method: str) -> bool:
    if method not in METHODS:
        raise ValueError(f"unknown method {method!r}; choose one of {METHODS}")
    return method in CENTRALIZED_METHODS


def apply_method(cfg: ExperimentConfig, method: str) -> ExperimentConfig:
    """The preset `cfg` turned into `method` (see the module docstring); `clsdp` leaves it unchanged."""
    if method not in METHODS:
        raise ValueError(f"unknown method {method!r}; choose one of {METHODS}")
    expert = cfg.action_expert
    if method != "clsdp":
        expert = dataclasses.replace(expert, use_latent=False)
    if method == "state_dp":
        expert = dataclasses.replace(expert, observation="state")
    if method == "large_dp":
        unet = dataclasses.replace(expert.unet, down_dims=tuple(LARGE_DP_SCALE * c for c in expert.unet.down_dims))
        expert = dataclasses.replace(expert, unet=unet, image_feature_dim=LARGE_DP_SCALE * expert.image_feature_dim)
    return dataclasses.replace(cfg, action_expert=expert, method=method)


def cpu_preset() -> ExperimentConfig:
    """Small enough to train on a 2-core CPU: 64 px images, latent 32, U-Net (64, 128), DDIM-10 x0-prediction."""
    dims = TaskDims(num_agents=2, history=3, horizon=8, n_action_steps=6, image_size=64)
    prior_resnet = ResNetConfig(width=16, stem_pool=True, num_stages=2)  # 8x8 image tokens at 64 px
    encoders = PriorEncoderConfig(
        kind="minilm+scratch-resnet", pretrained_path=MINILM_PACKAGE, max_text_tokens=32, scratch_resnet=prior_resnet
    )
    ctx = ContextualizerConfig(
        dims=dims, prior_encoders=encoders, latent_dim=32, d_model=64, n_heads=4,
        fusion_layers=1, encoder_layers=2, decoder_layers=2,
    )
    # The policy's recipe (docs/learning.md): an 8x8 feature map with spatial-softmax keypoints, random
    # shifts while training, x0 ("sample") prediction so that DDIM-10 keeps DDPM-100's accuracy.
    expert = ActionExpertConfig(
        dims=dims, image_encoder=ResNetConfig(width=16, stem_pool=True, num_stages=2),
        image_head=ImageHeadConfig(pool="spatial_softmax", num_keypoints=32, random_shift=4),
        image_feature_dim=64, latent_dim=32,
        unet=UNetConfig(down_dims=(64, 128), kernel_size=5, n_groups=8, step_embed_dim=32, attn_heads=4),
        diffusion=DiffusionConfig(num_train_timesteps=100, prediction_type="sample", sampler="ddim",
                                  num_inference_steps=10),
    )
    return ExperimentConfig(
        preset="cpu", contextualizer=ctx, action_expert=expert,
        stage1=TrainConfig(steps=2000, batch_size=64, warmup_steps=100, checkpoint_every=250),
        stage2=TrainConfig(steps=8000, batch_size=32, lr=3e-4, warmup_steps=100, checkpoint_every=1000,
                           eval_every=1000),
    )


def paper_preset() -> ExperimentConfig:
    """The paper's hyperparameters (needs the SigLIP weights on disk and a GPU)."""
    dims = TaskDims(num_agents=2, history=3, horizon=8, n_action_steps=6, image_size=224)
    encoders = PriorEncoderConfig(kind="siglip", pretrained_path="google/siglip-base-patch16-224", max_text_tokens=64)
    ctx = ContextualizerConfig(dims=dims, prior_encoders=encoders, latent_dim=256, d_model=768, n_heads=8)
    expert = ActionExpertConfig(
        dims=dims, image_encoder=ResNetConfig(width=64, stem_pool=True), image_feature_dim=768, latent_dim=256,
        unet=UNetConfig(down_dims=(256, 512, 1024), kernel_size=5, n_groups=8, step_embed_dim=128, attn_heads=8),
        diffusion=DiffusionConfig(num_train_timesteps=100),
    )
    return ExperimentConfig(
        preset="paper", contextualizer=ctx, action_expert=expert,
        stage1=TrainConfig(epochs=100, batch_size=512, warmup_steps=500),
        stage2=TrainConfig(epochs=100, batch_size=32, warmup_steps=500),
    )


PRESETS: dict[str, Callable[[], ExperimentConfig]] = {"cpu": cpu_preset, "paper": paper_preset}


def apply_overrides(cfg: ExperimentConfig, overrides: list[str]) -> ExperimentConfig:
    """`cfg` with dotted-path fields replaced, e.g. ``action_expert.diffusion.prediction_type=sample``.

    Values are parsed as JSON when they parse (numbers, booleans, lists), else kept as strings;
    the result is rebuilt through `from_dict`, so every config's own validation runs.
    """
    data = to_dict(cfg)
    for item in overrides:
        path, sep, raw = item.partition("=")
        if not sep:
            raise ValueError(f"override {item!r} is not of the form field.path=value")
        *parents, leaf = path.split(".")
        node = data
        for i, key in enumerate(parents):
            if not isinstance(node.get(key), dict):
                raise ValueError(f"override {item!r}: {'.'.join(parents[: i + 1])} is not a config section")
            node = node[key]
        if leaf not in node:
            raise ValueError(f"override {item!r}: no field {leaf!r} in {'.'.join(parents) or 'the config'}")
        try:
            node[leaf] = json.loads(raw)
        except json.JSONDecodeError:
            node[leaf] = raw
    return from_dict(data)


def to_dict(cfg: ExperimentConfig) -> dict[str, Any]:
    """JSON-ready dict; `prior_encoder_name` is added for readers (ignored by `from_dict`)."""
    return {**dataclasses.asdict(cfg), "prior_encoder_name": cfg.prior_encoder_name}


def _build(tp: Any, value: Any) -> Any:
    """Rebuild a value of annotated type `tp` from its JSON form (dataclasses, tuples, unions)."""
    if dataclasses.is_dataclass(tp):
        hints = typing.get_type_hints(tp)
        names = {f.name for f in dataclasses.fields(tp)}
        return tp(**{k: _build(hints[k], v) for k, v in value.items() if k in names})
    origin = typing.get_origin(tp)
    if origin is tuple:
        return tuple(value)
    if origin in (typing.Union, types.UnionType):
        for arg in typing.get_args(tp):
            if dataclasses.is_dataclass(arg) and isinstance(value, dict):
                return _build(arg, value)
    return value


def from_dict(data: dict[str, Any]) -> ExperimentConfig:
    """Inverse of `to_dict`."""
    return _build(ExperimentConfig, data)


def save_config(cfg: ExperimentConfig, path: str | Path, extra: dict[str, Any] | None = None) -> None:
    """Write `to_dict(cfg)` (plus `extra`, e.g. the stage) as indented JSON."""
    Path(path).write_text(json.dumps({**to_dict(cfg), **(extra or {})}, indent=2))


def load_config(path: str | Path) -> ExperimentConfig:
    return from_dict(json.loads(Path(path).read_text()))
