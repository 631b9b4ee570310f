"""Fixtures for the data tests: a tiny demo file (2 episodes of 5 and 7 steps, 2 agents) and
datasets built from it."""

from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path

import h5py
import numpy as np
import pytest

from clsdp.constants import agent_camera
from clsdp.data.build import BuildConfig, build_dataset
from helpers.demo_files import write_demo_file

IMAGE_SIZE = 8
"""Stored image side in the tests (the fixture records 12 x 16 frames)."""


@pytest.fixture
def demo_h5(tmp_path: Path) -> Path:
    return write_demo_file(tmp_path / "demos")


@pytest.fixture
def build(tmp_path: Path, demo_h5: Path) -> Callable[..., Path]:
    """build(**overrides) -> path of a dataset built from `demo_h5` (val_ratio 0 by default)."""

    def _build(**overrides) -> Path:
        fields = dict(demos=(demo_h5,), out=tmp_path / "dataset.zarr", image_size=IMAGE_SIZE, val_ratio=0.0)
        fields.update(overrides)
        build_dataset(BuildConfig(**fields))
        return Path(fields["out"])

    return _build


def _truncate(h5: Path) -> None:
    h5.write_bytes(h5.read_bytes()[: h5.stat().st_size // 2])


def _garbage(h5: Path) -> None:
    h5.write_bytes(np.random.default_rng(0).bytes(4096))


def _edit_json(h5: Path, edit: Callable[[dict], None]) -> None:
    sidecar = h5.with_suffix(".json")
    data = json.loads(sidecar.read_text())
    edit(data)
    sidecar.write_text(json.dumps(data))


def _set_control_mode(data: dict) -> None:
    data["episodes"][1]["control_mode"]["panda-1"] = "pd_ee_delta_pose"


def _store_actions_per_agent(h5: Path) -> None:
    """The layout before ManiSkill replay support: ``actions/panda-<i>`` (T, 8) datasets in a group."""
    with h5py.File(h5, "r+") as f:
        flat = f["traj_0/actions"][:]
        del f["traj_0/actions"]
        for i in range(2):
            f[f"traj_0/actions/panda-{i}"] = flat[:, 8 * i : 8 * (i + 1)]


def _drop_last_action_column(h5: Path) -> None:
    with h5py.File(h5, "r+") as f:
        flat = f["traj_1/actions"][:, :-1]
        del f["traj_1/actions"]
        f["traj_1/actions"] = flat


BAD_DEMOS: dict[str, tuple[Callable[[Path], None], str]] = {
    "truncated": (_truncate, "truncated or corrupt"),
    "garbage": (_garbage, "truncated or corrupt"),
    "missing_sidecar": (lambda h5: h5.with_suffix(".json").unlink(), "sidecar demo.json is missing"),
    "episode_only_in_h5": (lambda h5: _edit_json(h5, lambda d: d["episodes"].pop()), "only in h5 ['traj_1']"),
    "control_mode": (
        lambda h5: _edit_json(h5, _set_control_mode),
        "'panda-1': 'pd_ee_delta_pose'}; need 'pd_joint_pos'",
    ),
    "actions_per_agent": (_store_actions_per_agent, "/traj_0/actions is a group of per-agent datasets, the old layout"),
    "actions_width": (_drop_last_action_column, "/traj_1/actions is (7, 15) float32; expected (7, 16) float32"),
    "steps_mismatch": (
        lambda h5: _edit_json(h5, lambda d: d["episodes"][0].update(elapsed_steps=6)),
        "json elapsed_steps=6, but /traj_0/actions is (5, 16)",
    ),
    "no_instruction": (
        lambda h5: _edit_json(h5, lambda d: d["episodes"][1].pop("instruction")),
        "needs 'instruction' (str) and 'instruction_id' (int)",
    ),
}
"""Name -> (corrupt a valid demo in place, a fragment the error message must contain)."""


@pytest.fixture(params=sorted(BAD_DEMOS))
def bad_demo(request: pytest.FixtureRequest, demo_h5: Path) -> tuple[Path, str]:
    """A demo file broken in one of the `BAD_DEMOS` ways, and the expected message fragment."""
    corrupt, fragment = BAD_DEMOS[request.param]
    corrupt(demo_h5)
    return demo_h5, fragment


@pytest.fixture
def rot_demo(demo_h5: Path) -> Path:
    """`demo_h5` with traj_1's agent-1 camera chunk overwritten: the file still opens and passes
    `inspect_demo_file`, but reading those frames fails (bit rot in the data region)."""
    with h5py.File(demo_h5, "r") as f:
        info = f[f"traj_1/obs/sensor_data/{agent_camera(1)}/rgb"].id.get_chunk_info(0)
    with open(demo_h5, "r+b") as f:
        f.seek(info.byte_offset)
        f.write(b"\xff" * info.size)
    return demo_h5
