"""Bad input to the SLAM nodes over topics (issue 4): the real rgbd_frontend executable gets frames before any
camera_info, empty depth (all zero, all NaN), colour and depth of different sizes and wrong encodings; each gives a
clear logged error or an identity edge, the node stays up, and the next good frame of the real TUM data is still
processed. bag_player gets a TUM folder with a malformed line and stops with an error naming file and line.
Issue 13 item 5: frames waiting for the first camera_info at start-up is normal (one info line), an error only
when it lasts camera_info_timeout_s. test_rgbd_frontend_hostile.py has the rest of issue 13's bad input."""
from __future__ import annotations

import numpy as np
import pytest
from sensor_msgs.msg import Image

from cleanbot_msgs.msg import PoseGraphEdge, PoseGraphUpdate
from cleanbot_slam.nodes.qos import POSE_GRAPH_QOS
from cleanbot_tools.images import camera_info_msg, image_to_msg
from cleanbot_tools.stamps import s_to_stamp
from cleanbot_tools.testing import wait_for
from cleanbot_tools.tum import load_depth, load_rgb, read_tum_folder
from helpers import CONFIG, camera_publishers

FRAME_ID = "openni_rgb_optical_frame"
FR1 = (517.306408, 516.469215, 318.643040, 255.313989)   # fx fy cx cy of the Freiburg 1 Kinect
NODE_TIMEOUT_S = 30


class FrontendUnderTest:
    """The rgbd_frontend process, with publishers of its three inputs and a record of its updates."""

    def __init__(self, ros_graph, frames, params: dict | None = None):
        self.graph, self.frames = ros_graph, frames
        self.process = ros_graph.start_node("cleanbot_slam", "rgbd_frontend", params_file=CONFIG / "rgbd_frontend.yaml",
                                            params=params)
        node = ros_graph.context.node("bad_input_probe")
        self.updates: list[PoseGraphUpdate] = []
        node.create_subscription(PoseGraphUpdate, "pose_graph/updates", self.updates.append, POSE_GRAPH_QOS)
        self.rgb, self.depth, self.info = camera_publishers(ros_graph, node, self.process, NODE_TIMEOUT_S)

    def send_camera_info(self, intrinsics=FR1) -> None:
        fx, fy, cx, cy = intrinsics
        self.info.publish(camera_info_msg(640, 480, fx, fy, cx, cy, s_to_stamp(self.frames[0].stamp_s), FRAME_ID))

    def send(self, k: int, rgb_msg: Image | None = None, depth_msg: Image | None = None) -> None:
        """Real frame k of the TUM folder, with its colour or depth image replaced where one is given."""
        frame = self.frames[k]
        if rgb_msg is None:
            rgb_msg = image_to_msg(load_rgb(frame.rgb_path), "rgb8", s_to_stamp(frame.stamp_s), FRAME_ID)
        if depth_msg is None:
            depth_msg = image_to_msg(load_depth(frame.depth_path), "32FC1", s_to_stamp(frame.depth_stamp_s), FRAME_ID)
        rgb_msg.header.stamp, depth_msg.header.stamp = s_to_stamp(frame.stamp_s), s_to_stamp(frame.depth_stamp_s)
        self.depth.publish(depth_msg)
        self.rgb.publish(rgb_msg)

    def wait_for_updates(self, count: int) -> None:
        self.graph.wait_for(lambda: len(self.updates) >= count, NODE_TIMEOUT_S, f"{count} pose-graph updates")

    def wait_for_log(self, text: str) -> str:
        """The first log line with `text`, once the node has printed it (failing if the node died meanwhile)."""
        self.graph.wait_for(lambda: text in self.process.output(), NODE_TIMEOUT_S, f"'{text}' in the frontend's log")
        return next(line for line in self.process.output().splitlines() if text in line)

    def assert_alive_without_traceback(self) -> None:
        assert self.process.is_running(), self.process.output()
        assert "Traceback" not in self.process.output(), self.process.output()


@pytest.fixture(scope="module")
def tum_frames(shared_data_dir):
    return read_tum_folder(shared_data_dir / "tum" / "rgbd_dataset_freiburg1_xyz_first100")[:6]


@pytest.fixture
def frontend(ros_graph, tum_frames):
    return FrontendUnderTest(ros_graph, tum_frames)


def _image(encoding: str, array: np.ndarray, step_bytes: int | None = None) -> Image:
    """An Image with any encoding name (image_to_msg refuses unknown ones, which is what is under test here)."""
    array = np.ascontiguousarray(array)
    msg = Image(height=array.shape[0], width=array.shape[1], encoding=encoding, is_bigendian=0,
                step=step_bytes or array.shape[1] * (array.shape[2] if array.ndim == 3 else 1) * array.itemsize)
    msg.data = array.tobytes()
    msg.header.frame_id = FRAME_ID
    return msg


def _cut_in_half(msg: Image) -> Image:
    msg.data = bytes(msg.data)[: len(msg.data) // 2]
    return msg


def _edge_kinds(update: PoseGraphUpdate) -> list[int]:
    return [edge.kind for edge in update.edges]


def test_a_normal_start_where_the_first_frames_wait_for_camera_info_logs_no_error(frontend):
    # As the simulator and a bag start: the first images come just before their camera_info.
    frontend.send(0)
    frontend.send(1)
    line = frontend.wait_for_log("no camera_info received yet")
    assert "camera/rgb/camera_info" in line and "[INFO]" in line and "normal at start-up" in line, line
    frontend.send_camera_info()
    assert "2 frames waited for it" in frontend.wait_for_log("frontend ready")
    frontend.wait_for_updates(2)
    frontend.send(2)
    frontend.wait_for_updates(3)
    assert [u.nodes[0].id for u in frontend.updates] == [0, 1, 2]
    assert PoseGraphEdge.KIND_VISUAL in _edge_kinds(frontend.updates[2])
    assert frontend.process.output().count("no camera_info received yet") == 1   # one line, not one per frame
    assert "[ERROR]" not in frontend.process.output(), frontend.process.output()
    frontend.assert_alive_without_traceback()


def test_frames_waiting_longer_than_the_timeout_for_a_valid_camera_info_are_an_error_until_one_comes(
    ros_graph, tum_frames
):
    frontend = FrontendUnderTest(ros_graph, tum_frames, params={"camera_info_timeout_s": 1.0})
    frontend.send(0)
    frontend.wait_for_log("no camera_info received yet")
    # A camera_info without intrinsics is refused with its reason, and frames keep waiting.
    frontend.send_camera_info((0.0, 0.0, 0.0, 0.0))
    line = frontend.wait_for_log("rejected a camera_info")
    assert "focal length fx is zero" in line and "frames wait for a valid one" in line, line
    line = frontend.wait_for_log("no valid camera_info on")
    assert "[ERROR]" in line and "camera/rgb/camera_info" in line and "rejected" in line, line
    frontend.send(1)
    frontend.assert_alive_without_traceback()
    assert frontend.updates == []
    frontend.send_camera_info()
    frontend.wait_for_log("camera_info on /camera/rgb/camera_info is valid again")
    frontend.wait_for_log("frontend ready")
    # The frames that waited (up to 30 of each) are processed in order once the intrinsics arrive.
    frontend.wait_for_updates(2)
    frontend.send(2)
    frontend.wait_for_updates(3)
    assert [u.nodes[0].id for u in frontend.updates] == [0, 1, 2]
    assert PoseGraphEdge.KIND_VISUAL in _edge_kinds(frontend.updates[2])
    output = frontend.process.output()
    assert output.count("no valid camera_info on") == 1 and output.count("rejected a camera_info") == 1, output
    frontend.assert_alive_without_traceback()


EMPTY_DEPTH = {"32FC1 all zero": (np.zeros((480, 640), np.float32), "32FC1"),
               "32FC1 all NaN": (np.full((480, 640), np.nan, np.float32), "32FC1"),
               "16UC1 all zero": (np.zeros((480, 640), np.uint16), "16UC1")}   # REP-118 millimetres


@pytest.mark.parametrize("empty_depth", list(EMPTY_DEPTH))
def test_a_frame_with_empty_depth_gets_an_identity_edge_and_the_next_good_frame_matches(frontend, empty_depth):
    frontend.send_camera_info()
    frontend.send(0)
    frontend.wait_for_updates(1)
    frontend.send(1, depth_msg=image_to_msg(*EMPTY_DEPTH[empty_depth], s_to_stamp(0.0), FRAME_ID))
    frontend.wait_for_updates(2)
    empty = frontend.updates[1]
    assert empty.nodes[0].id == 1
    assert _edge_kinds(empty) == [PoseGraphEdge.KIND_IDENTITY]
    assert (empty.edges[0].from_id, empty.edges[0].to_id) == (0, 1)
    frontend.send(2)
    frontend.wait_for_updates(3)
    # Frame 2 still matches frame 0 visually: the empty frame broke nothing.
    visual = [e for e in frontend.updates[2].edges if e.kind == PoseGraphEdge.KIND_VISUAL]
    assert any(e.from_id == 0 for e in visual), [(e.from_id, e.kind) for e in frontend.updates[2].edges]
    frontend.assert_alive_without_traceback()


def test_colour_and_depth_of_different_sizes_are_a_clear_error_and_the_next_frame_goes_through(frontend, tum_frames):
    frontend.send_camera_info()
    frontend.send(0)
    frontend.wait_for_updates(1)
    half_depth = load_depth(tum_frames[1].depth_path)[::2, ::2]
    frontend.send(1, depth_msg=image_to_msg(half_depth, "32FC1", s_to_stamp(0.0), FRAME_ID))
    line = frontend.wait_for_log("differ in size")
    assert "ERROR" in line and "640x480" in line and "320x240" in line, line
    frontend.send(2)
    frontend.wait_for_updates(2)
    assert [u.nodes[0].id for u in frontend.updates] == [0, 1]   # the bad frame got no vertex
    assert PoseGraphEdge.KIND_VISUAL in _edge_kinds(frontend.updates[1])
    frontend.assert_alive_without_traceback()


# Each wrong input, and what its error line must name.
WRONG_ENCODINGS = {
    "colour mono8": (
        lambda f: {"rgb_msg": _image("mono8", load_rgb(f.rgb_path)[:, :, 1])},
        ["colour image", "mono8", "rgb8", "bgr8"],
    ),
    "colour yuv422": (
        lambda f: {"rgb_msg": _image("yuv422", np.zeros((480, 640, 2), np.uint8))},
        ["colour image", "yuv422"],
    ),
    "depth as mono8": (
        lambda f: {"depth_msg": _image("mono8", np.zeros((480, 640), np.uint8))},
        ["depth image", "mono8", "32FC1", "16UC1"],
    ),
    "depth 8UC1": (lambda f: {"depth_msg": _image("8UC1", np.zeros((480, 640), np.uint8))}, ["depth image", "8UC1"]),
    "colour rgb8 with half its bytes": (
        lambda f: {"rgb_msg": _cut_in_half(_image("rgb8", load_rgb(f.rgb_path)))},
        ["colour image", "rgb8", "640x480"],
    ),
}


@pytest.mark.parametrize("case", list(WRONG_ENCODINGS))
def test_a_wrong_encoding_is_a_clear_error_and_the_next_frame_goes_through(frontend, tum_frames, case):
    make_input, named = WRONG_ENCODINGS[case]
    frontend.send_camera_info()
    frontend.send(0)
    frontend.wait_for_updates(1)
    frontend.send(1, **make_input(tum_frames[1]))
    line = frontend.wait_for_log("skipped the frame")
    assert "ERROR" in line and all(word in line for word in named), line
    frontend.send(2)
    frontend.wait_for_updates(2)
    assert [u.nodes[0].id for u in frontend.updates] == [0, 1]
    frontend.assert_alive_without_traceback()


@pytest.mark.parametrize("list_file", ["rgb.txt", "depth.txt"])
def test_bag_player_stops_on_a_malformed_tum_folder_naming_file_and_line(
    ros_graph, shared_data_dir, tmp_path, list_file
):
    real = shared_data_dir / "tum" / "rgbd_dataset_freiburg1_xyz_first100"
    folder = tmp_path / "rgbd_dataset_freiburg1_xyz_malformed"
    folder.mkdir()
    for name in ("rgb", "depth"):
        (folder / name).symlink_to(real / name)
    for name in ("rgb.txt", "depth.txt"):
        lines = (real / name).read_text().splitlines()
        if name == list_file:
            lines[6] = lines[6].split()[0] + "x " + lines[6].split()[1]   # line 7: a timestamp that is no number
        (folder / name).write_text("\n".join(lines) + "\n")
    player = ros_graph.start_node("cleanbot_slam", "bag_player", params_file=CONFIG / "bag_player.yaml",
                                  params={"source": str(folder), "wait_for_subscribers": 0})
    wait_for(lambda: not player.is_running(), NODE_TIMEOUT_S, "the player to stop", player.output)
    assert player.process.returncode != 0, player.output()
    assert "Traceback" not in player.output(), player.output()
    assert f"{folder / list_file} line 7: expected 'timestamp filename'" in player.output(), player.output()
