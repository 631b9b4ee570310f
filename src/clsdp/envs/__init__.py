"""Simulation: the multi-arm base env, the six tasks, render profiles and instructions.

Import `clsdp.envs.make.make_env` to build a task; importing `clsdp.envs.tasks` registers the
gymnasium ids.
"""
