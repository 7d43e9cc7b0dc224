"""Hostile input to the real bag_player executable (issue 13, "Done when", third bullet).

At run time, in lock-step on a TUM folder: damaged frames (a colour PNG that is no image, a missing depth PNG, an
8-bit depth PNG, a colour image of the wrong size) are skipped with an error line and the replay goes on with the
next good frame; pose-graph updates that acknowledge no replayed frame (no vertex, a vertex stamped far in the
future or the past, the same update twice) are ignored with a warning, and each good frame still waits for the
update of the one before. At start, sources and camera files it cannot use end the node with one line naming
the problem (status 2), never a traceback."""
from __future__ import annotations

import threading
import time

import cv2
import numpy as np
import pytest
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import CameraInfo, Image

from cleanbot_msgs.msg import PoseGraphNode, PoseGraphUpdate
from cleanbot_slam.nodes.qos import POSE_GRAPH_QOS
from cleanbot_tools.images import msg_to_image
from cleanbot_tools.stamps import s_to_stamp, stamp_to_s
from cleanbot_tools.testing import wait_for
from cleanbot_tools.tum import load_depth, load_rgb, read_tum_folder
from helpers import CONFIG

NODE_TIMEOUT_S = 30
IGNORED = "ignored a pose-graph update in lock-step"

# Frames of the folder built below: which ones are damaged, and what the skip's error line names.
DAMAGED = {
    2: ("rgb", "not a png at all", "not a readable image"),
    3: ("depth", None, "expected a 16-bit single-channel depth PNG"),          # listed, but the file is missing
    4: ("depth", "8-bit", "expected a 16-bit single-channel depth PNG"),
    5: ("rgb", "small", "colour image 320x240 is not the camera's 640x480"),
}
GOOD = [0, 1, 6, 7]


@pytest.fixture
def damaged_folder(shared_data_dir, tmp_path):
    """Eight real fr1/xyz frames as a TUM folder, four of them damaged (DAMAGED)."""
    real = shared_data_dir / "tum" / "rgbd_dataset_freiburg1_xyz_first100"
    frames = read_tum_folder(real)[:8]
    folder = tmp_path / "rgbd_dataset_freiburg1_xyz_damaged"
    (folder / "rgb").mkdir(parents=True)
    (folder / "depth").mkdir()
    for k, frame in enumerate(frames):
        for kind, source in (("rgb", frame.rgb_path), ("depth", frame.depth_path)):
            target = folder / kind / source.name
            damage = DAMAGED.get(k)
            if damage is None or damage[0] != kind:
                target.symlink_to(source)
            elif damage[1] == "not a png at all":
                target.write_bytes(b"\x89PNG this is not an image")
            elif damage[1] == "8-bit":
                cv2.imwrite(str(target), np.nan_to_num(load_depth(source) * 50).astype(np.uint8))
            elif damage[1] == "small":
                cv2.imwrite(str(target), cv2.imread(str(source))[::2, ::2])
    (folder / "rgb.txt").write_text("".join(f"{f.stamp_s:.6f} rgb/{f.rgb_path.name}\n" for f in frames))
    (folder / "depth.txt").write_text("".join(f"{f.depth_stamp_s:.6f} depth/{f.depth_path.name}\n" for f in frames))
    return folder, frames


def _ack(stamp_s: float | None) -> PoseGraphUpdate:
    """An update as the frontend sends it for a frame (its vertex stamped with the depth image's time)."""
    update = PoseGraphUpdate()
    if stamp_s is not None:
        vertex = PoseGraphNode(id=0)
        vertex.stamp = s_to_stamp(stamp_s)
        vertex.pose.orientation.w = 1.0
        update.nodes.append(vertex)
    return update


class FrontendStandIn:
    """Receives the replayed images and acknowledges frames the way rgbd_frontend does."""

    def __init__(self, ros_graph):
        self.graph = ros_graph
        node = ros_graph.context.node("frontend_stand_in")
        reliable = QoSProfile(depth=30, reliability=ReliabilityPolicy.RELIABLE)
        self.rgb: list[tuple[float, Image]] = []
        self.depth: dict[float, Image] = {}
        self._lock = threading.Lock()
        node.create_subscription(Image, "/camera/rgb/image_color", self._on_rgb, reliable)
        node.create_subscription(Image, "/camera/depth/image", self._on_depth, reliable)
        node.create_subscription(CameraInfo, "/camera/rgb/camera_info", lambda msg: None, reliable)
        self.publisher = node.create_publisher(PoseGraphUpdate, "pose_graph/updates", POSE_GRAPH_QOS)
        self.acked_at: list[float] = []

    def _on_rgb(self, msg: Image) -> None:
        with self._lock:
            self.rgb.append((time.monotonic(), msg))

    def _on_depth(self, msg: Image) -> None:
        with self._lock:
            self.depth[round(stamp_to_s(msg.header.stamp), 6)] = msg

    def ack(self, stamp_s: float | None) -> None:
        self.publisher.publish(_ack(stamp_s))


def test_damaged_frames_and_stray_updates_leave_the_lock_step_replay_correct(ros_graph, damaged_folder):
    folder, frames = damaged_folder
    player = ros_graph.start_node("cleanbot_slam", "bag_player", params_file=CONFIG / "bag_player.yaml",
                                  params={"source": str(folder), "lock_step": True, "camera": "freiburg1"})
    frontend = FrontendStandIn(ros_graph)
    ros_graph.wait_for(lambda: frontend.publisher.get_subscription_count() > 0, NODE_TIMEOUT_S,
                       "bag_player to subscribe to pose_graph/updates")

    def ignored() -> int:
        return player.output().count(IGNORED)

    def send_stray(update_stamp: float | None, reason: str) -> None:
        before = ignored()
        frontend.ack(update_stamp)
        ros_graph.wait_for(lambda: ignored() > before, NODE_TIMEOUT_S, f"the player to ignore {reason}")
        line = [line for line in player.output().splitlines() if IGNORED in line][before]
        assert "WARN" in line and reason in line, line

    # The stray updates of each kind, sent while the player waits for the acknowledgement of a good frame.
    strays = {0: [(None, "it has no vertex"), (frames[0].stamp_s + 1e6, "is not within 1 s of a replayed frame")],
              1: [(1.0, "is not within 1 s of a replayed frame")]}
    for position, k in enumerate(GOOD):
        ros_graph.wait_for(lambda n=position: len(frontend.rgb) > n, NODE_TIMEOUT_S, f"good frame {k}")
        received_s, rgb_msg = frontend.rgb[position]
        assert stamp_to_s(rgb_msg.header.stamp) == pytest.approx(frames[k].stamp_s, abs=1e-6)
        assert np.array_equal(msg_to_image(rgb_msg), load_rgb(frames[k].rgb_path))
        if position:
            # Released only by the acknowledgement of the frame before, never by a stray update.
            assert received_s > frontend.acked_at[position - 1]
        for stamp, reason in strays.get(position, []):
            send_stray(stamp, reason)
        frontend.acked_at.append(time.monotonic())
        frontend.ack(frames[k].depth_stamp_s)
        if position == 1:   # the same update again acknowledges nothing more
            send_stray(frames[k].depth_stamp_s, "came already")
    ros_graph.wait_for(lambda: not player.is_running(), NODE_TIMEOUT_S, "the replay to finish")
    output = player.output()
    assert player.process.returncode == 0, output
    assert "Traceback" not in output, output
    assert f"replay finished: {len(GOOD)} colour frames" in output and "4 unreadable frames skipped" in output, output
    assert len(frontend.rgb) == len(GOOD)
    for k, (_, _, named) in DAMAGED.items():
        line = next((line for line in output.splitlines() if f"skipped the frame at {frames[k].stamp_s:.6f}" in line),
                    "")
        assert "ERROR" in line and named in line, (k, named, output)
    # The depth of a good frame arrives in metres (TUM's 1/5000 for freiburg1), as the PNG says.
    depth = msg_to_image(frontend.depth[round(frames[GOOD[-1]].depth_stamp_s, 6)])
    np.testing.assert_array_equal(depth, load_depth(frames[GOOD[-1]].depth_path))
    kinds = len(DAMAGED) + sum(len(v) for v in strays.values()) + 1
    assert kinds >= 8


def _startup_case(case: str, tmp_path, real):
    """(parameters, what the error line must name) of a source or camera file the player cannot use."""
    folder = tmp_path / "rgbd_dataset_freiburg1_xyz_case"
    folder.mkdir()
    for name in ("rgb", "depth"):
        (folder / name).symlink_to(real / name)
    for name in ("rgb.txt", "depth.txt"):
        (folder / name).write_text((real / name).read_text())
    cameras = tmp_path / "cameras.yaml"
    params = {"source": str(folder), "wait_for_subscribers": 0}
    if case == "no such source":
        params["source"] = str(tmp_path / "nowhere")
        return params, "does not exist"
    if case == "a folder with no lists":
        for name in ("rgb.txt", "depth.txt"):
            (folder / name).unlink()
        return params, "rgb.txt is missing, and there is no associate.txt"
    if case == "a malformed associate.txt line":
        (folder / "depth.txt").unlink()
        (folder / "associate.txt").write_text("1305031102.175304 rgb/1305031102.175304.png 1305031102.160407\n")
        return params, "associate.txt line 1: expected 'rgb_stamp rgb_file depth_stamp depth_file'"
    if case == "random bytes named .bag":
        bag = tmp_path / "noise.bag"
        bag.write_bytes(np.random.default_rng(0).integers(0, 256, 4096, dtype=np.uint8).tobytes())
        params["source"] = str(bag)
        return params, "cannot read bag"
    if case == "a negative depth scale":
        cameras.write_text("freiburg1: {width: 640, height: 480, fx: 517.3, fy: 516.5, cx: 318.6, cy: 255.3, "
                           "depth_scale: -5000}\n")
        params["cameras_file"] = str(cameras)
        return params, "depth scale must be a positive number"
    if case == "a camera without fx":
        cameras.write_text("freiburg1: {width: 640, height: 480, fy: 516.5, cx: 318.6, cy: 255.3}\n")
        params["cameras_file"] = str(cameras)
        return params, "fx must be a positive finite number"
    if case == "a cameras file that is no YAML":
        cameras.write_text("freiburg1: {width: 640\n  - oops\n")
        params["cameras_file"] = str(cameras)
        return params, "invalid YAML"
    if case == "an unknown camera":
        params["camera"] = "freiburg9"
        return params, "no camera intrinsics"
    raise AssertionError(case)


STARTUP_CASES = ["no such source", "a folder with no lists", "a malformed associate.txt line",
                 "random bytes named .bag", "a negative depth scale", "a camera without fx",
                 "a cameras file that is no YAML", "an unknown camera"]


@pytest.mark.parametrize("case", STARTUP_CASES)
def test_a_source_or_camera_file_it_cannot_use_is_one_clear_line_at_start(ros_graph, shared_data_dir, tmp_path,
                                                                            case):
    params, named = _startup_case(case, tmp_path, shared_data_dir / "tum" / "rgbd_dataset_freiburg1_xyz_first100")
    player = ros_graph.start_node("cleanbot_slam", "bag_player", params_file=CONFIG / "bag_player.yaml",
                                  params=params)
    wait_for(lambda: not player.is_running(), NODE_TIMEOUT_S, "the player to stop", player.output)
    output = player.output()
    assert player.process.returncode == 2, output
    assert "Traceback" not in output, output
    assert named in output, output
