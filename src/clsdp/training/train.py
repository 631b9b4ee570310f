"""Train one stage of a registered method, for one agent, all agents, or the joint policy.

    clsdp train contextualizer --dataset data/LiftBarrier.zarr --out runs/lift --preset cpu
    clsdp train action-expert  --dataset data/LiftBarrier.zarr --out runs/lift --preset cpu
    clsdp train action-expert --method wo_cls --dataset data/LiftBarrier.zarr --out runs/lift-wo-cls
    clsdp train action-expert --method dp     --dataset data/LiftBarrier.zarr --out runs/lift-dp
    clsdp train contextualizer --synthetic --agent 0 --steps 50 --out runs/smoke [--resume]
    accelerate launch --multi_gpu --num_processes 2 -m clsdp.cli train contextualizer ...

`run_training(TrainJob(...))` is the library call behind `clsdp train`. The method's spec
(`clsdp.methods`) says which stages it has, whether it is one joint policy (<out>/joint/<stage>/)
or one per agent (<out>/agent<i>/<stage>/), which windows it trains on (`data_view`,
`dataset_keys`), and builds the stage's model; a stage after the
first is built from the latest checkpoint of the stage before it (under `--contextualizer-run`
or `--out`). All methods share the preset's hyperparameters and the one training loop; the
method is recorded in every checkpoint's config.json.

The policy image side is `TaskDims.image_size` of the config (`image_size_to_train`): the one
`clsdp data build --image-size` stored in the dataset unless `--image-size` says otherwise; it is
recorded in every checkpoint's config.json, which `clsdp eval` resizes the cameras by.
"""

from __future__ import annotations

import dataclasses
import json
import shutil
from contextlib import ExitStack
from dataclasses import dataclass
from pathlib import Path
from typing import Annotated

import numpy as np
import torch
import tyro
from accelerate import Accelerator

from clsdp.atomic import atomic_write, check_output_folder
from clsdp.config import PRESETS, ExperimentConfig, PresetName, apply_overrides, describe_differences
from clsdp.data.store import META_ATTR, DatasetStore
from clsdp.locks import writing
from clsdp.methods import DEFAULT_METHOD, MethodName, MethodSpec, StageName, configure, get_method
from clsdp.methods.spec import DataView
from clsdp.runs.checkpoints import check_compatible, checkpoint_entry, read_checkpoint_config
from clsdp.runs.layout import DATASET_FINGERPRINT, latest_checkpoint, stage_run_dir
from clsdp.training.data import TrainingData, dataset_num_agents, dataset_object_pose_dim, open_training_data
from clsdp.training.loop import METRICS_FILE, Stage, make_accelerator, train
from clsdp.training.stages import build_stage
from clsdp.training.validation import ValidationData, make_evaluator


class TrainError(ValueError):
    """A training job that cannot run as asked (the message names the option, file or stage)."""


@dataclass
class TrainJob:
    """Train one stage of a method for one agent or all agents of a task."""

    stage: Annotated[StageName, tyro.conf.Positional]
    """Which stage to train (a method's later stage needs its earlier one trained)."""
    method: MethodName = DEFAULT_METHOD
    """A registered method (`clsdp.methods`); only `clsdp` has the contextualizer stage."""
    out: Path = Path("runs/clsdp")
    """Run root; each agent/stage gets <out>/agent<i>/<stage>/ (or <out>/joint/<stage>/)."""
    dataset: Path | None = None
    """Dataset folder written by `clsdp data build`."""
    synthetic: bool = False
    """Use tiny synthetic data instead of --dataset (smoke tests)."""
    synthetic_samples: int = 256
    synthetic_agents: int = 2
    preset: PresetName = "cpu"
    image_size: int | None = None
    """Policy image side in pixels (`TaskDims.image_size`, recorded in every checkpoint's config.json).
    Default: the run's it continues (--resume, or the stage before), else the dataset's (`clsdp data
    build --image-size`), else (--synthetic) the preset's. A size below the dataset's is downscaled
    on read; one above it is refused."""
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
    overwrite: bool = False
    """Delete a run already in the stage's folder and train it again from step 0 (without this or
    --resume, a folder that holds a run is refused)."""
    contextualizer_run: Path | None = None
    """Run root holding the previous stage's checkpoints (CLS-DP's contextualizer; default: --out)."""
    override: tuple[str, ...] = ()
    """Preset fields to change, as dotted paths: `--override action_expert.diffusion.prediction_type=sample
    stage2.ema.power=0.75`. Recorded in every checkpoint's config.json like the rest of the config."""


_TRAIN_OVERRIDES = ("steps", "epochs", "batch_size", "lr", "warmup_steps", "checkpoint_every", "eval_every", "log_every",
                    "seed", "num_workers")


def experiment_config(job: TrainJob, spec: MethodSpec, num_agents: int, object_pose_dim: int = 0,
                      image_size: int | None = None) -> ExperimentConfig:
    """The preset for the task's data as `spec`'s method (at `image_size`, None: the preset's), with the
    job's overrides on this stage's TrainConfig."""
    preset = PRESETS[job.preset]()
    preset = preset.with_dims(num_agents=num_agents, object_pose_dim=object_pose_dim,
                              image_size=image_size or preset.dims.image_size)
    cfg = configure(preset, spec.name)
    if job.pretrained_path:
        enc = dataclasses.replace(cfg.contextualizer.prior_encoders, pretrained_path=job.pretrained_path)
        cfg = dataclasses.replace(cfg, contextualizer=dataclasses.replace(cfg.contextualizer, prior_encoders=enc))
    if job.override:
        cfg = apply_overrides(cfg, list(job.override))
    field = spec.train_field(job.stage)
    changes = {k: getattr(job, k) for k in _TRAIN_OVERRIDES if getattr(job, k) is not None}
    return dataclasses.replace(cfg, **{field: dataclasses.replace(getattr(cfg, field), **changes)})


def _agents(job: TrainJob, spec: MethodSpec, num_agents: int) -> list[int | None]:
    if spec.centralized:
        if job.agent != "all":
            raise TrainError(f"method {spec.name!r} is one centralized policy; drop --agent")
        return [None]
    if job.agent == "all":
        return list(range(num_agents))
    if not job.agent.isdigit() or not 0 <= int(job.agent) < num_agents:
        raise TrainError(f"--agent {job.agent!r}: give `all` or an index in 0..{num_agents - 1}")
    return [int(job.agent)]


def _check_resume(job: TrainJob, spec: MethodSpec, run_dir: Path, cfg: ExperimentConfig, data: TrainingData) -> None:
    """Refuse to resume a checkpoint of another method, task size, dataset or stage config (its
    optimizer settings and models; the cadence fields `config.CADENCE_FIELDS` may change)."""
    last = latest_checkpoint(run_dir)
    if job.resume and last is not None:
        found = read_checkpoint_config(last)[0]
        check_compatible(found, last, cfg.dims.num_agents, cfg.dims.action_dim)
        if found.method != cfg.method:
            raise TrainError(f"--resume: {last} is a {found.method!r} run, not {cfg.method!r}")
        _check_same_data(last, data, job.dataset, f"delete {run_dir} to train it again (--resume)")
        differences = spec.stage_config_differences(job.stage, found, cfg)
        if differences:
            shown = describe_differences(differences, "{path} = {old!r} there, {new!r} now")
            raise TrainError(f"--resume: {last} was trained with other settings ({shown}): resume with "
                             f"its settings, or delete {run_dir} to train it again")


def _continued_checkpoint(job: TrainJob, spec: MethodSpec, agent: int | None) -> Path | None:
    """The checkpoint a job goes on from: the run it resumes, else the stage before's (None: neither)."""
    last = latest_checkpoint(stage_run_dir(job.out, spec, job.stage, agent)) if job.resume else None
    previous = spec.previous_stage(job.stage)
    if last is None and previous is not None:
        last = latest_checkpoint(stage_run_dir(job.contextualizer_run or job.out, spec, previous, agent))
    return last


def image_size_to_train(job: TrainJob, spec: MethodSpec, agent: int | None, stored: int | None) -> int:
    """The policy image side `job` trains at: --image-size, else the one of the checkpoint it goes on
    from, else the dataset's `stored` one, else (synthetic data, `stored` None) the preset's."""
    if job.image_size is not None:
        return job.image_size
    continued = _continued_checkpoint(job, spec, agent)
    if continued is not None:
        return read_checkpoint_config(continued)[0].dims.image_size
    return stored if stored is not None else PRESETS[job.preset]().dims.image_size


def _check_image_size(job: TrainJob, cfg: ExperimentConfig, stored: int | None) -> None:
    """Refuse a policy image size that the --image-size option and the config's overrides disagree on,
    or that the dataset's stored images are too small for."""
    size = cfg.dims.image_size
    if job.image_size is not None and size != job.image_size:
        raise TrainError(f"--image-size {job.image_size} and --override dims.image_size={size} disagree: give one")
    if stored is not None and size > stored:
        raise TrainError(f"policy image size {size} px is above the {stored} px images that --dataset {job.dataset} "
                         f"stores (`image_size` of its {META_ATTR!r} metadata in {Path(job.dataset) / '.zattrs'}): "
                         f"rebuild it with `clsdp data build --image-size {size}`, or train at --image-size {stored}")


def _check_previous_image_size(previous: Path | None, cfg: ExperimentConfig) -> None:
    """Refuse to build a stage on an earlier stage trained at another image size."""
    if previous is None:
        return
    trained = read_checkpoint_config(previous)[0].dims.image_size
    if trained != cfg.dims.image_size:
        raise TrainError(f"{previous} was trained at image size {trained} px (`dims.image_size` in its config.json), "
                         f"this stage at {cfg.dims.image_size} px: give --image-size {trained}, or train that "
                         f"stage again at {cfg.dims.image_size} px")


def _with_previous_stage_as_trained(cfg: ExperimentConfig, spec: MethodSpec, stage: str,
                                    previous: Path | None) -> ExperimentConfig:
    """`cfg` with the previous stage's optimizer settings as that stage ran (its checkpoint's), so a
    stage-2 checkpoint, and every results file evaluated from it, records how stage 1 was trained
    (its steps, seed, ...) rather than the preset's defaults."""
    if previous is None:
        return cfg
    field = spec.train_field(spec.previous_stage(stage))
    return dataclasses.replace(cfg, **{field: getattr(read_checkpoint_config(previous)[0], field)})


def _previous_checkpoint(job: TrainJob, spec: MethodSpec, agent: int | None) -> Path | None:
    """The latest checkpoint of the stage before `job.stage` (None for a method's first stage)."""
    previous = spec.previous_stage(job.stage)
    if previous is None:
        return None
    run_dir = stage_run_dir(job.contextualizer_run or job.out, spec, previous, agent)
    ckpt = latest_checkpoint(run_dir)
    if ckpt is None:
        raise TrainError(f"no {previous} checkpoint under {run_dir}; train the {previous} stage first")
    return ckpt


def _check_same_data(ckpt: Path | None, data: TrainingData, dataset: Path | None, remedy: str) -> None:
    """Refuse to build on a checkpoint (resumed run, previous stage) trained on another dataset."""
    if ckpt is None:
        return
    trained_on = checkpoint_entry(ckpt, DATASET_FINGERPRINT)
    given = data.provenance.get(DATASET_FINGERPRINT)
    if trained_on is not None and given is not None and trained_on != given:
        raise TrainError(f"{ckpt} was trained on dataset {trained_on}, but --dataset {dataset} is {given} "
                         f"(other demos): {remedy}")


def _with_validation(stage: Stage, job: TrainJob, spec: MethodSpec, cfg: ExperimentConfig, data: TrainingData) -> Stage:
    """Attach the validation loss (+ open-loop error for the deployed policy) when the run asks for it."""
    train_cfg = spec.train_config(cfg, job.stage)
    if not train_cfg.eval_every:
        return stage
    episodes = data.train if hasattr(data.train, "episodes") else None  # synthetic data has no episodes
    validation = ValidationData(val=data.val, train=episodes, batch_size=min(32, train_cfg.batch_size))
    dims = cfg.dims if job.stage == spec.policy_stage else None
    return dataclasses.replace(stage, evaluate=make_evaluator(validation, stage.loss_kwargs, dims))


def seed_initialization(seed: int, agent: int | None) -> None:
    """Seed torch before the model is built, so that a training's initial weights (and with them the
    whole run) follow from its seed; each agent of a team starts from its own draw."""
    entropy = [seed] if agent is None else [seed, agent]
    torch.manual_seed(int(np.random.SeedSequence(entropy).generate_state(1)[0]))


def train_one(job: TrainJob, spec: MethodSpec, cfg: ExperimentConfig, agent: int | None, acc: Accelerator) -> dict:
    """Train `job.stage` of one agent (or the joint policy); returns the run summary (also summary.json)."""
    data = open_training_data(job.dataset, spec.data_view, agent, cfg.dims, job.synthetic_samples, spec.dataset_keys,
                              spec.train_config(cfg, job.stage).cache_images)
    run_dir = stage_run_dir(job.out, spec, job.stage, agent)
    _check_resume(job, spec, run_dir, cfg, data)
    previous = _previous_checkpoint(job, spec, agent)
    _check_same_data(previous, data, job.dataset, "train that stage again on this dataset")
    _check_previous_image_size(previous, cfg)
    cfg = _with_previous_stage_as_trained(cfg, spec, job.stage, previous)
    seed_initialization(spec.train_config(cfg, job.stage).seed, agent)
    stage = build_stage(job.stage, cfg, data.normalizer, previous)
    stage = dataclasses.replace(stage, extra_config={**stage.extra_config, **data.provenance})
    data = data.map(lambda ds: spec.prepare_data(job.stage, ds, stage.model, run_dir))
    stage = _with_validation(stage, job, spec, cfg, data)
    summary = {"agent": "joint" if agent is None else agent, "method": cfg.method, "stage": job.stage,
               **train(stage, data.train, run_dir, cfg, job.resume, acc)}
    if acc.is_main_process:
        atomic_write(run_dir / "summary.json", json.dumps(summary, indent=2))
    return summary


def run_training(job: TrainJob, accelerator: Accelerator | None = None) -> list[dict]:
    """Train `job.stage` for every asked agent (or the joint policy); one summary per run."""
    spec = get_method(job.method)
    if job.stage not in spec.stages:
        raise TrainError(f"method {spec.name!r} has no {job.stage} stage; it trains only {' and '.join(spec.stages)}")
    check_output_folder(job.out, "--out")
    if job.preset not in PRESETS:
        raise TrainError(f"preset {job.preset!r}: choose one of {', '.join(PRESETS)}")
    stored = None  # the dataset's image side
    if job.synthetic:
        num_agents, object_pose_dim = job.synthetic_agents, 0
        job = dataclasses.replace(job, dataset=None)
    elif job.dataset is None:
        raise TrainError("give --dataset <folder from `clsdp data build`> or --synthetic")
    elif not Path(job.dataset).is_dir():
        raise TrainError(f"--dataset {job.dataset}: no such folder (build one with `clsdp data build`)")
    else:
        stored = DatasetStore.open(job.dataset).meta.image_size
        dims = dataclasses.replace(PRESETS[job.preset]().dims, image_size=stored)
        first = open_training_data(job.dataset, DataView.OWN, 0, dims).train
        num_agents, object_pose_dim = dataset_num_agents(first), dataset_object_pose_dim(first)
    agents = _agents(job, spec, num_agents)
    cfg = experiment_config(job, spec, num_agents, object_pose_dim, image_size_to_train(job, spec, agents[0], stored))
    _check_image_size(job, cfg, stored)
    acc = accelerator or make_accelerator()
    with ExitStack() as held:
        if acc.is_main_process:  # one writer per stage folder; a DDP job's processes are that one writer
            for agent in agents:
                held.enter_context(writing(stage_run_dir(job.out, spec, job.stage, agent)))
        _clear_or_refuse_used_folders(job, spec, agents, acc)
        return [train_one(job, spec, cfg, agent, acc) for agent in agents]


def _clear_or_refuse_used_folders(job: TrainJob, spec: MethodSpec, agents: list[int | None], acc: Accelerator) -> None:
    """Without --resume, a stage folder that holds a run (checkpoints or logged steps) is deleted with
    --overwrite and refused otherwise, for every agent before any trains: a new run must not mix its
    checkpoints and metrics with an old one's."""
    if job.resume and job.overwrite:
        raise TrainError("--resume continues the run and --overwrite deletes it: give one")
    if job.resume:
        return
    used = [d for d in (stage_run_dir(job.out, spec, job.stage, a) for a in agents)
            if latest_checkpoint(d) is not None or (d / METRICS_FILE).is_file()]
    if used and not job.overwrite:
        raise TrainError(f"{used[0]} holds a run: --resume to continue it, or --overwrite to delete it and train again")
    if used and acc.is_main_process:
        for run_dir in used:
            shutil.rmtree(run_dir)
    acc.wait_for_everyone()
