"""A killed `clsdp eval` resumes from its journal: only the missing seeds are rolled out, the results
equal an uninterrupted run's, and a journal of another evaluation is set aside."""

from __future__ import annotations

import json
import os
from pathlib import Path

import pytest

import clsdp.evaluation.evaluate as evaluate_module
from clsdp.evaluation.evaluate import EvalArgs, run_evaluation
from clsdp.evaluation.journal import EvalJournal, journal_path, resumable_episodes, weights_identity
from clsdp.evaluation.results import Episode, load_results
from clsdp.provenance import package_tree
from clsdp.seeds import eval_seeds

REAL_EVALUATE = evaluate_module.evaluate


def _args(run_root: Path, out: Path, **changes) -> EvalArgs:
    return EvalArgs(task="LiftBarrier", checkpoint=run_root, method="wo_cls", episodes=2, camera_height=12,
                    camera_width=16, max_steps=4, out=out, **changes)


class Killed(Exception):
    """Stands in for the kill."""


def test_a_killed_evaluation_resumes_with_the_missing_seeds_only(run_root: Path, tmp_path: Path,
                                                                monkeypatch: pytest.MonkeyPatch) -> None:
    out = tmp_path / "LiftBarrier_wo_cls.json"
    asked: list[list[int]] = []

    def killed_after_one(settings, seeds, workers, on_result):
        asked.append(list(seeds))
        REAL_EVALUATE(settings, seeds[:1], workers, on_result)
        raise Killed

    monkeypatch.setattr(evaluate_module, "evaluate", killed_after_one)
    with pytest.raises(Killed):
        run_evaluation(_args(run_root, out))
    assert not out.exists() and resumable_episodes(journal_path(out), package_tree()) == (1, "")

    def spy(settings, seeds, workers, on_result):
        asked.append(list(seeds))
        return REAL_EVALUATE(settings, seeds, workers, on_result)

    monkeypatch.setattr(evaluate_module, "evaluate", spy)
    _, resumed = run_evaluation(_args(run_root, out))
    seeds = eval_seeds(2)
    assert asked == [seeds, seeds[1:]]  # the second run rolled out only the seed the first did not finish
    assert not journal_path(out).exists() and load_results(out).episodes == resumed.episodes
    _, whole = run_evaluation(_args(run_root, tmp_path / "whole.json"))
    assert resumed.episodes == whole.episodes and [e.seed for e in resumed.episodes] == seeds
    assert whole.trained_task == "LiftBarrier"  # from the checkpoints, not from --task


def _episode(seed: int) -> Episode:
    return Episode(seed=seed, instruction="lift", success_once=seed % 2 == 0, success_at_end=False, length=7,
                   success_original_once=False, first_steps={"success": 3} if seed % 2 == 0 else {})


def test_the_journal_keeps_its_own_evaluations_episodes_and_ignores_a_line_cut_short(tmp_path: Path) -> None:
    path = tmp_path / "r.json.partial.jsonl"
    journal = EvalJournal(path, {"config": {"episodes": 3, "sampler": None}, "weights": {"w": {"bytes": 1}}})
    assert journal.finished() == ([], "")
    journal.start(keep=True)
    journal.append(_episode(5))
    journal.append(_episode(6))
    with path.open("a") as f:
        f.write('{"seed": 7, "instr')  # the kill
    again = EvalJournal(path, {"config": {"episodes": 3, "sampler": None}, "weights": {"w": {"bytes": 1}}})
    assert again.finished() == ([_episode(5), _episode(6)], "")
    journal.remove()
    assert not path.exists()


def test_a_journal_of_another_evaluation_is_set_aside_naming_what_differs(tmp_path: Path) -> None:
    path = tmp_path / "r.json.partial.jsonl"
    old = EvalJournal(path, {"config": {"sampler": None}, "weights": {"agent0/ema.safetensors": {"bytes": 10}}})
    old.start(keep=True)
    old.append(_episode(1))
    retrained = EvalJournal(path, {"config": {"sampler": None}, "weights": {"agent0/ema.safetensors": {"bytes": 12}}})
    episodes, why = retrained.finished()
    assert episodes == [] and why == f"{path} belongs to another evaluation (weights.agent0/ema.safetensors.bytes: 10, now 12)"
    retrained.start(keep=False)
    assert retrained.finished() == ([], "") and json.loads(path.read_text())["identity"] == retrained.identity
    path.write_text("not json\n")
    assert EvalJournal(path, {}).finished() == ([], f"{path}: no readable header")


def test_the_plan_counts_a_journals_episodes_only_while_its_code_and_weights_stand(tmp_path: Path) -> None:
    path, checkpoint = tmp_path / "r.json.partial.jsonl", tmp_path / "step_00000010"
    checkpoint.mkdir()
    weights, training_weights = checkpoint / "ema.safetensors", checkpoint / "model.safetensors"
    weights.write_bytes(b"12345")
    (checkpoint / "config.json").write_text("{}")
    training_weights.write_bytes(b"raw")
    journal = EvalJournal(path, {"code": "a" * 40, "weights": weights_identity([checkpoint])})
    journal.start(keep=True)
    journal.append(_episode(1))
    journal.append(_episode(2))
    assert resumable_episodes(path, "a" * 40) == (2, "")
    assert resumable_episodes(path, "b" * 40) == (0, "written by other code (package tree aaaaaaaaaaaa)")
    os.utime(weights, ns=(1, 1))  # copied to another machine: same content, other time
    assert resumable_episodes(path, "a" * 40) == (2, "")
    training_weights.unlink()  # exported: config and EMA weights only
    assert resumable_episodes(path, "a" * 40) == (2, "")
    weights.write_bytes(b"12346")  # retrained: same size, other content
    assert resumable_episodes(path, "a" * 40) == (0, "its checkpoints changed since")
    weights.unlink()
    assert resumable_episodes(path, "a" * 40) == (0, "its checkpoints changed since")
    assert resumable_episodes(tmp_path / "none.jsonl", "a" * 40) == (0, "")
