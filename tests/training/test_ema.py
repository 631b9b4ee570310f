"""EMA swap-in/restore, and a disabled or capped EMA's decay."""

import torch

from clsdp.config.training import EMAConfig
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
