import math

import pytest

from cleanbot_models.odometry_history import OdometryHistory
from cleanbot_models.odometry_motion_model import move_by_odometry


def _driving(history, start_s=0.0, steps=50, dt=0.02, speed=0.4):
    for k in range(steps):
        history.add(start_s + k * dt, (speed * k * dt, 0.0, 0.0))


def test_a_stamp_between_two_poses_gets_the_pose_between_them():
    history = OdometryHistory()
    history.add(1.0, (0.0, 0.0, 3.0))
    history.add(1.1, (0.1, 0.2, -3.0))       # the yaw wraps: 0.28 rad of turn, not 6
    x, y, yaw = history.at(1.025)
    assert (x, y) == pytest.approx((0.025, 0.05))
    assert math.cos(yaw - (3.0 + 0.25 * (2 * math.pi - 6.0))) == pytest.approx(1.0)
    assert history.at(1.1) == (0.1, 0.2, -3.0)


def test_a_stamp_past_the_newest_or_before_the_kept_odometry_has_no_pose():
    history = OdometryHistory(span_s=0.5)
    _driving(history)                       # 0 .. 0.98 s
    assert history.at(1.0) is None          # not come yet
    assert history.at(0.2) is None          # forgotten: only 0.5 s kept
    assert history.oldest_s == pytest.approx(0.48)
    assert history.at(0.7) == pytest.approx((0.28, 0.0, 0.0))


def test_refused_odometry_changes_nothing():
    history = OdometryHistory()
    _driving(history, steps=10)
    before = (len(history), history.latest)
    for stamp, pose in ((0.3, (float("nan"), 0.0, 0.0)), (0.05, (0.0, 0.0, 0.0)), (0.18, (1.0, 0.0, 0.0))):
        with pytest.raises(ValueError):
            history.add(stamp, pose)
    assert (len(history), history.latest) == before and history.breaks == 0


def test_a_teleport_or_a_clock_that_went_back_starts_the_history_afresh():
    history = OdometryHistory()
    _driving(history, steps=10)
    assert "jumped" in history.add(0.2, (3.0, 0.0, 0.0))      # 2.8 m in 20 ms
    assert history.at(0.1) is None and history.at(0.2) == (3.0, 0.0, 0.0)
    assert len(history) == 1 and history.at(0.1) is None
    _driving(history, start_s=2.0, steps=10)
    assert "clock went back" in history.add(0.0, (0.0, 0.0, 0.0))
    assert len(history) == 1 and history.breaks == 2


def test_dead_reckoning_moves_a_pose_as_the_odometry_moved():
    # the odometry turned left by 90 degrees and drove 1 m; an estimate facing +y does the same in its own frame
    moved = move_by_odometry((2.0, 3.0, math.pi / 2), (0.0, 0.0, 0.0), (0.0, 1.0, math.pi / 2))
    assert moved[:2] == pytest.approx((1.0, 3.0)) and math.cos(moved[2] - math.pi) == pytest.approx(1.0)
    assert move_by_odometry((2.0, 3.0, 0.5), (1.0, 1.0, 0.2), (1.0, 1.0, 0.2)) == pytest.approx((2.0, 3.0, 0.5))
