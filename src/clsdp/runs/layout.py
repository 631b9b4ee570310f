"""Where a run's files live: the run-folder and checkpoint layout every method shares.

    <root>/agent<i>/<stage>/         a stage of agent i (decentralized methods)
    <root>/joint/<stage>/            the one centralized policy
    <run_dir>/checkpoints/step_00001000/
        model.safetensors            training weights + buffers (frozen pretrained encoders excluded:
                                     they are reloaded from the path in the config)
        ema.safetensors              same keys, EMA weights (the ones used for evaluation)
        config.json                  the full ExperimentConfig + stage, step, normalizer widths
        training_state/              optimizer, scheduler, EMA shadow, step, RNG (resume only)
"""

from __future__ import annotations

from pathlib import Path

from clsdp.methods import MethodSpec

CHECKPOINTS = "checkpoints"
JOINT_RUN = "joint"
"""Folder of a centralized method's run under the run root (instead of agent<i>)."""
MODEL_FILE, EMA_FILE, CONFIG_FILE, STATE_DIR = "model.safetensors", "ema.safetensors", "config.json", "training_state"


def checkpoint_path(run_dir: Path, step: int) -> Path:
    return Path(run_dir) / CHECKPOINTS / f"step_{step:08d}"


def latest_checkpoint(run_dir: Path) -> Path | None:
    """The highest-step complete checkpoint (temp dirs start with a dot and are skipped)."""
    root = Path(run_dir) / CHECKPOINTS
    done = sorted(p for p in root.glob("step_*") if (p / CONFIG_FILE).exists()) if root.exists() else []
    return done[-1] if done else None


def agent_folder(spec: MethodSpec, agent: int | None) -> str:
    """`joint` for a centralized method, else `agent<i>`."""
    if spec.centralized:
        return JOINT_RUN
    if agent is None:
        raise ValueError(f"method {spec.name!r} is decentralized: give the agent index")
    return f"agent{agent}"


def stage_run_dir(root: Path, spec: MethodSpec, stage: str, agent: int | None = None) -> Path:
    """<root>/agent<i>/<stage>, or <root>/joint/<stage> for a centralized method."""
    spec.check_stage(stage)
    return Path(root) / agent_folder(spec, agent) / stage


def policy_run_dirs(root: Path, spec: MethodSpec, num_agents: int) -> list[Path]:
    """The deployed policies' run folders: one per agent, or the joint one."""
    agents: list[int | None] = [None] if spec.centralized else list(range(num_agents))
    return [stage_run_dir(root, spec, spec.policy_stage, agent) for agent in agents]


CAMERA_HW = "camera_hw"
"""Checkpoint config (and deployment manifest) entry: [height, width] of the demo cameras the policy was trained on."""
TRAINED_TASK = "task"
"""Checkpoint config (and deployment manifest) entry: the gym id of the task whose demos the policy was trained on."""
DATASET_FINGERPRINT = "dataset_fingerprint"
"""Checkpoint config entry: `DatasetStore.fingerprint` of the dataset the stage was trained on."""
DEPLOYMENT_MANIFEST = "deployment.json"
"""The manifest of an exported team (`clsdp export`), at its root."""


def agent_of(run_dir: Path) -> int | None:
    """The agent index of a stage folder <root>/agent<i>/<stage> (None for <root>/joint/<stage>)."""
    folder = Path(run_dir).parent.name
    if folder == JOINT_RUN:
        return None
    index = folder.removeprefix("agent")
    if folder == index or not index.isdigit():
        raise ValueError(f"{run_dir}: not a run folder <root>/agent<i>/<stage> or <root>/joint/<stage>")
    return int(index)


def stage_run_dirs(root: Path) -> list[Path]:
    """Every stage folder with checkpoints under a run root (agent<i>/<stage>, joint/<stage>)."""
    return sorted(p.parent for p in Path(root).glob(f"*/*/{CHECKPOINTS}") if p.is_dir())
