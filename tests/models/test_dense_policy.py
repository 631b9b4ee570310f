"""2D / 3D Dense Policy: expansion levels and shapes, a falling loss, determinism, the deployment window."""

import dataclasses

import pytest
import torch
from torch.utils.data import DataLoader

from clsdp.config import ExperimentConfig
from clsdp.config.models import DensePolicyConfig
from clsdp.constants import ACTION, ACTION_IS_PAD, INSTRUCTION, OBS_GLOBAL_POINT_CLOUD, OBS_IMAGE, OBS_STATE
from clsdp.methods import DeploySettings, configure, get_method
from clsdp.models.dense_policy import DensePolicyModel, dense_window_to_batch, expansion_levels, upsample_tokens
from clsdp.training.synthetic import SyntheticJointDataset
from helpers.fit import fit_batch

METHODS = ["dense_2d", "dense_3d"]
KEYS = (OBS_IMAGE, OBS_STATE, OBS_GLOBAL_POINT_CLOUD)
TINY_HEAD = DensePolicyConfig(d_model=32, n_heads=4, num_layers=1, ffn_dim=64, dropout=0.0, point_feature_dim=16,
                              point_hidden=(16, 32))


def _model(cfg: ExperimentConfig, method: str, n: int = 8, **head: float) -> tuple[DensePolicyModel, dict]:
    cfg = dataclasses.replace(configure(cfg, method), dense_policy=dataclasses.replace(TINY_HEAD, **head))
    ds = SyntheticJointDataset(n, cfg.dims, observation_keys=KEYS)  # images, qpos and the global cloud
    model = get_method(method).build("action-expert", cfg, ds.fit_normalizer()).model
    return model, next(iter(DataLoader(ds, batch_size=n)))


def test_expansion_levels_and_linear_upsampling() -> None:
    assert [expansion_levels(h) for h in (2, 3, 8, 16, 20)] == [1, 2, 3, 4, 5]
    with pytest.raises(ValueError, match="horizon must be >= 2"):
        expansion_levels(1)
    one = torch.tensor([[[3.0]]])  # (B=1, n=1, D=1)
    assert torch.equal(upsample_tokens(one), torch.full((1, 2, 1), 3.0))
    ramp = upsample_tokens(torch.tensor([[[0.0], [1.0]]]))[0, :, 0]
    assert torch.allclose(ramp, torch.tensor([0.0, 0.25, 0.75, 1.0]))


@pytest.mark.parametrize("method", METHODS)
def test_each_level_doubles_and_the_chunk_is_joint(tiny_cfg: ExperimentConfig, method: str) -> None:
    torch.manual_seed(0)
    model, batch = _model(tiny_cfg, method, 4)
    d, n = tiny_cfg.dims, tiny_cfg.dims.num_agents
    cond = model.condition(batch)
    assert cond.shape == (4, (n if method == "dense_2d" else 1) + n, TINY_HEAD.d_model)
    levels = model.expansion(cond)
    assert [t.shape for t in levels] == [(4, 2**k, TINY_HEAD.d_model) for k in (1, 2, 3)]  # H = 8: 3 levels
    loss, metrics = model(batch)
    assert loss.ndim == 0 and metrics["loss"] == loss.item()
    model.eval()
    assert model.generate_actions(batch).shape == (4, d.horizon, n * d.action_dim)


def test_a_horizon_that_is_not_a_power_of_two_is_cropped(tiny_cfg: ExperimentConfig) -> None:
    cfg = tiny_cfg.with_dims(horizon=6, n_action_steps=4)
    model, batch = _model(cfg, "dense_2d", 2)
    assert [t.shape[1] for t in model.expansion(model.condition(batch))] == [2, 4, 8]
    assert model.eval().generate_actions(batch).shape == (2, 6, 2 * 8)


@pytest.mark.parametrize("method", METHODS)
def test_loss_falls_on_a_tiny_batch(tiny_cfg: ExperimentConfig, method: str) -> None:
    torch.manual_seed(0)
    model, batch = _model(tiny_cfg, method, 4, qpos_mask_ratio=0.0)
    before = model(batch)[0].item()
    fit_batch(model, batch, steps=25)
    assert model(batch)[0].item() < 0.3 * before


def test_padded_steps_do_not_count(tiny_cfg: ExperimentConfig) -> None:
    model, batch = _model(tiny_cfg, "dense_2d", 2)
    model.eval()
    padded = {**batch, ACTION_IS_PAD: torch.zeros_like(batch[ACTION_IS_PAD])}
    padded[ACTION_IS_PAD][:, -2:] = True
    changed = {**padded, ACTION: padded[ACTION].clone()}
    changed[ACTION][:, -2:] += 5.0
    assert torch.equal(model(padded)[0], model(changed)[0])


@pytest.mark.parametrize("method", METHODS)
def test_inference_is_deterministic_and_refuses_diffusion_settings(tiny_cfg: ExperimentConfig, method: str) -> None:
    model, batch = _model(tiny_cfg, method, 2, dropout=0.1)
    model.eval()
    with torch.no_grad():  # the path predict_action_chunk takes
        first = model.generate_actions(batch, torch.Generator().manual_seed(0))
        torch.manual_seed(123)
        assert torch.equal(first, model.generate_actions(batch, torch.Generator().manual_seed(1)))
    with pytest.raises(ValueError, match="not a diffusion model"):
        model.generate_actions(batch, sampler="ddim")
    spec = get_method(method)
    with pytest.raises(ValueError, match="not a diffusion model"):
        spec.make_policy(model, DeploySettings(sampler="ddim", num_inference_steps=2))
    policy = spec.make_policy(model, DeploySettings())
    window = {k: batch[k].transpose(1, 2) if k in (OBS_IMAGE, OBS_STATE) else batch[k] for k in policy.observation_keys}
    with pytest.raises(ValueError, match="not a diffusion model"):
        policy.chunk(window, noise=torch.zeros(2, tiny_cfg.dims.horizon, 16))
    assert torch.equal(policy.predict_action_chunk(window), first)


def test_qpos_is_masked_only_while_training(tiny_cfg: ExperimentConfig) -> None:
    model, batch = _model(tiny_cfg, "dense_3d", 4, qpos_mask_ratio=0.5)
    torch.manual_seed(0)
    assert not torch.equal(model.state_tokens(batch), model.state_tokens(batch))
    model.eval()
    assert torch.equal(model.state_tokens(batch), model.state_tokens(batch))


@pytest.mark.parametrize("method", METHODS)
def test_dataset_sample_and_eval_window_give_the_same_model_input(tiny_cfg: ExperimentConfig, method: str) -> None:
    """Per-step joint views (1, N, ...) and global cloud (1, P, 6), stacked by ChunkedPolicy to
    (1, L, N, ...) / (1, L, P, 6), reach the model exactly as the dataset's (N, L, ...) / (L, P, 6) sample."""
    model, _ = _model(tiny_cfg, method, 2)
    item = SyntheticJointDataset(2, model.dims, observation_keys=KEYS)[1]
    policy = get_method(method).make_policy(model, DeploySettings())
    for t in range(tiny_cfg.dims.history):
        policy.select_action({OBS_IMAGE: item[OBS_IMAGE][None, :, t], OBS_STATE: item[OBS_STATE][None, :, t],
                              OBS_GLOBAL_POINT_CLOUD: item[OBS_GLOBAL_POINT_CLOUD][None, t],
                              INSTRUCTION: [item[INSTRUCTION]]})
    from_eval = dense_window_to_batch(policy.observation_window())
    assert set(from_eval) == set(policy.observation_keys)
    assert all(torch.equal(from_eval[k], item[k][None]) for k in from_eval)
