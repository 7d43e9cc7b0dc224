"""Messages <-> numpy for cleanbot_coverage: the only module of the package that knows message types.

PointCloud2 in: any point_step, field offsets, row padding and byte order, with x, y, z as FLOAT32 or FLOAT64
fields (the other fields, e.g. rgb, are skipped). CoveragePlan out: the PlanCoverage result (end-effector path,
timed joint trajectory, the figures of Tables 4.1/4.2).
"""
from __future__ import annotations

import math

import numpy as np
from builtin_interfaces.msg import Duration
from cleanbot_msgs.action import PlanCoverage
from cleanbot_msgs.msg import CoverageFigures
from geometry_msgs.msg import PoseArray
from sensor_msgs.msg import PointCloud2, PointField
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

from cleanbot_tools.transforms import matrix_to_pose

# The frame the simulator's PR2 world lives in (its /tf root); coverage clouds and plans are expressed in it.
WORLD_FRAME = "map"

_FLOAT_TYPES = {PointField.FLOAT32: "f4", PointField.FLOAT64: "f8"}
_TYPE_NAMES = {PointField.INT8: "INT8", PointField.UINT8: "UINT8", PointField.INT16: "INT16",
               PointField.UINT16: "UINT16", PointField.INT32: "INT32", PointField.UINT32: "UINT32",
               PointField.FLOAT32: "FLOAT32", PointField.FLOAT64: "FLOAT64"}


def cloud_to_points(msg: PointCloud2) -> np.ndarray:
    """The (N, 3) float64 x, y, z of every point of the cloud, NaN points kept (the planner drops them and says
    how many). ValueError when the fields or the buffer do not describe a readable cloud."""
    fields = {field.name: field for field in msg.fields}
    missing = [axis for axis in "xyz" if axis not in fields]
    count = int(msg.width) * int(msg.height)
    if missing:
        if count == 0 and not msg.fields:   # an empty default message: no points rather than a malformed cloud
            return np.empty((0, 3))
        raise ValueError(f"the cloud has no field {', '.join(missing)} (fields: {sorted(fields) or 'none'})")
    order = ">" if msg.is_bigendian else "<"
    names, formats, offsets = [], [], []
    for axis in "xyz":
        field = fields[axis]
        if field.datatype not in _FLOAT_TYPES:
            raise ValueError(f"field {axis} is {_TYPE_NAMES.get(field.datatype, field.datatype)}, "
                             "expected FLOAT32 or FLOAT64")
        if field.count not in (0, 1):
            raise ValueError(f"field {axis} has count {field.count}, expected 1")
        size = int(_FLOAT_TYPES[field.datatype][1])
        if field.offset + size > msg.point_step:
            raise ValueError(f"field {axis} at offset {field.offset} does not fit in point_step {msg.point_step}")
        names.append(axis)
        formats.append(order + _FLOAT_TYPES[field.datatype])
        offsets.append(field.offset)
    if count == 0:
        return np.empty((0, 3))
    row_bytes = int(msg.width) * int(msg.point_step)
    if msg.row_step < row_bytes:
        raise ValueError(f"row_step {msg.row_step} is shorter than width x point_step = {row_bytes}")
    data = memoryview(bytes(msg.data)) if not isinstance(msg.data, (bytes, bytearray)) else memoryview(msg.data)
    needed = (int(msg.height) - 1) * int(msg.row_step) + row_bytes
    if len(data) < needed:
        raise ValueError(f"the cloud's data holds {len(data)} bytes, {msg.width}x{msg.height} points need {needed}")
    point = np.dtype({"names": names, "formats": formats, "offsets": offsets, "itemsize": int(msg.point_step)})
    rows = [np.frombuffer(data, point, count=int(msg.width), offset=r * int(msg.row_step))
            for r in range(int(msg.height))]
    structured = np.concatenate(rows) if len(rows) > 1 else rows[0]
    return np.stack([structured[axis].astype(np.float64) for axis in "xyz"], axis=1)


def points_to_cloud(points: np.ndarray, frame_id: str = WORLD_FRAME, stamp=None) -> PointCloud2:
    """An unorganised little-endian FLOAT32 x, y, z cloud (12-byte points) of (N, 3) points."""
    points = np.asarray(points, dtype="<f4").reshape(-1, 3)
    msg = PointCloud2()
    msg.header.frame_id = frame_id
    if stamp is not None:
        msg.header.stamp = stamp
    msg.height, msg.width = 1, len(points)
    msg.fields = [PointField(name=axis, offset=4 * k, datatype=PointField.FLOAT32, count=1)
                  for k, axis in enumerate("xyz")]
    msg.is_bigendian, msg.point_step, msg.row_step = False, 12, 12 * len(points)
    msg.is_dense = bool(np.isfinite(points).all())
    msg.data = points.tobytes()
    return msg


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
                           patch_count=int(figures.patch_count), reachable_patch_count=int(figures.reachable_patch_count),
                           surface_distance_m=finite(figures.surface_distance_m),
                           surface_task_time_s=finite(figures.surface_task_time_s),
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
