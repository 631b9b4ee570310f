"""`clsdp demos ...`: generate expert demonstrations, or `clsdp demos report` on the experts.

    clsdp demos --task LiftBarrier --num 50 --workers 2 --seed-start 0 --out demos
    clsdp demos report --seeds 100 --workers 2 --out docs/expert_report
"""

from __future__ import annotations

import json

import tyro

from clsdp.experts.demos import DemoConfig, generate_demos
from clsdp.experts.report import ReportConfig, expert_report, markdown_table


def run(argv: list[str]) -> None:
    if argv and argv[0] == "report":
        config = tyro.cli(ReportConfig, args=argv[1:], prog="clsdp demos report")
        print(markdown_table(expert_report(config), config))
        return
    config = tyro.cli(DemoConfig, args=argv, prog="clsdp demos")
    try:
        manifest = generate_demos(config)
    except (ValueError, RuntimeError, KeyError) as error:
        raise SystemExit(f"clsdp demos: error: {error}") from None
    print(json.dumps(manifest, indent=2))
