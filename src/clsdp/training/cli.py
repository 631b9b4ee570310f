"""`clsdp train {contextualizer,action-expert}`: the CLS-DP stages per agent, and the baselines.

    # CLS-DP: stage 1 then stage 2 for every agent of a dataset built by `clsdp data build`
    clsdp train contextualizer --dataset data/LiftBarrier --out runs/lift --preset cpu
    clsdp train action-expert  --dataset data/LiftBarrier --out runs/lift --preset cpu
    # baselines (no stage 1): "Ours w/o CLS" per agent, centralized DP / LargeDP on the joint data
    clsdp train action-expert --method wo_cls   --dataset data/LiftBarrier --out runs/lift-wo-cls
    clsdp train action-expert --method dp       --dataset data/LiftBarrier --out runs/lift-dp
    clsdp train action-expert --method large_dp --dataset data/LiftBarrier --out runs/lift-large-dp
    # tiny synthetic data, one agent, resumable
    clsdp train contextualizer --synthetic --agent 0 --steps 50 --out runs/smoke [--resume]
    # several processes / GPUs (DDP)
    accelerate launch --multi_gpu --num_processes 2 -m clsdp.cli train contextualizer ...

Runs land in <out>/agent<i>/<stage>/ (checkpoints/, tb/, metrics.jsonl), or <out>/joint/action-expert/
for `dp` / `large_dp`; CLS-DP's stage 2 reads the latest stage-1 checkpoint of
<contextualizer-run or out>/agent<i>/contextualizer/. All methods share the preset's hyperparameters
and the one training loop; the method is recorded in every checkpoint's config.json.
"""

from __future__ import annotations

import dataclasses
import json
from dataclasses import dataclass
from pathlib import Path
from typing import Annotated, Literal

import tyro
from accelerate import Accelerator
from torch.utils.data import Dataset

from clsdp.config import PRESETS, ExperimentConfig, apply_method, apply_overrides, is_centralized
from clsdp.training.checkpoint import check_compatible, latest_checkpoint, policy_run_dir, read_checkpoint_config
from clsdp.training.data import dataset_num_agents, dataset_object_pose_dim, make_dataset, make_joint_dataset
from clsdp.training.loop import Stage, make_accelerator, train
from clsdp.training.prior_cache import PriorCachedDataset
from clsdp.training.stages import build_stage
from clsdp.training.validation import ValidationData, make_evaluator


@dataclass
class TrainArgs:
    """Train one CLS-DP stage for one agent or all agents of a task."""

    stage: Annotated[Literal["contextualizer", "action-expert"], tyro.conf.Positional]
    """Which stage to train (CLS-DP's stage 2 = action-expert needs stage 1 done)."""
    method: Literal["clsdp", "wo_cls", "dp", "large_dp", "state_dp"] = "clsdp"
    """`clsdp`; `wo_cls` (no latent); `dp` / `large_dp` (centralized, joint data); `state_dp` (diagnostic:
    privileged object poses instead of the image). Only `clsdp` has stage 1."""
    out: Path = Path("runs/clsdp")
    """Run root; each agent/stage gets <out>/agent<i>/<stage>/."""
    dataset: Path | None = None
    """Dataset folder written by `clsdp data build`."""
    synthetic: bool = False
    """Use tiny synthetic data instead of --dataset (smoke tests)."""
    synthetic_samples: int = 256
    synthetic_agents: int = 2
    preset: Literal["cpu", "paper"] = "cpu"
    agent: str = "all"
    """Agent index, or `all`."""
    pretrained_path: str | None = None
    """Override the prior encoder's local path (e.g. a SigLIP folder for `paper`)."""
    steps: int | None = None
    epochs: int | None = None
    batch_size: int | None = None
    lr: float | None = None
    warmup_steps: int | None = None
    checkpoint_every: int | None = None
    eval_every: int | None = None
    """Validation loss + open-loop error every this many steps (0 = off; needs validation episodes)."""
    log_every: int | None = None
    seed: int | None = None
    num_workers: int | None = None
    resume: bool = False
    """Continue from the latest checkpoint of the run (same step, lr, beta, RNG, batch order)."""
    contextualizer_run: Path | None = None
    """Run root holding the stage-1 checkpoints (default: --out)."""
    override: tuple[str, ...] = ()
    """Preset fields to change, as dotted paths: `--override action_expert.diffusion.prediction_type=sample
    stage2.ema.power=0.75`. Recorded in every checkpoint's config.json like the rest of the config."""


_TRAIN_OVERRIDES = ("steps", "epochs", "batch_size", "lr", "warmup_steps", "checkpoint_every", "eval_every", "log_every",
                    "seed", "num_workers")


def experiment_config(args: TrainArgs, num_agents: int, object_pose_dim: int = 0) -> ExperimentConfig:
    """The preset for the task's data, with the command-line overrides applied to this stage's TrainConfig."""
    dims = PRESETS[args.preset]().with_dims(num_agents=num_agents, object_pose_dim=object_pose_dim)
    cfg = apply_method(dims, args.method)
    if args.pretrained_path:
        enc = dataclasses.replace(cfg.contextualizer.prior_encoders, pretrained_path=args.pretrained_path)
        cfg = dataclasses.replace(cfg, contextualizer=dataclasses.replace(cfg.contextualizer, prior_encoders=enc))
    if args.override:
        cfg = apply_overrides(cfg, list(args.override))
    field = "stage1" if args.stage == "contextualizer" else "stage2"
    changes = {k: getattr(args, k) for k in _TRAIN_OVERRIDES if getattr(args, k) is not None}
    return dataclasses.replace(cfg, **{field: dataclasses.replace(getattr(cfg, field), **changes)})


def _agents(args: TrainArgs, num_agents: int) -> list[int]:
    if args.agent == "all":
        return list(range(num_agents))
    i = int(args.agent)
    if not 0 <= i < num_agents:
        raise SystemExit(f"--agent {i} out of range: the task has {num_agents} agents")
    return [i]


def _check_resume(args: TrainArgs, run_dir: Path, cfg: ExperimentConfig) -> None:
    last = latest_checkpoint(run_dir)
    if args.resume and last is not None:
        found = read_checkpoint_config(last)[0]
        check_compatible(found, last, cfg.dims.num_agents, cfg.dims.action_dim)
        if found.method != cfg.method:
            raise SystemExit(f"--resume: {last} is a {found.method!r} run, not {cfg.method!r}")


def _with_validation(stage: Stage, args: TrainArgs, cfg: ExperimentConfig, train_ds: Dataset,
                     val_ds: Dataset | None) -> Stage:
    """Attach the validation loss (+ open-loop error for policies) when the run asks for it."""
    train_cfg = cfg.stage1 if args.stage == "contextualizer" else cfg.stage2
    if not train_cfg.eval_every:
        return stage
    train_episodes = train_ds if hasattr(train_ds, "episodes") else None  # synthetic data has no episodes
    data = ValidationData(val=val_ds, train=train_episodes, batch_size=min(32, train_cfg.batch_size))
    dims = None if args.stage == "contextualizer" else cfg.dims
    return dataclasses.replace(stage, evaluate=make_evaluator(data, stage.loss_kwargs, dims))


def _val_split(make, *fixed) -> Dataset | None:
    """The dataset's validation split, or None when it has none (or is synthetic)."""
    try:
        return make(*fixed, split="val")[0]
    except ValueError:
        return None


def _train_and_summarize(args: TrainArgs, stage: Stage, dataset: Dataset, run_dir: Path, cfg: ExperimentConfig,
                         acc: Accelerator, agent: int | None) -> dict:
    summary = {"agent": "joint" if agent is None else agent, "method": cfg.method, "stage": args.stage,
               **train(stage, dataset, run_dir, cfg, args.resume, acc)}
    if acc.is_main_process:
        (run_dir / "summary.json").write_text(json.dumps(summary, indent=2))
    return summary


def train_joint(args: TrainArgs, num_agents: int, object_pose_dim: int, acc: Accelerator) -> dict:
    """Train the one centralized policy (`dp`, `large_dp`) on the joint windows of all agents."""
    cfg = experiment_config(args, num_agents, object_pose_dim)
    source = None if args.synthetic else args.dataset
    dataset, normalizer = make_joint_dataset(source, cfg.dims, args.synthetic_samples)
    val = None if source is None else _val_split(make_joint_dataset, source, cfg.dims)
    run_dir = policy_run_dir(args.out, cfg.method)
    _check_resume(args, run_dir, cfg)
    stage = _with_validation(build_stage(args.stage, cfg, normalizer, None), args, cfg, dataset, val)
    return _train_and_summarize(args, stage, dataset, run_dir, cfg, acc, None)


def train_agent(args: TrainArgs, agent: int, num_agents: int, object_pose_dim: int, acc: Accelerator) -> dict:
    """Train `args.stage` for one agent; returns the run summary (also written to summary.json)."""
    cfg = experiment_config(args, num_agents, object_pose_dim)
    source = None if args.synthetic else args.dataset
    dataset, normalizer = make_dataset(source, agent, cfg.dims, args.synthetic_samples)
    val = None if source is None else _val_split(make_dataset, source, agent, cfg.dims)
    run_dir = args.out / f"agent{agent}" / args.stage
    _check_resume(args, run_dir, cfg)
    ctx_ckpt = None
    if args.stage == "action-expert" and cfg.action_expert.use_latent:
        ctx_run = (args.contextualizer_run or args.out) / f"agent{agent}" / "contextualizer"
        ctx_ckpt = latest_checkpoint(ctx_run)
        if ctx_ckpt is None:
            raise SystemExit(f"clsdp train action-expert: no contextualizer checkpoint under {ctx_run}; train stage 1 first")
    stage = build_stage(args.stage, cfg, normalizer, ctx_ckpt)
    if ctx_ckpt is not None and source is not None:  # the frozen prior's output, once per frame
        prior = stage.model.prior
        dataset = PriorCachedDataset(dataset, prior)
        val = None if val is None else PriorCachedDataset(val, prior)
    stage = _with_validation(stage, args, cfg, dataset, val)
    return _train_and_summarize(args, stage, dataset, run_dir, cfg, acc, agent)


def run(argv: list[str]) -> None:
    args = tyro.cli(TrainArgs, args=argv, prog="clsdp train")
    if not args.synthetic and args.dataset is None:
        raise SystemExit("clsdp train: give --dataset <folder from `clsdp data build`> or --synthetic")
    if args.stage == "contextualizer" and args.method != "clsdp":
        raise SystemExit(f"clsdp train: method {args.method!r} has no contextualizer stage; train only action-expert")
    if is_centralized(args.method) and args.agent != "all":
        raise SystemExit(f"clsdp train: method {args.method!r} is one centralized policy; drop --agent")
    if args.synthetic:
        num_agents, object_pose_dim = args.synthetic_agents, 0
    else:
        first = make_dataset(args.dataset, 0, PRESETS[args.preset]().dims)[0]
        num_agents, object_pose_dim = dataset_num_agents(first), dataset_object_pose_dim(first)
    try:
        cfg = experiment_config(args, num_agents, object_pose_dim)
    except ValueError as error:
        raise SystemExit(f"clsdp train: error: {error}") from None
    acc = make_accelerator()
    if is_centralized(cfg.method):
        acc.print(json.dumps(train_joint(args, num_agents, object_pose_dim, acc)))
        return
    for agent in _agents(args, num_agents):
        acc.print(json.dumps(train_agent(args, agent, num_agents, object_pose_dim, acc)))
