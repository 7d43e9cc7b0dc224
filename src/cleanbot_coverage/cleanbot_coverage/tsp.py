"""The TSP solver layer (thesis Sec. 2.4): every planner of the project solves its tours here.

Costs are a full matrix (symmetric or asymmetric). LKH (through elkai) needs integer weights, so costs are
scaled to integers with as much precision as the solver's integer range allows, and the tour's cost is
evaluated again on the original floats. Open tours get a dummy node that is free to enter and leave.
"""
from __future__ import annotations

import itertools
import time
from dataclasses import dataclass

import elkai
import numpy as np

# LKH multiplies every weight by its PRECISION (100) in 32-bit integers: with weights above about 2.1e7 it
# overflows and aborts the process (measured here: 2e7 works, 5e7 trips `Gain % Precision == 0`).
MAX_INTEGER_WEIGHT = 10_000_000


@dataclass(frozen=True)
class Tour:
    order: tuple[int, ...]   # node indices in visiting order; a closed tour returns to order[0] implicitly
    cost: float              # on the original costs
    closed: bool
    seconds: float


def tour_cost(costs: np.ndarray, order, closed: bool) -> float:
    order = list(order)
    legs = list(zip(order, order[1:] + order[:1])) if closed else list(zip(order, order[1:]))
    return float(sum(costs[a, b] for a, b in legs))


def scale_to_integers(costs: np.ndarray) -> np.ndarray:
    """Integer costs proportional to the given ones, the largest mapped to MAX_INTEGER_WEIGHT."""
    if not np.isfinite(costs).all() or (costs < 0).any():
        raise ValueError("costs must be finite and non-negative")
    largest = float(costs.max())
    if largest == 0:
        return np.zeros(costs.shape, dtype=np.int64)
    return np.rint(costs * (MAX_INTEGER_WEIGHT / largest)).astype(np.int64)


def solve_tsp(costs, closed: bool = True, start: int | None = None, runs: int = 10) -> Tour:
    """A short tour through every node; `start` fixes the first node (open tours then start there)."""
    begin = time.perf_counter()
    costs = np.asarray(costs, dtype=float)
    n = len(costs)
    if costs.ndim != 2 or costs.shape != (n, n) or n == 0:
        raise ValueError(f"costs must be a non-empty square matrix, got shape {costs.shape}")
    if start is not None and not 0 <= start < n:
        raise ValueError(f"start node {start} is outside 0..{n - 1}")
    work = costs.copy()
    np.fill_diagonal(work, 0.0)
    if not closed:
        # A dummy node joined to every node at no cost turns an open path into a closed tour; with a fixed
        # start only the arc dummy -> start is free, so the path must begin there.
        work = np.pad(work, ((0, 1), (0, 1)))
        if start is not None:
            big = float(work.max()) * (n + 1) + 1.0
            work[n, :n] = big
            work[n, start] = 0.0
    size = len(work)
    if size <= 8:
        order = _brute_force(work)
    else:
        integer = scale_to_integers(work)
        order = elkai.DistanceMatrix(integer.tolist()).solve_tsp(runs=runs)[:-1]
    order = _rotate(order, n if not closed else (start if start is not None else order[0]))
    if not closed:
        order = order[1:]  # drop the dummy
        if start is not None and order[0] != start:
            order = order[::-1]  # a symmetric solution may run the path backwards
    return Tour(tuple(int(v) for v in order), tour_cost(costs, order, closed), closed, time.perf_counter() - begin)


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
