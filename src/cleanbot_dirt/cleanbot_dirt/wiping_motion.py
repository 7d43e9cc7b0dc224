"""The right arm's motion for wiping table cells (thesis ch. 5): joint trajectories through the coverage package's
IK (one IK in the tree, cleanbot_coverage.arm_kinematics).

One wiping action on a cell: the sponge face comes down flat onto the table at the cell's centre less half a
stroke, strokes stroke_m along the grid's rows (so the face stays on the cell), and lifts to standoff_m. Between
cells it travels at standoff_m above the table in a straight Cartesian line; from and back to the park
configuration (out of the head camera's view, where the arm must be while the table is observed) it moves in
joint space through a waypoint high above the first or last cell (high_m, or lower where the wrist cannot hold
the sponge flat that high, near the base). Where the arm's branch cannot follow the line to the next cell (a joint
limit on the way), it rises, crosses in joint space onto a fresh IK solution of that cell and comes down along the
cell's own vertical. Every Cartesian stretch is solved pose by pose
at step_m (Pr2RightArm.follow_poses), and each leg is timed at speed_fraction of the URDF velocity limits
(Eq. 4.3's task time per leg)."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from cleanbot_coverage.arm_kinematics import Pr2RightArm, surface_tool_pose
from cleanbot_coverage.joint_costs import task_time


class UnreachableCell(ValueError):
    """A cell the sponge cannot be put on flat (or stroke over); .cell is its index, the message names it."""

    def __init__(self, cell: int, why: str):
        super().__init__(f"cell {cell}: {why}")
        self.cell = cell


@dataclass(frozen=True)
class WipingMotionParameters:
    standoff_m: float = 0.03
    high_m: float = 0.15
    stroke_m: float = 0.02
    step_m: float = 0.005
    speed_fraction: float = 0.5
    min_leg_s: float = 0.02

    def __post_init__(self):
        if not (self.standoff_m > 0 and self.high_m >= self.standoff_m and self.stroke_m >= 0 and self.step_m > 0
                and 0 < self.speed_fraction <= 1 and self.min_leg_s > 0):
            raise ValueError(f"wiping motion parameters out of range: {self}")


@dataclass(frozen=True)
class WipingTrajectory:
    """times_s (N,) from 0 and joints (N, 7) in the arm's joint order; cells: the cells wiped, in order."""
    times_s: np.ndarray
    joints: np.ndarray
    cells: tuple[int, ...]

    @property
    def duration_s(self) -> float:
        return float(self.times_s[-1])


class WipingMotion:
    def __init__(self, arm: Pr2RightArm, table_normal: np.ndarray, row_direction: np.ndarray,
                 park: np.ndarray, parameters: WipingMotionParameters = WipingMotionParameters()):
        self.arm, self.parameters = arm, parameters
        self.normal = np.asarray(table_normal, float) / np.linalg.norm(table_normal)
        self.along = np.asarray(row_direction, float) - (np.asarray(row_direction, float) @ self.normal) * self.normal
        self.along /= np.linalg.norm(self.along)
        self.park = arm.normalise(np.asarray(park, float))
        self._velocity = parameters.speed_fraction * arm.limits.velocity_rad_s

    def _pose(self, point: np.ndarray, height_m: float) -> np.ndarray:
        return surface_tool_pose(point, self.normal, self.along, standoff_m=height_m)

    def _line(self, start: np.ndarray, end: np.ndarray, height_m: float) -> np.ndarray:
        """Poses from start to end (surface points) at height_m, step_m apart, end included, start not."""
        steps = max(1, int(np.ceil(np.linalg.norm(end - start) / self.parameters.step_m)))
        return np.array([self._pose(start + (end - start) * k / steps, height_m) for k in range(1, steps + 1)])

    def _follow(self, poses: np.ndarray, q: np.ndarray, cell: int) -> np.ndarray:
        joints, converged = self.arm.follow_poses(poses, q)
        if not converged.all():
            raise UnreachableCell(cell, "the sponge cannot follow the wiping stroke there")
        return joints

    def reachable(self, centre: np.ndarray) -> bool:
        """Whether the arm holds the sponge flat on the table at this cell centre (both ends of the stroke)."""
        half = 0.5 * self.parameters.stroke_m * self.along
        return all(self.arm.solve(self._pose(np.asarray(centre, float) + side * half, 0.0), seed=self.park)
                   is not None for side in (-1.0, 1.0))

    def return_to_park(self, q: np.ndarray) -> WipingTrajectory:
        """Straight in joint space from q back to the park configuration (after a motion that failed)."""
        joints = np.array([self.arm.normalise(np.asarray(q, float)), self.park])
        return self._timed(joints, ())

    def _timed(self, joints: np.ndarray, cells) -> WipingTrajectory:
        legs = np.maximum(task_time(joints[:-1], joints[1:], self._velocity, self.arm.limits.continuous),
                          self.parameters.min_leg_s)
        return WipingTrajectory(np.concatenate([[0.0], np.cumsum(legs)]), joints, tuple(cells))

    def _vertical(self, point: np.ndarray, from_m: float, to_m: float) -> np.ndarray:
        """Poses straight above point from from_m to to_m (to included, from not), step_m apart."""
        steps = int(np.ceil(abs(to_m - from_m) / self.parameters.step_m))
        return np.array([self._pose(point, h) for h in np.linspace(from_m, to_m, 1 + steps)[1:]]).reshape(-1, 4, 4)

    def _followed_prefix(self, poses: np.ndarray, q: np.ndarray) -> np.ndarray:
        """The joint solutions along poses from q as far as the arm follows them."""
        joints, followed = self.arm.follow_poses(poses, q)
        return joints[:int(np.argmin(followed)) if not followed.all() else len(followed)]

    def _high_configuration(self, point: np.ndarray, cell: int, rng) -> tuple[np.ndarray, float]:
        """A configuration holding the sponge flat above point, and its height: high_m if the arm reaches it there,
        else lower (near the base the wrist cannot hold the sponge flat much above the table)."""
        p = self.parameters
        for height in np.linspace(p.high_m, p.standoff_m, 5):
            q = self.arm.solve(self._pose(point, height), rng=rng, seed=self.park)
            if q is not None:
                return q, float(height)
        raise UnreachableCell(cell, "no arm configuration holds the sponge above it")

    def _transfer_and_wipe(self, q: np.ndarray, previous_end: np.ndarray, previous_height: float,
                           start: np.ndarray, end: np.ndarray, cell: int, rng) -> np.ndarray:
        """Where the arm cannot follow the line to the next cell from q (its branch runs into a joint limit): up
        from the last cell as far as it follows, across in joint space onto the approach of a fresh IK solution of
        the cell's contact pose (that approach is its own rise, reversed), then the stroke."""
        p = self.parameters
        contact = self.arm.solve(self._pose(start, 0.0), rng=rng, seed=self.park)
        if contact is None:
            raise UnreachableCell(cell, "no arm configuration puts the sponge flat on it")
        rise = self._followed_prefix(self._vertical(previous_end, previous_height, p.high_m), q)
        approach = self._followed_prefix(self._vertical(start, 0.0, p.high_m), contact)[::-1]
        stroke = [self._line(start, end, 0.0)] if p.stroke_m > 0 else []
        wipe = self._follow(np.concatenate([*stroke, self._vertical(end, 0.0, p.standoff_m)]), contact, cell)
        return np.concatenate([rise.reshape(-1, 7), approach.reshape(-1, 7), [contact], wipe])

    def _wipe_from(self, q: np.ndarray, previous_end: np.ndarray, previous_height: float, start: np.ndarray,
                   end: np.ndarray, cell: int) -> np.ndarray:
        """Rows from q (the sponge at previous_height over previous_end) over the cell's stroke to the standoff."""
        p = self.parameters
        poses = [self._vertical(start, previous_height, 0.0), self._line(start, end, 0.0) if p.stroke_m > 0 else
                 np.empty((0, 4, 4)), self._vertical(end, 0.0, p.standoff_m)]
        if previous_height == p.standoff_m:            # travel from the last cell at the standoff
            poses.insert(0, self._line(previous_end, start, p.standoff_m))
        return self._follow(np.concatenate(poses), q, cell)

    def trajectory(self, cell_indices, cell_centres: np.ndarray, start_q: np.ndarray | None = None,
                   rng: np.random.Generator | None = None) -> WipingTrajectory:
        """Park (or start_q) -> wipe each cell (its centre in cell_centres[index]) in order -> park.

        Between cells the sponge travels at the standoff; where the arm cannot follow that line from its last
        configuration (near a joint limit), it rises to high_m, moves in joint space to a fresh IK solution above
        the next cell and comes down there. UnreachableCell names a cell neither way reaches."""
        p = self.parameters
        cell_indices = [int(c) for c in cell_indices]
        if not cell_indices:
            raise ValueError("a wiping trajectory needs at least one cell")
        centres = np.asarray(cell_centres, float)
        half = 0.5 * p.stroke_m * self.along
        first = centres[cell_indices[0]] - half
        q, height = self._high_configuration(first, cell_indices[0], rng)
        rows = [self.park if start_q is None else self.arm.normalise(np.asarray(start_q, float)), q]
        previous_end, previous_height = first, height
        for cell in cell_indices:
            start, end = centres[cell] - half, centres[cell] + half
            try:
                joints = self._wipe_from(q, previous_end, previous_height, start, end, cell)
            except UnreachableCell:
                joints = self._transfer_and_wipe(q, previous_end, previous_height, start, end, cell, rng)
            rows.extend(joints)
            q = joints[-1]
            previous_end, previous_height = end, p.standoff_m
        rows.extend(self._followed_prefix(self._vertical(previous_end, p.standoff_m, p.high_m), q))
        rows.append(self.park)
        return self._timed(np.array(rows), cell_indices)
