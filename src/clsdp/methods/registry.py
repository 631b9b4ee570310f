"""The method registry: name -> `MethodSpec`. Adding a method = one module + one entry in `_SPECS`.

    from clsdp.methods import get_method, configure
    spec = get_method("wo_cls")
    cfg = configure(PRESETS["cpu"](), spec.name)
"""

from __future__ import annotations

from typing import Literal

from clsdp.config import ExperimentConfig
from clsdp.methods.clsdp import CLSDP
from clsdp.methods.dense_policy import Dense2D, Dense3D
from clsdp.methods.dp import DP
from clsdp.methods.dp3 import DP3XYZ, DP3XYZRGB
from clsdp.methods.gaudp_lite import GlobalGauDPLiteMethod, LocalGauDPLiteMethod, SharedFieldGauDPLiteMethod
from clsdp.methods.large_dp import LargeDP
from clsdp.methods.spec import MethodSpec
from clsdp.methods.state_dp import StateDP
from clsdp.methods.wo_cls import WithoutCLS

_SPECS: tuple[MethodSpec, ...] = (CLSDP(), WithoutCLS(), DP(), LargeDP(), StateDP(), Dense2D(), Dense3D(), DP3XYZ(), DP3XYZRGB(),
                                  GlobalGauDPLiteMethod(), LocalGauDPLiteMethod(),
                                  SharedFieldGauDPLiteMethod())
"""Registration order is the order of every table and listing."""
METHODS: dict[str, MethodSpec] = {spec.name: spec for spec in _SPECS}
DEFAULT_METHOD: str = _SPECS[0].name
STEP_COST_BASELINES: dict[bool, str] = {True: DP.name, False: WithoutCLS.name}
"""Centralized? -> the method whose measured training step the benchmark's cost model scales for a
method of that kind (`clsdp.benchmark.cost`; `clsdp bench step-costs` measures the ratios)."""
MethodName = Literal[tuple(METHODS)]  # type: ignore[valid-type]  # the CLI's choices, from the registry
StageName = Literal[tuple(dict.fromkeys(stage for spec in _SPECS for stage in spec.stages))]  # type: ignore[valid-type]


def get_method(name: str) -> MethodSpec:
    """The spec of a registered method; a clear ValueError for an unknown name."""
    if name not in METHODS:
        raise ValueError(f"unknown method {name!r}; choose one of {', '.join(METHODS)}")
    return METHODS[name]


def method_of(cfg: ExperimentConfig) -> MethodSpec:
    """The spec a (checkpoint's) config was built for."""
    if cfg.method is None:
        raise ValueError("the config names no method: build it with clsdp.methods.configure(preset, name)")
    return get_method(cfg.method)


def configure(preset: ExperimentConfig, name: str) -> ExperimentConfig:
    """`preset` turned into method `name` (every method shares the preset's other settings)."""
    spec = get_method(name)
    cfg = spec.configure(preset)
    spec.check_config(cfg)
    return cfg
