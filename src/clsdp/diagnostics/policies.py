"""A trained run's deployed policies with the recorded windows each one reads, for diagnostics.

The windows are the ones the policy trained on: its method's `DataView` opened on the dataset
(`DataView.open` over `RecordedWindows`, as training does), holding the spec's `dataset_keys`.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

from torch import nn
from torch.utils.data import Dataset

from clsdp.config import TaskDims
from clsdp.data.store import DatasetStore
from clsdp.data.windows import RecordedWindows
from clsdp.envs.registry import task_spec
from clsdp.methods import MethodSpec, method_of
from clsdp.runs.checkpoints import load_stage_model, read_checkpoint_config
from clsdp.runs.layout import TRAINED_TASK, agent_of, latest_checkpoint, stage_run_dirs
from clsdp.runs.team_loader import refuse_other_task


@dataclass(frozen=True)
class PolicyWindows:
    """One deployed policy of a run and its recorded windows."""

    name: str
    """Its run folder: `agent<i>` or `joint`."""
    spec: MethodSpec
    model: nn.Module
    """The deployed-stage model, in eval mode."""
    dims: TaskDims
    splits: dict[str, Dataset]
    """{"train": ds, "val": ds}, leaving out a split the dataset lacks."""


def policies_with_windows(run_root: Path, dataset: Path, names: tuple[str, ...] = ()) -> Iterator[PolicyWindows]:
    """Every deployed policy of a run root (or those of its folders named in `names`) and its
    train / val windows of `dataset`."""
    run_dirs = stage_run_dirs(run_root)
    held = sorted({d.parent.name for d in run_dirs})
    unknown = sorted(set(names) - set(held))
    if unknown:
        raise ValueError(f"no policy folder {', '.join(unknown)} under {run_root} (it holds {', '.join(held) or 'none'})")
    found, store_task = False, DatasetStore.open(dataset).meta.env_id
    for run_dir in run_dirs:
        if names and run_dir.parent.name not in names:
            continue
        ckpt = latest_checkpoint(run_dir)
        if ckpt is None:
            raise FileNotFoundError(f"no complete checkpoint under {run_dir}")
        cfg, raw = read_checkpoint_config(ckpt)
        refuse_other_task(raw.get(TRAINED_TASK), store_task,
                          f"--dataset {dataset} holds {task_spec(store_task).name} demos, but the policies of {run_dir}")
        spec = method_of(cfg)
        if raw.get("stage") != spec.policy_stage:
            continue
        found = True
        windows, agent = RecordedWindows(dataset, cfg.dims, spec.dataset_keys), agent_of(run_dir)
        splits = {split: spec.data_view.open(windows, agent, split)[0] for split in windows.splits()}
        yield PolicyWindows(run_dir.parent.name, spec, load_stage_model(ckpt, spec.policy_stage), cfg.dims, splits)
    if not found:
        raise FileNotFoundError(f"no policy checkpoints under {run_root} (expected agent<i>/ or joint/)")
