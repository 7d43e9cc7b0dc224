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
solved again, until the next cell would make the run last tau_max or longer (or, with the same result for tours
that grow with the cells, the longest such prefix is found by bisection). The quantiles are not needed, since
for delta < 0.5 the cell with the highest expected dirt also has the highest (1 - delta) quantile (Sec. 6.2.2).
The tour is the caller's: tour_duration_s(cells) gives the run's duration through the (row, col) cells from the
dock and back (the solver layer over shortest collision-free paths, at constant speed).
"""
from __future__ import annotations

import math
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


BOUNDED_TIME_SEARCHES = ("incremental", "bisection")


def bounded_time_cells(expected: np.ndarray, tau_max_s: float, tour_duration_s: TourDuration,
                       weights: np.ndarray | None = None, search: str = "incremental") -> tuple[Cells, float, float]:
    """The bounded-time policy (Sec. 6.2.2): (cells in the order added, the run's duration, the highest weighted
    expected dirt left in an unchosen cell). Cells of no expected dirt are never added.

    search "incremental" is the thesis's procedure: add the next cell, solve the tour again, stop before tau_max.
    "bisection" finds the same cells with O(log n) tours instead of n: the candidates are a prefix of the cells by
    decreasing weighted dirt, and on shortest-path lengths (a metric) an optimal tour through more cells is never
    shorter, so the longest prefix under tau_max is the first one the incremental search would stop at. With a
    heuristic solver the two may differ where tours are not monotone in the prefix."""
    if not (np.isfinite(tau_max_s) and tau_max_s > 0):
        raise ValueError(f"tau_max must be a positive number of seconds, got {tau_max_s}")
    if search not in BOUNDED_TIME_SEARCHES:
        raise ValueError(f"unknown search '{search}' (one of {', '.join(BOUNDED_TIME_SEARCHES)})")
    weighted = weighted_prediction(expected, weights)
    order = np.argsort(-weighted, axis=None, kind="stable")
    rows, cols = np.unravel_index(order[weighted.ravel()[order] > 0], weighted.shape)
    candidates: Cells = list(zip(rows.tolist(), cols.tolist()))
    duration = float(tour_duration_s([]))   # the dock and back: nothing to clean
    if duration >= tau_max_s:
        return [], duration, float(weighted.max())
    if search == "incremental":
        count = 0
        for k in range(1, len(candidates) + 1):
            longer = float(tour_duration_s(candidates[:k]))
            if longer >= tau_max_s:
                break
            count, duration = k, longer
    else:
        count, duration = _longest_prefix_under(candidates, tau_max_s, tour_duration_s, duration)
    chosen = candidates[:count]
    return chosen, duration, _highest_left(weighted, chosen)


def _longest_prefix_under(candidates: Cells, tau_max_s: float, tour_duration_s: TourDuration,
                          empty_duration: float) -> tuple[int, float]:
    """The largest k with tour_duration_s(candidates[:k]) < tau_max_s, for durations that grow with k.

    First a bracket: k doubles from 1 (small tours are cheap), but once two prefixes are known to fit, the next k
    is at most 1.25 times where the line through them reaches tau_max, so that the first prefix too long is not
    twice the answer (a tour through a thousand cells costs as much as the rest of the search). Then the bracket
    narrows by interpolating tau_max between its ends (durations grow about smoothly with k), halving instead
    whenever two interpolated steps in a row moved the same end (the interpolation then stalls)."""
    n = len(candidates)
    good, good_duration, bad, bad_duration = 0, empty_duration, None, math.inf
    before: tuple[int, float] | None = None
    k = 1
    while bad is None:
        value = float(tour_duration_s(candidates[:k]))
        if value >= tau_max_s:
            bad, bad_duration = k, value
            break
        if k == n:
            return n, value
        if before is not None and value > before[1]:
            crossing = k + (tau_max_s - value) * (k - before[0]) / (value - before[1])
            step = min(2 * k, max(k + 1, math.ceil(1.25 * crossing)))
        else:
            step = 2 * k
        before, good, good_duration = (k, value), k, value
        k = min(n, step)
    same_end, last_end = 0, None
    while bad - good > 1:
        if same_end >= 2 or not math.isfinite(bad_duration) or bad_duration <= good_duration:
            middle = (good + bad) // 2
            same_end = 0
        else:
            share = (tau_max_s - good_duration) / (bad_duration - good_duration)
            middle = min(bad - 1, max(good + 1, good + round(share * (bad - good))))
        value = float(tour_duration_s(candidates[:middle]))
        end = "good" if value < tau_max_s else "bad"
        same_end = same_end + 1 if end == last_end else 1
        last_end = end
        if end == "good":
            good, good_duration = middle, value
        else:
            bad, bad_duration = middle, value
    return good, good_duration


def _highest_left(weighted: np.ndarray, chosen: Sequence[tuple[int, int]]) -> float:
    left = weighted.copy()
    for row, col in chosen:
        left[row, col] = 0.0
    return float(left.max())
