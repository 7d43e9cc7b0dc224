"""PointCloud2 -> numpy for any layout and byte order, and CoveragePlan -> PlanCoverage result."""
from dataclasses import dataclass

import numpy as np
import pytest
from sensor_msgs.msg import PointCloud2, PointField

from cleanbot_coverage.convert import (cloud_to_points, duration_to_seconds, plan_to_result, points_to_cloud,
                                       seconds_to_duration, trajectory_arrays)
from cleanbot_coverage.coverage_plan import CoverageFigures
from cleanbot_tools.transforms import pose_to_matrix


def _packed_cloud(points, *, big_endian=False, dtype="f4", point_step=32, offsets=(4, 12, 20), height=1,
                  row_padding=0):
    """A cloud with x, y, z at the given offsets inside a wider point (an intensity byte pattern in between)."""
    points = np.asarray(points, float)
    order = ">" if big_endian else "<"
    width = len(points) // height
    row_step = width * point_step + row_padding
    buffer = bytearray(b"\xab" * (row_step * height))
    for k, p in enumerate(points):
        row, column = divmod(k, width)
        for axis, offset in enumerate(offsets):
            start = row * row_step + column * point_step + offset
            buffer[start:start + int(dtype[1])] = np.array(p[axis], order + dtype).tobytes()
    datatype = PointField.FLOAT32 if dtype == "f4" else PointField.FLOAT64
    msg = PointCloud2(height=height, width=width, point_step=point_step, row_step=row_step, is_bigendian=big_endian)
    msg.fields = [PointField(name=name, offset=offset, datatype=datatype, count=1) for name, offset in zip("xyz", offsets)]
    msg.fields.insert(1, PointField(name="intensity", offset=0, datatype=PointField.UINT8, count=1))
    msg.data = bytes(buffer)
    return msg


POINTS = np.array([[0.5, -0.25, 1.0], [1.5, 2.0, -3.25], [np.nan, 0.0, 0.0], [0.125, 0.0625, 7.0]])


@pytest.mark.parametrize("big_endian", [False, True])
@pytest.mark.parametrize("dtype", ["f4", "f8"])
def test_cloud_with_offsets_padding_and_either_byte_order_reads_back_exactly(big_endian, dtype):
    msg = _packed_cloud(POINTS, big_endian=big_endian, dtype=dtype, height=2, row_padding=6)
    np.testing.assert_array_equal(cloud_to_points(msg), POINTS)


def test_points_to_cloud_round_trips_through_the_reader():
    msg = points_to_cloud(POINTS)
    assert msg.point_step == 12 and not msg.is_dense
    np.testing.assert_array_equal(cloud_to_points(msg), POINTS.astype(np.float32).astype(float))


def test_empty_default_cloud_is_no_points_not_an_error():
    assert cloud_to_points(PointCloud2()).shape == (0, 3)
    assert cloud_to_points(points_to_cloud(np.empty((0, 3)))).shape == (0, 3)


def test_malformed_clouds_say_what_is_wrong():
    msg = _packed_cloud(POINTS)
    msg.fields = [f for f in msg.fields if f.name != "z"]
    with pytest.raises(ValueError, match="no field z"):
        cloud_to_points(msg)
    msg = _packed_cloud(POINTS)
    msg.data = msg.data[:-40]
    with pytest.raises(ValueError, match="need"):
        cloud_to_points(msg)
    msg = _packed_cloud(POINTS)
    msg.fields[0].datatype = PointField.INT16
    with pytest.raises(ValueError, match="field x is INT16"):
        cloud_to_points(msg)


def test_durations_split_into_seconds_and_nanoseconds():
    duration = seconds_to_duration(12.3456789)
    assert (duration.sec, duration.nanosec) == (12, 345678900)
    assert duration_to_seconds(duration) == pytest.approx(12.3456789)


@dataclass
class _Plan:
    tool_poses: np.ndarray
    joint_names: tuple
    joint_positions: np.ndarray
    times_s: np.ndarray
    figures: CoverageFigures


def test_plan_becomes_pose_array_timed_trajectory_and_figures():
    rng = np.random.default_rng(3)
    poses = np.repeat(np.eye(4)[None], 3, axis=0)
    for pose in poses:
        q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
        pose[:3, :3] = q * np.sign(np.linalg.det(q))
        pose[:3, 3] = rng.normal(size=3)
    names = tuple(f"joint_{k}" for k in range(7))
    plan = _Plan(poses, names, rng.normal(size=(3, 7)), np.array([0.5, 1.25, 3.0]),
                 CoverageFigures(1.5, 20.0, 7.25, 0.5, 40, 30, 28, motion_time_s=2.5, surface_distance_m=1.25,
                                 surface_task_time_s=12.0, surface_effort_rad=5.5, colliding_pose_count=0,
                                 arm_colliding_pose_count=-1))
    result = plan_to_result(plan)
    assert result.success and result.end_effector_path.header.frame_id == "map"
    for pose, msg in zip(poses, result.end_effector_path.poses):
        np.testing.assert_allclose(pose_to_matrix(msg), pose, atol=1e-12)
    joint_names, times, positions = trajectory_arrays(result.joint_trajectory)
    assert joint_names == list(names)
    np.testing.assert_allclose(times, plan.times_s)
    np.testing.assert_allclose(positions, plan.joint_positions)
    assert result.figures.reachable_patch_count == 30 and result.figures.effort_rad == 7.25
    assert (result.figures.surface_task_time_s, result.figures.surface_effort_rad, result.figures.surface_distance_m,
            result.figures.motion_time_s, result.figures.planned_patch_count,
            result.figures.arm_colliding_pose_count) == (12.0, 5.5, 1.25, 2.5, 28, -1)
