"""`run_bench` reports the agreed figures; `clsdp info` counts parameters per module for both presets."""

import json

import pytest

from clsdp.commands import info_command as run
from clsdp.config import PRESETS
from clsdp.info import InfoArgs, info_report, parameter_counts
from clsdp.speed.train import run_bench


def test_run_bench_reports_training_and_inference_figures() -> None:
    out = run_bench("cpu", batch_size=4, train_steps=1, warmup_steps=0, ddim_steps=2, repeats=1)
    assert out["prior_encoder_name"] == PRESETS["cpu"]().prior_encoder_name
    assert out["train_samples_per_s"] > 0 and out["ddpm100_ms_per_chunk"] > out["ddim2_ms_per_chunk"] > 0
    assert out["image_size"] == PRESETS["cpu"]().dims.image_size


def test_run_bench_builds_the_policy_at_a_recipes_image_size() -> None:
    out = run_bench("cpu", batch_size=2, train_steps=1, warmup_steps=0, ddim_steps=1, repeats=1, image_size=96)
    assert out["image_size"] == 96 and out["train_samples_per_s"] > 0


@pytest.mark.parametrize("preset", ["cpu", "paper"])
def test_parameter_counts(preset: str) -> None:
    counts = parameter_counts(PRESETS[preset]())
    total = counts["contextualizer (total)"]
    parts = [v for k, v in counts.items() if k.startswith("contextualizer.")]
    assert sum(p["trainable"] + p["frozen"] for p in parts) == total["trainable"] + total["frozen"]
    assert counts["action_expert (total)"]["frozen"] == 0
    if preset == "paper":  # SigLIP ViT-B/16: ~93M vision + ~110M text parameters, all frozen
        assert 90e6 < counts["contextualizer.prior.image_encoder"]["frozen"] < 95e6
        assert counts["contextualizer.prior.image_encoder"]["trainable"] == 0
    else:  # the scratch ResNet of the cpu preset is trained
        assert counts["contextualizer.prior.image_encoder"]["trainable"] > 0


def test_info_cli_prints_json(capsys: pytest.CaptureFixture[str]) -> None:
    run(["--preset", "cpu", "--json"])
    report = json.loads(capsys.readouterr().out)
    assert "offline-minilm-l6" in report["cpu"]["prior_encoder_name"]
    teams = report["cpu"]["teams"]
    dp = [teams["dp"][f"N={n}"]["trainable"] for n in (2, 3, 4)]
    large = [teams["large_dp"][f"N={n}"]["trainable"] for n in (2, 3, 4)]
    assert dp[0] < dp[1] < dp[2] and all(lg > d for lg, d in zip(large, dp, strict=True))
    assert teams["large_dp"]["N=2"]["sizes"] == {"unet_down_dims": [192, 384], "image_feature_dim": 64}
    per_agent = [teams["wo_cls"][f"N={n}"]["trainable"] for n in (2, 3, 4)]
    assert per_agent[1] * 2 == per_agent[0] * 3 and per_agent[2] == 2 * per_agent[0]  # N copies of one policy
    assert teams["clsdp"]["N=2"]["frozen"] > 0 and teams["clsdp"]["N=2"]["training_only"] > 0
    assert report["cpu"]["paper"] == []


def test_paper_preset_matches_the_sizes_table_iii_implies() -> None:
    """Within 10% of every size the paper's success-per-parameter figures imply (docs/parameters.md)."""
    report = info_report(InfoArgs(preset="paper"))["paper"]
    checked = {(row["method"], row["what"]): row["ratio"] for row in report["paper"]}
    assert len(checked) == 4
    assert all(0.9 <= ratio <= 1.1 for ratio in checked.values()), checked
