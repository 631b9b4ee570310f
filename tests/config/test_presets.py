"""The presets' JSON round-trip and honest encoder names, and `--override` of dotted config fields."""

import re

import pytest

from clsdp.config import PRESETS, from_dict, to_dict


@pytest.mark.parametrize("name", list(PRESETS))
def test_presets_round_trip_and_name_their_encoders(name: str) -> None:
    cfg = PRESETS[name]()
    assert from_dict(to_dict(cfg)) == cfg
    assert cfg.dims.history == 3 and cfg.dims.horizon == 8 and cfg.dims.n_action_steps == 6
    assert cfg.action_expert.diffusion.num_train_timesteps == 100
    if name == "cpu":
        assert "siglip" not in cfg.prior_encoder_name and "offline-minilm-l6" in cfg.prior_encoder_name
        assert "scratch" in cfg.prior_encoder_name
        # the recipe that learns here (docs/learning.md): x0 prediction deployed with DDIM-10, lr 3e-4
        diffusion = cfg.action_expert.diffusion
        assert (diffusion.prediction_type, diffusion.sampler, diffusion.num_inference_steps) == ("sample", "ddim", 10)
        assert cfg.stage2.lr == 3e-4 and cfg.stage2.eval_every > 0
    else:
        assert cfg.stage2.lr == 1e-4 and cfg.action_expert.diffusion.sampler == "ddpm"
        assert cfg.prior_encoder_name.startswith("siglip[google/siglip-base-patch16-224]")
        assert cfg.contextualizer.latent_dim == 256 and cfg.stage1.batch_size == 512 and cfg.stage2.batch_size == 32
    with pytest.raises(ValueError, match="latent_dim"):
        from_dict({**to_dict(cfg), "action_expert": {**to_dict(cfg)["action_expert"], "latent_dim": 3}})


def test_overrides_change_dotted_fields_and_name_bad_ones() -> None:
    from clsdp.config import apply_overrides, cpu_preset

    cfg = apply_overrides(cpu_preset(), ["action_expert.diffusion.prediction_type=epsilon", "stage2.lr=1e-3"])
    assert cfg.action_expert.diffusion.prediction_type == "epsilon" and cfg.stage2.lr == 1e-3
    with pytest.raises(ValueError, match="no field 'lrr' in stage2"):
        apply_overrides(cpu_preset(), ["stage2.lrr=1"])
    with pytest.raises(ValueError, match="not of the form"):
        apply_overrides(cpu_preset(), ["stage2.lr"])
    with pytest.raises(ValueError, match="n_action_steps"):  # the configs' own checks still run
        apply_overrides(cpu_preset(), ["action_expert.dims.n_action_steps=9", "contextualizer.dims.n_action_steps=9"])


@pytest.mark.parametrize(("override", "expected"), [
    ("action_expert.diffusion.prediction_type=bogus", "takes one of 'epsilon', 'sample', not 'bogus'"),  # was: trained
    ("stage2.lr=abc", "stage2.lr takes a number, not 'abc'"),  # was: a TypeError traceback
    ("stage2.ema.power=abc", "stage2.ema.power takes a number, not 'abc'"),  # was: a traceback after training began
    ("stage2.steps=1.5", "stage2.steps takes an integer, not 1.5"),
    ("stage2.cache_images=1", "stage2.cache_images takes true or false, not 1"),
])
def test_an_override_of_the_wrong_type_or_choice_is_refused_naming_the_field(override: str, expected: str) -> None:
    from clsdp.config import apply_overrides, cpu_preset

    with pytest.raises(ValueError, match=re.escape(expected)):
        apply_overrides(cpu_preset(), [override])


def test_an_override_of_an_optional_field_takes_null_and_its_type() -> None:
    from clsdp.config import apply_overrides, cpu_preset

    cfg = apply_overrides(cpu_preset(), ["stage2.epochs=null", "stage1.epochs=3"])
    assert cfg.stage2.epochs is None and cfg.stage1.epochs == 3
