"""Which demos a run was trained on: the store's fingerprint, recorded by training, checked on resume
and between stages, and carried into the results file by evaluation."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from clsdp.cli import main
from clsdp.config import to_dict
from clsdp.data.store import DatasetStore
from clsdp.runs.checkpoints import checkpoint_entry, read_checkpoint_config
from clsdp.runs.layout import DATASET_FINGERPRINT, latest_checkpoint
from clsdp.seeds import EVAL_SEED_START
from helpers.cli import FAST_TRAIN, train_error
from helpers.demo_files import build_fake_store

FAST = ["--agent", "0", "--steps", "1", *FAST_TRAIN]


def _store(root: Path, name: str, first_episode: int = 0, image_size: int = 64) -> Path:
    return build_fake_store(root, store=f"{name}.zarr", demos=f"demos_{name}", image_size=image_size,
                            first_episode=first_episode)


@pytest.fixture(scope="module")
def stores(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    """`a`; `a_large`: the same demos in another folder at another image size; `b`: other demos."""
    root = tmp_path_factory.mktemp("fingerprint")
    return {"a": _store(root, "a"), "a_large": _store(root, "a_large", image_size=96),
            "b": _store(root, "b", first_episode=5)}


def _fingerprint(store: Path) -> str:
    return DatasetStore.open(store).fingerprint


def test_the_fingerprint_names_the_demos_not_the_folder_or_image_size(stores: dict[str, Path]) -> None:
    assert _fingerprint(stores["a"]) == _fingerprint(stores["a_large"])
    assert _fingerprint(stores["a"]) != _fingerprint(stores["b"])
    assert len(_fingerprint(stores["a"])) == 16


def test_training_records_the_fingerprint_and_refuses_to_resume_on_other_demos(stores: dict[str, Path],
                                                                             tmp_path: Path) -> None:
    run = tmp_path / "run"
    base = ["train", "action-expert", "--method", "wo_cls", *FAST, "--out", str(run)]
    main([*base, "--dataset", str(stores["a"])])
    stage_dir = run / "agent0" / "action-expert"
    first = latest_checkpoint(stage_dir)
    assert checkpoint_entry(first, DATASET_FINGERPRINT) == _fingerprint(stores["a"])
    message = train_error([*base, "--dataset", str(stores["b"]), "--resume", "--steps", "2"])
    assert _fingerprint(stores["a"]) in message and _fingerprint(stores["b"]) in message and str(stage_dir) in message
    assert latest_checkpoint(stage_dir) == first, "nothing was trained"
    main([*base, "--dataset", str(stores["a_large"]), "--resume", "--steps", "2"])  # same demos: resumes
    assert latest_checkpoint(stage_dir).name == "step_00000002"


def test_stage_two_refuses_a_contextualizer_trained_on_other_demos(stores: dict[str, Path], tmp_path: Path) -> None:
    run = tmp_path / "run"
    base = ["--method", "clsdp", *FAST, "--out", str(run)]
    main(["train", "contextualizer", *base, "--dataset", str(stores["a"])])
    message = train_error(["train", "action-expert", *base, "--dataset", str(stores["b"])])
    assert "contextualizer" in message and "train that stage again" in message
    assert not (run / "agent0" / "action-expert" / "checkpoints").exists()


def test_a_results_file_without_or_with_a_null_fingerprint_loads(tmp_path: Path) -> None:
    from clsdp.evaluation.results import ResultsFileError, load_results

    data = {"schema": "clsdp.eval/2", "task": "LiftBarrier", "num_agents": 2, "method": "dp", "method_label": "DP",
            "preset": "cpu", "encoder": "e", "checkpoint": "runs", "config": {}, "commit": "c",
            "instruction_split": "heldout", "parameters": {"deployment": 1, "training_only": 0}, "seed_split": "eval",
            "episodes": [{"seed": EVAL_SEED_START, "instruction": "lift", "success_once": False, "success_at_end": False,
                          "length": 3, "success_original_once": False, "first_steps": {}}]}
    path = tmp_path / "r.json"
    for value, expected in (("absent", None), (None, None), ("0123456789abcdef", "0123456789abcdef")):
        path.write_text(json.dumps(data if value == "absent" else {**data, DATASET_FINGERPRINT: value}))
        assert load_results(path).dataset_fingerprint == expected
    path.write_text(json.dumps({**data, DATASET_FINGERPRINT: 7}))
    with pytest.raises(ResultsFileError, match=r"r\.json: dataset_fingerprint: expected str, got int"):
        load_results(path)


def test_a_team_reports_its_dataset_and_refuses_agents_trained_on_different_demos(stores: dict[str, Path],
                                                                                  tmp_path: Path) -> None:
    from clsdp.methods import get_method
    from clsdp.runs.team_loader import TeamLoader, trained_dataset_fingerprint

    run = tmp_path / "run"
    for agent, store in ((0, "a"), (1, "a_large")):
        main(["train", "action-expert", "--method", "wo_cls", *FAST[2:], "--agent", str(agent), "--out", str(run),
              "--dataset", str(stores[store])])
    info = TeamLoader(run, "wo_cls", 2).describe()
    assert info[DATASET_FINGERPRINT] == _fingerprint(stores["a"])
    trained = read_checkpoint_config(latest_checkpoint(run / "agent0" / "action-expert"))[0]
    assert info["trained_config"] == to_dict(trained) and info["trained_config"]["method"] == "wo_cls"
    main(["train", "action-expert", "--method", "wo_cls", *FAST[2:], "--agent", "1", "--out", str(run),
          "--dataset", str(stores["b"]), "--steps", "2", "--overwrite"])
    with pytest.raises(ValueError, match=r"run: the policies were trained on different datasets"):
        trained_dataset_fingerprint(run, get_method("wo_cls"), 2)
