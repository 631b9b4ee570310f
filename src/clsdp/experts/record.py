"""Record one expert episode per file with ManiSkill's own `RecordEpisode`, in ManiSkill's format.

ManiSkill 3.0.1's recorder cannot sample or slice Dict actions, so the env is wrapped in
ManiSkill's `FlattenActionSpaceWrapper`: each step's action is one (N*8,) vector, agent i in
columns [8i, 8i+8), and `traj_<k>/actions` is a plain (T, N*8) dataset. That is the layout
ManiSkill's `replay_trajectory` expects of multi-agent envs (it flattens the action space the same
way before replaying), so the files replay with it (see `clsdp.experts.replay`). The JSON
sidecar's episode entry gains the shared instruction (`instruction`, `instruction_id`). Files are
written under temporary names and renamed at the end, JSON first, so an existing ``.h5`` always
has a complete sidecar.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

import gymnasium as gym
from mani_skill.utils.wrappers import FlattenActionSpaceWrapper, RecordEpisode

from clsdp.constants import agent_uid


class EpisodeRecorder(RecordEpisode):
    """`RecordEpisode` writing exactly one episode to ``<output_dir>/<name>.h5`` + ``.json``."""

    def __init__(self, env: gym.Env, output_dir: Path, name: str, source_desc: str):
        _check_flat_action_order(env)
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
        meta = json.loads(tmp_json.read_text())
        meta["episodes"][-1].update(instruction=base.instructions[0], instruction_id=int(base.instruction_ids[0]))
        tmp_json.write_text(json.dumps(meta, indent=2))
        os.replace(tmp_json, self.final_h5.with_suffix(".json"))
        os.replace(tmp_h5, self.final_h5)
        return self.final_h5

    def close(self) -> None:
        """The recorder never closes the env it wraps (one env serves many episodes)."""


def _check_flat_action_order(env: gym.Env) -> None:
    """The flattened action must hold the agents in index order (a Dict space sorts its keys)."""
    base = env.unwrapped
    keys = list(base.single_action_space.keys())
    if keys != [agent_uid(i) for i in range(base.num_agents)]:
        raise ValueError(f"{type(base).__name__}: action keys {keys} do not flatten in agent order panda-0 .. panda-(N-1)")
