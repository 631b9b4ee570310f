"""A trained run's deployed policies with the recorded windows each one reads, for diagnostics."""

from __future__ import annotations

from collections.abc import Callable, Iterator
from functools import partial
from pathlib import Path
from typing import Any

from torch import nn
from torch.utils.data import Dataset

from clsdp.config import TaskDims
from clsdp.data.dataset import JointWindowedDataset, WindowedAgentDataset
from clsdp.methods import method_of
from clsdp.runs.checkpoints import load_stage_model, read_checkpoint_config
from clsdp.runs.layout import agent_of, latest_checkpoint, stage_run_dirs


def _splits(make: Callable[[str], Dataset]) -> dict[str, Dataset]:
    """{"train": ds, "val": ds}, leaving out a split the dataset lacks."""
    splits = {}
    for split in ("train", "val"):
        try:
            splits[split] = make(split)
        except ValueError:
            pass
    return splits


def policies_with_windows(run_root: Path, dataset: Path) -> Iterator[tuple[str, nn.Module, TaskDims, dict[str, Any]]]:
    """Every deployed policy of a run root and its train / val windows of `dataset`.

    Yields (folder name: `agent<i>` or `joint`, model in eval mode, TaskDims, {"train": ds, "val": ds}).
    """
    found = False
    for run_dir in stage_run_dirs(run_root):
        ckpt = latest_checkpoint(run_dir)
        if ckpt is None:
            raise FileNotFoundError(f"no complete checkpoint under {run_dir}")
        cfg, raw = read_checkpoint_config(ckpt)
        spec = method_of(cfg)
        if raw.get("stage") != spec.policy_stage:
            continue
        found = True
        model, dims, agent = load_stage_model(ckpt, spec.policy_stage), cfg.dims, agent_of(run_dir)
        windows = (dims.history, dims.horizon, dims.image_size)
        make = partial(JointWindowedDataset, dataset) if spec.centralized else partial(WindowedAgentDataset, dataset, agent)
        yield run_dir.parent.name, model, dims, _splits(lambda split: make(*windows, split))  # noqa: B023 (used at once)
    if not found:
        raise FileNotFoundError(f"no policy checkpoints under {run_root} (expected agent<i>/ or joint/)")
