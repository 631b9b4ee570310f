"""Optimization settings of one training stage (every stage of every method uses the same loop and dataclass)."""

from __future__ import annotations

from dataclasses import dataclass, field

CADENCE_FIELDS = ("steps", "epochs", "eval_every", "checkpoint_every", "log_every", "num_workers", "cache_images",
                  "stop_patience", "stop_metric", "stop_min_improvement")
"""`TrainConfig` fields that set how long a run trains, how often it logs, validates and
checkpoints and how it reads its data, not what a step does: a resumed run may change them (a
longer `steps` stretches the cosine decay from the resume point on)."""


@dataclass
class EMAConfig:
    """EMA of the trainable weights (diffusion_policy's warm-up form); buffers are copied, not averaged."""

    enabled: bool = True
    power: float = 0.75
    """decay(step) = 1 - (1 + step) ** -power, clipped to [0, max_decay]."""
    max_decay: float = 0.9999

    def decay(self, step: int) -> float:
        """EMA decay after `step` optimizer steps (0 when disabled: the EMA then equals the weights)."""
        if not self.enabled:
            return 0.0
        return min(self.max_decay, max(0.0, 1.0 - (1.0 + step) ** -self.power))


@dataclass
class TrainConfig:
    """Adam with linear warm-up + cosine decay, checkpointing and logging cadence."""

    steps: int = 1000
    """Optimizer steps; ignored when `epochs` is set."""
    epochs: int | None = None
    """If set, steps = epochs * batches per epoch (paper: 100 epochs)."""
    batch_size: int = 32
    """Global batch: split evenly over the processes of `accelerate launch`."""
    lr: float = 1e-4
    warmup_steps: int = 500
    grad_clip_norm: float = 10.0
    log_every: int = 10
    checkpoint_every: int = 500
    eval_every: int = 0
    """Validation loss and open-loop error every this many steps (0 = never); see `validation.py`."""
    stop_patience: int = 0
    """Stop after this many evaluations in a row without an improvement of `stop_metric` (0 = train all
    the steps); see `clsdp.training.early_stop`. Needs `eval_every`."""
    stop_metric: str = "open_loop/val/arm_median"
    """The evaluation scalar the stopping rule watches (lower is better); stage 1 has `val/loss`."""
    stop_min_improvement: float = 0.02
    """A smaller relative fall than this counts as no improvement."""
    seed: int = 0
    num_workers: int = 0
    cache_images: bool = False
    """Copy the training split's images into RAM when training starts instead of decompressing a zarr
    chunk per sample (the same batches; `clsdp bench data` times both and reports the copy's size). Costs
    the training frames x agents read x 3 x h x w bytes in each training process, so the paper preset's
    224 px images keep it off."""
    ema: EMAConfig = field(default_factory=EMAConfig)

    def __post_init__(self) -> None:
        for name in ("steps", "batch_size", "lr", "checkpoint_every", "log_every"):
            if getattr(self, name) <= 0:
                raise ValueError(f"TrainConfig.{name} must be > 0, got {getattr(self, name)}")
        for name in ("warmup_steps", "eval_every", "num_workers", "stop_patience"):
            if getattr(self, name) < 0:
                raise ValueError(f"TrainConfig.{name} must be >= 0, got {getattr(self, name)}")
        if self.epochs is not None and self.epochs <= 0:
            raise ValueError(f"TrainConfig.epochs must be > 0, got {self.epochs}")
        if self.stop_patience and not self.eval_every:
            raise ValueError(f"TrainConfig.stop_patience {self.stop_patience} needs eval_every > 0 (it counts evaluations)")
        if not 0.0 <= self.stop_min_improvement < 1.0:
            raise ValueError(f"TrainConfig.stop_min_improvement must be in [0, 1), got {self.stop_min_improvement}")
