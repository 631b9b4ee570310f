"""Decentralized evaluation: per-agent locality, and identical results for 1 and 2 workers."""

from __future__ import annotations

import dataclasses
from pathlib import Path
from types import SimpleNamespace

import gymnasium as gym
import h5py
import numpy as np
import pytest
import torch

from clsdp.config.dims import TaskDims
from clsdp.constants import (
    ACTION_DIM,
    GLOBAL_CAMERA,
    INSTRUCTION,
    LOCAL_OBS_KEYS,
    OBS_IMAGE,
    OBS_STATE,
    PRIV_FUTURE_STATES,
    agent_camera,
    agent_uid,
)
from clsdp.data.build import BuildConfig, build_dataset
from clsdp.envs.episode import reset_episode
from clsdp.envs.make import make_env
from clsdp.evaluation.perturbations import Perturbation, PerturbedTeam
from clsdp.evaluation.rollout import RolloutSettings, evaluate, run_episode
from clsdp.experts.demos import DemoConfig, demo_path
from clsdp.methods.team import DecentralizedTeam, to_policy_image
from clsdp.runs.layout import latest_checkpoint
from clsdp.runs.team_loader import TeamLoader
from clsdp.seeds import eval_seeds
from clsdp.training.data import make_dataset
from clsdp.training.loop import train
from clsdp.training.stages import build_stage
from helpers.end_to_end import short_episode
from helpers.policies import RecordingPolicy
from helpers.tiny import save_tiny_bert, tiny_config

CAMERA = (32, 32)


class QposPolicy(RecordingPolicy):
    """Remembers every observation it is handed; predicts a chunk of its current qpos."""

    def __init__(self, dims: TaskDims, keys: tuple[str, ...] = LOCAL_OBS_KEYS) -> None:
        super().__init__(dims, keys)

    def chunk(self, window, generator=None, noise=None):
        qpos = window[OBS_STATE][:, -1, :7]
        chunk = torch.cat([qpos, torch.ones(qpos.shape[0], 1)], dim=1)
        return chunk[:, None].repeat(1, self.dims.horizon, 1)


def test_each_decentralized_policy_is_handed_only_its_own_local_keys():
    env = make_env("TwoRobotsStackCube", obs_mode="rgb", camera_size=CAMERA)
    obs, _ = env.reset(seed=eval_seeds(1)[0])
    dims = TaskDims(image_size=16)
    team = DecentralizedTeam([QposPolicy(dims), QposPolicy(dims)])
    team.reset()
    team.act(env, obs, [torch.Generator(), torch.Generator()])
    for i, policy in enumerate(team.policies):
        (seen,) = policy.seen
        assert set(seen) == set(LOCAL_OBS_KEYS)
        own = to_policy_image(obs["sensor_data"][f"head_camera_agent{i}"]["rgb"], 16)
        assert torch.equal(seen[OBS_IMAGE], own)
        assert torch.equal(seen[OBS_STATE], obs["agent"][f"panda-{i}"]["qpos"])
        assert seen[INSTRUCTION] == env.unwrapped.instructions
    env.close()


def test_a_policy_asking_for_privileged_keys_is_refused():
    with pytest.raises(ValueError, match="non-local observation keys"):
        DecentralizedTeam([QposPolicy(TaskDims(), keys=(OBS_IMAGE, PRIV_FUTURE_STATES))])


@pytest.fixture(scope="module")
def tiny_run(tmp_path_factory, liftbarrier_demos) -> Path:
    """A CLS-DP run (both stages, both agents) trained for a few steps on the session's 2 expert demos."""
    root = tmp_path_factory.mktemp("eval")
    demos, _ = liftbarrier_demos
    store = root / "data.zarr"
    build_dataset(BuildConfig(demos=[demos.task_dir], out=store, image_size=32, val_ratio=0.0))
    cfg = tiny_config(save_tiny_bert(root / "bert"), steps=2)
    runs = root / "runs"
    for agent in range(2):
        dataset, normalizer = make_dataset(store, agent, cfg.dims)
        ctx_dir = runs / f"agent{agent}" / "contextualizer"
        train(build_stage("contextualizer", cfg, normalizer, None), dataset, ctx_dir, cfg)
        train(build_stage("action-expert", cfg, normalizer, latest_checkpoint(ctx_dir)), dataset, runs / f"agent{agent}" / "action-expert", cfg)
    return runs


def test_tiny_checkpoint_gives_identical_episodes_with_one_or_two_workers(tiny_run: Path, tmp_path: Path):
    settings = RolloutSettings(task="LiftBarrier", make_team=TeamLoader(tiny_run, "clsdp", 2), camera_hw=CAMERA,
                               max_steps=14, video_dir=tmp_path, video_seeds=(eval_seeds(1)[0],))
    seeds = eval_seeds(2)
    two = evaluate(settings, seeds, workers=2)
    one = evaluate(dataclasses.replace(settings, video_dir=None), seeds, workers=1)
    assert [r.seed for r in two] == seeds
    assert two == one
    assert all(r.length == 14 for r in one)
    assert (tmp_path / f"LiftBarrier_seed{seeds[0]}.mp4").stat().st_size > 0


class ReplayTeam:
    """Plays back a demo's recorded actions (what the expert did), one step per call."""

    def __init__(self, actions: dict[str, np.ndarray]) -> None:
        self.actions, self.num_agents, self.t = actions, len(actions), 0

    def reset(self) -> None:
        self.t = 0

    def act(self, env, obs, generators):
        step = {k: v[min(self.t, len(v) - 1)] for k, v in self.actions.items()}
        self.t += 1
        return step

    def reads_next_observation(self) -> bool:
        return False


class StepLog(gym.Wrapper):
    """Records each step's actions and whether its observation was rendered."""

    def __init__(self, env: gym.Env) -> None:
        super().__init__(env)
        self.actions: list[dict[str, np.ndarray]] = []
        self.rendered: list[bool] = []

    def step(self, action):
        out = self.env.step(action)
        self.actions.append({k: np.array(v) for k, v in action.items()})
        self.rendered.append("sensor_data" in out[0])
        return out


def test_skipping_the_renders_no_policy_reads_changes_no_action(tiny_run: Path) -> None:
    """History 3, re-plans every 6 steps: the observations of steps 3-5 (0-based) of every 6 enter a
    window and render, the others do not; the episode is the same as rendering every step."""
    team = TeamLoader(tiny_run, "clsdp", 2)()
    env = StepLog(make_env("LiftBarrier", obs_mode="rgb", camera_size=CAMERA, global_camera=False))
    runs = {}
    for every_step in (True, False):
        settings = RolloutSettings(task="LiftBarrier", make_team=None, camera_hw=CAMERA, max_steps=14,
                                   render_every_step=every_step)
        env.actions, env.rendered = [], []
        runs[every_step] = run_episode(env, team, settings, eval_seeds(1)[0]), env.actions, env.rendered
    env.close()
    (eager, eager_actions, eager_rendered), (lazy, lazy_actions, lazy_rendered) = runs[True], runs[False]
    assert eager_rendered == [True] * 14
    assert lazy_rendered == [False, False, False, True, True, True] * 2 + [False, False]
    assert lazy == eager
    for a, b in zip(eager_actions, lazy_actions, strict=True):
        assert a.keys() == b.keys() and all(np.array_equal(a[k], b[k]) for k in a)


def test_a_black_camera_reaches_only_its_own_agents_policy(tiny_run: Path) -> None:
    """Agent 1's camera black from the start: agent 1's first chunk changes, agent 0's does not (its
    policy reads its own camera only, and the physics is the same until agent 1's actions differ)."""
    env = StepLog(make_env("LiftBarrier", obs_mode="rgb", camera_size=CAMERA, global_camera=False))
    settings = RolloutSettings(task="LiftBarrier", make_team=None, camera_hw=CAMERA, max_steps=6)
    runs = []
    for fault in (None, Perturbation("camera_black", agent=1, start=0, steps=6)):
        team = TeamLoader(tiny_run, "clsdp", 2)()
        env.actions = []
        run_episode(env, team if fault is None else PerturbedTeam(team, fault), settings, eval_seeds(1)[0])
        runs.append(env.actions)
    env.close()
    clean, black = runs
    assert all(np.array_equal(a["panda-0"], b["panda-0"]) for a, b in zip(clean, black, strict=True))
    assert not np.allclose(clean[0]["panda-1"], black[0]["panda-1"])


def _demo_actions(demos: tuple[DemoConfig, dict]) -> dict[str, np.ndarray]:
    """The recorded actions of the session's demo of seed 0, per agent."""
    demo = demo_path(demos[0].task_dir, 0)
    with h5py.File(demo) as f:
        flat = f["traj_0/actions"][:]  # (T, N * 8), agent i in columns [8i, 8i + 8)
    return {agent_uid(i): flat[:, ACTION_DIM * i : ACTION_DIM * (i + 1)] for i in range(2)}


def test_without_the_global_camera_every_agent_sees_and_does_the_same(liftbarrier_demos: tuple[DemoConfig, dict]) -> None:
    """Evaluation renders only the agents' cameras: along a replayed demo, leaving the global camera
    out changes no agent's image or state, and the episode's result is the same."""
    actions = _demo_actions(liftbarrier_demos)
    envs = [make_env("LiftBarrier", obs_mode="rgb", camera_size=CAMERA, global_camera=g) for g in (True, False)]
    observations = [reset_episode(env, 0)[0] for env in envs]
    assert set(observations[0]["sensor_data"]) - set(observations[1]["sensor_data"]) == {GLOBAL_CAMERA}
    for t in range(len(actions[agent_uid(0)])):
        for uid in (agent_camera(0), agent_camera(1)):
            assert torch.equal(observations[0]["sensor_data"][uid]["rgb"], observations[1]["sensor_data"][uid]["rgb"]), t
        for uid in actions:
            assert torch.equal(observations[0]["agent"][uid]["qpos"], observations[1]["agent"][uid]["qpos"]), t
        observations = [env.step({k: v[t] for k, v in actions.items()})[0] for env in envs]
    settings = RolloutSettings(task="LiftBarrier", make_team=None, camera_hw=CAMERA, hold_after_success=2)
    results = [run_episode(env, ReplayTeam(actions), settings, seed=0) for env in envs]
    for env in envs:
        env.close()
    assert results[0] == results[1] and results[0].success_once


def test_episodes_record_the_first_step_of_every_task_condition(liftbarrier_demos: tuple[DemoConfig, dict]) -> None:
    actions = _demo_actions(liftbarrier_demos)
    env = make_env("LiftBarrier", obs_mode="rgb", camera_size=CAMERA)
    settings = RolloutSettings(task="LiftBarrier", make_team=None, camera_hw=CAMERA, hold_after_success=2)
    result = run_episode(env, ReplayTeam(actions), settings, seed=0)  # the demo's own seed: a replay
    env.close()
    steps = result.first_steps
    assert result.success_once and result.success_original_once
    assert steps["both_reached"] < steps["both_grasped"] < steps["success"] <= result.length
    assert steps["success_original"] <= steps["success"]
    assert result.length == steps["success"] + 2


def test_an_arm_that_stops_short_is_recorded_still_to_the_end(liftbarrier_demos: tuple[DemoConfig, dict]) -> None:
    actions = _demo_actions(liftbarrier_demos)
    actions["panda-1"] = actions["panda-1"][:20]  # then holds its 20th target: it stops short
    env = make_env("LiftBarrier", obs_mode="rgb", camera_size=CAMERA)
    settings = RolloutSettings(task="LiftBarrier", make_team=None, camera_hw=CAMERA, max_steps=90)
    result = run_episode(env, ReplayTeam(actions), settings, seed=0)
    env.close()
    assert not result.success_once
    assert 20 < result.first_steps["panda-1_still_to_end"] < 40  # once it has settled on its last target
    assert "panda-0_still_to_end" not in result.first_steps  # still replaying its demo at step 90


def test_state_only_diagnostic_reads_at_run_time_the_poses_it_trained_on(tiny_run: Path, tmp_path: Path) -> None:
    from clsdp.constants import PRIV_OBJECT_POSE
    from clsdp.data.store import DatasetStore
    from clsdp.methods import configure
    from clsdp.methods.team import PrivilegedStateTeam

    store = tiny_run.parent / "data.zarr"
    data = DatasetStore.open(store)
    assert data.meta.object_names == ("barrier",) and data.object_pose.shape[1] == 7
    env = make_env("LiftBarrier", obs_mode="rgb", camera_size=CAMERA)
    env.reset(seed=data.meta.episodes[0].seed)
    assert torch.allclose(env.unwrapped.recorded_object_poses()[0], torch.from_numpy(data.object_pose[0]), atol=1e-5)
    env.close()

    base = tiny_config(save_tiny_bert(tmp_path / "bert"), steps=2)
    cfg = configure(base.with_dims(object_pose_dim=7), "state_dp")
    for agent in range(2):
        dataset, normalizer = make_dataset(store, agent, cfg.dims)
        assert dataset[0][PRIV_OBJECT_POSE].shape == (cfg.dims.history, 7)
        train(build_stage("action-expert", cfg, normalizer, None), dataset,
              tmp_path / "runs" / f"agent{agent}" / "action-expert", cfg)
    short_episode(tmp_path / "runs", "state_dp", CAMERA, max_steps=7, team=PrivilegedStateTeam)


class InfoEnv:
    """A stand-in env whose reset and every step report `info` (no simulator)."""

    instructions = ["lift the barrier"]

    def __init__(self, info: dict) -> None:
        self.info, self.unwrapped = info, self
        arm = SimpleNamespace(robot=SimpleNamespace(get_qpos=lambda: torch.zeros(1, 9)))
        self.agent = SimpleNamespace(agents=[arm, arm])  # two arms that never move

    def reset(self, seed: int, options: dict) -> tuple[dict, dict]:
        return {}, self.info

    def step(self, action) -> tuple:
        return {}, 0.0, False, False, self.info

    def skip_sensor_data_once(self) -> None:
        """Nothing renders here anyway."""


def test_a_task_that_does_not_report_robofactorys_check_is_refused_not_read_as_zero() -> None:
    settings = RolloutSettings(task="LiftBarrier", make_team=None, max_steps=3)
    team = ReplayTeam({agent_uid(i): np.zeros((3, ACTION_DIM)) for i in range(2)})
    checks = {"success": torch.tensor([False]), "success_original": torch.tensor([True])}
    assert run_episode(InfoEnv(checks), team, settings, seed=0).success_original_once
    with pytest.raises(ValueError, match="LiftBarrier: its evaluate\\(\\) reports no success_original"):
        run_episode(InfoEnv({"success": torch.tensor([False])}), team, settings, seed=0)
