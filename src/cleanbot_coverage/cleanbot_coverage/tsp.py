"""The TSP/GTSP solver layer (thesis Sec. 2.4): every planner of the project solves its tours here.

    solve_tsp(costs, closed=True, start=None, ...)             symmetric or asymmetric TSP
    solve_gtsp(costs, clusters, closed=True, start=None, ...)  E-GTSP: exactly one node of every cluster

Both take a full cost matrix (symmetric or asymmetric, finite, non-negative), open or closed tours, a fixed start
node, a warm start from a previous tour (ch. 7 replans often with few changes: nodes of the old tour that are gone
are dropped, new ones inserted where cheapest), a time budget and a trial budget, a backend and a seed.

Backends (licences in `backends.py`): `lkh` (LKH-3 through elkai; research and non-commercial use only) and
`ortools` (Apache-2.0). The default is LKH, chosen by measurement (benchmarks/tsp_solvers.py, seed 0, 2-core
Xeon): on the 21 TSPLIB instances LKH found 20 optima (lin318 +0.27%) in at most 3.5 s, OR-Tools' guided local
search was 1.36% above the optima on average (max 5.8%) after 3 s each. For the GTSP the default is the g-tour
improver of `gtsp.py` alone from a greedy tour (`lns`), DEFAULT_GTSP_RESTARTS runs of
DEFAULT_GTSP_ITERATIONS_PER_CLUSTER iterations per cluster: LKH on the same-size transformation first, then four
runs of 25 per cluster (the default until issue 16) took 20-360 s on 400-1032 nodes, about n^3; the figures of both
on the shared GTSPLIB files and on generated instances of 500-1000 nodes are in docs/results.md#tsp-solvers. LKH
on the transformation alone was 0.44% above the best-known values on average (max 4.7%, 89pcb442).

Integer weights: LKH and OR-Tools read integers. Costs that are integers already and fit the solver's range are
passed unchanged (TSPLIB distances stay exact); others are scaled so the largest becomes MAX_INTEGER_WEIGHT,
which bounds the rounding error of a tour to n / 2 units in 1e7 of the largest cost. A tour's cost is always
evaluated again on the original costs.
"""
from __future__ import annotations

import itertools
import math
import time
from dataclasses import dataclass

import numpy as np

from cleanbot_coverage import backends, gtsp

# LKH multiplies every weight by its PRECISION (100) in 32-bit integers: with weights above about 2.1e7 it
# overflows and aborts the process (measured here: 2e7 works, 5e7 trips `Gain % Precision == 0`).
MAX_INTEGER_WEIGHT = 10_000_000
BACKENDS = backends.BACKENDS
DEFAULT_BACKEND = "lkh"
GTSP_BACKENDS = BACKENDS + ("lns",)      # lns: no TSP solver, the g-tour improver alone from a greedy start
DEFAULT_GTSP_BACKEND = "lns"
DEFAULT_GTSP_RESTARTS = 2
DEFAULT_GTSP_ITERATIONS_PER_CLUSTER = 10
# Above gtsp.NEAR_FROM_CLUSTERS an iteration costs about the clusters it moves, not O(m^2), and a run needs many
# more of them; every run after the first starts from the best tour so far (independent runs scattered by about
# 1 % there; four warm runs of 10000 iterations beat two independent of 20000 on 200rand1000: docs/results.md).
LARGE_GTSP_RESTARTS = 4
LARGE_GTSP_ITERATIONS_PER_CLUSTER = 50
BRUTE_FORCE_MAX_NODES = 8


@dataclass(frozen=True)
class Tour:
    order: tuple[int, ...]   # node indices in visiting order; a closed tour returns to order[0] implicitly
    cost: float              # on the original costs
    closed: bool
    seconds: float
    backend: str = ""


def tour_cost(costs: np.ndarray, order, closed: bool) -> float:
    order = list(order)
    legs = list(zip(order, order[1:] + order[:1])) if closed else list(zip(order, order[1:]))
    return float(sum(costs[a, b] for a, b in legs))


def scale_to_integers(costs: np.ndarray, limit: int = MAX_INTEGER_WEIGHT) -> np.ndarray:
    """Integer costs proportional to the given ones: unchanged when they are integers within `limit`, else
    scaled so the largest is `limit`."""
    costs = np.asarray(costs, dtype=float)
    if not np.isfinite(costs).all() or (costs < 0).any():
        raise ValueError("costs must be finite and non-negative")
    largest = float(costs.max()) if costs.size else 0.0
    if largest == 0:
        return np.zeros(costs.shape, dtype=np.int64)
    if largest <= limit and (costs == np.rint(costs)).all():
        return costs.astype(np.int64)
    return np.rint(costs * (limit / largest)).astype(np.int64)


def solve_tsp(costs, closed: bool = True, start: int | None = None, runs: int = 1, *, initial_tour=None,
              time_limit_s: float | None = None, max_trials: int | None = None, backend: str = DEFAULT_BACKEND,
              seed: int = 0, subgradient: bool = True) -> Tour:
    """A short tour through every node; `start` fixes the first node (open tours then start there).

    runs / max_trials: LKH's runs and trials per run (default: one run of n trials); time_limit_s bounds the
    solver (OR-Tools searches until it, 1 + n / 50 s when not given); initial_tour: a warm start, any sequence of
    node indices (unknown or repeated ones are dropped, missing ones inserted where cheapest); subgradient: LKH's
    ascent for its candidate edges (off: far quicker on large instances, slightly longer tours; backends.lkh_tour).
    """
    begin = time.perf_counter()
    costs = _check_costs(costs)
    n = len(costs)
    _check_backend(backend, BACKENDS)
    _check_time_limit(time_limit_s)
    if start is not None and not 0 <= start < n:
        raise ValueError(f"start node {start} is outside 0..{n - 1}")
    work = costs.copy()
    np.fill_diagonal(work, 0.0)
    dummy = None
    if not closed and start is None:
        # A dummy node joined to every node at no cost turns an open path into a closed tour.
        work = np.pad(work, ((0, 1), (0, 1)))
        dummy = n
    elif not closed:
        # An open path from `start` is a closed tour whose return to `start` is free.
        work[:, start] = 0.0
    first = initial = None
    if initial_tour is not None:
        initial = _complete_tour(work, initial_tour, n)
    if len(work) <= BRUTE_FORCE_MAX_NODES:
        order = _brute_force(work)
        used = "brute force"
    else:
        integer = scale_to_integers(work)
        order = _run_backend(integer, backend, runs, max_trials, time_limit_s, seed, initial, subgradient)
        used = backend
    first = dummy if dummy is not None else (start if start is not None else order[0])
    order = _rotate(order, first)
    if dummy is not None:
        order = order[1:]
    return Tour(tuple(int(v) for v in order), tour_cost(costs, order, closed), closed, time.perf_counter() - begin,
                used)


def solve_gtsp(costs, clusters, closed: bool = True, start: int | None = None, *, initial_tour=None,
               time_limit_s: float | None = None, max_trials: int | None = None,
               improvement_iterations: int | None = None, restarts: int | None = None,
               backend: str = DEFAULT_GTSP_BACKEND,
               seed: int = 0) -> Tour:
    """A short tour through exactly one node of every cluster (E-GTSP, thesis Sec. 2.4, 4.1.3).

    clusters: disjoint lists of node indices; nodes in no cluster are never visited. start: a node the tour
    begins at (its cluster is then visited there). backend `lkh`/`ortools`: that solver on the same-size
    GTSP -> ATSP transformation (Behzad and Modarres [8]), then the g-tour improver; `lns`: the improver alone.
    max_trials: LKH trials (default: the node count); improvement_iterations: of each of `restarts` runs of the
    improver (default `improvement_iterations_for` the cluster count; 0 switches it off); restarts: default
    DEFAULT_GTSP_RESTARTS independent runs, LARGE_GTSP_RESTARTS above gtsp.NEAR_FROM_CLUSTERS clusters, where each
    run after the first starts from the best tour so far;
    time_limit_s bounds the whole call; initial_tour: a previous g-tour (it seeds the backend and the first run of
    the improver).
    """
    begin = time.perf_counter()
    costs = _check_costs(costs)
    n = len(costs)
    _check_backend(backend, GTSP_BACKENDS)
    _check_time_limit(time_limit_s)
    index = gtsp.Clusters.from_lists(clusters, n)
    cluster_lists = [index.members(k) for k in range(index.count)]
    if start is not None:
        if not 0 <= start < n or index.cluster_of[start] < 0:
            raise ValueError(f"start node {start} is outside 0..{n - 1} or in no cluster")
        cluster_lists[index.cluster_of[start]] = np.array([start])
    # The sub-problem on the clustered nodes; `nodes[i]` is the original index of its node i.
    nodes = np.concatenate(cluster_lists)
    local = {int(v): i for i, v in enumerate(nodes)}
    work = costs[np.ix_(nodes, nodes)].copy()
    np.fill_diagonal(work, 0.0)
    local_clusters = [np.array([local[int(v)] for v in members]) for members in cluster_lists]
    dummy = None
    if not closed and start is None:
        work = np.pad(work, ((0, 1), (0, 1)))
        dummy = len(nodes)
        local_clusters.append(np.array([dummy]))
    elif not closed:
        work[:, local[start]] = 0.0
    sub = gtsp.Clusters.from_lists(local_clusters, len(work))
    rng = np.random.default_rng(seed)
    previous = None
    if initial_tour is not None:
        previous = [local[int(v)] for v in initial_tour if int(v) in local]
    g_tour = _greedy_g_tour(work, sub, previous, rng)
    used = "greedy"
    deadline = None if time_limit_s is None else begin + float(time_limit_s)
    if sub.count <= 7:
        g_tour = _exact_g_tour(work, sub)
        used = "exhaustive"
    elif backend in BACKENDS:
        g_tour = _g_tour_through_transformation(work, sub, g_tour, backend, max_trials, deadline, seed)
        used = backend
    iterations = (improvement_iterations_for(sub.count) if improvement_iterations is None
                  else int(improvement_iterations))
    large = sub.count > gtsp.NEAR_FROM_CLUSTERS
    if restarts is None:
        restarts = LARGE_GTSP_RESTARTS if large else DEFAULT_GTSP_RESTARTS
    if sub.count > 7 and iterations > 0:
        # Independent restarts beat one long search: on 89pcb442 single searches end in distinct local optima
        # 0.4-1% above the best-known value whatever their length; the first restart starts at the backend's tour.
        # Large instances restart warm (LARGE_GTSP_RESTARTS).
        best, best_cost = g_tour, gtsp.g_tour_cost(work, g_tour)
        for restart in range(max(1, int(restarts))):
            remaining = None if deadline is None else deadline - time.perf_counter()
            if remaining is not None and remaining <= 0:
                break
            start_tour = (g_tour if restart == 0 else best if large
                          else _greedy_g_tour(work, sub, None, rng))
            found = gtsp.improve_g_tour(work, start_tour, sub, iterations=iterations, seed=seed + restart,
                                        time_limit_s=remaining)
            if gtsp.g_tour_cost(work, found) < best_cost:
                best, best_cost = found, gtsp.g_tour_cost(work, found)
        g_tour = best
        used += "+lns"
    order = [int(v) for v in g_tour]
    first = dummy if dummy is not None else (local[start] if start is not None else order[0])
    order = _rotate(order, first)
    if dummy is not None:
        order = order[1:]
    order = [int(nodes[v]) for v in order]
    return Tour(tuple(order), tour_cost(costs, order, closed), closed, time.perf_counter() - begin, used)


def improvement_iterations_for(clusters: int, per_cluster: int | None = None) -> int:
    """The improver's iterations per run for a GTSP of `clusters` clusters: per_cluster each (default
    DEFAULT_GTSP_ITERATIONS_PER_CLUSTER, LARGE_GTSP_ITERATIONS_PER_CLUSTER above gtsp.NEAR_FROM_CLUSTERS), at least
    500."""
    if per_cluster is None:
        per_cluster = (LARGE_GTSP_ITERATIONS_PER_CLUSTER if clusters > gtsp.NEAR_FROM_CLUSTERS
                       else DEFAULT_GTSP_ITERATIONS_PER_CLUSTER)
    return max(500, int(per_cluster) * int(clusters))


def _g_tour_through_transformation(work, sub, initial, backend, max_trials, deadline, seed):
    """Solve the same-size ATSP transformation with a TSP backend, warm-started at `initial`."""
    upper_bound = gtsp.g_tour_cost(work, initial)
    transform = gtsp.transform_gtsp_to_atsp(work, sub, upper_bound)
    integer = scale_to_integers(transform.costs)
    if len(work) <= BRUTE_FORCE_MAX_NODES:
        order = _brute_force(integer.astype(float))
    else:
        # Half the remaining time for the TSP solver, the rest for the improver (OR-Tools uses all it gets).
        remaining = None if deadline is None else max(0.05, 0.5 * (deadline - time.perf_counter()))
        order = _run_backend(integer, backend, 1, max_trials, remaining, seed,
                             gtsp.atsp_tour_from_g_tour(initial, transform))
    g_tour = gtsp.cluster_order_from_atsp_tour(order, sub)
    g_tour = gtsp.best_nodes_for_cluster_order(work, g_tour, sub)
    # LKH works on rounded costs: keep the warm start where it is better on the real ones.
    return g_tour if gtsp.g_tour_cost(work, g_tour) <= gtsp.g_tour_cost(work, initial) else np.asarray(initial)


def _run_backend(integer, backend, runs, max_trials, time_limit_s, seed, initial, subgradient: bool = True):
    if backend == "lkh":
        order = backends.lkh_tour(integer, runs=runs, max_trials=max_trials, time_limit_s=time_limit_s, seed=seed,
                                  initial_order=initial, subgradient=subgradient)
    else:
        limit = time_limit_s if time_limit_s is not None else 1.0 + len(integer) / 50.0
        order = backends.ortools_tour(integer, time_limit_s=limit, initial_order=initial)
    return _checked_tour(order, len(integer), backend, time_limit_s)


def _checked_tour(order, size: int, backend: str, time_limit_s: float | None) -> list[int]:
    """The backend's tour if it is a permutation of 0..size-1; a ValueError otherwise. LKH (elkai) stopped by its
    time limit before its first tour hands back the previous problem's tour: returned as success, that would be a
    tour of another problem (issue 13, item 12)."""
    order = [int(v) for v in order]
    if len(order) != size or sorted(order) != list(range(size)):
        limit = f" within its time limit of {time_limit_s:g} s" if time_limit_s is not None else ""
        raise ValueError(f"the {backend} solver found no tour of these {size} nodes{limit} (it returned "
                         f"{len(order)} nodes); allow it more time")
    return order


def _check_time_limit(time_limit_s: float | None) -> None:
    if time_limit_s is not None and not (math.isfinite(time_limit_s) and time_limit_s > 0):
        raise ValueError(f"time_limit_s must be a positive number of seconds (None: the solver's own), "
                         f"got {time_limit_s!r}")


def _check_costs(costs) -> np.ndarray:
    costs = np.asarray(costs, dtype=float)
    if costs.ndim != 2 or costs.shape[0] != costs.shape[1] or costs.shape[0] == 0:
        raise ValueError(f"costs must be a non-empty square matrix, got shape {costs.shape}")
    if not np.isfinite(costs).all() or (costs < 0).any():
        raise ValueError("costs must be finite and non-negative")
    return costs


def _check_backend(backend: str, known) -> None:
    if backend not in known:
        raise ValueError(f"unknown backend {backend!r}; known: {', '.join(known)}")


def _complete_tour(work: np.ndarray, initial_tour, real_nodes: int) -> list[int]:
    """A full tour of `work` from a previous one: keep its known nodes in order, insert the others cheapest."""
    size = len(work)
    seen, order = set(), []
    for v in initial_tour:
        v = int(v)
        if 0 <= v < real_nodes and v not in seen:
            seen.add(v)
            order.append(v)
    for v in range(size):
        if v in seen:
            continue
        if len(order) < 2:
            order.append(v)
            continue
        tour = np.asarray(order)
        following = np.roll(tour, -1)
        delta = work[tour, v] + work[v, following] - work[tour, following]
        order.insert(int(np.argmin(delta)) + 1, v)
    return order


def _greedy_g_tour(work: np.ndarray, clusters: gtsp.Clusters, previous, rng) -> np.ndarray:
    """A g-tour by cheapest insertion: the previous g-tour's nodes first (one per cluster), then the missing
    clusters in random order, each at its cheapest position with its cheapest node."""
    chosen, covered = [], set()
    for v in previous or []:
        k = int(clusters.cluster_of[v])
        if k >= 0 and k not in covered:
            covered.add(k)
            chosen.append(int(v))
    for k in rng.permutation(clusters.count):
        if int(k) in covered:
            continue
        members = clusters.members(int(k))
        if not chosen:
            chosen.append(int(members[0]))
            continue
        tour = np.asarray(chosen)
        following = np.roll(tour, -1)
        delta = (work[tour][:, members] + work[members][:, following].T - work[tour, following][:, None])
        position, member = np.unravel_index(int(np.argmin(delta)), delta.shape)
        chosen.insert(int(position) + 1, int(members[member]))
    return np.asarray(chosen, dtype=np.int64)


def _exact_g_tour(work: np.ndarray, clusters: gtsp.Clusters) -> np.ndarray:
    """Every cluster order (first cluster fixed), each with its best nodes: exact for up to 7 clusters."""
    best, best_cost = None, np.inf
    for rest in itertools.permutations(range(1, clusters.count)):
        g_tour = np.array([clusters.members(k)[0] for k in (0, *rest)], dtype=np.int64)
        g_tour = gtsp.best_nodes_for_cluster_order(work, g_tour, clusters)
        cost = gtsp.g_tour_cost(work, g_tour)
        if cost < best_cost:
            best, best_cost = g_tour, cost
    return best


def _rotate(order, first: int) -> list[int]:
    order = list(order)
    k = order.index(first)
    return order[k:] + order[:k]


def _brute_force(costs: np.ndarray) -> list[int]:
    n = len(costs)
    if n <= 2:
        return list(range(n))
    best, best_cost = None, np.inf
    for rest in itertools.permutations(range(1, n)):
        order = (0, *rest)
        cost = tour_cost(costs, order, True)
        if cost < best_cost:
            best, best_cost = list(order), cost
    return best
