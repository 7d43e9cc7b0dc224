"""The planner's PR2 right-arm kinematics (pinocchio) against the simulator's PR2 (pybullet), and its IK."""
from pathlib import Path

import numpy as np
import pytest

from cleanbot_coverage.arm_kinematics import (
    REDUNDANCY_JOINT,
    RIGHT_ARM_JOINTS,
    IkSettings,
    Pr2RightArm,
    reference_tangent,
    surface_tool_pose,
    wrapped_difference,
)
from cleanbot_models.pr2 import Sponge
from cleanbot_models.scenario import load_scenario
from cleanbot_sim.bullet import pybullet as p
from cleanbot_sim.pr2 import Pr2

CONFIG = Path(__file__).resolve().parents[3] / "config" / "scenarios"


@pytest.fixture(scope="module")
def setup():
    return load_scenario("objects", [CONFIG]).pr2


@pytest.fixture(scope="module")
def arm(setup):
    return Pr2RightArm(setup.base_xy_yaw, setup.torso_m)


def _reachable_targets(arm, count, seed):
    """Poses of random in-limit configurations: reachable by construction."""
    rng = np.random.default_rng(seed)
    return [arm.forward(arm.random_configuration(rng)) for _ in range(count)]


def _errors_ok(arm, q, target):
    position, rotation = arm.pose_error(q, target)
    return position < 1e-3 and rotation < 0.01


def test_forward_kinematics_matches_the_simulators_pr2_and_its_sponge(setup):
    arm = Pr2RightArm((0.3, -0.2, 0.4), setup.torso_m)   # a moved, turned base checks the world transform too
    client = p.connect(p.DIRECT)
    try:
        robot = Pr2(client, (0.3, -0.2, 0.4), setup.torso_m)
        rng = np.random.default_rng(3)
        for _ in range(5):
            q = arm.random_configuration(rng)
            robot.set_arm(q)
            simulated_tool = robot.tool_pose()
            np.testing.assert_allclose(arm.gripper_pose(q), simulated_tool, atol=1e-5)
            np.testing.assert_allclose(arm.forward(q), Sponge().face_pose(simulated_tool), atol=1e-5)
    finally:
        p.disconnect(client)


def test_ik_reaches_random_reachable_targets_within_a_millimetre_and_the_joint_limits(arm):
    rng = np.random.default_rng(0)
    targets = _reachable_targets(arm, 30, seed=1)
    solved = 0
    for target in targets:
        q = arm.solve(target, rng)
        if q is None:
            continue
        solved += 1
        assert _errors_ok(arm, q, target)
        assert arm.limits.within(q)
        assert np.all(np.abs(q[arm.limits.continuous]) <= np.pi)
    assert solved >= 28   # random restarts find nearly every reachable pose


def test_ik_puts_the_sponge_flat_on_the_chair_seat_with_tool_z_against_the_normal(arm):
    target = surface_tool_pose([0.55, -0.45, 0.55], [0, 0, 1], [0, 1, 0])
    q = arm.solve(target, np.random.default_rng(0))
    assert q is not None and _errors_ok(arm, q, target)
    face = arm.forward(q)
    np.testing.assert_allclose(face[:3, 2], [0, 0, -1], atol=1e-3)   # pressing down onto the seat
    np.testing.assert_allclose(face[:3, 0], [0, 1, 0], atol=1e-3)    # along the travel direction


def test_null_space_samples_are_distinct_solutions_of_the_same_pose(arm):
    target = surface_tool_pose([0.55, -0.45, 0.55], [0, 0, 1], [1, 0, 0])
    for count, placement in ((1, "centred"), (3, "centred"), (100, "uniform")):
        samples = arm.null_space_samples(target, count, np.random.default_rng(0), placement=placement)
        assert len(samples) == count
        for q in samples:
            assert _errors_ok(arm, q, target) and arm.limits.within(q)
        for a in range(len(samples)):
            for b in range(a):
                assert np.abs(wrapped_difference(samples[a], samples[b])).max() > 1e-3
    # The 100 uniform samples spread over the self-motion interval: the upper-arm roll spans more than a radian.
    assert np.ptp(samples[:, 2]) > 1.0


def test_few_samples_sit_around_the_centre_of_the_redundant_joints_range_where_the_pose_allows(arm):
    r = RIGHT_ARM_JOINTS.index(REDUNDANCY_JOINT)
    centre = (arm.limits.lower[r] + arm.limits.upper[r]) / 2
    targets = _reachable_targets(arm, 12, seed=8)
    on_centre = 0
    for target in targets:
        interval = arm.null_space_samples(target, 100, np.random.default_rng(0), placement="uniform")[:, r]
        one = arm.null_space_samples(target, 1, np.random.default_rng(0))
        three = arm.null_space_samples(target, 3, np.random.default_rng(0))
        if interval.min() + 0.3 < centre < interval.max() - 0.3:   # the centre and its neighbours are feasible
            on_centre += 1
            assert one[0, r] == pytest.approx(centre, abs=1e-6)
            assert np.sort(three[:, r]) == pytest.approx(centre + np.array([-0.3, 0.0, 0.3]), abs=1e-6)
        else:   # shifted into the pose's own interval, as near the centre as it allows
            assert abs(one[0, r] - centre) <= min(abs(interval - centre)) + 0.13
    assert on_centre >= 3


def test_null_space_samples_are_reproducible_with_the_same_seed(arm):
    target = _reachable_targets(arm, 1, seed=5)[0]
    first = arm.null_space_samples(target, 5, np.random.default_rng(4))
    again = arm.null_space_samples(target, 5, np.random.default_rng(4))
    np.testing.assert_array_equal(first, again)


def test_an_unreachable_pose_gives_none_and_no_samples(arm):
    far = surface_tool_pose([1.8, -0.45, 0.55], [0, 0, 1], [1, 0, 0])
    fast = Pr2RightArm(settings=IkSettings(restarts=3))
    assert fast.solve(far, np.random.default_rng(0)) is None
    assert fast.null_space_samples(far, 3, np.random.default_rng(0)).shape == (0, 7)
    # Within the stretched arm's reach, left of the robot, but beyond what the shoulder pan's limits allow.
    left = surface_tool_pose([0.3, 0.5, 0.9], [0, 0, 1], [1, 0, 0])
    assert fast.within_reach(left) and fast.solve(left, np.random.default_rng(0)) is None


def test_turning_about_the_tool_z_moves_only_the_wrist_roll(arm):
    assert arm.tool_z_is_wrist_roll_axis
    target = surface_tool_pose([0.5, -0.3, 0.6], [-1, 0, 0], [0, 1, 0])
    q = arm.solve(target, np.random.default_rng(0))
    assert q is not None
    for angle in (0.5, np.pi, -2.0):
        turned = arm.rotate_about_tool_z(q, angle)
        rotation = np.eye(4)
        rotation[:2, :2] = [[np.cos(angle), -np.sin(angle)], [np.sin(angle), np.cos(angle)]]
        assert _errors_ok(arm, turned, target @ rotation)
        assert np.count_nonzero(np.abs(wrapped_difference(q, turned)) > 1e-12) == 1


def test_head_camera_position_is_the_simulators(setup, arm):
    client = p.connect(p.DIRECT)
    try:
        robot = Pr2(client, setup.base_xy_yaw, setup.torso_m, setup.head_pan_tilt)
        np.testing.assert_allclose(arm.head_camera_position(setup.head_pan_tilt), robot.head_camera_pose()[:3, 3],
                                   atol=1e-5)
    finally:
        p.disconnect(client)


def test_surface_tool_pose_and_reference_tangent():
    pose = surface_tool_pose([1, 2, 3], [0, 0, 2], [1, 0, 1])
    np.testing.assert_allclose(pose[:3, :3].T @ pose[:3, :3], np.eye(3), atol=1e-12)
    np.testing.assert_allclose(pose[:3, 2], [0, 0, -1])
    np.testing.assert_allclose(pose[:3, 0], [1, 0, 0])
    assert np.linalg.det(pose[:3, :3]) == pytest.approx(1.0)
    for normal in ([0, 0, 1], [1, 0, 0], [0.3, -0.4, 0.8]):
        tangent = reference_tangent(np.array(normal, float))
        assert abs(tangent @ normal) < 1e-12 and np.linalg.norm(tangent) == pytest.approx(1.0)


def test_bad_inputs_say_what_is_wrong(arm):
    with pytest.raises(ValueError, match="parallel to the surface normal"):
        surface_tool_pose([0, 0, 0], [0, 0, 1], [0, 0, 5])
    with pytest.raises(ValueError, match="has no direction"):
        surface_tool_pose([0, 0, 0], [0, 0, 0], [1, 0, 0])
    with pytest.raises(ValueError, match="finite 4x4 pose"):
        arm.solve(np.full((4, 4), np.nan))
    with pytest.raises(ValueError, match="count must be at least 1"):
        arm.null_space_samples(np.eye(4), 0)
    with pytest.raises(ValueError, match="torso_m = 0.5 m is outside"):
        Pr2RightArm(torso_m=0.5)


def test_the_reach_bound_never_rejects_a_reachable_pose(arm):
    for target in _reachable_targets(arm, 200, seed=9):
        assert arm.within_reach(target)
    assert not arm.within_reach(surface_tool_pose([1.8, -0.45, 0.55], [0, 0, 1], [1, 0, 0]))


def test_follow_poses_slides_and_turns_the_sponge_on_one_branch_of_the_self_motion(arm):
    # A surface leg as arm_motion builds it: 6 cm along the sponge's x in 1 cm steps, turning 30 degrees about its
    # z, from a configuration well inside the joint limits (the wrist flexed half way).
    start_q = arm.middle_configuration()
    start_q[RIGHT_ARM_JOINTS.index("r_elbow_flex_joint")] = -1.2
    start_q[RIGHT_ARM_JOINTS.index("r_wrist_flex_joint")] = -1.0
    start = arm.forward(start_q)
    targets = []
    for k, angle in enumerate(np.radians(np.linspace(5, 30, 6))):
        target = start.copy()
        target[:3, 3] += 0.01 * (k + 1) * start[:3, 0]
        target[:3, :3] = start[:3, :3] @ np.array([[np.cos(angle), -np.sin(angle), 0],
                                                   [np.sin(angle), np.cos(angle), 0], [0, 0, 1]])
        targets.append(target)
    targets = np.array(targets)
    joints, converged = arm.follow_poses(targets, start_q)
    assert joints.shape == (6, 7) and converged.all()
    for q, target in zip(joints, targets):
        assert _errors_ok(arm, q, target) and arm.limits.within(q)
    # Without end_q the redundancy joint stays where it started, so the arm neither jumps branch nor drifts.
    redundant = RIGHT_ARM_JOINTS.index(REDUNDANCY_JOINT)
    assert np.allclose(joints[:, redundant], start_q[redundant])
    steps = np.abs(wrapped_difference(np.vstack([start_q, joints[:-1]]), joints)).max(axis=1)
    assert steps.max() < 0.15, steps


def test_follow_poses_arrives_at_the_given_end_configuration(arm):
    # Targets along the straight joint-space line between two configurations: the solutions are that line, the
    # redundancy joint interpolated from start to end, and the last one is end_q itself.
    start_q = arm.solve(surface_tool_pose([0.55, -0.35, 0.7], [-1, 0, 0], [0, 1, 0]), np.random.default_rng(1))
    assert start_q is not None
    end_q = start_q + np.array([0.08, -0.1, 0.12, 0.06, -0.05, 0.1, -0.2])
    assert arm.limits.within(end_q)
    line = start_q + np.outer(np.arange(1, 9) / 8, end_q - start_q)
    joints, converged = arm.follow_poses(np.array([arm.forward(q) for q in line]), start_q, end_q)
    assert converged.all()
    assert np.abs(wrapped_difference(joints, line)).max() < 1e-3
    assert np.abs(wrapped_difference(joints[-1], end_q)).max() < 1e-3


def test_follow_poses_marks_an_unreachable_pose_and_interpolates_the_joints_there(arm):
    start = surface_tool_pose([0.5, -0.3, 0.6], [-1, 0, 0], [0, 1, 0])
    start_q = arm.solve(start, np.random.default_rng(0))
    far = surface_tool_pose([1.8, -0.45, 0.55], [0, 0, 1], [1, 0, 0])   # beyond the stretched arm
    near = surface_tool_pose([0.5, -0.29, 0.6], [-1, 0, 0], [0, 1, 0])
    end_q = start_q.copy()
    end_q[0] += 0.2
    joints, converged = arm.follow_poses(np.array([near, far]), start_q, end_q)
    assert converged.tolist() == [True, False]
    assert _errors_ok(arm, joints[0], near)
    assert np.allclose(joints[1], arm.normalise(end_q))


def test_the_compiled_damped_least_squares_step_is_the_textbook_update_projected_onto_the_limits(arm):
    from cleanbot_coverage.serial_chain import damped_least_squares_step
    rng = np.random.default_rng(7)
    limits = arm.limits
    for free in (np.ones(7, bool), np.arange(7) != RIGHT_ARM_JOINTS.index(REDUNDANCY_JOINT)):
        for _ in range(20):
            jacobian, error = rng.normal(size=(6, 7)), rng.normal(scale=0.05, size=6)
            q = arm.random_configuration(rng)
            reduced = jacobian[:, free]
            step = reduced.T @ np.linalg.solve(reduced @ reduced.T + 1e-4 * np.eye(6), error)
            step *= min(1.0, 0.4 / np.abs(step).max())
            expected = q.copy()
            expected[free] += step
            expected = arm.normalise(expected)
            damped_least_squares_step(jacobian, error, np.flatnonzero(free), 1e-4, 0.4, q, limits.lower,
                                       limits.upper, limits.continuous)
            np.testing.assert_allclose(wrapped_difference(expected, q), 0.0, atol=1e-9)
