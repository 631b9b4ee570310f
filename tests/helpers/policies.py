"""A stand-in policy that remembers what a team hands it, for the tests of the views teams build."""

from __future__ import annotations

import torch

from clsdp.config.dims import TaskDims
from clsdp.models.policy import ChunkedPolicy


class RecordingPolicy(ChunkedPolicy):
    """Reads `keys` and remembers every observation it is handed (`seen`); a subclass says what chunk it
    predicts (`chunk`)."""

    def __init__(self, dims: TaskDims, keys: tuple[str, ...]) -> None:
        super().__init__(dims)
        self.observation_keys = keys
        self.seen: list[dict] = []

    @property
    def model(self) -> torch.nn.Module:
        return torch.nn.Linear(1, 1)

    def select_action(self, obs, generator=None):
        self.seen.append(obs)
        return super().select_action(obs, generator)
