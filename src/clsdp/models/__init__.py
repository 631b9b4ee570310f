"""Networks and env-facing policies: encoders, the stage-1 contextualizer, the stage-2 action-expert,
the centralized DP baselines and the policy wrappers. They read configs from `clsdp.config` and
know no simulator and no dataset format."""

from clsdp.models.action_expert import ActionExpert, CLSDPAgent, make_noise_scheduler
from clsdp.models.centralized import CentralizedDP, joint_window_to_batch
from clsdp.models.contextualizer import Contextualizer, ContextualizerPrior, gaussian_kl
from clsdp.models.encoders import ImageFeatureEncoder, ResNet18GN
from clsdp.models.policy import CentralizedDPPolicy, ChunkedPolicy, CLSDPPolicy
from clsdp.models.unet import ConditionalUnet1D

__all__ = [
    "ActionExpert", "CLSDPAgent", "CLSDPPolicy", "CentralizedDP", "CentralizedDPPolicy", "ChunkedPolicy",
    "ConditionalUnet1D", "Contextualizer", "ContextualizerPrior", "ImageFeatureEncoder", "ResNet18GN",
    "gaussian_kl", "joint_window_to_batch", "make_noise_scheduler",
]
