"""The policy image size has one home, `TaskDims.image_size` of the config: `clsdp train --image-size`
(default: the dataset's) sets it, every checkpoint's config.json records it, and the evaluation's
team resizes each camera frame to it; a size the data or the stage before cannot give is refused
in one line naming the file and field."""

from __future__ import annotations

from pathlib import Path

import pytest
import torch

from clsdp.cli import main
from clsdp.config import preset_image_size
from clsdp.constants import INSTRUCTION, OBS_IMAGE, OBS_STATE
from clsdp.runs.checkpoints import read_checkpoint_config
from clsdp.runs.layout import latest_checkpoint
from clsdp.runs.team_loader import TeamLoader
from helpers.cli import train_error
from helpers.demo_files import build_fake_store

FAST = ["--steps", "1", "--batch-size", "2", "--warmup-steps", "0", "--checkpoint-every", "1",
        "--log-every", "1"]
STORED = 40
"""The dataset's image side: neither the cpu preset's 64 nor a trained size below."""
CAMERA_HW = (12, 16)
"""The fake demo files' (and the fake env's) camera."""


@pytest.fixture(scope="module")
def dataset(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return build_fake_store(tmp_path_factory.mktemp("image_size"), image_size=STORED, image_hw=CAMERA_HW)


class FakeEnv:
    """`unwrapped` of a 2-agent env, reduced to the local view a decentralized team reads."""

    def __init__(self) -> None:
        self.unwrapped = self

    def local_observation(self, obs: dict, i: int) -> dict:
        return {OBS_IMAGE: torch.full((1, *CAMERA_HW, 3), 50 * i, dtype=torch.uint8), OBS_STATE: torch.zeros(1, 9),
                INSTRUCTION: ["lift the barrier"]}


def _trained_size(run: Path, stage: str = "action-expert") -> int:
    return read_checkpoint_config(latest_checkpoint(run / "agent0" / stage))[0].dims.image_size


def test_the_option_reaches_the_checkpoint_and_the_evaluation_resize(dataset: Path, tmp_path: Path) -> None:
    run = tmp_path / "run"
    main(["train", "action-expert", "--method", "wo_cls", *FAST, "--image-size", "24", "--dataset", str(dataset),
          "--out", str(run)])  # below the stored 40 px: downscaled on read
    assert _trained_size(run) == 24
    team = TeamLoader(run, "wo_cls", num_agents=2)()  # what `clsdp eval` deploys
    for agent in (0, 1):
        assert team.local_view(FakeEnv(), {}, agent)[OBS_IMAGE].shape == (1, 3, 24, 24)


def test_without_the_option_the_dataset_s_size_is_trained(dataset: Path, tmp_path: Path) -> None:
    assert preset_image_size("cpu") != STORED  # so the dataset, not the preset, decides
    main(["train", "action-expert", "--method", "wo_cls", *FAST, "--agent", "0", "--dataset", str(dataset),
          "--out", str(tmp_path)])
    assert _trained_size(tmp_path) == STORED


def test_a_size_above_the_dataset_s_is_refused_naming_its_metadata(dataset: Path, tmp_path: Path) -> None:
    message = train_error(["train", "action-expert", "--method", "wo_cls", *FAST, "--agent", "0", "--image-size", "64",
                           "--dataset", str(dataset), "--out", str(tmp_path / "run")])
    assert f"above the {STORED} px images" in message and str(dataset / ".zattrs") in message
    assert "`image_size`" in message and "--image-size 64" in message
    assert not (tmp_path / "run").exists()


def test_the_option_and_an_override_must_agree(dataset: Path, tmp_path: Path) -> None:
    sizes = [f"{m}.dims.image_size=32" for m in ("contextualizer", "action_expert")]
    message = train_error(["train", "action-expert", "--method", "wo_cls", *FAST, "--agent", "0", "--image-size",
                           "24", "--override", *sizes, "--dataset", str(dataset), "--out", str(tmp_path / "run")])
    assert "--image-size 24 and --override dims.image_size=32 disagree" in message


def test_stage_two_follows_its_contextualizer_and_refuses_another_size(dataset: Path, tmp_path: Path) -> None:
    base = ["--method", "clsdp", *FAST, "--agent", "0", "--dataset", str(dataset), "--out", str(tmp_path)]
    main(["train", "contextualizer", *base, "--image-size", "24"])
    message = train_error(["train", "action-expert", *base, "--image-size", "32"])
    assert "was trained at image size 24 px (`dims.image_size` in its config.json)" in message
    assert not (tmp_path / "agent0" / "action-expert" / "checkpoints").exists()
    main(["train", "action-expert", *base])  # no option: the contextualizer's size
    assert _trained_size(tmp_path, "contextualizer") == _trained_size(tmp_path) == 24
