"""Centralized DP / LargeDP: shapes, a falling loss on synthetic joint data, and the one observation adapter."""

import dataclasses

import pytest
import torch
from torch.utils.data import DataLoader

from clsdp.config import ExperimentConfig
from clsdp.constants import ACTION, INSTRUCTION, OBS_IMAGE, OBS_STATE
from clsdp.methods import configure
from clsdp.methods.large_dp import LARGE_DP_SCALE
from clsdp.models.centralized import CentralizedDP, joint_window_to_batch
from clsdp.models.policy import CentralizedDPPolicy
from clsdp.training.synthetic import SyntheticJointDataset
from helpers.fit import fit_batch, mean_loss


def _dp(cfg: ExperimentConfig, method: str, n: int = 64) -> tuple[CentralizedDP, SyntheticJointDataset]:
    cfg = configure(cfg, method)
    ds = SyntheticJointDataset(n, cfg.dims)
    return CentralizedDP(cfg.action_expert, ds.fit_normalizer()), ds


@pytest.mark.parametrize("method", ["dp", "large_dp"])
def test_shapes_and_sizes(tiny_cfg: ExperimentConfig, method: str) -> None:
    torch.manual_seed(0)
    model, ds = _dp(tiny_cfg, method, 4)
    batch = next(iter(DataLoader(ds, batch_size=4)))
    n, d = tiny_cfg.dims.num_agents, tiny_cfg.dims
    assert batch[OBS_IMAGE].shape == (4, n, d.history, 3, d.image_size, d.image_size)
    assert batch[ACTION].shape == (4, d.horizon, n * d.action_dim)
    assert len(model.image_encoders) == n  # one ResNet per camera
    loss, metrics = model(batch)
    assert loss.ndim == 0 and metrics["loss"] == loss.item()
    chunk = model.generate_actions(batch, torch.Generator().manual_seed(0), sampler="ddim", num_inference_steps=2)
    assert chunk.shape == (4, d.horizon, n * d.action_dim)
    scale = LARGE_DP_SCALE if method == "large_dp" else 1
    assert model.config.unet.down_dims == tuple(scale * c for c in tiny_cfg.action_expert.unet.down_dims)
    assert model.config.image_feature_dim == tiny_cfg.action_expert.image_feature_dim  # LargeDP scales the U-Net only


def test_large_dp_is_larger_and_no_cross_attention(tiny_cfg: ExperimentConfig) -> None:
    dp, _ = _dp(tiny_cfg, "dp", 2)
    large, _ = _dp(tiny_cfg, "large_dp", 2)
    assert sum(p.numel() for p in large.parameters()) > 1.3 * sum(p.numel() for p in dp.parameters())
    assert all(isinstance(level["attn"], torch.nn.Identity) for level in dp.unet.down)
    assert isinstance(dp.unet.mid["attn"], torch.nn.Identity)


def test_loss_decreases_over_a_few_steps(tiny_cfg: ExperimentConfig) -> None:
    torch.manual_seed(0)
    model, ds = _dp(tiny_cfg, "dp", 8)
    batch = next(iter(DataLoader(ds, batch_size=8)))
    before = mean_loss(model, batch)
    fit_batch(model, batch, steps=80)
    assert mean_loss(model, batch) < 0.85 * before


def test_dataset_sample_and_eval_window_give_the_same_model_input(tiny_cfg: ExperimentConfig) -> None:
    """A JointWindowedDataset-layout sample (N, L, ...) and the eval window ChunkedPolicy stacks from
    CentralizedTeam.joint_view steps (B, N, ...) -> (B, L, N, ...) reach the model identically."""
    model, ds = _dp(tiny_cfg, "dp", 4)
    item = ds[1]
    policy = CentralizedDPPolicy(model, sampler="ddim", num_inference_steps=2)
    for t in range(tiny_cfg.dims.history):  # per-step joint view: (1, N, 3, s, s), (1, N, 9), instruction
        policy.select_action({OBS_IMAGE: item[OBS_IMAGE][None, :, t], OBS_STATE: item[OBS_STATE][None, :, t],
                              INSTRUCTION: [item[INSTRUCTION]]})
    # the queue now holds steps 0 .. L-1; observation_window() is the stacking predict_action_chunk receives
    window = policy.observation_window()
    assert window[OBS_IMAGE].shape[1:3] == (tiny_cfg.dims.history, tiny_cfg.dims.num_agents)  # (B, L, N, ...)
    from_eval = joint_window_to_batch(window)
    from_data = {OBS_IMAGE: item[OBS_IMAGE][None], OBS_STATE: item[OBS_STATE][None]}
    assert all(torch.equal(from_eval[k], from_data[k]) for k in from_data)
    model.eval()
    assert torch.equal(model.global_condition(from_eval), model.global_condition(from_data))


def test_rejects_a_per_agent_normalizer(tiny_cfg: ExperimentConfig) -> None:
    from clsdp.training.synthetic import SyntheticAgentDataset

    cfg = configure(tiny_cfg, "dp")
    with pytest.raises(ValueError, match="joint normalizer"):
        CentralizedDP(cfg.action_expert, SyntheticAgentDataset(4, cfg.dims).fit_normalizer())
    with pytest.raises(ValueError, match="no latent"):
        joint_norm = SyntheticJointDataset(4, cfg.dims).fit_normalizer()
        CentralizedDP(dataclasses.replace(cfg.action_expert, use_latent=True), joint_norm)
