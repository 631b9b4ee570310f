"""The seed splits: demonstrations, closed-loop validation and evaluation never share a seed.

Demo seeds are drawn from [0, VAL_SEED_START). Validation uses VAL_SEED_START, +1, ... (unseen
scenes for choosing a recipe in closed loop, so that the choice does not peek at the evaluation
seeds). Evaluation uses EVAL_SEED_START, +1, ... (the paper's 100 unseen episodes are
EVAL_SEED_START .. EVAL_SEED_START + 99). Commands refuse seeds on the wrong side of a split.
"""

from __future__ import annotations

from typing import Literal

VAL_SEED_START = 900_000
EVAL_SEED_START = 1_000_000
DEFAULT_EVAL_EPISODES = 100

SeedSplit = Literal["eval", "val", "demo"]
SEED_SPLITS: tuple[SeedSplit, ...] = ("eval", "val", "demo")
"""`eval`: the held-out evaluation seeds (the tables); `val`: held-out validation seeds (recipe
choices); `demo`: the seeds demos are recorded on (a diagnostic on training scenes)."""


def split_of_seed(seed: int) -> SeedSplit:
    """The split a seed belongs to."""
    return "demo" if seed < VAL_SEED_START else "val" if seed < EVAL_SEED_START else "eval"


def check_demo_seeds(start: int, count: int) -> None:
    """Raise ValueError if demo seeds start .. start+count-1 reach into the validation seeds."""
    if start < 0 or start + count > VAL_SEED_START:
        raise ValueError(
            f"demo seeds {start}..{start + count - 1} must lie in [0, {VAL_SEED_START}); "
            f"seeds from {VAL_SEED_START} on are reserved for validation and evaluation"
        )


def eval_seeds(episodes: int = DEFAULT_EVAL_EPISODES, offset: int = 0) -> list[int]:
    """The fixed evaluation seeds: EVAL_SEED_START + offset, ... (episodes of them)."""
    if offset < 0:
        raise ValueError(f"evaluation seed offset must be >= 0, got {offset}")
    return list(range(EVAL_SEED_START + offset, EVAL_SEED_START + offset + episodes))


def split_seeds(split: SeedSplit, episodes: int, offset: int = 0) -> list[int]:
    """`episodes` seeds of `split` from its offset-th on; ValueError when they leave the split."""
    if split == "eval":
        return eval_seeds(episodes, offset)
    if offset < 0:
        raise ValueError(f"seed offset must be >= 0, got {offset}")
    if split == "demo":
        check_demo_seeds(offset, episodes)
        return list(range(offset, offset + episodes))
    if split != "val":
        raise ValueError(f"seed split {split!r} is not one of {', '.join(SEED_SPLITS)}")
    start = VAL_SEED_START + offset
    if start + episodes > EVAL_SEED_START:
        raise ValueError(f"validation seeds {start}..{start + episodes - 1} reach the evaluation seeds "
                         f"(from {EVAL_SEED_START})")
    return list(range(start, start + episodes))
