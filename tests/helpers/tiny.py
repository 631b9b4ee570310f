"""Tiny, fast stand-ins for tests: a tiny BERT / SigLIP saved to disk, and a tiny ExperimentConfig.

The tokenizer is the real MiniLM one (offline package); only the model weights are tiny and random.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

from transformers import AutoTokenizer, BertConfig, BertModel, SiglipConfig, SiglipModel

from clsdp.config import (
    ActionExpertConfig,
    ContextualizerConfig,
    DiffusionConfig,
    ExperimentConfig,
    PriorEncoderConfig,
    ResNetConfig,
    UNetConfig,
)
from clsdp.config.dims import TaskDims
from clsdp.config.models import MINILM_PACKAGE
from clsdp.config.training import TrainConfig
from clsdp.methods import DEFAULT_METHOD, configure
from clsdp.models.encoders import resolve_pretrained_path


def _save_tokenizer(folder: Path) -> int:
    tok = AutoTokenizer.from_pretrained(resolve_pretrained_path(MINILM_PACKAGE))
    tok.save_pretrained(folder)
    return len(tok)


def save_tiny_bert(folder: Path) -> Path:
    """A 1-layer, 32-wide BERT with the MiniLM tokenizer, saved in transformers format."""
    vocab = _save_tokenizer(folder)
    cfg = BertConfig(vocab_size=vocab, hidden_size=32, num_hidden_layers=1, num_attention_heads=2, intermediate_size=64)
    BertModel(cfg).save_pretrained(folder)
    return folder


def save_tiny_siglip(folder: Path) -> Path:
    """A tiny SigLIP (vision 32 px / patch 8, text 1 layer) with the MiniLM tokenizer."""
    vocab = _save_tokenizer(folder)
    text = {"vocab_size": vocab, "hidden_size": 32, "intermediate_size": 64, "num_hidden_layers": 1,
            "num_attention_heads": 2, "max_position_embeddings": 16}
    vision = {"hidden_size": 32, "intermediate_size": 64, "num_hidden_layers": 1, "num_attention_heads": 2,
              "image_size": 32, "patch_size": 8}
    SiglipModel(SiglipConfig(text_config=text, vision_config=vision)).save_pretrained(folder)
    return folder


def tiny_config(text_dir: Path, num_agents: int = 2, kind: str = "minilm+scratch-resnet", steps: int = 20) -> ExperimentConfig:
    """Everything small: 32 px images, latent 8, width-32 Transformers, U-Net (32, 64), K = 10."""
    dims = TaskDims(num_agents=num_agents, history=3, horizon=8, n_action_steps=6, image_size=32)
    encoders = PriorEncoderConfig(kind=kind, pretrained_path=str(text_dir), max_text_tokens=32,
                                  scratch_resnet=ResNetConfig(width=16, stem_pool=False))
    ctx = ContextualizerConfig(dims=dims, prior_encoders=encoders, latent_dim=8, d_model=32, n_heads=4,
                               fusion_layers=1, encoder_layers=1, decoder_layers=1, dropout=0.0)
    expert = ActionExpertConfig(
        dims=dims, image_encoder=ResNetConfig(width=16, stem_pool=True), image_feature_dim=16, latent_dim=8,
        unet=UNetConfig(down_dims=(32, 64), kernel_size=3, n_groups=8, step_embed_dim=16, attn_heads=4, latent_tokens=2),
        diffusion=DiffusionConfig(num_train_timesteps=10, num_inference_steps=10),
    )
    train = TrainConfig(steps=steps, batch_size=16, lr=1e-3, warmup_steps=2, log_every=1, checkpoint_every=steps)
    preset = ExperimentConfig(preset="tiny-test", contextualizer=ctx, action_expert=expert,
                              stage1=train, stage2=dataclasses.replace(train))
    return configure(preset, DEFAULT_METHOD)
