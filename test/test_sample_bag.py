"""The sample bag in bags/ reads back as a TUM-layout ROS 1 bag whose ground truth covers every frame."""
from pathlib import Path

import numpy as np
import pytest
from rosbags.highlevel import AnyReader

from cleanbot_sim.record import main as record_main
from cleanbot_tools.tum import read_tum_trajectory, ros1_typestore
from helpers import ROOT

SAMPLE = ROOT / "bags" / "sim_apartment"
EXPECTED = {
    "/camera/rgb/image_color": "sensor_msgs/msg/Image",
    "/camera/depth/image": "sensor_msgs/msg/Image",
    "/camera/rgb/camera_info": "sensor_msgs/msg/CameraInfo",
    "/camera/depth/camera_info": "sensor_msgs/msg/CameraInfo",
    "/tf": "tf/msg/tfMessage",
    "/pose": "nav_msgs/msg/Odometry",
}


def _read(bag: Path):
    with AnyReader([bag], default_typestore=ros1_typestore()) as reader:
        topics = {c.topic: (c.msgtype, c.msgcount) for c in reader.connections}
        frames = [
            reader.deserialize(raw, c.msgtype)
            for c, _, raw in reader.messages(
                [c for c in reader.connections if c.topic in ("/camera/rgb/image_color", "/camera/depth/image")]
            )
        ]
    return topics, frames


def _check_bag(bag: Path, groundtruth: Path, frames_expected: int, width: int, height: int):
    topics, frames = _read(bag)
    assert {t: m for t, (m, _) in topics.items()} == EXPECTED
    for topic in (
        "/camera/rgb/image_color",
        "/camera/depth/image",
        "/camera/rgb/camera_info",
        "/camera/depth/camera_info",
        "/tf",
    ):
        assert topics[topic][1] == frames_expected, topic
    assert topics["/pose"][1] >= frames_expected
    rgb = [f for f in frames if f.encoding == "rgb8"]
    depth = [f for f in frames if f.encoding == "32FC1"]
    assert len(rgb) == len(depth) == frames_expected
    assert all((f.width, f.height) == (width, height) for f in frames)
    values = np.frombuffer(depth[0].data, np.float32)
    assert np.isfinite(values).mean() > 0.5 and np.nanmax(values) < 10.0
    stamps, poses = read_tum_trajectory(groundtruth)
    frame_stamps = np.array([f.header.stamp.sec + f.header.stamp.nanosec * 1e-9 for f in rgb])
    assert stamps[0] - 1e-6 <= frame_stamps.min() and frame_stamps.max() <= stamps[-1] + 1e-6   # files keep 1 us
    nearest = np.abs(frame_stamps[:, None] - stamps[None]).min(axis=1)
    assert nearest.max() < 1e-3     # ground truth at every frame's stamp
    moved = np.linalg.norm(poses[-1, :3, 3] - poses[0, :3, 3])
    assert moved > 0.3


def test_the_shipped_sample_bag_has_the_tum_layout_and_full_ground_truth():
    bag = SAMPLE / "sim_apartment.bag"
    assert bag.stat().st_size < 5e6, "the sample bag should stay a few MB"
    _check_bag(bag, SAMPLE / "groundtruth.txt", 60, 640, 480)


def test_the_recorder_writes_a_new_bag(tmp_path, capsys):
    code = record_main(["--output", str(tmp_path), "--name", "small", "--frames", "6", "--width", "160",
                        "--height", "120", "--camera-rate", "5", "--speed", "0.5", "--waypoints", "3.0,1.0"])
    assert code == 0
    assert "wrote" in capsys.readouterr().out
    _check_bag(tmp_path / "small.bag", tmp_path / "groundtruth.txt", 6, 160, 120)


@pytest.mark.parametrize("args,message", [(["--scenario", "moon"], "unknown scenario 'moon'"),
                                          (["--frames", "0"], "must be positive")])
def test_the_recorder_rejects_bad_arguments_with_one_line(tmp_path, capsys, args, message):
    assert record_main(["--output", str(tmp_path), *args]) == 2
    assert message in capsys.readouterr().err
