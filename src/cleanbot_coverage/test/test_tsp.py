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


def _points(seed, n):
    points = np.random.default_rng(seed).uniform(0, 10, (n, 2))
    return np.linalg.norm(points[:, None] - points[None], axis=2)


@pytest.mark.parametrize("backend", ["lkh", "ortools"])
@pytest.mark.parametrize("closed,start", [(True, None), (True, 4), (False, None), (False, 4)])
def test_every_backend_solves_open_closed_and_fixed_start_tours_optimally(backend, closed, start):
    costs = _points(3, 9) if closed else np.random.default_rng(4).uniform(1, 10, (9, 9))
    tour = solve_tsp(costs, closed=closed, start=start, backend=backend, time_limit_s=1.0)
    assert sorted(tour.order) == list(range(9)) and tour.backend == backend
    if start is not None:
        assert tour.order[0] == start
    assert tour.cost == pytest.approx(_optimum(costs, closed, start), rel=1e-6)


def test_lkh_finds_the_berlin52_optimum(shared_data_dir):
    from cleanbot_coverage.tsplib import read_tsplib

    instance = read_tsplib(shared_data_dir / "tsplib" / "berlin52.tsp")
    assert solve_tsp(instance.costs).cost == 7542


def test_warm_start_with_one_trial_keeps_the_previous_tour_quality():
    costs = _points(5, 60)
    first = solve_tsp(costs)
    again = solve_tsp(costs, initial_tour=first.order[::-1], max_trials=1)
    assert again.cost <= first.cost + 1e-9


def test_warm_start_from_a_tour_of_fewer_nodes_inserts_the_new_ones():
    # Ch. 7 replanning: the previous tour lacks the nodes added since, and names one that is gone.
    costs = _points(6, 40)
    previous = list(solve_tsp(costs[:35, :35]).order) + [99]
    tour = solve_tsp(costs, initial_tour=previous, max_trials=5)
    assert sorted(tour.order) == list(range(40))


def test_a_time_limit_bounds_the_solver():
    costs = _points(7, 300)
    tour = solve_tsp(costs, time_limit_s=0.3, backend="ortools")
    assert sorted(tour.order) == list(range(300)) and tour.seconds < 2.0
    tour = solve_tsp(costs, time_limit_s=0.3, runs=50)
    assert tour.seconds < 3.0


def test_integer_costs_reach_the_solver_unchanged():
    costs = np.array([[0, 3, 7], [3, 0, 5], [7, 5, 0]], dtype=float)
    assert scale_to_integers(costs).tolist() == [[0, 3, 7], [3, 0, 5], [7, 5, 0]]


def test_unknown_backend_is_rejected():
    with pytest.raises(ValueError, match="unknown backend"):
        solve_tsp(np.ones((4, 4)), backend="concorde")
