"""Odometry edges: the camera motion through the extrinsics, the motion-model covariance, and the frontend
chaining odometry when it has no visual edges."""
import math

import numpy as np
import pytest

from cleanbot_models.odometry_motion_model import OdometryMotionModel, motion_covariance, planar_increment
from cleanbot_slam.frontend import FrontendConfig, OdometrySample, PinholeIntrinsics, RgbdFrontend
from cleanbot_slam.odometry_edges import odometry_edge
from cleanbot_slam.pose_graph import KIND_ODOMETRY, PoseGraph


def planar(x, y, yaw):
    m = np.eye(4)
    m[:2, :2] = [[math.cos(yaw), -math.sin(yaw)], [math.sin(yaw), math.cos(yaw)]]
    m[:2, 3] = (x, y)
    return m


# A camera 0.12 m ahead of the base centre and 0.3 m up, looking forward (optical: z forward, y down).
BASE_FROM_CAMERA = np.array([[0.0, 0.0, 1.0, 0.12], [-1.0, 0.0, 0.0, 0.0], [0.0, -1.0, 0.0, 0.30], [0, 0, 0, 1.0]])


def test_edge_is_the_camera_motion_seen_through_the_extrinsics():
    a, b = planar(1.0, 2.0, 0.3), planar(1.4, 2.3, 0.8)
    edge = odometry_edge(3, 4, a, b, BASE_FROM_CAMERA, OdometryMotionModel())
    assert (edge.from_id, edge.to_id, edge.kind) == (3, 4, KIND_ODOMETRY)
    expected = np.linalg.inv(a @ BASE_FROM_CAMERA) @ (b @ BASE_FROM_CAMERA)
    np.testing.assert_allclose(edge.relative, expected, atol=1e-12)
    assert np.linalg.eigvalsh(edge.information).min() > 0


def test_increment_of_backwards_driving_has_negative_translation():
    rot1, trans, rot2 = planar_increment(planar(0, 0, 0), planar(-0.5, 0.0, 0.1))
    assert trans == pytest.approx(-0.5) and rot1 == pytest.approx(0.0, abs=1e-12) and rot2 == pytest.approx(0.1)


def test_covariance_grows_with_motion_and_never_vanishes():
    model = OdometryMotionModel(0.1, 0.05, 0.1, 0.05)
    still = motion_covariance(planar(0, 0, 0), planar(0, 0, 0), model)
    short = motion_covariance(planar(0, 0, 0), planar(0.1, 0, 0), model)
    long = motion_covariance(planar(0, 0, 0), planar(1.0, 0, 0), model)
    assert np.linalg.eigvalsh(still).min() > 0
    assert still[0, 0] < short[0, 0] < long[0, 0]
    assert long[0, 0] == pytest.approx(0.1 * 1.0 + model.min_translation_sigma_m**2)
    # driving straight ahead: the heading noise (alpha2 t^2 per rotation) shows up sideways, not along x
    assert long[1, 1] > model.min_translation_sigma_m**2


def test_bad_model_is_refused():
    with pytest.raises(ValueError, match="non-negative"):
        OdometryMotionModel(alpha1=-1.0)
    with pytest.raises(ValueError, match="positive"):
        OdometryMotionModel(planar_sigma_m=0.0)


def test_frontend_without_vision_chains_the_odometry_exactly():
    frontend = RgbdFrontend(PinholeIntrinsics(525.0, 525.0, 319.5, 239.5), FrontendConfig(use_visual=False))
    rgb, depth = np.zeros((48, 64, 3), np.uint8), np.full((48, 64), np.nan, np.float32)
    graph = PoseGraph()
    bases = [planar(0.1 * i, 0.02 * i * i, 0.05 * i) for i in range(6)]
    for i, base in enumerate(bases):
        result = frontend.add_frame(float(i), rgb, depth, OdometrySample(base, BASE_FROM_CAMERA))
        graph.add_vertex(result.index, result.stamp_s, result.initial_pose)
        for edge in result.edges:
            graph.add_edge(edge)
        assert [e.kind for e in result.edges] == ([] if i == 0 else [KIND_ODOMETRY])
    frontend.close()
    optimised = graph.optimise()
    for i, base in enumerate(bases):
        np.testing.assert_allclose(optimised.poses[i], base @ BASE_FROM_CAMERA, atol=1e-6)


def test_keyframes_only_when_moved_far_enough():
    config = FrontendConfig(use_visual=False, keyframe_translation_m=0.25)
    frontend = RgbdFrontend(PinholeIntrinsics(525.0, 525.0, 319.5, 239.5), config)
    rgb, depth = np.zeros((48, 64, 3), np.uint8), np.full((48, 64), np.nan, np.float32)
    flags = [
        frontend.add_frame(float(i), rgb, depth, OdometrySample(planar(0.1 * i, 0, 0), BASE_FROM_CAMERA)).is_keyframe
        for i in range(8)
    ]
    frontend.close()
    assert flags == [True, False, False, True, False, False, True, False]
