"""CLS-DP models: encoders, the stage-1 contextualizer, the stage-2 action-expert, the centralized DP
baselines and the policy wrappers."""

from clsdp.models.action_expert import ActionExpert, ActionExpertConfig, CLSDPAgent, DiffusionConfig, make_noise_scheduler
from clsdp.models.centralized import CentralizedDP, joint_window_to_batch
from clsdp.models.contextualizer import Contextualizer, ContextualizerConfig, ContextualizerPrior, gaussian_kl
from clsdp.models.dims import TaskDims
from clsdp.models.encoders import ImageFeatureEncoder, PriorEncoderConfig, ResNet18GN, ResNetConfig
from clsdp.models.policy import CentralizedDPPolicy, ChunkedPolicy, CLSDPPolicy
from clsdp.models.unet import ConditionalUnet1D, UNetConfig

__all__ = [
    "ActionExpert", "ActionExpertConfig", "CLSDPAgent", "CLSDPPolicy", "CentralizedDP", "CentralizedDPPolicy",
    "ChunkedPolicy", "ConditionalUnet1D", "Contextualizer", "ContextualizerConfig", "ContextualizerPrior",
    "DiffusionConfig", "ImageFeatureEncoder", "PriorEncoderConfig", "ResNet18GN", "ResNetConfig", "TaskDims",
    "UNetConfig", "gaussian_kl", "joint_window_to_batch", "make_noise_scheduler",
]
