"""Touch measurement: which patch centres came onto the sponge face while the arm moved."""
import math
from pathlib import Path

import numpy as np
import pytest

from cleanbot_coverage.arm_kinematics import Pr2RightArm, surface_tool_pose
from cleanbot_coverage.touch import TouchCriterion, densify_joint_path, touched_by_motion, touched_patches
from cleanbot_models.scenario import load_scenario

CONFIG = Path(__file__).resolve().parents[3] / "config" / "scenarios"


def test_centre_on_the_face_counts_and_off_the_face_or_plane_does_not():
    face = surface_tool_pose(np.zeros(3), np.array([0.0, 0.0, 1.0]), np.array([1.0, 0.0, 0.0]))
    centres = np.array([[0.0, 0.0, 0.0],      # under the middle
                        [0.044, -0.029, 0.0],  # just inside a corner (face 0.09 x 0.06)
                        [0.046, 0.0, 0.0],     # just beyond the long side
                        [0.0, 0.031, 0.0],     # just beyond the short side
                        [0.0, 0.0, 0.004],     # 4 mm in front of the face: within the plane tolerance
                        [0.0, 0.0, -0.006]])   # 6 mm behind it: not touching
    report = touched_patches(face[None], centres)
    assert report.touched.tolist() == [True, True, False, False, True, False]
    assert report.first_touch_index.tolist() == [0, 0, -1, -1, 0, -1]


def test_a_tilted_face_does_not_wipe_a_patch_it_only_crosses():
    tilted = surface_tool_pose(np.zeros(3), np.array([0.0, math.sin(0.5), math.cos(0.5)]), np.array([1.0, 0.0, 0.0]))
    centre, up = np.zeros((1, 3)), np.array([[0.0, 0.0, 1.0]])
    assert touched_patches(tilted[None], centre).touched[0]
    assert not touched_patches(tilted[None], centre, up).touched[0]
    assert touched_patches(tilted[None], centre, up, TouchCriterion(max_tilt_rad=0.6)).touched[0]


def test_sliding_face_touches_the_patches_on_its_way_in_order():
    xs = np.linspace(0.0, 0.5, 11)
    faces = [surface_tool_pose(np.array([x, 0.0, 0.0]), np.array([0.0, 0.0, 1.0]), np.array([1.0, 0.0, 0.0]))
             for x in xs]
    centres = np.array([[0.1, 0.0, 0.0], [0.3, 0.02, 0.0], [0.3, 0.2, 0.0], [0.8, 0.0, 0.0]])
    report = touched_patches(np.array(faces), centres, chunk=3)
    assert report.touched.tolist() == [True, True, False, False]
    assert report.first_touch_index[0] < report.first_touch_index[1]
    assert report.touched_count == 2 and report.touched_fraction == 0.5


def test_densified_path_goes_the_short_way_for_continuous_joints_and_keeps_the_endpoints():
    q = np.array([[0.0, 3.0], [0.1, -3.0]])
    dense = densify_joint_path(q, np.array([False, True]), max_step_rad=0.05)
    np.testing.assert_allclose(dense[0], q[0])
    np.testing.assert_allclose(dense[-1], q[-1])
    assert np.abs(np.diff(dense, axis=0)[:, 0]).max() <= 0.05 + 1e-12
    # 3.0 -> -3.0 the short way is +0.28 rad through pi, not -6 rad through 0
    assert dense[:-1, 1].min() >= 3.0 and dense[-2, 1] > math.pi - 0.05
    with pytest.raises(ValueError):
        densify_joint_path(np.empty((0, 2)), np.array([False, False]))


def test_arm_motion_between_ik_solutions_touches_the_patches_along_the_stroke():
    setup = load_scenario("objects", [CONFIG]).pr2
    arm = Pr2RightArm(setup.base_xy_yaw, setup.torso_m)
    seat_top, up = 0.55, np.array([0.0, 0.0, 1.0])
    start, end = np.array([0.55, -0.5, seat_top]), np.array([0.65, -0.5, seat_top])
    travel = end - start
    rng = np.random.default_rng(0)
    q_start = arm.solve(surface_tool_pose(start, up, travel), rng=rng)
    q_end = arm.solve(surface_tool_pose(end, up, travel), rng=rng, seed=q_start)
    assert q_start is not None and q_end is not None
    # A joint-space line between two nearby solutions stays close to the Cartesian stroke.
    centres = np.array([start, (start + end) / 2, end, start + [0.0, 0.2, 0.0]])
    report = touched_by_motion(arm, np.vstack([q_start, q_end]), centres, np.tile(up, (4, 1)))
    assert report.touched.tolist() == [True, True, True, False]
