"""CoveragePlan -> PlanCoverage result (the clouds' reader and writer are cleanbot_tools.point_clouds)."""
from dataclasses import dataclass

import numpy as np
import pytest

from cleanbot_coverage.convert import duration_to_seconds, plan_to_result, seconds_to_duration, trajectory_arrays
from cleanbot_coverage.coverage_plan import CoverageFigures
from cleanbot_tools.transforms import pose_to_matrix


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
