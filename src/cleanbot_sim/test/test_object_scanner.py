"""The clouds the coverage planner is given: the simulated PR2 head camera's view of a scenario object
(cleanbot_sim.object_scanner; tests may use the simulator, the planner may not), seen from the very point the
planner orients its patch normals towards, and the scan_object command's files."""
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from cleanbot_coverage.arm_kinematics import Pr2RightArm
from cleanbot_coverage.surface_patches import read_point_cloud
from cleanbot_models.pr2 import head_camera_position
from cleanbot_models.scenario import load_scenario, object_parts
from cleanbot_sim.bullet import pybullet as p
from cleanbot_sim.object_scanner import main, sample_object_cloud, scenario_head_camera_position
from cleanbot_sim.pr2 import Pr2

CONFIG = Path(__file__).resolve().parents[3] / "config" / "scenarios"


@pytest.fixture(scope="module")
def scenario():
    return load_scenario("objects", [CONFIG])


@pytest.fixture(scope="module")
def viewpoint(scenario):
    return scenario_head_camera_position(scenario)


def test_the_scan_looks_from_the_planners_head_camera_to_the_last_bit_and_from_the_rendered_one(scenario, viewpoint):
    setup = scenario.pr2
    planner = Pr2RightArm(setup.base_xy_yaw, setup.torso_m).head_camera_position(setup.head_pan_tilt)
    assert np.array_equal(viewpoint, planner)
    turned = ((0.3, -0.2, 0.4), 0.25, (0.2, 0.8))   # a moved and turned base, another torso and head
    assert np.array_equal(head_camera_position(*turned),
                          Pr2RightArm(turned[0], turned[1]).head_camera_position(turned[2]))
    # pybullet places the links in single precision: the same camera to within a micrometre or so.
    client = p.connect(p.DIRECT)
    try:
        robot = Pr2(client, setup.base_xy_yaw, setup.torso_m, setup.head_pan_tilt)
        np.testing.assert_allclose(robot.head_camera_pose()[:3, 3], viewpoint, atol=1e-6)
    finally:
        p.disconnect(client)


def _distance_to_surface(part, points):
    """Distance of each point to the part's surface, inf for points outside the solid."""
    local = (points - np.asarray(part.center)) @ Rotation.from_euler("xyz", part.rpy).as_matrix()
    if part.kind == "box":
        outside = np.abs(local) - np.asarray(part.size) / 2
        return np.where(np.all(outside <= 1e-6, axis=1), np.abs(outside.max(axis=1)), np.inf)
    radius, length = part.size
    radial, axial = np.hypot(local[:, 0], local[:, 1]) - radius, np.abs(local[:, 2]) - length / 2
    return np.where((radial <= 1e-6) & (axial <= 1e-6), np.abs(np.maximum(radial, axial)), np.inf)


def test_object_clouds_lie_on_the_visible_surfaces_of_their_parts(scenario, viewpoint):
    for name, expected in (("chair", 6), ("toy_car", 6)):
        parts = object_parts(scenario, name)
        assert len(parts) == expected
        cloud = sample_object_cloud(scenario, name, viewpoint, spacing_m=0.02)
        assert len(cloud) > 100
        # Every point lies on the surface of one of the object's parts.
        distance = np.min([_distance_to_surface(part, cloud) for part in parts], axis=0)
        assert np.all(distance < 1e-6)
        # and none lies inside another solid (the wheels reach into the car body): the line of sight stops there.
        for part in scenario.objects:
            distance = _distance_to_surface(part, cloud)
            assert not np.any(np.isfinite(distance) & (distance > 1e-4))
    chair = sample_object_cloud(scenario, "chair", viewpoint, spacing_m=0.02)
    seat_top = np.abs(chair[:, 2] - 0.55) < 1e-6
    seat_bottom = (np.abs(chair[:, 2] - 0.51) < 1e-6) & (np.abs(chair[:, :2] - [0.62, -0.45]).max(axis=1) < 0.15)
    assert seat_top.sum() > 100 and seat_bottom.sum() == 0   # the underside is not seen from the head


def test_bad_object_names_and_parameters_are_rejected(scenario, viewpoint):
    with pytest.raises(ValueError, match="has no object 'sofa'.*chair.*toy_car"):
        sample_object_cloud(scenario, "sofa", viewpoint)
    with pytest.raises(ValueError, match="spacing_m must be positive"):
        sample_object_cloud(scenario, "chair", viewpoint, spacing_m=0)
    with pytest.raises(ValueError, match="noise_std_m must not be negative"):
        sample_object_cloud(scenario, "chair", viewpoint, noise_std_m=-0.01)
    with pytest.raises(ValueError, match="no point of 'chair_seat' is visible"):
        sample_object_cloud(scenario, "chair_seat", [3.0, -0.45, 0.6])   # from behind the wall at x = 2.4


@pytest.mark.parametrize("suffix", [".npy", ".ply"])
def test_scan_object_writes_the_cloud_the_planner_reads_back(tmp_path, scenario, viewpoint, suffix, capsys):
    out = tmp_path / f"toy_car{suffix}"
    assert main(["--scenario", str(CONFIG / "objects.yaml"), "--object", "toy_car", "--spacing-m", "0.02",
                 "--output", str(out)]) == 0
    assert "points ->" in capsys.readouterr().out
    expected = sample_object_cloud(scenario, "toy_car", viewpoint, spacing_m=0.02)
    # .npy holds the float64 samples as they are; Open3D's PLY keeps them to its own precision.
    if suffix == ".npy":
        assert np.array_equal(read_point_cloud(out), expected)
    else:
        np.testing.assert_allclose(read_point_cloud(out), expected, atol=1e-6)
    assert sorted(path.name for path in tmp_path.iterdir()) == [out.name]   # no temporary file left beside it


def test_scan_object_errors_are_one_line(tmp_path, capsys):
    assert main(["--scenario", str(CONFIG / "objects.yaml"), "--object", "piano",
                 "--output", str(tmp_path / "piano.npy")]) == 2
    error = capsys.readouterr().err
    assert error.startswith("scan_object: error:") and "chair" in error and "Traceback" not in error
    assert main(["--object", "chair", "--scenario", str(CONFIG / "objects.yaml"),
                 "--output", str(tmp_path / "chair.txt")]) == 2
    assert "expected one of .npy, .ply, .pcd" in capsys.readouterr().err
    assert not list(tmp_path.iterdir())
