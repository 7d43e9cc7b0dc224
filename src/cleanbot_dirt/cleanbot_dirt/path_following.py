"""Following a path with a differential-drive robot: turn towards the next pose, then drive (no ROS here).

The path_follower node drives the robot with this on whatever pose it is given: the localiser's estimate on a
robot, the simulator's ground truth in a test. A path is a list of (x, y) positions; the robot passes through
them in order and stops at the last one (orientations are not followed).

A path can replace the route at any time (a replanning policy, thesis Sec. 7.2.3): the robot goes on from where
it stands towards the new path's first pose it has not reached yet, that is past the leading poses already within
the tolerance of its position (a replanned path usually starts where the robot is).
"""
from __future__ import annotations

import math

from cleanbot_models.steering import FollowerGains, follow_command


def path_points(values, what: str = "path") -> tuple[tuple[float, float], ...]:
    """A path's (x, y) positions, checked: every value finite. A ValueError says which pose is bad."""
    points = []
    for index, (x, y) in enumerate(values):
        if not (math.isfinite(x) and math.isfinite(y)):
            raise ValueError(f"{what} pose {index} of {len(values)} is not finite: ({x}, {y})")
        points.append((float(x), float(y)))
    return tuple(points)


class Route:
    """A path being driven: its points and the next one to reach. A new route starts at its first point; the first
    steer passes over the leading points the robot already stands on (module docstring)."""

    def __init__(self, points):
        """points: checked (x, y) positions (path_points)."""
        self.points = tuple(points)
        self.next = 0

    @property
    def done(self) -> bool:
        return self.next >= len(self.points)

    @property
    def goal(self) -> tuple[float, float] | None:
        return self.points[-1] if self.points else None

    def steer(self, pose, gains: FollowerGains) -> tuple[float, float]:
        """(v, w) towards the next unreached point; passes every point reached on the way. (0, 0) when done."""
        while not self.done:
            v, w, reached = follow_command(pose, self.points[self.next], gains)
            if not reached:
                return v, w
            self.next += 1
        return 0.0, 0.0


class BumpRecovery:
    """What the robot does when its bumper hits something on a route: back off straight for backoff_s at
    backoff_speed_m_s, then steer on towards the same pose; after bumps_before_skip contacts on the way to one pose
    that pose is given up and the route goes on with the next one (a lane end the robot cannot reach where its
    pose estimate puts it). Without this a robot pressed against a wall stays there: the wall stops every command
    that drives forward, and a localiser whose odometry no longer moves publishes no new estimate."""

    def __init__(self, backoff_s: float, backoff_speed_m_s: float, bumps_before_skip: int):
        self.backoff_s, self.backoff_speed_m_s, self.bumps_before_skip = backoff_s, backoff_speed_m_s, bumps_before_skip
        self._until_s: float | None = None
        self._bumps_at: tuple[int, int] | None = None    # (pose index, contacts on the way to it)
        self.contacts = 0
        self.skipped = 0

    def reset(self) -> None:
        """A new route: nothing carried over."""
        self._until_s, self._bumps_at = None, None

    def bumped(self, now_s: float, route: Route) -> str | None:
        """A contact at now_s while driving route: start backing off (a contact while backing off changes nothing).
        Returns what was given up when this contact skipped a pose, else None."""
        if self.backoff_s <= 0 or route.done or self.backing_off(now_s):
            return None
        self.contacts += 1
        self._until_s = now_s + self.backoff_s
        index, count = self._bumps_at if self._bumps_at and self._bumps_at[0] == route.next else (route.next, 0)
        count += 1
        if count < self.bumps_before_skip:
            self._bumps_at = (index, count)
            return None
        self._bumps_at = None
        self.skipped += 1
        skipped = route.points[route.next]
        route.next += 1
        return (f"gave up pose {index + 1} of {len(route.points)} ({skipped[0]:.2f}, {skipped[1]:.2f}) after {count} "
                "contacts")

    def backing_off(self, now_s: float) -> bool:
        return self._until_s is not None and now_s < self._until_s

    def command(self, now_s: float) -> tuple[float, float] | None:
        """(v, w) while backing off, else None (steer as usual)."""
        return (-self.backoff_speed_m_s, 0.0) if self.backing_off(now_s) else None
