"""For every task: a success configuration placed through the env's API reads success=True, a
fresh reset reads False, and near-misses that the stricter checks exist for read False."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from transforms3d.euler import euler2quat
from transforms3d.quaternions import qmult

from clsdp.envs.make import make_env
from clsdp.envs.objects import CUBE_HALF_SIZE
from clsdp.envs.registry import TASK_SPECS


def place(env, actor, xyz, quat=(1.0, 0.0, 0.0, 0.0)):
    env.unwrapped.place_actor(actor, torch.tensor(np.array([xyz]), dtype=torch.float32), torch.tensor(np.array([quat]), dtype=torch.float32))


def success(env) -> bool:
    return bool(env.unwrapped.evaluate()["success"][0])


@pytest.fixture
def make_task():
    envs = []

    def _make(task):
        env = make_env(task, obs_mode="state")
        env.reset(seed=0)
        assert not success(env), "a fresh reset must not already be a success"
        envs.append(env)
        return env

    yield _make
    for env in envs:
        env.close()


def close_gripper_on(env, agent: int, actor, steps: int = 4) -> dict:
    """Put `actor` between `agent`'s open fingers, hold every arm still and close that agent's gripper."""
    u = env.unwrapped
    place(env, actor, u.tcp_position(agent)[0].tolist())
    hold = {f"panda-{i}": np.append(a.robot.get_qpos()[0, :7].numpy(), -1.0 if i == agent else 1.0).astype(np.float32)
            for i, a in enumerate(u.agent.agents)}
    for _ in range(steps):
        env.step(hold)
    return u.evaluate()


@pytest.mark.parametrize(("task", "agent", "actor", "others"), [
    ("TwoRobotsStackCube", 0, "cubeA", ["cubeB"]),
    ("ThreeRobotsStackCube", 1, "cubeB", ["cubeA", "cubeC"]),
    ("PlaceFood", 0, "meat", []),
])
def test_grasp_conditions_report_which_object_its_arm_holds(make_task, task, agent, actor, others):
    """`<object>_grasped` (its own arm holds it) is what the progress table shows between reaching and placing."""
    env = make_task(task)
    u = env.unwrapped
    assert not any(bool(v[0]) for k, v in u.evaluate().items() if k.endswith("_grasped"))
    target = u.meat if actor == "meat" else next(c for c in u.cubes if c.name == actor)
    info = close_gripper_on(env, agent, target)
    assert bool(info[f"{actor}_grasped"][0]) and not bool(info[f"{actor}_released"][0])
    assert not any(bool(info[f"{name}_grasped"][0]) for name in others)


def test_lift_barrier_level_lift_succeeds_cantilever_fails(make_task):
    env = make_task("LiftBarrier")
    u = env.unwrapped
    yaw = euler2quat(0, 0, np.pi / 2)
    place(env, u.barrier, (0.0, 0.0, 0.2), yaw)
    assert success(env)
    # One arm lifting one end: the barrier tilts 25 degrees about world x.
    tilted = qmult(euler2quat(0.45, 0, 0), yaw)
    place(env, u.barrier, (0.0, 0.0, 0.2), tilted)
    info = u.evaluate()
    assert bool(info["success_original"][0]) and not bool(info["success"][0])
    env.reset(seed=0)
    assert not success(env)


def test_place_food(make_task):
    env = make_task("PlaceFood")
    u = env.unwrapped
    pot = u.pot.pose.p[0].tolist()
    place(env, u.lid, (pot[0], pot[1] + 0.5, 0.3))
    place(env, u.meat, (pot[0], pot[1], 0.03))
    assert success(env)
    place(env, u.meat, (pot[0] + 0.15, pot[1], 0.03))
    assert not success(env)


def test_two_robots_stack_cube(make_task):
    env = make_task("TwoRobotsStackCube")
    u = env.unwrapped
    gx, gy, _ = u.goal.pose.p[0].tolist()
    place(env, u.cubes[0], (gx, gy, CUBE_HALF_SIZE))
    place(env, u.cubes[1], (gx, gy + 0.01, 3 * CUBE_HALF_SIZE))
    assert success(env) and bool(u.evaluate()["success_original"][0])
    place(env, u.cubes[1], (gx, gy + 0.05, CUBE_HALF_SIZE))
    assert not success(env) and not bool(u.evaluate()["success_original"][0])
    # The stack held 2 cm above the table: RoboFactory's check does not ask A to lie on it.
    place(env, u.cubes[0], (gx, gy, CUBE_HALF_SIZE + 0.02))
    place(env, u.cubes[1], (gx, gy, 3 * CUBE_HALF_SIZE + 0.02))
    info = u.evaluate()
    assert bool(info["success_original"][0]) and not bool(info["success"][0])


def test_three_robots_stack_cube(make_task):
    env = make_task("ThreeRobotsStackCube")
    u = env.unwrapped
    gx, gy, _ = u.goal.pose.p[0].tolist()
    for level, cube in enumerate(u.cubes):
        place(env, cube, (gx, gy, (2 * level + 1) * CUBE_HALF_SIZE))
    assert success(env) and bool(u.evaluate()["success_original"][0])
    place(env, u.cubes[2], (gx + 0.3, gy, CUBE_HALF_SIZE))
    assert not success(env) and not bool(u.evaluate()["success_original"][0])
    # A 0.13 m from the goal, B and C leaning 3 cm towards it: RoboFactory checks only B's and C's distance.
    for level, cube in enumerate(u.cubes):
        place(env, cube, (gx + 0.13 - 0.03 * level, gy, (2 * level + 1) * CUBE_HALF_SIZE))
    info = u.evaluate()
    assert bool(info["success_original"][0]) and not bool(info["success"][0])


def test_camera_alignment_needs_the_steak_in_front_of_the_lens(make_task):
    env = make_task("CameraAlignment")
    u = env.unwrapped
    cx, cy, _ = u.camera.pose.p[0].tolist()
    place(env, u.camera, (cx, cy, 0.3))
    place(env, u.meat, (cx + 0.3, cy, 0.35))
    assert success(env)
    place(env, u.meat, (cx - 0.3, cy, 0.35))  # lifted, but behind the camera
    info = u.evaluate()
    assert bool(info["success_original"][0]) and not bool(info["success"][0])


def test_take_photo(make_task):
    env = make_task("TakePhoto")
    u = env.unwrapped
    # panda-2 raises its hand in front of where the camera will be; the steak is in that hand.
    reach = torch.tensor([[0.0, 0.0, 0.0, -np.pi / 2, 0.0, np.pi / 2, np.pi / 4, 0.04, 0.04]])
    u.agent.agents[2].robot.set_qpos(reach)
    place(env, u.meat, tuple(u.tcp_position(2)[0].tolist()))
    # The camera goes under panda-3's fingertips so that they touch the shutter button.
    g = u.camera_geometry
    tcp3 = u.tcp_position(3)[0].tolist()
    camera_xyz = (tcp3[0] - g.button_offset[0], tcp3[1] - g.button_offset[1], tcp3[2] - g.button_top_z - 0.01)
    place(env, u.camera, camera_xyz)
    assert success(env)
    place(env, u.camera, (camera_xyz[0], camera_xyz[1], camera_xyz[2] - 0.1))  # hovering 11 cm above
    info = u.evaluate()
    assert bool(info["button_reached"][0]) and not bool(info["button_pressed"][0]) and not success(env)


@pytest.mark.parametrize("task", list(TASK_SPECS))
def test_every_task_reports_robofactorys_check(make_task, task):
    """Evaluation records `success_original` only from this key: a task without it would read 0 %."""
    assert "success_original" in make_task(task).unwrapped.evaluate()
