"""rgbd_frontend against hostile input over topics (issue 13, items 11 and 14): the real executable gets broken
camera_info (NaN, inf, non-positive principal point, zero size, principal point outside the image), empty and
degenerate images (0x0, 1x1, 640x0), images of another size than camera_info's, depth that holds no valid pixel
(all -1, all +inf), millimetres sent as 32FC1, and repeated, earlier and zero stamps. After each it must still be
running and answer the next good frame of the real TUM data correctly: the next vertex id (a rejected frame
takes none) with a visual edge to the last good frame. A correct camera_info after a broken first one makes the
frontend work; one with other intrinsics replaces the one before."""
from __future__ import annotations

import math

import numpy as np
import pytest

from cleanbot_msgs.msg import PoseGraphEdge, PoseGraphUpdate
from cleanbot_slam.nodes.qos import POSE_GRAPH_QOS
from cleanbot_tools.images import camera_info_msg, image_to_msg
from cleanbot_tools.stamps import s_to_stamp
from cleanbot_tools.tum import load_depth, load_rgb, read_tum_folder
from helpers import CONFIG, camera_publishers, next_log_line

FRAME_ID = "openni_rgb_optical_frame"
FR1 = (517.306408, 516.469215, 318.643040, 255.313989)   # fx fy cx cy of the Freiburg 1 Kinect
DEADLINE_S = 30


class Frontend:
    """The rgbd_frontend process, publishers of its inputs (reliable, as bag_player's; the simulator's best-effort
    camera is test_live_slam.py's) and a record of its updates."""

    def __init__(self, ros_graph, frames):
        self.graph, self.frames = ros_graph, frames
        # Three candidates and no random ones keep each frame's work small on a loaded machine.
        self.process = ros_graph.start_node("cleanbot_slam", "rgbd_frontend", params_file=CONFIG / "rgbd_frontend.yaml",
                                            params={"candidates_random": 0, "candidates_geodesic": 0,
                                                    "candidates_predecessors": 3, "use_odometry": False})
        node = ros_graph.context.node("hostile_frontend_probe")
        self.updates: list[PoseGraphUpdate] = []
        node.create_subscription(PoseGraphUpdate, "pose_graph/updates", self.updates.append, POSE_GRAPH_QOS)
        self.rgb, self.depth, self.info = camera_publishers(ros_graph, node, self.process, DEADLINE_S)
        self._log_seen = 0

    def camera_info(self, intrinsics=FR1, width: int = 640, height: int = 480) -> None:
        fx, fy, cx, cy = intrinsics
        msg = camera_info_msg(width, height, 1.0, 1.0, 1.0, 1.0, s_to_stamp(self.frames[0].stamp_s), FRAME_ID)
        msg.k = [float(fx), 0.0, float(cx), 0.0, float(fy), float(cy), 0.0, 0.0, 1.0]
        self.info.publish(msg)

    def frame(self, k: int, rgb: np.ndarray | None = None, depth: np.ndarray | None = None,
              stamps: tuple[float, float] | None = None, depth_encoding: str = "32FC1") -> None:
        """TUM frame k, with its colour or depth array or its stamps replaced where given."""
        f = self.frames[k]
        rgb = load_rgb(f.rgb_path) if rgb is None else rgb
        depth = load_depth(f.depth_path) if depth is None else depth
        rgb_stamp, depth_stamp = stamps if stamps is not None else (f.stamp_s, f.depth_stamp_s)
        self.depth.publish(image_to_msg(depth, depth_encoding, s_to_stamp(depth_stamp), FRAME_ID))
        self.rgb.publish(image_to_msg(rgb, "rgb8", s_to_stamp(rgb_stamp), FRAME_ID))

    def stamps_of(self, k: int) -> tuple[float, float]:
        return self.frames[k].stamp_s, self.frames[k].depth_stamp_s

    def log_after_last(self, text: str) -> str:
        """The first line with `text` printed since the last call (waiting for it, failing if the node died)."""
        line, self._log_seen = next_log_line(self.graph, self.process, self._log_seen, text, DEADLINE_S,
                                             "the frontend's log")
        return line

    def expect_update(self, vertex: int, visual_from: int | None) -> PoseGraphUpdate:
        """The update of vertex `vertex` (the next one: nothing came in between), with a visual edge from
        `visual_from` of many inliers (None: only an identity edge; the first vertex has none)."""
        self.graph.wait_for(lambda: len(self.updates) > vertex, DEADLINE_S, f"the update of vertex {vertex}")
        assert [u.nodes[0].id for u in self.updates] == list(range(vertex + 1))
        update = self.updates[vertex]
        kinds = {(e.from_id, e.kind): e for e in update.edges}
        if vertex == 0:
            assert update.edges == []
        elif visual_from is None:
            assert [e.kind for e in update.edges] == [PoseGraphEdge.KIND_IDENTITY], kinds.keys()
        else:
            edge = kinds.get((visual_from, PoseGraphEdge.KIND_VISUAL))
            assert edge is not None and edge.inlier_count > 50, [(e.from_id, e.kind, e.inlier_count)
                                                                 for e in update.edges]
        return update

    def assert_alive(self) -> None:
        assert self.process.is_running(), self.process.output()
        assert "Traceback" not in self.process.output(), self.process.output()
        assert "unexpected error" not in self.process.output(), self.process.output()


@pytest.fixture(scope="module")
def tum_frames(shared_data_dir):
    return read_tum_folder(shared_data_dir / "tum" / "rgbd_dataset_freiburg1_xyz_first100")[:40]


@pytest.fixture
def frontend(ros_graph, tum_frames):
    return Frontend(ros_graph, tum_frames)


NAN, INF = math.nan, math.inf
fx, fy, cx, cy = FR1
# Each broken camera_info (intrinsics, width, height) and what its warning must say.
BROKEN_CAMERA_INFOS = [
    ("fy infinite", (fx, INF, cx, cy), 640, 480, "focal length fy is inf"),
    ("negative principal point", (fx, fy, -5.0, cy), 640, 480, "principal point cx is -5.0"),
    ("NaN principal point", (fx, fy, cx, NAN), 640, 480, "principal point cy is nan"),
    ("zero principal point", (fx, fy, 0.0, cy), 640, 480, "principal point cx is 0.0"),
    ("zero size", FR1, 0, 0, "image size is 0x0"),
    ("principal point outside the image", (fx, fy, 700.0, cy), 640, 480, "lies outside the 640x480 image"),
    ("negative focal length", (-fx, fy, cx, cy), 640, 480, "focal length fx is -517"),
]


def test_broken_camera_infos_are_refused_and_a_correct_one_later_makes_and_keeps_the_frontend_working(frontend):
    # A NaN focal length as the very first camera_info: refused, the frames wait (issue 13: it used to be kept
    # forever, every frame then took about 10 s and failed).
    frontend.camera_info((NAN, fy, cx, cy))
    frontend.frame(0)
    line = frontend.log_after_last("rejected a camera_info")
    assert "[WARN]" in line and "focal length fx is nan" in line and "frames wait for a valid one" in line, line
    frontend.camera_info()
    frontend.log_after_last("frontend ready")
    frontend.expect_update(0, None)
    vertex, last_good = 0, 0
    for k, (what, intrinsics, width, height, reason) in enumerate(BROKEN_CAMERA_INFOS, start=1):
        frontend.camera_info(intrinsics, width, height)
        line = frontend.log_after_last("rejected a camera_info")
        assert reason in line and "keeping the previous one (640x480, fx=517.3" in line, (what, line)
        frontend.frame(2 * k)
        vertex += 1
        frontend.expect_update(vertex, last_good)
        last_good = vertex
        frontend.camera_info()   # the sensor's correct one comes again: an episode ends, the next one is reported
        frontend.log_after_last("is valid again")
        frontend.assert_alive()
    # A valid camera_info with other intrinsics replaces the one before, and back.
    frontend.camera_info((fx, fy, cx + 1.5, cy))
    assert "cx=320.1" in frontend.log_after_last("camera_info changed")
    frontend.frame(30)
    frontend.expect_update(vertex + 1, last_good)
    frontend.camera_info()
    assert "cx=318.6" in frontend.log_after_last("camera_info changed")
    frontend.frame(32)
    frontend.expect_update(vertex + 2, vertex + 1)
    frontend.assert_alive()


def _zeros(height: int, width: int):
    return {"rgb": np.zeros((height, width, 3), np.uint8), "depth": np.zeros((height, width), np.float32)}


def _tum_depth(frames, k: int) -> np.ndarray:
    return load_depth(frames[k].depth_path)


# Each bad frame: how to make it from TUM frame k (keyword arguments of Frontend.frame), whether it is rejected
# (no vertex) or taken with an identity edge, and what its log line must say.
BAD_FRAMES = {
    "0x0 images": (lambda f, k: _zeros(0, 0), True, "0x0"),
    "1x1 images": (lambda f, k: _zeros(1, 1), True, "1x1"),
    "640x0 images": (lambda f, k: _zeros(0, 640), True, "640x0"),
    "colour and depth of different sizes": (
        lambda f, k: {"depth": _tum_depth(f, k)[::2, ::2]}, True, "colour 640x480 and depth 320x240 images differ"),
    "images of another size than camera_info's": (
        lambda f, k: {"rgb": load_rgb(f[k].rgb_path)[::2, ::2].copy(), "depth": _tum_depth(f, k)[::2, ::2]}, True,
        "the images are 320x240 but camera_info says 640x480"),
    "millimetres sent as 32FC1": (
        lambda f, k: {"depth": _tum_depth(f, k) * 1000.0}, True, "looks like millimetres sent as 32FC1"),
    "16UC1 depth beyond any camera's range": (
        lambda f, k: {"depth": np.full((480, 640), 60000, np.uint16), "depth_encoding": "16UC1"}, True,
        "median valid depth 60.0 m is beyond"),
    "depth all -1": (lambda f, k: {"depth": np.full((480, 640), -1.0, np.float32)}, False, "every pixel is -1"),
    "depth all +inf": (lambda f, k: {"depth": np.full((480, 640), np.inf, np.float32)}, False, "every pixel is +inf"),
    "zero stamps": (lambda f, k: {"stamps": (0.0, 0.0)}, True, "stamp is zero"),
}


def test_bad_frames_are_reported_once_each_and_the_next_good_frame_is_answered_correctly(frontend, tum_frames):
    frontend.camera_info()
    frontend.frame(0)
    frontend.expect_update(0, None)
    vertex, last_good, k = 0, 0, 1
    for what, (make, rejected, reason) in BAD_FRAMES.items():
        frontend.frame(k, **make(tum_frames, k))
        line = frontend.log_after_last(reason)
        assert ("[ERROR]" if rejected else "[WARN]") in line, (what, line)
        if not rejected:
            vertex += 1
            frontend.expect_update(vertex, None)   # no 3D point: tied to the previous frame by an identity edge
        frontend.frame(k + 1)
        vertex += 1
        frontend.expect_update(vertex, last_good)
        last_good = vertex
        frontend.log_after_last("again")   # the episode ends: "frames go through again", "depth is valid again"
        frontend.assert_alive()
        k += 2
    # Repeated and earlier stamps: the last good frame once more, then an older one.
    frontend.frame(k - 1)
    assert "repeats the last frame's" in frontend.log_after_last("skipped the frame")
    frontend.frame(3)
    assert "is before the last frame's" in frontend.log_after_last("skipped the frame")
    frontend.frame(k)
    vertex += 1
    frontend.expect_update(vertex, last_good)
    last_good = vertex
    assert "after 2 rejected" in frontend.log_after_last("frames go through again")
    # A second bad frame of one kind in a row is counted, not logged again.
    millimetres = BAD_FRAMES["millimetres sent as 32FC1"][0]
    frontend.frame(k + 1, **millimetres(tum_frames, k + 1))
    frontend.frame(k + 2, **millimetres(tum_frames, k + 2))
    frontend.frame(k + 3)
    vertex += 1
    frontend.expect_update(vertex, last_good)
    assert "after 2 rejected" in frontend.log_after_last("frames go through again")
    assert frontend.process.output().count("looks like millimetres") == 2   # once per episode, two episodes
    frontend.assert_alive()
