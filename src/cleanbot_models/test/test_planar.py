import math

import numpy as np
import pytest

from cleanbot_models.planar import pose_to_xy_yaw, quaternion_of_yaw, wrap_angle, wrap_angles, yaw_of_quaternion


@pytest.mark.parametrize("yaw", [0.0, 0.3, -2.9, math.pi - 1e-9, 3 * math.pi / 2, -7.0])
def test_yaw_survives_the_quaternion_round_trip(yaw):
    assert math.isclose(math.cos(yaw_of_quaternion(*quaternion_of_yaw(yaw)) - yaw), 1.0, abs_tol=1e-12)
    assert math.isclose(yaw_of_quaternion(*quaternion_of_yaw(yaw)), wrap_angle(yaw), abs_tol=1e-9)


def test_wrapping_keeps_the_direction_and_lands_in_one_turn():
    angles = np.array([0.0, 3.5, -3.5, 10.0, -10.0, 2 * math.pi])
    wrapped = wrap_angles(angles)
    assert np.all((wrapped >= -math.pi) & (wrapped < math.pi))
    np.testing.assert_allclose(np.cos(wrapped), np.cos(angles), atol=1e-12)
    np.testing.assert_allclose(np.sin(wrapped), np.sin(angles), atol=1e-12)
    assert all(math.isclose(math.cos(wrap_angle(a) - w), 1.0, abs_tol=1e-12) for a, w in zip(angles, wrapped))


def test_a_pose_message_reads_as_x_y_yaw():
    class Point:
        x, y, z = 1.5, -2.0, 0.3

    class Orientation:
        x, y, z, w = quaternion_of_yaw(0.7)

    class Pose:
        position, orientation = Point(), Orientation()

    x, y, yaw = pose_to_xy_yaw(Pose())
    assert (x, y) == (1.5, -2.0) and math.isclose(yaw, 0.7)
