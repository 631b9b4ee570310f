"""U-Net layout and shapes, the action-expert's loss and samplers, and the scheduler factory."""

import dataclasses

import pytest
import torch
from diffusers import DDIMScheduler, DDPMScheduler
from torch.utils.data import DataLoader

from clsdp.config import ActionExpertConfig, DiffusionConfig, ExperimentConfig, UNetConfig
from clsdp.config.dims import TaskDims
from clsdp.models.action_expert import ActionExpert, CLSDPAgent, make_noise_scheduler, masked_mse
from clsdp.models.contextualizer import ContextualizerPrior
from clsdp.models.unet import ConditionalUnet1D, LatentCrossAttention
from clsdp.training.synthetic import SyntheticAgentDataset

UNET = UNetConfig(down_dims=(32, 64, 128), kernel_size=3, n_groups=8, step_embed_dim=16, attn_heads=4, latent_tokens=3)


def test_unet_shapes_and_z_cross_attention_only_in_down_and_mid() -> None:
    net = ConditionalUnet1D(UNET, input_dim=8, global_cond_dim=12, ctx_dim=32)
    x, k, cond, ctx = torch.randn(2, 8, 8), torch.tensor([0, 5]), torch.randn(2, 12), torch.randn(2, 3, 32)
    out = net(x, k, cond, ctx)
    assert out.shape == (2, 8, 8)
    names = [n for n, m in net.named_modules() if isinstance(m, LatentCrossAttention)]
    assert names == ["down.0.attn", "down.1.attn", "down.2.attn", "mid.attn"]
    assert not torch.allclose(net(x, k, cond, ctx + 1.0), out)
    plain = ConditionalUnet1D(UNET, input_dim=8, global_cond_dim=12, ctx_dim=None)
    assert plain(x, k, cond, None).shape == (2, 8, 8)
    assert not any(isinstance(m, LatentCrossAttention) for m in plain.modules())


def test_configs_validate_timeline_and_horizon() -> None:
    with pytest.raises(ValueError, match="n_action_steps"):
        TaskDims(history=3, horizon=8, n_action_steps=7)
    assert TaskDims(history=3, horizon=8, n_action_steps=6).executed_slice == slice(2, 8)
    with pytest.raises(ValueError, match="divisible"):
        ActionExpertConfig(dims=TaskDims(horizon=6, n_action_steps=4), unet=UNET)
    with pytest.raises(ValueError, match="DDPM"):
        DiffusionConfig(num_train_timesteps=100, sampler="ddpm", num_inference_steps=10)


def test_scheduler_factory_uses_diffusers_with_config_strings() -> None:
    cfg = DiffusionConfig(num_train_timesteps=100, sampler="ddim", num_inference_steps=10)
    ddim, ddpm = make_noise_scheduler(cfg), make_noise_scheduler(cfg, "ddpm")
    assert isinstance(ddim, DDIMScheduler) and isinstance(ddpm, DDPMScheduler)
    assert ddpm.config.beta_schedule == "squaredcos_cap_v2" and ddpm.config.clip_sample
    assert ddpm.config.prediction_type == "epsilon" and ddpm.config.num_train_timesteps == 100


def _agent_and_batch(cfg: ExperimentConfig) -> tuple[CLSDPAgent, dict]:
    ds = SyntheticAgentDataset(16, cfg.dims, agent_index=1)
    norm = ds.fit_normalizer()
    agent = CLSDPAgent(ActionExpert(cfg.action_expert, norm), ContextualizerPrior(cfg.contextualizer))
    return agent.eval(), next(iter(DataLoader(ds, batch_size=3)))


def test_masked_mse_averages_only_valid_steps() -> None:
    pred, target = torch.zeros(1, 3, 2), torch.tensor([[[1.0, 1.0], [2.0, 2.0], [9.0, 9.0]]])
    is_pad = torch.tensor([[False, False, True]])
    assert masked_mse(pred, target, is_pad).item() == pytest.approx((1 + 1 + 4 + 4) / 4)
    assert masked_mse(pred, target, torch.ones(1, 3, dtype=torch.bool)).item() == 0.0


def test_expert_loss_trains_expert_only(tiny_cfg: ExperimentConfig) -> None:
    agent, batch = _agent_and_batch(tiny_cfg)
    loss, metrics = agent(batch)
    assert loss.ndim == 0 and metrics["diffusion"] == loss.item()
    loss.backward()
    assert all(p.grad is None for p in agent.prior.parameters())
    assert all(p.grad is not None for p in agent.expert.parameters())
    agent.train()
    assert not agent.prior.training and agent.expert.training


def test_generate_actions_ddpm_and_ddim_are_seeded(tiny_cfg: ExperimentConfig) -> None:
    agent, batch = _agent_and_batch(tiny_cfg)
    a = agent.generate_actions(batch, generator=torch.Generator().manual_seed(1))
    b = agent.generate_actions(batch, generator=torch.Generator().manual_seed(1))
    assert a.shape == (3, 8, 8) and torch.equal(a, b)
    c = agent.generate_actions(batch, generator=torch.Generator().manual_seed(1), sampler="ddim", num_inference_steps=3)
    assert c.shape == (3, 8, 8) and not torch.allclose(a, c)


def test_without_latent_needs_no_prior(tiny_cfg: ExperimentConfig) -> None:
    cfg = dataclasses.replace(tiny_cfg.action_expert, use_latent=False)
    ds = SyntheticAgentDataset(8, cfg.dims)
    expert = ActionExpert(cfg, ds.fit_normalizer())
    with pytest.raises(ValueError, match="prior"):
        CLSDPAgent(expert, ContextualizerPrior(tiny_cfg.contextualizer))
    agent = CLSDPAgent(expert, None)
    batch = next(iter(DataLoader(ds, batch_size=2)))
    assert agent.generate_actions(batch).shape == (2, 8, 8)
