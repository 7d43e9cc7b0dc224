"""Sources of recorded RGB-D data for replay: TUM ASCII folders, TUM ROS 1 bags, ROS 2 bags (sqlite3, mcap).

A folder yields decoded frames (the player turns them into messages with the intrinsics of config/tum_cameras.yaml);
a bag yields its messages as CDR bytes on their recorded topics, ROS 1 ones converted (rosbags).
"""
from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from cleanbot_tools.tum import TumFormatError, load_depth, load_rgb, read_tum_folder, ros1_typestore

TUM_TOPICS = ("/camera/rgb/image_color", "/camera/depth/image", "/camera/rgb/camera_info", "/camera/depth/camera_info",
              "/tf", "/pose")


class ReplayError(ValueError):
    pass


@dataclass(frozen=True)
class FolderFrame:
    rgb_stamp_s: float
    depth_stamp_s: float
    rgb: np.ndarray
    depth_m: np.ndarray


@dataclass(frozen=True)
class BagMessage:
    topic: str
    msgtype: str        # ROS 2 name, e.g. sensor_msgs/msg/Image
    stamp_s: float      # receive time recorded in the bag
    cdr: bytes


def camera_for_folder(folder: Path, cameras: dict, name: str = "") -> dict:
    """The intrinsics entry of config/tum_cameras.yaml: by name, else from 'freiburgN' in the folder's name."""
    if not name:
        name = next((key for key in cameras if key in folder.name), "")
    if name not in cameras:
        raise ReplayError(f"no camera intrinsics for '{folder.name}': give one of {', '.join(cameras)}")
    return cameras[name]


def folder_frames(folder: str | Path, max_frames: int = 0) -> Iterator[FolderFrame]:
    try:
        frames = read_tum_folder(folder)
    except (TumFormatError, OSError) as exc:
        raise ReplayError(str(exc)) from None
    for frame in frames[:max_frames or None]:
        yield FolderFrame(frame.stamp_s, frame.depth_stamp_s, load_rgb(frame.rgb_path), load_depth(frame.depth_path))


def _open_bag(path: Path):
    """(opened rosbags reader, is ROS 1); ReplayError for unreadable bags."""
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_typestore

    is_ros1 = path.is_file() and path.suffix == ".bag"
    try:
        reader = AnyReader([path], default_typestore=ros1_typestore() if is_ros1 else get_typestore(Stores.ROS2_JAZZY))
        reader.open()
    except Exception as exc:   # rosbags raises its own errors for truncated or foreign files
        raise ReplayError(f"cannot read bag '{path}': {exc}") from None
    return reader, is_ros1


def _ros2_type(msgtype: str) -> str:
    # tf/tfMessage of ROS 1 has the layout of tf2_msgs/TFMessage.
    return "tf2_msgs/msg/TFMessage" if msgtype == "tf/msg/tfMessage" else msgtype


def bag_topic_types(path: str | Path, topics=TUM_TOPICS) -> dict[str, str]:
    """{topic: ROS 2 message type} of the wanted topics in a bag, read from its index (no message is read), so
    a player can create every publisher before the replay starts."""
    reader, _ = _open_bag(Path(path))
    try:
        return {c.topic: _ros2_type(c.msgtype) for c in reader.connections if c.topic in topics}
    finally:
        reader.close()


def bag_messages(path: str | Path, topics=TUM_TOPICS) -> Iterator[BagMessage]:
    """Every message of the wanted topics as ROS 2 CDR, in recorded order; ReplayError for unreadable bags."""
    from rosbags.typesys import Stores, get_typestore

    path = Path(path)
    ros2_store = get_typestore(Stores.ROS2_JAZZY)
    reader, is_ros1 = _open_bag(path)
    try:
        connections = [c for c in reader.connections if c.topic in topics]
        if not connections:
            raise ReplayError(f"bag '{path}' has none of the topics {', '.join(topics)}")
        try:
            for connection, timestamp, raw in reader.messages(connections):
                msgtype = _ros2_type(connection.msgtype)
                # ROS 1 bytes become ROS 2 CDR directly (the Header loses its seq).
                cdr = bytes(ros2_store.ros1_to_cdr(raw, msgtype)) if is_ros1 else bytes(raw)
                yield BagMessage(connection.topic, msgtype, timestamp * 1e-9, cdr)
        except ReplayError:
            raise
        except Exception as exc:
            raise ReplayError(f"bag '{path}' is damaged or truncated: {exc}") from None
    finally:
        reader.close()

