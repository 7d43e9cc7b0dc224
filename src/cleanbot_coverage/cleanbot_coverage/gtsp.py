"""Equality generalized TSP (E-GTSP, thesis Sec. 2.4): a tour through exactly one node of every cluster.

Two tools, used by `cleanbot_coverage.tsp.solve_gtsp`:
- the same-size transformation of Behzad and Modarres [8] (thesis Sec. 2.4, Sec. 4.1.3) that turns an E-GTSP into
  an ATSP on the same nodes, so any TSP solver applies;
- a g-tour improver working on the GTSP itself, a large-neighbourhood search in the spirit of GLNS (Smith and
  Imeson 2017): remove some clusters, insert them again at their cheapest position with their cheapest node, then
  local search (re-insert each cluster, 2-opt on symmetric costs, and the exact node selection for the cluster
  order), accepted by simulated annealing. The transformation alone leaves LKH 1-1.5% above the best-known
  values on 53gil262/64lin318 after 1000 trials (about 3 s); the improver closes that gap in about a second.
  Above NEAR_FROM_CLUSTERS clusters its moves look only beside each cluster's nearest clusters, with don't-look
  bits, so that an iteration costs about what it moves and a 1000-node instance gets its tens of thousands of
  iterations in about 10 s.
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
# (by the shortest arc between their nodes, either way) instead of at every position, and looks again only at the
# clusters a step touched (don't-look bits): the full scan made one improver iteration cost O(m^2) and the whole
# search about n^3 (issue 16, item 7). Every shared GTSPLIB instance (89pcb442 the largest) and the coverage GTSPs
# (a few dozen patches a component) keep the full scan, which reaches the best-known values there.
NEAR_FROM_CLUSTERS = 90
NEAR_CLUSTERS = 8
# Above NEAR_FROM_CLUSTERS a step's worsening is about one mean edge (median, 200rand1000) and 60 % of the steps
# rebuild the tour they started from: at HOT 0.1 the annealing froze in its first local optimum. Hotter, and up to
# 60 clusters removed a step (below 93 clusters the cap of a third decides); 8 nearest clusters matched 16 in half
# the time (measured on 200rand1000, 4 seeds each: docs/results.md#gtsp-at-scale).
LARGE_HOT, LARGE_COLD = 1.0, 0.003
MAX_REMOVED = 60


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
    hot, cold = (LARGE_HOT, LARGE_COLD) if near.shape[1] > 0 else (HOT, COLD)
    hot, cold = hot * mean_edge, cold * mean_edge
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
                   temperature_from, temperature_to, near, MAX_REMOVED)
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
def _reinsert_each(d, tour, length, nodes, offsets, cluster_of):
    """Take each cluster out and put it back at its best position with its best node, while that gains."""
    improved_any = False
    improved = True
    while improved:
        improved = False
        for position in range(length):
            v = tour[position]
            before, after = tour[(position - 1) % length], tour[(position + 1) % length]
            saving = d[before, v] + d[v, after] - d[before, after]
            length = _remove_at(tour, length, position)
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
    if near.shape[1] > 0:
        everything = np.ones(len(offsets) - 1, dtype=np.bool_)
        _local_search_near(d, tour, length, nodes, offsets, cluster_of, symmetric, near, everything)
        return
    optimised = False    # the tour is the node choice's own result, unchanged since: a second call finds nothing
    while True:
        changed = _reinsert_each(d, tour, length, nodes, offsets, cluster_of)
        if symmetric:
            changed = _two_opt(d, tour, length) or changed
        if optimised and not changed:
            return
        changed = _cluster_optimise(d, tour, length, nodes, offsets, cluster_of) or changed
        optimised = True
        if not changed:
            return


@njit(cache=True)
def _lns_chunk(d, current, best, nodes, offsets, cluster_of, symmetric, steps, temperature_from, temperature_to,
               near, max_removed):
    m = len(current)
    current_cost = _cost(d, current, m)
    best_cost = _cost(d, best, m)
    candidate = np.empty(m, dtype=np.int64)
    removed = np.empty(m, dtype=np.int64)
    mean_edge = current_cost / m
    # Above NEAR_FROM_CLUSTERS: a fifth kind of removal (a cluster and its nearest clusters, which a tour may pass
    # at different times), insertion beside near clusters, and the local search from the clusters the step touched.
    near_mode = near.shape[1] > 0
    marked = np.zeros(len(offsets) - 1, dtype=np.bool_)
    where_is = np.empty(len(offsets) - 1, dtype=np.int64)
    for step in range(steps):
        temperature = temperature_from * (temperature_to / temperature_from) ** (step / max(steps, 1))
        candidate[:] = current
        length = m
        marked[:] = False
        # up to a third of the clusters (at most MAX_REMOVED): small instances need a wide enough neighbourhood too
        count = 1 + np.random.randint(0, max(3, min(m // 3, max_removed)))
        kind = np.random.randint(0, 5 if near_mode else 4)
        if kind == 3:        # reverse a run: on asymmetric costs no other move turns a stretch round
            start = np.random.randint(0, m)
            for r in range(count // 2 + 1):
                a, b = (start + r) % m, (start + count - r) % m
                if r >= count - r:
                    break
                candidate[a], candidate[b] = candidate[b], candidate[a]
            if near_mode:
                for r in range(count + 1):
                    _mark(candidate, m, (start + r) % m, cluster_of, marked, marked)
            count = 0
        elif kind == 4:      # a cluster and its nearest clusters
            count = min(count, near.shape[1] + 1)
            first = cluster_of[candidate[np.random.randint(0, m)]]
            for r in range(count):
                removed[r] = first if r == 0 else near[first, r - 1]
                position = 0
                while cluster_of[candidate[position]] != removed[r]:
                    position += 1
                length = _remove_at(candidate, length, position)
                _mark(candidate, length, position % length, cluster_of, marked, marked)
        elif kind == 0:        # a run of consecutive clusters
            start = np.random.randint(0, length)
            for r in range(count):
                position = start % length
                removed[r] = cluster_of[candidate[position]]
                length = _remove_at(candidate, length, position)
                if near_mode:
                    _mark(candidate, length, position % length, cluster_of, marked, marked)
        elif kind == 1:      # random clusters
            for r in range(count):
                position = np.random.randint(0, length)
                removed[r] = cluster_of[candidate[position]]
                length = _remove_at(candidate, length, position)
                if near_mode:
                    _mark(candidate, length, position % length, cluster_of, marked, marked)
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
                if near_mode:
                    _mark(candidate, length, worst_position % length, cluster_of, marked, marked)
        # Half the repairs rank insertions with noise of up to NOISE edges, or a greedy repair would mostly rebuild
        # the tour it started from (measured: the search then never leaves its first local optimum).
        noise = mean_edge * (0.0 if np.random.random() < 0.5 else NOISE * np.random.random())
        for r in range(count - 1, 0, -1):    # insert in random order
            k = np.random.randint(0, r + 1)
            removed[r], removed[k] = removed[k], removed[r]
        if near_mode:
            _fill_positions(candidate, length, cluster_of, where_is)
        for r in range(count):
            if near_mode:
                where, node, delta = _best_insertion_near(d, candidate, length, nodes, offsets, removed[r], near,
                                                          where_is, noise)
            else:
                where, node, delta = _best_insertion(d, candidate, length, nodes, offsets, removed[r], noise)
            length = _insert_after(candidate, length, where, node)
            if near_mode:
                _fill_positions(candidate, length, cluster_of, where_is)
                _mark(candidate, length, where_is[removed[r]], cluster_of, marked, marked)
        if near_mode:
            _local_search_near(d, candidate, m, nodes, offsets, cluster_of, symmetric, near, marked)
        else:
            _local_search(d, candidate, m, nodes, offsets, cluster_of, symmetric, near)
        candidate_cost = _cost(d, candidate, m)
        if candidate_cost < current_cost or np.random.random() < np.exp(-(candidate_cost - current_cost) / temperature):
            current[:] = candidate
            current_cost = candidate_cost
            if candidate_cost < best_cost - 1e-9 * (abs(best_cost) + 1.0):
                best[:] = candidate
                best_cost = candidate_cost


# ------------------------------------------------------------------ the local search above NEAR_FROM_CLUSTERS
# Don't-look bits (Bentley 1992) on top of the nearest-cluster lists: after an LNS step only the clusters whose tour
# neighbours changed are looked at again, and a look costs O(NEAR_CLUSTERS x cluster size), not O(m); one iteration
# of the improver then costs about the number of clusters the step moved, which is what lets it run the many
# iterations a 200-cluster instance needs within the layer's 10 s (issue 16, item 7). Two bit arrays: one for the
# re-insertion, one for 2-opt; a change marks the clusters it touched in both.

@njit(cache=True)
def _fill_positions(tour, length, cluster_of, where_is):
    where_is[:] = -1
    for i in range(length):
        where_is[cluster_of[tour[i]]] = i


@njit(cache=True)
def _mark(tour, length, position, cluster_of, look_a, look_b):
    """Mark the cluster at `position` and its two tour neighbours for another look by both searches."""
    for r in range(position - 1, position + 2):
        c = cluster_of[tour[r % length]]
        look_a[c] = True
        look_b[c] = True


@njit(cache=True)
def _reinsert_near_marked(d, tour, length, nodes, offsets, cluster_of, near, where_is, look, look_other):
    """Re-insert each marked cluster at its best place: beside one of its nearest clusters, or where it is with
    another of its nodes. where_is is kept current."""
    improved_any = False
    improved = True
    while improved:
        improved = False
        for p in range(length):
            v = tour[p]
            c = cluster_of[v]
            if not look[c]:
                continue
            look[c] = False
            before, after = tour[(p - 1) % length], tour[(p + 1) % length]
            saving = d[before, v] + d[v, after] - d[before, after]
            best_delta, best_edge, best_node = saving - 1e-9 * (abs(saving) + 1.0), -2, -1
            for k in range(offsets[c], offsets[c + 1]):     # where it is, with another node
                u = nodes[k]
                delta = d[before, u] + d[u, after] - d[before, after]
                if delta < best_delta:
                    best_delta, best_edge, best_node = delta, -1, u
            for r in range(near.shape[1]):
                q = where_is[near[c, r]]
                for i in ((q - 1) % length, q):
                    if i == p or i == (p - 1) % length:    # the arcs at v itself: its own place, above
                        continue
                    a, b = tour[i], tour[(i + 1) % length]
                    for k in range(offsets[c], offsets[c + 1]):
                        u = nodes[k]
                        delta = d[a, u] + d[u, b] - d[a, b]
                        if delta < best_delta:
                            best_delta, best_edge, best_node = delta, i, u
            if best_edge == -2:
                continue
            if best_edge == -1:
                tour[p] = best_node
                _mark(tour, length, p, cluster_of, look, look_other)
            else:
                _mark(tour, length, p, cluster_of, look, look_other)
                length = _remove_at(tour, length, p)
                length = _insert_after(tour, length, best_edge if best_edge < p else best_edge - 1, best_node)
                _fill_positions(tour, length, cluster_of, where_is)
                _mark(tour, length, where_is[c], cluster_of, look, look_other)
            improved = improved_any = True
    return improved_any


@njit(cache=True)
def _two_opt_near_marked(d, tour, length, cluster_of, near, where_is, look, look_other):
    """2-opt (symmetric costs) whose new arc joins a marked cluster's node to the node of one of its nearest
    clusters, on either side. where_is is kept current."""
    improved_any = False
    improved = True
    while improved:
        improved = False
        for p in range(length):
            c = cluster_of[tour[p]]
            if not look[c]:
                continue
            look[c] = False
            moved = False
            for r in range(near.shape[1]):
                q = where_is[near[c, r]]
                for side in range(2):
                    # side 0: arcs p and q become (tour[p], tour[q]) and their successors'; side 1: arcs p - 1 and
                    # q - 1 become their tails' and (tour[p], tour[q])
                    i, j = (p, q) if side == 0 else ((p - 1) % length, (q - 1) % length)
                    if i == j or (i + 1) % length == j or (j + 1) % length == i:
                        continue
                    a, b = tour[i], tour[(i + 1) % length]
                    x, y = tour[j], tour[(j + 1) % length]
                    delta = d[a, x] + d[b, y] - d[a, b] - d[x, y]
                    if delta < -1e-9 * (d[a, b] + 1.0):
                        lo, hi = min(i, j) + 1, max(i, j)
                        while lo < hi:
                            tour[lo], tour[hi] = tour[hi], tour[lo]
                            where_is[cluster_of[tour[lo]]] = lo
                            where_is[cluster_of[tour[hi]]] = hi
                            lo += 1
                            hi -= 1
                        for position in (i, (i + 1) % length, j, (j + 1) % length):
                            _mark(tour, length, position, cluster_of, look, look_other)
                        moved = True
                        break
                if moved:
                    break
            if moved:
                improved = improved_any = True
    return improved_any


@njit(cache=True)
def _local_search_near(d, tour, length, nodes, offsets, cluster_of, symmetric, near, marked):
    """The local search of `_local_search` with nearest-cluster lists and don't-look bits, starting from the
    clusters `marked` (consumed). It ends with the best nodes for its cluster order. As with any don't-look bits, it
    misses a gain that opens beside a cluster whose own arcs did not change (a near cluster moved next to a better
    place for it): a last pass over every cluster finds some, but took the improver 2.4 times as long for no
    better tours (200rand1000, 4 seeds)."""
    where_is = np.empty(len(offsets) - 1, dtype=np.int64)
    look_two_opt = marked.copy()
    previous = np.empty(length, dtype=np.int64)
    optimised = False    # as in _local_search
    while True:
        _fill_positions(tour, length, cluster_of, where_is)
        changed = _reinsert_near_marked(d, tour, length, nodes, offsets, cluster_of, near, where_is, marked,
                                        look_two_opt)
        if symmetric:
            changed = _two_opt_near_marked(d, tour, length, cluster_of, near, where_is, look_two_opt,
                                           marked) or changed
        if optimised and not changed:
            return
        previous[:] = tour[:length]
        if _cluster_optimise(d, tour, length, nodes, offsets, cluster_of):
            for i in range(length):
                if tour[i] != previous[i]:
                    _mark(tour, length, i, cluster_of, marked, look_two_opt)
            changed = True
        optimised = True
        if not changed:
            return


@njit(cache=True)
def _best_insertion_near(d, tour, length, nodes, offsets, cluster, near, where_is, noise):
    """_best_insertion restricted to the arcs beside the cluster's nearest clusters in the tour (where_is[c]: the
    position of cluster c, -1 while it is out); the full scan when none of them is in."""
    best_delta, best_score, best_position, best_node = np.inf, np.inf, -1, -1
    for r in range(near.shape[1]):
        q = where_is[near[cluster, r]]
        if q < 0:
            continue
        for i in ((q - 1) % length, q):
            a, b = tour[i], tour[(i + 1) % length]
            for k in range(offsets[cluster], offsets[cluster + 1]):
                v = nodes[k]
                delta = d[a, v] + d[v, b] - d[a, b]
                score = delta
                if noise > 0.0:
                    score = delta + noise * np.random.random()
                if score < best_score:
                    best_score, best_delta, best_position, best_node = score, delta, i, v
    if best_position < 0:
        return _best_insertion(d, tour, length, nodes, offsets, cluster, noise)
    return best_position, best_node, best_delta
