"""Renders a `Report` as markdown: header, Table II (ours and RoboFactory's checks), Table III, the
paired section, progress, attention and sources.

A deterministic function of the report and the command line it quotes, so re-running `clsdp report`
reproduces a committed `<out>.md` byte for byte. Reads and writes nothing (`make.py` writes the file).
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence

from clsdp.envs.registry import TASK_SPECS
from clsdp.evaluation.metrics import HandOver
from clsdp.evaluation.report.cells import Cell
from clsdp.evaluation.report.model import (
    AGENT_GROUPS,
    REFERENCE_METHOD,
    SIGNIFICANCE,
    AttentionRow,
    MethodRow,
    PairedCell,
    Report,
)
from clsdp.methods import METHODS

MISSING = "–"


def _range(values: Iterable[int]) -> str:
    values = sorted(set(values))
    return f"{values[0]}" if len(values) == 1 else f"{values[0]}–{values[-1]}"


def _episodes_line(report: Report) -> str:
    per_file = _range(len(r.episodes) for _, r in report.results)
    trainings = [len(c.trainings) or 1 for row in report.table_ii for c in row.cells.values()]
    if max(trainings, default=1) == 1:
        return f"- Episodes per cell: {per_file}."
    return f"- Episodes per training: {per_file}; trainings per cell: {_range(trainings)}."


def _header(report: Report, command: str) -> list[str]:
    results = [r for _, r in report.results]
    seed_sets = {tuple(sorted(e.seed for e in r.episodes)) for r in results}
    seeds = _range(e.seed for r in results for e in r.episodes)
    encoders = sorted({r.encoder for r in results})
    lines = [
        "# CLS-DP evaluation report",
        "",
        f"Produced by `{command}` from {len(results)} results files (listed under Sources).",
        "",
        f"- Success metric: `{report.key}` (RoboFactory reports `success_once`), "
        "as `success% [Wilson 95% interval]`.",
        _episodes_line(report),
        f"- Seeds: {seeds}" + ("" if len(seed_sets) == 1 else " (the seed sets differ between cells)") + "."
        + (" Validation seeds (recipe choices), not the evaluation seeds." if results[0].seed_split == "val" else ""),
        f"- Instruction split: {', '.join(sorted({r.instruction_split for r in results}))}.",
        f"- Preset: {', '.join(sorted({r.preset for r in results}))}.",
        f"- Encoders: {', '.join(f'`{e}`' for e in encoders)}.",
    ]
    # Methods without a contextualizer prior (w/o CLS, DP, LargeDP) have no prior encoder to compare.
    not_siglip = [e for e in encoders if "siglip" not in e.lower() and not e.startswith(("none", "no prior"))]
    if not_siglip:
        lines += ["", f"> **Not comparable to the paper:** these results use "
                      f"{', '.join(f'`{e}`' for e in not_siglip)}, not the paper's SigLIP encoders "
                      "(e.g. the cpu preset's offline encoders)."]
    return lines


def _table_ii(rows: Sequence[MethodRow], title: str = "## Table II: success rate per task (%)",
              note: str = "") -> list[str]:
    header = ["method"]
    for num_agents, tasks in AGENT_GROUPS.items():
        header += [f"{num_agents} agents: {tasks[0]}", *tasks[1:]]
    if any(c.trainings for row in rows for c in row.cells.values()):
        note = " ".join(filter(None, [note, TRAININGS_NOTE]))
    lines = [title, "", *([note, ""] if note else []),
             "| " + " | ".join([*header, "Total"]) + " |", "|" + "---|" * (len(header) + 1)]
    for row in rows:
        cells = [_cell(c) if (c := row.cells.get(t)) else MISSING for t in TASK_SPECS]
        total = f"{row.total:.1f}"
        if len(row.cells) < len(TASK_SPECS):
            total += f" ({len(row.cells)}/{len(TASK_SPECS)} tasks)"
        lines.append("| " + " | ".join([row.label, *cells, total]) + " |")
    return lines


TRAININGS_NOTE = ("A cell of several trainings (training seeds) pools their episodes: its % is their mean, its "
                  "interval the Wilson 95 % interval of the pooled episodes, and each training's % follows in "
                  "brackets by training seed.")


def _cell(c: Cell) -> str:
    text = f"{c.percent:.1f} [{c.low:.1f}, {c.high:.1f}]"
    if not c.trainings:
        return text
    return text + " (" + " / ".join(f"{t.percent:.0f}" for t in c.trainings) + ")"


def _table_iii(report: Report) -> list[str]:
    header = ["method"]
    for num_agents in AGENT_GROUPS:
        header += [f"{num_agents} agents: success %", "params (M)", "% / M params"]
    lines = ["## Table III: parameter efficiency", "",
             "Mean success % over the group's tasks, deployment parameters of the team in millions (every "
             "parameter the team runs, frozen pretrained encoders included; the paper's figures leave them "
             "out, see docs/parameters.md), and their ratio. A \"+K\" row also counts the training-only "
             "parameters (CLS-DP's kinematics encoder and decoder).", "",
             "| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    for row in report.table_iii:
        cells = [row.table_label]
        for num_agents in AGENT_GROUPS:
            g = row.groups.get(num_agents)
            if g is None:
                cells += [MISSING] * 3
                continue
            partial = "" if len(g.tasks) == g.tasks_in_group else f" ({len(g.tasks)}/{g.tasks_in_group} tasks)"
            cells += [f"{g.success:.1f}{partial}", f"{g.parameters / 1e6:.2f}", f"{g.efficiency:.3f}"]
        lines.append("| " + " | ".join(cells) + " |")
    return lines


def _progress(report: Report) -> list[str]:
    lines = ["## Progress: how far the policies got", "",
             "Per task and method, each condition the task reports (its success, RoboFactory's original "
             "check and the sub-conditions): episodes in which it held at some step, the median first step at "
             "which it held, and the episodes in which it held from the first step (met at reset, not by the "
             "policy).", "",
             "| task | method | condition | episodes | median first step | from step 1 |", "|---|---|---|---|---|---|"]
    for task, label, conditions in report.progress:
        for c in conditions:
            lines.append(f"| {task} | {label} | {c.name} | {c.reached}/{c.episodes} | {c.median_first_step:.0f} | "
                         f"{c.from_first_step} |")
    return lines


HANDOVER_COLUMNS = "hand-over | placed | early | after (median delay) | never"
HANDOVER_EXPLAINED = ("each pair of cubes placed in turn: episodes in which the lower cube was placed; the upper "
                      "cube came over the goal before that (early: the waiting arm moved in too soon), after it "
                      "(median steps from placed to over the goal), or never though the lower cube was placed "
                      "(the waiting arm stayed).")


def handover_cells(h: HandOver, missing: str = "-") -> str:
    """One hand-over as the cells of HANDOVER_COLUMNS (`missing`: the delay where no episode came after)."""
    delay = missing if h.median_delay is None else f"{h.median_delay:.0f}"
    return f"{h.below} -> {h.above} | {h.placed}/{h.episodes} | {h.early} | {h.after} ({delay}) | {h.never}"


def _handovers(report: Report) -> list[str]:
    lines = ["## Hand-overs: when the next arm comes", "",
             f"Per turn-taking task (the stacking ones) and method, {HANDOVER_EXPLAINED}", "",
             f"| task | method | {HANDOVER_COLUMNS} |", "|---|---|---|---|---|---|---|"]
    for task, label, found in report.handovers:
        lines += [f"| {task} | {label} | {handover_cells(h)} |" for h in found]
    return lines


def _incomplete(report: Report) -> list[str]:
    lines = ["## Cells without full provenance", "",
             f"{len(report.incomplete)} of {len(report.results)} results files lack records a table cell needs "
             "(docs/results/README.md: the code's commit, the `clsdp eval` command, the dataset fingerprint, the "
             "trained config, the trained task and the training seed); they were made before the rule and are "
             "taken here only because the report was asked to (`--allow-incomplete`).", "",
             "| file | missing |", "|---|---|"]
    lines += [f"| `{path}` | {', '.join(missing)} |" for path, missing in report.incomplete]
    return lines


def _sources(report: Report) -> list[str]:
    lines = ["## Sources", "", "| file | task | method | episodes | split | preset | encoder | commit | checkpoint |",
             "|---|---|---|---|---|---|---|---|---|"]
    for path, r in report.results:
        lines.append(f"| `{path}` | {r.task} | {r.method} | {len(r.episodes)} | {r.instruction_split} | "
                     f"{r.preset} | `{r.encoder}` | `{r.commit}` | `{r.checkpoint}` |")
    return lines


def _paired_section(cells: Sequence[PairedCell]) -> list[str]:
    reference = METHODS[REFERENCE_METHOD].label
    pairs = f"{len(cells)} pair{'' if len(cells) == 1 else 's'}"
    pooled = any(c.trainings > 1 for c in cells)
    trainings = ("Where both cells have several trainings, each training is paired with the other method's of the "
                 "same training seed and the seeds only one solved are summed over those pairs (the test then counts "
                 "the trainings' episodes as independent pairs); `trainings` says how many were paired."
                 if pooled else "One training per cell: a difference says which trained team did better on these "
                 "seeds, not that one method is better than the other across trainings.")
    lines = [f"## {reference} against each method, seed by seed", "",
             f"Per task, the evaluation seeds that only {reference}'s team solved and those only the other "
             "method's solved (the report's success metric), the exact McNemar test's two-sided p-value on "
             f"them, and that p adjusted by Holm's method over the {pairs}: ahead or behind where the "
             f"adjusted p < {SIGNIFICANCE} (a family-wise error of at most {SIGNIFICANCE} over all the pairs). "
             f"{trainings}", "",
             f"| task | method | {reference} % | method % | only {reference} | only method | p | p (Holm) | "
             f"{reference} is |" + (" trainings |" if pooled else ""),
             "|---|---|---|---|---|---|---|---|---|" + ("---|" if pooled else "")]
    for c in cells:
        lines.append(f"| {c.task} | {c.label} | {c.reference.percent:.1f} | {c.other.percent:.1f} | "
                     f"{c.outcome.only_first} | {c.outcome.only_second} | {c.outcome.p_value:.2g} | "
                     f"{c.p_holm:.2g} | {c.verdict} |" + (f" {c.trainings} |" if pooled else ""))
    lines += ["", f"Over {pairs}, with Holm's correction: {_verdict_counts([c.verdict for c in cells])}. "
                  f"Per pair at p < {SIGNIFICANCE}, uncorrected: "
                  f"{_verdict_counts([c.verdict_uncorrected for c in cells])}."]
    return lines


def _verdict_counts(verdicts: list[str]) -> str:
    return (f"ahead in {verdicts.count('ahead')}, behind in {verdicts.count('behind')}, no significant difference "
            f"in {verdicts.count('no significant difference')}")


def render_markdown(report: Report, command: str) -> str:
    """The report as markdown: header, Table II (ours, RoboFactory's), Table III, the paired section,
    progress, sources."""
    parts = [_header(report, command), _table_ii(report.table_ii)]
    if report.table_ii_original:
        parts.append(_table_ii(report.table_ii_original, "## Table II, RoboFactory's original success checks (%)",
                               "The paper's numbers use these checks; ours above are stricter (docs/tasks.md)."))
    parts.append(_table_iii(report))
    if report.paired:
        parts.append(_paired_section(report.paired))
    if report.progress:
        parts.append(_progress(report))
    if report.handovers:
        parts.append(_handovers(report))
    if report.attention:
        parts.append(_attention(report.attention))
    if report.incomplete:
        parts.append(_incomplete(report))
    parts.append(_sources(report))
    return "\n\n".join("\n".join(p) for p in parts) + "\n"


def _attention(rows: Sequence[AttentionRow]) -> list[str]:
    lines = ["## Text vs image attention of the contextualizer prior",
             "",
             "Mass of the prior's fused query on the instruction's tokens and on the image's tokens (they sum to 1), "
             "averaged over agents, fusion layers, heads, evaluation-seed frames at reset and held-out phrasings "
             "(`clsdp analyze attention`). Two readings of Δ = text - image: per modality (the masses), and per "
             "token (the mean weight of one instruction token minus that of one image token).",
             "",
             "| task | method | text | image | Δ per modality | Δ per token | frames x phrasings | file |",
             "|---|---|---|---|---|---|---|---|"]
    lines += [f"| {r.task} | {r.method_label} | {r.text_mass:.3f} | {r.image_mass:.3f} | {r.delta:+.3f} | "
              f"{r.delta_per_token:+.4f} | {r.seeds} x {r.instructions} | `{r.file}` |" for r in rows]
    return lines
