"""Record one expert episode per file with ManiSkill's own `RecordEpisode`.

ManiSkill 3.0.1's recorder cannot sample or slice Dict actions, so the env is wrapped in
ManiSkill's `FlattenActionSpaceWrapper` (actions become one (N*8,) vector in agent order) and,
once the episode is flushed, the flat `actions` dataset is split into RoboFactory's per-agent
`actions/panda-<i>` (T, 8) datasets. The JSON sidecar's episode entry gains the shared
instruction (`instruction`, `instruction_id`). Files are written under temporary names and
renamed at the end, JSON first, so an existing ``.h5`` always has a complete sidecar.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

import gymnasium as gym
import h5py
import numpy as np
from mani_skill.utils.wrappers import FlattenActionSpaceWrapper, RecordEpisode

from clsdp.constants import ACTION_DIM, agent_uid


class EpisodeRecorder(RecordEpisode):
    """`RecordEpisode` writing exactly one episode to ``<output_dir>/<name>.h5`` + ``.json``."""

    def __init__(self, env: gym.Env, output_dir: Path, name: str, source_desc: str):
        self.final_h5 = Path(output_dir) / f"{name}.h5"
        super().__init__(
            FlattenActionSpaceWrapper(env),
            str(output_dir),
            save_trajectory=True,
            trajectory_name=f".{name}.partial",
            save_video=False,
            save_on_reset=False,
            record_reward=False,
            source_type="motionplanning",
            source_desc=source_desc,
        )

    def finish(self, keep: bool) -> Path | None:
        """Flush the episode; keep it (rename into place) or discard it. Leaves the env open."""
        base = self.env.unwrapped
        tmp_h5, tmp_json = Path(self._h5_file.filename), Path(self._json_path)
        self.flush_trajectory(save=keep)
        self._h5_file.close()
        self._closed = True
        if not keep:
            tmp_h5.unlink(missing_ok=True)
            tmp_json.unlink(missing_ok=True)
            return None
        with h5py.File(tmp_h5, "r+") as f:
            for group in f.values():
                _split_actions(group, base.num_agents)
        meta = json.loads(tmp_json.read_text())
        meta["episodes"][-1].update(instruction=base.instructions[0], instruction_id=int(base.instruction_ids[0]))
        tmp_json.write_text(json.dumps(meta, indent=2))
        os.replace(tmp_json, self.final_h5.with_suffix(".json"))
        os.replace(tmp_h5, self.final_h5)
        return self.final_h5

    def close(self) -> None:
        """The recorder never closes the env it wraps (one env serves many episodes)."""


def _split_actions(group: h5py.Group, num_agents: int) -> None:
    flat = np.asarray(group["actions"], dtype=np.float32)  # (T, N * ACTION_DIM)
    if flat.shape[1] != num_agents * ACTION_DIM:
        raise ValueError(f"{group.name}/actions has {flat.shape[1]} columns, expected {num_agents * ACTION_DIM}")
    del group["actions"]
    actions = group.create_group("actions", track_order=True)
    for i in range(num_agents):
        actions.create_dataset(agent_uid(i), data=flat[:, i * ACTION_DIM : (i + 1) * ACTION_DIM])
