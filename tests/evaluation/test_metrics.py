"""Wilson interval against published values; success rate, the paired McNemar test, Holm's adjustment,
parameter efficiency and condition progress by hand."""

import pytest

from clsdp.evaluation.metrics import (
    condition_progress,
    handovers,
    holm_adjusted,
    paired_outcome,
    parameter_efficiency,
    stopping_points,
    success_rate,
    wilson_interval,
)
from clsdp.evaluation.results import Episode


@pytest.mark.parametrize(
    ("successes", "n", "low", "high"),
    [
        # Newcombe (1998), Stat. Med. 17:857, Table I, method 3 (Wilson score, no continuity correction).
        (81, 263, 0.2553, 0.3662),
        (15, 148, 0.0624, 0.1605),
        (0, 20, 0.0, 0.1611),
        (1, 29, 0.0061, 0.1718),
        # By hand: z = 1.959964, centre = (p + z²/2n) / (1 + z²/n), half = z/(1 + z²/n) sqrt(p(1-p)/n + z²/4n²).
        (0, 10, 0.0, 0.2775),
        (10, 10, 0.7225, 1.0),
        (5, 10, 0.2366, 0.7634),
        (81, 100, 0.7222, 0.8749),
    ],
)
def test_wilson_interval_matches_published_values(successes: int, n: int, low: float, high: float) -> None:
    got = wilson_interval(successes, n)
    assert got == pytest.approx((low, high), abs=5e-5)
    assert 0.0 <= got[0] <= successes / n <= got[1] <= 1.0


def test_wilson_interval_widens_with_confidence() -> None:
    low95, high95 = wilson_interval(5, 10, 0.95)
    low99, high99 = wilson_interval(5, 10, 0.99)
    assert low99 < low95 and high99 > high95


@pytest.mark.parametrize(("successes", "n", "confidence"), [(0, 0, 0.95), (3, 2, 0.95), (-1, 2, 0.95), (1, 2, 1.0)])
def test_wilson_interval_rejects_bad_arguments(successes: int, n: int, confidence: float) -> None:
    with pytest.raises(ValueError):
        wilson_interval(successes, n, confidence)


def _episode(seed: int, once: bool, end: bool) -> Episode:
    return Episode(seed=seed, instruction="lift it", success_once=once, success_at_end=end, length=10)


def test_success_rate_counts_the_chosen_flag() -> None:
    episodes = [_episode(0, True, True), _episode(1, True, False), _episode(2, False, False), _episode(3, True, False)]
    assert success_rate(episodes) == 0.75
    assert success_rate(episodes, key="success_at_end") == 0.25
    with pytest.raises(ValueError):
        success_rate([])
    with pytest.raises(ValueError):
        success_rate(episodes, key="length")  # type: ignore[arg-type]


def test_paired_outcome_counts_discordant_seeds_and_tests_them_exactly() -> None:
    # Seeds 0-9: the first solves 0-7, the second 6-9 (listed in another order): only first 6, only second 2, both 2.
    first = [_episode(s, s < 8, False) for s in range(10)]
    second = [_episode(s, s >= 6, False) for s in reversed(range(10))]
    outcome = paired_outcome(first, second)
    assert (outcome.only_first, outcome.only_second, outcome.both) == (6, 2, 2)
    # Exact two-sided binomial test of 6 of 8 at 1/2: 2 * P(X >= 6) = 2 * (28 + 8 + 1) / 256.
    assert outcome.p_value == pytest.approx(74 / 256)
    assert paired_outcome(first, first).p_value == 1.0  # no discordant seed
    assert paired_outcome(first, second, key="success_at_end").both == 0
    with pytest.raises(ValueError, match=r"seeds \[9\] are not in the second"):
        paired_outcome(first, second[1:])


def test_parameter_efficiency_is_mean_percent_per_million() -> None:
    assert parameter_efficiency([50.0, 70.0, 90.0], 2_000_000) == pytest.approx(35.0)
    assert parameter_efficiency([40.0], 500_000) == pytest.approx(80.0)
    with pytest.raises(ValueError):
        parameter_efficiency([], 1_000_000)
    with pytest.raises(ValueError):
        parameter_efficiency([50.0], 0)


def test_condition_progress_counts_episodes_median_first_step_and_those_met_at_reset() -> None:
    def episode(seed: int, first_steps: dict[str, int]) -> Episode:
        return Episode(seed=seed, instruction="i", success_once="success" in first_steps, success_at_end=False,
                       length=50, first_steps=first_steps)

    episodes = [episode(0, {"held": 1, "success": 40}), episode(1, {"held": 1}), episode(2, {"held": 7}),
                episode(3, {})]
    held, success = condition_progress(episodes)  # the most often met first
    assert (held.name, held.reached, held.episodes, held.median_first_step, held.from_first_step) == ("held", 3, 4, 1.0, 2)
    assert (success.name, success.reached, success.median_first_step, success.from_first_step) == ("success", 1, 40.0, 0)


def test_holm_adjusted_steps_down_and_stays_monotone() -> None:
    # Sorted: 0.005 x 4, 0.01 x 3, 0.03 x 2, 0.04 x 1 -> 0.02, 0.03, 0.06, max(0.06, 0.04).
    assert holm_adjusted([0.01, 0.04, 0.03, 0.005]) == pytest.approx([0.03, 0.06, 0.06, 0.02])
    assert holm_adjusted([0.5, 0.6]) == [1.0, 1.0]  # capped at 1
    assert holm_adjusted([0.2]) == [0.2] and holm_adjusted([]) == []


def _stack_episode(seed: int, **first_steps: int) -> Episode:
    return Episode(seed=seed, instruction="stack", success_once=False, success_at_end=False, length=500,
                   success_original_once=False, first_steps=first_steps)


def test_handovers_tell_an_early_a_late_and_a_missing_next_arm_apart() -> None:
    episodes = [
        _stack_episode(0, cubeA_lifted=40, cubeA_placed=120, cubeB_over_goal=150),  # after, 30 steps later
        _stack_episode(1, cubeA_lifted=40, cubeA_placed=100, cubeB_over_goal=110),  # after, 10 steps later
        _stack_episode(2, cubeA_lifted=40, cubeA_placed=130, cubeB_over_goal=90),  # early: before A was placed
        _stack_episode(3, cubeA_lifted=40, cubeB_over_goal=200),  # early: A never placed
        _stack_episode(4, cubeA_lifted=40, cubeA_placed=140),  # never came
        _stack_episode(5),  # nothing happened
    ]
    (a_to_b,) = handovers(episodes, ("cubeA", "cubeB"))
    assert (a_to_b.below, a_to_b.above, a_to_b.episodes) == ("cubeA", "cubeB", 6)
    assert (a_to_b.placed, a_to_b.early, a_to_b.after, a_to_b.never) == (4, 2, 2, 1)
    assert a_to_b.median_delay == 20.0
    three = handovers(episodes, ("cubeA", "cubeB", "cubeC"))
    assert [(h.below, h.above) for h in three] == [("cubeA", "cubeB"), ("cubeB", "cubeC")]


def test_no_handovers_from_files_without_the_placed_condition() -> None:
    assert handovers([_stack_episode(0, cubeA_over_goal=100, cubeB_over_goal=200)], ("cubeA", "cubeB")) == []
    assert handovers([_stack_episode(0, cubeA_placed=100)], ()) == []


def test_every_stacking_episode_stops_at_the_first_phase_it_did_not_reach() -> None:
    won = Episode(seed=9, instruction="stack", success_once=True, success_at_end=True, length=300,
                  success_original_once=True, first_steps={"cubeA_lifted": 40, "success": 300})
    episodes = [
        _stack_episode(0, cubeA_grasped=30),  # held A, never lifted it
        _stack_episode(1, cubeA_grasped=30, cubeA_lifted=40, cubeA_over_goal=90),  # carried, never set down
        _stack_episode(2, cubeA_grasped=30, cubeA_lifted=40, cubeA_over_goal=90, cubeA_placed=130, cubeB_over_goal=100),
        _stack_episode(3, cubeA_grasped=30, cubeA_lifted=40, cubeA_over_goal=90, cubeA_placed=130),  # B stayed
        _stack_episode(4, cubeA_grasped=30, cubeA_lifted=40, cubeA_over_goal=90, cubeA_placed=130, cubeB_over_goal=150,
                       cubeB_placed=190),  # both placed, never at once
        _stack_episode(5),
        won,
    ]
    stops = dict(stopping_points(episodes, ("cubeA", "cubeB")))
    assert list(stops) == ["cubeA not grasped", "cubeA not lifted", "cubeA not over the goal", "cubeA not placed",
                           "cubeB never over the goal", "cubeB over the goal too early", "cubeB not placed",
                           "all placed, never all at once", "success"]
    assert stops == {"cubeA not grasped": 1, "cubeA not lifted": 1, "cubeA not over the goal": 0, "cubeA not placed": 1,
                     "cubeB never over the goal": 1, "cubeB over the goal too early": 1, "cubeB not placed": 0,
                     "all placed, never all at once": 1, "success": 1}
    assert sum(stops.values()) == len(episodes)
    assert stopping_points([_stack_episode(0, cubeA_over_goal=100)], ("cubeA", "cubeB")) == []  # before `placed`
