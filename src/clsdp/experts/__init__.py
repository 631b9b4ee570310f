"""Scripted multi-arm experts: per-arm mplib screw planning plus a lockstep multi-arm executor.

`solve(env, seed)` (in `clsdp.experts.solve`) runs the task's solution on a reset env; every
action it sends is a `pd_joint_pos` action, exactly what a policy must output.
"""
