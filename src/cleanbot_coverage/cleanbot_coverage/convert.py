"""Messages <-> numpy for cleanbot_coverage: the only module of the package that knows message types.

CoveragePlan out: the PlanCoverage result (end-effector path, timed joint trajectory, the figures of Tables
4.1/4.2). Clouds in and out: cleanbot_tools.point_clouds.
"""
from __future__ import annotations

import math

import numpy as np
from builtin_interfaces.msg import Duration
from geometry_msgs.msg import PoseArray
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

from cleanbot_msgs.action import PlanCoverage
from cleanbot_msgs.msg import CoverageFigures
from cleanbot_tools.transforms import matrix_to_pose

# The frame the simulator's PR2 world lives in (its /tf root); coverage clouds and plans are expressed in it.
WORLD_FRAME = "map"

def seconds_to_duration(seconds: float) -> Duration:
    nanoseconds = int(round(seconds * 1e9))
    return Duration(sec=nanoseconds // 1_000_000_000, nanosec=nanoseconds % 1_000_000_000)


def duration_to_seconds(duration: Duration) -> float:
    return duration.sec + duration.nanosec * 1e-9


def joint_trajectory(joint_names, times_s: np.ndarray, joint_positions: np.ndarray) -> JointTrajectory:
    """A JointTrajectory with a zero stamp (start when received) and positions only: the simulator's controller
    interpolates linearly between points, as the planner timed them."""
    msg = JointTrajectory(joint_names=list(joint_names))
    for t, q in zip(np.asarray(times_s, float), np.asarray(joint_positions, float)):
        msg.points.append(JointTrajectoryPoint(positions=[float(v) for v in q], time_from_start=seconds_to_duration(t)))
    return msg


def trajectory_arrays(msg: JointTrajectory) -> tuple[list[str], np.ndarray, np.ndarray]:
    """(joint names, times (N,), positions (N, J)) of a JointTrajectory."""
    times = np.array([duration_to_seconds(p.time_from_start) for p in msg.points], float)
    positions = np.array([list(p.positions) for p in msg.points], float).reshape(len(msg.points), len(msg.joint_names))
    return list(msg.joint_names), times, positions


def figures_msg(figures) -> CoverageFigures:
    """CoverageFigures from the planner's figures (a CoverageFigures dataclass of coverage_plan)."""
    def finite(value) -> float:
        value = float(value)
        return value if math.isfinite(value) else 0.0
    return CoverageFigures(euclidean_distance_m=finite(figures.euclidean_distance_m),
                           task_time_s=finite(figures.task_time_s), effort_rad=finite(figures.effort_rad),
                           calculation_time_s=finite(figures.calculation_time_s),
                           patch_count=int(figures.patch_count),
                           reachable_patch_count=int(figures.reachable_patch_count),
                           surface_distance_m=finite(figures.surface_distance_m),
                           surface_task_time_s=finite(figures.surface_task_time_s),
                           surface_task_time_urdf_s=finite(figures.surface_task_time_urdf_s),
                           surface_effort_rad=finite(figures.surface_effort_rad),
                           motion_time_s=finite(figures.motion_time_s),
                           planned_patch_count=int(figures.planned_patch_count),
                           colliding_pose_count=int(figures.colliding_pose_count),
                           arm_colliding_pose_count=int(figures.arm_colliding_pose_count))


def plan_to_result(plan, frame_id: str = WORLD_FRAME, stamp=None) -> PlanCoverage.Result:
    """The PlanCoverage result of a CoveragePlan (success set, message left to the caller)."""
    result = PlanCoverage.Result(success=True)
    path = PoseArray(poses=[matrix_to_pose(pose) for pose in np.asarray(plan.tool_poses, float)])
    path.header.frame_id = frame_id
    if stamp is not None:
        path.header.stamp = stamp
    result.end_effector_path = path
    result.joint_trajectory = joint_trajectory(plan.joint_names, plan.times_s, plan.joint_positions)
    result.figures = figures_msg(plan.figures)
    return result
