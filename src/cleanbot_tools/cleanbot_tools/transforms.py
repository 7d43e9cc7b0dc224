"""4x4 homogeneous matrices <-> geometry_msgs (Pose, Transform, TransformStamped): one conversion for every
package."""
from __future__ import annotations

import math

import numpy as np
from geometry_msgs.msg import Pose, TransformStamped
from scipy.spatial.transform import Rotation


def _rotation_matrix(x, y, z, w, what: str) -> np.ndarray:
    quaternion = np.array([x, y, z, w], dtype=float)
    norm = np.linalg.norm(quaternion)
    if not np.isfinite(norm) or norm < 1e-9:
        raise ValueError(f"{what} has a zero or non-finite quaternion")
    return Rotation.from_quat(quaternion / norm).as_matrix()


def pose_to_matrix(pose: Pose) -> np.ndarray:
    q = pose.orientation
    matrix = np.eye(4)
    matrix[:3, :3] = _rotation_matrix(q.x, q.y, q.z, q.w, "pose")
    matrix[:3, 3] = (pose.position.x, pose.position.y, pose.position.z)
    if not np.isfinite(matrix).all():
        raise ValueError("pose has a non-finite position")
    return matrix


def matrix_to_pose(matrix: np.ndarray) -> Pose:
    pose = Pose()
    pose.position.x, pose.position.y, pose.position.z = (float(v) for v in matrix[:3, 3])
    x, y, z, w = Rotation.from_matrix(matrix[:3, :3]).as_quat()
    pose.orientation.x, pose.orientation.y, pose.orientation.z, pose.orientation.w = (
        float(x),
        float(y),
        float(z),
        float(w),
    )
    return pose


def transform_to_matrix(transform) -> np.ndarray:
    """geometry_msgs/Transform -> 4x4."""
    q, t = transform.rotation, transform.translation
    matrix = np.eye(4)
    matrix[:3, :3] = _rotation_matrix(q.x, q.y, q.z, q.w, "transform")
    matrix[:3, 3] = (t.x, t.y, t.z)
    if not np.isfinite(matrix).all():
        raise ValueError("transform has a non-finite translation")
    return matrix


def planar_matrix(x: float, y: float, yaw: float) -> np.ndarray:
    """The 4x4 transform of a planar pose (x, y, yaw) on the floor plane."""
    matrix = np.eye(4)
    matrix[:2, :2] = [[math.cos(yaw), -math.sin(yaw)], [math.sin(yaw), math.cos(yaw)]]
    matrix[0, 3], matrix[1, 3] = x, y
    return matrix


def matrix_transform(matrix: np.ndarray, stamp, parent: str, child: str) -> TransformStamped:
    """A 4x4 homogeneous transform as TransformStamped (parent -> child)."""
    if not math.isclose(float(np.linalg.det(matrix[:3, :3])), 1.0, abs_tol=1e-9):
        raise ValueError(f"transform {parent} -> {child} is not a rotation")
    msg = TransformStamped()
    msg.header.stamp, msg.header.frame_id, msg.child_frame_id = stamp, parent, child
    pose = matrix_to_pose(matrix)
    msg.transform.translation.x, msg.transform.translation.y, msg.transform.translation.z = (
        pose.position.x, pose.position.y, pose.position.z)
    msg.transform.rotation = pose.orientation
    return msg


def planar_transform(pose, stamp, parent: str, child: str) -> TransformStamped:
    """A planar pose (x, y, yaw) as TransformStamped (parent -> child): the floor robot's odom -> base_link."""
    return matrix_transform(planar_matrix(float(pose[0]), float(pose[1]), float(pose[2])), stamp, parent, child)
