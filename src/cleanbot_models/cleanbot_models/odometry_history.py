"""The odometry's recent poses by time, to look up where the odometry stood at a sensor reading's stamp (no ROS
here). The localizer moves its particles by the odometry between two scans' stamps, the path follower carries the
localiser's estimate forward by the odometry since the estimate's stamp; both look it up here.

A stamp between two odometry poses gets the pose interpolated between them (linear in x, y and in the wrapped yaw
difference): odometry comes at the driver's rate, the scans and estimates at theirs, and on a loaded machine some
odometry messages arrive late or not at all. A stamp after the newest pose has no answer yet (wait for the
odometry, as a tf lookup would); a stamp before the oldest kept one has none either (the reading is too old).

What the odometry itself reports is checked as it comes: a pose with a non-finite value is refused (ValueError,
nothing changes), and so is one up to RESTART_BACK_S older than the newest kept (OutOfOrder: late). A jump faster
than max_speed_m_s or max_turn_rad_s (a driver that reset its odometry, a bag that looped) and a clock that went
back further (a simulator or bag restarted) start the history afresh: motion across such a break is unknown, and
a user of the history must not apply it. add() says so by returning a break's reason.
"""
from __future__ import annotations

import bisect
import math

from cleanbot_models.planar import wrap_angle

# A stamp this far before the newest is a restarted clock; one less far back is a message out of order (refused).
RESTART_BACK_S = 1.0


class OutOfOrder(ValueError):
    """Odometry older than the newest kept (by less than RESTART_BACK_S): late, not a restart."""


class OdometryHistory:
    def __init__(self, span_s: float = 30.0, max_speed_m_s: float = 5.0, max_turn_rad_s: float = 20.0):
        """span_s: how far back poses are kept (simulated or sensor time); the speeds above which a step between
        two poses counts as a break, not as motion."""
        if not (span_s > 0 and max_speed_m_s > 0 and max_turn_rad_s > 0):
            raise ValueError("odometry history: span and speed limits must be positive")
        self.span_s = float(span_s)
        self.max_speed_m_s, self.max_turn_rad_s = float(max_speed_m_s), float(max_turn_rad_s)
        self._stamps: list[float] = []
        self._poses: list[tuple[float, float, float]] = []
        self.breaks = 0

    def __len__(self) -> int:
        return len(self._stamps)

    @property
    def latest(self) -> tuple[float, tuple[float, float, float]] | None:
        """(stamp, pose) of the newest odometry, or None."""
        return (self._stamps[-1], self._poses[-1]) if self._stamps else None

    @property
    def oldest_s(self) -> float | None:
        return self._stamps[0] if self._stamps else None

    def clear(self) -> None:
        self._stamps.clear()
        self._poses.clear()

    def add(self, stamp_s: float, pose) -> str | None:
        """Keep the odometry's pose at stamp_s. Returns None, or why the history started afresh with this pose
        (module docstring). A ValueError for a non-finite value or a stamp older than the newest pose."""
        pose = (float(pose[0]), float(pose[1]), float(pose[2]))
        stamp_s = float(stamp_s)
        if not (math.isfinite(stamp_s) and all(math.isfinite(v) for v in pose)):
            raise ValueError(f"a non-finite stamp or pose: {stamp_s}, {pose}")
        reason = None
        if self._stamps:
            last_s, last = self._stamps[-1], self._poses[-1]
            dt = stamp_s - last_s
            if dt < -RESTART_BACK_S:
                reason = f"the clock went back from {last_s:.3f} s to {stamp_s:.3f} s"
            elif dt < 0:
                raise OutOfOrder(f"odometry at {stamp_s:.3f} s is older than the newest one ({last_s:.3f} s)")
            elif dt == 0:
                if pose == last:
                    return None     # the same pose sent again
                raise OutOfOrder(f"odometry at {stamp_s:.3f} s a second time, at another pose")
            else:
                distance = math.hypot(pose[0] - last[0], pose[1] - last[1])
                turn = abs(wrap_angle(pose[2] - last[2]))
                if distance > self.max_speed_m_s * dt or turn > self.max_turn_rad_s * dt:
                    reason = (f"the odometry jumped {distance:.2f} m and {turn:.2f} rad in {dt:.3f} s (from "
                              f"({last[0]:.2f}, {last[1]:.2f}) to ({pose[0]:.2f}, {pose[1]:.2f}))")
        if reason is not None:
            self.clear()
            self.breaks += 1
        self._stamps.append(stamp_s)
        self._poses.append(pose)
        cut = bisect.bisect_left(self._stamps, stamp_s - self.span_s)
        if cut:
            del self._stamps[:cut], self._poses[:cut]
        return reason

    def at(self, stamp_s: float) -> tuple[float, float, float] | None:
        """The odometry's pose at stamp_s, interpolated between the two poses around it; None when stamp_s is after
        the newest pose (not known yet) or before the oldest one kept (forgotten)."""
        if not self._stamps or not (self._stamps[0] <= stamp_s <= self._stamps[-1]):
            return None
        i = bisect.bisect_left(self._stamps, stamp_s)
        if self._stamps[i] == stamp_s:
            return self._poses[i]
        t0, t1 = self._stamps[i - 1], self._stamps[i]
        (x0, y0, a0), (x1, y1, a1) = self._poses[i - 1], self._poses[i]
        f = (stamp_s - t0) / (t1 - t0)
        return x0 + f * (x1 - x0), y0 + f * (y1 - y0), wrap_angle(a0 + f * wrap_angle(a1 - a0))
