"""Colour and depth images of one RGB-D frame, paired by stamp: the sensor publishes them separately (and the
TUM fr1 recordings have them up to 15 ms apart); and the checks of that input the frontend and the map builder
share (camera_info, image sizes, stamps), with their bad input reported once per episode."""
from __future__ import annotations

import re

from rclpy.event_handler import SubscriptionEventCallbacks
from sensor_msgs.msg import CameraInfo, Image

from cleanbot_slam.convert import CameraModel, camera_from_info
from cleanbot_tools.errors import UserError
from cleanbot_tools.parameters import declare
from cleanbot_tools.qos import SENSOR_RELIABILITIES, sensor_subscription
from cleanbot_tools.stamps import stamp_to_s


class RgbdPairing:
    def __init__(self, max_difference_s: float, backlog: int = 30):
        self.max_difference_s = max_difference_s
        self._backlog = backlog
        self._rgb: list[Image] = []
        self._depth: list[Image] = []

    def add_rgb(self, msg: Image) -> None:
        self._rgb.append(msg)

    def add_depth(self, msg: Image) -> None:
        self._depth.append(msg)

    @property
    def waiting(self) -> bool:
        return bool(self._rgb or self._depth)

    @property
    def waiting_count(self) -> int:
        """Frames waiting (the larger of the colour and depth queues)."""
        return max(len(self._rgb), len(self._depth))

    @property
    def backlog(self) -> int:
        return self._backlog

    def trim(self) -> None:
        """Keep only the newest frames while nothing can consume them (e.g. no camera_info yet)."""
        del self._rgb[:-self._backlog], self._depth[:-self._backlog]

    def pairs(self):
        """Yield (rgb, depth, depth stamp in s) in time order; images without a partner are dropped."""
        while self._rgb and self._depth:
            rgb, depth = self._rgb[0], self._depth[0]
            t_rgb, t_depth = stamp_to_s(rgb.header.stamp), stamp_to_s(depth.header.stamp)
            if abs(t_rgb - t_depth) <= self.max_difference_s:
                self._rgb.pop(0)
                self._depth.pop(0)
                yield rgb, depth, t_depth
            elif t_rgb < t_depth:
                self._rgb.pop(0)
            else:
                self._depth.pop(0)


class ProblemLog:
    """Bad input reported once per episode: the first occurrence of a kind of problem logs its reason, the
    repeats are counted, and the first good input after them logs that things work again (a stream of bad
    frames gives two lines, not one per frame)."""

    def __init__(self, logger):
        self._logger = logger
        self._active: dict[str, int] = {}

    @staticmethod
    def kind_of(reason: str) -> str:
        """Reasons that differ only in their figures (a stamp, a median depth) are one kind of problem."""
        return re.sub(r"[-+]?\d[\d.e+-]*", "#", reason)

    def report(self, reason: str, level: str = "error", kind: str | None = None) -> None:
        kind = kind or self.kind_of(reason)
        if kind in self._active:
            self._active[kind] += 1
            return
        self._active[kind] = 1
        # rclpy ties a severity to each call site: one call per level.
        if level == "warning":
            self._logger.warning(reason)
        elif level == "info":
            self._logger.info(reason)
        else:
            self._logger.error(reason)

    def active(self, prefix: str = "") -> bool:
        return any(kind.startswith(prefix) for kind in self._active)

    def clear(self, prefix: str, recovered: str, counted: str = "rejected") -> None:
        """Good input came: end the episodes of the problems whose kind starts with `prefix`."""
        ended = {kind: n for kind, n in self._active.items() if kind.startswith(prefix)}
        if not ended:
            return
        for kind in ended:
            del self._active[kind]
        self._logger.info(f"{recovered} (after {sum(ended.values())} {counted})")


class RgbdInput:
    """The checks both SLAM nodes make on their camera input before a frame may change anything (issue 13):
    the camera_info (a valid one replaces the one before, an invalid one is refused and the last valid one
    stays), each pair against it (size), and the stamps (zero, repeated or earlier than the last frame taken)."""

    def __init__(self, logger, info_topic: str):
        self.camera: CameraModel | None = None
        self.problems = ProblemLog(logger)
        self._logger, self.info_topic = logger, info_topic
        self.last_stamp_s: float | None = None

    def take_info(self, msg: CameraInfo) -> bool:
        """True when the camera changed (the first valid camera_info, or one with other intrinsics or size)."""
        try:
            camera = camera_from_info(msg)
        except ValueError as exc:
            keeping = (f"keeping the previous one ({self.camera.describe()})" if self.camera is not None
                       else "frames wait for a valid one")
            self.problems.report(f"rejected a camera_info on {self.info_topic}: {exc}; {keeping}", "warning",
                                 kind="camera_info " + self.problems.kind_of(str(exc)))
            return False
        self.problems.clear("camera_info", f"camera_info on {self.info_topic} is valid again")
        if camera == self.camera:
            return False
        if self.camera is not None:
            self._logger.info(f"camera_info changed from {self.camera.describe()} to {camera.describe()}: "
                              "the frames from now on use the new one")
        self.camera = camera
        return True

    def take_image(self, msg: Image, name: str) -> bool:
        """False (reported) for an image with a zero stamp: no partner can be found for it by time, so it would
        be dropped unseen."""
        if msg.header.stamp.sec == 0 and msg.header.stamp.nanosec == 0:
            self.problems.report(f"skipped a {name} image: its stamp is zero (header.stamp unset)",
                                 kind=f"frame zero stamp {name}")
            return False
        return True

    def problem_with(self, rgb: Image, depth: Image, stamp_s: float) -> str | None:
        """Why this pair must not be used, or None. Checks only the headers (cheap, before decoding)."""
        for name, msg in (("colour", rgb), ("depth", depth)):
            if msg.header.stamp.sec == 0 and msg.header.stamp.nanosec == 0:
                return f"the {name} image's stamp is zero (header.stamp unset)"
        if (rgb.width, rgb.height) != (depth.width, depth.height):
            return (f"colour {rgb.width}x{rgb.height} and depth {depth.width}x{depth.height} images differ in "
                    "size")
        camera = self.camera
        if camera is not None and (rgb.width, rgb.height) != (camera.width, camera.height):
            return (f"the images are {rgb.width}x{rgb.height} but camera_info says {camera.width}x{camera.height}: "
                    "their size differs from camera_info's")
        if self.last_stamp_s is not None and stamp_s <= self.last_stamp_s:
            what = "repeats" if stamp_s == self.last_stamp_s else "is before"
            return (f"its stamp {stamp_s:.6f} s {what} the last frame's ({self.last_stamp_s:.6f} s): frames must "
                    "come in time order, each once (restart the node for a new sequence)")
        return None


def declare_sensor_reliability(node) -> str:
    """The read-only parameter sensor_reliability of the nodes that take camera frames."""
    value = declare(node, "sensor_reliability", "best_effort",
                    "QoS reliability of the image and camera_info subscriptions, one of "
                    f"{tuple(SENSOR_RELIABILITIES)}: "
                    "best_effort takes every publisher (the simulator's camera too) but may drop a frame on a "
                    "loaded machine; reliable loses no frame of a reliable publisher (bag_player) and gets nothing "
                    "from a best-effort one")
    try:
        sensor_subscription(value)   # the one check of the name
    except ValueError as exc:
        raise UserError(f"parameter 'sensor_reliability': {exc}") from None
    return value


def subscribe_sensor(node, msg_type, topic: str, callback, reliability: str = "best_effort", **kwargs):
    """A sensor-data subscription (best effort by default: it takes a best-effort camera and a reliable player
    alike; `reliability` from declare_sensor_reliability) that logs each publisher it connects to. A best-effort
    reader drops what a writer sends before the reader itself has matched that writer (the writer may already
    count the reader by then), so 'connected' in the log is the moment from which nothing is lost to discovery,
    and what a test waits for."""
    def on_matched(status) -> None:
        if status.current_count_change > 0:
            node.get_logger().info(f"connected to a publisher on {subscription.topic_name} "
                                   f"({status.current_count} in all)")
        elif status.current_count_change < 0:
            node.get_logger().info(f"a publisher on {subscription.topic_name} left ({status.current_count} remain)")

    subscription = node.create_subscription(msg_type, topic, callback, sensor_subscription(reliability),
                                            event_callbacks=SubscriptionEventCallbacks(matched=on_matched), **kwargs)
    return subscription
