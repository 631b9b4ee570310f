"""`MethodSpec`: every question the library asks a method, answered in one place.

A method is one module under `clsdp.methods` holding one `MethodSpec` subclass, plus one entry in
`clsdp.methods.registry`. Training, evaluation, info, benchmarks, the report and the CLI ask the
spec and never branch on a method's name:

* identity: `name` (CLI, checkpoints, results files), `label` (tables), `centralized` (one policy
  over the joint observation and action, under <run>/joint/, or one per agent under
  <run>/agent<i>/), `diagnostic` (reads privileged simulator state: never in a report);
* `stages`: the stages it trains, in order; the last one is the deployed policy, and a stage
  after the first is built from the trained model of the stage before it;
* `observation_keys`: what each deployed policy may read at run time;
* building: `configure` (the preset turned into this method), `build` (a stage's model, fresh or
  as the shape a checkpoint loads into), `prepare_data`, `normalizer_dims`;
* deployment: `make_policy` (the env-facing `ChunkedPolicy` around a loaded model) and
  `make_team` (how the evaluation drives the policies);
* sizes: `parameter_breakdown` (for `clsdp info`) and `training_only_parameters`.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, ClassVar, Literal

from torch import nn
from torch.utils.data import Dataset

from clsdp.config import ExperimentConfig, TrainConfig
from clsdp.constants import LOCAL_OBS_KEYS
from clsdp.methods.team import CentralizedTeam, DecentralizedTeam, Team
from clsdp.models.policy import ChunkedPolicy
from clsdp.normalizer import Normalizer

POLICY_STAGE = "action-expert"
"""Name of the stage that trains the deployed policy (the last stage of every method so far)."""
NO_PRIOR = "no prior"


def _no_loss_kwargs(step: int, total: int) -> dict[str, Any]:
    return {}


@dataclass
class StageModel:
    """A stage's model (its forward is the loss) and what the training loop needs besides it."""

    model: nn.Module
    loss_kwargs: Callable[[int, int], dict[str, Any]] = _no_loss_kwargs
    """(step, total_steps) -> keyword arguments of the model's forward, e.g. the KL beta."""
    extra_config: dict[str, Any] = field(default_factory=dict)
    """Additional entries for the checkpoint's config.json."""


@dataclass(frozen=True)
class DeploySettings:
    """How a deployed policy samples (None = the checkpoint's own settings)."""

    sampler: str | None = None
    num_inference_steps: int | None = None
    latent_from: Literal["sample", "mean"] = "sample"
    """Latent methods: z sampled from the prior (the method) or its mean (an analysis)."""


class MethodSpec(ABC):
    """One method: its identity, its stages, how its models and deployed policies are built."""

    name: ClassVar[str]
    label: ClassVar[str]
    centralized: ClassVar[bool] = False
    diagnostic: ClassVar[bool] = False
    """Reads privileged simulator state at run time: a diagnostic, refused by reports."""
    stages: ClassVar[tuple[str, ...]] = (POLICY_STAGE,)
    observation_keys: ClassVar[tuple[str, ...]] = LOCAL_OBS_KEYS

    @property
    def policy_stage(self) -> str:
        """The stage whose checkpoint is the deployed policy."""
        return self.stages[-1]

    @abstractmethod
    def configure(self, preset: ExperimentConfig) -> ExperimentConfig:
        """The preset turned into this method (sets `method`); every other field is the preset's."""

    def check_config(self, cfg: ExperimentConfig) -> None:
        """Raise ValueError when `cfg` cannot be this method's (e.g. a latent where it has none)."""
        if cfg.method != self.name:
            raise ValueError(f"config of method {cfg.method!r} given to {self.name!r}: build it with configure()")

    @abstractmethod
    def build(self, stage: str, cfg: ExperimentConfig, normalizer: Normalizer, previous: nn.Module | None = None,
              load_pretrained: bool = True) -> StageModel:
        """The model of `stage`. `previous` is the trained model of the stage before (when training a
        later stage); without it the model is the shape that stage's checkpoints load into."""

    def prepare_data(self, stage: str, dataset: Dataset, model: nn.Module) -> Dataset:
        """The training or validation windows as this stage's model reads them (default: unchanged)."""
        return dataset

    def normalizer_dims(self, cfg: ExperimentConfig) -> dict[str, int]:
        """Keys and widths of the statistics the model's `Normalizer` holds."""
        return cfg.dims.normalizer_dims()

    @abstractmethod
    def make_policy(self, model: nn.Module, settings: DeploySettings) -> ChunkedPolicy:
        """The env-facing policy around a loaded deployed-stage model."""

    def make_team(self, policies: list[ChunkedPolicy], num_agents: int) -> Team:
        """The team the evaluation drives: one policy per agent, or one centralized policy."""
        if self.centralized:
            (policy,) = policies
            return CentralizedTeam(policy, num_agents)
        return DecentralizedTeam(policies, self.observation_keys)

    @abstractmethod
    def parameter_breakdown(self, cfg: ExperimentConfig) -> dict[str, Any]:
        """Module name -> {"trainable", "frozen"} of this method's models (built on the meta device)."""

    def training_only_parameters(self, cfg: ExperimentConfig) -> int:
        """Parameters trained but not deployed (e.g. a stage-1 encoder dropped at deployment)."""
        return 0

    def encoder_description(self, cfg: ExperimentConfig) -> str:
        """The prior encoders' name, or, for methods without a prior, the policy's image encoder."""
        if cfg.prior_encoder_name != "none":
            return cfg.prior_encoder_name
        return f"{NO_PRIOR}; image {cfg.action_expert.image_encoder.name}(trained)"

    def previous_stage(self, stage: str) -> str | None:
        """The stage whose trained model `stage` is built from (None for the first stage)."""
        self.check_stage(stage)
        index = self.stages.index(stage)
        return self.stages[index - 1] if index else None

    def train_field(self, stage: str) -> str:
        """The `ExperimentConfig` field of `stage`'s optimizer settings: `stage2` for the deployed
        policy, `stage1` for a stage before it."""
        self.check_stage(stage)
        return "stage2" if stage == self.policy_stage else "stage1"

    def train_config(self, cfg: ExperimentConfig, stage: str) -> TrainConfig:
        """The optimizer settings of `stage` (see `train_field`)."""
        return getattr(cfg, self.train_field(stage))

    def check_stage(self, stage: str) -> None:
        """Raise ValueError when this method does not train `stage`."""
        if stage not in self.stages:
            only = " and ".join(self.stages)
            raise ValueError(f"method {self.name!r} has no {stage!r} stage; it trains only {only}")
