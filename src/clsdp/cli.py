"""The single `clsdp` entry point.

Each sub-command group lives in its own module and is imported only when used, so that
`clsdp --help` stays fast (ManiSkill and torch take seconds to import). A group module exposes
`run(argv: list[str]) -> None`, usually a thin tyro layer over library functions.

    clsdp                      # list the commands and the registered tasks
    clsdp <command> --help     # options of one command
"""

from __future__ import annotations

import importlib
import sys

COMMANDS: dict[str, tuple[str, str]] = {
    "quickstart": ("clsdp.quickstart", "The whole slice at a tiny preset: demos, data, training, evaluation, report."),
    "tasks": ("clsdp.envs.commands", "List the registered RoboFactory tasks."),
    "rollout": ("clsdp.envs.rollout", "Run a short rollout; write a video and every agent's camera."),
    "render-compare": ("clsdp.envs.render_compare", "Picture of one scene with stock vs fast Panda meshes."),
    "data": ("clsdp.data.commands", "Build the zarr training dataset from ManiSkill demo files (h5 + json)."),
    "demos": ("clsdp.experts.commands", "Generate expert demos (ManiSkill h5 + json); `demos report` rates the experts."),
    "eval": ("clsdp.evaluation.commands", "Evaluate a trained team on the fixed evaluation seeds (JSON + videos)."),
    "bench": ("clsdp.bench", "Benchmarks: env stepping (fast vs stock render), training, inference."),
    "train": ("clsdp.training.cli", "Train CLS-DP stage 1 (contextualizer) or 2 (action-expert) per agent."),
    "diagnose": ("clsdp.diagnostics.commands", "Learning diagnostics: open-loop action error of a trained run on its demos."),
    "export": ("clsdp.training.export", "Copy a trained run's deployed policies (config + EMA weights) to ship them."),
    "info": ("clsdp.info", "Parameter counts per module of the CLS-DP models for each preset."),
    "report": ("clsdp.evaluation.report", "Table II / III (markdown, JSON, plot) from evaluation results files."),
}
"""Command name -> (module with a `run(argv)` function, one-line summary)."""


def _print_overview() -> None:
    from clsdp.envs.registry import TASK_SPECS

    print("usage: clsdp <command> [options]\n\ncommands:")
    for name, (_, summary) in COMMANDS.items():
        print(f"  {name:<12} {summary}")
    print("\ntasks:")
    for spec in TASK_SPECS.values():
        print(f"  {spec.env_id:<26} {spec.num_agents} agents, {spec.max_episode_steps} steps")


def main(argv: list[str] | None = None) -> None:
    """Dispatch `clsdp <command> ...` to the command's module."""
    argv = sys.argv[1:] if argv is None else list(argv)
    if not argv or argv[0] in ("-h", "--help"):
        _print_overview()
        return
    name, rest = argv[0], argv[1:]
    if name not in COMMANDS:
        sys.exit(f"clsdp: unknown command {name!r}; choose one of: {', '.join(COMMANDS)}")
    module = importlib.import_module(COMMANDS[name][0])
    module.run(rest)


if __name__ == "__main__":
    main()
