"""Contextualizer: shapes, the closed-form KL, the beta schedule and the decoder's inputs."""

import torch
from torch.distributions import Normal, kl_divergence
from torch.utils.data import DataLoader

from clsdp.config import ExperimentConfig
from clsdp.constants import OBS_IMAGE, OBS_STATE, PRIV_FUTURE_IS_PAD, PRIV_FUTURE_STATES
from clsdp.models.contextualizer import Contextualizer, gaussian_kl, kl_beta_at
from clsdp.training.synthetic import SyntheticAgentDataset


def _model_and_batch(cfg: ExperimentConfig, b: int = 4) -> tuple[Contextualizer, dict]:
    ds = SyntheticAgentDataset(16, cfg.dims, agent_index=0)
    model = Contextualizer(cfg.contextualizer, ds.fit_normalizer()).eval()
    return model, next(iter(DataLoader(ds, batch_size=b)))


def test_gaussian_kl_matches_torch_distributions() -> None:
    g = torch.Generator().manual_seed(0)
    mu_q, mu_p, ls_q, ls_p = (torch.randn(6, 5, generator=g) for _ in range(4))
    ref = kl_divergence(Normal(mu_q, ls_q.exp()), Normal(mu_p, ls_p.exp())).sum(-1)
    assert torch.allclose(gaussian_kl(mu_q, ls_q, mu_p, ls_p), ref, atol=1e-5)


def test_kl_is_zero_when_residual_is_zero_and_sigmas_match() -> None:
    mu_p, ls_p = torch.randn(3, 7), torch.randn(3, 7)
    mu_e = torch.zeros_like(mu_p)
    assert torch.allclose(gaussian_kl(mu_p + mu_e, ls_p, mu_p, ls_p), torch.zeros(3), atol=1e-6)


def test_beta_warms_up_linearly_over_forty_percent(tiny_cfg: ExperimentConfig) -> None:
    c = tiny_cfg.contextualizer
    assert kl_beta_at(0, 100, c) == 0.0
    assert abs(kl_beta_at(20, 100, c) - 0.05) < 1e-9
    assert kl_beta_at(40, 100, c) == kl_beta_at(99, 100, c) == 0.1


def test_module_shapes_and_attention_maps(tiny_cfg: ExperimentConfig) -> None:
    model, batch = _model_and_batch(tiny_cfg)
    mu, logsig, attention = model.prior(batch[OBS_IMAGE][:, -1], list(batch["instruction"]), return_attention=True)
    assert mu.shape == logsig.shape == (4, 8)
    slots = tiny_cfg.contextualizer.prior_encoders.max_text_tokens
    (weights,) = attention.maps  # each head's fused query over the text slots + 2x2 cells of a 32 px image
    heads = tiny_cfg.contextualizer.n_heads
    assert weights.shape == (4, heads, slots + 4) and attention.num_text == slots
    assert torch.allclose(weights.sum(-1), torch.ones(4, heads), atol=1e-5)
    assert torch.all(weights[:, :, :slots].transpose(1, 2)[~attention.text_valid] == 0)  # padded slots: no weight
    text, image = attention.masses()
    assert text.shape == image.shape == (1, 4) and torch.allclose(text + image, torch.ones(1, 4), atol=1e-5)
    head_text, _ = attention.head_masses()
    assert head_text.shape == (1, 4, heads) and torch.allclose(head_text.mean(-1), text)
    assert torch.all(text > 0) and torch.all(image > 0)  # the query attends over both modalities
    future = batch[PRIV_FUTURE_STATES]
    mu_e, ls_e = model.kinematics_encoder(future, torch.zeros(4, 8, dtype=torch.bool))
    assert mu_e.shape == ls_e.shape == (4, 8)
    assert model.decode(batch, mu).shape == (4, 2, 8, 9)
    loss, metrics = model(batch, kl_beta=0.1)
    assert loss.ndim == 0 and {"recon", "kld", "beta", "loss"} <= metrics.keys()


def test_decoder_reads_only_own_state_and_z(tiny_cfg: ExperimentConfig) -> None:
    model, batch = _model_and_batch(tiny_cfg)
    z = torch.randn(4, 8)
    out = model.decode(batch, z)
    others = dict(batch)
    future = batch[PRIV_FUTURE_STATES].clone()
    future[:, 1] += 5.0  # the other agent's states (current = first future step and later)
    others[PRIV_FUTURE_STATES] = future
    others[OBS_IMAGE] = torch.rand_like(batch[OBS_IMAGE])
    assert torch.equal(model.decode(others, z), out)
    own = dict(batch)
    own[OBS_STATE] = batch[OBS_STATE] + 0.5
    assert not torch.allclose(model.decode(own, z), out)
    assert not torch.allclose(model.decode(batch, z + 1.0), out)


def test_padded_future_steps_do_not_change_the_loss(tiny_cfg: ExperimentConfig) -> None:
    model, batch = _model_and_batch(tiny_cfg)
    batch[PRIV_FUTURE_IS_PAD][:, -3:] = True
    torch.manual_seed(0)
    loss = model(batch, kl_beta=0.1)[0]
    changed = dict(batch)
    changed[PRIV_FUTURE_STATES] = batch[PRIV_FUTURE_STATES].clone()
    changed[PRIV_FUTURE_STATES][:, :, -3:] += 10.0
    torch.manual_seed(0)
    assert torch.allclose(model(changed, kl_beta=0.1)[0], loss, atol=1e-6)
    changed[PRIV_FUTURE_STATES][:, :, 0] += 1.0  # a valid step does count
    torch.manual_seed(0)
    assert not torch.allclose(model(changed, kl_beta=0.1)[0], loss)


def test_loss_terms_are_per_sample_sums_and_latent_usage_is_reported(tiny_cfg: ExperimentConfig) -> None:
    from clsdp.models.contextualizer import reconstruction_error

    model, batch = _model_and_batch(tiny_cfg)
    recon, target = torch.zeros(2, 2, 3, 4), torch.ones(2, 2, 3, 4)
    is_pad = torch.tensor([[False, False, True], [False, False, False]])
    assert reconstruction_error(recon, target, is_pad).tolist() == [16.0, 24.0]  # 2 agents x valid steps x 4
    model.train()
    assert "active_dims" not in model(batch, kl_beta=0.1)[1]  # diagnostics cost decodes: evaluation only
    model.eval()
    metrics = model(batch, kl_beta=0.1)[1]
    assert {"active_dims", "kld_max_dim", "recon_z_zero", "recon_prior_mean"} <= metrics.keys()
    assert 0 <= metrics["active_dims"] <= tiny_cfg.contextualizer.latent_dim


def test_prior_shifts_its_image_only_while_training(tiny_cfg: ExperimentConfig) -> None:
    import dataclasses

    import pytest

    from clsdp.models.contextualizer import ContextualizerPrior

    _, batch = _model_and_batch(tiny_cfg)
    image, text = batch[OBS_IMAGE][:, -1], list(batch["instruction"])
    for shift in (0, 2):
        cfg = dataclasses.replace(tiny_cfg.contextualizer, dropout=0.0, prior_random_shift=shift)
        prior = ContextualizerPrior(cfg)
        with torch.no_grad():
            trained = prior.train()(image, text)[0]
            deployed = prior.eval()(image, text)[0]
            again = prior(image, text)[0]
        assert torch.equal(deployed, again)  # deployment reads the image as it is
        assert torch.allclose(trained, deployed, atol=1e-6) == (shift == 0)
    with pytest.raises(ValueError, match="prior_random_shift"):
        dataclasses.replace(tiny_cfg.contextualizer, prior_random_shift=-1)
