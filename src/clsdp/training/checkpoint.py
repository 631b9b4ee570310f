"""Writing checkpoints for an exact resume: weights, EMA weights, config, optimizer and RNG state.

One directory per saved step (layout in `clsdp.runs.layout`), written to a temp dir and renamed
into place, so a reader (evaluation, resume) never sees a half-written checkpoint:

    training_state/state.pt        optimizer, lr scheduler, EMA shadow, step
    training_state/rng_<rank>.pt   torch / numpy / python RNG of every process
"""

from __future__ import annotations

import random
import shutil
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch
from safetensors.torch import save_file
from torch import nn

from clsdp.config import ExperimentConfig, save_config
from clsdp.normalizer import Normalizer
from clsdp.runs.checkpoints import model_state
from clsdp.runs.layout import CONFIG_FILE, EMA_FILE, MODEL_FILE, STATE_DIR, checkpoint_path


@dataclass
class TrainingState:
    """Everything besides the weights that an exact resume needs."""

    step: int
    optimizer: dict
    scheduler: dict
    ema: dict[str, torch.Tensor] | None


def _rng_state() -> dict[str, Any]:
    np_state = np.random.get_state()
    return {
        "torch": torch.get_rng_state(),
        "cuda": torch.cuda.get_rng_state_all() if torch.cuda.is_available() else [],
        "numpy": (np_state[0], torch.from_numpy(np_state[1].astype(np.int64)), *np_state[2:]),
        "python": random.getstate(),
    }


def _set_rng_state(state: dict[str, Any]) -> None:
    torch.set_rng_state(state["torch"])
    if state["cuda"]:
        torch.cuda.set_rng_state_all(state["cuda"])
    name, keys, *rest = state["numpy"]
    np.random.set_state((name, keys.numpy().astype(np.uint32), *rest))
    random.setstate(state["python"])


def _normalizer(model: nn.Module) -> Normalizer:
    """The model's (first) normalizer: its keys and widths are recorded to rebuild the model."""
    return next(m for m in model.modules() if isinstance(m, Normalizer))


def save_checkpoint(
    accelerator: Any, run_dir: Path, model: nn.Module, ema_model_state: dict[str, torch.Tensor] | None,
    state: TrainingState, config: ExperimentConfig, extra: dict[str, Any],
) -> Path:
    """Write step `state.step` atomically (all processes call this; rank 0 writes the shared files)."""
    final = checkpoint_path(run_dir, state.step)
    tmp = final.parent / f".tmp_{final.name}"
    if accelerator.is_main_process:
        shutil.rmtree(tmp, ignore_errors=True)
        (tmp / STATE_DIR).mkdir(parents=True)
    accelerator.wait_for_everyone()
    torch.save(_rng_state(), tmp / STATE_DIR / f"rng_{accelerator.process_index}.pt")
    if accelerator.is_main_process:
        try:
            save_file(model_state(model), str(tmp / MODEL_FILE))
            save_file(ema_model_state or model_state(model), str(tmp / EMA_FILE))
            torch.save(vars(state), tmp / STATE_DIR / "state.pt")
            meta = {"step": state.step, "normalizer_dims": _normalizer(model).dims(), **extra}
            save_config(config, tmp / CONFIG_FILE, meta)
        except BaseException:  # a full disk, a kill: the half-written folder goes, the last good checkpoint stays
            shutil.rmtree(tmp, ignore_errors=True)
            raise
        shutil.rmtree(final, ignore_errors=True)
        tmp.rename(final)
    accelerator.wait_for_everyone()
    return final


def load_training_state(ckpt: Path, process_index: int) -> TrainingState:
    """Read the optimizer/scheduler/EMA/step state and restore this process's RNG."""
    state = torch.load(ckpt / STATE_DIR / "state.pt", map_location="cpu", weights_only=True)
    _set_rng_state(torch.load(ckpt / STATE_DIR / f"rng_{process_index}.pt", map_location="cpu", weights_only=True))
    return TrainingState(**state)
