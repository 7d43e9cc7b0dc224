"""Each dirt-sensor reading paired with the path the cleaning unit took during its interval (thesis Sec. 6.3.1).

A reading counts the dirt removed over (stamp - interval, stamp]; Sec. 6.3.1 shares that count among the cells
the unit swept meanwhile, so the learning needs the robot's poses over exactly that interval. Readings and poses
arrive on different topics, in no fixed order between them: a reading waits here until a pose at or after its end
has arrived, and its path is then the poses inside the interval with both ends interpolated at the interval's
bounds. So the path of a reading, and with it the learned map, depends only on the messages, not on when they
arrive (deterministic for a seed, whatever the real-time factor or the machine's load).

What is not a path, and why (each outcome names its kind, for a log that says so once per kind with counts):
- a pose jump: two consecutive poses farther apart than the robot can drive between their stamps at
  max_speed_m_s (a relocalisation, a teleport, a wrong pose): the unit did not sweep the cells in between, so
  the reading is a gap, no cells cleaned;
- a bad reading: an interval that is NaN, infinite or not positive (bad interval), a stamp that is negative (bad
  stamp) or not after the previous reading's (reading out of order), an interval that reaches back into the
  previous reading's (overlapping interval), a count faster than max_count_rate_per_s (implausible count);
- a bad pose: NaN or infinite values or a negative stamp (bad pose), older than the latest (pose out of order);
- no motion known: no pose covers the interval (the pose stream started later, stopped, or fell behind by more
  than max_wait_s of readings).
And what was lost on the way: a reading whose interval starts later than the previous one ended says that the
readings in between never arrived (readings lost); the reading itself is used.

Under localisation uncertainty (Sec. 6.3.1) the pose is the localiser's particle set: a pose here is then the
set's mean, carrying each particle's offset from it, and swept_share splits a reading's count evenly over the
particles and each particle's share over the floor that particle's unit swept. One pose is the case of one
particle, so a single pose and a particle set go through the same sharing (swept_share).

Which particle of one set is which of the next: none is. The localiser (particle_filter.ParticleSet) resamples by
low-variance sampling, which fills index i with a copy of whichever ancestor the i-th pointer falls on, and a
geometry_msgs/PoseArray says neither whether a set was resampled nor from which ancestors; pairing index i of one
set with index i of the next would sweep each particle from one hypothesis to an unrelated one across the cloud.
So a particle's path over a reading's interval is the mean's path (the means of consecutive sets, interpolated as
single poses are) carried rigidly onto the particle: the particle moved as the mean did, which is the odometry's
motion that every particle shares up to its motion noise, and it ended where it is in the first set at or after
the reading's end.
"""
from __future__ import annotations

import bisect
import math
from dataclasses import dataclass

import numpy as np

from cleanbot_dirt.particle_filter import ParticleSet
from cleanbot_models.cleaning_unit import CleaningUnit, covered_fraction
from cleanbot_models.grid import GridGeometry
from cleanbot_models.planar import wrap_angle, wrap_angles

# The kinds of problem (a log says each once, then counts it).
POSE_JUMP = "pose jump"
READING_GAP = "readings lost"
NO_MOTION = "no motion known"
BAD_POSE = "bad pose"
POSE_ORDER = "pose out of order"
BAD_INTERVAL = "bad interval"
BAD_STAMP = "bad stamp"
READING_ORDER = "reading out of order"
OVERLAP = "overlapping interval"
BAD_COUNT = "implausible count"

# Stamps of one simulation step or one driver tick differ by far more; rounding to nanoseconds by far less.
STAMP_TOLERANCE_S = 1e-6
# A jump must exceed the distance drivable at max_speed_m_s by this much (stamp jitter, localisation noise).
JUMP_SLACK_M = 0.02
# Area samples per cell edge of a footprint: covered_fraction's default, with which the simulator removes dirt.
SAMPLES_PER_AXIS = 4


@dataclass(frozen=True)
class SweptPath:
    """A reading with the unit's path over its interval: poses (N >= 2, x y yaw) at stamps_s."""
    stamp_s: float
    interval_s: float
    count: int
    poses: np.ndarray
    stamps_s: np.ndarray
    # (K, 3) the rigid motions (x, y, yaw) that carry the path onto each particle; None: one pose, no particles.
    particles: np.ndarray | None = None


@dataclass(frozen=True)
class Dropped:
    """A reading (or pose) that teaches nothing, with the kind of problem and the detail for the log."""
    stamp_s: float
    kind: str
    detail: str


class ReadingPaths:
    """Poses and readings in, SweptPath or Dropped out, in the order of the readings' stamps (module docstring)."""

    def __init__(self, max_speed_m_s: float, max_count_rate_per_s: float = math.inf, max_wait_s: float = 30.0):
        if not max_speed_m_s > 0:
            raise ValueError(f"max_speed_m_s must be positive, got {max_speed_m_s}")
        self.max_speed_m_s = max_speed_m_s
        self.max_count_rate_per_s = max_count_rate_per_s
        self.max_wait_s = max_wait_s
        self._stamps: list[float] = []        # poses, sorted by stamp
        self._poses: list[tuple[float, float, float]] = []
        self._particles: list[np.ndarray | None] = []   # each pose's particle offsets (particle_offsets), or None
        self._pending: list[tuple[float, float, int]] = []   # readings (stamp, interval, count) waiting for poses
        self._last_reading_s = -math.inf       # stamp of the latest reading accepted

    @property
    def pending(self) -> int:
        return len(self._pending)

    def add_pose(self, stamp_s: float, pose, particles: np.ndarray | None = None) -> list:
        """A pose of the robot (x, y, yaw in the map frame), with the offsets of the particles from it when it is
        a particle set's mean (particle_offsets); returns the readings it completes."""
        pose = tuple(float(v) for v in pose)
        if not (math.isfinite(stamp_s) and stamp_s >= 0 and all(math.isfinite(v) for v in pose)):
            return [Dropped(stamp_s, BAD_POSE, f"pose {pose} at {stamp_s} s has a NaN, infinite or negative value")]
        if self._stamps and stamp_s <= self._stamps[-1] + STAMP_TOLERANCE_S:
            if abs(stamp_s - self._stamps[-1]) <= STAMP_TOLERANCE_S:
                return []     # the same pose again (a driver re-publishing it): nothing new
            return [Dropped(stamp_s, POSE_ORDER, f"pose at {stamp_s:.3f} s is older than the latest one at "
                                                 f"{self._stamps[-1]:.3f} s")]
        self._stamps.append(stamp_s)
        self._poses.append(pose)
        self._particles.append(particles)
        return self._complete()

    def add_reading(self, stamp_s: float, interval_s: float, count: int) -> list:
        """A dirt-sensor reading; returns it (and any readings before it) once poses cover it."""
        problem = self._check_reading(stamp_s, interval_s, count)
        if problem:
            return [Dropped(stamp_s, *problem)]
        lost = []
        begin_s = stamp_s - interval_s
        if math.isfinite(self._last_reading_s) and begin_s > self._last_reading_s + STAMP_TOLERANCE_S:
            missing = round((begin_s - self._last_reading_s) / interval_s)
            lost.append(Dropped(stamp_s, READING_GAP, f"no reading covers ({self._last_reading_s:.3f}, "
                                                      f"{begin_s:.3f}] s: about {missing} readings never arrived"))
        self._last_reading_s = stamp_s
        self._pending.append((stamp_s, interval_s, int(count)))
        return lost + self._complete()

    def flush(self) -> list:
        """At the end: the readings no pose has covered yet are dropped."""
        out = self._complete()
        for stamp_s, _interval, _count in self._pending:
            latest = f"latest pose at {self._stamps[-1]:.3f} s" if self._stamps else "no pose received"
            out.append(Dropped(stamp_s, NO_MOTION, f"reading at {stamp_s:.3f} s still waited for poses at the end "
                                                   f"({latest})"))
        self._pending.clear()
        return out

    def _check_reading(self, stamp_s: float, interval_s: float, count: int) -> tuple[str, str] | None:
        """(kind, detail) of what is wrong with a reading, None when nothing is."""
        if not math.isfinite(stamp_s) or stamp_s < 0:
            return BAD_STAMP, f"stamp {stamp_s} is not a finite, non-negative time"
        if not math.isfinite(interval_s) or interval_s <= 0:
            return BAD_INTERVAL, f"interval_s {interval_s} is not a positive number of seconds"
        if stamp_s <= self._last_reading_s + STAMP_TOLERANCE_S:
            return READING_ORDER, (f"stamp {stamp_s:.3f} s is not after the previous reading's "
                                   f"{self._last_reading_s:.3f} s")
        if stamp_s - interval_s < self._last_reading_s - STAMP_TOLERANCE_S:
            return OVERLAP, (f"its interval ({stamp_s - interval_s:.3f}, {stamp_s:.3f}] s reaches back into the "
                             f"previous reading's, which ended at {self._last_reading_s:.3f} s")
        if count < 0 or count / interval_s > self.max_count_rate_per_s:
            return BAD_COUNT, (f"count {count} in {interval_s:g} s is more than max_count_rate_per_s "
                               f"({self.max_count_rate_per_s:g} per second) allows")
        return None

    def _complete(self) -> list:
        out = []
        latest = self._stamps[-1] if self._stamps else -math.inf
        while self._pending:
            stamp_s, interval_s, count = self._pending[0]
            if latest >= stamp_s - STAMP_TOLERANCE_S:
                out.append(self._path(stamp_s, interval_s, count))
            elif self._pending[-1][0] - stamp_s > self.max_wait_s:
                where = f"latest pose at {latest:.3f} s" if self._stamps else "no pose received"
                out.append(Dropped(stamp_s, NO_MOTION, f"no pose covered the reading at {stamp_s:.3f} s within "
                                                       f"{self.max_wait_s:g} s of readings ({where})"))
            else:
                break
            self._pending.pop(0)
        self._forget_old_poses()
        return out

    def _path(self, stamp_s: float, interval_s: float, count: int):
        begin_s = stamp_s - interval_s
        stamps = self._stamps
        first = bisect.bisect_left(stamps, begin_s - STAMP_TOLERANCE_S)
        last = bisect.bisect_right(stamps, stamp_s + STAMP_TOLERANCE_S)   # poses[first:last] lie in the interval
        times, poses = list(stamps[first:last]), list(self._poses[first:last])
        if not times or times[0] > begin_s + STAMP_TOLERANCE_S:
            if first == 0:    # nothing known before: the path starts at the first pose in the interval
                if len(times) < 2:
                    return Dropped(stamp_s, NO_MOTION, f"no pose before or in the reading's interval "
                                                       f"({begin_s:.3f}, {stamp_s:.3f}] s")
            else:
                times.insert(0, begin_s)
                poses.insert(0, _interpolate(stamps[first - 1], self._poses[first - 1], stamps[first],
                                             self._poses[first], begin_s))
        if times[-1] < stamp_s - STAMP_TOLERANCE_S:
            times.append(stamp_s)
            poses.append(_interpolate(stamps[last - 1], self._poses[last - 1], stamps[last], self._poses[last],
                                      stamp_s))
        times_a, poses_a = np.array(times), np.array(poses)
        steps = np.hypot(*np.diff(poses_a[:, :2], axis=0).T)
        allowed = self.max_speed_m_s * np.diff(times_a) + JUMP_SLACK_M
        if (steps > allowed).any():
            k = int(np.argmax(steps - allowed))
            return Dropped(stamp_s, POSE_JUMP,
                           f"the pose moved {steps[k]:.2f} m in {times_a[k + 1] - times_a[k]:.3f} s (from "
                           f"({poses_a[k, 0]:.2f}, {poses_a[k, 1]:.2f}) to ({poses_a[k + 1, 0]:.2f}, "
                           f"{poses_a[k + 1, 1]:.2f}) at {times_a[k + 1]:.3f} s), more than max_speed_m_s "
                           f"{self.max_speed_m_s:g} allows")
        if len(times) == 1:   # one pose exactly at the reading's end and nothing before: the unit stood there
            times_a, poses_a = np.repeat(times_a, 2), np.repeat(poses_a, 2, axis=0)
        # The particles of the first set at or after the reading's end (the module docstring says why).
        particles = self._particles[bisect.bisect_left(stamps, stamp_s - STAMP_TOLERANCE_S)]
        return SweptPath(stamp_s, interval_s, count, poses_a, times_a, particles)

    def _forget_old_poses(self) -> None:
        """Keep the poses a future reading can still need: from the last one before the oldest interval on."""
        horizon = self._pending[0][0] - self._pending[0][1] if self._pending else self._last_reading_s
        if not math.isfinite(horizon):
            horizon = self._stamps[-1] - self.max_wait_s if self._stamps else -math.inf
        keep_from = max(0, bisect.bisect_left(self._stamps, horizon - STAMP_TOLERANCE_S) - 1)
        if keep_from > 0:
            del self._stamps[:keep_from]
            del self._poses[:keep_from]
            del self._particles[:keep_from]


def _interpolate(t0: float, pose0, t1: float, pose1, t: float) -> tuple[float, float, float]:
    """The pose at t on the straight motion from pose0 (at t0) to pose1 (at t1), yaw the short way round."""
    a = 0.0 if t1 <= t0 else min(1.0, max(0.0, (t - t0) / (t1 - t0)))
    x = pose0[0] + a * (pose1[0] - pose0[0])
    y = pose0[1] + a * (pose1[1] - pose0[1])
    return x, y, wrap_angle(pose0[2] + a * wrap_angle(pose1[2] - pose0[2]))


def particle_offsets(particles) -> tuple[np.ndarray, np.ndarray]:
    """The mean pose of equally weighted particles (K, 3: x, y, yaw) and each particle's offset from it: the rigid
    motion (x, y, yaw) that carries the mean onto the particle, (K, 3). A ValueError names what is wrong."""
    particles = np.asarray(particles, float).reshape(-1, 3)
    mean = ParticleSet(particles).mean_and_covariance()[0]    # ValueError for no particles or non-finite ones
    return mean, rigid_offsets(mean, particles)


def rigid_offsets(reference, poses) -> np.ndarray:
    """(K, 3) the rigid motions (x, y, yaw) that carry the pose `reference` onto each of poses (K, 3): the offsets
    swept_samples carries a path by."""
    poses = np.asarray(poses, float).reshape(-1, 3)
    turn = wrap_angles(poses[:, 2] - reference[2])
    c, s = np.cos(turn), np.sin(turn)
    shift = poses[:, :2] - np.stack([c * reference[0] - s * reference[1], s * reference[0] + c * reference[1]], axis=1)
    return np.column_stack([shift, turn])


@dataclass(frozen=True)
class SweptShare:
    """The cells one reading taught, with the share of its count each gets (summing to 1) and the fraction of
    each the unit newly passed over (the mean over the particles: the expected covered fraction)."""
    rows: np.ndarray
    cols: np.ndarray
    coverage: np.ndarray
    share: np.ndarray


NOTHING_SWEPT = SweptShare(np.empty(0, int), np.empty(0, int), np.empty(0), np.empty(0))


def swept_share(grid: GridGeometry, unit: CleaningUnit, poses, particles: np.ndarray | None = None,
                samples_per_axis: int = SAMPLES_PER_AXIS) -> SweptShare:
    """Sec. 6.3.1 under localisation uncertainty: a reading's count split evenly over K particles, each particle's
    share over the cells in proportion to the area its unit newly swept along `poses` (N >= 2, x y yaw) carried
    by the particle's offset (particle_offsets; None: one particle, the path itself), sampled by swept_samples
    (one particle without offset samples the points covered_fraction samples on the grid, up to rounding).
    A particle whose footprint lies off the grid gives its share to the others; NOTHING_SWEPT when all do.
    """
    offsets = np.zeros((1, 3)) if particles is None else np.asarray(particles, float).reshape(-1, 3)
    cells, counts = swept_samples(grid, unit, poses, offsets, samples_per_axis)
    if len(cells) == 0:
        return NOTHING_SWEPT
    per_particle = counts.sum(axis=1)
    on_grid = per_particle > 0
    share = (counts[on_grid] / per_particle[on_grid, None]).sum(axis=0) / on_grid.sum()
    # A rotated lattice can put a few more samples than samples_per_axis^2 into one cell: it is covered once.
    cell_samples = samples_per_axis ** 2
    coverage = np.minimum(counts, cell_samples).sum(axis=0) / (len(offsets) * cell_samples)
    rows, cols = np.divmod(cells, grid.width)
    return SweptShare(rows, cols, coverage, share)


def swept_samples(grid: GridGeometry, unit: CleaningUnit, poses, offsets: np.ndarray,
                  samples_per_axis: int = SAMPLES_PER_AXIS) -> tuple[np.ndarray, np.ndarray]:
    """The area samples of the floor the unit newly swept along `poses` (N >= 2, x y yaw), carried by each rigid
    offset (K, 3: the motion x y yaw that carries the path onto a particle's), counted per grid cell: (cells (n,)
    as row-major indices, counts (K, n): samples of particle k in cell j; samples_per_axis^2 cover a cell).
    The floor is area-sampled once, at the centres of cells samples_per_axis times finer than the grid and aligned
    with it, and each particle's footprint is those points moved by its offset, all particles at once (swept_share
    and the ch. 7 joint filter's dirt actuator share this). Samples off the grid are dropped."""
    offsets = np.asarray(offsets, float).reshape(-1, 3)
    points = _newly_swept_points(grid, unit, np.asarray(poses, float).reshape(-1, 3), samples_per_axis)
    if len(points) == 0:
        return np.empty(0, int), np.zeros((len(offsets), 0), int)
    c, s = np.cos(offsets[:, 2:3]), np.sin(offsets[:, 2:3])
    x = c * points[:, 0] - s * points[:, 1] + offsets[:, 0:1]          # (K, P)
    y = s * points[:, 0] + c * points[:, 1] + offsets[:, 1:2]
    rows, cols = grid.cell_of(x, y)
    inside = grid.contains(rows, cols)
    if not inside.any():
        return np.empty(0, int), np.zeros((len(offsets), 0), int)
    cells, local = np.unique((rows * grid.width + cols)[inside], return_inverse=True)
    particle = np.broadcast_to(np.arange(len(offsets))[:, None], inside.shape)[inside]
    counts = np.bincount(particle * len(cells) + local, minlength=len(offsets) * len(cells))
    return cells, counts.reshape(len(offsets), len(cells))


def _newly_swept_points(grid: GridGeometry, unit: CleaningUnit, poses: np.ndarray, samples_per_axis: int):
    """(P, 2) the area samples of the floor the unit newly passed over along poses: covered_fraction on a local
    grid samples_per_axis times finer than `grid` and aligned with its cells, one sample per fine cell."""
    reach = abs(unit.offset_m) + 0.5 * math.hypot(unit.width_m, unit.depth_m)
    lo, hi = poses[:, :2].min(axis=0) - reach, poses[:, :2].max(axis=0) + reach
    (r0, r1), (c0, c1) = grid.cell_of(np.array([lo[0], hi[0]]), np.array([lo[1], hi[1]]))
    fine = grid.resolution_m / samples_per_axis
    local = GridGeometry(fine, int(c1 - c0 + 1) * samples_per_axis, int(r1 - r0 + 1) * samples_per_axis,
                         grid.origin_x_m + int(c0) * grid.resolution_m, grid.origin_y_m + int(r0) * grid.resolution_m)
    rows, cols, _ = covered_fraction(local, unit, poses, samples_per_axis=1, newly_covered=True)
    return np.column_stack([local.origin_x_m + (cols + 0.5) * fine, local.origin_y_m + (rows + 0.5) * fine])
