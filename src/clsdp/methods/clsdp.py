"""CLS-DP (ours): per agent, a contextualizer CVAE (stage 1) whose frozen prior gives z to a
latent-conditioned diffusion action-expert (stage 2). Deployed: prior + action-expert, reading
only the agent's own camera, joints and the shared instruction.

* stage `contextualizer`: loss = beta(step) * KL + reconstruction, beta warmed up linearly over
  the first `kl_warmup_fraction` of the steps (`kl_beta_at`);
* stage `action-expert`: built around the prior of the trained contextualizer (EMA weights);
  the prior's (mu, log sigma) are cached once per dataset frame (`PriorCachedDataset`).
"""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any

import torch
from torch import nn
from torch.utils.data import Dataset

from clsdp.config import ExperimentConfig
from clsdp.methods.per_agent import PerAgentExpertMethod
from clsdp.methods.prior_cache import PriorCachedDataset
from clsdp.methods.spec import POLICY_STAGE, StageModel
from clsdp.models.contextualizer import (
    Contextualizer,
    ContextualizerPrior,
    KinematicsDecoder,
    KinematicsEncoder,
    kl_beta_at,
)
from clsdp.models.parameters import count_parameters, total_parameters
from clsdp.normalizer import Normalizer

CONTEXTUALIZER_STAGE = "contextualizer"


class CLSDP(PerAgentExpertMethod):
    name = "clsdp"
    label = "CLS-DP (ours)"
    reference = True
    stages = (CONTEXTUALIZER_STAGE, POLICY_STAGE)
    model_sections = ("contextualizer", "action_expert")
    paper_team_parameters = 232e6
    paper_training_only_parameters = 2.5e6

    def configure(self, preset: ExperimentConfig) -> ExperimentConfig:
        """The presets are CLS-DP's own configuration: only the method is set."""
        return dataclasses.replace(preset, method=self.name)

    def config_sections(self, stage: str) -> tuple[str, ...]:
        """The contextualizer stage builds no action-expert; stage 2 builds both (the frozen prior)."""
        if stage == CONTEXTUALIZER_STAGE:
            return (self.train_field(stage), "contextualizer")
        return super().config_sections(stage)

    def check_config(self, cfg: ExperimentConfig) -> None:
        if not cfg.action_expert.use_latent:
            raise ValueError(f"method {self.name!r} needs action_expert.use_latent=True")

    def build(self, stage: str, cfg: ExperimentConfig, normalizer: Normalizer, previous: nn.Module | None = None,
              load_pretrained: bool = True) -> StageModel:
        self.check_stage(stage)
        if stage == CONTEXTUALIZER_STAGE:
            ctx_cfg = cfg.contextualizer
            return StageModel(Contextualizer(ctx_cfg, normalizer, load_pretrained),
                              loss_kwargs=lambda step, total: {"kl_beta": kl_beta_at(step, total, ctx_cfg)})
        if previous is None:
            return self.build_agent(cfg, normalizer, ContextualizerPrior(cfg.contextualizer, load_pretrained))
        trained = previous.config
        if trained.latent_dim != cfg.action_expert.latent_dim or trained.dims.history != cfg.dims.history:
            raise ValueError("the contextualizer's latent dim / history differ from the action-expert config")
        return self.build_agent(cfg, normalizer, previous.prior)

    def prepare_data(self, stage: str, dataset: Dataset, model: nn.Module, work_dir: Path | None = None) -> Dataset:
        """Stage 2 on recorded episodes: the frozen prior's output, computed once per frame (and kept in
        `work_dir` for a resumed training)."""
        if stage == POLICY_STAGE and hasattr(dataset, "current_frame"):  # synthetic data has no frames
            return PriorCachedDataset(dataset, model.prior, shift=model.expert.config.latent_image_shift,
                                      cache_dir=work_dir)
        return dataset

    def parameter_breakdown(self, cfg: ExperimentConfig) -> dict[str, Any]:
        norm = Normalizer.identity(self.normalizer_dims(cfg))
        with torch.device("meta"):
            ctx = self.build(CONTEXTUALIZER_STAGE, cfg, norm, load_pretrained=False).model
            expert = self.build(POLICY_STAGE, cfg, norm, load_pretrained=False).model.expert
        p = ctx.prior
        counts = {
            "contextualizer.prior.image_encoder": count_parameters(p.image_encoder),
            "contextualizer.prior.text_encoder": count_parameters(p.text_encoder),
            "contextualizer.prior.fusion+head": count_parameters(p.image_proj, p.text_proj, p.fusion, p.head),
            "contextualizer.kinematics_encoder": count_parameters(ctx.kinematics_encoder),
            "contextualizer.decoder": count_parameters(ctx.decoder),
            "contextualizer (total)": count_parameters(ctx),
            "action_expert.image_encoder": count_parameters(expert.image_encoder),
            "action_expert.latent_to_tokens": count_parameters(expert.latent_to_tokens),
            "action_expert.unet": count_parameters(expert.unet),
            "action_expert (total)": count_parameters(expert),
        }
        counts["training only: kinematics_encoder + decoder"] = count_parameters(ctx.kinematics_encoder, ctx.decoder)
        counts["total"] = count_parameters(p, expert)  # the deployed policy: prior + action-expert
        sizes = {"latent": cfg.contextualizer.latent_dim, "contextualizer_width": cfg.contextualizer.d_model,
                 "unet_down_dims": list(cfg.action_expert.unet.down_dims),
                 "image_feature_dim": cfg.action_expert.image_feature_dim}
        return {"sizes": sizes, **counts}

    def training_only_parameters(self, cfg: ExperimentConfig) -> int:
        """The stage-1 kinematics encoder + decoder of one agent, dropped at deployment."""
        with torch.device("meta"):
            return total_parameters(KinematicsEncoder(cfg.contextualizer), KinematicsDecoder(cfg.contextualizer))
