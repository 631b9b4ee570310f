"""A stage-2 checkpoint records how its stage 1 ran (its steps and seed), not the preset's defaults."""

from __future__ import annotations

import json
from pathlib import Path

from clsdp.cli import main
from clsdp.config import cpu_preset
from clsdp.runs.layout import CONFIG_FILE, latest_checkpoint
from helpers.cli import FAST_TRAIN

SYNTHETIC = ["--synthetic", "--synthetic-samples", "4", "--agent", "0", *FAST_TRAIN]


def test_the_action_expert_records_the_contextualizers_steps_and_seed(tmp_path: Path) -> None:
    main(["train", "contextualizer", *SYNTHETIC, "--steps", "2", "--seed", "7", "--out", str(tmp_path)])
    main(["train", "action-expert", *SYNTHETIC, "--steps", "1", "--out", str(tmp_path)])
    config = json.loads((latest_checkpoint(tmp_path / "agent0" / "action-expert") / CONFIG_FILE).read_text())
    assert cpu_preset().stage1.steps != 2
    assert (config["stage1"]["steps"], config["stage1"]["seed"]) == (2, 7)
    assert config["stage2"]["steps"] == 1
