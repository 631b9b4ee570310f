"""The one training loop both CLS-DP stages share (step, log, checkpoint, resume).

A `Stage` bundles a model whose `forward(batch, **loss_kwargs(step, total)) -> (loss, metrics)`
is the stage's loss, with its `TrainConfig`. The loop runs plain on one CPU and under
`accelerate launch` (DDP, gloo on CPU); it writes TensorBoard scalars and `metrics.jsonl` under
the run directory, and checkpoints (see `checkpoint.py`) from which `resume=True` continues with
the same step counter, lr, KL beta, RNG and batch order. A stage with `stop_patience` ends
early once its validation scalar stops improving (see `early_stop.py`).
"""

from __future__ import annotations

import json
import math
import pickle
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import torch
from accelerate import Accelerator
from accelerate.utils import broadcast_object_list, send_to_device
from torch import nn
from torch.utils.data import DataLoader, Dataset
from tqdm.auto import tqdm

from clsdp.config import ExperimentConfig
from clsdp.config.training import TrainConfig
from clsdp.runs.checkpoints import CheckpointError, checkpoint_json, load_weights, model_state
from clsdp.runs.layout import MODEL_FILE, latest_checkpoint
from clsdp.training.checkpoint import TrainingState, load_training_state, save_checkpoint
from clsdp.training.data import EpochBatchSampler
from clsdp.training.early_stop import STOP_RECORD, Plateau
from clsdp.training.ema import EMA, ema_weights
from clsdp.training.validation import Evaluator

METRICS_FILE = "metrics.jsonl"


@dataclass
class Stage:
    """What differs between the two stages: the model (its forward is the loss) and extra loss inputs."""

    name: str
    model: nn.Module
    train: TrainConfig
    loss_kwargs: Callable[[int, int], dict[str, Any]] = field(default=lambda step, total: {})
    """(step, total_steps) -> keyword arguments of the model's forward, e.g. the KL beta."""
    extra_config: dict[str, Any] = field(default_factory=dict)
    """Additional entries for the checkpoint's config.json (e.g. the stage-1 checkpoint used)."""
    evaluate: Evaluator | None = None
    """Run on the EMA weights every `train.eval_every` steps (validation loss, open-loop error)."""


def make_accelerator() -> Accelerator:
    """An Accelerator that also forms a gloo process group on CPU-only machines.

    accelerate only detects multi-process CPU runs when asked for the CPU, so without CUDA we pass
    `cpu=True`; `accelerate launch --multi_gpu --num_processes N` then gives N gloo processes.
    """
    return Accelerator(cpu=not torch.cuda.is_available())


def make_optimizer(model: nn.Module, cfg: TrainConfig) -> torch.optim.Adam:
    """Adam over the trainable parameters, with torch's fused kernel (one pass over all tensors; about
    5x faster than the per-tensor loop on CPU for these small models, equal up to float round-off)."""
    return torch.optim.Adam([p for p in model.parameters() if p.requires_grad], lr=cfg.lr, fused=True)


def lr_factor(step: int, warmup_steps: int, total_steps: int) -> float:
    """Linear warm-up from 0 to 1 over `warmup_steps`, then cosine decay to 0 at `total_steps`."""
    if step < warmup_steps:
        return (step + 1) / (warmup_steps + 1)
    progress = min(1.0, (step - warmup_steps) / max(1, total_steps - warmup_steps))
    return 0.5 * (1.0 + math.cos(math.pi * progress))


def total_steps(cfg: TrainConfig, num_samples: int, world: int) -> int:
    """`cfg.steps`, or `cfg.epochs` full passes over the data."""
    per_epoch = EpochBatchSampler.batches_per_epoch(num_samples, cfg.batch_size // world, world)
    if per_epoch == 0:
        raise ValueError(f"dataset of {num_samples} samples is smaller than one global batch of {cfg.batch_size}")
    return cfg.epochs * per_epoch if cfg.epochs is not None else cfg.steps


def _batches(dataset: Dataset, cfg: TrainConfig, acc: Accelerator, start_step: int) -> Iterator[dict]:
    """Endless batches on the process's device, continuing the sequence at `start_step`."""
    per_proc = cfg.batch_size // acc.num_processes
    per_epoch = EpochBatchSampler.batches_per_epoch(len(dataset), per_proc, acc.num_processes)
    epoch, start = divmod(start_step, per_epoch)
    while True:
        sampler = EpochBatchSampler(len(dataset), per_proc, acc.process_index, acc.num_processes, cfg.seed, epoch, start)
        # own generator: creating a DataLoader iterator must not draw from the global RNG (exact resume)
        loader = DataLoader(dataset, batch_sampler=sampler, num_workers=cfg.num_workers, generator=torch.Generator())
        for batch in loader:
            yield send_to_device(batch, acc.device)
        epoch, start = epoch + 1, 0


class _Logger:
    """TensorBoard + JSON-lines scalars, written by the main process only."""

    def __init__(self, run_dir: Path, enabled: bool) -> None:
        self.enabled = enabled
        if enabled:
            from torch.utils.tensorboard import SummaryWriter

            self.tb = SummaryWriter(str(run_dir / "tb"))
            self.jsonl = open(run_dir / METRICS_FILE, "a")

    def log(self, step: int, scalars: dict[str, float]) -> None:
        if not self.enabled:
            return
        for k, v in scalars.items():
            self.tb.add_scalar(k, v, step)
        self.jsonl.write(json.dumps({"step": step, **scalars}) + "\n")
        self.jsonl.flush()

    def close(self) -> None:
        if self.enabled:
            self.tb.close()
            self.jsonl.close()


def train_step(acc: Accelerator, ddp_model: nn.Module, batch: dict, loss_kwargs: dict[str, Any], opt: Any,
               sched: Any, cfg: TrainConfig) -> tuple[torch.Tensor, dict[str, float]]:
    """One optimizer step on `batch` (gradients all-reduced under DDP); returns (loss, metrics)."""
    loss, metrics = ddp_model(batch, **loss_kwargs)
    acc.backward(loss)
    acc.clip_grad_norm_(ddp_model.parameters(), cfg.grad_clip_norm)
    opt.step()
    sched.step()
    opt.zero_grad(set_to_none=True)
    return loss, metrics


_UNREADABLE = (CheckpointError, OSError, RuntimeError, EOFError, pickle.UnpicklingError, KeyError, TypeError, ValueError)
"""What loading a damaged checkpoint raises (safetensors, torch.load of a truncated file, a wrong state)."""


def _restore(run_dir: Path, model: nn.Module, ema: EMA, opt: Any, sched: Any, acc: Accelerator) -> int:
    """Load the latest readable checkpoint into the live objects; returns its step (0 if none).

    A checkpoint that cannot be loaded (a truncated file) is set aside as `.unreadable_<name>` with a
    warning, and the one before it is tried; the run then trains its steps again from there. Under DDP
    every process reads its own RNG file, so the processes agree (one reduce) before any moves on.
    """
    while (ckpt := latest_checkpoint(run_dir)) is not None:
        error: BaseException | None = None
        try:
            load_weights(model, ckpt / MODEL_FILE)
            state = load_training_state(ckpt, acc.process_index)
            opt.load_state_dict(state.optimizer)
            sched.load_state_dict(state.scheduler)
            if state.ema is not None:
                ema.load_state_dict(state.ema)
        except _UNREADABLE as caught:
            error = caught
        failed = int(acc.reduce(torch.tensor([int(error is not None)]), reduction="sum").item())
        if failed:
            aside = ckpt.with_name(f".unreadable_{ckpt.name}_{time.strftime('%Y%m%dT%H%M%S')}")
            why = f"{type(error).__name__}: {error}" if error is not None else "another process could not read it"
            if error is not None or acc.is_main_process:
                print(f"warning: cannot resume from {ckpt} ({why}); set aside as {aside.name}, resuming from the "
                      "checkpoint before it", flush=True)
            acc.wait_for_everyone()
            if acc.is_main_process:
                ckpt.rename(aside)
            acc.wait_for_everyone()
            continue
        acc.print(f"resumed from {ckpt} at step {state.step}")
        return state.step
    return 0


def _trim_metrics(path: Path, last_step: int) -> None:
    """Rewrite `path` atomically with only its rows up to `last_step`, the checkpoint resumed from.

    A killed run logged steps past its last checkpoint; the resumed run logs them again. A torn
    last line (killed mid-write) is dropped; any other unreadable row is an error naming the line.
    """
    from clsdp.atomic import atomic_write  # local import: this module's import block stays untouched

    if not path.exists():
        return
    kept = []
    for number, line in enumerate(path.read_text().splitlines(keepends=True), start=1):
        if not line.endswith("\n"):
            break
        try:
            step = json.loads(line)["step"]
        except (json.JSONDecodeError, KeyError, TypeError) as error:
            raise ValueError(f"{path}:{number}: not a metrics row with a step ({error!r})") from None
        if step <= last_step:
            kept.append(line)
    atomic_write(path, "".join(kept))


def _save(acc: Accelerator, run_dir: Path, model: nn.Module, ema: EMA, opt: Any, sched: Any,
          step: int, config: ExperimentConfig, stage: Stage, stopped: dict[str, Any] | None = None) -> Path:
    with ema_weights(model, ema):
        ema_state = model_state(model)
    state = TrainingState(step, opt.state_dict(), sched.state_dict(), ema.state_dict())
    extra = {"stage": stage.name, **stage.extra_config, **({STOP_RECORD: stopped} if stopped else {})}
    return save_checkpoint(acc, run_dir, model, ema_state, state, config, extra)


def _log_evaluation(acc: Accelerator, model: nn.Module, ema: EMA, stage: Stage, step: int, total: int,
                    logger: _Logger, plateau: Plateau | None) -> bool:
    """The stage's evaluator on the EMA weights, by the main process (the others wait); whether the
    stopping rule ends the run here (the main process decides, every process follows)."""
    stop = [False]
    if acc.is_main_process:
        t0 = time.perf_counter()
        with ema_weights(model, ema):
            scalars = stage.evaluate(model, step, total)
        logger.log(step, {**scalars, "eval_seconds": time.perf_counter() - t0})
        summary = {k: round(v, 4) for k, v in scalars.items() if k.endswith(("arm_median", "val/loss"))}
        tqdm.write(f"step {step}: {summary}")
        stop = [plateau is not None and plateau.observe(step, scalars)]
    acc.wait_for_everyone()
    return bool(broadcast_object_list(stop)[0]) if acc.num_processes > 1 else stop[0]


def stopped_early(run_dir: Path) -> dict[str, Any] | None:
    """The stopping record of a run whose latest checkpoint is where its stopping rule ended it (else None)."""
    ckpt = latest_checkpoint(run_dir)
    raw = checkpoint_json(ckpt) if ckpt is not None else None
    return raw.get(STOP_RECORD) if isinstance(raw, dict) else None


def train(stage: Stage, dataset: Dataset, run_dir: Path, config: ExperimentConfig, resume: bool = False,
          accelerator: Accelerator | None = None) -> dict[str, Any]:
    """Run `stage` to its total step count; returns the last logged scalars plus run info."""
    acc = accelerator or make_accelerator()
    cfg, run_dir = stage.train, Path(run_dir)
    if cfg.batch_size % acc.num_processes:
        raise ValueError(f"batch_size {cfg.batch_size} is not divisible by {acc.num_processes} processes")
    run_dir.mkdir(parents=True, exist_ok=True)
    total = total_steps(cfg, len(dataset), acc.num_processes)
    model = stage.model.to(acc.device)
    opt = make_optimizer(model, cfg)
    sched = torch.optim.lr_scheduler.LambdaLR(opt, lambda s: lr_factor(s, cfg.warmup_steps, total))
    ema = EMA(model, cfg.ema)
    torch.manual_seed(cfg.seed * 1000 + acc.process_index)  # per-process noise; restored on resume
    plateau = Plateau.of(cfg)
    if plateau is not None and stage.evaluate is None:
        raise ValueError(f"{stage.name}: TrainConfig.stop_patience needs a stage that evaluates (validation data)")
    step = _restore(run_dir, model, ema, opt, sched, acc) if resume else 0
    if resume and acc.is_main_process:
        _trim_metrics(run_dir / METRICS_FILE, step)
    stopped = stopped_early(run_dir) if resume else None
    if stopped is not None:  # finished: its stopping rule ended it at its latest checkpoint
        acc.print(f"{run_dir} stopped early at step {step}: nothing to resume")
        return {"step": step, "total_steps": total, "seconds": 0.0, "stopped_early": stopped,
                "prior_encoder_name": config.prior_encoder_name, "preset": config.preset}
    if plateau is not None and resume:
        plateau.replay(run_dir / METRICS_FILE)
    ddp_model, opt = acc.prepare(model, opt)
    logger = _Logger(run_dir, acc.is_main_process)
    bar = tqdm(total=total, initial=step, desc=stage.name, disable=not acc.is_main_process, dynamic_ncols=True)
    batches, scalars, t0 = _batches(dataset, cfg, acc, step), {}, time.perf_counter()
    ddp_model.train()
    while step < total:
        lr = sched.get_last_lr()[0]
        loss, metrics = train_step(acc, ddp_model, next(batches), stage.loss_kwargs(step, total), opt, sched, cfg)
        step += 1
        ema.update(model, step)
        bar.update(1)
        if step % cfg.log_every == 0 or step == total:
            scalars = {**metrics, "loss": acc.reduce(loss.detach(), "mean").item(), "lr": lr, "world_size": acc.num_processes}
            logger.log(step, scalars)
            bar.set_postfix(loss=f"{scalars['loss']:.4f}", lr=f"{lr:.2e}")
        if stage.evaluate is not None and cfg.eval_every and (step % cfg.eval_every == 0 or step == total):
            if _log_evaluation(acc, model, ema, stage, step, total, logger, plateau) and step < total:
                stopped = plateau.record(step)
                _save(acc, run_dir, model, ema, opt, sched, step, config, stage, stopped)
                acc.print(f"{stage.name}: stopped at step {step} of {total}: {plateau.metric} did not improve "
                          f"on {plateau.best:.4g} (step {plateau.best_step}) for {plateau.patience} evaluations")
                break
        if step % cfg.checkpoint_every == 0 or step == total:
            _save(acc, run_dir, model, ema, opt, sched, step, config, stage)
    bar.close()
    logger.close()
    return {**scalars, "step": step, "total_steps": total, "seconds": time.perf_counter() - t0, "stopped_early": stopped,
            "prior_encoder_name": config.prior_encoder_name, "preset": config.preset}
