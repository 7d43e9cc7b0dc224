"""The same-size GTSP -> ATSP transformation (thesis Sec. 2.4) and solve_gtsp, against brute force."""
import itertools

import numpy as np
import pytest

from cleanbot_coverage import gtsp
from cleanbot_coverage.tsp import _brute_force, solve_gtsp, tour_cost


def _instance(kind: str, seed: int, n: int, m: int):
    rng = np.random.default_rng(seed)
    if kind == "asymmetric":
        costs = rng.uniform(1, 100, (n, n))
    else:
        if kind == "clustered":   # clusters are spatial blobs, as GTSPLIB's and the coverage planner's are
            centres = rng.uniform(0, 100, (m, 2))
            labels = np.concatenate([np.arange(m), rng.integers(0, m, n - m)])
            points = centres[labels] + rng.normal(0, 5, (n, 2))
        else:
            labels = np.concatenate([np.arange(m), rng.integers(0, m, n - m)])
            points = rng.uniform(0, 100, (n, 2))
        costs = np.linalg.norm(points[:, None] - points[None], axis=2)
    if kind == "asymmetric":
        labels = np.concatenate([np.arange(m), rng.integers(0, m, n - m)])
    labels = rng.permutation(labels)
    clusters = [np.flatnonzero(labels == k) for k in range(m)]
    np.fill_diagonal(costs, 0.0)
    return costs, clusters


def _gtsp_optimum(costs, clusters, closed=True, start=None):
    """Every cluster order and every choice of one node per cluster (vectorised over the orders)."""
    m = len(clusters)
    if start is not None:
        first = next(k for k, members in enumerate(clusters) if start in members)
        clusters = [np.array([start]) if k == first else members for k, members in enumerate(clusters)]
    # A closed tour may start anywhere: fix the first cluster. A fixed start fixes it too.
    if closed or start is not None:
        first = 0 if start is None else first
        rest = [k for k in range(m) if k != first]
        orders = np.array([(first, *p) for p in itertools.permutations(rest)])
    else:
        orders = np.array(list(itertools.permutations(range(m))))
    best = np.inf
    for choice in itertools.product(*clusters):
        nodes = np.array(choice)[orders]
        legs = costs[nodes[:, :-1], nodes[:, 1:]].sum(axis=1)
        if closed:
            legs = legs + costs[nodes[:, -1], nodes[:, 0]]
        best = min(best, float(legs.min()))
    return best


def _g_tour_is_valid(order, clusters):
    owner = {int(v): k for k, members in enumerate(clusters) for v in members}
    return sorted(owner[v] for v in order) == list(range(len(clusters)))


@pytest.mark.parametrize("seed", range(5))
@pytest.mark.parametrize("kind", ["symmetric", "asymmetric", "clustered"])
def test_optimal_atsp_tour_of_the_transformation_is_an_optimal_g_tour(kind, seed):
    costs, clusters = _instance(kind, seed, 8, 4)
    index = gtsp.Clusters.from_lists(clusters, len(costs))
    greedy = np.array([members[0] for members in clusters])
    transform = gtsp.transform_gtsp_to_atsp(costs, index, gtsp.g_tour_cost(costs, greedy))
    atsp_order = _brute_force(transform.costs)
    atsp_cost = tour_cost(transform.costs, atsp_order, True)
    optimum = _gtsp_optimum(costs, clusters)
    # Same number of nodes, and the ATSP optimum is the GTSP optimum plus m * M.
    assert transform.costs.shape == costs.shape
    assert atsp_cost - len(clusters) * transform.penalty == pytest.approx(optimum)
    g_tour = gtsp.cluster_order_from_atsp_tour(atsp_order, index)
    assert _g_tour_is_valid(g_tour, clusters)
    assert gtsp.g_tour_cost(costs, g_tour) == pytest.approx(optimum)


def test_a_g_tour_and_its_atsp_tour_correspond():
    costs, clusters = _instance("asymmetric", 3, 8, 3)
    index = gtsp.Clusters.from_lists(clusters, 8)
    g_tour = np.array([clusters[2][-1], clusters[0][0], clusters[1][-1]])
    transform = gtsp.transform_gtsp_to_atsp(costs, index, 1000.0)
    atsp_order = gtsp.atsp_tour_from_g_tour(g_tour, transform)
    assert sorted(atsp_order) == list(range(8))
    assert tour_cost(transform.costs, atsp_order, True) == pytest.approx(
        gtsp.g_tour_cost(costs, g_tour) + 3 * transform.penalty)
    assert list(gtsp.cluster_order_from_atsp_tour(atsp_order, index)) == list(g_tour)


@pytest.mark.parametrize("kind", ["symmetric", "asymmetric", "clustered"])
def test_cluster_optimisation_picks_the_best_nodes_for_a_fixed_order(kind):
    costs, clusters = _instance(kind, 11, 14, 5)
    index = gtsp.Clusters.from_lists(clusters, 14)
    order = [2, 0, 4, 1, 3]
    best = min(tour_cost(costs, choice, True) for choice in itertools.product(*(clusters[k] for k in order)))
    chosen = gtsp.best_nodes_for_cluster_order(costs, [clusters[k][0] for k in order], index)
    visited = [int(index.cluster_of[v]) for v in chosen]
    k = visited.index(order[0])
    assert visited[k:] + visited[:k] == order     # the same cycle, possibly from another cluster
    assert gtsp.g_tour_cost(costs, chosen) == pytest.approx(best)


@pytest.mark.parametrize("backend", ["lkh", "ortools", "lns"])
@pytest.mark.parametrize("kind", ["symmetric", "asymmetric", "clustered"])
def test_solve_gtsp_finds_the_optimum_of_small_instances(kind, backend):
    costs, clusters = _instance(kind, 5, 16, 8)
    tour = solve_gtsp(costs, clusters, backend=backend, time_limit_s=5.0 if backend == "ortools" else None)
    assert _g_tour_is_valid(tour.order, clusters)
    assert tour.cost == pytest.approx(_gtsp_optimum(costs, clusters), rel=1e-9)


@pytest.mark.parametrize("kind", ["symmetric", "asymmetric"])
def test_open_g_tours_with_and_without_a_fixed_start(kind):
    costs, clusters = _instance(kind, 8, 12, 8)
    start = int(clusters[3][-1])
    free = solve_gtsp(costs, clusters, closed=False)
    assert free.cost == pytest.approx(_gtsp_optimum(costs, clusters, closed=False))
    fixed = solve_gtsp(costs, clusters, closed=False, start=start)
    assert fixed.order[0] == start and _g_tour_is_valid(fixed.order, clusters)
    assert fixed.cost == pytest.approx(_gtsp_optimum(costs, clusters, closed=False, start=start))


def test_closed_g_tour_with_a_fixed_start_begins_there_and_stays_optimal():
    costs, clusters = _instance("clustered", 9, 12, 6)
    start = int(clusters[2][0])
    tour = solve_gtsp(costs, clusters, start=start)
    assert tour.order[0] == start
    assert tour.cost == pytest.approx(_gtsp_optimum(costs, clusters, start=start))


def test_nodes_in_no_cluster_are_never_visited():
    costs, clusters = _instance("symmetric", 2, 20, 9)
    kept = [members[:1] for members in clusters]
    tour = solve_gtsp(costs, kept)
    assert sorted(tour.order) == sorted(int(m[0]) for m in kept)


def test_warm_start_from_the_previous_g_tour_is_kept_when_nothing_changed(shared_data_dir):
    from cleanbot_coverage.tsplib import read_tsplib

    instance = read_tsplib(shared_data_dir / "gtsplib" / "20kroA100.gtsp")
    first = solve_gtsp(instance.costs, instance.clusters)
    assert first.cost == 9711
    again = solve_gtsp(instance.costs, instance.clusters, initial_tour=first.order, max_trials=1,
                       improvement_iterations=0)
    assert again.cost <= first.cost


def test_invalid_clusters_are_rejected():
    costs = np.ones((6, 6))
    with pytest.raises(ValueError, match="shares one"):
        solve_gtsp(costs, [[0, 1], [1, 2]])
    with pytest.raises(ValueError, match="outside"):
        solve_gtsp(costs, [[0, 9]])
    with pytest.raises(ValueError, match="empty"):
        solve_gtsp(costs, [[0], []])
    with pytest.raises(ValueError, match="no cluster"):
        solve_gtsp(costs, [[0, 1], [2]], start=5)


def test_each_clusters_nearest_clusters_are_those_of_the_shortest_arcs_either_way():
    costs, clusters = _instance("asymmetric", 12, 30, 10)
    index = gtsp.Clusters.from_lists(clusters, len(costs))
    near = gtsp._nearest_clusters(np.ascontiguousarray(costs, float), index.nodes, index.offsets, 4)
    for c in range(index.count):
        gaps = [np.inf if e == c else min(costs[np.ix_(clusters[c], clusters[e])].min(),
                                          costs[np.ix_(clusters[e], clusters[c])].min())
                for e in range(index.count)]
        assert sorted(np.array(gaps)[near[c]]) == pytest.approx(sorted(gaps)[:4])
        assert c not in near[c]


def test_large_instances_search_near_clusters_and_stay_as_good_as_the_full_scan():
    # A GTSPLIB-style instance of 130 clusters: the improver's local search re-inserts a cluster only beside its
    # nearest clusters there (gtsp.NEAR_FROM_CLUSTERS); its tours are valid and as short as the full scan's.
    from cleanbot_coverage.tsplib import random_euclidean_gtsp

    instance = random_euclidean_gtsp(650, np.random.default_rng(3))
    assert len(instance.clusters) > gtsp.NEAR_FROM_CLUSTERS
    costs = instance.costs.astype(float)
    index = gtsp.Clusters.from_lists(instance.clusters, len(costs))
    start = [int(members[0]) for members in instance.clusters]
    near = gtsp.improve_g_tour(costs, start, index, iterations=300, seed=0)
    assert _g_tour_is_valid(near, instance.clusters)
    limit = gtsp.NEAR_FROM_CLUSTERS
    try:
        gtsp.NEAR_FROM_CLUSTERS = 10 ** 9
        full = gtsp.improve_g_tour(costs, start, index, iterations=300, seed=0)
    finally:
        gtsp.NEAR_FROM_CLUSTERS = limit
    assert gtsp.g_tour_cost(costs, near) <= 1.01 * gtsp.g_tour_cost(costs, full)
    assert gtsp.g_tour_cost(costs, near) < 0.5 * gtsp.g_tour_cost(costs, start)


def test_the_near_local_search_ends_with_the_best_nodes_and_as_short_as_the_full_scan():
    # From a shuffled tour of 120 clusters: the don't-look local search (every cluster marked at the start) gives
    # a valid g-tour, keeps no node choice that the exact cluster optimisation would change, and comes within 3 %
    # of the full-scan local search from the same tour.
    from cleanbot_coverage.tsplib import random_euclidean_gtsp

    instance = random_euclidean_gtsp(600, np.random.default_rng(5))
    costs = instance.costs.astype(float)
    index = gtsp.Clusters.from_lists(instance.clusters, len(costs))
    assert index.count > gtsp.NEAR_FROM_CLUSTERS
    near = gtsp._nearest_clusters(costs, index.nodes, index.offsets, gtsp.NEAR_CLUSTERS)
    start = np.array([int(members[0]) for members in instance.clusters])
    np.random.default_rng(0).shuffle(start)
    tour = start.copy()
    gtsp._local_search_near(costs, tour, len(tour), index.nodes, index.offsets, index.cluster_of, True, near,
                            np.ones(index.count, dtype=bool))
    assert _g_tour_is_valid(tour, instance.clusters)
    searched = gtsp.g_tour_cost(costs, tour)
    assert gtsp.g_tour_cost(costs, gtsp.best_nodes_for_cluster_order(costs, tour, index)) == pytest.approx(searched)
    full = start.copy()
    gtsp._local_search(costs, full, len(full), index.nodes, index.offsets, index.cluster_of, True,
                       np.zeros((0, 0), dtype=np.int64))
    assert searched <= 1.03 * gtsp.g_tour_cost(costs, full)
    assert searched < 0.5 * gtsp.g_tour_cost(costs, start)
