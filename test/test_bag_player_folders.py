"""bag_player on TUM folders as they are published (issue 13 items 8 and 10): a folder with only associate.txt is
replayed like one with rgb.txt and depth.txt, and each camera's depth scale from config/tum_cameras.yaml turns the
depth PNGs into metres (5208 for freiburg2, TUM's documented 5000 for the others)."""
from __future__ import annotations

import threading

import numpy as np
import pytest
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import CameraInfo, Image

from cleanbot_tools.images import msg_to_image
from cleanbot_tools.stamps import stamp_to_s
from cleanbot_tools.testing import wait_for
from cleanbot_tools.tum import load_depth, read_tum_folder
from helpers import CONFIG

FRAMES = 12


def _folder(real, target, lists: bool):
    """The first FRAMES real frames, with rgb.txt and depth.txt or with associate.txt only."""
    target.mkdir()
    for name in ("rgb", "depth"):
        (target / name).symlink_to(real / name)
    frames = read_tum_folder(real)[:FRAMES]
    if lists:
        (target / "rgb.txt").write_text("".join(f"{f.stamp_s:.6f} rgb/{f.rgb_path.name}\n" for f in frames))
        (target / "depth.txt").write_text("".join(f"{f.depth_stamp_s:.6f} depth/{f.depth_path.name}\n" for f in frames))
    else:
        (target / "associate.txt").write_text("".join(
            f"{f.stamp_s:.6f} rgb/{f.rgb_path.name} {f.depth_stamp_s:.6f} depth/{f.depth_path.name}\n" for f in frames))
    return frames


def _replay(ros_graph, folder) -> tuple[list[Image], object]:
    node = ros_graph.context.node("folder_probe")
    reliable = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
    depth: list[Image] = []
    lock = threading.Lock()

    def on_depth(msg):
        with lock:
            depth.append(msg)

    node.create_subscription(Image, "/camera/depth/image", on_depth, reliable)
    # The player starts once colour, depth and camera_info have a subscriber each (wait_for_subscribers: 1).
    node.create_subscription(Image, "/camera/rgb/image_color", lambda msg: None, reliable)
    node.create_subscription(CameraInfo, "/camera/rgb/camera_info", lambda msg: None, reliable)
    player = ros_graph.start_node("cleanbot_slam", "bag_player", params_file=CONFIG / "bag_player.yaml",
                                  params={"source": str(folder), "rate": 5.0})
    ros_graph.wait_for(lambda: not player.is_running(), 60, "the replay to finish")
    output = player.output()
    assert player.process.returncode == 0 and "Traceback" not in output, output
    assert f"replay finished: {FRAMES} colour frames" in output, output
    wait_for(lambda: len(depth) == FRAMES, 10, f"{FRAMES} depth images", lambda: f"{len(depth)} arrived")
    return depth, output


def test_a_folder_with_only_associate_txt_is_replayed_whole(ros_graph, shared_data_dir, tmp_path):
    real = shared_data_dir / "tum" / "rgbd_dataset_freiburg1_xyz_first100"
    frames = _folder(real, tmp_path / "rgbd_dataset_freiburg1_xyz_associated", lists=False)
    depth, _ = _replay(ros_graph, tmp_path / "rgbd_dataset_freiburg1_xyz_associated")
    assert [round(stamp_to_s(m.header.stamp), 6) for m in depth] == [round(f.depth_stamp_s, 6) for f in frames]


@pytest.mark.parametrize("camera, scale", [("freiburg1", 5000.0), ("freiburg2", 5208.0)])
def test_depth_pngs_are_read_with_the_camera_s_depth_scale(ros_graph, shared_data_dir, tmp_path, camera, scale):
    real = shared_data_dir / "tum" / "rgbd_dataset_freiburg1_xyz_first100"
    folder = tmp_path / f"rgbd_dataset_{camera}_copy"
    frames = _folder(real, folder, lists=True)
    depth, _ = _replay(ros_graph, folder)
    np.testing.assert_array_equal(msg_to_image(depth[0]), load_depth(frames[0].depth_path, scale))
