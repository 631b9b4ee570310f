"""`clsdp tasks`: list the registered tasks with their agents, cameras and episode length."""

from __future__ import annotations

from clsdp.envs.registry import TASK_SPECS


def run(argv: list[str]) -> None:
    """Print one line per task (cheap: does not start the simulator)."""
    if argv and argv[0] in ("-h", "--help"):
        print("usage: clsdp tasks\n\nList the six RoboFactory tasks.")
        return
    print(f"{'task':<22} {'gym id':<26} {'agents':>6} {'max steps':>9}")
    for spec in TASK_SPECS.values():
        print(f"{spec.name:<22} {spec.env_id:<26} {spec.num_agents:>6} {spec.max_episode_steps:>9}")
