"""`ExperimentConfig` (everything needed to rebuild one method's models) and its JSON form.

Every checkpoint writes `to_dict(cfg)` as config.json; `from_dict` rebuilds it, and
`apply_overrides` changes dotted-path fields through the same round-trip so that every
component config's own validation runs.
"""

from __future__ import annotations

import dataclasses
import json
import types
import typing
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from clsdp.atomic import atomic_write
from clsdp.config.dims import TaskDims
from clsdp.config.models import (
    ActionExpertConfig,
    ContextualizerConfig,
    DensePolicyConfig,
    DP3Config,
    GauDPLiteConfig,
)
from clsdp.config.training import TrainConfig


@dataclass
class ExperimentConfig:
    """A preset's component configs, turned into one method by `clsdp.methods.configure`."""

    preset: str
    contextualizer: ContextualizerConfig
    action_expert: ActionExpertConfig
    stage1: TrainConfig = field(default_factory=lambda: TrainConfig(batch_size=512))
    stage2: TrainConfig = field(default_factory=TrainConfig)
    dense_policy: DensePolicyConfig = field(default_factory=DensePolicyConfig)
    """Dense Policy's action head and point encoder (read only by the Dense Policy methods)."""
    dp3: DP3Config = field(default_factory=DP3Config)
    """DP3's point encoder, state MLP, U-Net and scheduler (read only by the DP3 methods)."""
    gaudp_lite: GauDPLiteConfig = field(default_factory=GauDPLiteConfig)
    """GauDP-lite's Gaussian head, splat and fusion (read only by the GauDP-lite methods)."""
    method: str | None = None
    """The registered method (`clsdp.methods`); None for a preset before a method is applied."""
    centralized_image_feature_dim: int | None = None
    """Image feature width of the centralized DP baselines (None: the action expert's)."""

    def __post_init__(self) -> None:
        if self.contextualizer.dims != self.action_expert.dims:
            raise ValueError("contextualizer.dims and action_expert.dims must be equal")
        if self.action_expert.use_latent and self.contextualizer.latent_dim != self.action_expert.latent_dim:
            raise ValueError("contextualizer.latent_dim and action_expert.latent_dim must be equal")

    @property
    def dims(self) -> TaskDims:
        return self.action_expert.dims

    @property
    def prior_encoder_name(self) -> str:
        """The contextualizer prior's encoders, or `none` for a policy without a latent (no prior)."""
        return self.contextualizer.prior_encoders.name if self.action_expert.use_latent else "none"

    def with_dims(self, **changes: int) -> ExperimentConfig:
        """Copy with TaskDims fields replaced in both model configs (e.g. num_agents from the data)."""
        dims = dataclasses.replace(self.dims, **changes)
        return dataclasses.replace(
            self,
            contextualizer=dataclasses.replace(self.contextualizer, dims=dims),
            action_expert=dataclasses.replace(self.action_expert, dims=dims),
        )


def apply_overrides(cfg: ExperimentConfig, overrides: list[str]) -> ExperimentConfig:
    """`cfg` with dotted-path fields replaced, e.g. ``action_expert.diffusion.prediction_type=sample``.

    Values are parsed as JSON when they parse (numbers, booleans, lists), else kept as strings;
    the result is rebuilt through `from_dict`, so every config's own validation runs.
    """
    data = to_dict(cfg)
    for item in overrides:
        path, sep, raw = item.partition("=")
        if not sep:
            raise ValueError(f"override {item!r} is not of the form field.path=value")
        *parents, leaf = path.split(".")
        node = data
        for i, key in enumerate(parents):
            if not isinstance(node.get(key), dict):
                raise ValueError(f"override {item!r}: {'.'.join(parents[: i + 1])} is not a config section")
            node = node[key]
        if leaf not in node:
            raise ValueError(f"override {item!r}: no field {leaf!r} in {'.'.join(parents) or 'the config'}")
        try:
            node[leaf] = json.loads(raw)
        except json.JSONDecodeError:
            node[leaf] = raw
        expected = _field_type(ExperimentConfig, [*parents, leaf])
        if not _fits(expected, node[leaf]):
            raise ValueError(f"override {item!r}: {path} takes {_describe(expected)}, not {node[leaf]!r}")
    try:
        return from_dict(data)
    except (TypeError, ValueError) as error:  # a config's own validation of the combined values
        raise ValueError(f"override {' '.join(overrides)}: {error}") from None


def _field_type(tp: Any, path: list[str]) -> Any:
    """The annotated type of the field at dotted `path` below dataclass `tp` (the first dataclass of a union)."""
    for key in path:
        tp = typing.get_type_hints(tp)[key]
        if not dataclasses.is_dataclass(tp):
            tp = next((a for a in typing.get_args(tp) if dataclasses.is_dataclass(a)), tp)
    return tp


def _fits(tp: Any, value: Any) -> bool:
    """Whether a JSON value is of annotated type `tp` (scalars, literals, optionals, tuples; others pass)."""
    origin = typing.get_origin(tp)
    if origin is typing.Literal:
        return value in typing.get_args(tp)
    if origin in (typing.Union, types.UnionType):
        return any(_fits(arg, value) for arg in typing.get_args(tp))
    if origin is tuple:
        return isinstance(value, list)
    if tp is type(None):
        return value is None
    if tp is bool:
        return isinstance(value, bool)
    if tp is int:
        return isinstance(value, int) and not isinstance(value, bool)
    if tp is float:
        return isinstance(value, (int, float)) and not isinstance(value, bool)
    if tp is str:
        return isinstance(value, str)
    return True


def _describe(tp: Any) -> str:
    origin = typing.get_origin(tp)
    if origin is typing.Literal:
        return "one of " + ", ".join(repr(a) for a in typing.get_args(tp))
    if origin in (typing.Union, types.UnionType):
        return " or ".join(_describe(a) for a in typing.get_args(tp))
    if origin is tuple:
        return "a list"
    names = {type(None): "null", bool: "true or false", int: "an integer", float: "a number", str: "a string"}
    return names.get(tp, getattr(tp, "__name__", str(tp)))


def config_differences(trained: ExperimentConfig, wanted: ExperimentConfig, sections: typing.Iterable[str],
                       ignore: typing.Iterable[str] = ()) -> list[tuple[str, Any, Any]]:
    """(dotted path, trained value, wanted value) of every field under the top-level `sections` where
    the two configs differ, in path order; paths in `ignore` are skipped."""
    wanted_sections, skipped = set(sections), set(ignore)
    return [d for d in dict_differences(to_dict(trained), to_dict(wanted))
            if d[0].split(".")[0] in wanted_sections and d[0] not in skipped]


def describe_differences(differences: list[tuple[str, Any, Any]], entry: str, shown: int = 3) -> str:
    """The first `shown` differences, each as `entry.format(path=, old=, new=)`, then "and k more"."""
    listed = [entry.format(path=path, old=old, new=new) for path, old, new in differences[:shown]]
    more = f" and {len(differences) - shown} more" if len(differences) > shown else ""
    return ", ".join(listed) + more


def dict_differences(a: dict[str, Any], b: dict[str, Any]) -> list[tuple[str, Any, Any]]:
    """(dotted path, a's value, b's value) of every leaf where two nested dicts differ, in path order
    (a leaf only one has reads None in the other)."""
    flat_a, flat_b = _leaves(a), _leaves(b)
    return [(p, flat_a.get(p), flat_b.get(p)) for p in sorted(flat_a.keys() | flat_b.keys())
            if flat_a.get(p) != flat_b.get(p)]


def _leaves(data: dict[str, Any], prefix: str = "") -> dict[str, Any]:
    """Nested dicts flattened to {dotted path: value}."""
    flat: dict[str, Any] = {}
    for key, value in data.items():
        path = f"{prefix}{key}"
        flat.update(_leaves(value, f"{path}.") if isinstance(value, dict) else {path: value})
    return flat


def to_dict(cfg: ExperimentConfig) -> dict[str, Any]:
    """JSON-ready dict; `prior_encoder_name` is added for readers (ignored by `from_dict`)."""
    return {**dataclasses.asdict(cfg), "prior_encoder_name": cfg.prior_encoder_name}


def _build(tp: Any, value: Any) -> Any:
    """Rebuild a value of annotated type `tp` from its JSON form (dataclasses, tuples, unions)."""
    if dataclasses.is_dataclass(tp):
        hints = typing.get_type_hints(tp)
        names = {f.name for f in dataclasses.fields(tp)}
        return tp(**{k: _build(hints[k], v) for k, v in value.items() if k in names})
    origin = typing.get_origin(tp)
    if origin is tuple:
        return tuple(value)
    if origin in (typing.Union, types.UnionType):
        for arg in typing.get_args(tp):
            if dataclasses.is_dataclass(arg) and isinstance(value, dict):
                return _build(arg, value)
    return value


def from_dict(data: dict[str, Any]) -> ExperimentConfig:
    """Inverse of `to_dict`."""
    return _build(ExperimentConfig, data)


def save_config(cfg: ExperimentConfig, path: str | Path, extra: dict[str, Any] | None = None) -> None:
    """Write `to_dict(cfg)` (plus `extra`, e.g. the stage) as indented JSON, atomically."""
    atomic_write(Path(path), json.dumps({**to_dict(cfg), **(extra or {})}, indent=2))
