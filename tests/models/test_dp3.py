"""DP3 (XYZ, XYZ+RGB): shapes, DP3's scheduler, a falling loss, the eval-window adapter, configs."""

import dataclasses

import pytest
import torch
from diffusers import DDIMScheduler
from torch.utils.data import DataLoader

from clsdp.config import PRESETS, ExperimentConfig, from_dict, to_dict
from clsdp.constants import ACTION, OBS_GLOBAL_POINT_CLOUD, OBS_STATE
from clsdp.methods import configure, get_method
from clsdp.models.dp3 import DP3, DP3Policy, dp3_window_to_batch
from clsdp.training.synthetic import SyntheticAgentDataset, SyntheticJointDataset
from helpers.fit import fit_batch, mean_loss

POINTS = 32


def _tiny(cfg: ExperimentConfig, method: str) -> ExperimentConfig:
    cfg = configure(cfg, method)
    dp3 = dataclasses.replace(cfg.dp3, point_hidden=(16, 32), point_feature_dim=16, state_mlp=(16, 16),
                              unet=cfg.action_expert.unet)
    return dataclasses.replace(cfg, dp3=dp3)


def _batch(cfg: ExperimentConfig, n: int, seed: int = 0) -> tuple[dict, SyntheticJointDataset]:
    """Synthetic joint windows plus a random global cloud (B, L, P, 6): xyz in a 1 m box, rgb in [0, 1]."""
    ds = SyntheticJointDataset(n, cfg.dims)
    batch = next(iter(DataLoader(ds, batch_size=n)))
    g = torch.Generator().manual_seed(seed)
    batch[OBS_GLOBAL_POINT_CLOUD] = torch.rand(n, cfg.dims.history, POINTS, 6, generator=g) - torch.tensor(
        [0.5, 0.5, 0.0, 0.0, 0.0, 0.0])
    return batch, ds


def _model(cfg: ExperimentConfig, method: str, n: int = 4) -> tuple[DP3, dict, ExperimentConfig]:
    cfg = _tiny(cfg, method)
    batch, ds = _batch(cfg, n)
    return get_method(method).build("action-expert", cfg, ds.fit_normalizer()).model, batch, cfg


@pytest.mark.parametrize(("method", "channels"), [("dp3_xyz", 3), ("dp3_xyzrgb", 6)])
def test_shapes_and_point_channels(tiny_cfg: ExperimentConfig, method: str, channels: int) -> None:
    torch.manual_seed(0)
    model, batch, cfg = _model(tiny_cfg, method)
    d = cfg.dims
    loss, metrics = model(batch)
    assert loss.ndim == 0 and metrics["loss"] == loss.item()
    assert model.point_encoder.in_channels == channels
    assert model.generate_actions(batch).shape == (4, d.horizon, d.num_agents * d.action_dim)
    model.eval()
    recoloured = {**batch, OBS_GLOBAL_POINT_CLOUD: batch[OBS_GLOBAL_POINT_CLOUD].clone()}
    recoloured[OBS_GLOBAL_POINT_CLOUD][..., 3:] = 0.0
    same = torch.equal(model.global_condition(batch), model.global_condition(recoloured))
    assert same == (channels == 3)  # the XYZ model ignores colour, the XYZ+RGB model reads it


def test_dp3_scheduler_and_deterministic_sampling(tiny_cfg: ExperimentConfig) -> None:
    model, batch, cfg = _model(tiny_cfg, "dp3_xyz")
    assert isinstance(model.noise_scheduler, DDIMScheduler)
    assert model.noise_scheduler.config.prediction_type == "sample"
    assert (cfg.dp3.diffusion.sampler, cfg.dp3.diffusion.num_inference_steps) == ("ddim", 10)
    model.eval()
    a = model.generate_actions(batch, torch.Generator().manual_seed(3))
    b = model.generate_actions(batch, torch.Generator().manual_seed(3))
    assert torch.equal(a, b)


def test_loss_decreases_over_a_few_steps(tiny_cfg: ExperimentConfig) -> None:
    torch.manual_seed(0)
    model, batch, _ = _model(tiny_cfg, "dp3_xyzrgb", 8)
    before = mean_loss(model, batch)
    fit_batch(model, batch, steps=60)
    assert mean_loss(model, batch) < 0.85 * before


def test_dataset_sample_and_eval_window_give_the_same_model_input(tiny_cfg: ExperimentConfig) -> None:
    """Per-step joint views (cloud (1, P, 6), qpos (1, N, d_s)) stacked by ChunkedPolicy reach the
    model exactly like the dataset's (L, P, 6) and (N, L, d_s) sample."""
    model, batch, cfg = _model(tiny_cfg, "dp3_xyz")
    policy = DP3Policy(model, num_inference_steps=2)
    for t in range(cfg.dims.history):
        action = policy.select_action({OBS_GLOBAL_POINT_CLOUD: batch[OBS_GLOBAL_POINT_CLOUD][:1, t],
                                       OBS_STATE: batch[OBS_STATE][:1, :, t]})
    assert action.shape == (1, cfg.dims.num_agents * cfg.dims.action_dim)
    from_eval = dp3_window_to_batch(policy.observation_window())
    from_data = {k: batch[k][:1] for k in (OBS_GLOBAL_POINT_CLOUD, OBS_STATE)}
    assert all(torch.equal(from_eval[k], from_data[k]) for k in from_data)
    chunk = policy.predict_action_chunk(policy.observation_window())
    assert chunk.shape == (1, cfg.dims.horizon, cfg.dims.num_agents * cfg.dims.action_dim)


def test_rejects_a_per_agent_normalizer_and_a_bad_config(tiny_cfg: ExperimentConfig) -> None:
    cfg = _tiny(tiny_cfg, "dp3_xyz")
    with pytest.raises(ValueError, match="joint normalizer"):
        DP3(cfg.dp3, cfg.dims, SyntheticAgentDataset(4, cfg.dims).fit_normalizer())
    wrong = dataclasses.replace(cfg, dp3=dataclasses.replace(cfg.dp3, point_rgb=True))
    with pytest.raises(ValueError, match="configure"):
        get_method("dp3_xyz").check_config(wrong)


def test_configs_follow_dp3_and_round_trip() -> None:
    paper = configure(PRESETS["paper"](), "dp3_xyzrgb")
    assert paper.dp3.unet.down_dims == (512, 1024, 2048) and paper.dp3.unet.step_embed_dim == 128
    assert (paper.dp3.point_channels, paper.dp3.point_hidden, paper.dp3.point_feature_dim) == (6, (64, 128, 256, 512), 64)
    assert paper.prior_encoder_name == "none" and not paper.action_expert.use_latent
    cpu = configure(PRESETS["cpu"](), "dp3_xyz")
    assert cpu.dp3.unet.down_dims == (64, 128) and cpu.dp3.point_hidden == (64, 128, 256)
    for cfg in (paper, cpu):
        assert from_dict(to_dict(cfg)) == cfg
    assert ACTION in get_method("dp3_xyz").normalizer_dims(cpu)
