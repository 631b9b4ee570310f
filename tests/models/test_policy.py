"""The decentralized policy wrapper: chunk queue on diffusion_policy's timeline, local keys only."""

import pytest
import torch

from clsdp.config import ExperimentConfig
from clsdp.config.dims import TaskDims
from clsdp.constants import INSTRUCTION, LOCAL_OBS_KEYS, OBS_IMAGE, OBS_STATE, PRIV_FUTURE_STATES
from clsdp.models.action_expert import ActionExpert, CLSDPAgent
from clsdp.models.contextualizer import ContextualizerPrior
from clsdp.models.policy import ChunkedPolicy, CLSDPPolicy
from clsdp.training.synthetic import SyntheticAgentDataset


class _CountingPolicy(ChunkedPolicy):
    """Chunk entry j = 100 * call + j, so the executed indices can be read off the actions."""

    def __init__(self, dims: TaskDims) -> None:
        super().__init__(dims)
        self.calls, self.windows = 0, []

    @property
    def model(self) -> torch.nn.Module:
        return torch.nn.Identity()

    def chunk(self, window: dict, generator: torch.Generator | None = None, noise: torch.Tensor | None = None) -> torch.Tensor:
        self.windows.append(window)
        base = 100.0 * self.calls + torch.arange(self.dims.horizon, dtype=torch.float32)
        self.calls += 1
        return base.view(1, -1, 1).expand(2, -1, self.dims.action_dim)


def _obs(value: float) -> dict:
    return {OBS_IMAGE: torch.full((2, 3, 4, 4), value), OBS_STATE: torch.full((2, 9), value),
            INSTRUCTION: ["a", "a"], PRIV_FUTURE_STATES: torch.zeros(2, 2, 8, 9)}


def test_select_action_executes_indices_l_minus_one_onwards() -> None:
    policy = _CountingPolicy(TaskDims(history=3, horizon=8, n_action_steps=6))
    actions = [policy.select_action(_obs(float(t)))[0, 0].item() for t in range(8)]
    assert actions == [2, 3, 4, 5, 6, 7, 102, 103]
    assert policy.calls == 2
    first, second = policy.windows
    assert set(first) == set(LOCAL_OBS_KEYS)
    assert first[OBS_STATE].shape == (2, 3, 9) and torch.all(first[OBS_STATE] == 0)  # first obs repeated
    assert second[OBS_STATE][0, :, 0].tolist() == [4.0, 5.0, 6.0]
    policy.reset()
    assert policy.select_action(_obs(9.0))[0, 0].item() == 202


def test_only_the_steps_a_window_holds_need_an_observation() -> None:
    """With history 3 and re-plans every 6 calls, calls 0 and 4-6 read their observation, 1-3 do not;
    handing those None changes no action, and None where a window needs the step is refused."""
    dims = TaskDims(history=3, horizon=8, n_action_steps=6)
    full, lazy = _CountingPolicy(dims), _CountingPolicy(dims)
    reads, full_actions, lazy_actions = [], [], []
    for t in range(13):
        reads.append(lazy.reads_next_observation)
        full_actions.append(full.select_action(_obs(float(t)))[0, 0].item())
        lazy_actions.append(lazy.select_action(_obs(float(t)) if reads[-1] else None)[0, 0].item())
    assert reads == [True, False, False, False, True, True, True, False, False, False, True, True, True]
    assert lazy_actions == full_actions
    assert [w[OBS_STATE][0, :, 0].tolist() for w in lazy.windows] == [[0.0] * 3, [4.0, 5.0, 6.0], [10.0, 11.0, 12.0]]
    lazy.reset()
    lazy.select_action(_obs(0.0))
    lazy.select_action(None)
    with pytest.raises(ValueError, match="observation window holds steps"):
        lazy.observation_window()
    for _ in range(2):
        lazy.select_action(None)
    with pytest.raises(ValueError, match="enters the window of the re-plan 3 call"):
        lazy.select_action(None)


def test_clsdp_policy_returns_chunks_from_local_observations(tiny_cfg: ExperimentConfig) -> None:
    ds = SyntheticAgentDataset(8, tiny_cfg.dims)
    norm = ds.fit_normalizer()
    agent = CLSDPAgent(ActionExpert(tiny_cfg.action_expert, norm), ContextualizerPrior(tiny_cfg.contextualizer))
    policy = CLSDPPolicy(agent, sampler="ddim", num_inference_steps=2)
    item = ds[0]
    window = {OBS_IMAGE: item[OBS_IMAGE][None], OBS_STATE: item[OBS_STATE][None], INSTRUCTION: [item[INSTRUCTION]]}
    chunk = policy.predict_action_chunk(window, torch.Generator().manual_seed(0))
    with_priv = {**window, PRIV_FUTURE_STATES: item[PRIV_FUTURE_STATES][None] + 9.0}
    assert chunk.shape == (1, 8, 8)
    assert torch.equal(policy.predict_action_chunk(with_priv, torch.Generator().manual_seed(0)), chunk)
    step = {OBS_IMAGE: item[OBS_IMAGE][None, -1], OBS_STATE: item[OBS_STATE][None, -1], INSTRUCTION: [item[INSTRUCTION]]}
    assert policy.select_action(step).shape == (1, 8)
