"""rgbd_frontend node: RGB-D frames in, pose-graph updates out (thesis Sec. 3.1.1).

Subscribes camera/rgb/image_color, camera/depth/image (32FC1 m or 16UC1 mm), camera/rgb/camera_info, and, on a
robot, odom (nav_msgs/Odometry) with the camera extrinsics from /tf_static or /tf (base_frame -> the images'
frame_id). Pairs colour and depth by stamp (within max_stamp_difference_s) and publishes one
cleanbot_msgs/PoseGraphUpdate per pair on pose_graph/updates: the new vertex (stamped with the depth image's time,
with its odometry pose) and its visual, odometry or identity edges (Sec. 3.1.1, 3.2.4).

Images and camera_info are subscribed best effort (sensor data): that takes a best-effort camera (the simulator,
drivers) and a reliable player alike. Bad input is refused with its reason, once per episode, and changes
nothing: a camera_info without valid intrinsics or size (the last valid one stays; a valid one replaces it),
images of another size than camera_info's, empty images, depth that cannot be metres, zero, repeated or earlier
stamps. Frames that arrive before the first camera_info wait for it (normal at start-up: one info line; an error
when none came for camera_info_timeout_s).
"""
from __future__ import annotations

import time

import numpy as np
from nav_msgs.msg import Odometry
from rclpy.clock import Clock as RosClock
from rclpy.clock import ClockType
from rclpy.qos import QoSProfile
from sensor_msgs.msg import CameraInfo, Image
from tf2_msgs.msg import TFMessage

from cleanbot_models.odometry_motion_model import OdometryMotionModel
from cleanbot_msgs.msg import PoseGraphUpdate
from cleanbot_slam.candidates import CandidatePolicy
from cleanbot_slam.convert import (
    describe_depth_values,
    pose_to_matrix,
    rgbd_from_msgs,
    stamp_to_s,
    transform_to_matrix,
    update_msg,
)
from cleanbot_slam.features import FEATURE_TYPES
from cleanbot_slam.frontend import FrontendConfig, OdometrySample, RgbdFrontend
from cleanbot_slam.nodes.qos import POSE_GRAPH_QOS
from cleanbot_slam.nodes.rgbd_pairing import RgbdInput, RgbdPairing, declare_sensor_reliability, subscribe_sensor
from cleanbot_slam.odometry_buffer import OdometryBuffer
from cleanbot_slam.pose_graph import KIND_IDENTITY, KIND_ODOMETRY, KIND_VISUAL
from cleanbot_slam.transform_tree import TransformTree
from cleanbot_tools.errors import UserError
from cleanbot_tools.guarded_node import GuardedNode
from cleanbot_tools.node_main import run_node
from cleanbot_tools.parameters import declare
from cleanbot_tools.qos import TF_STATIC_SUBSCRIPTION

EDGE_KIND_NAMES = {KIND_VISUAL: "visual", KIND_ODOMETRY: "odometry", KIND_IDENTITY: "identity"}


class RgbdFrontendNode(GuardedNode):
    def __init__(self, **node_options):
        super().__init__("rgbd_frontend", **node_options)
        p = lambda *a, **k: declare(self, *a, **k)  # noqa: E731
        feature_type = p("feature_type", "orb", f"feature type: {', '.join(FEATURE_TYPES)}")
        if feature_type not in FEATURE_TYPES:
            raise UserError(f"parameter 'feature_type' must be one of {FEATURE_TYPES}, got '{feature_type}'")
        self._config = FrontendConfig(
            feature_type=feature_type,
            max_features=p("max_features", 1000, "features per frame", (10, 100000)),
            orb_pyramid_levels=p(
                "orb_pyramid_levels",
                8,
                "ORB pyramid levels (1: most precise keypoints on the TUM frames, but no scale invariance)",
                (1, 16),
            ),
            ratio=p("ratio", 0.8, "Lowe's ratio test threshold", (0.1, 1.0)),
            min_depth_m=p("min_depth_m", 0.3, "nearest valid depth", (0.0, 100.0)),
            max_depth_m=p("max_depth_m", 5.0, "farthest valid depth", (0.1, 100.0)),
            ransac_iterations=p("ransac_iterations", 200, "RANSAC hypotheses per candidate", (1, 100000)),
            min_inliers=p("min_inliers", 15, "inliers an edge needs", (4, 100000)),
            pixel_sigma=p("pixel_sigma", 0.5, "keypoint position noise in pixels", (0.01, 100.0)),
            candidates=CandidatePolicy(
                p("candidates_predecessors", 8, "n: immediate predecessors", (0, 1000)),
                p("candidates_geodesic", 2, "k: from the geodesic neighbourhood", (0, 1000)),
                p("candidates_random", 3, "l: random earlier frames", (0, 1000)),
                p("geodesic_depth", 3, "hops of the geodesic neighbourhood", (1, 100)),
            ),
            identity_information=p(
                "identity_information", 1e-6, "information of the fallback identity edge", (1e-12, 1.0)
            ),
            workers=p("workers", 2, "threads matching against candidates (the result is the same for any number)",
                      (1, 64)),
            seed=p("seed", 0, "seed of the random candidates and RANSAC", (0, 2**31 - 1)),
            use_visual=p("use_visual", True, "match features (false: odometry edges only)"),
            odometry=OdometryMotionModel(
                p("odometry_alpha1", 0.05, "rotation variance per squared rotation", (0.0, 100.0)),
                p("odometry_alpha2", 0.01, "rotation variance per squared translation (rad^2/m^2)", (0.0, 100.0)),
                p("odometry_alpha3", 0.05, "translation variance per squared translation", (0.0, 100.0)),
                p("odometry_alpha4", 0.01, "translation variance per squared rotation (m^2/rad^2)", (0.0, 100.0)),
                p(
                    "odometry_min_translation_sigma_m",
                    0.002,
                    "floor of the odometry translation deviation",
                    (1e-9, 10.0),
                ),
                p("odometry_min_rotation_sigma_rad", 0.002, "floor of the odometry rotation deviation", (1e-9, 10.0)),
                p("odometry_planar_sigma_m", 0.01, "deviation of z for a floor robot", (1e-9, 10.0)),
                p("odometry_planar_sigma_rad", 0.01, "deviation of roll and pitch for a floor robot", (1e-9, 10.0)),
            ),
            keyframe_translation_m=p(
                "keyframe_translation_m",
                0.0,
                "new keyframe after this translation (0 and rotation 0: every frame)",
                (0.0, 100.0),
            ),
            keyframe_rotation_rad=p("keyframe_rotation_rad", 0.0, "new keyframe after this rotation", (0.0, 10.0)),
            odometry_gate_chi2=p(
                "odometry_gate_chi2",
                22.5,
                "drop visual edges this far (squared Mahalanobis) from the odometry's motion (0: keep all)",
                (0.0, 1e9),
            ),
        )
        self._use_odometry = p("use_odometry", True, "add odometry edges when odom and the extrinsics arrive")
        self._base_frame = p("base_frame", "base_link", "robot frame the odometry moves")
        self._odometry_gap = p("max_odometry_gap_s", 0.1, "use odometry at most this far from a frame's time",
                               (0.0, 10.0))
        self._odometry_wait = p("odometry_wait_s", 1.0, "hold a frame this long (wall time) for its odometry and "
                                "extrinsics while an odom publisher exists", (0.0, 60.0))
        self._max_difference = p("max_stamp_difference_s", 0.02, "colour and depth pair within this", (0.0, 1.0))
        self._frame_id = p("map_frame", "map", "frame of the vertex poses")
        self._info_timeout_s = p("camera_info_timeout_s", 5.0, "frames waiting this long (wall time) for a valid "
                                 "camera_info is an error; less is a normal start-up", (0.1, 3600.0))
        self._pairing = RgbdPairing(self._max_difference)
        self._frontend: RgbdFrontend | None = None
        self._publisher = self.create_publisher(PoseGraphUpdate, "pose_graph/updates", POSE_GRAPH_QOS)
        reliability = declare_sensor_reliability(self)
        rgb = subscribe_sensor(self, Image, "camera/rgb/image_color", self._on_rgb, reliability)
        subscribe_sensor(self, Image, "camera/depth/image", self._on_depth, reliability)
        info = subscribe_sensor(self, CameraInfo, "camera/rgb/camera_info", self._on_info, reliability)
        self._input = RgbdInput(self.get_logger(), info.topic_name)
        self._rgb_topic = rgb.topic_name
        self._waiting_since: float | None = None      # wall time the first frame began to wait for camera_info
        self._wait_error_reported = False
        self.create_timer(0.25, self._check_camera_info_wait, clock=RosClock(clock_type=ClockType.STEADY_TIME))
        self._odometry = OdometryBuffer()
        self._extrinsics = TransformTree()
        self._odom_frame = ""
        self._odometry_problem_reported = False
        self._held: list[tuple[Image, Image, float, float]] = []   # paired frames waiting for their odometry
        self._odom_subscription = None
        if self._use_odometry:
            self._odom_subscription = self.create_subscription(Odometry, "odom", self._on_odom, QoSProfile(depth=200))
            # Odometry, /tf and images come on separate topics: a frame may arrive before its odometry.
            self.create_timer(0.05, self._pair)
            self.create_subscription(TFMessage, "/tf", self._on_tf, QoSProfile(depth=100))
            self.create_subscription(TFMessage, "/tf_static", self._on_tf, TF_STATIC_SUBSCRIPTION)
        self._frames, self._seconds = 0, 0.0
        self._edges = {"visual": 0, "odometry": 0, "identity": 0}

    def _on_odom(self, msg: Odometry) -> None:
        try:
            self._odometry.add(stamp_to_s(msg.header.stamp), pose_to_matrix(msg.pose.pose))
            self._odom_frame = msg.header.frame_id
        except ValueError as exc:
            self.get_logger().error(f"ignored an odometry message: {exc}", throttle_duration_sec=5.0)

    def _on_tf(self, msg: TFMessage) -> None:
        for t in msg.transforms:
            # The moving odom -> base_link transform is the odometry itself, not an extrinsic.
            if t.child_frame_id.lstrip("/") == self._base_frame:
                continue
            try:
                self._extrinsics.set(t.header.frame_id, t.child_frame_id, transform_to_matrix(t.transform))
            except ValueError as exc:
                self.get_logger().error(f"ignored a transform: {exc}", throttle_duration_sec=5.0)

    def _odometry_at(self, stamp_s: float, camera_frame: str) -> OdometrySample | None:
        if not self._use_odometry or not len(self._odometry):
            return None
        problem = None
        base_pose = self._odometry.at(stamp_s, self._odometry_gap)
        try:
            base_from_camera = self._extrinsics.lookup(self._base_frame, camera_frame)
        except ValueError as exc:
            base_from_camera, problem = None, str(exc)
        if base_pose is None:
            problem = f"no odometry within {self._odometry_gap} s of the frame at {stamp_s:.3f} s"
        elif base_from_camera is None:
            problem = problem or (f"odometry arrives but no transform connects '{self._base_frame}' to the camera "
                                  f"frame '{camera_frame}' (publish it on /tf_static)")
        if problem:
            if not self._odometry_problem_reported:
                self.get_logger().warning(f"{problem}: frames go without odometry edges until it comes")
                self._odometry_problem_reported = True
            return None
        return OdometrySample(base_pose, base_from_camera)

    def _on_info(self, msg: CameraInfo) -> None:
        if not self._input.take_info(msg):
            return
        camera = self._input.camera
        if self._frontend is not None:
            self._frontend.set_intrinsics(camera.intrinsics)
            return
        self._frontend = RgbdFrontend(camera.intrinsics, self._config)
        waited = f" ({self._pairing.waiting_count} frames waited for it)" if self._pairing.waiting else ""
        self.get_logger().info(f"camera {camera.describe()}; {self._config.feature_type.upper()} frontend ready"
                               + waited)
        self._waiting_since = None
        self._pair()

    def _check_camera_info_wait(self) -> None:
        """A start-up wait for camera_info is normal; one that goes on for camera_info_timeout_s is an error."""
        if self._frontend is not None or self._waiting_since is None or self._wait_error_reported:
            return
        waited = time.monotonic() - self._waiting_since
        if waited >= self._info_timeout_s:
            rejected = " (the ones that came were rejected, see above)" if self._input.problems.active("camera_info") \
                else ""
            self.get_logger().error(f"no valid camera_info on {self._input.info_topic} for {waited:.1f} s while frames "
                                    f"arrive on {self._rgb_topic}{rejected}: frames wait for it, "
                                    f"only the newest {self._pairing.backlog} are kept")
            self._wait_error_reported = True

    def _on_rgb(self, msg: Image) -> None:
        if self._input.take_image(msg, "colour"):
            self._pairing.add_rgb(msg)
        self._pair()

    def _on_depth(self, msg: Image) -> None:
        if self._input.take_image(msg, "depth"):
            self._pairing.add_depth(msg)
        self._pair()

    def _pair(self) -> None:
        if self._frontend is None:
            if self._pairing.waiting and self._waiting_since is None:
                self._waiting_since = time.monotonic()
                self.get_logger().info(f"no camera_info received yet on {self._input.info_topic}: frames wait for it "
                                       f"(normal at start-up; an error if it lasts {self._info_timeout_s:g} s)")
            self._pairing.trim()
            return
        now = time.monotonic()
        self._held.extend((rgb, depth, stamp_s, now) for rgb, depth, stamp_s in self._pairing.pairs())
        while self._held:
            rgb, depth, stamp_s, since = self._held[0]
            if not self._odometry_expected() or self._odometry_ready(stamp_s, depth.header.frame_id) \
                    or now - since >= self._odometry_wait:
                self._held.pop(0)
                self._process(rgb, depth, stamp_s)
            else:
                break

    def _odometry_expected(self) -> bool:
        return self._odom_subscription is not None and (
            len(self._odometry) > 0 or self.count_publishers(self._odom_subscription.topic_name) > 0)

    def _odometry_ready(self, stamp_s: float, camera_frame: str) -> bool:
        try:
            return self._odometry.at(stamp_s, self._odometry_gap) is not None and \
                self._extrinsics.lookup(self._base_frame, camera_frame) is not None
        except ValueError:
            return True   # a broken transform tree is reported when the frame is processed

    def _skip(self, stamp_s: float, reason: str) -> None:
        self._input.problems.report(f"skipped the frame at {stamp_s:.3f} s: {reason}",
                                    kind="frame " + self._input.problems.kind_of(reason))

    def _process(self, rgb_msg: Image, depth_msg: Image, stamp_s: float) -> None:
        problem = self._input.problem_with(rgb_msg, depth_msg, stamp_s)
        if problem:
            self._skip(stamp_s, problem)
            return
        try:
            rgb, depth = rgbd_from_msgs(rgb_msg, depth_msg)
            odometry = self._odometry_at(stamp_s, depth_msg.header.frame_id or rgb_msg.header.frame_id)
            result = self._frontend.add_frame(stamp_s, rgb, depth, odometry)
        except ValueError as exc:
            self._skip(stamp_s, str(exc))
            return
        self._input.last_stamp_s = stamp_s
        self._input.problems.clear("frame", f"frames go through again from the frame at {stamp_s:.3f} s")
        if np.isfinite(depth).any():
            self._input.problems.clear("depth", f"depth is valid again from the frame at {stamp_s:.3f} s",
                                       "frames without")
        else:
            tie = "its odometry edge" if odometry is not None else "a weak identity edge"
            self._input.problems.report(
                f"the depth image of the frame at {stamp_s:.3f} s has no valid depth "
                f"({describe_depth_values(depth_msg)}): no 3D features, the frame is tied to the previous one by {tie}",
                "warning", kind="depth empty")
        odom_camera_pose = result.odometry.camera_pose if result.odometry is not None else None
        self._publisher.publish(update_msg(result.index, result.stamp_s, result.initial_pose, result.edges,
                                           self._frame_id, result.is_keyframe, odom_camera_pose))
        self._frames += 1
        for edge in result.edges:
            self._edges[EDGE_KIND_NAMES[edge.kind]] += 1
        self._seconds += sum(result.seconds.values())
        if result.index % 10 == 0:
            inliers = [e.inlier_count for e in result.edges]
            self.get_logger().info(
                f"frame {result.index}: {result.keypoints} keypoints with depth, {len(result.edges)} "
                f"edges (best {max(inliers, default=0)} inliers), "
                f"{1000 * sum(result.seconds.values()):.0f} ms"
            )

    def destroy_node(self):
        if self._frames:
            edges = ", ".join(f"{n} {kind}" for kind, n in self._edges.items())
            gated = self._frontend.gated_edges if self._frontend is not None else 0
            self.get_logger().info(f"{self._frames} frames, edges: {edges} ({gated} visual edges dropped by the "
                                   f"odometry gate); "
                                   f"{self._frames / max(self._seconds, 1e-9):.1f} frames/s")
        if self._frontend is not None:
            self._frontend.close()
        super().destroy_node()


def main(args=None):
    return run_node(RgbdFrontendNode, args)


if __name__ == "__main__":
    raise SystemExit(main())
