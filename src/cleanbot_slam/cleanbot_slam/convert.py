"""Messages <-> core types for cleanbot_slam (the only module of the package that knows message types)."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Path

from cleanbot_models.pinhole import PinholeIntrinsics
from cleanbot_slam.pose_graph import Edge
from cleanbot_tools.stamps import s_to_stamp, stamp_to_s
from cleanbot_tools.transforms import matrix_to_pose, pose_to_matrix, transform_to_matrix

__all__ = ["stamp_to_s", "s_to_stamp", "pose_to_matrix", "matrix_to_pose", "edge_from_msg", "edge_to_msg", "path_msg",
           "update_msg", "depth_from_msg", "rgbd_from_msgs", "transform_to_matrix", "CameraModel", "camera_from_info",
           "describe_depth_values", "MAX_MEDIAN_DEPTH_M"]

# A depth image whose typical (median) valid depth is beyond this is no depth camera's metres: an RGB-D camera
# measures up to about 10 m. Millimetres sent as 32FC1 (REP-118 says metres) look like that: a desk at 1.2 m reads
# 1200.
MAX_MEDIAN_DEPTH_M = 20.0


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


@dataclass(frozen=True)
class CameraModel:
    """What the SLAM nodes take from a sensor_msgs/CameraInfo: the pinhole intrinsics and the image size."""
    intrinsics: PinholeIntrinsics
    width: int
    height: int

    def describe(self) -> str:
        k = self.intrinsics
        return f"{self.width}x{self.height}, fx={k.fx:.1f} fy={k.fy:.1f} cx={k.cx:.1f} cy={k.cy:.1f}"


def camera_from_info(msg) -> CameraModel:
    """The camera of a CameraInfo; ValueError naming what is wrong: a zero size, a focal length that is not a
    finite positive number, a principal point that is not a positive number inside the image."""
    width, height = int(msg.width), int(msg.height)
    if width <= 0 or height <= 0:
        raise ValueError(f"its image size is {width}x{height}: width and height must be positive")
    k = [float(v) for v in msg.k]
    fx, fy, cx, cy = k[0], k[4], k[2], k[5]
    for name, value in (("fx", fx), ("fy", fy)):
        if not (np.isfinite(value) and value > 0):
            what = "zero" if value == 0 else value
            raise ValueError(f"its focal length {name} is {what}: it must be a finite positive number (K[0], K[4])")
    for name, value, size in (("cx", cx, width), ("cy", cy, height)):
        if not (np.isfinite(value) and value > 0):
            raise ValueError(f"its principal point {name} is {value}: it must be a positive number (K[2], K[5])")
        if value >= size:
            raise ValueError(f"its principal point {name} = {value} lies outside the {width}x{height} image")
    return CameraModel(PinholeIntrinsics(fx, fy, cx, cy), width, height)


def depth_from_msg(msg) -> np.ndarray:
    """Depth in metres from a 32FC1 (metres) or 16UC1 (millimetres) image, REP-118; NaN where invalid.
    ValueError for an image whose typical depth cannot be metres (millimetres sent as 32FC1)."""
    from cleanbot_tools.images import msg_to_image
    image = msg_to_image(msg)
    if msg.encoding == "16UC1":
        depth = image.astype(np.float32) / 1000.0
        depth[image == 0] = np.nan
    elif msg.encoding == "32FC1":
        depth = image.astype(np.float32, copy=True)
        depth[~np.isfinite(depth) | (depth <= 0)] = np.nan
    else:
        raise ValueError(f"depth images must be 32FC1 (m) or 16UC1 (mm), got '{msg.encoding}'")
    sample = depth[::4, ::4]   # the median of every 16th pixel: as telling, 16 times cheaper
    sample = sample[np.isfinite(sample)]
    if sample.size and float(np.median(sample)) > MAX_MEDIAN_DEPTH_M:
        hint = ("; it looks like millimetres sent as 32FC1, which REP-118 defines as metres (send 16UC1 for "
                "millimetres)" if msg.encoding == "32FC1" else "")
        raise ValueError(f"{msg.encoding} image {msg.width}x{msg.height}: median valid depth "
                         f"{float(np.median(sample)):.1f} m is beyond any RGB-D camera's range "
                         f"({MAX_MEDIAN_DEPTH_M:g} m){hint}")
    return depth


def describe_depth_values(msg) -> str:
    """What the pixels of a depth image hold, for the message of an image without a single valid depth
    ('every pixel is -1', '300 NaN, 2 zero, ...')."""
    from cleanbot_tools.images import msg_to_image
    try:
        raw = msg_to_image(msg).astype(np.float64)
    except ValueError as exc:
        return str(exc)
    if raw.size == 0:
        return "it has no pixels"
    values = np.unique(raw[np.isfinite(raw)])
    kinds = {"NaN": int(np.isnan(raw).sum()), "+inf": int(np.isposinf(raw).sum()),
             "-inf": int(np.isneginf(raw).sum())}
    kinds.update({f"{v:g}": int((raw == v).sum()) for v in values[:3]})
    present = {name: n for name, n in kinds.items() if n}
    if len(present) == 1:
        return f"every pixel is {next(iter(present))}"
    more = f", and {len(values) - 3} more values" if len(values) > 3 else ""
    return ", ".join(f"{n} pixels {name}" for name, n in present.items()) + more


def rgbd_from_msgs(rgb_msg, depth_msg) -> tuple[np.ndarray, np.ndarray]:
    """(rgb uint8 H x W x 3, depth float32 metres with NaN where invalid) of one RGB-D pair: the one decoder of the
    frontend and the map builder. ValueError says which image is wrong and how."""
    from cleanbot_tools.images import msg_to_image
    if rgb_msg.encoding not in ("rgb8", "bgr8"):
        raise ValueError(f"colour image: encoding must be rgb8 or bgr8, got '{rgb_msg.encoding}'")
    if depth_msg.encoding not in ("32FC1", "16UC1"):
        raise ValueError(f"depth image: encoding must be 32FC1 (m) or 16UC1 (mm), got '{depth_msg.encoding}'")
    for name, msg in (("colour", rgb_msg), ("depth", depth_msg)):
        if msg.width == 0 or msg.height == 0:
            raise ValueError(f"{name} image is {msg.width}x{msg.height}: it has no pixels")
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
