"""Checkpoints: one directory per saved step, written to a temp dir and renamed into place.

    <run_dir>/checkpoints/step_00001000/
        model.safetensors      training weights + buffers (frozen pretrained encoders excluded:
                               they are reloaded from the path in the config)
        ema.safetensors        same keys, EMA weights (the ones used for evaluation)
        config.json            the full ExperimentConfig + stage, step, prior-encoder name
        training_state/state.pt        optimizer, lr scheduler, EMA shadow, step
        training_state/rng_<rank>.pt   torch / numpy / python RNG of every process

`load_*` rebuild models from a checkpoint and refuse one whose agent count or action dim does not
match the task it is used for. `load_team_policies` is the one loader the evaluation uses, for
every method (`clsdp.config.METHODS`); `policy_run_dir` says where each method's runs live:

    <out>/agent<i>/contextualizer/      stage 1 of agent i (clsdp only)
    <out>/agent<i>/action-expert/       the policy of agent i (clsdp, wo_cls)
    <out>/joint/action-expert/          the one centralized policy (dp, large_dp)
"""

from __future__ import annotations

import json
import random
import shutil
from dataclasses import dataclass
from pathlib import Path
from collections.abc import Iterator
from typing import Any

import numpy as np
import torch
from safetensors.torch import load_file, save_file
from torch import nn

from clsdp.config import ExperimentConfig, from_dict, is_centralized, save_config
from clsdp.constants import ACTION_DIM
from clsdp.data.normalizer import Normalizer
from clsdp.models.action_expert import ActionExpert, CLSDPAgent
from clsdp.models.centralized import CentralizedDP
from clsdp.models.contextualizer import Contextualizer, ContextualizerPrior, KinematicsDecoder, KinematicsEncoder
from clsdp.models.encoders import pretrained_prefixes
from clsdp.models.policy import CentralizedDPPolicy, ChunkedPolicy, CLSDPPolicy

CHECKPOINTS = "checkpoints"
JOINT_RUN = "joint"
"""Folder of the centralized methods' run under the run root (instead of agent<i>)."""
POLICY_STAGE = "action-expert"
"""Stage name of the deployed policy of every method."""
MODEL_FILE, EMA_FILE, CONFIG_FILE, STATE_DIR = "model.safetensors", "ema.safetensors", "config.json", "training_state"


def checkpoint_path(run_dir: Path, step: int) -> Path:
    return Path(run_dir) / CHECKPOINTS / f"step_{step:08d}"


def latest_checkpoint(run_dir: Path) -> Path | None:
    """The highest-step complete checkpoint (temp dirs start with a dot and are skipped)."""
    root = Path(run_dir) / CHECKPOINTS
    done = sorted(p for p in root.glob("step_*") if (p / CONFIG_FILE).exists()) if root.exists() else []
    return done[-1] if done else None


def model_state(model: nn.Module) -> dict[str, torch.Tensor]:
    """state_dict without the frozen pretrained encoders, as contiguous CPU copies (safe to keep)."""
    skip = tuple(pretrained_prefixes(model))
    state = model.state_dict()
    return {k: v.detach().to("cpu", copy=True).contiguous() for k, v in state.items() if not (skip and k.startswith(skip))}


def load_weights(model: nn.Module, path: Path) -> None:
    """Load a `model_state` file; only frozen pretrained keys may be missing."""
    missing, unexpected = model.load_state_dict(load_file(str(path)), strict=False)
    prefixes = tuple(pretrained_prefixes(model))
    missing = [k for k in missing if not (prefixes and k.startswith(prefixes))]
    if missing or unexpected:
        raise ValueError(f"{path}: weights do not fit the model (missing {missing[:5]}, unexpected {unexpected[:5]})")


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
        save_file(model_state(model), str(tmp / MODEL_FILE))
        save_file(ema_model_state or model_state(model), str(tmp / EMA_FILE))
        torch.save(vars(state), tmp / STATE_DIR / "state.pt")
        meta = {"step": state.step, "normalizer_dims": _normalizer(model).dims(), **extra}
        save_config(config, tmp / CONFIG_FILE, meta)
        shutil.rmtree(final, ignore_errors=True)
        tmp.rename(final)
    accelerator.wait_for_everyone()
    return final


def load_training_state(ckpt: Path, process_index: int) -> TrainingState:
    """Read the optimizer/scheduler/EMA/step state and restore this process's RNG."""
    state = torch.load(ckpt / STATE_DIR / "state.pt", map_location="cpu", weights_only=True)
    _set_rng_state(torch.load(ckpt / STATE_DIR / f"rng_{process_index}.pt", map_location="cpu", weights_only=True))
    return TrainingState(**state)


def read_checkpoint_config(ckpt: Path) -> tuple[ExperimentConfig, dict[str, Any]]:
    """(ExperimentConfig, the raw JSON with stage, step, normalizer dims ...)."""
    raw = json.loads((Path(ckpt) / CONFIG_FILE).read_text())
    return from_dict(raw), raw


def check_compatible(cfg: ExperimentConfig, ckpt: Path, num_agents: int | None, action_dim: int | None) -> None:
    """Raise a clear ValueError when a checkpoint's agent count or action dim differ from the task's."""
    if num_agents is not None and cfg.dims.num_agents != num_agents:
        raise ValueError(f"checkpoint {ckpt} was trained for {cfg.dims.num_agents} agents, but the task has {num_agents}")
    if action_dim is not None and cfg.dims.action_dim != action_dim:
        raise ValueError(f"checkpoint {ckpt} has action dim {cfg.dims.action_dim}, but the task's action dim is {action_dim}")


def _normalizer(model: nn.Module) -> Normalizer:
    """The model's (first) normalizer: its keys and widths are recorded to rebuild the model."""
    return next(m for m in model.modules() if isinstance(m, Normalizer))


def _placeholder_normalizer(raw: dict[str, Any]) -> Normalizer:
    return Normalizer.identity(raw["normalizer_dims"])


def load_contextualizer(
    ckpt: Path, num_agents: int | None = None, action_dim: int | None = None, use_ema: bool = True
) -> Contextualizer:
    """Rebuild a stage-1 contextualizer (EMA weights by default) from its checkpoint directory."""
    cfg, raw = read_checkpoint_config(ckpt)
    if raw.get("stage") != "contextualizer":
        raise ValueError(f"{ckpt} is a {raw.get('stage')!r} checkpoint, not a contextualizer one")
    check_compatible(cfg, ckpt, num_agents, action_dim)
    model = Contextualizer(cfg.contextualizer, _placeholder_normalizer(raw))
    load_weights(model, Path(ckpt) / (EMA_FILE if use_ema else MODEL_FILE))
    return model.eval()


def load_agent(
    ckpt: Path, num_agents: int | None = None, action_dim: int | None = None, use_ema: bool = True
) -> CLSDPAgent:
    """Rebuild a stage-2 CLS-DP agent (prior + action-expert) from its checkpoint directory."""
    cfg, raw = read_checkpoint_config(ckpt)
    if raw.get("stage") != POLICY_STAGE:
        raise ValueError(f"{ckpt} is a {raw.get('stage')!r} checkpoint, not an action-expert one")
    if is_centralized(cfg.method):
        raise ValueError(f"{ckpt} is a centralized {cfg.method!r} checkpoint: load it with load_centralized")
    check_compatible(cfg, ckpt, num_agents, action_dim)
    norm = _placeholder_normalizer(raw)
    prior = ContextualizerPrior(cfg.contextualizer) if cfg.action_expert.use_latent else None
    agent = CLSDPAgent(ActionExpert(cfg.action_expert, norm), prior)
    load_weights(agent, Path(ckpt) / (EMA_FILE if use_ema else MODEL_FILE))
    return agent.eval()


def load_policy(ckpt: Path, num_agents: int, action_dim: int, sampler: str | None = None,
                num_inference_steps: int | None = None) -> CLSDPPolicy:
    """A ready-to-run decentralized policy for one agent of a task with `num_agents` arms."""
    return CLSDPPolicy(load_agent(ckpt, num_agents, action_dim), sampler, num_inference_steps)


def load_centralized(
    ckpt: Path, num_agents: int | None = None, action_dim: int | None = None, use_ema: bool = True
) -> CentralizedDP:
    """Rebuild a DP / LargeDP model from its checkpoint directory (EMA weights by default)."""
    cfg, raw = read_checkpoint_config(ckpt)
    if raw.get("stage") != POLICY_STAGE or not is_centralized(cfg.method):
        raise ValueError(f"{ckpt} is a {cfg.method!r} {raw.get('stage')!r} checkpoint, not a centralized policy")
    check_compatible(cfg, ckpt, num_agents, action_dim)
    model = CentralizedDP(cfg.action_expert, _placeholder_normalizer(raw))
    load_weights(model, Path(ckpt) / (EMA_FILE if use_ema else MODEL_FILE))
    return model.eval()


def policy_run_dir(run_root: Path, method: str, agent: int | None = None) -> Path:
    """Run folder of the deployed policy: <root>/agent<i>/action-expert, or <root>/joint/action-expert."""
    if is_centralized(method):
        return Path(run_root) / JOINT_RUN / POLICY_STAGE
    if agent is None:
        raise ValueError(f"method {method!r} is decentralized: give the agent index")
    return Path(run_root) / f"agent{agent}" / POLICY_STAGE


def latest_policy_checkpoint(run_dir: Path, method: str) -> Path:
    """The latest checkpoint of `run_dir`, whose config must record `method`."""
    ckpt = latest_checkpoint(run_dir)
    if ckpt is None:
        raise FileNotFoundError(f"no {method!r} checkpoint under {run_dir}")
    found = read_checkpoint_config(ckpt)[0].method
    if found != method:
        raise ValueError(f"{ckpt} is a {found!r} checkpoint, but method {method!r} was asked for")
    return ckpt


def load_team_policies(
    run_dir: Path, method: str, num_agents: int, sampler: str | None = None, num_inference_steps: int | None = None,
    *, action_dim: int = ACTION_DIM, use_ema: bool = True,
) -> list[ChunkedPolicy] | ChunkedPolicy:
    """The deployed policies of a run root for a task with `num_agents` arms.

    Decentralized methods (`clsdp`, `wo_cls`): a list of N `CLSDPPolicy`, agent i's from the latest
    checkpoint of <run_dir>/agent<i>/action-expert. Centralized (`dp`, `large_dp`): one
    `CentralizedDPPolicy` from <run_dir>/joint/action-expert. Raises ValueError when a checkpoint's
    method, agent count or action dim differ from the asked ones.
    """
    if is_centralized(method):
        ckpt = latest_policy_checkpoint(policy_run_dir(run_dir, method), method)
        return CentralizedDPPolicy(load_centralized(ckpt, num_agents, action_dim, use_ema), sampler, num_inference_steps)
    return [
        CLSDPPolicy(load_agent(latest_policy_checkpoint(policy_run_dir(run_dir, method, i), method), num_agents, action_dim, use_ema),
                    sampler, num_inference_steps)
        for i in range(num_agents)
    ]


def training_only_parameters(run_dir: Path, method: str, num_agents: int) -> int:
    """Parameters trained but not deployed: for `clsdp`, the stage-1 kinematics encoder + decoder of
    every agent (sizes from each agent's policy checkpoint config); 0 for the other methods."""
    if method != "clsdp":
        return 0
    total = 0
    for i in range(num_agents):
        cfg = read_checkpoint_config(latest_policy_checkpoint(policy_run_dir(run_dir, method, i), method))[0]
        check_compatible(cfg, run_dir, num_agents, None)
        with torch.device("meta"):
            modules = (KinematicsEncoder(cfg.contextualizer), KinematicsDecoder(cfg.contextualizer))
        total += sum(p.numel() for m in modules for p in m.parameters())
    return total


def run_policies_with_datasets(run_root: Path, dataset: Path) -> Iterator[tuple[str, nn.Module, Any, dict[str, Any]]]:
    """Every deployed policy of a run root with the train / val windows it reads, for diagnostics.

    Yields (name, model in eval mode, TaskDims, {"train": ds, "val": ds}); `joint` for a
    centralized run, `agent<i>` otherwise. A split the dataset lacks is left out.
    """
    from clsdp.data.dataset import JointWindowedDataset, WindowedAgentDataset

    joint = latest_checkpoint(Path(run_root) / JOINT_RUN / POLICY_STAGE)
    if joint is not None:
        model, dims = load_centralized(joint), read_checkpoint_config(joint)[0].dims
        make = lambda split: JointWindowedDataset(dataset, dims.history, dims.horizon, dims.image_size, split)  # noqa: E731
        yield JOINT_RUN, model, dims, _splits(make)
        return
    agents = sorted(Path(run_root).glob(f"agent*/{POLICY_STAGE}"))
    if not agents:
        raise FileNotFoundError(f"no policy checkpoints under {run_root} (expected agent<i>/ or joint/)")
    for run_dir in agents:
        ckpt = latest_checkpoint(run_dir)
        if ckpt is None:
            raise FileNotFoundError(f"no checkpoint under {run_dir}")
        model, dims = load_agent(ckpt), read_checkpoint_config(ckpt)[0].dims
        i = int(run_dir.parent.name.removeprefix("agent"))
        make = lambda split, i=i: WindowedAgentDataset(dataset, i, dims.history, dims.horizon, dims.image_size, split)  # noqa: E731
        yield run_dir.parent.name, model, dims, _splits(make)


def _splits(make: Any) -> dict[str, Any]:
    splits = {}
    for split in ("train", "val"):
        try:
            splits[split] = make(split)
        except ValueError:
            pass
    return splits

