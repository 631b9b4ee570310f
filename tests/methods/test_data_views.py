"""Training data chosen by a method's `DataView`: own view, joint view, every view with the own action.

A toy all-views method (`ToyAllViews`, registered for one test) trains through `run_training` on
synthetic windows with a point cloud and comes back through `TeamLoader` as an `AllViewsTeam`.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any

import pytest
import torch
from torch import nn

from clsdp.config import ExperimentConfig, TaskDims
from clsdp.constants import (
    ACTION,
    AGENT_ID,
    GEOMETRY_OBS_KEYS,
    OBS_CAMERA_POSE,
    OBS_GLOBAL_POINT_CLOUD,
    OBS_POINT_CLOUD,
    OBS_STATE,
    POINT_CLOUD_POINTS,
)
from clsdp.data.store import JOINT_NORMALIZER, normalizer_path
from clsdp.methods import registry
from clsdp.methods.spec import DataView, DeploySettings, MethodSpec, StageModel
from clsdp.methods.team import AllViewsTeam
from clsdp.models.policy import ChunkedPolicy
from clsdp.normalizer import Normalizer
from clsdp.runs.team_loader import TeamLoader
from clsdp.training.data import open_training_data
from clsdp.training.synthetic import SyntheticAgentDataset, SyntheticJointDataset
from clsdp.training.train import TrainJob, run_training
from helpers.demo_files import build_fake_store

DIMS = TaskDims(image_size=16)


@pytest.mark.parametrize(("view", "agent", "action_width"), [(DataView.OWN, 1, 8), (DataView.JOINT, None, 16),
                                                             (DataView.ALL_VIEWS, 1, 8)])
def test_each_view_opens_its_windows_and_normalizer(view: DataView, agent: int | None, action_width: int) -> None:
    data = open_training_data(None, view, agent, DIMS, synthetic_samples=4)
    sample = data.train[0]
    assert sample[ACTION].shape == (DIMS.horizon, action_width)
    assert data.normalizer.dims()[ACTION] == action_width and data.val is None
    assert sample[OBS_STATE].shape == ((DIMS.history, 9) if view is DataView.OWN else (2, DIMS.history, 9))
    if view is DataView.ALL_VIEWS:
        assert sample[AGENT_ID] == 1
        assert torch.equal(sample[ACTION], SyntheticAgentDataset(4, DIMS, 1)[0][ACTION])


def test_synthetic_windows_hold_the_asked_geometry_keys_in_the_store_layout() -> None:
    own = SyntheticAgentDataset(4, DIMS, 1, observation_keys=GEOMETRY_OBS_KEYS)[2]
    joint = SyntheticJointDataset(4, DIMS, observation_keys=GEOMETRY_OBS_KEYS)[2]
    plain = SyntheticAgentDataset(4, DIMS, 1)[2]
    n_obs, p, s = DIMS.history, POINT_CLOUD_POINTS, DIMS.image_size
    assert not set(plain) & set(GEOMETRY_OBS_KEYS)
    assert all(torch.equal(plain[k], own[k]) for k in plain if torch.is_tensor(plain[k]))
    own_shapes = [(n_obs, p, 6), (n_obs, p, 6), (n_obs, 1, s, s), (3, 3), (4, 4)]  # GEOMETRY_OBS_KEYS' order
    joint_shapes = [(2, n_obs, p, 6), (n_obs, p, 6), (2, n_obs, 1, s, s), (2, 3, 3), (2, 4, 4)]
    assert [tuple(own[k].shape) for k in GEOMETRY_OBS_KEYS] == own_shapes
    assert [tuple(joint[k].shape) for k in GEOMETRY_OBS_KEYS] == joint_shapes
    assert torch.equal(joint[OBS_POINT_CLOUD][1], own[OBS_POINT_CLOUD])
    assert torch.equal(joint[OBS_GLOBAL_POINT_CLOUD], own[OBS_GLOBAL_POINT_CLOUD])
    assert not torch.equal(joint[OBS_CAMERA_POSE][0], joint[OBS_CAMERA_POSE][1])  # one camera per agent
    rgb = own[OBS_POINT_CLOUD][..., 3:]
    assert 0 <= rgb.min() and rgb.max() <= 1


def test_own_action_windows_of_a_store_use_the_agents_actions_and_the_pooled_qpos(tmp_path: Path) -> None:
    store = build_fake_store(tmp_path, store="data.zarr", steps=(5, 7), image_size=8, val_ratio=0.5)
    data = open_training_data(store, DataView.ALL_VIEWS, 1, TaskDims(image_size=8))
    assert data.train[0][ACTION].shape == (8, 8) and data.val is not None and data.val[0][AGENT_ID] == 1
    own, joint = Normalizer.load(normalizer_path(store, "panda-1")), Normalizer.load(normalizer_path(store, JOINT_NORMALIZER))
    x = torch.randn(5, 9) * 1000
    assert torch.equal(data.normalizer.normalize(ACTION, x[:, :8]), own.normalize(ACTION, x[:, :8]))
    assert torch.equal(data.normalizer.normalize(OBS_STATE, x), joint.normalize(OBS_STATE, x))
    assert set(data.normalizer.dims()) == {ACTION, OBS_STATE}


class ToyModel(nn.Module):
    """Agent i's own action from the mean global-cloud point and every agent's current qpos."""

    def __init__(self, dims: TaskDims, normalizer: Normalizer) -> None:
        super().__init__()
        self.dims, self.normalizer = dims, normalizer
        self.head = nn.Linear(6 + dims.num_agents * dims.state_dim, dims.horizon * dims.action_dim)

    def chunk(self, cloud: torch.Tensor, state: torch.Tensor) -> torch.Tensor:
        """cloud (B, P, 6), state (B, N, d_s) -> normalized chunk (B, H, d_a)."""
        features = torch.cat([cloud.mean(1), self.normalizer.normalize(OBS_STATE, state).flatten(1)], dim=1)
        return self.head(features).unflatten(1, (self.dims.horizon, self.dims.action_dim))

    def forward(self, batch: dict) -> tuple[torch.Tensor, dict[str, float]]:
        pred = self.chunk(batch[OBS_GLOBAL_POINT_CLOUD][:, -1], batch[OBS_STATE][:, :, -1])
        loss = (pred - self.normalizer.normalize(ACTION, batch[ACTION])).pow(2).mean()
        return loss, {"loss": loss.item()}


class ToyPolicy(ChunkedPolicy):
    observation_keys = (OBS_GLOBAL_POINT_CLOUD, OBS_STATE)

    def __init__(self, model: ToyModel) -> None:
        super().__init__(model.dims)
        self.toy = model

    @property
    def model(self) -> nn.Module:
        return self.toy

    def chunk(self, window: dict, generator=None, noise=None) -> torch.Tensor:
        """Window (B, L, P, 6) cloud, (B, L, N, d_s) qpos -> (B, H, d_a)."""
        return self.toy.normalizer.unnormalize(ACTION, self.toy.chunk(window[OBS_GLOBAL_POINT_CLOUD][:, -1],
                                                                      window[OBS_STATE][:, -1]))


class ToyAllViews(MethodSpec):
    name = "toy_all_views"
    label = "Toy (all views)"
    data_view = DataView.ALL_VIEWS
    observation_keys = ToyPolicy.observation_keys

    def configure(self, preset: ExperimentConfig) -> ExperimentConfig:
        return dataclasses.replace(preset, method=self.name)

    def build(self, stage: str, cfg: ExperimentConfig, normalizer: Normalizer, previous: nn.Module | None = None,
              load_pretrained: bool = True) -> StageModel:
        return StageModel(ToyModel(cfg.dims, normalizer))

    def make_policy(self, model: nn.Module, settings: DeploySettings) -> ToyPolicy:
        return ToyPolicy(model)

    def parameter_breakdown(self, cfg: ExperimentConfig) -> dict[str, Any]:
        return {}


def test_an_all_views_method_trains_per_agent_on_every_view_and_deploys_as_an_all_views_team(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setitem(registry.METHODS, ToyAllViews.name, ToyAllViews())
    job = TrainJob(stage="action-expert", method=ToyAllViews.name, out=tmp_path, synthetic=True, synthetic_samples=4,
                   batch_size=2, steps=1, warmup_steps=0, checkpoint_every=1, log_every=1)
    summaries = run_training(job)
    assert [s["agent"] for s in summaries] == [0, 1]
    team = TeamLoader(tmp_path, ToyAllViews.name, 2)()
    assert isinstance(team, AllViewsTeam) and team.needs_depth
    assert all(isinstance(team.policy_of(i), ToyPolicy) for i in range(2))
    assert (tmp_path / "agent1" / "action-expert" / "checkpoints").is_dir() and not (tmp_path / "joint").exists()
