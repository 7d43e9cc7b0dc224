"""sensor_msgs/Image and CameraInfo <-> numpy (cv_bridge is not on PyPI): rgb8, bgr8, mono8, 32FC1, 16UC1."""
from __future__ import annotations

import numpy as np
from sensor_msgs.msg import CameraInfo, Image

_ENCODINGS = {"rgb8": (np.uint8, 3), "bgr8": (np.uint8, 3), "mono8": (np.uint8, 1),
              "32FC1": (np.float32, 1), "16UC1": (np.uint16, 1)}


def image_to_msg(array: np.ndarray, encoding: str, stamp, frame_id: str) -> Image:
    if encoding not in _ENCODINGS:
        raise ValueError(f"unsupported image encoding '{encoding}' (supported: {', '.join(_ENCODINGS)})")
    dtype, channels = _ENCODINGS[encoding]
    array = np.ascontiguousarray(array, dtype=dtype)
    if array.ndim != (3 if channels > 1 else 2) or (channels > 1 and array.shape[2] != channels):
        raise ValueError(
            f"a {encoding} image needs shape (H, W{f', {channels}' if channels > 1 else ''}), got {array.shape}"
        )
    msg = Image(height=array.shape[0], width=array.shape[1], encoding=encoding, is_bigendian=0)
    msg.step = array.shape[1] * channels * array.itemsize
    msg.data = array.tobytes()
    msg.header.stamp = stamp
    msg.header.frame_id = frame_id
    return msg


def msg_to_image(msg: Image) -> np.ndarray:
    """The image as an array (a copy); raises ValueError for unknown encodings or inconsistent sizes."""
    if msg.encoding not in _ENCODINGS:
        raise ValueError(f"unsupported image encoding '{msg.encoding}' (supported: {', '.join(_ENCODINGS)})")
    dtype, channels = _ENCODINGS[msg.encoding]
    itemsize = np.dtype(dtype).itemsize
    row = msg.width * channels * itemsize
    if msg.step < row or len(msg.data) < msg.step * msg.height:
        raise ValueError(f"{msg.encoding} image {msg.width}x{msg.height}: step {msg.step} and {len(msg.data)} bytes "
                         "do not hold it")
    rows = np.frombuffer(bytes(msg.data), dtype=np.uint8).reshape(msg.height, msg.step)[:, :row]
    order = ">" if msg.is_bigendian else "<"
    array = rows.copy().view(np.dtype(dtype).newbyteorder(order) if itemsize > 1 else dtype)
    array = array.astype(dtype, copy=False)
    return array.reshape(msg.height, msg.width, channels) if channels > 1 else array.reshape(msg.height, msg.width)


def camera_info_msg(
    width: int, height: int, fx: float, fy: float, cx: float, cy: float, stamp, frame_id: str
) -> CameraInfo:
    """Pinhole camera without distortion (the simulator's cameras render exactly this model)."""
    msg = CameraInfo(width=width, height=height, distortion_model="plumb_bob")
    msg.d = [0.0] * 5
    msg.k = [fx, 0.0, cx, 0.0, fy, cy, 0.0, 0.0, 1.0]
    msg.r = [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0]
    msg.p = [fx, 0.0, cx, 0.0, 0.0, fy, cy, 0.0, 0.0, 0.0, 1.0, 0.0]
    msg.header.stamp = stamp
    msg.header.frame_id = frame_id
    return msg
