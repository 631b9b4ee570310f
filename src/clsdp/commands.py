"""`clsdp quickstart` and `clsdp info`: thin tyro layers over `clsdp.quickstart` and `clsdp.info`."""

from __future__ import annotations

import json

import tyro


def quickstart_command(argv: list[str]) -> None:
    """The whole slice at a tiny preset: demos, data, training, evaluation, report."""
    from clsdp.quickstart import QuickstartArgs, quickstart

    outputs = quickstart(tyro.cli(QuickstartArgs, args=argv, prog="clsdp quickstart"))
    print(outputs["report"].read_text())
    for name, path in outputs.items():
        print(f"{name:<10} {path}")
    print("(tiny preset: these success rates are not meaningful results; `pretrained_results` is the shipped team)")


def info_command(argv: list[str]) -> None:
    """Parameter counts per module of every method's models for each preset."""
    from clsdp.info import InfoArgs, info_lines, info_report

    args = tyro.cli(InfoArgs, args=argv, prog="clsdp info")
    report = info_report(args)
    if args.json:
        print(json.dumps(report, indent=2))
        return
    print("\n".join(info_lines(report, args.num_agents)))
