"""Localisation-based replanning of the cleaning path (thesis Sec. 7.2.2; no ROS here).

The run starts as the bounded-dirt plan of ch. 6 on the prior d_0. At fixed intervals the policy is computed again
on the joint filter's belief (joint_filter.JointFilter.belief): the cells whose (1 - delta) Poisson quantile of the
expected dirt exceeds d_max, among the cells no particle holds (a cell being cleaned is left out: its state is
changing). When that policy names a cell the route no longer visits, the tour is solved again from the robot's
position through the whole policy to the dock, warm-started from the previous order (the solver layer through
cleaning_tours), and the new route replaces the old one; otherwise the route stays (a replan that changes nothing is
not counted). The run is over when a replan finds the policy empty.

Which cells the route still visits: those of the last tour that the robot's unit has not passed over since; the
caller reports passed cells (the cells the filter released, joint_filter.JointFilter.held_cells before and after a
step). Cells still held are judged by the same rule on their belief now (the particles' weighted mean, as their
collapse would give): a held cell above it keeps the run going (the robot is still cleaning it, or has to come
back); the run is over when a replan finds the policy empty and no held cell above the rule. Held cells need not be
left: the robot ends its run on the cells under it at the dock, which would otherwise never be released. When the
robot has reached its route's end and only cells under it are due (dirt under the docked robot), it drives off them
and back to the dock (CleaningTourPlanner.away_and_back, AWAY_M): they are released on the way out and passed again
on the way back (Table 7.1 runs that put a dirty cell under the dock waited there for the hour's limit before).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from cleanbot_dirt.cleaning_policies import bounded_dirt_cells
from cleanbot_dirt.cleaning_tours import Cell, CleaningTour, CleaningTourPlanner

# How far a robot standing on cells still due drives off them before it comes back (the cleaning unit's width and a
# little more: the cells under it are released, and passed again on the way back).
AWAY_M = 0.4


@dataclass(frozen=True)
class Replan:
    """What one replan decided: the policy's cells, whether the route changed (then `tour` is the new route from
    the robot to the dock), the cells the policy names that the robot cannot reach (left out), and the held cells
    the rule names (module docstring)."""
    policy: tuple[Cell, ...]
    changed: bool
    tour: CleaningTour | None
    unreachable: tuple[Cell, ...]
    held_due: tuple[Cell, ...] = ()

    @property
    def finished(self) -> bool:
        """Every reachable cell is below d_max with confidence 1 - delta: the policy is empty and no held cell
        is above the rule."""
        return not self.policy and not self.held_due


class Replanner:
    def __init__(self, tours: CleaningTourPlanner, d_max: float, confidence: float):
        if not (np.isfinite(d_max) and d_max >= 0):
            raise ValueError(f"d_max must be a non-negative number, got {d_max}")
        if not 0.0 < confidence < 1.0:
            raise ValueError(f"the confidence 1 - delta must lie in (0, 1), got {confidence}")
        self.tours, self.d_max, self.confidence = tours, float(d_max), float(confidence)
        self._route_cells: set[Cell] = set()     # cells the current route still visits
        self.path_changes = 0

    def policy(self, belief: np.ndarray, held: np.ndarray) -> tuple[list[Cell], list[Cell]]:
        """(reachable cells of the quantile rule among those not held, unreachable ones); held: a boolean mask of
        the cells particles hold, or row-major indices of them."""
        cells, unreachable, _ = self._rule(belief, held)
        return cells, unreachable

    def _rule(self, belief, held) -> tuple[list[Cell], list[Cell], list[Cell]]:
        """The quantile rule's cells: (reachable not held, unreachable not held, reachable held)."""
        belief = np.asarray(belief, float)
        mask = np.zeros(belief.shape, bool)
        held = np.asarray(held)
        if held.dtype == bool:
            mask |= held.reshape(belief.shape)
        else:
            mask.flat[held.astype(np.int64)] = True
        due = bounded_dirt_cells(belief, self.d_max, self.confidence)
        cells, unreachable = self.tours.reachable([c for c in due if not mask[c]])
        held_due, _ = self.tours.reachable([c for c in due if mask[c]])
        return cells, unreachable, held_due

    def start(self, prior: np.ndarray, robot_xy=None) -> Replan:
        """The run's first route: the bounded-dirt plan on the prior (ch. 6), from the dock and back, or with
        robot_xy from the robot's position to the dock."""
        cells, unreachable = self.policy(prior, np.zeros(np.shape(prior), bool))
        tour = self.tours.tour(cells, start_xy=robot_xy)
        self._route_cells = set(cells)
        return Replan(tuple(cells), True, tour, tuple(unreachable))

    def passed(self, cells) -> None:
        """Cells the robot's unit has passed over (released by the filter): the route no longer visits them."""
        self._route_cells.difference_update(tuple(int(v) for v in c) for c in cells)

    def forget_route(self) -> None:
        """The route no longer fits where the robot is (a re-initialised, kidnapped robot): the next replan with a
        non-empty policy solves a new one from the robot's position."""
        self._route_cells = set()

    def replan(self, belief: np.ndarray, held, robot_xy, route_done: bool = False) -> Replan:
        """Sec. 7.2.2's step: the policy on the belief; a new route from robot_xy when it names a cell the route
        no longer visits. route_done: the robot has reached the route's end; if then only held cells are due (the
        robot stands on them, at the dock), it drives off them and back (away_and_back), which passes over them
        again: a held cell is never in the policy, so nothing else would send the robot over it."""
        cells, unreachable, held_due = self._rule(belief, held)
        if route_done and not cells and held_due:
            tour = self.tours.away_and_back(robot_xy, AWAY_M)
            self._route_cells = set()
            self.path_changes += 1
            return Replan((), True, tour, tuple(unreachable), tuple(held_due))
        if not cells or set(cells) <= self._route_cells:
            if not cells:
                self._route_cells = set()
            return Replan(tuple(cells), False, None, tuple(unreachable), tuple(held_due))
        tour = self.tours.tour(cells, start_xy=robot_xy)
        self._route_cells = set(cells)
        self.path_changes += 1
        return Replan(tuple(cells), True, tour, tuple(unreachable), tuple(held_due))
