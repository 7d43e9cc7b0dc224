"""Messages <-> core types for cleanbot_slam (the only module of the package that knows message types)."""
from __future__ import annotations

import numpy as np
from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Path

from cleanbot_slam.pose_graph import Edge
from cleanbot_tools.stamps import s_to_stamp, stamp_to_s
from cleanbot_tools.transforms import matrix_to_pose, pose_to_matrix, transform_to_matrix

__all__ = ["stamp_to_s", "s_to_stamp", "pose_to_matrix", "matrix_to_pose", "edge_from_msg", "edge_to_msg", "path_msg",
           "update_msg", "depth_from_msg", "rgbd_from_msgs", "transform_to_matrix"]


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


def edge_to_msg(edge: Edge):
    from cleanbot_msgs.msg import PoseGraphEdge
    msg = PoseGraphEdge(from_id=int(edge.from_id), to_id=int(edge.to_id), kind=int(edge.kind),
                        inlier_count=int(edge.inlier_count))
    msg.relative_pose = matrix_to_pose(edge.relative)
    msg.information = np.asarray(edge.information, dtype=float).ravel()
    return msg


def update_msg(index: int, stamp_s: float, pose: np.ndarray, edges, frame_id: str, is_keyframe: bool = True,
               odom_camera_pose: np.ndarray | None = None):
    """One frame's PoseGraphUpdate: its vertex (with the camera's odometry pose, if any) and the edges that
    reach it."""
    from cleanbot_msgs.msg import PoseGraphNode, PoseGraphUpdate
    msg = PoseGraphUpdate()
    msg.header.stamp = s_to_stamp(stamp_s)
    msg.header.frame_id = frame_id
    vertex = PoseGraphNode(id=int(index), is_keyframe=bool(is_keyframe))
    vertex.stamp = s_to_stamp(stamp_s)
    vertex.pose = matrix_to_pose(pose)
    if odom_camera_pose is not None:
        vertex.has_odom_pose = True
        vertex.odom_pose = matrix_to_pose(odom_camera_pose)
    msg.nodes.append(vertex)
    msg.edges = [edge_to_msg(e) for e in edges]
    return msg


def depth_from_msg(msg) -> np.ndarray:
    """Depth in metres from a 32FC1 (metres) or 16UC1 (millimetres) image, REP-118; NaN where invalid."""
    from cleanbot_tools.images import msg_to_image
    image = msg_to_image(msg)
    if msg.encoding == "16UC1":
        depth = image.astype(np.float32) / 1000.0
        depth[image == 0] = np.nan
        return depth
    if msg.encoding == "32FC1":
        depth = image.astype(np.float32, copy=True)
        depth[~np.isfinite(depth) | (depth <= 0)] = np.nan
        return depth
    raise ValueError(f"depth images must be 32FC1 (m) or 16UC1 (mm), got '{msg.encoding}'")


def rgbd_from_msgs(rgb_msg, depth_msg) -> tuple[np.ndarray, np.ndarray]:
    """(rgb uint8 H x W x 3, depth float32 metres with NaN where invalid) of one RGB-D pair: the one decoder of the
    frontend and the map builder. ValueError says which image is wrong and how."""
    from cleanbot_tools.images import msg_to_image
    if rgb_msg.encoding not in ("rgb8", "bgr8"):
        raise ValueError(f"colour image: encoding must be rgb8 or bgr8, got '{rgb_msg.encoding}'")
    if depth_msg.encoding not in ("32FC1", "16UC1"):
        raise ValueError(f"depth image: encoding must be 32FC1 (m) or 16UC1 (mm), got '{depth_msg.encoding}'")
    try:
        rgb = msg_to_image(rgb_msg)
    except ValueError as exc:
        raise ValueError(f"colour image: {exc}") from None
    rgb = rgb[:, :, ::-1].copy() if rgb_msg.encoding == "bgr8" else rgb.copy()
    try:
        depth = depth_from_msg(depth_msg)
    except ValueError as exc:
        raise ValueError(f"depth image: {exc}") from None
    if rgb.shape[:2] != depth.shape:
        raise ValueError(f"colour {rgb.shape[1]}x{rgb.shape[0]} and depth {depth.shape[1]}x{depth.shape[0]} images "
                         f"differ in size")
    return rgb, depth
