"""GauDP-lite's models on synthetic batches: loss, gradients, sampling shapes, deployment windows, what
each variant reads (Local its own camera only); and, on the real LiftBarrier geometry store, how much
the shared-field variant's fused view of agent 0 reads agent 1's camera."""

import dataclasses
from pathlib import Path

import pytest
import torch

from clsdp.config import ExperimentConfig, ResNetConfig
from clsdp.config.models import ActionExpertConfig, GauDPLiteConfig
from clsdp.constants import (
    ACTION,
    ACTION_IS_PAD,
    AGENT_ID,
    OBS_CAMERA_INTRINSIC,
    OBS_CAMERA_POSE,
    OBS_DEPTH,
    OBS_IMAGE,
    OBS_STATE,
)
from clsdp.methods import get_method
from clsdp.models.centralized import joint_normalizer_dims
from clsdp.models.gaudp_lite import (
    GAUDP_OBS_KEYS,
    GauDPLitePolicy,
    GlobalGauDPLite,
    LocalGauDPLite,
    SharedFieldGauDPLite,
)
from clsdp.models.gaussian_splat import Gaussians, scale_intrinsics, splat
from clsdp.normalizer import Normalizer
from clsdp.training.data import open_training_data
from helpers.geometry_store import GeometryStore

B, N, S = 2, 2, 32
GAUSSIANS = GauDPLiteConfig(gaussian_feature_dim=4, fused_channels=16)


@pytest.fixture()
def expert(tiny_cfg: ExperimentConfig) -> ActionExpertConfig:
    """The tiny action expert with an 8 x 8 feature map at 32 px and no latent."""
    trunk = ResNetConfig(width=16, stem_pool=False, num_stages=2)
    return dataclasses.replace(tiny_cfg.action_expert, use_latent=False, image_encoder=trunk)


def _camera(x: float) -> torch.Tensor:
    """A camera at (x, 0, 0) looking along +z (OpenCV axes = world axes)."""
    pose = torch.eye(4)
    pose[0, 3] = x
    return pose


def _batch(dims, action_dim: int, generator: torch.Generator) -> dict:
    k = torch.tensor([[28.0, 0.0, 15.5], [0.0, 28.0, 15.5], [0.0, 0.0, 1.0]])
    steps, h = dims.history, dims.horizon
    return {
        OBS_IMAGE: torch.rand(B, N, steps, 3, S, S, generator=generator),
        OBS_DEPTH: 0.8 + 0.4 * torch.rand(B, N, steps, 1, S, S, generator=generator),
        OBS_CAMERA_INTRINSIC: k.expand(B, N, 3, 3), OBS_CAMERA_POSE: torch.stack([_camera(0.0), _camera(0.2)]).expand(B, N, 4, 4),
        OBS_STATE: torch.randn(B, N, steps, dims.state_dim, generator=generator),
        AGENT_ID: torch.tensor([0, 1]),
        ACTION: torch.randn(B, h, action_dim, generator=generator), ACTION_IS_PAD: torch.zeros(B, h, dtype=torch.bool),
    }


def test_global_gaudp_lite_trains_every_module_and_samples_the_joint_chunk(expert: ActionExpertConfig) -> None:
    torch.manual_seed(0)
    model = GlobalGauDPLite(expert, GAUSSIANS, Normalizer.identity(joint_normalizer_dims(expert)))
    batch = _batch(expert.dims, N * expert.dims.action_dim, torch.Generator().manual_seed(0))
    loss, metrics = model(batch)
    loss.backward()
    assert torch.isfinite(loss) and metrics["loss"] == pytest.approx(loss.item())
    assert all(p.grad is not None for p in model.parameters())
    assert len(model.fusion) == N
    noise = torch.randn(B, expert.dims.horizon, N * expert.dims.action_dim)
    model.eval()
    with torch.no_grad():
        a, b = (model.generate_actions(batch, torch.Generator().manual_seed(0), noise.clone()) for _ in range(2))
    assert a.shape == (B, expert.dims.horizon, N * expert.dims.action_dim) and torch.allclose(a, b)


def _own(batch: dict, agent: int) -> dict:
    """Agent `agent`'s own window of an all-view batch (its camera, depth, K, pose and qpos)."""
    return {**{k: batch[k][:, agent] for k in GAUDP_OBS_KEYS}, ACTION: batch[ACTION], ACTION_IS_PAD: batch[ACTION_IS_PAD]}


def test_local_gaudp_lite_reads_its_own_camera_only(expert: ActionExpertConfig) -> None:
    """Trained on an agent's own window, every module gets a gradient; the policy's action depends on its
    own image, and an all-view batch (another agent's camera) is refused."""
    torch.manual_seed(0)
    model = LocalGauDPLite(expert, GAUSSIANS, Normalizer.identity(expert.dims.normalizer_dims()))
    batch = _batch(expert.dims, expert.dims.action_dim, torch.Generator().manual_seed(1))
    own = _own(batch, 0)
    own[OBS_IMAGE].requires_grad_(True)
    model.compute_loss(own).backward()
    assert own[OBS_IMAGE].grad.abs().sum() > 0
    assert all(p.grad is not None for p in model.parameters())
    assert len(model.fusion) == 1
    with pytest.raises(ValueError, match="reads an agent's own window"):
        model.compute_loss(batch)


def test_shared_field_gaudp_lite_reads_the_other_agents_camera_through_the_gaussians(expert: ActionExpertConfig) -> None:
    torch.manual_seed(0)
    model = SharedFieldGauDPLite(expert, GAUSSIANS, Normalizer.identity(expert.dims.normalizer_dims()))
    batch = _batch(expert.dims, expert.dims.action_dim, torch.Generator().manual_seed(1))
    batch[OBS_IMAGE].requires_grad_(True)
    model.compute_loss(batch).backward()
    grad = batch[OBS_IMAGE].grad  # (B, N, L, 3, S, S)
    assert grad[0, 1].abs().sum() > 0 and grad[1, 0].abs().sum() > 0  # each sample's other agent
    assert len(model.fusion) == 1
    with torch.no_grad():
        assert model.generate_actions(batch).shape == (B, expert.dims.horizon, expert.dims.action_dim)


def test_the_policies_act_from_per_step_views(expert: ActionExpertConfig) -> None:
    """Global and shared-field from every agent's view at each step (B, N, ...), Local from its own (B, ...)."""
    dims = expert.dims
    own_normalizer = Normalizer.identity(dims.normalizer_dims())
    policies = {
        "global": GauDPLitePolicy(GlobalGauDPLite(expert, GAUSSIANS, Normalizer.identity(joint_normalizer_dims(expert)))),
        "shared": GauDPLitePolicy(SharedFieldGauDPLite(expert, GAUSSIANS, own_normalizer)),
        "local": GauDPLitePolicy(LocalGauDPLite(expert, GAUSSIANS, own_normalizer)),
    }
    batch = _batch(dims, dims.action_dim, torch.Generator().manual_seed(2))
    step = {k: batch[k][:, :, -1] for k in (OBS_IMAGE, OBS_DEPTH, OBS_STATE)}  # (B, N, ...)
    step.update({k: batch[k] for k in (OBS_CAMERA_INTRINSIC, OBS_CAMERA_POSE, AGENT_ID)})
    own_step = {k: v[:, 0] for k, v in step.items() if k != AGENT_ID}  # agent 0's own view (B, ...)
    assert policies["local"].observation_keys == GAUDP_OBS_KEYS
    for name, policy in policies.items():
        assert set(GAUDP_OBS_KEYS) <= set(policy.observation_keys)
        policy.reset()
        action = policy.select_action(own_step if name == "local" else step, torch.Generator().manual_seed(0))
        assert action.shape == (B, N * dims.action_dim if name == "global" else dims.action_dim)


def _liftbarrier_batch(store: Path, dims) -> dict:
    """Ten training windows of the real store, spread over the episode, with agent 0's action (B = 10)."""
    spec = get_method("gaudp_lite_shared")
    train = open_training_data(store, spec.data_view, 0, dims, observation_keys=spec.dataset_keys).train
    samples = [train[i] for i in range(0, len(train), len(train) // 10)][:10]
    return {k: torch.stack([x[k] for x in samples]) for k, v in samples[0].items() if torch.is_tensor(v)}


def test_shared_field_fused_view_of_agent_0_reads_agent_1s_image(
    expert: ActionExpertConfig, liftbarrier_geometry_store: GeometryStore
) -> None:
    """The same noise image in place of agent 1's view moves agent 0's fused features (mean abs) by
    7.0 % of what it does in place of agent 0's own (seed 0, measured; 4 to 9 % over seeds 0-3);
    1.0 % with the hard z-buffer and unembedded splat this replaced. Agent 0's own image also drives
    its local map, and agent 1 sees only part of agent 0's scene (the two head cameras face each
    other across the barrier), so the ratio stays far below 1."""
    torch.manual_seed(0)
    model = SharedFieldGauDPLite(expert, GAUSSIANS, Normalizer.identity(expert.dims.normalizer_dims())).eval()
    batch = _liftbarrier_batch(liftbarrier_geometry_store.store, expert.dims)
    noise = torch.rand(batch[OBS_IMAGE][:, 0].shape, generator=torch.Generator().manual_seed(0))  # (B, L, 3, s, s)
    with torch.no_grad():
        targets = model.targets(batch)
        assert (targets == 0).all()
        clean = model.fused_features(batch, targets)  # (B, 1, L, F)
        change = []
        for agent in (0, 1):
            images = batch[OBS_IMAGE].clone()
            images[:, agent] = noise
            change.append((model.fused_features({**batch, OBS_IMAGE: images}, targets) - clean).abs().mean().item())
    assert change[1] > 0.04 * change[0]


def test_most_of_agent_1s_gaussians_in_agent_0s_view_reach_its_splat(
    expert: ActionExpertConfig, liftbarrier_geometry_store: GeometryStore
) -> None:
    """Of agent 1's Gaussians (last history frame, ten windows) that land in agent 0's camera, the
    share that survive the splat's occlusion: 43 % of 331 at the default tolerance of one footprint
    (measured; 81 % at two), 5.4 % with a hard z-buffer, where agent 0's own Gaussians of the same
    surfaces hide them."""
    torch.manual_seed(0)
    model = SharedFieldGauDPLite(expert, GAUSSIANS, Normalizer.identity(expert.dims.normalizer_dims())).eval()
    batch = _liftbarrier_batch(liftbarrier_geometry_store.store, expert.dims)
    views = [batch[k][:, :, -1] for k in (OBS_IMAGE, OBS_DEPTH)]  # (B, N, c, s, s) the last frame
    intrinsic, pose = batch[OBS_CAMERA_INTRINSIC], batch[OBS_CAMERA_POSE]  # (B, N, k, k)
    b, s = intrinsic.shape[0], views[0].shape[-1]
    with torch.no_grad():
        local, g = model.view_encoder(*(x.flatten(0, 1) for x in (*views, intrinsic, pose)))  # (B*N, ...)
    h, w = local.shape[-2:]
    n_g = N * h * w
    # every agent's Gaussians of a window in one scene (B, N*G), each carrying its own one-hot index
    scene = Gaussians(centres=g.centres.reshape(b, n_g, 3), scale=g.scale.reshape(b, n_g),
                      opacity=g.opacity.reshape(b, n_g), values=torch.eye(n_g).expand(b, n_g, n_g),
                      valid=g.valid.reshape(b, n_g))
    of_agent_1 = torch.arange(n_g) >= h * w
    k0 = scale_intrinsics(intrinsic[:, 0], h / s)

    def drawn(gaussians: Gaussians, tolerance: float) -> torch.Tensor:
        out = splat(gaussians, k0, pose[:, 0], (h, w), GAUSSIANS.splat_radius, tolerance, GAUSSIANS.near)
        return out.values.amax(dim=(2, 3))[:, of_agent_1] > 0  # (B, G) agent 1's Gaussians drawn anywhere

    in_view = drawn(dataclasses.replace(scene, valid=scene.valid & of_agent_1), float("inf")).sum()
    survive = {tol: drawn(scene, tol).sum() / in_view for tol in (0.0, GAUSSIANS.depth_tolerance)}
    assert in_view > 100
    assert survive[GAUSSIANS.depth_tolerance] > 0.35 and survive[0.0] < 0.15
