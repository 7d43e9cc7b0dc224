"""One table-cleaning run of thesis ch. 5: perceive, learn the effect of wiping, act greedily, verify.

The run talks to the robot through a TableRobot: observe() gives one view of the table (points in the arm's frame,
colours) with the arm parked out of view, execute() runs one right-arm joint trajectory, arm_positions()
says where the arm is. The simulator in-process (benchmarks/table_cleaning.py) and the table_cleaner node's ROS
side are two such robots. Every decision is made here, from the images only: never from the simulator's account
of what it wiped.

1. Perceive (table_perception): table, grid and colour classes from the first view; every later view is
   classified with the same classes, so a class keeps its number. A cell is reachable when the arm holds the
   sponge flat above its centre (wiping_motion); the run only ever plans over reachable cells.
2. Learn (Sec. 5.1.4, 5.2): while Eq. 5.10 does not hold, wipe the cell holding most pixels of a class not yet
   converged (one cell per action, never a cell twice), observe, and count the pixel transitions of that cell.
3. Act (Sec. 5.1.1, 5.1.5): plan greedily with expected-state roll-out until the stop rule holds, wipe the plan
   in one trajectory, observe, count the transitions of the cells wiped once in it, plan again; the run ends when
   a plan is empty (the stop rule holds on the table as seen) or after max_rounds.
4. The sweeping baseline (sweep_table) wipes every reachable cell once, row by row in boustrophedon order.

An arm motion that fails (ArmMotionFailed) teaches nothing: the arm goes back to its park configuration, the
table is observed again and the run goes on; after max_arm_failures failures in a row it stops with the reason.
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np

from cleanbot_coverage.arm_kinematics import Pr2RightArm
from cleanbot_dirt.table_perception import (
    TableGrid,
    TableObservation,
    TableParameters,
    find_table,
    fit_colour_classes,
    observe_table,
    paired_labels,
    rgb_to_lab,
    table_grid,
)
from cleanbot_dirt.wiping_motion import UnreachableCell, WipingMotion, WipingMotionParameters, WipingTrajectory
from cleanbot_dirt.wiping_policy import (
    DEFAULT_ALPHA,
    THESIS_STOP_CHANGE,
    greedy_wiping_plan,
    learning_cells,
    sweeping_order,
)
from cleanbot_dirt.wiping_transitions import DEFAULT_PRIOR_COUNT, THESIS_BETA, TransitionCounts


class ArmMotionFailed(RuntimeError):
    """The robot could not run a trajectory to its end (rejected, aborted, cancelled); the message says why."""


class TableOutOfReach(ValueError):
    """No cell of the table seen can be wiped: the arm cannot hold the sponge flat above any of them."""


class TableRobot(Protocol):
    def observe(self) -> tuple[np.ndarray, np.ndarray]:
        """(points (N, 3) in Pr2RightArm's world frame, colours (N, 3) in 0..1) of one view; NaN points allowed."""

    def execute(self, trajectory: WipingTrajectory) -> float:
        """Run the trajectory (its first row is the arm's configuration now); the seconds it took. Raises
        ArmMotionFailed."""

    def arm_positions(self) -> np.ndarray:
        """The right arm's 7 joint angles now, in Pr2RightArm.joint_names order."""


@dataclass(frozen=True)
class TableCleaningParameters:
    classes: int = 2
    clustering: str = "em"
    beta: float = THESIS_BETA
    alpha: float = DEFAULT_ALPHA
    stop_change: float = THESIS_STOP_CHANGE
    prior_count: float = DEFAULT_PRIOR_COUNT
    max_learning_actions: int = 12
    max_rounds: int = 8
    max_arm_failures: int = 2
    table: TableParameters = field(default_factory=TableParameters)
    motion: WipingMotionParameters = field(default_factory=WipingMotionParameters)

    def __post_init__(self):
        if (self.classes < 1 or self.max_learning_actions < 0 or self.max_rounds < 1 or self.max_arm_failures < 1
                or self.clustering not in ("em", "kmeans")):
            raise ValueError(f"table cleaning parameters out of range: {self}")


@dataclass
class TableCleaningReport:
    """What a run did: the learning cells and the transitions learned; per round the cells wiped; the times and
    why it stopped. motion_time_s: the arm's trajectories as the robot reports them; perception_time_s and
    planning_time_s: this computer's seconds for the views and for the plans and their IK."""
    cell_count: int = 0
    reachable_cells: int = 0
    learning_cells: list[int] = field(default_factory=list)
    learning_time_s: float = 0.0
    rounds: list[list[int]] = field(default_factory=list)
    motion_time_s: float = 0.0
    perception_time_s: float = 0.0
    planning_time_s: float = 0.0
    arm_failures: list[str] = field(default_factory=list)
    transitions: TransitionCounts | None = None
    converged: bool = False
    # False when the run stopped before its stop rule (max_arm_failures arm motions in a row failed).
    completed: bool = True
    stop_reason: str = ""
    class_colours_lab: np.ndarray | None = None

    @property
    def execution_time_s(self) -> float:
        """Everything: learning, cleaning, observing and planning (Table 5.1's execution time)."""
        return self.motion_time_s + self.perception_time_s + self.planning_time_s

    @property
    def cleaning_steps(self) -> int:
        """Cells wiped, learning included (Table 5.1's cleaning steps)."""
        return len(self.learning_cells) + sum(len(r) for r in self.rounds)


class _TableSession:
    """The table as the first view found it, the arm's motion over it, and the run's clocks."""

    def __init__(self, robot: TableRobot, arm: Pr2RightArm, parameters: TableCleaningParameters,
                 rng: np.random.Generator, report: TableCleaningReport):
        self.robot, self.parameters, self.rng, self.report = robot, parameters, rng, report
        started = time.perf_counter()
        points, rgb = robot.observe()
        points, rgb = np.asarray(points, float).reshape(-1, 3), np.asarray(rgb, float).reshape(-1, 3)
        plane = find_table(points, parameters.table, rng)
        self.grid: TableGrid = table_grid(points, plane, parameters.table.cell_size_m)
        self.classes = fit_colour_classes(rgb_to_lab(rgb[plane.inliers]), parameters.classes, rng,
                                          parameters.clustering)
        self.latest: TableObservation = observe_table(points, rgb, self.grid, self.classes)
        report.perception_time_s += time.perf_counter() - started
        report.cell_count, report.class_colours_lab = self.grid.cell_count, self.classes.mean_lab

        started = time.perf_counter()
        self.park = arm.normalise(np.asarray(robot.arm_positions(), float))
        # Stroke along the grid's axis nearer the robot's forward, away from it: the sponge's heading follows the
        # stroke, and the wrist holds a forward heading over the whole table where a sideways or backward one runs
        # into its limits (the grid's u may be either edge of a square table, either way round).
        forward = arm.world_from_base[:3, 0]
        stroke = self.grid.u if abs(self.grid.u @ forward) >= abs(self.grid.v @ forward) else self.grid.v
        stroke = stroke if stroke @ forward >= 0 else -stroke     # away from the robot: the sponge's heading
        self.motion = WipingMotion(arm, self.grid.normal, stroke, self.park, parameters.motion)
        self.centres = self.grid.cell_centres()
        self.reachable = np.array([self.motion.reachable(c) for c in self.centres], bool)
        self.park_position = arm.forward(self.park)[:3, 3]
        report.planning_time_s += time.perf_counter() - started
        report.reachable_cells = int(self.reachable.sum())
        if not self.reachable.any():
            raise TableOutOfReach(f"the table seen ({self.grid.cell_count} cells of {self.grid.cell_size_m:g} m "
                                  f"around {np.round(self.centres.mean(axis=0), 2).tolist()} m) is out of the arm's "
                                  "reach: the sponge cannot be held flat above any of its cells")
        self._failures_in_a_row = 0

    def observe(self) -> TableObservation:
        started = time.perf_counter()
        points, rgb = self.robot.observe()
        self.latest = observe_table(points, rgb, self.grid, self.classes)
        self.report.perception_time_s += time.perf_counter() - started
        return self.latest

    def wipe(self, cells: list[int]) -> list[int] | None:
        """Wipe the cells in order and observe; the cells wiped (those the arm could not reach dropped), or None
        when the arm failed (it is parked again and the table observed). Raises ArmMotionFailed after
        max_arm_failures failures in a row."""
        started = time.perf_counter()
        cells = [c for c in cells if self.reachable[c]]
        trajectory = None
        while cells and trajectory is None:
            try:
                trajectory = self.motion.trajectory(cells, self.centres, self.robot.arm_positions(), self.rng)
            except UnreachableCell as exc:
                self.reachable[exc.cell] = False
                cells = [c for c in cells if c != exc.cell]
        self.report.planning_time_s += time.perf_counter() - started
        if trajectory is None:
            return []
        try:
            self.report.motion_time_s += float(self.robot.execute(trajectory))
        except ArmMotionFailed as exc:
            self._arm_failed(str(exc))
            return None
        self._failures_in_a_row = 0
        self.observe()
        return cells

    def _arm_failed(self, why: str) -> None:
        self.report.arm_failures.append(why)
        self._failures_in_a_row += 1
        if self._failures_in_a_row >= self.parameters.max_arm_failures:
            raise ArmMotionFailed(f"{self._failures_in_a_row} arm motions in a row failed, the last: {why}")
        here = self.motion.arm.normalise(np.asarray(self.robot.arm_positions(), float))
        back = self.motion.return_to_park(here)
        try:
            self.report.motion_time_s += float(self.robot.execute(back))
        except ArmMotionFailed as exc:
            raise ArmMotionFailed(f"the arm failed ({why}) and could not go back to its park configuration: "
                                  f"{exc}") from exc
        self.observe()


def clean_table(robot: TableRobot, arm: Pr2RightArm, parameters: TableCleaningParameters,
                rng: np.random.Generator, transitions: TransitionCounts | None = None,
                progress=None) -> TableCleaningReport:
    """Steps 1-3 of the module docstring. A given `transitions` (learned on an earlier table with the same
    classes) is learned on further and skips what has converged. progress(stage, text) is told each step
    (stages: perceive, learn, act, verify). Raises TableNotFound, TableOutOfReach, ValueError (K larger than the
    colours seen), ArmMotionFailed is caught into the stop reason."""
    tell = progress or (lambda stage, text: None)
    report = TableCleaningReport()
    tell("perceive", "finding the table")
    session = _TableSession(robot, arm, parameters, rng, report)
    tell("perceive", f"{report.cell_count} cells, {report.reachable_cells} within reach")
    counts = transitions if transitions is not None else TransitionCounts.uniform(parameters.classes,
                                                                                  parameters.prior_count)
    if counts.classes != parameters.classes:
        raise ValueError(f"the given transition matrix has {counts.classes} classes, the run {parameters.classes}")
    try:
        counts = _learn(session, counts, tell)
        counts = _act(session, counts, tell)
    except ArmMotionFailed as exc:
        report.stop_reason, report.completed = f"stopped: {exc}", False
    report.transitions = counts
    report.converged = counts.has_converged(parameters.beta)
    tell("verify", report.stop_reason)
    return report


def _learn(session: _TableSession, counts: TransitionCounts, tell) -> TransitionCounts:
    """Step 2 of the module docstring."""
    p, report = session.parameters, session.report
    started = report.execution_time_s
    tried: list[int] = []
    while not counts.has_converged(p.beta) and len(tried) < p.max_learning_actions:
        before = session.latest
        pixels = np.where(session.reachable[:, None], before.pixel_counts, 0.0)
        choice = learning_cells(pixels, counts.unconverged_classes(p.beta), exclude=tried)
        if not choice:
            break
        cell = choice[0]
        tried.append(cell)
        tell("learn", f"wiping cell {cell} to learn (classes not converged: "
                      f"{counts.unconverged_classes(p.beta).tolist()})")
        wiped = session.wipe([cell])
        if wiped:
            report.learning_cells.append(cell)
            counts = counts.observed(*paired_labels(before, session.latest, [cell]))
    report.learning_time_s = report.execution_time_s - started
    return counts


def _act(session: _TableSession, counts: TransitionCounts, tell) -> TransitionCounts:
    """Step 3 of the module docstring."""
    p, report = session.parameters, session.report
    report.stop_reason = f"{p.max_rounds} rounds of cleaning were planned and executed"
    for round_number in range(p.max_rounds):
        before = session.latest
        started = time.perf_counter()
        reachable = np.flatnonzero(session.reachable)
        plan = greedy_wiping_plan(before.distributions[reachable], counts.estimate(), session.centres[reachable],
                                  session.park_position, p.alpha, p.stop_change)
        report.planning_time_s += time.perf_counter() - started
        if not plan.cells:
            report.stop_reason = f"the table as seen needs no more wiping: {plan.stop_reason}"
            return counts
        cells = [int(reachable[c]) for c in plan.cells]
        tell("act", f"round {round_number + 1}: wiping {len(cells)} cells (expected cleanable cells "
                    f"{plan.delta_before:.2f} -> {plan.delta_after:.2f})")
        wiped = session.wipe(cells)
        if wiped is None:
            continue
        report.rounds.append(wiped)
        once = [c for c in set(wiped) if wiped.count(c) == 1]
        if once:
            counts = counts.observed(*paired_labels(before, session.latest, once))
    return counts


def sweep_table(robot: TableRobot, arm: Pr2RightArm, parameters: TableCleaningParameters,
                rng: np.random.Generator) -> TableCleaningReport:
    """Step 4 of the module docstring: every reachable cell once in boustrophedon order, then one view."""
    report = TableCleaningReport()
    session = _TableSession(robot, arm, parameters, rng, report)
    numbering = np.full(session.grid.on_table.shape, -1)
    numbering[session.grid.on_table] = np.arange(session.grid.cell_count)
    order = [int(numbering[r, c]) for r, c in sweeping_order(*numbering.shape)
             if numbering[r, c] >= 0 and session.reachable[numbering[r, c]]]
    report.stop_reason = "every reachable cell was wiped once"
    try:
        wiped = session.wipe(order)
        report.rounds.append(wiped or [])
    except ArmMotionFailed as exc:
        report.stop_reason, report.completed = f"stopped: {exc}", False
    return report
