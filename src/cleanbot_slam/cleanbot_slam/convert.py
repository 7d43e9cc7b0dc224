"""Messages <-> core types for cleanbot_slam (the only module of the package that knows message types)."""
from __future__ import annotations

import numpy as np
from geometry_msgs.msg import Pose, PoseStamped
from nav_msgs.msg import Path
from scipy.spatial.transform import Rotation

from cleanbot_tools.stamps import s_to_stamp, stamp_to_s
from cleanbot_slam.pose_graph import Edge

__all__ = ["stamp_to_s", "s_to_stamp", "pose_to_matrix", "matrix_to_pose", "edge_from_msg", "path_msg"]


def pose_to_matrix(pose: Pose) -> np.ndarray:
    q = pose.orientation
    quaternion = np.array([q.x, q.y, q.z, q.w])
    norm = np.linalg.norm(quaternion)
    if not np.isfinite(norm) or norm < 1e-9:
        raise ValueError("pose has a zero or non-finite quaternion")
    matrix = np.eye(4)
    matrix[:3, :3] = Rotation.from_quat(quaternion / norm).as_matrix()
    matrix[:3, 3] = (pose.position.x, pose.position.y, pose.position.z)
    if not np.isfinite(matrix).all():
        raise ValueError("pose has a non-finite position")
    return matrix


def matrix_to_pose(matrix: np.ndarray) -> Pose:
    pose = Pose()
    pose.position.x, pose.position.y, pose.position.z = (float(v) for v in matrix[:3, 3])
    x, y, z, w = Rotation.from_matrix(matrix[:3, :3]).as_quat()
    pose.orientation.x, pose.orientation.y, pose.orientation.z, pose.orientation.w = float(x), float(y), float(z), float(w)
    return pose


def edge_from_msg(msg) -> Edge:
    return Edge(from_id=int(msg.from_id), to_id=int(msg.to_id), relative=pose_to_matrix(msg.relative_pose),
                information=np.asarray(msg.information, dtype=float).reshape(6, 6), kind=int(msg.kind),
                inlier_count=int(msg.inlier_count))


def path_msg(stamps: dict[int, float], poses: dict[int, np.ndarray], frame_id: str, now_s: float) -> Path:
    msg = Path()
    msg.header.stamp = s_to_stamp(now_s)
    msg.header.frame_id = frame_id
    for vertex in sorted(poses, key=lambda v: stamps[v]):
        entry = PoseStamped()
        entry.header.stamp = s_to_stamp(stamps[vertex])
        entry.header.frame_id = frame_id
        entry.pose = matrix_to_pose(poses[vertex])
        msg.poses.append(entry)
    return msg
