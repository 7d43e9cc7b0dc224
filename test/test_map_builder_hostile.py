"""map_builder against hostile input over topics (issue 13): the real executable gets broken camera_info (NaN
focal length, zero size, negative principal point), empty and degenerate images (0x0, 1x1, 640x0), images of
another size than camera_info's, a wrong encoding, millimetres sent as 32FC1, depth without a valid pixel (all -1,
all +inf), repeated, earlier and zero stamps, trajectories with a NaN pose or a zero quaternion, and export
requests it cannot serve. After each it must still be running and answer the next good input correctly: an
export of the point cloud counts exactly the good frames so far (a bad frame that was kept, or one that replaced
a good frame, would show), and the cloud holds only the good frames' surface."""
from __future__ import annotations

import math
import os

import numpy as np
import open3d as o3d
import pytest
from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import OccupancyGrid, Path

from cleanbot_msgs.srv import ExportMap
from cleanbot_tools.images import camera_info_msg, image_to_msg
from cleanbot_tools.qos import LATCHED
from cleanbot_tools.stamps import s_to_stamp
from helpers import CONFIG, camera_publishers, next_log_line

FRAME_ID = "camera_optical_frame"
WIDTH, HEIGHT = 160, 120
K = (120.0, 120.0, 80.0, 60.0)   # fx fy cx cy
SURFACE_M = 2.0                   # every good frame sees a wall this far ahead
DEADLINE_S = 30


def stamp_of(i: int) -> float:
    return 100.0 + 0.1 * i


class MapBuilder:
    def __init__(self, ros_graph, tmp_path):
        self.graph, self.tmp_path = ros_graph, tmp_path
        self.process = ros_graph.start_node("cleanbot_slam", "map_builder", params_file=CONFIG / "map_builder.yaml",
                                            params={"cloud_period_s": 0.0, "octomap_resolution_m": 0.05})
        self.node = ros_graph.context.node("hostile_map_probe")
        self.trajectory = self.node.create_publisher(Path, "trajectory", LATCHED)
        self.grids: list[OccupancyGrid] = []
        self.node.create_subscription(OccupancyGrid, "map/grid", self.grids.append, LATCHED)
        self.rgb, self.depth, self.info = camera_publishers(ros_graph, self.node, self.process, DEADLINE_S)
        self._log_seen = 0
        self._exports = 0

    def camera_info(self, intrinsics=K, width: int = WIDTH, height: int = HEIGHT) -> None:
        msg = camera_info_msg(width, height, 1.0, 1.0, 1.0, 1.0, s_to_stamp(stamp_of(0)), FRAME_ID)
        fx, fy, cx, cy = intrinsics
        msg.k = [float(fx), 0.0, float(cx), 0.0, float(fy), float(cy), 0.0, 0.0, 1.0]
        self.info.publish(msg)

    def frame(self, i: int, rgb: np.ndarray | None = None, depth: np.ndarray | None = None,
              stamp_s: float | None = None, rgb_encoding: str = "rgb8") -> None:
        """A good frame (a textured wall SURFACE_M ahead) at stamp_of(i), with parts replaced where given."""
        rng = np.random.default_rng(i)
        rgb = rng.integers(0, 255, (HEIGHT, WIDTH, 3), dtype=np.uint8) if rgb is None else rgb
        depth = np.full((HEIGHT, WIDTH), SURFACE_M, np.float32) if depth is None else depth
        stamp = s_to_stamp(stamp_of(i) if stamp_s is None else stamp_s)
        self.depth.publish(image_to_msg(depth, "32FC1", stamp, FRAME_ID))
        if rgb_encoding == "rgb8":
            self.rgb.publish(image_to_msg(rgb, "rgb8", stamp, FRAME_ID))
        else:
            msg = image_to_msg(rgb[:, :, 0], "mono8", stamp, FRAME_ID)
            msg.encoding = rgb_encoding
            self.rgb.publish(msg)

    def publish_trajectory(self, count: int, broken: str | None = None) -> None:
        """Identity poses at the stamps of frames 0..count-1 (so any frame that is kept, good or bad, has a pose);
        broken: 'nan' or 'zero quaternion' in the middle pose."""
        msg = Path()
        msg.header.frame_id = "map"
        for i in range(count):
            pose = PoseStamped()
            pose.header.frame_id = "map"
            pose.header.stamp = s_to_stamp(stamp_of(i))
            pose.pose.orientation.w = 1.0
            msg.poses.append(pose)
        if broken == "nan":
            msg.poses[count // 2].pose.position.x = math.nan
        elif broken == "zero quaternion":
            msg.poses[count // 2].pose.orientation.w = 0.0
        self.trajectory.publish(msg)

    def export(self, kind: str, path: str, timeout_s: float = 60) -> ExportMap.Response:
        return self.graph.context.call(self.node, ExportMap, "/map_builder/export_map",
                                       ExportMap.Request(kind=kind, path=path), timeout_s)

    def cloud(self, frames: int) -> np.ndarray:
        """The exported point cloud once it is built from exactly `frames` frames (frames are stored as they
        arrive, so a few exports may come first)."""
        path = str(self.tmp_path / "cloud.ply")
        answers = []

        def built():
            answers.append(self.export("point_cloud", path))
            return answers[-1].success and f"from {frames} frames" in answers[-1].message
        self.graph.wait_for(built, DEADLINE_S, f"a point cloud from {frames} frames (last: {answers[-1:]})")
        return np.asarray(o3d.io.read_point_cloud(path).points)

    def log_after_last(self, text: str) -> str:
        line, self._log_seen = next_log_line(self.graph, self.process, self._log_seen, text, DEADLINE_S,
                                             "the map builder's log")
        return line

    def assert_alive(self) -> None:
        assert self.process.is_running(), self.process.output()
        assert "Traceback" not in self.process.output(), self.process.output()
        assert "unexpected error" not in self.process.output(), self.process.output()


@pytest.fixture
def builder(ros_graph, tmp_path):
    return MapBuilder(ros_graph, tmp_path)


def _zeros(height: int, width: int) -> dict:
    return {"rgb": np.zeros((height, width, 3), np.uint8), "depth": np.zeros((height, width), np.float32)}


# Each bad frame (keyword arguments of MapBuilder.frame for frame i) and what the log line must say.
BAD_FRAMES = {
    "0x0 images": (lambda i: _zeros(0, 0), "the images are 0x0 but camera_info says 160x120"),
    "1x1 images": (lambda i: _zeros(1, 1), "the images are 1x1"),
    "640x0 images": (lambda i: _zeros(0, 640), "the images are 640x0"),
    "another size than camera_info's": (lambda i: _zeros(60, 80) | {"depth": np.full((60, 80), 1.0, np.float32)},
                                        "the images are 80x60 but camera_info says 160x120"),
    "colour as yuv422": (lambda i: {"rgb_encoding": "yuv422"}, "encoding must be rgb8 or bgr8, got 'yuv422'"),
    "millimetres sent as 32FC1": (lambda i: {"depth": np.full((HEIGHT, WIDTH), 1000 * SURFACE_M, np.float32)},
                                  "looks like millimetres sent as 32FC1"),
    "depth all -1": (lambda i: {"depth": np.full((HEIGHT, WIDTH), -1.0, np.float32)}, "every pixel is -1"),
    "depth all +inf": (lambda i: {"depth": np.full((HEIGHT, WIDTH), np.inf, np.float32)}, "every pixel is +inf"),
    "zero stamps": (lambda i: {"stamp_s": 0.0}, "stamp is zero"),
}


def test_bad_frames_and_camera_infos_change_no_map_and_the_next_good_frame_is_mapped(builder):
    builder.publish_trajectory(60)
    # A NaN focal length as the first camera_info: refused; an export says why it cannot map yet.
    builder.camera_info((math.nan, 120.0, 80.0, 60.0))
    assert "focal length fx is nan" in builder.log_after_last("rejected a camera_info")
    builder.frame(0)
    answer = builder.export("point_cloud", str(builder.tmp_path / "early.ply"))
    assert not answer.success and "no valid camera_info" in answer.message, answer.message
    builder.camera_info()
    points = builder.cloud(1)
    assert np.allclose(points[:, 2], SURFACE_M, atol=0.02)
    good, i = 1, 1
    # Broken camera_info after a valid one: refused, the valid one stays.
    for intrinsics, width, height, reason in (((120.0, 120.0, -3.0, 60.0), WIDTH, HEIGHT, "principal point cx is -3.0"),
                                              (K, 0, 0, "image size is 0x0"),
                                              ((120.0, math.inf, 80.0, 60.0), WIDTH, HEIGHT, "fy is inf")):
        builder.camera_info(intrinsics, width, height)
        assert "keeping the previous one (160x120" in builder.log_after_last(reason)
        builder.frame(i)
        good, i = good + 1, i + 1
        builder.cloud(good)
        builder.camera_info()
        builder.log_after_last("is valid again")
    for what, (make, reason) in BAD_FRAMES.items():
        builder.frame(i, **make(i))
        line = builder.log_after_last(reason)
        assert "not mapping the frame" in line or "skipped a" in line, (what, line)
        builder.frame(i + 1)
        good, i = good + 1, i + 2
        builder.cloud(good)
        builder.assert_alive()
    # A repeated stamp with other content must not replace the frame that has it, nor an earlier one be taken.
    builder.frame(i - 1, depth=np.full((HEIGHT, WIDTH), 3.0, np.float32))
    assert "repeats the last frame's" in builder.log_after_last("not mapping the frame")
    builder.frame(2, depth=np.full((HEIGHT, WIDTH), 3.0, np.float32))
    assert "is before the last frame's" in builder.log_after_last("not mapping the frame")
    builder.frame(i)
    good, i = good + 1, i + 1
    points = builder.cloud(good)
    assert np.allclose(points[:, 2], SURFACE_M, atol=0.02), "a bad frame's depth is in the map"
    builder.assert_alive()


def test_broken_trajectories_and_export_requests_are_refused_and_the_maps_come_from_the_good_input(builder, tmp_path):
    builder.camera_info()
    builder.publish_trajectory(3)
    for i in range(3):
        builder.frame(i)
    builder.cloud(3)
    # A trajectory with a NaN pose or a zero quaternion: ignored, the previous one stays.
    for broken in ("nan", "zero quaternion"):
        builder.publish_trajectory(6, broken)
        assert "keeping the previous one (3 poses)" in builder.log_after_last("ignored a trajectory of 6 poses")
        builder.cloud(3)
    for i in range(3, 6):
        builder.frame(i)
    builder.cloud(3)                    # frames 3-5 have no pose yet
    builder.publish_trajectory(6)
    builder.cloud(6)
    # Requests the node cannot serve: each refused with its reason, the node answers the next one.
    unwritable = "/proc/cleanbot_map.ply" if os.geteuid() == 0 else "/cleanbot_no_such_dir/map.ply"
    for kind, path, reason in (("voxels", str(tmp_path / "x.ply"), "kind must be one of"),
                               ("point_cloud", "", "no path given"),
                               ("point_cloud", unwritable, "cannot write the point_cloud"),
                               ("octomap", str(tmp_path / "map.txt"), ".bt"),
                               ("occupancy_grid", str(tmp_path / "grid.png"), ".yaml"),
                               ("mesh", str(tmp_path), "cannot write the mesh")):   # a folder
        answer = builder.export(kind, path)
        assert not answer.success and reason in answer.message, (kind, path, answer.message)
        builder.assert_alive()
    # The good input still gives every map.
    answer = builder.export("occupancy_grid", str(tmp_path / "grid.yaml"))
    assert answer.success and "from 6 frames" in answer.message, answer.message
    builder.graph.wait_for(lambda: builder.grids, DEADLINE_S, "map/grid")
    grid = np.asarray(builder.grids[-1].data)
    assert grid.size and (grid == 0).any(), "the space in front of the camera is free"
    builder.assert_alive()
