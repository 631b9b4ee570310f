"""Renders a `Report` as a PNG: grouped bars of success % per task and method, Wilson 95% error bars.

Uses matplotlib's object API (no pyplot, so no global backend state) and leaves the PNG's
"Software" metadata out. Reads and writes nothing (`make.py` writes the file).
"""

from __future__ import annotations

import io

from clsdp.envs.registry import TASK_SPECS
from clsdp.evaluation.report.model import Report


def render_plot(report: Report) -> bytes:
    """PNG: grouped bars of success % per task and method, with Wilson 95% error bars."""
    from matplotlib.figure import Figure  # no pyplot: no global backend state

    tasks = [t for t in TASK_SPECS if any(t in row.cells for row in report.table_ii)]
    fig = Figure(figsize=(max(6.0, 1.6 * len(tasks) + 2), 4.0), layout="constrained")
    ax = fig.add_subplot()
    width = 0.8 / len(report.table_ii)
    for i, row in enumerate(report.table_ii):
        xs = [j + (i - (len(report.table_ii) - 1) / 2) * width for j, t in enumerate(tasks) if t in row.cells]
        cells = [row.cells[t] for t in tasks if t in row.cells]
        errors = [[c.percent - c.low for c in cells], [c.high - c.percent for c in cells]]
        ax.bar(xs, [c.percent for c in cells], width, yerr=errors, capsize=3, label=row.label)
    ax.set_xticks(range(len(tasks)), [f"{t}\n({TASK_SPECS[t].num_agents} agents)" for t in tasks], fontsize=8)
    ax.set_ylim(0, 105)
    ax.set_ylabel(f"{report.key} (%)")
    encoders = ", ".join(sorted({r.encoder for _, r in report.results}))
    ax.set_title(f"Success with Wilson 95% intervals; encoders: {encoders}", fontsize=8)
    ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.0, 1.0))
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=120, metadata={"Software": None})
    return buffer.getvalue()
