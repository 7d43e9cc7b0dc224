"""bag_player node: replays TUM ASCII folders, TUM ROS 1 bags and ROS 2 bags (sqlite3, mcap) on the TUM topic
names with /clock, at a real-time factor, or in lock-step: the next colour frame only once the frontend has
published the pose-graph update of the previous one (repeatable offline runs). Exits when the data ends.

Bad input: a source that cannot be read (no such path, a folder without rgb.txt/depth.txt or associate.txt, a
malformed list line, an unreadable bag, a bad camera entry) ends the node at start with one line naming what is
wrong; a folder frame whose PNG cannot be decoded or does not have the camera's size is skipped with an error
line, and the replay goes on. In lock-step, only an update with a vertex stamped within 1 s of the replayed
stamps, and not seen before, acknowledges a frame; others are ignored with a warning.
"""
from __future__ import annotations

import time
from pathlib import Path

from ament_index_python.packages import get_package_share_directory
from rclpy.clock import Clock as RosClock
from rclpy.clock import ClockType
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rclpy.task import Future
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import CameraInfo, Image

from cleanbot_msgs.msg import PoseGraphUpdate
from cleanbot_slam.nodes.qos import POSE_GRAPH_QOS
from cleanbot_slam.replay import (
    ReplayError,
    bag_messages,
    bag_topic_types,
    camera_depth_scale,
    camera_for_folder,
)
from cleanbot_tools.errors import UserError
from cleanbot_tools.guarded_node import GuardedNode
from cleanbot_tools.images import camera_info_msg, image_to_msg
from cleanbot_tools.node_main import run_node
from cleanbot_tools.parameters import declare
from cleanbot_tools.stamps import s_to_stamp, stamp_to_s
from cleanbot_tools.tum import TumFormatError, load_depth, load_rgb, read_tum_folder
from cleanbot_tools.yaml_file import read_yaml

RGB_TOPIC = "/camera/rgb/image_color"
# What a frontend subscribes to: the player starts once each has wait_for_subscribers subscribers.
FRAME_TOPICS = (RGB_TOPIC, "/camera/depth/image", "/camera/rgb/camera_info")
# Lock-step: an update acknowledges a frame only if its vertex is stamped within this of the replayed stamps.
ACK_WINDOW_S = 1.0


def _message_class(msgtype: str):
    from cleanbot_tools.message_types import import_message_type
    return import_message_type(msgtype)


class BagPlayerNode(GuardedNode):
    def __init__(self, **node_options):
        super().__init__("bag_player", **node_options)
        p = lambda *a, **k: declare(self, *a, **k)  # noqa: E731
        source = p("source", "", "TUM folder, ROS 1 .bag, or ROS 2 bag (folder, .db3 or .mcap) to replay")
        if not source:
            raise UserError("parameter 'source' is empty: give a TUM folder or a bag")
        self._source = Path(source)
        if not self._source.exists():
            raise UserError(f"source '{source}' does not exist")
        self._rate = p("rate", 1.0, "real-time factor (ignored in lock-step)", (0.01, 1000.0))
        self._lock_step = p("lock_step", False, "publish the next colour frame only after the previous one's update")
        self._lock_timeout_s = p(
            "lock_step_timeout_s", 30.0, "give up waiting for an update after this long", (0.1, 3600.0)
        )
        self._max_frames = p("max_frames", 0, "stop after this many colour frames (0: all)", (0, 10**9))
        self._wait_for = p("wait_for_subscribers", 1,
                           "subscribers of colour, depth and camera_info each to wait for before starting", (0, 100))
        self._start_delay_s = p("start_delay_s", 0.5,
                                "wait this long after the subscribers are matched before the first frame", (0.0, 60.0))
        camera = p("camera", "", "folders: freiburg1/2/3 intrinsics ('' = from the folder's name)")
        cameras_file = p("cameras_file", "", "camera intrinsics file ('' = the installed config/tum_cameras.yaml)")
        self._frame_id = p("frame_id", "openni_rgb_optical_frame", "folders: frame of the published images")
        reliable = QoSProfile(depth=30, reliability=ReliabilityPolicy.RELIABLE)
        self._topic_publishers = {}
        self._reliable = reliable
        self._clock_pub = self.create_publisher(Clock, "/clock", 10)
        self._updates = 0
        self._acknowledged: set[int] = set()   # vertex stamps (ns) of the updates that acknowledged a frame
        self._clock_range: tuple[float, float] | None = None   # first and last replayed stamp
        self._skipped = 0
        self.create_subscription(PoseGraphUpdate, "pose_graph/updates", self._on_update, POSE_GRAPH_QOS)
        is_ros2_bag_folder = self._source.is_dir() and (
            (self._source / "metadata.yaml").is_file() or any(self._source.glob("*.db3"))
            or any(self._source.glob("*.mcap")))
        if self._source.is_dir() and not is_ros2_bag_folder:
            cameras = read_yaml(cameras_file or Path(get_package_share_directory("cleanbot_slam")) / "tum_cameras.yaml",
                                "cameras file")
            try:
                self._camera = camera_for_folder(self._source, cameras, camera)
                self._depth_scale = camera_depth_scale(self._camera, camera or self._source.name)
                frames = read_tum_folder(self._source)
            except (ReplayError, TumFormatError, OSError) as exc:
                raise UserError(str(exc)) from None
            self._items = self._folder_items(frames[:self._max_frames or None])
            self._publisher("/camera/rgb/camera_info", CameraInfo)
            self._publisher("/camera/depth/image", Image)
        else:
            # Every publisher exists before the first message: a subscriber that discovers a topic only when
            # its first message is sent misses it (the first frame's odometry, for one).
            try:
                for topic, msgtype in bag_topic_types(self._source).items():
                    self._publisher(topic, _message_class(msgtype))
            except ReplayError as exc:
                raise UserError(str(exc)) from None
            self._items = self._bag_items()
        self.finished = Future()
        self.exit_code = 0
        self._frames = 0
        self._pending = None
        self._start_wall = None
        self._matched_at = None
        self._first_stamp = None
        self._waiting_since = None
        self._publisher(RGB_TOPIC, Image)
        self.create_timer(0.002, self._tick, clock=RosClock(clock_type=ClockType.STEADY_TIME))

    # --- what to publish -----------------------------------------------------------------------
    def _publisher(self, topic: str, cls):
        if topic not in self._topic_publishers:
            self._topic_publishers[topic] = self.create_publisher(cls, topic, self._reliable)
        return self._topic_publishers[topic]

    def _folder_items(self, frames):
        c = self._camera
        for frame in frames:
            try:
                rgb, depth_m = load_rgb(frame.rgb_path), load_depth(frame.depth_path, self._depth_scale)
                for what, image in (("colour", rgb), ("depth", depth_m)):
                    if image.shape[:2] != (c["height"], c["width"]):
                        raise TumFormatError(f"{what} image {image.shape[1]}x{image.shape[0]} is not the camera's "
                                             f"{c['width']}x{c['height']}")
            except TumFormatError as exc:
                self._skipped += 1
                self.get_logger().error(f"skipped the frame at {frame.stamp_s:.6f} s: {exc}")
                continue
            rgb_stamp, depth_stamp = s_to_stamp(frame.stamp_s), s_to_stamp(frame.depth_stamp_s)
            info = camera_info_msg(
                c["width"], c["height"], c["fx"], c["fy"], c["cx"], c["cy"], rgb_stamp, self._frame_id
            )
            info.d = [float(v) for v in c.get("distortion", [0.0] * 5)]
            yield frame.stamp_s, [
                ("/camera/rgb/camera_info", CameraInfo, info),
                ("/camera/depth/image", Image, image_to_msg(depth_m, "32FC1", depth_stamp, self._frame_id)),
                (RGB_TOPIC, Image, image_to_msg(rgb, "rgb8", rgb_stamp, self._frame_id))]

    def _bag_items(self):
        frames = 0
        for message in bag_messages(self._source):
            if message.topic == RGB_TOPIC:
                frames += 1
                if self._max_frames and frames > self._max_frames:
                    return
            yield message.stamp_s, [(message.topic, _message_class(message.msgtype), message.cdr)]

    # --- the replay loop -----------------------------------------------------------------------
    def _on_update(self, msg: PoseGraphUpdate) -> None:
        """Lock-step: the frontend's update for a replayed frame lets the next one go (module docstring)."""
        if not self._lock_step:
            return
        reason = None
        stamps = [stamp_to_s(n.stamp) for n in msg.nodes]
        keys = {int(n.stamp.sec) * 1_000_000_000 + int(n.stamp.nanosec) for n in msg.nodes}
        if not stamps:
            reason = "it has no vertex"
        elif self._clock_range is None or not any(
                self._clock_range[0] - ACK_WINDOW_S <= t <= self._clock_range[1] + ACK_WINDOW_S for t in stamps):
            replayed = "nothing replayed yet" if self._clock_range is None else (
                f"replayed {self._clock_range[0]:.3f}..{self._clock_range[1]:.3f} s")
            reason = (f"its vertex stamp {stamps[0]:.3f} s is not within {ACK_WINDOW_S:g} s of a replayed frame "
                      f"({replayed})")
        elif keys <= self._acknowledged:
            reason = f"the update for the vertex at {stamps[0]:.6f} s came already"
        if reason is not None:
            self.get_logger().warning(f"ignored a pose-graph update in lock-step: {reason}")
            return
        self._acknowledged |= keys
        self._updates += 1

    def _tick(self) -> None:
        if self.finished.done():
            return
        if self._start_wall is None:
            # Every frame topic must have its subscribers before the first frame: a lock-step frontend that misses
            # the first camera_info (matched a moment after the colour image) would wait for it for ever.
            if any(self._topic_publishers[topic].get_subscription_count() < self._wait_for
                   for topic in FRAME_TOPICS if topic in self._topic_publishers):
                return
            # The player's publishers have matched the subscribers, but a reliable subscriber that has not yet
            # matched the player in turn drops what it is sent (a replay test lost depth frames this way).
            if self._matched_at is None:
                self._matched_at = time.monotonic()
            if time.monotonic() - self._matched_at < self._start_delay_s:
                return
            self._start_wall = time.monotonic()
        for _ in range(50):   # publish what is due, a bounded amount per tick
            if self._pending is None:
                try:
                    self._pending = next(self._items)
                except StopIteration:
                    if self._lock_step and self._frames > self._updates:
                        self._pending = None   # wait for the last frame's update, then finish
                        self._items = iter(())
                        if self._waiting_since is None:
                            self._waiting_since = time.monotonic()
                        if time.monotonic() - self._waiting_since > self._lock_timeout_s:
                            self._finish(
                                1, f"no pose-graph update for the last frame within {self._lock_timeout_s:g} s"
                            )
                        return
                    self._finish(0, "replay finished")
                    return
                except ReplayError as exc:
                    self._finish(1, str(exc))
                    return
            stamp, messages = self._pending
            # Lock-step: a new colour frame waits until the previous one's update arrived (the messages that
            # belong to a frame, its depth and camera_info, may come after its colour image in a bag).
            if self._lock_step and self._frames > self._updates and any(t == RGB_TOPIC for t, _, _ in messages):
                if self._waiting_since is None:
                    self._waiting_since = time.monotonic()
                if time.monotonic() - self._waiting_since > self._lock_timeout_s:
                    self._finish(1, f"no pose-graph update for frame {self._frames} within {self._lock_timeout_s:g} s")
                return
            self._waiting_since = None
            if self._first_stamp is None:
                self._first_stamp = stamp
            if not self._lock_step and (stamp - self._first_stamp) / self._rate > time.monotonic() - self._start_wall:
                return
            self._clock_pub.publish(Clock(clock=s_to_stamp(stamp)))
            self._clock_range = (self._clock_range or (stamp, stamp))[0], stamp
            for topic, cls, message in messages:
                self._publisher(topic, cls).publish(message)
                if topic == RGB_TOPIC:
                    self._frames += 1
            self._pending = None

    def _finish(self, code: int, why: str) -> None:
        wall = time.monotonic() - (self._start_wall or time.monotonic())
        log = self.get_logger().info if code == 0 else self.get_logger().error
        log(f"{why}: {self._frames} colour frames from {self._source} in {wall:.1f} s"
            + (f", {self._updates} pose-graph updates seen" if self._lock_step else "")
            + (f", {self._skipped} unreadable frames skipped" if self._skipped else ""))
        self.exit_code = code
        self.finished.set_result(code)


def main(args=None):
    return run_node(BagPlayerNode, args)


if __name__ == "__main__":
    raise SystemExit(main())
