"""Ours w/o CLS: the CLS-DP action-expert without the latent (no prior, no cross-attention),
one per agent on its own view; a single stage, no contextualizer."""

from __future__ import annotations

from clsdp.config import ExperimentConfig
from clsdp.methods.per_agent import PerAgentExpertMethod


class WithoutCLS(PerAgentExpertMethod):
    name = "wo_cls"
    label = "Ours w/o CLS"

    def configure(self, preset: ExperimentConfig) -> ExperimentConfig:
        return self.without_latent(preset)
