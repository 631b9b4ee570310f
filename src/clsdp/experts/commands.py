"""`clsdp demos ...`: generate expert demonstrations, or `clsdp demos report` on the experts.

    clsdp demos --task LiftBarrier --num 50 --workers 2 --seed-start 0 --out demos
    clsdp demos report --seeds 100 --workers 2 --out docs/expert_report
"""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import tyro

from clsdp.envs.registry import TASK_SPECS
from clsdp.experts.demos import DemoConfig, generate_demos
from clsdp.experts.report import ReportConfig, expert_report, markdown_table


@dataclasses.dataclass
class DemosArgs:
    """Run the scripted expert on seeds seed-start, seed-start+1, ... and keep `num` successes."""

    task: str
    num: int = 10
    out: Path = Path("demos")
    seed_start: int = 0
    workers: int = 1
    camera_height: int = 240
    camera_width: int = 320
    render_profile: str = "fast"
    max_attempts: int | None = None


@dataclasses.dataclass
class ReportArgs:
    """Success rate, mean length and speed of every expert over seeds (state mode, not recorded)."""

    tasks: tuple[str, ...] = tuple(TASK_SPECS)
    seeds: int = 100
    seed_start: int = 0
    workers: int = 2
    out: Path = Path("docs/expert_report")


def run(argv: list[str]) -> None:
    if argv and argv[0] == "report":
        args = tyro.cli(ReportArgs, args=argv[1:], prog="clsdp demos report")
        config = ReportConfig(**dataclasses.asdict(args))
        print(markdown_table(expert_report(config), config))
        return
    args = tyro.cli(DemosArgs, args=argv, prog="clsdp demos")
    try:
        manifest = generate_demos(DemoConfig(**dataclasses.asdict(args)))
    except (ValueError, RuntimeError, KeyError) as error:
        raise SystemExit(f"clsdp demos: error: {error}") from None
    print(json.dumps(manifest, indent=2))
