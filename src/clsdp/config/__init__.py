"""Configs and presets, the bottom layer: every other package builds from these dataclasses.

`dims` (task sizes and the observation/action timeline), `models` (component configs),
`training` (optimizer, EMA and cadence of a stage), `experiment` (`ExperimentConfig` and its JSON
round-trip) and `presets` (`cpu`, `paper`).
"""

from clsdp.config.dims import TaskDims
from clsdp.config.experiment import (
    ExperimentConfig,
    apply_overrides,
    config_differences,
    describe_differences,
    dict_differences,
    from_dict,
    save_config,
    to_dict,
)
from clsdp.config.models import (
    ActionExpertConfig,
    ContextualizerConfig,
    DiffusionConfig,
    ImageHeadConfig,
    PriorEncoderConfig,
    ResNetConfig,
    UNetConfig,
)
from clsdp.config.presets import PRESETS, PresetName, cpu_preset, paper_preset, preset_image_size
from clsdp.config.training import CADENCE_FIELDS, EMAConfig, TrainConfig

__all__ = [
    "CADENCE_FIELDS", "PRESETS", "ActionExpertConfig", "PresetName", "ContextualizerConfig", "DiffusionConfig", "EMAConfig", "ExperimentConfig",
    "ImageHeadConfig", "PriorEncoderConfig", "ResNetConfig", "TaskDims", "TrainConfig", "UNetConfig",
    "apply_overrides", "config_differences", "describe_differences", "dict_differences", "cpu_preset", "from_dict", "paper_preset", "preset_image_size", "save_config",
    "to_dict",
]
