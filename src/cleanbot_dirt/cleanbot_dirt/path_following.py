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
