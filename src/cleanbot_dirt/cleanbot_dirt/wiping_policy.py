"""Choosing where to wipe (thesis Sec. 5.1.1 and 5.1.5): the MDP over the table's cells and the tool's cell.

The table is M cells; cell a holds a class distribution P(s_a = j) over K colour classes (from the image), and
P-hat (K, K) is the learned effect of one wipe (wiping_transitions). Wiping cell a moves the tool to x_a and
changes only that cell (Eq. 5.1).

- expected_wipe_rewards: Eq. 5.5, alpha times the chance that the wipe changes the cell's class, less (1 - alpha)
  times the tool's travel in metres.
- greedy_wiping_plan: the policy of the thesis's experiments (Sec. 5.2 reduced the policy search to a greedy one):
  take the cell of highest Eq. 5.5 reward, roll its distribution forward with P-hat (its expected state after the
  wipe), and go on from there, until the stop rule holds; then the robot re-observes and plans again.
- Stop rule (Sec. 5.1.5): delta of Eq. 5.11 is the expected number of cells one more wipe of each would change. As
  printed, Eq. 5.11 sums P-hat(s_a != j | s_a = j) over every cell and class, which does not depend on the table's
  state at all; we read it with the P(s_a = j) weighting of Eq. 5.5, delta = sum_a sum_j P-hat(s_a != j | s_a = j)
  P(s_a = j). The thesis stops on "the expected change of delta after the next cleaning step": we stop when no
  cell's wipe would lower delta by stop_change (the thesis's 0.03) or more.
- optimal_wiping_values: value iteration on Eq. 5.6 / 5.7 over all M K^M states, the exact check of the greedy
  policy on toy tables.
- learning_cells / sweeping_order: the learning actions (Sec. 5.2: the cell holding most pixels of each class not
  yet learned) and the baseline that wipes every cell in boustrophedon order.
"""
from __future__ import annotations

import itertools
from dataclasses import dataclass

import numpy as np

# Sec. 5.2's threshold on the expected change of delta after the next step.
THESIS_STOP_CHANGE = 0.03
# Eq. 5.4's trade-off: ours (the thesis gives none). A change of one cell's class is worth 1 m of travel.
DEFAULT_ALPHA = 0.5


def _checked(distributions: np.ndarray, transition: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    distributions, transition = np.asarray(distributions, float), np.asarray(transition, float)
    if transition.ndim != 2 or transition.shape[0] != transition.shape[1]:
        raise ValueError(f"the transition matrix must be square (K, K), got shape {transition.shape}")
    if distributions.ndim != 2 or distributions.shape[1] != transition.shape[0]:
        raise ValueError(f"the cells' class distributions must be (M, {transition.shape[0]}), got shape "
                         f"{distributions.shape}")
    if not (np.all(np.isfinite(distributions)) and np.all(distributions >= 0)
            and np.allclose(distributions.sum(axis=1), 1.0, atol=1e-6)):
        raise ValueError("each cell's class distribution must be non-negative and sum to 1")
    if not (np.all(transition >= 0) and np.allclose(transition.sum(axis=1), 1.0, atol=1e-6)):
        raise ValueError("each row of the transition matrix must be non-negative and sum to 1")
    return distributions, transition


def change_probabilities(transition: np.ndarray) -> np.ndarray:
    """P-hat(s'_a != j | s_a = j) per class j: one minus the diagonal."""
    return 1.0 - np.diag(np.asarray(transition, float))


def expected_change(distributions: np.ndarray, transition: np.ndarray) -> np.ndarray:
    """Per cell, the chance that one wipe changes its class: sum_j P-hat(s_a != j | s_a = j) P(s_a = j), the clean
    term of Eq. 5.5 and each cell's share of delta (Eq. 5.11, weighted)."""
    distributions, transition = _checked(distributions, transition)
    return distributions @ change_probabilities(transition)


def expected_cleanable_cells(distributions: np.ndarray, transition: np.ndarray) -> float:
    """delta of Eq. 5.11 (weighted by P(s_a = j), module docstring)."""
    return float(expected_change(distributions, transition).sum())


def after_wipe(distribution: np.ndarray, transition: np.ndarray) -> np.ndarray:
    """A cell's expected class distribution after one wipe: P(s'_a = k) = sum_j P(s_a = j) P-hat[j, k]."""
    return np.asarray(distribution, float) @ np.asarray(transition, float)


def expected_wipe_rewards(distributions: np.ndarray, transition: np.ndarray, cell_xyz: np.ndarray,
                          tool_xyz: np.ndarray, alpha: float = DEFAULT_ALPHA) -> np.ndarray:
    """Eq. 5.5 for every cell a: alpha * expected_change - (1 - alpha) * |x - x_a| (metres)."""
    if not 0.0 <= alpha <= 1.0:
        raise ValueError(f"alpha must lie in [0, 1], got {alpha}")
    travel = np.linalg.norm(np.asarray(cell_xyz, float) - np.asarray(tool_xyz, float), axis=1)
    return alpha * expected_change(distributions, transition) - (1.0 - alpha) * travel


def delta_decrease(distributions: np.ndarray, transition: np.ndarray) -> np.ndarray:
    """Per cell, how much one wipe of it is expected to lower delta: its share now less its share after."""
    now = expected_change(distributions, transition)
    later = after_wipe(distributions, transition) @ change_probabilities(transition)
    return now - later


@dataclass(frozen=True)
class WipingPlan:
    """cells: the cells to wipe, in order; expected_after: the table's expected class distributions once they are
    wiped; delta_before / delta_after: Eq. 5.11 (weighted) before and after; stop_reason: why the plan ends."""
    cells: tuple[int, ...]
    expected_after: np.ndarray
    delta_before: float
    delta_after: float
    stop_reason: str


def greedy_wiping_plan(distributions: np.ndarray, transition: np.ndarray, cell_xyz: np.ndarray,
                       tool_xyz: np.ndarray, alpha: float = DEFAULT_ALPHA,
                       stop_change: float = THESIS_STOP_CHANGE, max_steps: int | None = None) -> WipingPlan:
    """The greedy policy with expected-state roll-out (module docstring): cells in the order they are wiped.

    Each step takes the cell of highest Eq. 5.5 reward among those whose wipe still lowers delta by stop_change;
    it ends when there is none (or after max_steps, default 10 M: every cell ten times)."""
    distributions, transition = _checked(distributions, transition)
    cell_xyz = np.asarray(cell_xyz, float)
    if len(cell_xyz) != len(distributions):
        raise ValueError(f"{len(cell_xyz)} cell positions for {len(distributions)} cells")
    if not stop_change > 0:
        raise ValueError(f"the stop threshold must be positive, got {stop_change}")
    state, tool = distributions.copy(), np.asarray(tool_xyz, float)
    limit = 10 * len(state) if max_steps is None else int(max_steps)
    cells: list[int] = []
    reason = f"no wipe lowers the expected cleanable cells by {stop_change:g} or more"
    while True:
        worth = delta_decrease(state, transition) >= stop_change
        if not worth.any():
            break
        if len(cells) >= limit:
            reason = f"the plan reached its {limit} steps"
            break
        rewards = np.where(worth, expected_wipe_rewards(state, transition, cell_xyz, tool, alpha), -np.inf)
        best = int(np.argmax(rewards))
        cells.append(best)
        state[best] = after_wipe(state[best], transition)
        tool = cell_xyz[best]
    return WipingPlan(tuple(cells), state, expected_cleanable_cells(distributions, transition),
                      expected_cleanable_cells(state, transition), reason)


def learning_cells(pixel_counts: np.ndarray, classes: np.ndarray, exclude=()) -> list[int]:
    """The learning actions of Sec. 5.2: for each class in `classes` (those not yet converged), the cell that holds
    most pixels of it (pixel_counts (M, K)), skipping cells in `exclude` (already wiped to learn) and cells with
    none of it; one cell per class, no cell twice."""
    pixel_counts = np.asarray(pixel_counts, float)
    chosen: list[int] = []
    for k in classes:
        column = pixel_counts[:, int(k)].copy()
        column[list(exclude) + chosen] = 0.0
        if column.max() > 0:
            chosen.append(int(np.argmax(column)))
    return chosen


def sweeping_order(rows: int, columns: int) -> list[tuple[int, int]]:
    """The baseline: every cell (row, column) of a rows x columns grid once, row by row, each row the other way
    round from the one before (boustrophedon)."""
    return [(r, c) for r in range(rows) for c in (range(columns) if r % 2 == 0 else reversed(range(columns)))]


@dataclass(frozen=True)
class WipingValues:
    """Value iteration's answer on a toy table: values[x, code] and policy[x, code] (the cell to wipe) for the tool
    at cell x and the cells' classes encoded by state_code; q[x, code, a] the action values of Eq. 5.7."""
    values: np.ndarray
    policy: np.ndarray
    q: np.ndarray
    iterations: int


def state_code(classes, k: int) -> int:
    """The index of the cells' classes (s_1..s_M, each 0..K-1) among the K^M joint states."""
    code = 0
    for c in classes:
        code = code * k + int(c)
    return code


def optimal_wiping_values(transition: np.ndarray, cell_xyz: np.ndarray, alpha: float = DEFAULT_ALPHA,
                          gamma: float = 0.9, tolerance: float = 1e-9, max_cells: int = 8,
                          max_iterations: int = 100_000) -> WipingValues:
    """Value iteration on Eq. 5.6 over the |S| = M K^M states (the cells' classes known, the tool at one cell), with
    Eq. 5.1's transitions and Eq. 5.5's expected reward; the policy of Eq. 5.7. For toy tables only: refuses more
    than max_cells cells or more than a million states."""
    transition = np.asarray(transition, float)
    cell_xyz = np.asarray(cell_xyz, float)
    m, k = len(cell_xyz), len(transition)
    if m > max_cells or m * k ** m > 1_000_000:
        raise ValueError(f"value iteration over {m} cells and {k} classes has {m * k ** m} states: for toy tables "
                         f"of at most {max_cells} cells")
    if not 0.0 <= gamma < 1.0:
        raise ValueError(f"the discount must lie in [0, 1), got {gamma}")
    joint = np.array(list(itertools.product(range(k), repeat=m)), dtype=np.int64)     # (K^M, M), row = its code
    weights = k ** np.arange(m - 1, -1, -1)
    change = change_probabilities(transition)
    travel = np.linalg.norm(cell_xyz[:, None, :] - cell_xyz[None, :, :], axis=2)      # [x, a]
    # reward[x, code, a] = alpha * P(s'_a != s_a) - (1 - alpha) |x - x_a|
    reward = alpha * change[joint][None, :, :] - (1.0 - alpha) * travel[:, None, :]
    values = np.zeros((m, len(joint)))
    iterations = 0
    while iterations < max_iterations:
        iterations += 1
        # E over s'_a: sum_c P-hat[s_a, c] V(x_a, s with s_a := c)
        future = np.zeros((len(joint), m))
        for a in range(m):
            base = joint @ weights - joint[:, a] * weights[a]
            for c in range(k):
                future[:, a] += transition[joint[:, a], c] * values[a, base + c * weights[a]]
        q = reward + gamma * future[None, :, :]
        updated = q.max(axis=2)
        if np.abs(updated - values).max() < tolerance:
            values = updated
            break
        values = updated
    return WipingValues(values, q.argmax(axis=2), q, iterations)
