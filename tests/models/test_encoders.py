"""Encoders: ResNet-18-GN layout and shapes, frozen text encoder, SigLIP path via a tiny saved model."""

from pathlib import Path

import pytest
import torch
from safetensors.torch import load_file

from clsdp.config import ImageHeadConfig, PriorEncoderConfig, ResNetConfig
from clsdp.models.encoders import (
    ImageFeatureEncoder,
    ResNet18GN,
    SpatialSoftmax,
    build_prior_encoders,
    pretrained_prefixes,
    random_shift,
)
from helpers.tiny import save_tiny_siglip


def test_resnet18gn_matches_resnet18_parameter_count_and_shapes() -> None:
    net = ResNet18GN(ResNetConfig(width=64))
    # torchvision resnet18 has 11,689,512 parameters, of which the 1000-way fc holds 513,000;
    # GroupNorm has exactly BatchNorm's affine parameters.
    assert sum(p.numel() for p in net.parameters()) == 11_689_512 - 513_000
    assert not any(isinstance(m, torch.nn.BatchNorm2d) for m in net.modules())
    assert net(torch.rand(2, 3, 64, 64)).shape == (2, 512, 2, 2)
    small = ResNet18GN(ResNetConfig(width=16, stem_pool=False))
    assert small(torch.rand(2, 3, 64, 64)).shape == (2, 128, 4, 4)


def test_image_feature_encoder_shape() -> None:
    enc = ImageFeatureEncoder(ResNetConfig(width=16), feature_dim=24)
    assert enc(torch.rand(5, 3, 32, 32)).shape == (5, 24)


def test_frozen_text_encoder_is_frozen_and_cached(tiny_text_dir: Path) -> None:
    cfg = PriorEncoderConfig(kind="minilm+scratch-resnet", pretrained_path=str(tiny_text_dir), max_text_tokens=8)
    image_enc, text_enc = build_prior_encoders(cfg)
    text_enc.train()
    assert not text_enc.training and not any(p.requires_grad for p in text_enc.parameters())
    tokens, valid = text_enc(["lift the pot", "open the drawer now please", "lift the pot"])
    assert tokens.shape == (3, 8, 32) and valid.shape == (3, 8)
    assert torch.equal(tokens[0], tokens[2]) and valid[0].sum() < valid[1].sum()
    assert image_enc(torch.rand(2, 3, 32, 32)).shape == (2, 4, 128)  # 2x2 cells of a 32 px image


def test_siglip_prior_encoders_load_from_a_saved_tiny_model(tmp_path: Path) -> None:
    folder = save_tiny_siglip(tmp_path / "siglip")
    cfg = PriorEncoderConfig(kind="siglip", pretrained_path=str(folder), max_text_tokens=16)
    image_enc, text_enc = build_prior_encoders(cfg)
    images = torch.rand(2, 3, 48, 48)  # resized to SigLIP's 32 px inside
    patches = image_enc(images)
    assert patches.shape == (2, 16, 32)  # (32 / 8)^2 patches
    tokens, valid = text_enc(["pick up the cube", "stack"])
    assert tokens.shape == (2, 16, 32) and valid.dtype == torch.bool
    again_image, again_text = build_prior_encoders(cfg)
    assert torch.equal(again_image(images), patches)
    assert torch.equal(again_text(["pick up the cube", "stack"])[0], tokens)
    saved = load_file(str(folder / "model.safetensors"))
    for enc, key in ((image_enc, "embeddings.patch_embedding.weight"), (text_enc, "embeddings.token_embedding.weight")):
        loaded = next(v for k, v in enc.model.state_dict().items() if k.endswith(key))
        tower = "vision_model." if enc is image_enc else "text_model."
        assert torch.equal(loaded, saved[tower + key])  # the pretrained weights, not a random init
    holder = torch.nn.ModuleDict({"image": image_enc, "text": text_enc})
    assert sorted(pretrained_prefixes(holder)) == ["image.", "text."]
    assert "siglip" in cfg.name


def test_missing_pretrained_weights_give_a_clear_error(tmp_path: Path) -> None:
    cfg = PriorEncoderConfig(kind="siglip", pretrained_path=str(tmp_path / "no-such-siglip"))
    with pytest.raises(FileNotFoundError, match="not found locally"):
        build_prior_encoders(cfg)


def test_an_instruction_longer_than_the_token_limit_is_refused(tiny_text_dir: Path) -> None:
    cfg = PriorEncoderConfig(kind="minilm+scratch-resnet", pretrained_path=str(tiny_text_dir), max_text_tokens=4)
    _, text_enc = build_prior_encoders(cfg)
    with pytest.raises(ValueError, match="max_text_tokens = 4"):
        text_enc(["open the drawer now please"])


def test_no_task_phrasing_is_truncated_by_the_cpu_preset() -> None:
    from transformers import AutoTokenizer

    from clsdp.config import cpu_preset
    from clsdp.envs.instructions import SPLITS, TASK_NAMES, phrasings
    from clsdp.models.encoders import resolve_pretrained_path

    enc = cpu_preset().contextualizer.prior_encoders
    tokenizer = AutoTokenizer.from_pretrained(resolve_pretrained_path(enc.pretrained_path))
    longest = max(len(tokenizer(p)["input_ids"]) for t in TASK_NAMES for s in SPLITS for p in phrasings(t, s))
    assert longest <= enc.max_text_tokens


def test_spatial_softmax_returns_expected_keypoint_coordinates() -> None:
    pool = SpatialSoftmax(channels=1, keypoints=1)
    torch.nn.init.ones_(pool.keypoints.weight)
    torch.nn.init.zeros_(pool.keypoints.bias)
    fmap = torch.full((1, 1, 5, 5), -1e4)
    fmap[0, 0, 4, 0] = 1e4  # all mass on the bottom-left cell
    assert torch.allclose(pool(fmap), torch.tensor([[-1.0, 1.0]]))  # (x, y) in [-1, 1]


def test_random_shift_takes_each_images_window_at_its_drawn_offset() -> None:
    """Equal to indexing every pixel of the padded batch at (dy + row, dx + col), with the same draws."""
    images = torch.rand(5, 4, 9, 7)
    torch.manual_seed(3)
    shifted = random_shift(images, 3)
    torch.manual_seed(3)
    dx, dy = torch.randint(0, 7, (2, 5))
    padded = torch.nn.functional.pad(images, (3, 3, 3, 3), mode="replicate")
    for b in range(5):
        assert torch.equal(shifted[b], padded[b, :, dy[b]:dy[b] + 9, dx[b]:dx[b] + 7])


def test_random_shift_moves_images_only_in_training() -> None:
    torch.manual_seed(0)  # the shifts are random: pin them
    images = torch.rand(4, 3, 16, 16)
    shifted = random_shift(images, 2)
    assert shifted.shape == images.shape and not torch.equal(shifted, images)
    enc = ImageFeatureEncoder(ResNetConfig(width=16, stem_pool=True, num_stages=2), 8,
                              ImageHeadConfig(pool="spatial_softmax", num_keypoints=4, random_shift=2)).eval()
    assert torch.equal(enc(images), enc(images))  # no augmentation at evaluation
    assert enc.backbone(images).shape == (4, 32, 2, 2)  # stride 8 (stem 2, pool 2, one stride-2 stage)
    assert ResNetConfig(width=16, stem_pool=True, num_stages=2).stride == 8
