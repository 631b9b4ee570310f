"""A method's stage as a `Stage` of the shared loop, built through the method's spec."""

from __future__ import annotations

from pathlib import Path

from clsdp.config import ExperimentConfig
from clsdp.methods import method_of
from clsdp.normalizer import Normalizer
from clsdp.runs.checkpoints import load_stage_model
from clsdp.training.loop import Stage


def build_stage(stage: str, cfg: ExperimentConfig, normalizer: Normalizer, previous_ckpt: Path | None = None) -> Stage:
    """`stage` of `cfg`'s method; a stage after the method's first is built from the checkpoint of
    the stage before it (`previous_ckpt`, EMA weights), which the first stage must not be given."""
    spec = method_of(cfg)
    before = spec.previous_stage(stage)
    previous, extra = None, {}
    if before is not None:
        if previous_ckpt is None:
            raise ValueError(f"the {stage} stage of {spec.name!r} needs a trained {before} checkpoint")
        previous = load_stage_model(previous_ckpt, before, cfg.dims.num_agents, cfg.dims.action_dim)
        extra = {f"{before}_checkpoint": str(previous_ckpt)}
    elif previous_ckpt is not None:
        raise ValueError(f"the {stage} stage of {spec.name!r} is built from no earlier stage")
    built = spec.build(stage, cfg, normalizer, previous)
    return Stage(name=stage, model=built.model, train=spec.train_config(cfg, stage), loss_kwargs=built.loss_kwargs,
                 extra_config={**built.extra_config, **extra})
