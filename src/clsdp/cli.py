"""The single `clsdp` entry point: one table from command to the function that runs it.

Every command is a function `name_command(argv)` in its package's `commands.py`, a thin tyro
layer over library functions; the module is imported only when its command runs, so that
`clsdp --help` stays fast (ManiSkill and torch take seconds to import).

    clsdp                      # list the commands and the registered tasks
    clsdp <command> --help     # options of one command
"""

from __future__ import annotations

import errno
import importlib
import signal
import sys
from types import FrameType
from typing import NamedTuple


class Command(NamedTuple):
    target: str
    """`module:function`; the function takes the remaining argv."""
    summary: str


COMMANDS: dict[str, Command] = {
    "quickstart": Command("clsdp.commands:quickstart_command",
                          "The whole slice at a tiny preset: demos, data, training, evaluation, report."),
    "tasks": Command("clsdp.envs.commands:tasks_command", "List the registered RoboFactory tasks."),
    "rollout": Command("clsdp.envs.commands:rollout_command", "Run a short rollout; write a video and every agent's camera."),
    "render-compare": Command("clsdp.envs.commands:render_compare_command",
                              "Picture of one scene with stock vs fast Panda meshes."),
    "demos": Command("clsdp.experts.commands:demos_command", "Generate expert demos (ManiSkill h5 + json)."),
    "demos report": Command("clsdp.experts.commands:report_command", "Success rate and duration of every task's expert."),
    "demos depth": Command("clsdp.experts.commands:depth_command",
                           "Add depth to demo files by replaying their recorded env states (no re-planning)."),
    "data build": Command("clsdp.data.commands:build_command",
                          "Build the zarr training dataset from ManiSkill demo files (h5 + json)."),
    "data cloud-preview": Command("clsdp.data.commands:cloud_preview_command",
                                  "PNG of one agent's stored point cloud projected over its camera image."),
    "train": Command("clsdp.training.commands:train_command",
                     "Train a method's stage per agent (CLS-DP: contextualizer, then action-expert) or its joint policy."),
    "export": Command("clsdp.runs.commands:export_command",
                      "Copy a trained run's deployed policies (config + EMA weights) to ship them."),
    "eval": Command("clsdp.evaluation.commands:eval_command",
                    "Evaluate a trained team on the fixed evaluation seeds (JSON + videos)."),
    "report": Command("clsdp.evaluation.commands:report_command",
                      "Table II / III (markdown, JSON, plot) from evaluation results files."),
    "report seeds": Command("clsdp.evaluation.commands:seed_study_command",
                            "Success over several trainings per (task, method): runs, mean, sd, pairs of methods."),
    "report compare": Command("clsdp.evaluation.commands:comparison_command",
                              "Results files of one task side by side, analyses included: success, conditions, pairs."),
    "report robustness": Command("clsdp.evaluation.commands:robustness_command",
                                 "Success against the size of one agent's fault (eval --perturb), per method."),
    "diagnose open-loop": Command("clsdp.diagnostics.commands:open_loop_command",
                                  "Open-loop action error of a trained run on its demos."),
    "diagnose curves": Command("clsdp.diagnostics.commands:curves_command",
                               "Learning curves (open-loop error against training steps) from metrics.jsonl."),
    "analyze attribution": Command("clsdp.analysis.commands:attribution_command",
                                   "Integrated Gradients maps of the action chunk over an agent's camera."),
    "analyze attention": Command("clsdp.analysis.commands:attention_command",
                                 "Text-vs-image attention mass of the contextualizer prior."),
    "analyze trace": Command("clsdp.analysis.commands:trace_command",
                             "One evaluation episode step by step: TCPs, grippers, joints, objects, conditions."),
    "analyze latent-probe": Command("clsdp.analysis.commands:latent_probe_command",
                                    "Linear probes from an agent's own qpos and its latent z to the other agents' state."),
    "bench env": Command("clsdp.speed.commands:env_command",
                         "Median ms per env step: fast vs stock Panda meshes, all head cameras vs the agents'."),
    "bench rollout": Command("clsdp.speed.commands:rollout_command",
                             "Evaluation ms per step, cameras rendered at every step vs at the steps a policy reads."),
    "bench train": Command("clsdp.speed.commands:train_command",
                           "Stage-2 training samples/s and one agent's ms per chunk (DDPM-K, DDIM)."),
    "bench step": Command("clsdp.speed.commands:step_command",
                          "The real training step on a real store by phase, against a baseline commit side by side."),
    "bench latency": Command("clsdp.speed.commands:latency_command",
                             "Per-agent ms per action chunk, CLS-DP vs centralized DP, N = 2..8."),
    "bench demos": Command("clsdp.speed.commands:demos_command",
                           "Expert demos per minute (rendered and recorded) per worker count, with or without the global camera."),
    "bench step-costs": Command("clsdp.speed.commands:step_costs_command",
                                "Each method's training step over its baseline's, side by side (benchmarks/step_costs.json)."),
    "bench ddp": Command("clsdp.speed.commands:ddp_command",
                         "A lone training's step: one process of W threads vs W DDP processes of one thread."),
    "bench data": Command("clsdp.speed.commands:data_command",
                          "Training batches from a real store, images lazy vs in RAM, side by side."),
    "benchmark": Command("clsdp.benchmark.commands:benchmark_command",
                         "The resumable six-task benchmark (demos, data, training, evaluation, report); --plan shows it."),
    "info": Command("clsdp.commands:info_command", "Parameter counts per module of every method for each preset."),
}
"""Command words -> the function that runs it. A two-word name is a sub-command of a group."""


def _print_overview(group: str | None = None) -> None:
    from clsdp.envs.registry import TASK_SPECS

    names = [n for n in COMMANDS if group is None or n == group or n.startswith(group + " ")]
    print(f"usage: clsdp {group or '<command>'} [options]\n\ncommands:")
    for name in names:
        print(f"  {name:<20} {COMMANDS[name].summary}")
    if group is None:
        print("\ntasks:")
        for spec in TASK_SPECS.values():
            print(f"  {spec.env_id:<26} {spec.num_agents} agents, {spec.max_episode_steps} steps")


def resolve(argv: list[str]) -> tuple[str | None, list[str]]:
    """(command name, its argv): the longest command name that the first words of `argv` spell."""
    for words in (2, 1):
        name = " ".join(argv[:words])
        if len(argv) >= words and name in COMMANDS:
            return name, argv[words:]
    return None, argv


def disk_full(error: BaseException) -> bool:
    """True for the errors a full disk raises through the writers we use: an OSError with ENOSPC,
    safetensors' SafetensorError and torch.save's RuntimeError, which carry the OS error in their text."""
    if isinstance(error, OSError):
        return error.errno == errno.ENOSPC
    text = str(error)
    return (type(error).__name__ == "SafetensorError" and ("No space left" in text or "StorageFull" in text)) or (
        isinstance(error, RuntimeError) and "PytorchStreamWriter failed writing file" in text)


def _interrupt(signum: int, frame: FrameType | None) -> None:
    raise KeyboardInterrupt


def main(argv: list[str] | None = None) -> None:
    """Dispatch `clsdp <command> ...` to the command's function."""
    argv = sys.argv[1:] if argv is None else list(argv)
    if not argv or argv[0] in ("-h", "--help"):
        _print_overview()
        return
    name, rest = resolve(argv)
    if name is None:
        groups = {n.split()[0] for n in COMMANDS if " " in n}
        if argv[0] in groups:
            _print_overview(argv[0])
            if len(argv) > 1 and argv[1] not in ("-h", "--help"):
                sys.exit(f"clsdp {argv[0]}: unknown sub-command {argv[1]!r}")
            return
        sys.exit(f"clsdp: unknown command {argv[0]!r}; choose one of: {', '.join(dict.fromkeys(n.split()[0] for n in COMMANDS))}")
    from clsdp.atomic import OutputPathError
    from clsdp.envs.registry import UnknownTaskError

    module, function = COMMANDS[name].target.split(":")
    # SIGTERM ends a command as Ctrl-C does: its own handler says how to resume, and nothing is half-written.
    previous = signal.signal(signal.SIGTERM, _interrupt)
    try:
        getattr(importlib.import_module(module), function)(rest)
    except KeyboardInterrupt:
        sys.exit(f"clsdp {name}: interrupted")
    except (UnknownTaskError, OutputPathError) as error:  # a --task naming no task, an --out below a file
        sys.exit(f"clsdp {name}: error: {error}")
    except Exception as error:
        if not disk_full(error):
            raise
        where = f" writing {error.filename}" if getattr(error, "filename", None) else ""
        sys.exit(f"clsdp {name}: error: no space left on device{where}; nothing half-written was kept: free space "
                 "and run it again (`clsdp train` with --resume; evaluation and the benchmark resume by themselves)")
    finally:
        signal.signal(signal.SIGTERM, previous)


if __name__ == "__main__":
    main()
