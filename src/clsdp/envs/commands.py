"""`clsdp tasks | rollout | render-compare`: thin layers over the env library functions."""

from __future__ import annotations

import tyro

from clsdp.envs.registry import TASK_SPECS


def tasks_command(argv: list[str]) -> None:
    """List the registered RoboFactory tasks (cheap: does not start the simulator)."""
    if argv and argv[0] in ("-h", "--help"):
        print("usage: clsdp tasks\n\nList the six RoboFactory tasks.")
        return
    print(f"{'task':<22} {'gym id':<26} {'agents':>6} {'max steps':>9}")
    for spec in TASK_SPECS.values():
        print(f"{spec.name:<22} {spec.env_id:<26} {spec.num_agents:>6} {spec.max_episode_steps:>9}")


def rollout_command(argv: list[str]) -> None:
    """Run a short rollout; write a video and every agent's camera."""
    from clsdp.envs.preview import PreviewArgs, preview

    args = tyro.cli(PreviewArgs, args=argv, prog="clsdp rollout")
    try:
        written = preview(args)
    except (ValueError, KeyError) as error:  # a bad task, camera size or render profile: one line
        raise SystemExit(f"clsdp rollout: error: {error.args[0] if error.args else error}") from None
    for kind, path in written.items():
        print(f"{kind:<20} {path}")


def render_compare_command(argv: list[str]) -> None:
    """Picture of one scene with stock vs fast Panda meshes."""
    from clsdp.envs.render_compare import CompareArgs, compare_profiles
    from clsdp.envs.render_profile import STOCK_URDF, count_visual_triangles, fast_panda_urdf

    path = compare_profiles(tyro.cli(CompareArgs, args=argv, prog="clsdp render-compare"))
    triangles = {"stock": count_visual_triangles(STOCK_URDF), "fast": count_visual_triangles(fast_panda_urdf())}
    print(f"wrote {path} (top row stock, bottom row fast; Panda visual triangles: {triangles})")
