"""The seed splits: demo, validation and evaluation seeds never meet."""

from __future__ import annotations

import pytest

from clsdp.seeds import EVAL_SEED_START, VAL_SEED_START, check_demo_seeds, split_seeds


def test_each_split_starts_at_its_own_seed() -> None:
    assert split_seeds("demo", 2, 5) == [5, 6]
    assert split_seeds("val", 2) == [VAL_SEED_START, VAL_SEED_START + 1]
    assert split_seeds("eval", 2, 3) == [EVAL_SEED_START + 3, EVAL_SEED_START + 4]


def test_a_split_refuses_seeds_that_reach_the_next_one() -> None:
    with pytest.raises(ValueError, match="reach the evaluation seeds"):
        split_seeds("val", 3, EVAL_SEED_START - VAL_SEED_START - 2)
    with pytest.raises(ValueError, match="reserved for validation and evaluation"):
        split_seeds("demo", 3, VAL_SEED_START - 2)
    check_demo_seeds(VAL_SEED_START - 3, 3)  # the last demo seeds below the split are allowed
    with pytest.raises(ValueError, match="offset must be >= 0"):
        split_seeds("val", 1, -1)
