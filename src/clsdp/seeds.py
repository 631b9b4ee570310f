"""The seed split: demonstrations and evaluation never share a seed.

Demo seeds are drawn from [0, EVAL_SEED_START); evaluation uses EVAL_SEED_START, +1, ... (the
paper's 100 unseen episodes are EVAL_SEED_START .. EVAL_SEED_START + 99). Commands refuse seeds
on the wrong side of the split.
"""

from __future__ import annotations

EVAL_SEED_START = 1_000_000
DEFAULT_EVAL_EPISODES = 100


def check_demo_seeds(start: int, count: int) -> None:
    """Raise ValueError if demo seeds start .. start+count-1 reach into the evaluation seeds."""
    if start < 0 or start + count > EVAL_SEED_START:
        raise ValueError(
            f"demo seeds {start}..{start + count - 1} must lie in [0, {EVAL_SEED_START}); "
            f"seeds from {EVAL_SEED_START} on are reserved for evaluation"
        )


def eval_seeds(episodes: int = DEFAULT_EVAL_EPISODES, offset: int = 0) -> list[int]:
    """The fixed evaluation seeds: EVAL_SEED_START + offset, ... (episodes of them)."""
    if offset < 0:
        raise ValueError(f"evaluation seed offset must be >= 0, got {offset}")
    return list(range(EVAL_SEED_START + offset, EVAL_SEED_START + offset + episodes))
