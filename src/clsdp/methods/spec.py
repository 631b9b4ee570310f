"""`MethodSpec`: every question the library asks a method, answered in one place.

A method is one module under `clsdp.methods` holding one `MethodSpec` subclass, plus one entry in
`clsdp.methods.registry`. Training, evaluation, info, benchmarks, the report and the CLI ask the
spec and never branch on a method's name:

* identity: `name` (CLI, checkpoints, results files), `label` (tables), `centralized` (one policy
  over the joint observation and action, under <run>/joint/, or one per agent under
  <run>/agent<i>/), `diagnostic` (reads privileged simulator state: never in a report),
  `reference` (the paper's method, which the report sets against every other),
  `samples_by_diffusion` (takes a sampler and noise, or is deterministic);
* `stages`: the stages it trains, in order; the last one is the deployed policy, and a stage
  after the first is built from the trained model of the stage before it;
* `observation_keys`: what each deployed policy may read at run time;
* training data: `data_view` (the windows it trains on: the agent's own view and action, every
  agent's view with the joint action, or every agent's view with the agent's own action) and
  `dataset_keys` (the observation keys those windows hold, e.g. a point cloud);
* building: `configure` (the preset turned into this method), `build` (a stage's model, fresh or
  as the shape a checkpoint loads into), `prepare_data`, `normalizer_dims`;
* deployment: `make_policy` (the env-facing `ChunkedPolicy` around a loaded model) and
  `make_team` (how the evaluation drives the policies);
* recipe: `config_sections` (the config fields a stage's training depends on);
* sizes: `parameter_breakdown` (for `clsdp info`), `training_only_parameters`, and the sizes the
  paper's Table III implies (`paper_team_parameters`, `paper_training_only_parameters`).
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Callable
from dataclasses import dataclass, field
from enum import Enum
from pathlib import Path
from typing import Any, ClassVar

from torch import nn
from torch.utils.data import Dataset

from clsdp.config import CADENCE_FIELDS, ExperimentConfig, TrainConfig, config_differences
from clsdp.constants import LOCAL_OBS_KEYS
from clsdp.data.dataset import Split
from clsdp.data.windows import WindowSource
from clsdp.methods.team import AllViewsTeam, CentralizedTeam, DecentralizedTeam, Team
from clsdp.models.action_expert import LatentFrom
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


class DataView(Enum):
    """Which windows a method trains on (training and the open-loop diagnostic open them with `open`)."""

    OWN = "own view"
    """Agent i's own camera, joints and action chunk (`WindowedAgentDataset`): one policy per agent."""
    JOINT = "joint view"
    """Every agent's cameras and joints with the joint action (`JointWindowedDataset`): one policy."""
    ALL_VIEWS = "joint view, own action"
    """Every agent's cameras and joints with agent i's own action (`JointWindowedDataset(agent_index=i)`):
    one policy per agent, deployed by an `AllViewsTeam` (not decentralized)."""

    def open(self, source: WindowSource, agent: int | None, split: Split = "train") -> tuple[Dataset, Normalizer]:
        """Split `split` of this view's windows from `source`, with their normalizer: agent `agent`'s
        own, the joint ones (`agent` unused), or every agent's with agent `agent`'s action."""
        if self is DataView.OWN:
            return source.own(agent, split)
        return source.joint(agent if self is DataView.ALL_VIEWS else None, split)


@dataclass(frozen=True)
class DeploySettings:
    """How a deployed policy samples (None = the checkpoint's own settings)."""

    sampler: str | None = None
    num_inference_steps: int | None = None
    latent_from: LatentFrom = "sample"
    """Latent methods: z sampled from the prior (the method), its mean or zeros (analyses)."""
    n_action_steps: int | None = None
    """Actions executed of each predicted chunk before the next re-plan (None: the checkpoint's)."""


class MethodSpec(ABC):
    """One method: its identity, its stages, how its models and deployed policies are built."""

    name: ClassVar[str]
    label: ClassVar[str]
    centralized: ClassVar[bool] = False
    diagnostic: ClassVar[bool] = False
    """Reads privileged simulator state at run time: a diagnostic, refused by reports."""
    ablation: ClassVar[bool] = False
    """A variant beside the paper's Table II rows: a benchmark's `"methods": "all"` leaves it out, a
    config or `--methods` that names it runs it, and reports take its results like any method's."""
    reference: ClassVar[bool] = False
    """The paper's method: the report's paired section sets it against every other method."""
    samples_by_diffusion: ClassVar[bool] = True
    """Its policy samples by reverse diffusion, so it takes a sampler, a number of reverse steps
    (`DeploySettings`) and initial noise; False for a deterministic policy, which refuses them."""
    stages: ClassVar[tuple[str, ...]] = (POLICY_STAGE,)
    observation_keys: ClassVar[tuple[str, ...]] = LOCAL_OBS_KEYS
    model_sections: ClassVar[tuple[str, ...]] = ("action_expert",)
    """The `ExperimentConfig` fields its models are built from (`config_sections`)."""
    paper_team_parameters: ClassVar[float | None] = None
    """Trainable deployment parameters of a two-agent team that the paper's Table III implies
    (success % / its "% per M params"; frozen pretrained encoders excluded), if it lists the method."""
    paper_training_only_parameters: ClassVar[float | None] = None
    """The same for the training-only modules of one agent (the "+K" row minus the plain row)."""

    @property
    def data_view(self) -> DataView:
        """The windows this method trains on: the joint view for a centralized method, else the own
        view; a subclass sets `data_view = DataView.ALL_VIEWS` for per-agent policies over every view."""
        return DataView.JOINT if self.centralized else DataView.OWN

    @property
    def dataset_keys(self) -> tuple[str, ...]:
        """The observation keys its training windows hold (default `observation_keys`); a geometry
        key (`GEOMETRY_OBS_KEYS`) among them is read from a store built with `--geometry`."""
        return self.observation_keys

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

    def prepare_data(self, stage: str, dataset: Dataset, model: nn.Module, work_dir: Path | None = None) -> Dataset:
        """The training or validation windows as this stage's model reads them (default: unchanged);
        `work_dir` (the run's folder, when training) may keep what is derived from them across resumes."""
        return dataset

    def normalizer_dims(self, cfg: ExperimentConfig) -> dict[str, int]:
        """Keys and widths of the statistics the model's `Normalizer` holds."""
        return cfg.dims.normalizer_dims()

    @abstractmethod
    def make_policy(self, model: nn.Module, settings: DeploySettings) -> ChunkedPolicy:
        """The env-facing policy around a loaded deployed-stage model."""

    def make_team(self, policies: list[ChunkedPolicy], num_agents: int) -> Team:
        """The team the evaluation drives: one policy per agent (on its own view, or on every agent's
        view for `DataView.ALL_VIEWS`), or one centralized policy."""
        if self.centralized:
            (policy,) = policies
            return CentralizedTeam(policy, num_agents)
        if self.data_view is DataView.ALL_VIEWS:
            return AllViewsTeam(policies)
        return DecentralizedTeam(policies, self.observation_keys)

    @abstractmethod
    def parameter_breakdown(self, cfg: ExperimentConfig) -> dict[str, Any]:
        """Module name -> {"trainable", "frozen"} of this method's models (built on the meta device),
        plus "sizes" ({name: value} of its main sizes) and "total" (one deployed policy: one agent's,
        or the one centralized policy)."""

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

    def config_sections(self, stage: str) -> tuple[str, ...]:
        """The `ExperimentConfig` fields that shape `stage`'s training: its optimizer settings and the
        models it builds (a run trained with other values of them is not today's recipe)."""
        return (self.train_field(stage), *self.model_sections)

    def stage_config_differences(self, stage: str, trained: ExperimentConfig, wanted: ExperimentConfig,
                                 cadence: tuple[str, ...] = CADENCE_FIELDS) -> list[tuple[str, Any, Any]]:
        """(dotted path, trained value, wanted value) where the two configs differ in a field `stage`'s
        training reads (`config_sections`), its optimizer's `cadence` fields aside."""
        field_name = self.train_field(stage)
        return config_differences(trained, wanted, self.config_sections(stage),
                                  ignore=[f"{field_name}.{name}" for name in cadence])

    def train_config(self, cfg: ExperimentConfig, stage: str) -> TrainConfig:
        """The optimizer settings of `stage` (see `train_field`)."""
        return getattr(cfg, self.train_field(stage))

    def check_stage(self, stage: str) -> None:
        """Raise ValueError when this method does not train `stage`."""
        if stage not in self.stages:
            only = " and ".join(self.stages)
            raise ValueError(f"method {self.name!r} has no {stage!r} stage; it trains only {only}")
