"""Which earlier frames a new frame is matched against (thesis Sec. 3.1.1.4): the n immediate predecessors, k
frames from the depth-limited geodesic neighbourhood of the previous frame in the pose graph (biased towards
earlier frames, where loop closures are found), and l random earlier frames."""
from __future__ import annotations

from collections import deque
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class CandidatePolicy:
    predecessors: int = 8     # n
    geodesic: int = 2         # k
    random: int = 3           # l
    geodesic_depth: int = 3   # graph hops from the previous frame


def select_candidates(new_index: int, neighbours: dict[int, set[int]], policy: CandidatePolicy,
                      rng: np.random.Generator, keyframes: set[int] | None = None) -> list[int]:
    """Frame indices (all < new_index) to match the new frame against, predecessors first. With `keyframes`
    given, the geodesic and random candidates come from those frames only."""
    chosen = list(range(max(0, new_index - policy.predecessors), new_index))[::-1]
    taken = set(chosen)
    if new_index > 0 and policy.geodesic:
        reachable = _within_hops(new_index - 1, neighbours, policy.geodesic_depth) - taken
        pool = np.array(sorted(v for v in reachable if v < new_index and (keyframes is None or v in keyframes)))
        if pool.size:
            weights = (new_index - pool).astype(float)   # the older, the likelier
            picks = rng.choice(pool, size=min(policy.geodesic, pool.size), replace=False, p=weights / weights.sum())
            chosen += [int(v) for v in picks]
            taken.update(int(v) for v in picks)
    eligible = range(new_index) if keyframes is None else keyframes
    rest = np.array(sorted(v for v in eligible if v not in taken and v < new_index))
    if rest.size and policy.random:
        chosen += [int(v) for v in rng.choice(rest, size=min(policy.random, rest.size), replace=False)]
    return chosen


def _within_hops(start: int, neighbours: dict[int, set[int]], depth: int) -> set[int]:
    seen, queue = {start}, deque([(start, 0)])
    while queue:
        vertex, hops = queue.popleft()
        if hops == depth:
            continue
        for other in neighbours.get(vertex, ()):
            if other not in seen:
                seen.add(other)
                queue.append((other, hops + 1))
    return seen
