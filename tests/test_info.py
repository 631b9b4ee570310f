"""`clsdp info`: parameters per module for both presets, every method's team for N = 2, 3, 4, and the
sizes the paper's Table III implies."""

import json

import pytest

from clsdp.commands import info_command as run
from clsdp.config import PRESETS
from clsdp.info import InfoArgs, info_report, parameter_counts
from clsdp.methods import configure, get_method


@pytest.mark.parametrize("preset", ["cpu", "paper"])
def test_info_lists_both_dp3_methods(capsys: pytest.CaptureFixture[str], preset: str) -> None:
    run(["--preset", preset, "--json"])
    teams = json.loads(capsys.readouterr().out)[preset]["teams"]
    xyz = [teams["dp3_xyz"][f"N={n}"] for n in (2, 3, 4)]
    rgb = [teams["dp3_xyzrgb"][f"N={n}"] for n in (2, 3, 4)]
    assert xyz[0]["trainable"] < xyz[1]["trainable"] < xyz[2]["trainable"]  # joint action and qpos widen
    assert all(r["trainable"] > x["trainable"] for r, x in zip(rgb, xyz, strict=True))  # the wider colour encoder
    assert all(t["frozen"] == 0 and t["training_only"] == 0 for t in xyz + rgb)
    assert xyz[0]["sizes"]["point_channels"] == 3 and rgb[0]["sizes"]["point_channels"] == 6
    down = [512, 1024, 2048] if preset == "paper" else [64, 128]
    assert xyz[0]["sizes"]["unet_down_dims"] == down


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


def test_info_lists_both_dense_policy_variants_for_two_to_four_agents() -> None:
    teams = info_report(InfoArgs(preset="cpu"))["cpu"]["teams"]
    for method in ("dense_2d", "dense_3d"):
        counts = [teams[method][f"N={n}"]["trainable"] for n in (2, 3, 4)]
        assert 0 < counts[0] < counts[1] < counts[2] and teams[method]["N=2"]["frozen"] == 0
    assert teams["dense_2d"]["N=2"]["sizes"]["levels"] == 3  # H = 8
    paper = configure(PRESETS["paper"](), "dense_3d")
    assert get_method("dense_3d").parameter_breakdown(paper)["sizes"]["d_model"] == 512  # the paper code's width


def test_info_lists_the_gaudp_lite_variants_for_two_to_four_agents() -> None:
    teams = info_report(InfoArgs(preset="cpu"))["cpu"]["teams"]
    for method in ("gaudp_lite_global", "gaudp_lite_local", "gaudp_lite_shared"):
        counts = [teams[method][f"N={n}"]["trainable"] for n in (2, 3, 4)]
        assert 0 < counts[0] < counts[1] < counts[2] and teams[method]["N=2"]["frozen"] == 0
    for method in ("gaudp_lite_local", "gaudp_lite_shared"):
        team = [teams[method][f"N={n}"]["trainable"] for n in (2, 3, 4)]
        assert team[1] * 2 == team[0] * 3  # N copies of one per-agent policy
    assert teams["gaudp_lite_local"]["N=2"]["trainable"] == teams["gaudp_lite_shared"]["N=2"]["trainable"]  # same layers
    assert teams["gaudp_lite_global"]["N=2"]["sizes"]["fused_channels"] == 32
