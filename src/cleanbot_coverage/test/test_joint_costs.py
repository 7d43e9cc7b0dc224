"""The cost functions of Sec. 4.1.3 and 4.2 (Eqs. 4.1-4.3, 4.5, 4.6) on hand-computed values."""
import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from cleanbot_coverage.joint_costs import (
    curvature_cost,
    effort,
    joint_cost,
    joint_displacement,
    rotation_distance,
    task_time,
)


def test_displacement_takes_the_short_way_round_across_plus_minus_pi():
    a, b = np.array([3.0, 0.1]), np.array([-3.0, -0.2])
    # 3.0 -> -3.0 is 6.0 rad the long way, 2 pi - 6 = 0.283 the short way (Eq. 4.1).
    assert joint_displacement(a, b) == pytest.approx([2 * math.pi - 6.0, 0.3])


def test_bounded_joints_do_not_wrap_through_their_limits():
    a, b = np.array([3.0, 3.0]), np.array([-3.0, -3.0])
    assert joint_displacement(a, b, continuous=[True, False]) == pytest.approx([2 * math.pi - 6.0, 6.0])


def test_effort_is_the_sum_and_task_time_the_slowest_joint():
    a = np.zeros(3)
    b = np.array([0.5, -1.0, math.pi + 0.5])   # the last wraps to pi - 0.5
    assert effort(a, b) == pytest.approx(0.5 + 1.0 + (math.pi - 0.5))
    velocity = np.array([0.25, 2.0, 4.0])
    assert task_time(a, b, velocity) == pytest.approx(max(0.5 / 0.25, 1.0 / 2.0, (math.pi - 0.5) / 4.0))
    assert joint_cost("task_time", a, b, velocity) == pytest.approx(2.0)
    with pytest.raises(ValueError, match="unknown cost function"):
        joint_cost("energy", a, b, velocity)


def test_costs_broadcast_to_a_matrix_between_two_layers():
    layer_a, layer_b = np.zeros((2, 7)), np.ones((3, 7))
    layer_a[1] = 1.0
    matrix = effort(layer_a[:, None], layer_b[None, :])
    assert matrix.shape == (2, 3)
    assert matrix[0] == pytest.approx([7.0] * 3) and matrix[1] == pytest.approx([0.0] * 3)


def test_rotation_metric_is_the_angle_between_rotations():
    r1 = Rotation.from_rotvec([0, 0, 0.3]).as_matrix()
    r2 = Rotation.from_rotvec([0, 0, -0.4]).as_matrix()
    assert rotation_distance(r1, r2) == pytest.approx(0.7)
    assert rotation_distance(r1, r1) == pytest.approx(0.0, abs=1e-7)
    flipped = Rotation.from_rotvec([math.pi, 0, 0]).as_matrix()
    assert rotation_distance(np.eye(3), flipped) == pytest.approx(math.pi)


def test_curvature_cost_weights_distance_and_rotation_by_beta():
    r2 = Rotation.from_rotvec([0, 0.5, 0]).as_matrix()
    cost = curvature_cost([0, 0, 0], np.eye(3), [0.1, 0, 0], r2, beta=0.9)
    assert cost == pytest.approx(0.1 * 0.1 + 0.9 * 0.5)
    with pytest.raises(ValueError, match="beta"):
        curvature_cost([0, 0, 0], np.eye(3), [0.1, 0, 0], r2, beta=1.0)


def test_compiled_effort_and_task_time_are_the_sum_and_maximum_of_eq_4_1():
    rng = np.random.default_rng(2)
    a, b = rng.uniform(-7, 7, (40, 1, 7)), rng.uniform(-7, 7, (1, 30, 7))
    continuous = np.array([False, False, False, False, True, False, True])
    velocity = rng.uniform(0.5, 3.0, 7)
    displacement = joint_displacement(a, b, continuous)
    np.testing.assert_allclose(effort(a, b, continuous), displacement.sum(axis=-1), rtol=1e-13)
    np.testing.assert_allclose(task_time(a, b, velocity, continuous), (displacement / velocity).max(axis=-1),
                               rtol=1e-13)
    np.testing.assert_allclose(effort(a[0, 0], b[0, 0]), joint_displacement(a[0, 0], b[0, 0]).sum(), rtol=1e-13)
