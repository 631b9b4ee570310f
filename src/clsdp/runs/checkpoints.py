"""Reading checkpoints: config, weights, and a stage's model rebuilt through its method's spec.

Every reader refuses a checkpoint whose agent count, action dim or method differ from the ones
asked for, and names the file of any unreadable or truncated weights.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import torch
from safetensors import SafetensorError
from safetensors.torch import load_file
from torch import nn

from clsdp.config import ExperimentConfig, from_dict
from clsdp.methods import DEFAULT_METHOD, method_of
from clsdp.models.encoders import pretrained_prefixes
from clsdp.normalizer import Normalizer
from clsdp.runs.layout import CONFIG_FILE, EMA_FILE, MODEL_FILE, latest_checkpoint


class CheckpointError(ValueError):
    """A checkpoint that cannot be read or does not fit what it is used for (the message names it)."""


def read_checkpoint_config(ckpt: Path) -> tuple[ExperimentConfig, dict[str, Any]]:
    """(ExperimentConfig, the raw JSON with stage, step, normalizer dims ...)."""
    raw = checkpoint_json(ckpt)
    return checkpoint_config(ckpt, raw), raw


def checkpoint_json(ckpt: Path) -> Any:
    """A checkpoint's raw config JSON, without building its config."""
    path = Path(ckpt) / CONFIG_FILE
    try:
        return json.loads(path.read_text())
    except (OSError, json.JSONDecodeError) as error:
        raise CheckpointError(f"{path}: unreadable checkpoint config ({error})") from None


def checkpoint_config(ckpt: Path, raw: Any) -> ExperimentConfig:
    """The ExperimentConfig of `raw`, the config JSON `checkpoint_json(ckpt)` read (a config written
    before configs recorded their method gets CLS-DP's, in `raw` too)."""
    try:
        raw.setdefault("method", DEFAULT_METHOD)
        return from_dict(raw)
    except (AttributeError, TypeError, ValueError) as error:
        raise CheckpointError(f"{Path(ckpt) / CONFIG_FILE}: unreadable checkpoint config ({error})") from None


def checkpoint_entry(ckpt: Path, key: str) -> Any:
    """One entry of a checkpoint's raw config JSON (None when absent), without building its config."""
    raw = checkpoint_json(ckpt)
    return raw.get(key) if isinstance(raw, dict) else None


def check_compatible(cfg: ExperimentConfig, ckpt: Path, num_agents: int | None, action_dim: int | None) -> None:
    """Raise a clear CheckpointError when a checkpoint's agent count or action dim differ from the task's."""
    if num_agents is not None and cfg.dims.num_agents != num_agents:
        raise CheckpointError(f"checkpoint {ckpt} was trained for {cfg.dims.num_agents} agents, but the task has {num_agents}")
    if action_dim is not None and cfg.dims.action_dim != action_dim:
        raise CheckpointError(f"checkpoint {ckpt} has action dim {cfg.dims.action_dim}, but the task's action dim is {action_dim}")


def model_state(model: nn.Module) -> dict[str, torch.Tensor]:
    """state_dict without the frozen pretrained encoders, as contiguous CPU copies (safe to keep)."""
    skip = tuple(pretrained_prefixes(model))
    state = model.state_dict()
    return {k: v.detach().to("cpu", copy=True).contiguous() for k, v in state.items() if not (skip and k.startswith(skip))}


def load_weights(model: nn.Module, path: Path) -> None:
    """Load a `model_state` file; only frozen pretrained keys may be missing."""
    try:
        state = load_file(str(path))
    except (SafetensorError, OSError) as error:
        raise CheckpointError(f"{path}: unreadable weights ({error})") from None
    missing, unexpected = model.load_state_dict(state, strict=False)
    prefixes = tuple(pretrained_prefixes(model))
    missing = [k for k in missing if not (prefixes and k.startswith(prefixes))]
    if missing or unexpected:
        raise CheckpointError(f"{path}: weights do not fit the model (missing {missing[:5]}, unexpected {unexpected[:5]})")


def load_stage_model(ckpt: Path, stage: str, num_agents: int | None = None, action_dim: int | None = None,
                     use_ema: bool = True) -> nn.Module:
    """The model of `stage` rebuilt from its checkpoint directory (EMA weights by default), in eval mode."""
    cfg, raw = read_checkpoint_config(ckpt)
    if raw.get("stage") != stage:
        raise CheckpointError(f"{ckpt} is a {raw.get('stage')!r} checkpoint, not one of stage {stage!r}")
    check_compatible(cfg, ckpt, num_agents, action_dim)
    spec = method_of(cfg)
    model = spec.build(stage, cfg, Normalizer.identity(raw["normalizer_dims"])).model
    load_weights(model, Path(ckpt) / (EMA_FILE if use_ema else MODEL_FILE))
    return model.eval()


def latest_method_checkpoint(run_dir: Path, method: str) -> Path:
    """The latest checkpoint of `run_dir`, whose config must record `method`."""
    ckpt = latest_checkpoint(run_dir)
    if ckpt is None:
        raise FileNotFoundError(f"no {method!r} checkpoint under {run_dir}")
    found = read_checkpoint_config(ckpt)[0].method
    if found != method:
        raise CheckpointError(f"{ckpt} is a {found!r} checkpoint, but method {method!r} was asked for")
    return ckpt
