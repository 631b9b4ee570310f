"""`run_bench` (`clsdp bench train`) reports the agreed training and inference figures."""

from clsdp.config import PRESETS
from clsdp.speed.train import run_bench


def test_run_bench_reports_training_and_inference_figures() -> None:
    out = run_bench("cpu", batch_size=4, train_steps=1, warmup_steps=0, ddim_steps=2, repeats=1)
    assert out["prior_encoder_name"] == PRESETS["cpu"]().prior_encoder_name
    assert out["train_samples_per_s"] > 0 and out["ddpm100_ms_per_chunk"] > out["ddim2_ms_per_chunk"] > 0
    assert out["image_size"] == PRESETS["cpu"]().dims.image_size


def test_run_bench_builds_the_policy_at_a_recipes_image_size() -> None:
    out = run_bench("cpu", batch_size=2, train_steps=1, warmup_steps=0, ddim_steps=1, repeats=1, image_size=96)
    assert out["image_size"] == 96 and out["train_samples_per_s"] > 0
