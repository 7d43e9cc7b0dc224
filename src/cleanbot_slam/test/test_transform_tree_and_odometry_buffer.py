import numpy as np
import pytest

from cleanbot_slam.odometry_buffer import OdometryBuffer
from cleanbot_slam.transform_tree import TransformTree


def translation(x, y, z):
    m = np.eye(4)
    m[:3, 3] = (x, y, z)
    return m


def test_lookup_walks_up_and_down_the_tree():
    tree = TransformTree()
    rotate = np.array([[0.0, 0, 1, 0], [-1, 0, 0, 0], [0, -1, 0, 0], [0, 0, 0, 1]])
    tree.set("base_link", "camera_link", translation(0.12, 0, 0.3))
    tree.set("/camera_link", "camera_rgb_optical_frame", rotate)
    tree.set("base_link", "laser", translation(0, 0, 0.15))
    np.testing.assert_allclose(tree.lookup("base_link", "camera_rgb_optical_frame"), translation(0.12, 0, 0.3) @ rotate)
    np.testing.assert_allclose(tree.lookup("laser", "camera_link"), translation(0.12, 0, 0.15))
    np.testing.assert_allclose(tree.lookup("camera_link", "camera_link"), np.eye(4))
    assert tree.lookup("base_link", "somewhere_else") is None


def test_cycles_are_reported():
    tree = TransformTree()
    tree.set("a", "b", np.eye(4))
    tree.set("b", "a", np.eye(4))
    with pytest.raises(ValueError, match="cycle"):
        tree.lookup("a", "c_unknown") or tree.lookup("a", "b")


def test_odometry_is_interpolated_between_samples_and_not_extrapolated_far():
    buffer = OdometryBuffer()
    buffer.add(1.0, translation(0, 0, 0))
    buffer.add(1.1, translation(1.0, 0, 0))
    np.testing.assert_allclose(buffer.at(1.025, 0.1)[:3, 3], (0.25, 0, 0))
    np.testing.assert_allclose(buffer.at(1.15, 0.1)[:3, 3], (1.0, 0, 0))   # nearest, within the gap
    assert buffer.at(1.5, 0.1) is None
    assert OdometryBuffer().at(1.0, 1.0) is None
    buffer.add(0.5, translation(9, 9, 9))                                  # older: ignored
    np.testing.assert_allclose(buffer.at(1.0, 0.1), translation(0, 0, 0))
