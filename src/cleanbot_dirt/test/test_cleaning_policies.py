"""The cleaning policies of Sec. 6.2 (issue 14, item 4, pure core): the Poisson quantile rule exactly on hand-made
cases and Fig. 6.3's checks, the weights, and the bounded-time policy's budget."""
import math

import numpy as np
import pytest

from cleanbot_dirt.cleaning_policies import (
    bounded_dirt_cells,
    bounded_time_cells,
    poisson_quantile,
    weighted_prediction,
)


def _quantile_by_hand(mean: float, confidence: float) -> int:
    """The smallest k with sum_{j <= k} e^-m m^j / j! >= confidence."""
    k, cdf, pmf = 0, math.exp(-mean), math.exp(-mean)
    while cdf < confidence:
        k += 1
        pmf *= mean / k
        cdf += pmf
    return k


@pytest.mark.parametrize("mean", [0.3, 1.0, 2.5, 5.0, 9.0, 20.0])
@pytest.mark.parametrize("confidence", [0.5, 0.9, 0.95, 0.99])
def test_the_poisson_quantile_is_the_smallest_count_whose_cdf_reaches_the_confidence(mean, confidence):
    assert poisson_quantile(mean, confidence) == _quantile_by_hand(mean, confidence)


def test_fig_6_3s_checks_cells_of_rate_5_and_9_stay_out_of_d_max_9_and_14_at_95_percent():
    # Fig. 6.3's caption: at d_max 9 the cells with lambda <= 5 are not cleaned, at d_max 14 those with lambda <= 9
    # (the dirt expected over one unit of time, at 95 %).
    assert poisson_quantile(5.0, 0.95) == 9 and poisson_quantile(9.0, 0.95) == 14
    expected = np.array([[5.0, 5.5, 9.0, 9.5, 0.0]])
    assert bounded_dirt_cells(expected, 9.0) == [(0, 1), (0, 2), (0, 3)]
    assert bounded_dirt_cells(expected, 14.0) == [(0, 3)]


def test_weights_bring_a_room_into_the_plan():
    expected = np.full((2, 3), 3.0)
    assert bounded_dirt_cells(expected, 9.0) == []
    weights = np.ones((2, 3))
    weights[:, 2] = 3.0            # 300 % in the right-hand "room"
    assert bounded_dirt_cells(expected, 9.0, weights=weights) == [(0, 2), (1, 2)]
    assert np.array_equal(weighted_prediction(expected, weights)[:, 2], [9.0, 9.0])


def test_the_horizon_adds_the_dirt_that_falls_while_the_robot_cleans():
    expected = np.array([[8.0, 5.0, 1.0]])
    rate = np.array([[0.01, 0.01, 0.0]])          # per second
    minutes_per_cell = lambda cells: 60.0 * len(cells)   # noqa: E731
    at_start = bounded_dirt_cells(expected, 9.0)
    with_horizon = bounded_dirt_cells(expected, 9.0, rate_per_s=rate, tour_duration_s=minutes_per_cell,
                                      horizon=True)
    assert at_start == [(0, 0)]
    assert set(at_start) <= set(with_horizon) and (0, 1) in with_horizon   # 5 + 0.6 per minute of the run
    with pytest.raises(ValueError, match="horizon"):
        bounded_dirt_cells(expected, 9.0, horizon=True)


def _tour_seconds(cells):
    """A stand-in tour: 5 s per cell plus the way out to the farthest one and back at 1 cell per second."""
    return 5.0 * len(cells) + 2.0 * max((abs(r) + abs(c) for r, c in cells), default=0)


def test_bounded_time_stays_under_the_budget_and_grows_with_it():
    rng = np.random.default_rng(0)
    expected = rng.exponential(3.0, (8, 8))
    previous: list = []
    for tau_max in (10.0, 30.0, 60.0, 120.0, 400.0):
        cells, duration, left = bounded_time_cells(expected, tau_max, _tour_seconds)
        assert duration < tau_max and duration == _tour_seconds(cells)
        assert cells[:len(previous)] == previous          # a larger budget keeps what a smaller one chose
        chosen_min = min((expected[c] for c in cells), default=math.inf)
        assert left <= chosen_min                          # the dirtiest cells go first
        previous = cells
    assert len(previous) == 64 and left == 0.0            # a budget for everything cleans everything


@pytest.mark.parametrize("tau_max", [4.0, 10.0, 33.0, 61.0, 120.0, 399.0, 1000.0])
def test_bisection_finds_the_cells_the_incremental_search_finds_when_tours_grow_with_the_cells(tau_max):
    expected = np.random.default_rng(1).exponential(3.0, (8, 8))
    calls = {"incremental": 0, "bisection": 0}
    results = {}
    for search in calls:
        def counted(cells, search=search):
            calls[search] += 1
            return _tour_seconds(cells)
        results[search] = bounded_time_cells(expected, tau_max, counted, search=search)
    assert results["bisection"] == results["incremental"]
    chosen = len(results["incremental"][0])
    assert calls["bisection"] <= 2 * math.ceil(math.log2(chosen + 2)) + 2   # O(log n) tours, not n
    if chosen > 8:
        assert calls["bisection"] < calls["incremental"]


def test_the_search_spends_few_tours_on_many_cells_and_none_far_beyond_the_answer():
    # A thousand-cell floor whose tours grow as tours through random points do (about sqrt(k) plus a per-cell
    # part): the large tours dominate the planning time, so few may be solved, and none of twice the answer.
    expected = np.random.default_rng(2).exponential(3.0, (40, 30))
    sizes = []

    def tour(cells):
        sizes.append(len(cells))
        return 20.0 + 6.0 * math.sqrt(len(cells)) + 0.3 * len(cells)

    for tau_max in (150.0, 240.0, 400.0):
        sizes.clear()
        cells, duration, _ = bounded_time_cells(expected, tau_max, tour, search="bisection")
        answer = max(k for k in range(1201) if 20.0 + 6.0 * math.sqrt(k) + 0.3 * k < tau_max)
        assert len(cells) == answer and duration < tau_max
        assert max(sizes) <= 1.5 * answer, sizes
        assert sum(k > 0.5 * answer for k in sizes) <= 6, sizes


def test_bad_policy_inputs_are_refused():
    with pytest.raises(ValueError, match="confidence"):
        poisson_quantile(1.0, 1.0)
    with pytest.raises(ValueError, match="d_max"):
        bounded_dirt_cells(np.ones((2, 2)), -1.0)
    with pytest.raises(ValueError, match="tau_max"):
        bounded_time_cells(np.ones((2, 2)), 0.0, _tour_seconds)
    with pytest.raises(ValueError, match="unknown search"):
        bounded_time_cells(np.ones((2, 2)), 10.0, _tour_seconds, search="greedy")
    with pytest.raises(ValueError, match="weights"):
        weighted_prediction(np.ones((2, 2)), np.ones((3, 2)))
    with pytest.raises(ValueError, match="non-negative"):
        weighted_prediction(np.array([[np.nan]]))
