"""Tiny synthetic demo files in the exact layout of ManiSkill's `RecordEpisode`, for tests.

`write_demo_file` writes `<dir>/<name>.h5` + `<name>.json` as `clsdp.data.demo_files` documents
them and `clsdp.experts.record` records them (obs mode `rgb`, flat (T, N*8) actions with agent i in
columns [8i, 8i+8), per-agent control modes, gzip-compressed rgb, env_states, our `instruction` /
`instruction_id` per json episode). Values encode where they come from, so a test
can tell which step, agent and episode a sample was read from:

    qpos[t, d]    = fake_value(episode, agent, t) + d / 16       (the measured state s_t)
    action[t, d]  = -(fake_value(episode, agent, t) + d / 16)    (the command a_t)
    rgb[t]        = fake_pixel(episode, agent, t) in every pixel and channel

`build_fake_store` writes such a file and builds it into a dataset store (`clsdp data build`), the
tiny store most training, evaluation and diagnostics tests start from.

Reads nothing; writes only the files (and the store) it is asked for.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from pathlib import Path

import h5py
import numpy as np

from clsdp.constants import ACTION_DIM, GLOBAL_CAMERA, QPOS_DIM, agent_camera, agent_uid
from clsdp.data.build import BuildConfig, build_dataset
from clsdp.data.demo_files import CONTROL_MODE


def fake_value(episode: int, agent: int, step: int) -> float:
    """The base value the fixture stores for (episode, agent, step); exact in float32."""
    return 1000.0 * episode + 100.0 * agent + step


def fake_pixel(episode: int, agent: int, step: int) -> int:
    """The uniform uint8 colour of frame `step` of `agent`'s camera in `episode`."""
    return (40 * episode + 20 * agent + step) % 256


def write_demo_file(
    folder: Path,
    name: str = "demo",
    *,
    num_agents: int = 2,
    steps: Sequence[int] = (5, 7),
    image_hw: tuple[int, int] = (12, 16),
    env_id: str = "LiftBarrier-rf",
    control_mode: str = CONTROL_MODE,
    instructions: Sequence[tuple[int, str]] | None = None,
    first_episode: int = 0,
) -> Path:
    """Write one demo file with len(steps) episodes of steps[k] actions; returns the .h5 path.

    `instructions[k]` = (instruction_id, text) of episode k (default: id k % 2). `first_episode`
    offsets the episode index used in `fake_value`, so two files hold distinct values.
    """
    folder.mkdir(parents=True, exist_ok=True)
    h5_path = folder / f"{name}.h5"
    if instructions is None:
        instructions = [(k % 2, f"lift the barrier together, phrasing {k % 2}") for k in range(len(steps))]
    episodes = []
    with h5py.File(h5_path, "w") as f:
        for k, num_steps in enumerate(steps):
            _write_traj(
                f.create_group(f"traj_{k}", track_order=True), first_episode + k, num_steps, num_agents, image_hw
            )
            instruction_id, instruction = instructions[k]
            episodes.append(
                dict(
                    episode_id=k,
                    episode_seed=100 + first_episode + k,
                    control_mode={agent_uid(i): control_mode for i in range(num_agents)},
                    elapsed_steps=num_steps,
                    reset_kwargs=dict(options=None, seed=100 + first_episode + k),
                    success=True,
                    instruction=instruction,
                    instruction_id=instruction_id,
                )
            )
    sidecar = dict(
        env_info=dict(env_id=env_id, env_kwargs=dict(obs_mode="rgb", control_mode=control_mode), max_episode_steps=500),
        commit_info=None,
        source_type="motionplanning",
        source_desc="helpers.demo_files fixture",
        episodes=episodes,
    )
    h5_path.with_suffix(".json").write_text(json.dumps(sidecar, indent=2))
    return h5_path


def _write_traj(group: h5py.Group, episode: int, num_steps: int, num_agents: int, image_hw: tuple[int, int]) -> None:
    """One `traj_<k>` group: T+1 observations, T actions, per-step flags and env states."""
    t = np.arange(num_steps + 1, dtype=np.float32)
    dims = np.arange(QPOS_DIM, dtype=np.float32) / 16
    obs = group.create_group("obs", track_order=True)
    agent = obs.create_group("agent", track_order=True)
    sensor_data = obs.create_group("sensor_data", track_order=True)
    obs.create_group("extra")
    actions = []
    for i in range(num_agents):
        base = np.float32(fake_value(episode, i, 0)) + t  # (T+1,)
        a = agent.create_group(agent_uid(i), track_order=True)
        a.create_dataset("qpos", data=(base[:, None] + dims[None]).astype(np.float32))
        a.create_dataset("qvel", data=np.zeros((num_steps + 1, QPOS_DIM), np.float32))
        actions.append(-(base[:num_steps, None] + dims[None, :ACTION_DIM]).astype(np.float32))
    group.create_dataset("actions", data=np.concatenate(actions, axis=1))
    for cam, agent_index in [(agent_camera(i), i) for i in range(num_agents)] + [(GLOBAL_CAMERA, num_agents)]:
        pixels = np.array([fake_pixel(episode, agent_index, s) for s in range(num_steps + 1)], np.uint8)
        rgb = np.broadcast_to(pixels[:, None, None, None], (num_steps + 1, *image_hw, 3))
        sensor_data.create_group(cam).create_dataset("rgb", data=rgb, compression="gzip", compression_opts=5)
    flags = np.zeros(num_steps, bool)
    group.create_dataset("terminated", data=flags)
    group.create_dataset("truncated", data=flags)
    group.create_dataset("success", data=np.arange(num_steps) == num_steps - 1)
    states = group.create_group("env_states", track_order=True)
    states.create_group("actors").create_dataset("barrier", data=np.zeros((num_steps + 1, 13), np.float32))
    articulations = states.create_group("articulations")
    for i in range(num_agents):
        articulations.create_dataset(f"panda-agent-{i}", data=np.zeros((num_steps + 1, 31), np.float32))


def build_fake_store(
    folder: Path,
    *,
    store: str = "dataset.zarr",
    demos: str = "demos",
    steps: Sequence[int] = (20, 24),
    image_size: int = 64,
    val_ratio: float = 0.0,
    **demo_options: object,
) -> Path:
    """A demo file of `steps` episodes (`write_demo_file` into `folder / demos`, with `demo_options`) built
    into the store `folder / store` at `image_size`, `val_ratio` of its episodes for validation; the store's path."""
    h5 = write_demo_file(folder / demos, steps=steps, **demo_options)
    out = folder / store
    build_dataset(BuildConfig(demos=(h5,), out=out, image_size=image_size, val_ratio=val_ratio))
    return out
