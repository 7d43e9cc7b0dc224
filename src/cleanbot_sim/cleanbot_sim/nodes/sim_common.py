"""Pieces the sim node's robot interfaces share: latched QoS, sensor schedules, the RGB-D camera publisher."""
from __future__ import annotations

import math
import time

from rclpy.qos import qos_profile_sensor_data
from sensor_msgs.msg import CameraInfo, Image

from cleanbot_tools.images import camera_info_msg, image_to_msg


class Periodic:
    """Which sensors are due at a simulated time; a period of None means the sensor is off."""

    def __init__(self, periods: dict, start: dict | None = None):
        self.periods = periods
        self._next = {name: (start or {}).get(name, 0.0) for name in periods}

    def due(self, name: str, now_s: float) -> bool:
        period = self.periods.get(name)
        if period is None or now_s + 1e-9 < self._next[name]:
            return False
        self._next[name] += period
        if now_s + 1e-9 >= self._next[name]:
            # The clock jumped (spread_dirt's advance_time_s): one reading now, then on the period's grid, no catch-up.
            self._next[name] += period * math.floor((now_s + 1e-9 - self._next[name]) / period + 1.0)
        return True


class CameraPublisher:
    """camera/rgb/image_color (rgb8), camera/depth/image (32FC1 metres) and both camera_info topics."""

    def __init__(self, node, intrinsics, frame_id: str):
        self._node, self._k, self._frame = node, intrinsics, frame_id
        self._rgb = node.create_publisher(Image, "camera/rgb/image_color", qos_profile_sensor_data)
        self._depth = node.create_publisher(Image, "camera/depth/image", qos_profile_sensor_data)
        self._rgb_info = node.create_publisher(CameraInfo, "camera/rgb/camera_info", qos_profile_sensor_data)
        self._depth_info = node.create_publisher(CameraInfo, "camera/depth/camera_info", qos_profile_sensor_data)
        self.frames, self._seconds = 0, 0.0

    def publish(self, rgb, depth, stamp) -> None:
        k, send = self._k, self._node.send
        info = camera_info_msg(k.width, k.height, k.fx, k.fy, k.cx, k.cy, stamp, self._frame)
        send(self._rgb, image_to_msg(rgb, "rgb8", stamp, self._frame))
        send(self._depth, image_to_msg(depth, "32FC1", stamp, self._frame))
        send(self._rgb_info, info)
        send(self._depth_info, info)
        self.frames += 1

    def timed_render(self, render):
        begin = time.perf_counter()
        result = render()
        self._seconds += time.perf_counter() - begin
        return result

    def summary(self) -> str:
        if not self.frames:
            return ""
        return f", {self.frames} camera frames ({1000 * self._seconds / self.frames:.0f} ms to render each)"
