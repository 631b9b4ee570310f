"""The model of a `clsdp report`: Table II and III rows, the paired section's cells, the attention rows.

Frozen dataclasses that `build.py` fills from results files and the renderers (`markdown.py`,
`json_data.py`, `plot.py`) read; plus the constants both sides share (the tables' column groups,
the reference method, the significance level). Reads and writes nothing.
"""

from __future__ import annotations

from dataclasses import dataclass
from statistics import fmean

from clsdp.envs.registry import TASK_SPECS
from clsdp.evaluation.metrics import ConditionProgress, HandOver, PairedOutcome, SuccessKey
from clsdp.evaluation.report.cells import Cell
from clsdp.evaluation.results import EvalResults
from clsdp.methods import METHODS

AGENT_GROUPS: dict[int, tuple[str, ...]] = {
    n: tuple(s.name for s in TASK_SPECS.values() if s.num_agents == n)
    for n in dict.fromkeys(s.num_agents for s in TASK_SPECS.values())
}
"""Agent count -> its tasks, in TASK_SPECS order: the column groups of both tables."""
REFERENCE_METHOD = next(name for name, spec in METHODS.items() if spec.reference)
"""The method the paired section sets against every other one: the paper's (`MethodSpec.reference`)."""
SIGNIFICANCE = 0.05
"""The paired section calls a team ahead or behind where its Holm-adjusted p (family-wise error over all
the report's pairs) is below this; the per-pair, uncorrected verdicts are counted beside."""


@dataclass(frozen=True)
class MethodRow:
    """Table II: one method over the tasks."""

    method: str
    label: str
    cells: dict[str, Cell]
    """Task name -> cell, for the tasks with results."""

    @property
    def total(self) -> float:
        """Mean success % over the tasks present."""
        return fmean(c.percent for c in self.cells.values())


@dataclass(frozen=True)
class GroupEfficiency:
    """Table III: one method on the tasks of one agent count."""

    tasks: tuple[str, ...]
    """The group's tasks with results."""
    tasks_in_group: int
    success: float
    """Mean success % over `tasks`."""
    parameters: float
    """Mean over `tasks` of the counted parameters (they differ only if the tasks' models do)."""
    efficiency: float
    """success / (parameters in millions)."""


@dataclass(frozen=True)
class EfficiencyRow:
    """Table III: one method, counting deployment (+ training-only, the "+K" row) parameters."""

    method: str
    label: str
    with_training_only: bool
    groups: dict[int, GroupEfficiency]
    """Agent count -> numbers, for the groups with results."""

    @property
    def table_label(self) -> str:
        """The row's name in Table III: the method's label, "+K" on the row counting training-only parameters."""
        return f"{self.label} +K" if self.with_training_only else self.label


@dataclass(frozen=True)
class PairedCell:
    """The reference method against one other method on one task, seed by seed."""

    task: str
    label: str
    """The other method's label."""
    reference: Cell
    other: Cell
    outcome: PairedOutcome
    """`only_first`: seeds only the reference method's team solved."""
    p_holm: float
    """`outcome.p_value` adjusted by Holm's method over all the report's pairs."""
    trainings: int = 1
    """Trainings paired (same training seed on both sides), their seeds summed in `outcome`."""

    @property
    def verdict(self) -> str:
        """"ahead" / "behind" (the reference method) where p_holm < SIGNIFICANCE, else "no significant
        difference"."""
        return self._verdict(self.p_holm)

    @property
    def verdict_uncorrected(self) -> str:
        """As `verdict`, on the pair's own p."""
        return self._verdict(self.outcome.p_value)

    def _verdict(self, p: float) -> str:
        if p >= SIGNIFICANCE:
            return "no significant difference"
        return "ahead" if self.outcome.only_first > self.outcome.only_second else "behind"


@dataclass(frozen=True)
class AttentionRow:
    """One `clsdp analyze attention` result: mean masses over agents, frames and phrasings."""

    file: str
    task: str
    method_label: str
    text_mass: float
    image_mass: float
    delta: float
    """Per modality: text mass - image mass."""
    delta_per_token: float
    """Per token: mean weight of one instruction token - mean weight of one image token."""
    seeds: int
    instructions: int


@dataclass(frozen=True)
class Report:
    """Both tables and the results they come from."""

    key: SuccessKey
    results: tuple[tuple[str, EvalResults], ...]
    """(file, results), sorted by file."""
    table_ii: tuple[MethodRow, ...]
    table_iii: tuple[EfficiencyRow, ...]
    table_ii_original: tuple[MethodRow, ...] = ()
    """Table II under RoboFactory's original checks; empty when a file does not record them."""
    progress: tuple[tuple[str, str, tuple[ConditionProgress, ...]], ...] = ()
    """(task, method label, conditions) for the files that record first steps."""
    handovers: tuple[tuple[str, str, tuple[HandOver, ...]], ...] = ()
    """(task, method label, hand-overs) of the turn-taking tasks' files that record them (`metrics.handovers`)."""
    attention: tuple[AttentionRow, ...] = ()
    """The contextualizer prior's text-vs-image attention (`clsdp analyze attention` files), when given."""
    paired: tuple[PairedCell, ...] = ()
    """REFERENCE_METHOD against each other method, per task where both have results on the same seeds."""
    incomplete: tuple[tuple[str, tuple[str, ...]], ...] = ()
    """(file, the `results.PROVENANCE` records it lacks) of the cells taken with `allow_incomplete`."""
