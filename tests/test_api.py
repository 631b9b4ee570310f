"""The Python API (`clsdp.api`): the documented snippet runs as written, `act` is the evaluation's
step, `train` / `evaluate` are the commands' functions, and a folder that is no run is named."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

import clsdp
from clsdp.data.build import BuildConfig, build_dataset
from clsdp.evaluation.rollout import RolloutSettings, run_episode
from clsdp.runs.team_loader import TeamLoader
from helpers.demo_files import write_demo_file

ROOT = Path(__file__).resolve().parents[1]
DOCS_PAGE = ROOT / "docs" / "usage" / "python.md"
START, END = "<!-- python-api:start -->", "<!-- python-api:end -->"
CAMERA = (12, 16)
"""The demo cameras of `write_demo_file`, which the tiny run records."""


def snippet_block(path: Path) -> str | None:
    """The text between the python-api markers of `path` (None when it has none)."""
    text = path.read_text()
    if START not in text:
        return None
    return text.split(START, 1)[1].split(END, 1)[0].strip()


def snippet_code(path: Path) -> str:
    """The ```python block between the markers, as written."""
    block = snippet_block(path)
    assert block is not None, f"{path} has no {START} ... {END} block"
    match = re.fullmatch(r"```python\n(.*?)```", block, re.S)
    assert match, f"the block between the markers of {path} must be one ```python block"
    return match.group(1)


def test_the_documented_snippet_runs_as_written(monkeypatch: pytest.MonkeyPatch,
                                                capsys: pytest.CaptureFixture[str]) -> None:
    code = snippet_code(DOCS_PAGE)
    assert len(code.strip().splitlines()) <= 15
    monkeypatch.chdir(ROOT)  # the snippet names the shipped team by its path in the repository
    namespace: dict = {"__name__": "__snippet__"}
    try:
        exec(compile(code, str(DOCS_PAGE), "exec"), namespace)
    finally:
        if "env" in namespace:
            namespace["env"].close()
    printed = capsys.readouterr().out.strip().splitlines()
    assert printed and re.fullmatch(r"success: (True|False)", printed[-1]), printed
    assert isinstance(namespace["team"], clsdp.DeployedTeam)


def test_the_readme_shows_the_documented_snippet() -> None:
    readme = snippet_block(ROOT / "README.md")
    assert readme is not None, f"README.md lost its {START} block (the Python API snippet)"
    assert readme == snippet_block(DOCS_PAGE), "README.md's python-api block differs from docs/usage/python.md's"


def test_import_clsdp_stays_light_and_exports_the_api_on_first_use() -> None:
    script = "import sys, clsdp; assert 'torch' not in sys.modules and 'clsdp.api' not in sys.modules"
    subprocess.run([sys.executable, "-c", script], check=True)
    import clsdp.api

    assert {"load_team", "make_env", "train", "evaluate", "eval_seeds"} <= set(dir(clsdp))
    assert clsdp.load_team is clsdp.api.load_team and clsdp.make_env is clsdp.api.make_env
    with pytest.raises(AttributeError, match="no attribute 'nope'"):
        _ = clsdp.nope


@pytest.fixture(scope="module")
def tiny_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A 1-step "w/o CLS" LiftBarrier team trained through `clsdp.train` on 12 x 16 demo cameras."""
    root = tmp_path_factory.mktemp("api_run")
    h5 = write_demo_file(root / "demos", steps=(20, 24), image_hw=CAMERA)
    build_dataset(BuildConfig(demos=(h5,), out=root / "dataset.zarr", image_size=64, val_ratio=0.0))
    summaries = clsdp.train("wo_cls", root / "dataset.zarr", root / "run", steps=1, batch_size=2, warmup_steps=0,
                            checkpoint_every=1, log_every=1)
    assert [(s["agent"], s["stage"]) for s in summaries] == [(0, "action-expert"), (1, "action-expert")]
    return root / "run"


class ActionLog(gym.Wrapper):
    """Keeps a copy of every action the env is stepped with."""

    def __init__(self, env: gym.Env) -> None:
        super().__init__(env)
        self.actions: list[dict[str, np.ndarray]] = []

    def step(self, action):
        self.actions.append({k: np.array(v) for k, v in action.items()})
        return self.env.step(action)


def test_act_gives_the_evaluation_runners_actions(tiny_run: Path) -> None:
    """Same run, same seed: the API in a plain loop (every step rendered, the global camera on, a
    fresh env's reset) steps with exactly the actions `run_episode` steps with."""
    steps, seed = 14, clsdp.eval_seeds(1)[0]  # 14 steps: the first chunk of 6 actions, then two re-plans
    team = clsdp.load_team(tiny_run)
    assert (team.method, team.num_agents, team.task, team.camera_hw, team.obs_mode) == \
        ("wo_cls", 2, "LiftBarrier", CAMERA, "rgb")

    runner_env = ActionLog(clsdp.make_env("LiftBarrier", camera_size=CAMERA, global_camera=False,
                                          instruction_split="heldout"))
    settings = RolloutSettings(task="LiftBarrier", make_team=None, camera_hw=CAMERA, max_steps=steps)
    run_episode(runner_env, TeamLoader(tiny_run, "wo_cls", 2)(), settings, seed)
    runner_env.close()

    env = clsdp.make_env("LiftBarrier", camera_size=team.camera_hw, instruction_split="heldout")
    with pytest.raises(RuntimeError, match=r"reset\(env, seed\) before"):
        team.act({})
    obs, _ = env.reset(seed=seed)
    team.reset(env, seed)
    actions = []
    for _ in range(steps):
        actions.append(team.act(obs))
        obs = env.step(actions[-1])[0]
    env.close()
    assert len(runner_env.actions) == len(actions) == steps
    for t, (ours, theirs) in enumerate(zip(actions, runner_env.actions, strict=True)):
        assert ours.keys() == theirs.keys() == {"panda-0", "panda-1"}
        assert all(np.array_equal(ours[k], theirs[k]) for k in ours), t


def test_reset_refuses_an_env_other_than_the_demos(tiny_run: Path) -> None:
    team = clsdp.load_team(tiny_run)
    env = clsdp.make_env("LiftBarrier", camera_size=(16, 16))
    with pytest.raises(ValueError, match=f"env camera 16x16 .* differs from the 12x16 demo cameras the policies of "
                                         f"{re.escape(str(tiny_run))}"):
        team.reset(env, 0)
    env.close()
    env = clsdp.make_env("PlaceFood", camera_size=CAMERA)
    with pytest.raises(ValueError, match="were trained on LiftBarrier demos"):
        team.reset(env, 0)
    env.close()


def test_evaluate_is_clsdp_eval_with_what_the_run_records(tiny_run: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """No method, task or camera size given: the run's (`clsdp eval` would refuse its 240 x 320 default)."""
    import clsdp.api

    asked = []
    monkeypatch.setattr(clsdp.api, "run_evaluation", lambda args: asked.append(args) or (args.out, None))
    clsdp.evaluate(tiny_run, episodes=3, out="r.json", max_steps=2, seed_split="val")
    (args,) = asked
    assert (args.task, args.method, args.checkpoint, args.camera_height, args.camera_width) == \
        ("LiftBarrier-rf", "wo_cls", tiny_run, *CAMERA)
    assert (args.episodes, args.workers, args.out, args.max_steps, args.seed_split) == (3, 1, Path("r.json"), 2, "val")
    clsdp.evaluate(tiny_run, task="PlaceFood", camera_height=24, camera_width=32)
    assert (asked[1].task, asked[1].camera_height, asked[1].camera_width, asked[1].out) == ("PlaceFood", 24, 32, None)


@pytest.mark.slow
def test_evaluate_writes_the_results_file(tiny_run: Path, tmp_path: Path) -> None:
    path, results = clsdp.evaluate(tiny_run, episodes=1, max_steps=2, out=tmp_path / "r.json")
    assert path == tmp_path / "r.json" and path.is_file()
    assert (results.task, results.method, len(results.episodes)) == ("LiftBarrier", "wo_cls", 1)
    assert results.episodes[0].seed == clsdp.eval_seeds(1)[0] and results.episodes[0].length == 2


def test_load_team_names_a_folder_that_is_not_a_run(tmp_path: Path) -> None:
    (tmp_path / "notes.txt").write_text("not a run")
    with pytest.raises(FileNotFoundError, match=f"{re.escape(str(tmp_path))} is not a trained run"):
        clsdp.load_team(tmp_path)
    one_policy = ROOT / "pretrained" / "LiftBarrier_clsdp" / "agent0"  # a policy's folder, not its team's
    with pytest.raises(FileNotFoundError, match=f"{re.escape(str(one_policy))} is not a trained run"):
        clsdp.load_team(one_policy)
    with pytest.raises(FileNotFoundError, match=f"{re.escape(str(tmp_path / 'missing'))}: no such run folder"):
        clsdp.load_team(tmp_path / "missing")
