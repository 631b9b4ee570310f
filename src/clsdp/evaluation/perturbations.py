"""Evaluation-time faults of one agent: a black or frozen camera, delayed actions, a stop.

`clsdp eval --perturb KIND:agent=I,start=S,steps=K` wraps the team in a `PerturbedTeam`, which
changes what one agent sees or does and nothing else (the other agents, the physics and the seeds
stay as they were), so a perturbed results file pairs seed by seed with the unperturbed one:

- `camera_black`: agent I's head camera gives black frames (RGB 0; depth 0, "no return") for K
  control steps from step S;
- `camera_frozen`: it repeats the last frame it gave before step S for K steps;
- `action_delay`: from the first step, agent I executes at step t the action its policy chose at step
  t - K (its first action while t < K); `start` is not used;
- `agent_stop`: agent I holds the action it executed at step S - 1 (its joint targets and gripper
  command: the arm stays where it was) for K steps from step S, then its policy's actions run again.
  Its policy keeps reading its observations meanwhile, so it resumes from the current scene.

A decentralized policy reads only its own camera, so a fault of camera I reaches agent I's policy;
a centralized policy reads every camera, so the same fault reaches every agent's action.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass
from typing import Any, Literal, get_args

import numpy as np
import torch

from clsdp.constants import agent_camera, agent_uid
from clsdp.methods.team import Team
from clsdp.models.policy import ChunkedPolicy

PerturbationKind = Literal["camera_black", "camera_frozen", "action_delay", "agent_stop"]
KINDS: tuple[str, ...] = get_args(PerturbationKind)
CAMERA_KINDS = ("camera_black", "camera_frozen")


@dataclass(frozen=True)
class Perturbation:
    """One agent's fault during an evaluation episode (control steps count from 0 at the reset)."""

    kind: PerturbationKind
    agent: int
    steps: int
    """K: how many control steps the camera fault or the stop lasts; the delay in control steps."""
    start: int = 0
    """S: the control step at which a camera fault or a stop begins (not used by `action_delay`)."""

    def __post_init__(self) -> None:
        if self.kind not in KINDS:
            raise ValueError(f"perturbation kind {self.kind!r} is not one of {', '.join(KINDS)}")
        if self.agent < 0 or self.steps < 0 or self.start < 0:
            raise ValueError(f"perturbation {self.spec}: agent, steps and start must be >= 0")
        if self.kind == "agent_stop" and self.start < 1:
            raise ValueError(f"perturbation {self.spec}: an agent_stop holds the action of step start - 1, "
                             "so start must be >= 1")

    @property
    def spec(self) -> str:
        """The `--perturb` text that makes this perturbation (`parse_perturbation`'s inverse)."""
        start = "" if self.kind == "action_delay" else f",start={self.start}"
        return f"{self.kind}:agent={self.agent}{start},steps={self.steps}"

    def active(self, step: int) -> bool:
        """Whether a camera fault or a stop is under way at control step `step`."""
        return self.start <= step < self.start + self.steps


def parse_perturbation(text: str) -> Perturbation:
    """`KIND:agent=I,start=S,steps=K` (e.g. `camera_black:agent=1,start=60,steps=40`) -> `Perturbation`."""
    kind, sep, fields = text.partition(":")
    if not sep:
        raise ValueError(f"--perturb {text!r}: expected KIND:agent=I,start=S,steps=K with KIND one of {', '.join(KINDS)}")
    values: dict[str, int] = {}
    for item in filter(None, fields.split(",")):
        name, eq, value = item.partition("=")
        if not eq or name not in ("agent", "start", "steps") or not value.strip().isdigit():
            raise ValueError(f"--perturb {text!r}: {item!r} is not agent=I, start=S or steps=K (integers >= 0)")
        values[name] = int(value)
    missing = [name for name in ("agent", "steps") if name not in values]
    if missing:
        raise ValueError(f"--perturb {text!r}: {' and '.join(missing)} missing")
    return Perturbation(kind, **values)  # type: ignore[arg-type]


def _with_camera(obs: dict, camera: str, frame: dict[str, torch.Tensor]) -> dict:
    """A copy of `obs` whose `camera` sensor data is `frame` (the env's own dicts stay unchanged)."""
    sensors = {**obs["sensor_data"], camera: {**obs["sensor_data"][camera], **frame}}
    return {**obs, "sensor_data": sensors}


class PerturbedTeam(Team):
    """`team` with one `Perturbation` applied to its observations or actions, step by step."""

    def __init__(self, team: Team, perturbation: Perturbation) -> None:
        if perturbation.agent >= team.num_agents:
            raise ValueError(f"perturbation {perturbation.spec}: the team has agents 0..{team.num_agents - 1}")
        self.team, self.perturbation = team, perturbation
        self.num_agents = team.num_agents
        self.reset_fault()

    def reset_fault(self) -> None:
        """Forget the episode: the step count, the last frame and the delayed or held actions."""
        self.step = 0
        self.last_frame: dict[str, torch.Tensor] | None = None
        self.chosen: deque[np.ndarray] = deque(maxlen=self.perturbation.steps + 1)
        self.executed: np.ndarray | None = None

    def reset(self) -> None:
        self.team.reset()
        self.reset_fault()

    def act(self, env: Any, obs: dict | None, generators: list[torch.Generator]) -> dict[str, np.ndarray]:
        p, uid = self.perturbation, agent_uid(self.perturbation.agent)
        if obs is not None and p.kind in CAMERA_KINDS:
            obs = self._seen(obs)
        actions = self.team.act(env, obs, generators)
        if p.kind == "action_delay":
            self.chosen.append(actions[uid])
            actions[uid] = self.chosen[0]  # chosen K steps ago, or the first while fewer were chosen
        elif p.kind == "agent_stop" and p.active(self.step):
            actions[uid] = self.executed
        self.executed = actions[uid]
        self.step += 1
        return actions

    def _seen(self, obs: dict) -> dict:
        """The observation the faulty camera gives at this step."""
        p, camera = self.perturbation, agent_camera(self.perturbation.agent)
        frame = {k: v for k, v in obs["sensor_data"][camera].items() if k in ("rgb", "depth")}
        if not p.active(self.step):
            self.last_frame = {k: v.clone() for k, v in frame.items()}
            return obs
        if p.kind == "camera_black" or self.last_frame is None:  # frozen from step 0: nothing seen yet, black
            return _with_camera(obs, camera, {k: torch.zeros_like(v) for k, v in frame.items()})
        return _with_camera(obs, camera, self.last_frame)

    def reads_next_observation(self) -> bool:
        return self.team.reads_next_observation()

    def parameter_count(self) -> int:
        return self.team.parameter_count()

    def policy_of(self, agent_index: int) -> ChunkedPolicy:
        return self.team.policy_of(agent_index)
