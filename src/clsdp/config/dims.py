"""Task-level dimensions and the diffusion_policy observation/action timeline, shared by all models.

An agent sees an observation window of `history` (L) steps ending at t and predicts an action
chunk of `horizon` (H) steps covering t-L+1 ... t-L+H; it executes indices
L-1 ... L-1+n_action_steps-1 of that chunk (diffusion_policy's timeline).
"""

from __future__ import annotations

from dataclasses import dataclass

from clsdp.constants import ACTION, ACTION_DIM, OBS_STATE, PRIV_OBJECT_POSE, QPOS_DIM


@dataclass
class TaskDims:
    """Sizes of one agent's inputs and outputs, validated at construction."""

    num_agents: int = 2
    """N: arms in the task (the contextualizer reconstructs all of their futures)."""
    history: int = 3
    """L: observation steps the action-expert is conditioned on."""
    horizon: int = 8
    """H: action-chunk length, and the length of the privileged future window s[t+1 : t+H]."""
    n_action_steps: int = 6
    """Actions executed from each chunk before re-planning."""
    image_size: int = 64
    """Square side (pixels) of the agent's head-camera image as the policy reads it, the one home of
    that size: a preset's value is the default of `clsdp data build` (and `quickstart`), which stores
    the dataset at it; `clsdp train` trains at the dataset's (or `--image-size`) and records it in
    every checkpoint's config.json; evaluation resizes each camera frame to the checkpoint's."""
    action_dim: int = ACTION_DIM
    """d_a: 7 absolute arm-joint targets + gripper."""
    state_dim: int = QPOS_DIM
    """d_s: measured qpos, 7 arm + 2 fingers."""
    object_pose_dim: int = 0
    """K * 7: width of the task objects' recorded poses (0 when the data has none); only the
    state-only diagnostic policy reads them."""

    def __post_init__(self) -> None:
        if self.object_pose_dim < 0 or self.object_pose_dim % 7:
            raise ValueError(f"TaskDims.object_pose_dim must be a multiple of 7 (p, q per object), got {self.object_pose_dim}")
        for name in ("num_agents", "history", "horizon", "n_action_steps", "image_size", "action_dim", "state_dim"):
            if getattr(self, name) <= 0:
                raise ValueError(f"TaskDims.{name} must be > 0, got {getattr(self, name)}")
        if self.n_action_steps > self.horizon - self.history + 1:
            raise ValueError(
                f"n_action_steps={self.n_action_steps} must be <= horizon - history + 1 = "
                f"{self.horizon - self.history + 1}"
            )

    @property
    def executed_slice(self) -> slice:
        """Indices of the chunk that are executed: L-1 ... L-1+n_action_steps-1."""
        return slice(self.history - 1, self.history - 1 + self.n_action_steps)

    def normalizer_dims(self) -> dict[str, int]:
        """Keys and widths of the statistics a model's `Normalizer` holds."""
        objects = {PRIV_OBJECT_POSE: self.object_pose_dim} if self.object_pose_dim else {}
        return {ACTION: self.action_dim, OBS_STATE: self.state_dim, **objects}
