"""The views teams hand their policies: geometry keys (depth, cameras, point clouds) and all-views teams.

A `FakeEnv` stands in for the simulator (agent i's camera sees a flat wall at depth 1 + i, its
image is uniform 10 * i, its qpos i); the last test sets a real `rgb+depth` env to recorded demo
states of the session's geometry store (`liftbarrier_geometry_store`).
"""

from __future__ import annotations

import numpy as np
import pytest
import torch

from clsdp.config.dims import TaskDims
from clsdp.constants import (
    AGENT_ID,
    GEOMETRY_OBS_KEYS,
    INSTRUCTION,
    LOCAL_OBS_KEYS,
    OBS_CAMERA_INTRINSIC,
    OBS_CAMERA_POSE,
    OBS_DEPTH,
    OBS_GLOBAL_POINT_CLOUD,
    OBS_IMAGE,
    OBS_POINT_CLOUD,
    OBS_STATE,
    POINT_CLOUD_POINTS,
    agent_uid,
)
from clsdp.evaluation.rollout import obs_mode_for
from clsdp.geometry import agent_clouds, global_cloud, scale_intrinsic
from clsdp.methods import METHODS
from clsdp.methods.spec import DataView
from clsdp.methods.team import AllViewsTeam, CentralizedTeam, DecentralizedTeam
from helpers.policies import RecordingPolicy

HW, SIZE, ENVS = (12, 16), 8, 2
OWN_GEOMETRY = (OBS_DEPTH, OBS_CAMERA_INTRINSIC, OBS_CAMERA_POSE, OBS_POINT_CLOUD)


class FakeEnv:
    """`unwrapped` of a ManiSkill env, reduced to what teams read; `obs` is ignored."""

    workspace_box = np.array([[-5.0, -5.0, 0.5], [5.0, 5.0, 5.0]], np.float32)

    def __init__(self, num_agents: int = 2, depth: bool = True) -> None:
        self.num_agents, self.num_envs, self.depth = num_agents, ENVS, depth
        self.unwrapped = self

    def intrinsic(self) -> torch.Tensor:
        h, w = HW
        return torch.tensor([[10.0, 0.0, (w - 1) / 2], [0.0, 10.0, (h - 1) / 2], [0.0, 0.0, 1.0]]).repeat(ENVS, 1, 1)

    def local_observation(self, obs: dict, i: int) -> dict:
        view = {OBS_IMAGE: torch.full((ENVS, *HW, 3), 10 * i, dtype=torch.uint8), OBS_STATE: torch.full((ENVS, 9), float(i)),
                INSTRUCTION: ["lift"] * ENVS}
        if self.depth:
            pose = torch.eye(4).repeat(ENVS, 1, 1)
            pose[:, 0, 3] = i  # camera i at x = i, looking along world z
            view.update({OBS_DEPTH: torch.full((ENVS, *HW), 1.0 + i), OBS_CAMERA_INTRINSIC: self.intrinsic(),
                         OBS_CAMERA_POSE: pose})
        return view


class KeysPolicy(RecordingPolicy):
    """Reads `keys`, remembers every step it is handed, predicts zeros of width `width`."""

    def __init__(self, keys: tuple[str, ...], width: int = 8, size: int = SIZE) -> None:
        super().__init__(TaskDims(image_size=size), keys)
        self.width = width

    def chunk(self, window, generator=None, noise=None):
        return torch.zeros(ENVS, self.dims.horizon, self.width)


def _act(team, env: FakeEnv) -> dict:
    team.reset()
    return team.act(env, {}, [torch.Generator() for _ in range(env.num_agents)])


def test_a_decentralized_policy_gets_its_own_cameras_geometry_as_the_build_makes_it() -> None:
    env, keys = FakeEnv(), (*LOCAL_OBS_KEYS, *OWN_GEOMETRY)
    team = DecentralizedTeam([KeysPolicy(keys), KeysPolicy(keys)], keys)
    assert team.needs_depth and obs_mode_for(team) == "rgb+depth"
    _act(team, env)
    for i, policy in enumerate(team.policies):
        (seen,) = policy.seen
        assert set(seen) == set(keys)
        assert seen[OBS_DEPTH].shape == (ENVS, 1, SIZE, SIZE) and torch.all(seen[OBS_DEPTH] == 1.0 + i)
        assert np.allclose(seen[OBS_CAMERA_INTRINSIC].numpy(), scale_intrinsic(env.intrinsic().numpy(), HW, SIZE))
        assert seen[OBS_CAMERA_POSE].shape == (ENVS, 4, 4) and torch.all(seen[OBS_CAMERA_POSE][:, 0, 3] == i)
        local = env.local_observation({}, i)
        built = agent_clouds(*(local[k][:1].numpy() for k in (OBS_DEPTH, OBS_IMAGE, OBS_CAMERA_INTRINSIC, OBS_CAMERA_POSE)),
                             env.workspace_box)
        assert seen[OBS_POINT_CLOUD].shape == (ENVS, POINT_CLOUD_POINTS, 6)
        assert torch.equal(seen[OBS_POINT_CLOUD][0], torch.from_numpy(built[0]))
        assert torch.all(seen[OBS_POINT_CLOUD][..., 2] == 1.0 + i)  # the wall at depth 1 + i, in the world frame


def test_a_team_without_geometry_keys_renders_no_depth_and_reads_the_rgb_env() -> None:
    team = DecentralizedTeam([KeysPolicy(LOCAL_OBS_KEYS), KeysPolicy(LOCAL_OBS_KEYS)])
    assert not team.needs_depth and obs_mode_for(team) == "rgb"
    _act(team, FakeEnv(depth=False))
    assert set(team.policies[0].seen[0]) == set(LOCAL_OBS_KEYS)
    geometry = DecentralizedTeam([KeysPolicy((OBS_STATE, OBS_DEPTH))] * 2, (OBS_STATE, OBS_DEPTH))
    with pytest.raises(ValueError, match="panda-0 has no depth.*depth obs mode"):
        _act(geometry, FakeEnv(depth=False))


def test_a_decentralized_team_refuses_the_global_cloud_even_when_its_spec_allows_it() -> None:
    keys = (OBS_STATE, OBS_GLOBAL_POINT_CLOUD)
    with pytest.raises(ValueError, match="made from every agent's camera: not local"):
        DecentralizedTeam([KeysPolicy(keys)], keys)


def test_the_joint_view_stacks_agents_and_merges_their_clouds() -> None:
    env, keys = FakeEnv(num_agents=3), (OBS_IMAGE, OBS_STATE, *GEOMETRY_OBS_KEYS)
    view = CentralizedTeam(KeysPolicy(keys, width=24), 3).joint_view(env, {})
    assert set(view) == set(keys)
    assert view[OBS_IMAGE].shape == (ENVS, 3, 3, SIZE, SIZE) and view[OBS_STATE][0, :, 0].tolist() == [0.0, 1.0, 2.0]
    assert view[OBS_DEPTH].shape == (ENVS, 3, 1, SIZE, SIZE) and view[OBS_DEPTH][0, :, 0, 0, 0].tolist() == [1, 2, 3]
    assert view[OBS_CAMERA_INTRINSIC].shape == (ENVS, 3, 3, 3) and view[OBS_CAMERA_POSE].shape == (ENVS, 3, 4, 4)
    assert view[OBS_POINT_CLOUD].shape == (ENVS, 3, POINT_CLOUD_POINTS, 6)
    assert view[OBS_GLOBAL_POINT_CLOUD].shape == (ENVS, POINT_CLOUD_POINTS, 6)
    assert torch.equal(view[OBS_GLOBAL_POINT_CLOUD][1], torch.from_numpy(global_cloud(view[OBS_POINT_CLOUD][1].numpy())))
    assert set(view[OBS_GLOBAL_POINT_CLOUD][0, :, 2].tolist()) == {1.0, 2.0, 3.0}  # every camera's wall


def test_an_all_views_team_hands_each_policy_every_agents_view_and_its_agent_id() -> None:
    keys = (OBS_IMAGE, OBS_STATE, OBS_DEPTH, OBS_GLOBAL_POINT_CLOUD)
    team = AllViewsTeam([KeysPolicy(keys), KeysPolicy((*keys, AGENT_ID))])
    assert team.needs_depth and team.num_agents == 2
    actions = _act(team, FakeEnv())
    assert sorted(actions) == [agent_uid(0), agent_uid(1)] and all(a.shape == (8,) for a in actions.values())
    (first,), (second,) = (p.seen for p in team.policies)
    assert set(first) == set(keys) and set(second) == {*keys, AGENT_ID}
    assert second[AGENT_ID].tolist() == [1] * ENVS
    assert first[OBS_DEPTH].shape == (ENVS, 2, 1, SIZE, SIZE) and torch.equal(first[OBS_DEPTH], second[OBS_DEPTH])
    assert first[OBS_GLOBAL_POINT_CLOUD].shape == (ENVS, POINT_CLOUD_POINTS, 6)


def test_specs_choose_their_windows_and_team_from_their_data_view() -> None:
    for spec in METHODS.values():
        assert (spec.data_view is DataView.JOINT) == spec.centralized, spec.name
    spec = next(s for s in METHODS.values() if not s.centralized)
    all_views = type("AllViews", (type(spec),), {"data_view": DataView.ALL_VIEWS})()
    assert isinstance(all_views.make_team([KeysPolicy(LOCAL_OBS_KEYS)] * 2, 2), AllViewsTeam)
    assert isinstance(spec.make_team([KeysPolicy(spec.observation_keys)] * 2, 2), DecentralizedTeam)


def test_views_at_a_recorded_state_equal_the_stored_training_windows(liftbarrier_geometry_store) -> None:
    """Training = deployment: the joint view of a depth env set to a demo's recorded state holds the
    store's depth, cameras and clouds of that step (the build used the recorded RGB, the view a
    re-render: a few colours may differ, never a point)."""
    import h5py
    from mani_skill.trajectory.utils import dict_to_list_of_dicts

    from clsdp.data.dataset import JointWindowedDataset
    from clsdp.envs.make import make_env
    from helpers.geometry_store import CAMERA_SIZE, IMAGE_SIZE

    windows = JointWindowedDataset(liftbarrier_geometry_store.store, history=1, horizon=1,
                                   observation_keys=GEOMETRY_OBS_KEYS)
    index = 30
    sample, episode = windows[index], windows.store.meta.episodes[int(windows.step_episode[index])]
    step = int(windows.steps[index] - windows.sample_episode_starts[index])  # within its episode
    with h5py.File(episode.file) as f:
        state = dict_to_list_of_dicts(f[f"traj_{episode.episode_id}/env_states"])[step]
    env = make_env("LiftBarrier", obs_mode="rgb+depth", camera_size=(CAMERA_SIZE, CAMERA_SIZE))
    env.reset(seed=episode.seed)
    env.unwrapped.set_state_dict(state)
    policy = KeysPolicy(GEOMETRY_OBS_KEYS, width=16, size=IMAGE_SIZE)
    view = CentralizedTeam(policy, 2).joint_view(env, env.unwrapped.get_obs())
    env.close()
    for key in (OBS_DEPTH, OBS_CAMERA_INTRINSIC, OBS_CAMERA_POSE):
        stored = sample[key][:, -1] if key == OBS_DEPTH else sample[key]  # (N, ...) at step t
        assert torch.allclose(view[key][0], stored, atol=1e-5), key
    for key in (OBS_POINT_CLOUD, OBS_GLOBAL_POINT_CLOUD):
        cloud, stored = view[key][0], sample[key][:, -1] if key == OBS_POINT_CLOUD else sample[key][-1]
        assert torch.allclose(cloud[..., :3], stored[..., :3], atol=1e-5), key
        assert (cloud[..., 3:] != stored[..., 3:]).any(-1).float().mean() < 0.01, key
