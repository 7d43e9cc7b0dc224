import itertools

import numpy as np
import pytest

from cleanbot_coverage.tsp import MAX_INTEGER_WEIGHT, scale_to_integers, solve_tsp, tour_cost


def _optimum(costs, closed, start=None):
    n = len(costs)
    best = np.inf
    for order in itertools.permutations(range(n)):
        if start is not None and order[0] != start:
            continue
        best = min(best, tour_cost(costs, order, closed))
    return best


@pytest.mark.parametrize("seed", range(4))
@pytest.mark.parametrize("symmetric", [True, False])
def test_tours_are_optimal_on_small_random_instances(seed, symmetric):
    rng = np.random.default_rng(seed)
    if symmetric:
        points = rng.uniform(0, 10, (9, 2))
        costs = np.linalg.norm(points[:, None] - points[None], axis=2)
    else:
        costs = rng.uniform(1, 10, (9, 9))
    tour = solve_tsp(costs, closed=True)
    assert sorted(tour.order) == list(range(9))
    assert tour.cost == pytest.approx(_optimum(costs, True), rel=1e-6)


@pytest.mark.parametrize("start", [None, 3])
def test_open_paths_with_and_without_a_fixed_start(start):
    rng = np.random.default_rng(7)
    points = rng.uniform(0, 10, (8, 2))
    costs = np.linalg.norm(points[:, None] - points[None], axis=2)
    tour = solve_tsp(costs, closed=False, start=start)
    if start is not None:
        assert tour.order[0] == start
    assert tour.cost == pytest.approx(_optimum(costs, False, start), rel=1e-6)


def test_integer_scaling_stays_in_the_solver_range_and_keeps_proportions():
    costs = np.array([[0.0, 1e-3, 2.5], [1e-3, 0.0, 1e3], [2.5, 1e3, 0.0]])
    scaled = scale_to_integers(costs)
    assert scaled.dtype == np.int64 and scaled.max() == MAX_INTEGER_WEIGHT
    assert scaled[0, 2] / scaled[1, 2] == pytest.approx(2.5e-3, rel=1e-4)


def test_huge_costs_do_not_crash_the_solver():
    rng = np.random.default_rng(2)
    points = rng.uniform(0, 1e9, (12, 2))
    costs = np.linalg.norm(points[:, None] - points[None], axis=2)
    assert sorted(solve_tsp(costs).order) == list(range(12))


def test_non_square_cost_matrix_is_rejected():
    with pytest.raises(ValueError, match="square"):
        solve_tsp(np.zeros((2, 3)))


@pytest.mark.parametrize("bad_value", [np.nan, -1.0, np.inf])
def test_non_finite_or_negative_costs_are_rejected(bad_value):
    costs = np.ones((10, 10))
    costs[2, 5] = bad_value
    with pytest.raises(ValueError, match="finite and non-negative"):
        solve_tsp(costs)


def test_start_outside_the_nodes_is_rejected():
    with pytest.raises(ValueError, match="outside"):
        solve_tsp(np.ones((4, 4)), start=4)
