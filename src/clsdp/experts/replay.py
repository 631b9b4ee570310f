"""ManiSkill's own `replay_trajectory` tool, run with our task ids registered.

    python -m clsdp.experts.replay --traj-path demos/LiftBarrier/seed_0000000.h5 [ManiSkill's flags]

Takes exactly the flags of ``python -m mani_skill.trajectory.replay_trajectory`` (``--help``
lists them); that module alone cannot build our envs because it never imports
`clsdp.envs.tasks`. The import is at module level so the worker processes that ``-n/--num-envs``
spawns register the tasks too. Outputs (``--save-traj``, ``--save-video``) land next to the input
file, as ManiSkill names them.
"""

import multiprocessing

from mani_skill.trajectory import replay_trajectory

import clsdp.envs.tasks  # noqa: F401  (registers the gym ids `<Task>-rf`)

if __name__ == "__main__":
    multiprocessing.set_start_method("spawn")  # as ManiSkill's own __main__ does
    replay_trajectory.main(replay_trajectory.parse_args())
