"""Evaluation of trained teams; this file exports the results schema (`clsdp.eval/2`) and its metrics; `evaluate` runs an evaluation, `report` makes the tables."""

from clsdp.evaluation.metrics import parameter_efficiency, success_rate, wilson_interval
from clsdp.evaluation.results import (
    SCHEMA,
    Episode,
    EvalResults,
    Parameters,
    ResultsFileError,
    load_results,
    load_results_files,
    save_results,
)

__all__ = [
    "SCHEMA",
    "Episode",
    "EvalResults",
    "Parameters",
    "ResultsFileError",
    "load_results",
    "load_results_files",
    "parameter_efficiency",
    "save_results",
    "success_rate",
    "wilson_interval",
]
