"""EMA swap-in/restore, and the presets' JSON round-trip and honest encoder names."""

import pytest
import torch

from clsdp.config import PRESETS, from_dict, to_dict
from clsdp.training.config import EMAConfig
from clsdp.training.ema import EMA, ema_weights


def test_ema_weights_swaps_in_and_restores() -> None:
    model = torch.nn.Linear(3, 2)
    model.register_buffer("stat", torch.ones(2))
    ema = EMA(model, EMAConfig(power=1.0))
    with torch.no_grad():
        model.weight.add_(1.0)
        model.stat.mul_(5.0)
    ema.update(model, step=1)  # decay = 1 - 2**-1 = 0.5
    trained = model.weight.detach().clone()
    with ema_weights(model, ema):
        assert torch.allclose(model.weight, trained - 0.5)
        assert torch.equal(model.stat, torch.full((2,), 5.0))  # buffers are the live ones
    assert torch.equal(model.weight, trained)
    assert set(ema.state_dict()) == {"weight", "bias"}


def test_disabled_ema_tracks_the_weights() -> None:
    assert EMAConfig(enabled=False).decay(10) == 0.0
    assert EMAConfig(max_decay=0.9).decay(10**6) == 0.9


@pytest.mark.parametrize("name", list(PRESETS))
def test_presets_round_trip_and_name_their_encoders(name: str) -> None:
    cfg = PRESETS[name]()
    assert from_dict(to_dict(cfg)) == cfg
    assert cfg.dims.history == 3 and cfg.dims.horizon == 8 and cfg.dims.n_action_steps == 6
    assert cfg.action_expert.diffusion.num_train_timesteps == 100 and cfg.stage2.lr == 1e-4
    if name == "cpu":
        assert "siglip" not in cfg.prior_encoder_name and "offline-minilm-l6" in cfg.prior_encoder_name
        assert "scratch" in cfg.prior_encoder_name
    else:
        assert cfg.prior_encoder_name.startswith("siglip[google/siglip-base-patch16-224]")
        assert cfg.contextualizer.latent_dim == 256 and cfg.stage1.batch_size == 512 and cfg.stage2.batch_size == 32
    with pytest.raises(ValueError, match="latent_dim"):
        from_dict({**to_dict(cfg), "action_expert": {**to_dict(cfg)["action_expert"], "latent_dim": 3}})
