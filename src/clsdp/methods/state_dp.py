"""State-only DP, a diagnostic never in a table: the "w/o CLS" expert with the image replaced by
the task objects' privileged poses (+ own qpos). It trains in minutes and tells a vision problem
from a control problem; it reads the simulator's state at run time, so it is not decentralized."""

from __future__ import annotations

from clsdp.config import ExperimentConfig
from clsdp.constants import OBS_STATE, PRIV_OBJECT_POSE
from clsdp.methods.per_agent import PerAgentExpertMethod
from clsdp.methods.spec import NO_PRIOR
from clsdp.methods.team import PrivilegedStateTeam, Team
from clsdp.models.policy import ChunkedPolicy


class StateDP(PerAgentExpertMethod):
    name = "state_dp"
    label = "State-only DP (diagnostic)"
    diagnostic = True
    observation_keys = (OBS_STATE, PRIV_OBJECT_POSE)

    def configure(self, preset: ExperimentConfig) -> ExperimentConfig:
        return self.without_latent(preset, observation="state")

    def make_team(self, policies: list[ChunkedPolicy], num_agents: int) -> Team:
        return PrivilegedStateTeam(policies, self.observation_keys)

    def encoder_description(self, cfg: ExperimentConfig) -> str:
        return f"{NO_PRIOR}; no image: privileged object poses"
