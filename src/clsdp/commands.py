"""`clsdp quickstart` and `clsdp info`: thin tyro layers over `clsdp.quickstart` and `clsdp.info`."""

from __future__ import annotations

import json

import tyro


def quickstart_command(argv: list[str]) -> None:
    """The whole slice at a tiny preset: demos, data, training, evaluation, report."""
    from clsdp.envs.registry import task_spec
    from clsdp.quickstart import QuickstartArgs, quickstart, summary_lines

    args = tyro.cli(QuickstartArgs, args=argv, prog="clsdp quickstart")
    print(f"clsdp quickstart: {task_spec(args.task).name} demos -> dataset -> training -> evaluation -> report "
          f"under {args.out}, then the shipped team (about 10 min on 2 cores)")
    try:
        outputs = quickstart(args)
    except (ValueError, FileNotFoundError) as error:  # e.g. a re-run at another --image-size on the same --out
        raise SystemExit(f"clsdp quickstart: error: {error}") from None
    print("\n".join(summary_lines(outputs, args)))


def info_command(argv: list[str]) -> None:
    """Parameter counts per module of every method's models for each preset."""
    from clsdp.info import InfoArgs, info_lines, info_report

    args = tyro.cli(InfoArgs, args=argv, prog="clsdp info")
    report = info_report(args)
    if args.json:
        print(json.dumps(report, indent=2))
        return
    print("\n".join(info_lines(report, args.num_agents)))
