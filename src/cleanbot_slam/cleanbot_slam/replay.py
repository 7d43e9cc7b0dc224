"""Sources of recorded RGB-D data for replay: TUM ASCII folders, TUM ROS 1 bags, ROS 2 bags (sqlite3, mcap).

A folder yields decoded frames (the player turns them into messages with the intrinsics of config/tum_cameras.yaml);
a bag yields its messages as CDR bytes on their recorded topics, ROS 1 ones converted (rosbags).
"""
from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from cleanbot_tools.tum import (
    TUM_DEPTH_SCALE,
    TumFormatError,
    check_depth_scale,
    load_depth,
    load_rgb,
    read_tum_folder,
    ros1_typestore,
)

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


def camera_for_folder(folder: Path, cameras, name: str = "") -> dict:
    """The entry of config/tum_cameras.yaml: by name, else from 'freiburgN' in the folder's name; ReplayError for
    an unknown name or an entry without valid intrinsics (positive finite width, height, fx, fy; finite cx, cy;
    five distortion coefficients; a positive depth_scale)."""
    if not isinstance(cameras, dict) or not cameras:
        raise ReplayError("the cameras file holds no camera entries (expected 'name: {width: .., fx: .., ...}')")
    if not name:
        name = next((key for key in cameras if key in folder.name), "")
    if name not in cameras:
        raise ReplayError(f"no camera intrinsics for '{folder.name}': give one of {', '.join(cameras)}")
    camera = cameras[name]
    if not isinstance(camera, dict):
        raise ReplayError(f"camera '{name}': expected a mapping of width, height, fx, fy, cx, cy, got {camera!r}")
    for key in ("width", "height"):
        if isinstance(camera.get(key), bool) or not isinstance(camera.get(key), int) or camera[key] <= 0:
            raise ReplayError(f"camera '{name}': {key} must be a positive whole number of pixels, "
                              f"got {camera.get(key)!r}")
    for key in ("fx", "fy", "cx", "cy"):
        value = camera.get(key)
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not np.isfinite(value) or (
                key in ("fx", "fy") and value <= 0):
            raise ReplayError(f"camera '{name}': {key} must be a {'positive ' if key[0] == 'f' else ''}finite number, "
                              f"got {value!r}")
    distortion = camera.get("distortion", [0.0] * 5)
    if not (isinstance(distortion, list) and len(distortion) == 5
            and all(isinstance(v, (int, float)) and np.isfinite(v) for v in distortion)):
        raise ReplayError(f"camera '{name}': distortion must be five finite numbers (k1 k2 p1 p2 k3), "
                          f"got {distortion!r}")
    camera_depth_scale(camera, name)
    return camera


def camera_depth_scale(camera: dict, name: str = "") -> float:
    """PNG depth units per metre of a camera entry ('depth_scale', default TUM's 5000); ReplayError if invalid."""
    try:
        return check_depth_scale(camera.get("depth_scale", TUM_DEPTH_SCALE))
    except TumFormatError as exc:
        raise ReplayError(f"camera '{name}': {exc}" if name else str(exc)) from None


def folder_frames(
    folder: str | Path, max_frames: int = 0, depth_scale: float = TUM_DEPTH_SCALE
) -> Iterator[FolderFrame]:
    """The folder's frames, decoded one at a time (depth PNGs in units of 1/depth_scale m)."""
    try:
        frames = read_tum_folder(folder)
    except (TumFormatError, OSError) as exc:
        raise ReplayError(str(exc)) from None
    for frame in frames[:max_frames or None]:
        try:
            rgb, depth = load_rgb(frame.rgb_path), load_depth(frame.depth_path, depth_scale)
        except TumFormatError as exc:
            raise ReplayError(str(exc)) from None
        yield FolderFrame(frame.stamp_s, frame.depth_stamp_s, rgb, depth)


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

