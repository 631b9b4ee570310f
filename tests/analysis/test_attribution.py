"""Integrated Gradients on tiny untrained policies: map shape, completeness, determinism; every method
that reads the image window is attributed from its spec's data view, the others are refused."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import pytest
import torch

from clsdp.analysis.attribution import attribute, baseline_images, check_attributable, chunk_target
from clsdp.analysis.attribution_study import AttributionArgs, check_args
from clsdp.config import ExperimentConfig, TaskDims
from clsdp.constants import INSTRUCTION, OBS_IMAGE, OBS_STATE
from clsdp.methods import METHODS, DeploySettings, MethodSpec, configure, get_method
from clsdp.methods.spec import DataView
from clsdp.models.policy import ChunkedPolicy
from clsdp.normalizer import Normalizer
from clsdp.speed.latency import synthetic_window

SMOOTH_TOLERANCE = 1e-4
"""Relative completeness error on a smooth (quadratic) policy: Gauss-Legendre integrates it exactly."""
MODEL_TOLERANCE = 0.01
"""Completeness error of the tiny diffusion policies relative to their target (the chunk is only
piecewise smooth in the image, since DDIM clips x0 to [-1, 1], so IG's integral is approximate)."""


class QuadraticPolicy(ChunkedPolicy):
    """A chunk whose every entry is (mean of the current image)^2 * 3: a smooth function of the image."""

    @property
    def model(self) -> torch.nn.Module:
        return torch.nn.Identity()

    def chunk(self, window: dict, generator: torch.Generator | None = None, noise: torch.Tensor | None = None):
        value = 3 * window[OBS_IMAGE][:, -1].flatten(1).mean(1) ** 2  # (B,)
        return value.view(-1, 1, 1).expand(-1, self.dims.horizon, 8)


def _policy(cfg: ExperimentConfig, method: str) -> tuple[ChunkedPolicy, MethodSpec]:
    spec = get_method(method)
    cfg = configure(cfg, method)
    cfg = dataclasses.replace(cfg, action_expert=dataclasses.replace(
        cfg.action_expert, diffusion=dataclasses.replace(cfg.action_expert.diffusion, sampler="ddim", num_inference_steps=3)))
    torch.manual_seed(0)
    model = spec.build(spec.policy_stage, cfg, Normalizer.identity(spec.normalizer_dims(cfg))).model.eval()
    return spec.make_policy(model, DeploySettings(latent_from="mean")), spec


def _window(cfg: ExperimentConfig, joint: bool) -> dict:
    d, g = cfg.dims, torch.Generator().manual_seed(1)
    n = (d.num_agents,) if joint else ()
    return {OBS_IMAGE: torch.rand(1, d.history, *n, 3, d.image_size, d.image_size, generator=g),
            OBS_STATE: torch.rand(1, d.history, *n, d.state_dim, generator=g), INSTRUCTION: ["lift the pot together"]}


@pytest.mark.parametrize("method", ["clsdp", "wo_cls", "dp"])
def test_maps_have_the_image_shape_and_sum_to_the_output_difference(tiny_cfg: ExperimentConfig, method: str) -> None:
    policy, spec = _policy(tiny_cfg, method)
    joint = spec.data_view is DataView.JOINT
    window = _window(tiny_cfg, joint)
    result = attribute(policy, window, agent=1 if joint else 0, spec=spec, ig_steps=64)
    size = tiny_cfg.dims.image_size
    assert result.heat.shape == (size, size) and (result.heat >= 0).all() and result.heat.sum() > 0
    assert result.completeness_error < MODEL_TOLERANCE * abs(result.target), result
    again = attribute(policy, window, agent=1 if joint else 0, spec=spec, ig_steps=64)
    assert again.target == result.target and (again.heat == result.heat).all()  # fixed noise: deterministic


@pytest.mark.parametrize("method", ["dense_2d", "gaudp_lite_shared"])
def test_a_deterministic_or_all_views_method_is_attributed_from_its_data_view(tiny_cfg: ExperimentConfig,
                                                                               method: str) -> None:
    policy, spec = _policy(tiny_cfg, method)
    window = synthetic_window(spec, policy, tiny_cfg.dims)  # (1, L, N, ...): every agent's view, agent 0's policy
    result = attribute(policy, window, agent=0, spec=spec, ig_steps=16)
    size = tiny_cfg.dims.image_size
    assert result.heat.shape == (size, size) and (result.heat >= 0).all() and result.heat.sum() > 0
    again = attribute(policy, window, agent=0, spec=spec, ig_steps=16)
    assert again.target == result.target and (again.heat == result.heat).all()


@pytest.mark.parametrize("method", [name for name, spec in METHODS.items() if OBS_IMAGE not in spec.observation_keys])
def test_a_method_that_reads_no_image_is_refused_by_name(method: str) -> None:
    with pytest.raises(ValueError, match=f"method '{method}' cannot be attributed: its policies read no "):
        check_attributable(get_method(method))
    args = AttributionArgs(task="LiftBarrier", checkpoint=(Path("no-such-run"),), method=(method,))
    with pytest.raises(ValueError, match=f"method '{method}' cannot be attributed"):
        check_args(args)  # before anything is loaded


def test_completeness_holds_on_a_smooth_policy() -> None:
    dims = TaskDims(image_size=8)
    policy = QuadraticPolicy(dims)
    window = {OBS_IMAGE: torch.rand(1, dims.history, 3, 8, 8, generator=torch.Generator().manual_seed(2))}
    result = attribute(policy, window, agent=0, spec=get_method("wo_cls"), target="gripper", ig_steps=16)
    assert result.relative_completeness_error < SMOOTH_TOLERANCE, result
    assert result.heat.shape == (8, 8) and result.baseline_target == 0.0


def test_targets_and_baselines() -> None:
    dims = TaskDims()
    chunk = torch.zeros(1, dims.horizon, 2 * 8)
    chunk[:, dims.executed_slice, 8:15] = 1.0  # agent 1's arm joints
    chunk[:, dims.executed_slice, 15] = 0.5  # agent 1's gripper
    assert chunk_target(chunk, dims, 1, True, "executed_norm").item() == pytest.approx((7 * dims.n_action_steps) ** 0.5)
    assert chunk_target(chunk, dims, 1, True, "gripper").item() == pytest.approx(0.5)
    assert chunk_target(chunk, dims, 0, True, "executed_norm").item() == 0.0
    arm = torch.full((1, 7), 1.0)
    assert chunk_target(chunk, dims, 1, True, "executed_motion", arm).item() == 0.0  # targets = current qpos
    with pytest.raises(ValueError, match="current arm qpos"):
        chunk_target(chunk, dims, 1, True, "executed_motion")
    images = torch.rand(1, 2, 3, 16, 16)
    assert torch.equal(baseline_images(images, "black"), torch.zeros_like(images))
    flat = torch.full((1, 1, 3, 16, 16), 0.3)
    assert torch.allclose(baseline_images(flat, "blur"), flat)
