"""The ManiSkill demo-file loader: layout checks, reads, and the error for each bad input."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from clsdp.data.demo_files import DemoFileError, find_demo_files, inspect_demo_file, read_episodes
from helpers.demo_files import fake_pixel, fake_value, write_demo_file


def test_inspect_reads_the_recorded_layout(demo_h5: Path) -> None:
    info = inspect_demo_file(demo_h5)
    assert (info.env_id, info.num_agents, info.image_hw) == ("LiftBarrier-rf", 2, (12, 16))
    assert [(e.traj_key, e.num_steps, e.seed, e.instruction_id) for e in info.episodes] == [
        ("traj_0", 5, 100, 0),
        ("traj_1", 7, 101, 1),
    ]


def test_single_string_control_mode_is_accepted(demo_h5: Path) -> None:
    sidecar = demo_h5.with_suffix(".json")
    data = json.loads(sidecar.read_text())
    for episode in data["episodes"]:
        episode["control_mode"] = "pd_joint_pos"
    sidecar.write_text(json.dumps(data))
    assert len(inspect_demo_file(demo_h5).episodes) == 2


def test_reader_drops_the_final_observation(demo_h5: Path) -> None:
    episode = inspect_demo_file(demo_h5).episodes[1]
    with read_episodes(demo_h5) as reader:
        qpos = reader.qpos(episode, 1)
        actions = reader.actions(episode, 1)
        frames = np.concatenate(list(reader.rgb_chunks(episode, 1, chunk=3)))
    assert qpos.shape == (7, 9) and actions.shape == (7, 8) and frames.shape == (7, 12, 16, 3)
    assert qpos[:, 0].tolist() == [fake_value(1, 1, t) for t in range(7)]
    assert actions[:, 0].tolist() == [-fake_value(1, 1, t) for t in range(7)]
    assert frames[:, 0, 0, 0].tolist() == [fake_pixel(1, 1, t) for t in range(7)]


def test_bad_demo_raises_an_error_naming_the_file(bad_demo: tuple[Path, str]) -> None:
    h5, fragment = bad_demo
    with pytest.raises(DemoFileError) as caught:
        inspect_demo_file(h5)
    assert str(h5) in str(caught.value) and fragment in str(caught.value)


def test_damaged_data_chunk_fails_on_read(rot_demo: Path) -> None:
    episode = inspect_demo_file(rot_demo).episodes[1]
    with read_episodes(rot_demo) as reader, pytest.raises(DemoFileError, match="corrupt") as caught:
        list(reader.rgb_chunks(episode, 1, chunk=16))
    assert str(rot_demo) in str(caught.value)


def test_find_demo_files_expands_folders(tmp_path: Path) -> None:
    a = write_demo_file(tmp_path / "x", "a")
    b = write_demo_file(tmp_path / "x" / "nested", "b")
    assert find_demo_files([tmp_path / "x", a]) == [a.resolve(), b.resolve()]


@pytest.mark.parametrize("name, problem", [("missing.h5", "no such file"), ("notes.txt", "ending in .h5")])
def test_find_demo_files_rejects(tmp_path: Path, name: str, problem: str) -> None:
    if name.endswith(".txt"):
        (tmp_path / name).write_text("x")
    with pytest.raises(DemoFileError, match=problem):
        find_demo_files([tmp_path / name])


def test_empty_folder_is_an_error(tmp_path: Path) -> None:
    with pytest.raises(DemoFileError, match="no .h5 demo files"):
        find_demo_files([tmp_path])
