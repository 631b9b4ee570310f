"""Global / Local / shared-field GauDP-lite end to end on the real LiftBarrier geometry store: a few
training steps on the windows their spec asks for, the checkpoints loaded as their teams, a short
closed-loop rollout with depth (`clsdp info`'s listing of them: tests/test_info.py)."""

import dataclasses
from pathlib import Path

import pytest

from clsdp.config import ExperimentConfig, ResNetConfig
from clsdp.config.models import GauDPLiteConfig
from clsdp.constants import AGENT_ID, OBS_CAMERA_INTRINSIC, OBS_CAMERA_POSE, OBS_DEPTH, OBS_IMAGE, OBS_STATE
from clsdp.methods import DeploySettings, configure, get_method
from clsdp.methods.team import AllViewsTeam, CentralizedTeam, DecentralizedTeam
from clsdp.runs.layout import policy_run_dirs
from clsdp.runs.team_loader import load_policies
from clsdp.training.data import open_training_data
from clsdp.training.loop import train
from clsdp.training.stages import build_stage
from helpers.end_to_end import short_episode, two_step_stage2
from helpers.geometry_store import CAMERA_SIZE, GeometryStore

TINY_GAUSSIANS = GauDPLiteConfig(gaussian_feature_dim=4, fused_channels=16)
TRUNK = ResNetConfig(width=16, stem_pool=False, num_stages=2)  # an 8 x 8 map at the store's 32 px


def _config(tiny_cfg: ExperimentConfig, method: str) -> ExperimentConfig:
    cfg = configure(tiny_cfg, method)
    expert = dataclasses.replace(cfg.action_expert, image_encoder=TRUNK)
    return two_step_stage2(dataclasses.replace(cfg, action_expert=expert, gaudp_lite=TINY_GAUSSIANS))


@pytest.mark.parametrize(("method", "team", "views"), [("gaudp_lite_global", CentralizedTeam, 2),
                                                       ("gaudp_lite_local", DecentralizedTeam, 1),
                                                       ("gaudp_lite_shared", AllViewsTeam, 2)])
def test_gaudp_lite_trains_on_the_geometry_store_and_runs_lift_barrier(
    method: str, team: type, views: int, liftbarrier_geometry_store: GeometryStore, tiny_cfg: ExperimentConfig, tmp_path: Path
) -> None:
    spec, cfg, run = get_method(method), _config(tiny_cfg, method), tmp_path / "run"
    agents = [None] if spec.centralized else [0, 1]
    for agent, run_dir in zip(agents, policy_run_dirs(run, spec, 2), strict=True):
        data = open_training_data(liftbarrier_geometry_store.store, spec.data_view, agent, cfg.dims,
                                  observation_keys=spec.dataset_keys)
        sample = data.train[0]
        agent_axis = (2,) if views == 2 else ()  # Local's windows are its own camera's only
        assert sample[OBS_DEPTH].shape == (*agent_axis, cfg.dims.history, 1, 32, 32)
        assert sample[OBS_CAMERA_INTRINSIC].shape == (*agent_axis, 3, 3)
        summary = train(build_stage("action-expert", cfg, data.normalizer, None), data.train, run_dir, cfg)
        assert summary["step"] == 2

    policies = load_policies(run, spec, 2, DeploySettings())
    steps = cfg.dims.history  # the last agent's sample as an eval window (1, L, N, ...) or (1, L, ...)
    window = {k: (sample[k].transpose(0, 1) if views == 2 else sample[k])[None] for k in (OBS_IMAGE, OBS_DEPTH, OBS_STATE)}
    window.update({k: sample[k].expand(steps, *sample[k].shape)[None] for k in (OBS_CAMERA_INTRINSIC, OBS_CAMERA_POSE)})
    if AGENT_ID in sample:
        window[AGENT_ID] = sample[AGENT_ID].expand(1, steps)
    width = 2 * 8 if spec.centralized else 8
    assert policies[-1].predict_action_chunk(window).shape == (1, cfg.dims.horizon, width)

    short_episode(run, method, (CAMERA_SIZE, CAMERA_SIZE), max_steps=7, team=team)
