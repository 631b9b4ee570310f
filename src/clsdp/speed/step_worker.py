"""One side of `clsdp bench step`: a training stage built as `clsdp train` builds it, stepped on request.

Run as a script (`python -P step_worker.py SPEC_JSON`) with PYTHONPATH naming the `src/` folder of
the checkout to time, so that the same worker times today's package or a baseline commit's. It
uses only names that both have (`clsdp.training.train`, `.loop`, `.ema`, the method registry), and
it builds the stage through them: the real dataset, the method's `prepare_data` (CLS-DP's prior
cache, timed), the loop's accelerator, optimizer, LR schedule and EMA.

Protocol: after building it prints one `READY <json>` line; then each stdin line `<n>` runs n
optimizer steps and answers `BLOCK <json>` with every step's seconds by phase; an empty line ends
it. Everything else it prints (progress bars, warnings) goes to stderr.
"""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path
from typing import Any

PHASES = ("data", "forward", "backward", "optimizer", "ema")
"""A step's phases: the next batch; the loss; its gradients; clipping, Adam and the LR schedule; the EMA."""


def _optimizer(loop: Any, model: Any, cfg: Any) -> Any:
    """The loop's optimizer (`make_optimizer`); checkouts from before it built Adam inline, as here."""
    import torch

    if hasattr(loop, "make_optimizer"):
        return loop.make_optimizer(model, cfg)
    return torch.optim.Adam([p for p in model.parameters() if p.requires_grad], lr=cfg.lr)


def build(spec_args: dict[str, Any]) -> tuple[Any, dict[str, Any]]:
    """The stepping closure and what was built: `clsdp train`'s construction of one stage of one agent."""
    import torch

    torch.set_num_threads(spec_args["threads"])
    import clsdp
    from clsdp.config import PRESETS
    from clsdp.methods import get_method
    from clsdp.methods.spec import DataView
    from clsdp.training import loop
    from clsdp.training.data import dataset_num_agents, dataset_object_pose_dim, open_training_data
    from clsdp.training.ema import EMA
    from clsdp.training.train import TrainJob, experiment_config, seed_initialization

    dataset = Path(spec_args["dataset"])
    spec = get_method(spec_args["method"])
    job = TrainJob(stage=spec_args["stage"], method=spec.name, dataset=dataset, preset=spec_args["preset"],
                   override=tuple(spec_args["override"]))
    first = open_training_data(dataset, DataView.OWN, 0, PRESETS[job.preset]().dims).train
    cfg = experiment_config(job, spec, dataset_num_agents(first), dataset_object_pose_dim(first))
    train_cfg = spec.train_config(cfg, job.stage)
    agent = None if spec.centralized else spec_args["agent"]
    start = time.perf_counter()
    data = open_training_data(dataset, spec.data_view, agent, cfg.dims, 0, spec.dataset_keys, train_cfg.cache_images)
    open_s = time.perf_counter() - start
    seed_initialization(train_cfg.seed, agent)
    stage_model = spec.build(job.stage, cfg, data.normalizer)  # a later stage on an untrained earlier one
    model, stage_kwargs = stage_model.model, stage_model.loss_kwargs
    start = time.perf_counter()
    train_set = spec.prepare_data(job.stage, data.train, model, None)
    prepare_s = time.perf_counter() - start
    acc = loop.make_accelerator()
    model = model.to(acc.device)
    opt = _optimizer(loop, model, train_cfg)
    total = loop.total_steps(train_cfg, len(train_set), acc.num_processes)
    sched = torch.optim.lr_scheduler.LambdaLR(opt, lambda s: loop.lr_factor(s, train_cfg.warmup_steps, total))
    ema = EMA(model, train_cfg.ema)
    torch.manual_seed(train_cfg.seed * 1000 + acc.process_index)
    ddp_model, opt = acc.prepare(model, opt)
    ddp_model.train()
    batches = loop._batches(train_set, train_cfg, acc, 0)
    step = 0

    def run(n: int) -> dict[str, list[float]]:
        nonlocal step
        times: dict[str, list[float]] = {phase: [] for phase in PHASES}
        for _ in range(n):
            t0 = time.perf_counter()
            batch = next(batches)
            t1 = time.perf_counter()
            loss, _ = ddp_model(batch, **stage_kwargs(step, total))
            t2 = time.perf_counter()
            acc.backward(loss)
            t3 = time.perf_counter()
            acc.clip_grad_norm_(ddp_model.parameters(), train_cfg.grad_clip_norm)
            opt.step()
            sched.step()
            opt.zero_grad(set_to_none=True)
            t4 = time.perf_counter()
            step += 1
            ema.update(model, step)
            t5 = time.perf_counter()
            for phase, seconds in zip(PHASES, (t1 - t0, t2 - t1, t3 - t2, t4 - t3, t5 - t4), strict=True):
                times[phase].append(seconds)
        return times

    built = {"package": str(Path(clsdp.__file__).resolve().parent), "batch_size": train_cfg.batch_size,
             "train_samples": len(train_set), "open_data_s": open_s, "prepare_data_s": prepare_s,
             "image_size": cfg.dims.image_size, "threads": torch.get_num_threads()}
    return run, built


def main() -> None:
    spec_args = json.loads(sys.argv[1])
    stdout, sys.stdout = sys.stdout, sys.stderr  # the protocol owns stdout
    run, built = build(spec_args)
    print("READY " + json.dumps(built), file=stdout, flush=True)
    for line in sys.stdin:
        if not line.strip():
            break
        print("BLOCK " + json.dumps(run(int(line))), file=stdout, flush=True)


if __name__ == "__main__":
    main()
