import numpy as np
import pytest

from cleanbot_models.pinhole import PinholeIntrinsics, frame_points

K = PinholeIntrinsics(fx=500.0, fy=400.0, cx=3.0, cy=2.0)


def test_a_wall_one_metre_ahead_back_projects_onto_z_one_with_each_pixel_on_its_ray():
    depth = np.ones((5, 7))
    rgb = np.zeros((5, 7, 3), np.uint8)
    rgb[2, 3] = (255, 0, 51)
    points, colours = frame_points(depth, rgb, K, stride=1)
    assert points.shape == (35, 3)
    assert np.allclose(points[:, 2], 1.0)
    centre = np.flatnonzero(np.all(np.isclose(points[:, :2], 0.0), axis=1))
    assert len(centre) == 1 and np.allclose(colours[centre[0]], (1.0, 0.0, 0.2))
    # The pixel right of and below the principal point: x right, y down (REP-103 optical frame).
    row = np.flatnonzero(np.isclose(points[:, 0], 1 / 500.0) & np.isclose(points[:, 1], 1 / 400.0))
    assert len(row) == 1


def test_missing_and_too_far_depths_give_no_points():
    depth = np.array([[np.nan, 0.0, -1.0, np.inf], [1.0, 4.0, 4.5, 2.0]])
    rgb = np.zeros((2, 4, 3), np.uint8)
    points, colours = frame_points(depth, rgb, K, max_depth_m=4.0, stride=1)
    assert sorted(points[:, 2]) == [1.0, 2.0, 4.0]
    assert len(colours) == 3
    assert len(frame_points(depth, rgb, K, max_depth_m=np.inf, stride=1)[0]) == 4


@pytest.mark.parametrize("bad", [{"fx": np.nan}, {"fy": 0.0}, {"cx": np.inf}])
def test_unusable_intrinsics_are_refused_where_they_are_made(bad):
    values = {"fx": 500.0, "fy": 500.0, "cx": 320.0, "cy": 240.0} | bad
    with pytest.raises(ValueError):
        PinholeIntrinsics(**values)
