"""Lockstep execution of several arms' plans through the env's `pd_joint_pos` actions.

Each agent has an mplib planner (ManiSkill's stock Panda URDF/SRDF, base pose set to the
agent's mount). A phase moves some agents along straight-line TCP ("screw") paths, timed by
TOPP-RA at 0.9 rad/s and 0.9 rad/s^2, sampled every control step; the phase lasts as long as the
longest path, and an agent that finishes early repeats its last waypoint. Agents not in a phase
hold their last *commanded* target (not their measured qpos, which would creep under load).
Gripper phases ramp the command by 0.1 per step towards -1 (close) or +1 (open).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import gymnasium as gym
import mplib
import numpy as np
import sapien

from clsdp.constants import ARM_DOF, agent_uid
from clsdp.envs.registry import task_spec
from clsdp.envs.render_profile import STOCK_URDF

JOINT_VEL_LIMIT = 0.9
JOINT_ACC_LIMIT = 0.9
GRIPPER_RAMP = 0.1
JOINT_LINE_POINTS = 20
OPEN, CLOSED = 1.0, -1.0


class PlanningError(RuntimeError):
    """A phase could not be planned; the message names the agent and the phase."""


def make_planner(env: gym.Env, agent_index: int) -> mplib.Planner:
    """An mplib planner for agent `agent_index`, with its base at the agent's mount pose."""
    robot = env.unwrapped.agent.agents[agent_index].robot
    planner = mplib.Planner(
        urdf=str(STOCK_URDF),
        srdf=str(STOCK_URDF.with_suffix(".srdf")),
        user_link_names=[link.get_name() for link in robot.get_links()],
        user_joint_names=[joint.get_name() for joint in robot.get_active_joints()],
        move_group="panda_hand_tcp",
        joint_vel_limits=np.full(ARM_DOF, JOINT_VEL_LIMIT),
        joint_acc_limits=np.full(ARM_DOF, JOINT_ACC_LIMIT),
    )
    base = robot.pose.sp
    planner.set_base_pose(np.concatenate([base.p, base.q]))
    return planner


@dataclass
class MultiArmExecutor:
    """Sends lockstep `pd_joint_pos` actions for all agents of one (single-env) task."""

    env: gym.Env
    steps: int = 0
    success_once: bool = False
    last_info: dict = field(default_factory=dict)
    phase_steps: list[tuple[str, int]] = field(default_factory=list)
    """(phase name, control steps it took), in order."""

    def __post_init__(self) -> None:
        base = self.env.unwrapped
        self.num_agents = base.num_agents
        self.planners = [make_planner(self.env, i) for i in range(self.num_agents)]
        self.arm_targets = [self.measured_qpos(i)[:ARM_DOF].copy() for i in range(self.num_agents)]
        self.gripper = [OPEN] * self.num_agents
        self.max_steps = task_spec(base.TASK_NAME).max_episode_steps
        # Under ManiSkill's FlattenActionSpaceWrapper (used for recording) actions are one vector.
        self.flat_actions = not isinstance(self.env.action_space, gym.spaces.Dict)

    # ------------------------------------------------------------------ state
    def measured_qpos(self, agent_index: int) -> np.ndarray:
        return self.env.unwrapped.agent.agents[agent_index].robot.get_qpos()[0].cpu().numpy()

    def tcp_pose(self, agent_index: int) -> sapien.Pose:
        return self.env.unwrapped.agent.agents[agent_index].tcp.pose.sp

    @property
    def out_of_time(self) -> bool:
        return self.steps >= self.max_steps

    # ------------------------------------------------------------------ phases
    def plan(self, agent_index: int, target: sapien.Pose, phase: str) -> np.ndarray:
        """(T, 7) joint waypoints from the commanded pose to TCP pose `target`.

        A straight-line TCP (screw) path first; if that leaves the joint limits, a straight
        line in joint space to the IK solution nearest the start.
        """
        start = np.concatenate([self.arm_targets[agent_index], self.measured_qpos(agent_index)[ARM_DOF:]])
        planner = self.planners[agent_index]
        goal = np.concatenate([target.p, target.q])
        dt = self.env.unwrapped.control_timestep
        result = planner.plan_screw(goal, start, time_step=dt)
        if result["status"] == "Success":
            return np.asarray(result["position"])[:, :ARM_DOF]
        # One IK start (the current joints): mplib's random restarts draw from a process-wide
        # RNG, which would make a seed's demo depend on the episodes run before it.
        status, solutions = planner.IK(planner.transform_goal_to_wrt_base(goal), start, n_init_qpos=1)
        if status != "Success":
            raise PlanningError(f"{phase}: no path for {agent_uid(agent_index)} (screw failed, IK: {status})")
        end = min(solutions, key=lambda q: np.linalg.norm(q[:ARM_DOF] - start[:ARM_DOF]))[:ARM_DOF]
        line = np.linspace(start[:ARM_DOF], end, num=JOINT_LINE_POINTS)
        return np.asarray(planner.TOPP(line, step=dt)[1])

    def move(self, targets: dict[int, sapien.Pose], phase: str) -> None:
        """Move the listed agents' TCPs to their targets simultaneously."""
        paths = {i: self.plan(i, pose, phase) for i, pose in targets.items()}
        length = max((len(p) for p in paths.values()), default=0)
        for t in range(length):
            for i, path in paths.items():
                self.arm_targets[i] = path[min(t, len(path) - 1)]
            self.step()
        self.phase_steps.append((phase, length))

    def set_gripper(self, commands: dict[int, float], steps: int = 20) -> None:
        """Ramp the listed agents' gripper commands towards their targets over `steps` steps."""
        for _ in range(steps):
            for i, target in commands.items():
                delta = np.clip(target - self.gripper[i], -GRIPPER_RAMP, GRIPPER_RAMP)
                self.gripper[i] = float(np.round(self.gripper[i] + delta, 6))
            self.step()
        self.phase_steps.append(("close" if min(commands.values()) < 0 else "open", steps))

    def hold(self, steps: int) -> None:
        for _ in range(steps):
            self.step()

    def step(self) -> None:
        if self.out_of_time:
            raise PlanningError(f"ran out of the episode's {self.max_steps} steps")
        per_agent = [np.concatenate([self.arm_targets[i], [self.gripper[i]]]).astype(np.float32) for i in range(self.num_agents)]
        action = np.concatenate(per_agent) if self.flat_actions else {agent_uid(i): a for i, a in enumerate(per_agent)}
        _, _, _, _, info = self.env.step(action)
        self.steps += 1
        self.last_info = info
        self.success_once |= bool(info["success"][0])

    @property
    def success(self) -> bool:
        """Success at the last executed step."""
        return bool(self.last_info.get("success", [False])[0])
