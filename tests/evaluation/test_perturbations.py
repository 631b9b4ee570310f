"""One agent's evaluation-time faults (`clsdp.evaluation.perturbations`) on a scripted team and observations."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from clsdp.constants import agent_camera, agent_uid
from clsdp.evaluation.perturbations import Perturbation, PerturbedTeam, parse_perturbation
from clsdp.methods.team import Team


class ScriptedTeam(Team):
    """Agent i acts (step, i) at each step and records the first RGB pixel its camera showed it."""

    def __init__(self, num_agents: int = 2) -> None:
        self.num_agents = num_agents
        self.reset()

    def reset(self) -> None:
        self.step, self.seen = 0, {i: [] for i in range(self.num_agents)}

    def act(self, env, obs, generators):
        for i in range(self.num_agents):
            self.seen[i].append(None if obs is None else int(obs["sensor_data"][agent_camera(i)]["rgb"][0, 0, 0, 0]))
        actions = {agent_uid(i): np.array([self.step, i], float) for i in range(self.num_agents)}
        self.step += 1
        return actions

    def parameter_count(self) -> int:
        return 0

    def policy_of(self, agent_index):
        raise NotImplementedError


def observation(step: int, num_agents: int = 2) -> dict:
    """Camera i shows pixel value 10 * step + i + 1 (never 0, so that black is told apart)."""
    return {"sensor_data": {agent_camera(i): {"rgb": torch.full((1, 2, 2, 3), 10 * step + i + 1, dtype=torch.uint8)}
                            for i in range(num_agents)}}


def roll(perturbation: Perturbation, steps: int = 8, skipped: tuple[int, ...] = ()) -> tuple[ScriptedTeam, list[dict]]:
    inner = ScriptedTeam()
    team = PerturbedTeam(inner, perturbation)
    team.reset()
    executed = [team.act(None, None if t in skipped else observation(t), []) for t in range(steps)]
    return inner, executed


def test_parse_round_trips_and_names_the_bad_part() -> None:
    p = parse_perturbation("camera_black:agent=1,start=60,steps=40")
    assert p == Perturbation("camera_black", agent=1, steps=40, start=60)
    assert parse_perturbation(p.spec) == p
    assert parse_perturbation("action_delay:agent=0,steps=3").spec == "action_delay:agent=0,steps=3"
    for bad, says in [("camera_black", "expected KIND"), ("camera_blue:agent=0,steps=1", "not one of"),
                      ("camera_black:agent=0", "steps missing"), ("camera_black:agent=0,steps=x", "'steps=x'"),
                      ("agent_stop:agent=0,steps=3", "start must be >= 1")]:
        with pytest.raises(ValueError, match=says):
            parse_perturbation(bad)


def test_camera_black_blanks_one_camera_for_its_window_only() -> None:
    inner, _ = roll(Perturbation("camera_black", agent=1, start=2, steps=3))
    assert inner.seen[1] == [2, 12, 0, 0, 0, 52, 62, 72]
    assert inner.seen[0] == [10 * t + 1 for t in range(8)]  # the other agent's camera is untouched


def test_camera_frozen_repeats_the_last_frame_seen_before_the_window() -> None:
    inner, _ = roll(Perturbation("camera_frozen", agent=0, start=3, steps=2), skipped=(2,))
    assert inner.seen[0] == [1, 11, None, 11, 11, 51, 61, 71]  # step 2 was not rendered: step 1's frame


def test_the_env_observation_is_not_changed_in_place() -> None:
    team = PerturbedTeam(ScriptedTeam(), Perturbation("camera_black", agent=0, start=0, steps=5))
    obs = observation(1)
    team.act(None, obs, [])
    assert int(obs["sensor_data"][agent_camera(0)]["rgb"][0, 0, 0, 0]) == 11


def test_action_delay_executes_the_action_chosen_k_steps_before() -> None:
    _, executed = roll(Perturbation("action_delay", agent=0, steps=2))
    assert [int(a[agent_uid(0)][0]) for a in executed] == [0, 0, 0, 1, 2, 3, 4, 5]
    assert [int(a[agent_uid(1)][0]) for a in executed] == list(range(8))


def test_agent_stop_holds_the_last_executed_action_then_resumes() -> None:
    inner, executed = roll(Perturbation("agent_stop", agent=1, start=3, steps=2))
    assert [int(a[agent_uid(1)][0]) for a in executed] == [0, 1, 2, 2, 2, 5, 6, 7]
    assert inner.step == 8  # its policy kept reading its observations


def test_reset_starts_the_fault_over() -> None:
    inner = ScriptedTeam()
    team = PerturbedTeam(inner, Perturbation("action_delay", agent=0, steps=2))
    for _ in range(3):
        team.act(None, None, [])
    team.reset()
    assert int(team.act(None, None, [])[agent_uid(0)][0]) == 0 and team.step == 1


def test_an_agent_the_team_lacks_is_refused() -> None:
    with pytest.raises(ValueError, match="agents 0..1"):
        PerturbedTeam(ScriptedTeam(), Perturbation("camera_black", agent=2, steps=1))
