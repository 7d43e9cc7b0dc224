"""Equality generalized TSP (E-GTSP, thesis Sec. 2.4): a tour through exactly one node of every cluster.

Two tools, used by `cleanbot_coverage.tsp.solve_gtsp`:
- the same-size transformation of Behzad and Modarres [8] (thesis Sec. 2.4, Sec. 4.1.3) that turns an E-GTSP into
  an ATSP on the same nodes, so any TSP solver applies;
- a g-tour improver working on the GTSP itself, a large-neighbourhood search in the spirit of GLNS (Smith and
  Imeson 2017): remove some clusters, insert them again at their cheapest position with their cheapest node, then
  local search (re-insert each cluster, 2-opt on symmetric costs, and the exact node selection for the cluster
  order), accepted by simulated annealing. The transformation alone leaves LKH 1-1.5% above the best-known
  values on 53gil262/64lin318 after 1000 trials (about 3 s); the improver closes that gap in about a second.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit

from cleanbot_coverage.interruption import check_interrupted

# Simulated annealing on the typical edge: a worsening of a tenth of an edge is accepted with probability 1/e at
# the start, of a thousandth of an edge at the end (on 89pcb442 0.1 beat 0.3 and 0.03, 3 seeds each).
HOT, COLD = 0.1, 0.001
NOISE = 1.0
# Above this many clusters the local search re-inserts a cluster only next to its NEAR_CLUSTERS nearest clusters
# (by the shortest arc between their nodes, either way) instead of at every position: the full scan made one
# improver iteration cost O(m^2) and the whole search about n^3 (issue 16, item 7). The coverage GTSPs (at most a
# few dozen patches a component) keep the full scan.
NEAR_FROM_CLUSTERS = 100
NEAR_CLUSTERS = 16


@dataclass(frozen=True)
class Clusters:
    """Disjoint clusters over nodes 0..n-1, flattened for the jitted code: members of cluster k are
    `nodes[offsets[k]:offsets[k + 1]]`; `cluster_of[v]` is v's cluster (-1: v is in none)."""
    nodes: np.ndarray
    offsets: np.ndarray
    cluster_of: np.ndarray

    @property
    def count(self) -> int:
        return len(self.offsets) - 1

    def members(self, k: int) -> np.ndarray:
        return self.nodes[self.offsets[k]:self.offsets[k + 1]]

    @staticmethod
    def from_lists(clusters, n: int) -> Clusters:
        lists = [np.asarray(c, dtype=np.int64).ravel() for c in clusters]
        if not lists:
            raise ValueError("a GTSP needs at least one cluster")
        cluster_of = np.full(n, -1, dtype=np.int64)
        for k, members in enumerate(lists):
            if len(members) == 0:
                raise ValueError(f"cluster {k} is empty")
            if members.min() < 0 or members.max() >= n:
                raise ValueError(f"cluster {k} has nodes outside 0..{n - 1}")
            if len(np.unique(members)) != len(members) or (cluster_of[members] >= 0).any():
                raise ValueError(f"cluster {k} repeats a node or shares one with another cluster")
            cluster_of[members] = k
        offsets = np.zeros(len(lists) + 1, dtype=np.int64)
        offsets[1:] = np.cumsum([len(c) for c in lists])
        return Clusters(np.concatenate(lists), offsets, cluster_of)


@dataclass(frozen=True)
class AtspTransform:
    costs: np.ndarray        # (n, n) ATSP costs on the same nodes
    successor: np.ndarray    # the zero-cost cycle inside each cluster: a -> successor[a]
    penalty: float           # M, added to every arc between clusters


def transform_gtsp_to_atsp(costs: np.ndarray, clusters: Clusters, upper_bound: float) -> AtspTransform:
    """The same-size GTSP -> ATSP transformation (Behzad and Modarres [8], thesis Sec. 2.4).

    The nodes of each cluster form a zero-cost cycle a -> next(a); an arc i -> j between clusters costs
    d(next(i), j) + M; other arcs inside a cluster are forbidden. A tour that enters a cluster at j runs round its
    cycle and leaves from prev(j) at cost d(j, k) + M, so it is a g-tour through the first node of every cluster,
    costing the ATSP cost minus m * M. With M = upper_bound + 1 (any g-tour's cost) a tour that splits a cluster
    (m + 1 or more arcs of M) or uses a forbidden arc (cost (m + 1) * M) costs more than that g-tour, so the
    optimal ATSP tours are exactly the optimal g-tours; a small M keeps the integer range for the real costs.
    Every node must be in a cluster.
    """
    n = len(costs)
    if (clusters.cluster_of < 0).any():
        raise ValueError("every node of the transformed problem must belong to a cluster")
    m = clusters.count
    penalty = float(upper_bound) + 1.0
    successor = np.empty(n, dtype=np.int64)
    for k in range(m):
        members = clusters.members(k)
        successor[members] = np.roll(members, -1)
    transformed = costs[successor, :] + penalty
    same_cluster = clusters.cluster_of[:, None] == clusters.cluster_of[None, :]
    transformed[same_cluster] = (m + 1) * penalty
    inside = successor != np.arange(n)
    transformed[np.arange(n)[inside], successor[inside]] = 0.0
    np.fill_diagonal(transformed, 0.0)
    return AtspTransform(transformed, successor, penalty)


def cluster_order_from_atsp_tour(order, clusters: Clusters) -> np.ndarray:
    """The g-tour read off an ATSP tour of the transformed problem: the first node of each cluster's run.

    A heuristic tour may split a cluster into several runs (it then pays M more than it needs); the first run
    counts, and the exact node selection afterwards (`best_nodes_for_cluster_order`) repairs the choice.
    """
    order = np.asarray(order, dtype=np.int64)
    owners = clusters.cluster_of[order]
    # Start right after a cluster change, so a run wrapped round the end of the list is read whole.
    changes = np.flatnonzero(owners != np.roll(owners, 1))
    if len(changes):
        order, owners = np.roll(order, -changes[0]), np.roll(owners, -changes[0])
    seen = np.zeros(clusters.count, dtype=bool)
    g_tour = []
    for node, owner in zip(order, owners):
        if not seen[owner]:
            seen[owner] = True
            g_tour.append(node)
    return np.array(g_tour, dtype=np.int64)


def atsp_tour_from_g_tour(g_tour, transform: AtspTransform) -> list[int]:
    """The ATSP tour of the transformed problem that a g-tour corresponds to (for warm-starting LKH)."""
    order = []
    for node in g_tour:
        current = int(node)
        while True:
            order.append(current)
            current = int(transform.successor[current])
            if current == node:
                break
    return order


def g_tour_cost(costs: np.ndarray, g_tour) -> float:
    g_tour = np.asarray(g_tour, dtype=np.int64)
    return float(costs[g_tour, np.roll(g_tour, -1)].sum())


def best_nodes_for_cluster_order(costs: np.ndarray, g_tour, clusters: Clusters) -> np.ndarray:
    """Keep the order of the clusters, choose the best node in each: exact, by a layered shortest path from every
    node of the smallest cluster round to itself ("cluster optimisation", Fischetti et al. 1997)."""
    tour = np.array(g_tour, dtype=np.int64)
    _cluster_optimise(costs, tour, len(tour), clusters.nodes, clusters.offsets, clusters.cluster_of)
    return tour


def improve_g_tour(costs: np.ndarray, g_tour, clusters: Clusters, *, iterations: int, seed: int,
                   time_limit_s: float | None = None, chunk: int = 50) -> np.ndarray:
    """Large-neighbourhood search on the g-tour (module docstring); returns the best g-tour found.

    Deterministic for a seed when `time_limit_s` is None; with a time limit it stops at the first chunk of
    iterations past the limit.
    """
    import time

    begin = time.perf_counter()
    costs = np.ascontiguousarray(costs, dtype=np.float64)
    tour = np.array(g_tour, dtype=np.int64)
    m = len(tour)
    if m <= 3:
        return best_nodes_for_cluster_order(costs, tour, clusters)
    symmetric = bool(np.allclose(costs, costs.T))
    near = (_nearest_clusters(costs, clusters.nodes, clusters.offsets, NEAR_CLUSTERS)
            if clusters.count > NEAR_FROM_CLUSTERS else np.zeros((0, 0), dtype=np.int64))
    _seed_numba(seed)
    _local_search(costs, tour, m, clusters.nodes, clusters.offsets, clusters.cluster_of, symmetric, near)
    best = tour.copy()
    cost = g_tour_cost(costs, tour)
    mean_edge = max(cost / m, 1e-12)
    hot, cold = HOT * mean_edge, COLD * mean_edge
    done = 0
    while done < iterations:
        check_interrupted()
        progress = done / iterations
        if time_limit_s is not None:
            progress = max(progress, (time.perf_counter() - begin) / time_limit_s)
            if progress >= 1.0:
                break
        steps = min(chunk, iterations - done)
        step_fraction = steps / iterations
        temperature_from = hot * (cold / hot) ** progress
        temperature_to = hot * (cold / hot) ** min(1.0, progress + step_fraction)
        _lns_chunk(costs, tour, best, clusters.nodes, clusters.offsets, clusters.cluster_of, symmetric, steps,
                   temperature_from, temperature_to, near)
        done += steps
    return best


# ---------------------------------------------------------------------------------------------- jitted core

@njit(cache=True)
def _seed_numba(seed):
    np.random.seed(seed)


@njit(cache=True)
def _cost(d, tour, length):
    total = 0.0
    for i in range(length):
        total += d[tour[i], tour[(i + 1) % length]]
    return total


@njit(cache=True)
def _remove_at(tour, length, position):
    for i in range(position, length - 1):
        tour[i] = tour[i + 1]
    return length - 1


@njit(cache=True)
def _insert_after(tour, length, position, node):
    # position -1 inserts at the front
    for i in range(length, position + 1, -1):
        tour[i] = tour[i - 1]
    tour[position + 1] = node
    return length + 1


@njit(cache=True)
def _best_insertion(d, tour, length, nodes, offsets, cluster, noise):
    """Cheapest (position, node) for a cluster: node v between tour[i] and tour[i+1]; noise randomises the
    ranking (GLNS's randomised insertion) without changing the real cost."""
    best_delta, best_score, best_position, best_node = np.inf, np.inf, -1, -1
    for k in range(offsets[cluster], offsets[cluster + 1]):
        v = nodes[k]
        if length == 0:
            return -1, v, 0.0
        for i in range(length):
            a, b = tour[i], tour[(i + 1) % length]
            delta = d[a, v] + d[v, b] - d[a, b] if length > 1 else d[a, v] + d[v, a]
            score = delta
            if noise > 0.0:
                score = delta + noise * np.random.random()
            if score < best_score:
                best_score, best_delta, best_position, best_node = score, delta, i, v
    return best_position, best_node, best_delta


@njit(cache=True)
def _nearest_clusters(d, nodes, offsets, k):
    """(clusters, k): each cluster's k nearest other clusters by the shortest arc between their nodes, either way."""
    count = len(offsets) - 1
    k = min(k, count - 1)
    near = np.empty((count, k), dtype=np.int64)
    gap = np.empty(count)
    for c in range(count):
        for e in range(count):
            best = np.inf
            if e != c:
                for i in range(offsets[c], offsets[c + 1]):
                    for j in range(offsets[e], offsets[e + 1]):
                        best = min(best, d[nodes[i], nodes[j]], d[nodes[j], nodes[i]])
            gap[e] = best
        near[c] = np.argsort(gap)[:k]
    return near


@njit(cache=True)
def _best_insertion_near(d, tour, length, nodes, offsets, cluster, near, where_is):
    """_best_insertion restricted to the arcs on either side of the cluster's nearest clusters in the tour
    (where_is[c]: the position of cluster c)."""
    best_delta, best_position, best_node = np.inf, -1, -1
    for r in range(near.shape[1]):
        q = where_is[near[cluster, r]]
        for i in ((q - 1) % length, q):
            a, b = tour[i], tour[(i + 1) % length]
            for k in range(offsets[cluster], offsets[cluster + 1]):
                v = nodes[k]
                delta = d[a, v] + d[v, b] - d[a, b]
                if delta < best_delta:
                    best_delta, best_position, best_node = delta, i, v
    return best_position, best_node, best_delta


@njit(cache=True)
def _reinsert_each(d, tour, length, nodes, offsets, cluster_of, near):
    """Take each cluster out and put it back at its best position with its best node, while that gains; with a
    non-empty `near`, the best position next to one of its nearest clusters."""
    improved_any = False
    improved = True
    where_is = np.empty(len(offsets) - 1, dtype=np.int64)
    while improved:
        improved = False
        for position in range(length):
            v = tour[position]
            before, after = tour[(position - 1) % length], tour[(position + 1) % length]
            saving = d[before, v] + d[v, after] - d[before, after]
            length = _remove_at(tour, length, position)
            if near.shape[1] > 0 and length > 1:
                for i in range(length):
                    where_is[cluster_of[tour[i]]] = i
                where, node, delta = _best_insertion_near(d, tour, length, nodes, offsets, cluster_of[v], near,
                                                          where_is)
            else:
                where, node, delta = _best_insertion(d, tour, length, nodes, offsets, cluster_of[v], 0.0)
            if delta < saving - 1e-9 * (abs(saving) + 1.0):
                length = _insert_after(tour, length, where, node)
                improved = improved_any = True
            else:
                length = _insert_after(tour, length, position - 1, v)
    return improved_any


@njit(cache=True)
def _two_opt(d, tour, length):
    """First-improvement 2-opt on the cluster order (symmetric costs only: a reversal keeps its cost)."""
    improved_any = False
    improved = True
    while improved:
        improved = False
        for i in range(length - 1):
            a, b = tour[i], tour[i + 1]
            for j in range(i + 2, length if i > 0 else length - 1):
                c, e = tour[j], tour[(j + 1) % length]
                delta = d[a, c] + d[b, e] - d[a, b] - d[c, e]
                if delta < -1e-9 * (abs(d[a, b]) + 1.0):
                    lo, hi = i + 1, j
                    while lo < hi:
                        tour[lo], tour[hi] = tour[hi], tour[lo]
                        lo += 1
                        hi -= 1
                    improved = improved_any = True
                    b = tour[i + 1]
    return improved_any


@njit(cache=True)
def _cluster_optimise(d, tour, length, nodes, offsets, cluster_of):
    """Exact node choice for the fixed cluster order (layered shortest path, anchored at the smallest cluster)."""
    if length < 2:
        return False
    anchor, smallest = 0, 1 << 60
    for i in range(length):
        c = cluster_of[tour[i]]
        if offsets[c + 1] - offsets[c] < smallest:
            smallest, anchor = offsets[c + 1] - offsets[c], i
    order = np.empty(length, dtype=np.int64)
    for i in range(length):
        order[i] = cluster_of[tour[(anchor + i) % length]]
    widest = 0
    for c in order:
        widest = max(widest, offsets[c + 1] - offsets[c])
    value = np.empty(widest)
    next_value = np.empty(widest)
    parent = np.empty((length, widest), dtype=np.int64)
    best_total, best_start, best_last = np.inf, -1, -1
    best_parent = np.empty((length, widest), dtype=np.int64)
    first = order[0]
    for s_index in range(offsets[first], offsets[first + 1]):
        s = nodes[s_index]
        previous = order[0]
        # layer 0 holds only s
        c1 = order[1]
        for j in range(offsets[c1 + 1] - offsets[c1]):
            value[j] = d[s, nodes[offsets[c1] + j]]
            parent[1, j] = s_index - offsets[first]
        previous = c1
        for layer in range(2, length):
            c = order[layer]
            for j in range(offsets[c + 1] - offsets[c]):
                v = nodes[offsets[c] + j]
                best, arg = np.inf, -1
                for i in range(offsets[previous + 1] - offsets[previous]):
                    candidate = value[i] + d[nodes[offsets[previous] + i], v]
                    if candidate < best:
                        best, arg = candidate, i
                next_value[j] = best
                parent[layer, j] = arg
            for j in range(offsets[c + 1] - offsets[c]):
                value[j] = next_value[j]
            previous = c
        for i in range(offsets[previous + 1] - offsets[previous]):
            total = value[i] + d[nodes[offsets[previous] + i], s]
            if total < best_total - 1e-12 * (abs(total) + 1.0):
                best_total, best_start, best_last = total, s_index, i
                best_parent[:, :] = parent
    current_cost = _cost(d, tour, length)
    if best_start < 0 or best_total >= current_cost - 1e-9 * (abs(current_cost) + 1.0):
        return False
    chosen = np.empty(length, dtype=np.int64)
    chosen[0] = nodes[best_start]
    index = best_last
    for layer in range(length - 1, 0, -1):
        chosen[layer] = nodes[offsets[order[layer]] + index]
        index = best_parent[layer, index]
    for i in range(length):
        tour[i] = chosen[i]
    return True


@njit(cache=True)
def _local_search(d, tour, length, nodes, offsets, cluster_of, symmetric, near):
    while True:
        changed = _reinsert_each(d, tour, length, nodes, offsets, cluster_of, near)
        if symmetric:
            changed = _two_opt(d, tour, length) or changed
        changed = _cluster_optimise(d, tour, length, nodes, offsets, cluster_of) or changed
        if not changed:
            return


@njit(cache=True)
def _lns_chunk(d, current, best, nodes, offsets, cluster_of, symmetric, steps, temperature_from, temperature_to,
               near):
    m = len(current)
    current_cost = _cost(d, current, m)
    best_cost = _cost(d, best, m)
    candidate = np.empty(m, dtype=np.int64)
    removed = np.empty(m, dtype=np.int64)
    mean_edge = current_cost / m
    for step in range(steps):
        temperature = temperature_from * (temperature_to / temperature_from) ** (step / max(steps, 1))
        candidate[:] = current
        length = m
        # up to a third of the clusters (at most 30): small instances need a wide enough neighbourhood too
        count = 1 + np.random.randint(0, max(3, min(m // 3, 30)))
        kind = np.random.randint(0, 4)
        if kind == 3:        # reverse a run: on asymmetric costs no other move turns a stretch round
            start = np.random.randint(0, m)
            for r in range(count // 2 + 1):
                a, b = (start + r) % m, (start + count - r) % m
                if r >= count - r:
                    break
                candidate[a], candidate[b] = candidate[b], candidate[a]
            count = 0
        elif kind == 0:        # a run of consecutive clusters
            start = np.random.randint(0, length)
            for r in range(count):
                position = start % length
                removed[r] = cluster_of[candidate[position]]
                length = _remove_at(candidate, length, position)
        elif kind == 1:      # random clusters
            for r in range(count):
                position = np.random.randint(0, length)
                removed[r] = cluster_of[candidate[position]]
                length = _remove_at(candidate, length, position)
        else:                # the clusters whose removal saves most, with noise
            for r in range(count):
                worst, worst_position = -np.inf, 0
                for position in range(length):
                    a, v = candidate[(position - 1) % length], candidate[position]
                    b = candidate[(position + 1) % length]
                    saving = (d[a, v] + d[v, b] - d[a, b]) * (0.5 + np.random.random())
                    if saving > worst:
                        worst, worst_position = saving, position
                removed[r] = cluster_of[candidate[worst_position]]
                length = _remove_at(candidate, length, worst_position)
        # Half the repairs rank insertions with noise of up to NOISE edges, or a greedy repair would mostly rebuild
        # the tour it started from (measured: the search then never leaves its first local optimum).
        noise = mean_edge * (0.0 if np.random.random() < 0.5 else NOISE * np.random.random())
        for r in range(count - 1, 0, -1):    # insert in random order
            k = np.random.randint(0, r + 1)
            removed[r], removed[k] = removed[k], removed[r]
        for r in range(count):
            where, node, delta = _best_insertion(d, candidate, length, nodes, offsets, removed[r], noise)
            length = _insert_after(candidate, length, where, node)
        _local_search(d, candidate, m, nodes, offsets, cluster_of, symmetric, near)
        candidate_cost = _cost(d, candidate, m)
        if candidate_cost < current_cost or np.random.random() < np.exp(-(candidate_cost - current_cost) / temperature):
            current[:] = candidate
            current_cost = candidate_cost
            if candidate_cost < best_cost - 1e-9 * (abs(best_cost) + 1.0):
                best[:] = candidate
                best_cost = candidate_cost
