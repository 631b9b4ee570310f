"""`clsdp benchmark`: the resumable benchmark of every task x method (the paper's Table II / III).

A committed config (`benchmarks/<name>.json`, read by `config.py` into `BenchmarkConfig` with one
`TaskRecipe` per task) says what to run; `steps.py` turns it into steps (per task: demos -> depth,
only when a method trains on geometry -> dataset -> each method's training stages -> evaluation;
then the report), `checks.py` says whether each one's output is complete, and `plan.py` which are
still needed; `runner.py` runs the steps still to do as `clsdp` subprocesses, per-agent trainings side by
side, and appends every start and end to the timeline (`timeline.py`; each run's machine from
`machine.py`); `cost.py` estimates each
step's hours from a calibrated per-step model, and `summary.py` prints the plan (`--plan`).
`--executor ray` runs the same steps as Ray tasks on a cluster instead (docs/cluster.md): `dag.py`
makes the task graph with each task's resources, `ray_runner.py` (the only module that imports
Ray) submits it, each task doing its step with the runner's `execute_step`, and `eval_parts.py`
splits an evaluation into parts and merges their results files.

    from clsdp.benchmark import BenchmarkPaths, load_config, make_plan, run_benchmark
    config = load_config("cpu")
    plan = make_plan(config, BenchmarkPaths.of(config))
"""

from clsdp.benchmark.config import BenchmarkConfig, BenchmarkConfigError, StageRecipe, TaskRecipe, load_config
from clsdp.benchmark.plan import Plan, Status, make_plan
from clsdp.benchmark.runner import BenchmarkError, run_benchmark
from clsdp.benchmark.steps import BenchmarkPaths, Step

__all__ = [
    "BenchmarkConfig", "BenchmarkConfigError", "BenchmarkError", "BenchmarkPaths", "Plan", "StageRecipe", "Status",
    "Step", "TaskRecipe", "load_config", "make_plan", "run_benchmark",
]
