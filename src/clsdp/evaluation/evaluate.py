"""Evaluate a trained team on fixed seeds and write its results file (`clsdp eval`).

    clsdp eval --task LiftBarrier --method clsdp --checkpoint runs/lift --episodes 100 --workers 2 \
        --out results/LiftBarrier_clsdp.json --video-episodes 0 1

Seeds are `clsdp.seeds.eval_seeds` (disjoint from every demo seed), or with `--seed-split val`
the validation seeds (unseen scenes for choosing a recipe without peeking at the evaluation
seeds); instructions are the held-out phrasings unless `--instruction-split train`. Writes one results file
(`clsdp.eval/2`, see `clsdp.evaluation.results`) and optional mp4s next to it. Finished episodes
are journaled beside it until then, so the same command run again after a kill resumes
(`clsdp.evaluation.journal`).

`--seed-split demo` is a labelled diagnostic: it rolls out on the demo seeds 0, 1, ... (the
scenes the policy was trained on, with the training phrasings unless told otherwise); its
results file says `"seed_split": "demo"` and `clsdp report` refuses it in its tables.
"""

from __future__ import annotations

import dataclasses
import shlex
from dataclasses import dataclass
from pathlib import Path

from clsdp.envs.registry import TaskSpec, task_spec
from clsdp.evaluation.journal import EvalJournal, journal_path, weights_identity
from clsdp.evaluation.perturbations import Perturbation, parse_perturbation
from clsdp.evaluation.results import Episode, EvalResults, Parameters, save_results
from clsdp.evaluation.rollout import RolloutSettings, evaluate
from clsdp.locks import writing
from clsdp.methods import DEFAULT_METHOD, DeploySettings, MethodName, MethodSpec, get_method
from clsdp.models.action_expert import LatentFrom
from clsdp.provenance import PROGRAM, args_config, git_commit, package_tree
from clsdp.runs.team_loader import TeamLoader, check_camera, check_task
from clsdp.seeds import SeedSplit, split_seeds


@dataclass
class EvalArgs:
    """Evaluate one method on one task over the fixed evaluation seeds."""

    task: str
    checkpoint: Path
    """Run directory written by `clsdp train` (holds agent<i>/ or joint/)."""
    method: MethodName = DEFAULT_METHOD
    """A registered method (`clsdp.methods`)."""
    episodes: int = 100
    seed_offset: int = 0
    """Start at the offset-th seed of the split."""
    seed_split: SeedSplit = "eval"
    """`eval`: the held-out evaluation seeds. `val`: the held-out validation seeds (recipe choices).
    `demo`: the demo seeds (training scenes), a diagnostic."""
    workers: int = 1
    instruction_split: str | None = None
    """`heldout` or `train` phrasings (default: heldout for eval and val seeds, train for demo seeds)."""
    sampler: str | None = None
    """ddpm (default: the checkpoint's) or ddim."""
    num_inference_steps: int | None = None
    n_action_steps: int | None = None
    """Actions executed of each predicted chunk before the policy plans again (default: the checkpoint's)."""
    latent_from: LatentFrom = "sample"
    """CLS-DP: z sampled from each agent's prior (the method), the prior's mean, or z = 0 (analyses)."""
    camera_height: int = 240
    """Must match the demos the policy was trained on."""
    camera_width: int = 320
    max_steps: int | None = None
    """Override the task's max_episode_steps (smoke runs only)."""
    out: Path | None = None
    """Results file (default results/<task>_<method>.json)."""
    video_episodes: tuple[int, ...] = ()
    """Indices (into this run's seeds) of the episodes to save as mp4."""
    overwrite: bool = False
    """Replace an existing results file at --out (without it, one is refused, as `clsdp data build` does)."""
    perturb: str | None = None
    """One agent's fault, `KIND:agent=I,start=S,steps=K` with KIND camera_black, camera_frozen, action_delay
    or agent_stop (`clsdp.evaluation.perturbations`): a robustness analysis, which `clsdp report` keeps out of
    its tables."""


def eval_command_line(args: EvalArgs) -> str:
    """The `clsdp eval` command line that runs `args` (every option that differs from its default), which
    the results file records under `config.command`, however the evaluation was started."""
    words = [PROGRAM, "eval"]
    for spec in dataclasses.fields(args):
        value = getattr(args, spec.name)
        if spec.default is not dataclasses.MISSING and value == spec.default:
            continue
        flag = "--" + spec.name.replace("_", "-")
        if isinstance(value, bool):
            words.append(flag if value else f"--no-{spec.name.replace('_', '-')}")
        elif isinstance(value, tuple):
            words += [flag, *map(str, value)]
        else:
            words += [flag, str(value)]
    return shlex.join(words)


def run_evaluation(args: EvalArgs) -> tuple[Path, EvalResults]:
    """Evaluate and write the results file; return (path, results)."""
    _check_args(args)
    spec = task_spec(args.task)
    perturbation = _perturbation(args.perturb, spec)
    method = get_method(args.method)
    loader = TeamLoader(args.checkpoint, method.name, spec.num_agents,
                        DeploySettings(args.sampler, args.num_inference_steps, args.latent_from, args.n_action_steps))
    seeds = split_seeds(args.seed_split, args.episodes, args.seed_offset)
    instruction_split = args.instruction_split or ("train" if args.seed_split == "demo" else "heldout")
    out = args.out or Path("results") / f"{spec.name}_{args.method}.json"
    with writing(out):  # one evaluation per results file (and its journal) at a time
        return _evaluate(args, spec, method, loader, seeds, instruction_split, out, perturbation)


def _evaluate(args: EvalArgs, spec: TaskSpec, method: MethodSpec, loader: TeamLoader, seeds: list[int],
              instruction_split: str, out: Path, perturbation: Perturbation | None) -> tuple[Path, EvalResults]:
    if out.exists() and not args.overwrite:
        raise ValueError(f"{out} exists (an earlier evaluation's results): --overwrite to replace it, or another --out")
    settings = RolloutSettings(
        task=spec.name, make_team=loader, camera_hw=(args.camera_height, args.camera_width),
        instruction_split=instruction_split, max_steps=args.max_steps,
        video_dir=out.parent / "videos" / out.stem if args.video_episodes else None,
        video_seeds=tuple(seeds[i] for i in args.video_episodes),
        perturbation=perturbation,
    )
    check_task(args.checkpoint, method, spec.num_agents, spec.name)
    check_camera(args.checkpoint, method, spec.num_agents, (args.camera_height, args.camera_width))
    info = loader.describe()  # loads the checkpoints once here: a bad one fails before any worker starts
    config, commit = {**args_config(args), "command": eval_command_line(args)}, git_commit()
    journal = EvalJournal(journal_path(out), {
        "config": {k: v for k, v in config.items() if k not in ("workers", "command")}, "code": package_tree(),
        "weights": weights_identity(loader.deployed_checkpoints())})
    episodes = _episodes_resuming(journal, settings, seeds, args.workers)
    results = EvalResults(
        task=spec.name, num_agents=spec.num_agents, method=method.name, method_label=method.label,
        preset=info["preset"], encoder=info["encoder"], checkpoint=str(args.checkpoint), config=config,
        commit=commit, instruction_split=instruction_split, seed_split=args.seed_split,
        parameters=Parameters(deployment=info["deployment_parameters"], training_only=info["training_only_parameters"]),
        episodes=tuple(episodes),
        dataset_fingerprint=info["dataset_fingerprint"], trained_config=info["trained_config"],
        trained_task=info["trained_task"],
    )
    save_results(results, out)
    journal.remove()
    return out, results


def _check_args(args: EvalArgs) -> None:
    """Refuse values that would run something other than asked, before any work starts."""
    for name in ("episodes", "workers", "max_steps", "num_inference_steps", "n_action_steps"):
        value = getattr(args, name)
        if value is not None and value < 1:
            raise ValueError(f"--{name.replace('_', '-')} must be >= 1, got {value}")
    if args.sampler not in (None, "ddpm", "ddim"):
        raise ValueError(f"--sampler must be ddpm or ddim, got {args.sampler!r}")
    outside = [i for i in args.video_episodes if not 0 <= i < args.episodes]
    if outside:
        raise ValueError(f"--video-episodes {outside} are not among this run's {args.episodes} episodes (0..{args.episodes - 1})")


def _perturbation(text: str | None, spec: TaskSpec) -> Perturbation | None:
    """`--perturb`'s fault, refused here when it names an agent the task does not have."""
    if text is None:
        return None
    perturbation = parse_perturbation(text)
    if perturbation.agent >= spec.num_agents:
        raise ValueError(f"--perturb {text!r}: {spec.name} has agents 0..{spec.num_agents - 1}")
    return perturbation


def _episodes_resuming(journal: EvalJournal, settings: RolloutSettings, seeds: list[int], workers: int) -> list[Episode]:
    """Every seed's episode, sorted by seed: those `journal` already holds, the others rolled out (and journaled)."""
    finished, set_aside = journal.finished()
    if set_aside:
        print(f"clsdp eval: starting over: {set_aside}")
    elif finished:
        print(f"clsdp eval: resuming: {len(finished)} of {len(seeds)} episodes already in {journal.path}")
    journal.start(keep=not set_aside)
    done = {e.seed for e in finished}
    rolled = evaluate(settings, [s for s in seeds if s not in done], workers, journal.append)
    return sorted(finished + [Episode(**dataclasses.asdict(e)) for e in rolled], key=lambda e: e.seed)
