"""Experiment presets (`cpu`, `paper`): the component configs every method derives from.

`paper` follows the CLS-DP paper: frozen SigLIP ViT-B/16 prior encoders, latent 256, feature
768, K=100, H=8, L=3, 6 executed steps, Adam 1e-4 with warm-up + cosine, batch 32 (512 for the
contextualizer), 100 epochs. Sizes the paper's text does not give are inferred from its Table III
(docs/parameters.md): contextualizer Transformers 200 wide with 2 kinematics encoder and 2 decoder
layers, and the centralized DP baselines' image feature 512 (diffusion_policy's ResNet-18 width). `cpu` shrinks everything to run on a 2-core CPU; its prior encoders
are NOT SigLIP (frozen offline MiniLM-L6 text + a ResNet-18-GN trained from scratch), which
`ExperimentConfig.prior_encoder_name` states in every checkpoint and results file.

A preset is method-neutral (`method=None`); `clsdp.methods.configure(preset, name)` turns it into
one method, so all methods share its encoders, U-Net, diffusion and optimizer settings.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Literal

from clsdp.config.dims import TaskDims
from clsdp.config.experiment import ExperimentConfig
from clsdp.config.models import (
    MINILM_PACKAGE,
    ActionExpertConfig,
    ContextualizerConfig,
    DensePolicyConfig,
    DiffusionConfig,
    DP3Config,
    GauDPLiteConfig,
    ImageHeadConfig,
    PriorEncoderConfig,
    ResNetConfig,
    UNetConfig,
)
from clsdp.config.training import TrainConfig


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
    # shifts while training, x0 ("sample") prediction so that DDIM-10 keeps DDPM-100's accuracy. Stage 2
    # draws z from the prior on frames shifted as much as the policy's own image, so that z is no
    # unaugmented copy of the frame (docs/learning/variants/CameraAlignment_latent_shift_comparison.md).
    shift = 4
    expert = ActionExpertConfig(
        dims=dims, image_encoder=ResNetConfig(width=16, stem_pool=True, num_stages=2),
        image_head=ImageHeadConfig(pool="spatial_softmax", num_keypoints=32, random_shift=shift),
        image_feature_dim=64, latent_dim=32, latent_image_shift=shift,
        unet=UNetConfig(down_dims=(64, 128), kernel_size=5, n_groups=8, step_embed_dim=32, attn_heads=4),
        diffusion=DiffusionConfig(num_train_timesteps=100, prediction_type="sample", sampler="ddim",
                                  num_inference_steps=10),
    )
    return ExperimentConfig(
        preset="cpu", contextualizer=ctx, action_expert=expert,
        dense_policy=DensePolicyConfig(d_model=64, n_heads=4, num_layers=2, ffn_dim=256, point_feature_dim=64),
        dp3=DP3Config(unet=UNetConfig(down_dims=(64, 128), kernel_size=5, n_groups=8, step_embed_dim=32, attn_heads=4)),
        gaudp_lite=GauDPLiteConfig(gaussian_feature_dim=16, fused_channels=32),
        stage1=TrainConfig(steps=2000, batch_size=64, warmup_steps=100, checkpoint_every=250, cache_images=True),
        stage2=TrainConfig(steps=8000, batch_size=32, lr=3e-4, warmup_steps=100, checkpoint_every=1000,
                           eval_every=1000, cache_images=True),
    )


def paper_preset() -> ExperimentConfig:
    """The paper's hyperparameters (needs the SigLIP weights on disk and a GPU)."""
    dims = TaskDims(num_agents=2, history=3, horizon=8, n_action_steps=6, image_size=224)
    encoders = PriorEncoderConfig(kind="siglip", pretrained_path="google/siglip-base-patch16-224", max_text_tokens=64)
    # Width and depths inferred from Table III (docs/parameters.md): the paper's text gives neither.
    ctx = ContextualizerConfig(dims=dims, prior_encoders=encoders, latent_dim=256, d_model=200, n_heads=8,
                               encoder_layers=2, decoder_layers=2)
    expert = ActionExpertConfig(
        dims=dims, image_encoder=ResNetConfig(width=64, stem_pool=True), image_feature_dim=768, latent_dim=256,
        unet=UNetConfig(down_dims=(256, 512, 1024), kernel_size=5, n_groups=8, step_embed_dim=128, attn_heads=8),
        diffusion=DiffusionConfig(num_train_timesteps=100),
    )
    return ExperimentConfig(
        preset="paper", contextualizer=ctx, action_expert=expert, centralized_image_feature_dim=512,
        dense_policy=DensePolicyConfig(),  # the Dense Policy paper code's sizes
        dp3=DP3Config(),  # DP3's own sizes: U-Net (512, 1024, 2048), point feature 64
        gaudp_lite=GauDPLiteConfig(),  # ours: GauDP states no sizes for a head like GauDP-lite's
        stage1=TrainConfig(epochs=100, batch_size=512, warmup_steps=500),
        stage2=TrainConfig(epochs=100, batch_size=32, warmup_steps=500),
    )


PRESETS: dict[str, Callable[[], ExperimentConfig]] = {"cpu": cpu_preset, "paper": paper_preset}
PresetName = Literal[tuple(PRESETS)]  # type: ignore[valid-type]  # the CLI's choices


def preset_image_size(preset: str = "cpu") -> int:
    """The policy image side `preset` trains at (its `TaskDims.image_size`): the default image size of
    `clsdp data build` and `clsdp quickstart`, which `clsdp train` then reads from the dataset."""
    return PRESETS[preset]().dims.image_size
