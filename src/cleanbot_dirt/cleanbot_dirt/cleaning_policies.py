"""The cleaning policies of thesis Sec. 6.2 on a learned Poisson dirt map: which cells a cleaning run visits.

    weighted_prediction(expected, weights)        w_c d_c(t), Eq. 6.7 with the user's weights (default 100 %)
    poisson_quantile(mean, confidence)            the smallest k with P(N <= k) >= confidence, N ~ Poisson(mean)
    bounded_dirt_cells(expected, d_max, ...)      Eqs. 6.9/6.10 as Sec. 6.2.1 computes them
    bounded_time_cells(expected, tau_max, ...)    Eq. 6.11 as Sec. 6.2.2 computes it

Bounded dirt, as the thesis states its procedure: the chosen cells are reset (N^c = 0 after cleaning), and every
other cell's weighted (1 - delta) quantile is compared with d_max; the policy is the set of cells whose quantile
exceeds d_max. Those quantiles are per cell: each unchosen cell stays at or below d_max with probability at least
1 - delta, which does not bound the probability that the maximum over all cells stays below d_max (Eq. 6.10's
event) jointly; with M independent cells that joint probability is only bounded by (1 - delta)^M. The prediction
is at the policy's start t; `horizon_s` predicts at t + tau instead (the dirt that falls while the robot cleans),
where tau is the run's duration from `tour_duration_s`, found as a fixed point.

Bounded time: the cells by decreasing weighted expected dirt are added one at a time, and the tour through them is
solved again, until the next cell would make the run last tau_max or longer. The quantiles are not needed, since
for delta < 0.5 the cell with the highest expected dirt also has the highest (1 - delta) quantile (Sec. 6.2.2).
The tour is the caller's: tour_duration_s(cells) gives the run's duration through the (row, col) cells from the
dock and back (the solver layer over shortest collision-free paths, at constant speed).
"""
from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np
from scipy import stats

Cells = list[tuple[int, int]]
TourDuration = Callable[[Cells], float]


def weighted_prediction(expected: np.ndarray, weights: np.ndarray | None = None) -> np.ndarray:
    """w_c d_c: the expected dirt of every cell (Eq. 6.7) times the user's weight of it (1.0 = 100 %)."""
    expected = np.asarray(expected, float)
    if not np.isfinite(expected).all() or (expected < 0).any():
        raise ValueError("expected dirt must be finite and non-negative")
    if weights is None:
        return expected.copy()
    weights = np.asarray(weights, float)
    if weights.shape != expected.shape:
        raise ValueError(f"weights of shape {weights.shape} for a map of {expected.shape}")
    if not np.isfinite(weights).all() or (weights < 0).any():
        raise ValueError("weights must be finite and non-negative")
    return weights * expected


def poisson_quantile(mean, confidence: float) -> np.ndarray:
    """The smallest k with P(N <= k) >= confidence for N ~ Poisson(mean), element-wise (0 where the mean is 0)."""
    if not 0.0 < confidence < 1.0:
        raise ValueError(f"the confidence 1 - delta must lie in (0, 1), got {confidence}")
    mean = np.asarray(mean, float)
    quantile = stats.poisson.ppf(confidence, np.maximum(mean, 1e-300))
    return np.where(mean > 0, quantile, 0.0)


def bounded_dirt_cells(expected: np.ndarray, d_max: float, confidence: float = 0.95,
                       weights: np.ndarray | None = None, rate_per_s: np.ndarray | None = None,
                       tour_duration_s: TourDuration | None = None, horizon: bool = False,
                       max_iterations: int = 20) -> Cells:
    """The bounded-dirt policy (Sec. 6.2.1): the cells (row, col) whose weighted (1 - delta) quantile of the dirt
    exceeds d_max. expected: the dirt expected at the start t (PoissonDirtMap.expected_dirt). With horizon, the
    prediction is at t + tau(policy): expected + rate_per_s x tau, iterated from tau = 0 until the chosen cells
    repeat (tour_duration_s gives tau), at most max_iterations times."""
    if not (np.isfinite(d_max) and d_max >= 0):
        raise ValueError(f"d_max must be a non-negative number, got {d_max}")
    weighted_now = weighted_prediction(expected, weights)
    w = np.ones_like(weighted_now) if weights is None else np.asarray(weights, float)

    def chosen_at(tau_s: float) -> Cells:
        dirt = np.asarray(expected, float) + (0.0 if rate_per_s is None else np.asarray(rate_per_s, float) * tau_s)
        rows, cols = np.nonzero(w * poisson_quantile(dirt, confidence) > d_max)
        return list(zip(rows.tolist(), cols.tolist()))

    cells = chosen_at(0.0)
    if not horizon:
        return cells
    if rate_per_s is None or tour_duration_s is None:
        raise ValueError("the horizon t + tau needs rate_per_s and tour_duration_s")
    for _ in range(max_iterations):
        following = chosen_at(float(tour_duration_s(cells)))
        if following == cells:
            break
        cells = following
    return cells


def bounded_time_cells(expected: np.ndarray, tau_max_s: float, tour_duration_s: TourDuration,
                       weights: np.ndarray | None = None) -> tuple[Cells, float, float]:
    """The bounded-time policy (Sec. 6.2.2): (cells in the order added, the run's duration, the highest weighted
    expected dirt left in an unchosen cell). Cells of no expected dirt are never added."""
    if not (np.isfinite(tau_max_s) and tau_max_s > 0):
        raise ValueError(f"tau_max must be a positive number of seconds, got {tau_max_s}")
    weighted = weighted_prediction(expected, weights)
    order = np.argsort(-weighted, axis=None, kind="stable")
    chosen: Cells = []
    duration = float(tour_duration_s([]))   # the dock and back: nothing to clean
    if duration >= tau_max_s:
        return [], duration, float(weighted.max())
    for flat in order:
        row, col = np.unravel_index(flat, weighted.shape)
        if weighted[row, col] <= 0:
            break
        candidate = chosen + [(int(row), int(col))]
        longer = float(tour_duration_s(candidate))
        if longer >= tau_max_s:
            break
        chosen, duration = candidate, longer
    return chosen, duration, _highest_left(weighted, chosen)


def _highest_left(weighted: np.ndarray, chosen: Sequence[tuple[int, int]]) -> float:
    left = weighted.copy()
    for row, col in chosen:
        left[row, col] = 0.0
    return float(left.max())
