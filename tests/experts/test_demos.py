"""End to end on CI: expert demos for a 2-agent task -> ManiSkill files -> dataset -> a batch."""

from __future__ import annotations

import h5py
import numpy as np
import pytest
import torch
from mani_skill.trajectory.dataset import load_h5_data
from mani_skill.trajectory.utils import index_dict
from mani_skill.utils.io_utils import load_json

from clsdp.constants import ACTION, ACTION_DIM, OBS_IMAGE, PRIV_FUTURE_STATES, agent_camera
from clsdp.data.build import BuildConfig, build_dataset
from clsdp.data.dataset import WindowedAgentDataset
from clsdp.envs.make import make_env
from clsdp.experts.demos import DemoConfig, demo_path, generate_demos
from clsdp.seeds import VAL_SEED_START

TASK = "LiftBarrier"


def test_demos_keep_the_first_successful_seeds_and_resume(demos):
    config, manifest = demos
    assert manifest["demo_seeds"] == [0, 1]
    assert sorted(p.name for p in config.task_dir.glob("*.h5")) == ["seed_0000000.h5", "seed_0000001.h5"]
    again = generate_demos(config)  # resumes: nothing left to run
    assert again["demo_seeds"] == manifest["demo_seeds"] and again["seconds_this_run"] < 5


def test_demo_file_loads_with_maniskill_and_env_states_replay_to_success(demos):
    config, _ = demos
    path = demo_path(config.task_dir, 1)
    meta = load_json(path.with_suffix(".json"))
    episode = meta["episodes"][0]
    with h5py.File(path, "r") as f:
        trajectory = load_h5_data(f["traj_0"])
    steps = episode["elapsed_steps"]
    assert trajectory["actions"].shape == (steps, 2 * ACTION_DIM)  # ManiSkill's flat multi-agent actions
    cameras = trajectory["obs"]["sensor_data"]
    assert set(cameras) == {agent_camera(0), agent_camera(1)}  # not the global camera: nothing reads it
    assert meta["env_info"]["env_kwargs"]["global_camera"] is False  # so a depth replay renders the same cameras
    assert cameras[agent_camera(0)]["rgb"].shape == (steps + 1, 32, 32, 3)
    env = make_env(meta["env_info"]["env_id"], obs_mode="state")
    env.reset(**episode["reset_kwargs"])
    assert env.unwrapped.instructions == [episode["instruction"]]
    assert not bool(env.unwrapped.evaluate()["success"][0])
    env.unwrapped.set_state_dict(index_dict(trajectory["env_states"], steps))
    assert bool(env.unwrapped.evaluate()["success"][0]) == episode["success"] is True
    env.close()


def test_recorded_gripper_commands_ramp_by_a_tenth(demos):
    config, _ = demos
    with h5py.File(demo_path(config.task_dir, 0), "r") as f:
        gripper = np.asarray(f["traj_0/actions"])[:, ACTION_DIM - 1]  # panda-0's gripper
    steps = np.round(np.diff(gripper.astype(np.float64)), 4)
    assert set(np.unique(steps)) <= {0.0, -0.1} and gripper[0] == 1.0 and gripper.min() == -1.0


def test_dataset_from_demos_gives_batches_of_the_right_shape(demos, tmp_path):
    config, _ = demos
    build_dataset(BuildConfig(demos=[config.task_dir], out=tmp_path / "data.zarr", image_size=32, val_ratio=0.0))
    dataset = WindowedAgentDataset(tmp_path / "data.zarr", agent_index=1)
    batch = next(iter(torch.utils.data.DataLoader(dataset, batch_size=4, shuffle=True)))
    assert batch[OBS_IMAGE].shape == (4, 3, 3, 32, 32)
    assert batch[ACTION].shape == (4, 8, 8)
    assert batch[PRIV_FUTURE_STATES].shape == (4, 2, 8, 9)


def test_demo_seeds_may_not_reach_the_validation_seeds(tmp_path):
    with pytest.raises(ValueError, match="reserved for validation and evaluation"):
        generate_demos(DemoConfig(task=TASK, num=2, out=tmp_path, seed_start=VAL_SEED_START - 3))
