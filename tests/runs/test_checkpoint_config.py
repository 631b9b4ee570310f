"""A checkpoint's config.json: read once, built into its config, bad files named, and configs
written before the method field read as CLS-DP's."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from clsdp.config import PRESETS, ExperimentConfig, from_dict, to_dict
from clsdp.methods import configure
from clsdp.runs.checkpoints import CheckpointError, checkpoint_config, checkpoint_json, read_checkpoint_config
from clsdp.runs.layout import CONFIG_FILE


def _checkpoint(tmp_path: Path, content: str) -> Path:
    (tmp_path / CONFIG_FILE).write_text(content)
    return tmp_path


def test_a_config_is_built_from_the_json_read_once(tmp_path: Path) -> None:
    cfg = PRESETS["cpu"]()
    ckpt = _checkpoint(tmp_path, json.dumps({**to_dict(cfg), "stage": "action_expert", "step": 3}))
    built, raw = read_checkpoint_config(ckpt)
    assert built == cfg and raw["step"] == 3
    assert checkpoint_config(ckpt, checkpoint_json(ckpt)) == cfg


@pytest.mark.parametrize("content", ["[1, 2]", '{"action_expert": 5}', "{not json"])
def test_a_bad_config_names_its_file(tmp_path: Path, content: str) -> None:
    ckpt = _checkpoint(tmp_path, content)
    with pytest.raises(CheckpointError, match=str(ckpt / CONFIG_FILE)):
        read_checkpoint_config(ckpt)


def test_checkpoint_configs_without_a_method_read_as_clsdp(tmp_path: Path, tiny_cfg: ExperimentConfig) -> None:
    raw = to_dict(tiny_cfg)
    raw.pop("method")
    (tmp_path / CONFIG_FILE).write_text(json.dumps(raw))
    assert read_checkpoint_config(tmp_path)[0].method == "clsdp"
    assert from_dict(to_dict(configure(tiny_cfg, "large_dp"))).action_expert.unet.down_dims == (96, 192)  # 3 x (32, 64)
