"""A solver's result is always a tour of the problem asked (issue 13, item 12): LKH stopped by its time limit
before its first tour handed back the previous problem's tour, which the layer returned as success."""
import math

import numpy as np
import pytest

from cleanbot_coverage.tsp import _checked_tour, solve_gtsp, solve_tsp


def _points_costs(n: int, seed: int) -> np.ndarray:
    points = np.random.default_rng(seed).uniform(0, 100, (n, 2))
    return np.linalg.norm(points[:, None] - points[None], axis=2)


def test_a_tight_time_limit_after_a_small_problem_gives_a_tour_of_the_new_problem_or_a_clear_error():
    small = solve_tsp(_points_costs(20, 0), backend="lkh")
    assert sorted(small.order) == list(range(20))
    try:
        tour = solve_tsp(_points_costs(300, 1), backend="lkh", time_limit_s=0.05)
    except ValueError as error:
        assert "found no tour of these 300 nodes" in str(error)
    else:
        assert sorted(tour.order) == list(range(300))


def test_an_order_that_is_no_permutation_of_the_problem_is_refused():
    assert _checked_tour([2, 0, 1], 3, "lkh", None) == [2, 0, 1]
    for wrong in ([0, 1], [0, 1, 1], [0, 1, 3], list(range(20))):
        with pytest.raises(ValueError, match="found no tour of these 3 nodes"):
            _checked_tour(wrong, 3, "lkh", 0.05)


@pytest.mark.parametrize("limit", [math.inf, math.nan, 0.0, -1.0])
def test_a_time_limit_must_be_a_positive_number_of_seconds(limit):
    costs = _points_costs(12, 2)
    with pytest.raises(ValueError, match="time_limit_s must be a positive number"):
        solve_tsp(costs, backend="ortools", time_limit_s=limit)
    with pytest.raises(ValueError, match="time_limit_s must be a positive number"):
        solve_gtsp(costs, [[0, 1], [2, 3], list(range(4, 12))], time_limit_s=limit)
