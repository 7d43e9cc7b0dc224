import math

import pytest

from cleanbot_sim.diff_drive import DiffDriveLimits, integrate, limit_velocity


def test_a_full_circle_returns_to_the_start():
    pose = (1.0, 2.0, 0.3)
    v, w = 0.4, 0.8
    steps = 1000
    for _ in range(steps):
        pose = integrate(pose, v, w, 2 * math.pi / w / steps)
    assert pose == pytest.approx((1.0, 2.0, 0.3), abs=1e-9)


def test_straight_motion_along_the_heading():
    assert integrate((0.0, 0.0, math.pi / 2), 0.5, 0.0, 2.0) == pytest.approx((0.0, 1.0, math.pi / 2))


def test_velocity_and_acceleration_limits_hold():
    limits = DiffDriveLimits(max_linear_m_s=0.5, max_angular_rad_s=2.0, max_linear_accel_m_s2=1.0,
                             max_angular_accel_rad_s2=4.0)
    v, w = limit_velocity((5.0, -9.0), (0.0, 0.0), limits, 0.1)
    assert (v, w) == pytest.approx((0.1, -0.4))
    for _ in range(100):
        v, w = limit_velocity((5.0, -9.0), (v, w), limits, 0.1)
    assert (v, w) == pytest.approx((0.5, -2.0))
