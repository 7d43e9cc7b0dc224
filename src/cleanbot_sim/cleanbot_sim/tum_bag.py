"""Writing ROS 1 bags in the layout of the TUM RGB-D benchmark (rosbags; no ROS 1 installation needed).

Topics and types as in the TUM bags: /camera/rgb/image_color (sensor_msgs/Image rgb8), /camera/depth/image
(sensor_msgs/Image 32FC1, metres), /camera/rgb/camera_info and /camera/depth/camera_info, /tf (tf/tfMessage),
and, as on the Pioneer sequences, wheel odometry on /pose (nav_msgs/Odometry). The simulator has no IMU and
no motion-capture markers, so /imu and /cortex_marker_array are absent.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
from rosbags.rosbag1 import Writer
from scipy.spatial.transform import Rotation

from cleanbot_tools.tum import ros1_typestore

TOPIC_RGB = "/camera/rgb/image_color"
TOPIC_DEPTH = "/camera/depth/image"
TOPIC_RGB_INFO = "/camera/rgb/camera_info"
TOPIC_DEPTH_INFO = "/camera/depth/camera_info"
TOPIC_TF = "/tf"
TOPIC_ODOMETRY = "/pose"
COMPRESSION = {"none": None, "bz2": Writer.CompressionFormat.BZ2, "lz4": Writer.CompressionFormat.LZ4}


@dataclass(frozen=True)
class Transform:
    parent: str
    child: str
    matrix: np.ndarray


class TumBagWriter:
    """Write frames, transforms and odometry; use as a context manager (the bag is complete only after close)."""

    def __init__(self, path: str | Path, compression: str = "bz2"):
        if compression not in COMPRESSION:
            raise ValueError(f"compression must be one of {', '.join(COMPRESSION)}, got '{compression}'")
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        if self.path.exists():
            self.path.unlink()
        self._store = ros1_typestore()
        self._writer = Writer(self.path)
        if COMPRESSION[compression] is not None:
            self._writer.set_compression(COMPRESSION[compression])
        self._connections = {}
        self._seq = {}
        self.counts: dict[str, int] = {}

    def __enter__(self) -> TumBagWriter:
        self._writer.open()
        for topic, msgtype in ((TOPIC_RGB, "sensor_msgs/msg/Image"), (TOPIC_DEPTH, "sensor_msgs/msg/Image"),
                               (TOPIC_RGB_INFO, "sensor_msgs/msg/CameraInfo"),
                               (TOPIC_DEPTH_INFO, "sensor_msgs/msg/CameraInfo"), (TOPIC_TF, "tf/msg/tfMessage"),
                               (TOPIC_ODOMETRY, "nav_msgs/msg/Odometry")):
            self._connections[topic] = self._writer.add_connection(topic, msgtype, typestore=self._store)
        return self

    def __exit__(self, exc_type, *_):
        if exc_type is None:
            self._writer.close()
        else:
            self._writer.close()
            self.path.unlink(missing_ok=True)   # never leave a half-written bag behind

    # --- messages -----------------------------------------------------------------------------
    def _header(self, topic: str, stamp_s: float, frame_id: str):
        T = self._store.types
        seq = self._seq.get(topic, 0)
        self._seq[topic] = seq + 1
        sec = int(np.floor(stamp_s))
        return T["std_msgs/msg/Header"](seq=seq, stamp=T["builtin_interfaces/msg/Time"](
            sec=sec, nanosec=int(round((stamp_s - sec) * 1e9)) % 1_000_000_000), frame_id=frame_id)

    def _write(self, topic: str, stamp_s: float, message) -> None:
        data = self._store.serialize_ros1(message, self._connections[topic].msgtype)
        self._writer.write(self._connections[topic], int(round(stamp_s * 1e9)), data)
        self.counts[topic] = self.counts.get(topic, 0) + 1

    def write_frame(self, stamp_s: float, rgb: np.ndarray, depth_m: np.ndarray, intrinsics, frame_id: str) -> None:
        T = self._store.types
        height, width = depth_m.shape
        for topic, encoding, array in ((TOPIC_RGB, "rgb8", np.ascontiguousarray(rgb, np.uint8)),
                                       (TOPIC_DEPTH, "32FC1", np.ascontiguousarray(depth_m, np.float32))):
            self._write(topic, stamp_s, T["sensor_msgs/msg/Image"](
                header=self._header(topic, stamp_s, frame_id), height=height, width=width, encoding=encoding,
                is_bigendian=0, step=width * array.itemsize * (3 if array.ndim == 3 else 1),
                data=np.frombuffer(array.tobytes(), np.uint8)))
        k = intrinsics
        for topic in (TOPIC_RGB_INFO, TOPIC_DEPTH_INFO):
            self._write(topic, stamp_s, T["sensor_msgs/msg/CameraInfo"](
                header=self._header(topic, stamp_s, frame_id), height=height, width=width,
                distortion_model="plumb_bob", D=np.zeros(5),
                K=np.array([k.fx, 0, k.cx, 0, k.fy, k.cy, 0, 0, 1], float), R=np.eye(3).ravel(),
                P=np.array([k.fx, 0, k.cx, 0, 0, k.fy, k.cy, 0, 0, 0, 1, 0], float), binning_x=0, binning_y=0,
                roi=T["sensor_msgs/msg/RegionOfInterest"](x_offset=0, y_offset=0, height=0, width=0, do_rectify=False)))

    def write_transforms(self, stamp_s: float, transforms: list[Transform]) -> None:
        T = self._store.types
        stamped = []
        for tf in transforms:
            qx, qy, qz, qw = Rotation.from_matrix(tf.matrix[:3, :3]).as_quat()
            stamped.append(T["geometry_msgs/msg/TransformStamped"](
                header=self._header("tf-" + tf.child, stamp_s, tf.parent), child_frame_id=tf.child,
                transform=T["geometry_msgs/msg/Transform"](
                    translation=T["geometry_msgs/msg/Vector3"](*(float(v) for v in tf.matrix[:3, 3])),
                    rotation=T["geometry_msgs/msg/Quaternion"](float(qx), float(qy), float(qz), float(qw)))))
        self._write(TOPIC_TF, stamp_s, T["tf/msg/tfMessage"](transforms=stamped))

    def write_odometry(self, stamp_s: float, pose_xy_yaw, velocity, frame_id: str, child_frame_id: str) -> None:
        T = self._store.types
        x, y, yaw = pose_xy_yaw
        pose = T["geometry_msgs/msg/Pose"](
            position=T["geometry_msgs/msg/Point"](float(x), float(y), 0.0),
            orientation=T["geometry_msgs/msg/Quaternion"](0.0, 0.0, float(np.sin(yaw / 2)), float(np.cos(yaw / 2))))
        twist = T["geometry_msgs/msg/Twist"](linear=T["geometry_msgs/msg/Vector3"](float(velocity[0]), 0.0, 0.0),
                                             angular=T["geometry_msgs/msg/Vector3"](0.0, 0.0, float(velocity[1])))
        self._write(TOPIC_ODOMETRY, stamp_s, T["nav_msgs/msg/Odometry"](
            header=self._header(TOPIC_ODOMETRY, stamp_s, frame_id), child_frame_id=child_frame_id,
            pose=T["geometry_msgs/msg/PoseWithCovariance"](pose=pose, covariance=np.zeros(36)),
            twist=T["geometry_msgs/msg/TwistWithCovariance"](twist=twist, covariance=np.zeros(36))))
