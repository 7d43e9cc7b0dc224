import numpy as np
import pytest
from builtin_interfaces.msg import Time

from cleanbot_tools.images import image_to_msg, msg_to_image


@pytest.mark.parametrize("encoding,array", [
    ("rgb8", np.arange(4 * 5 * 3, dtype=np.uint8).reshape(4, 5, 3)),
    ("32FC1", np.linspace(0.5, 4.0, 20, dtype=np.float32).reshape(4, 5)),
    ("16UC1", np.arange(20, dtype=np.uint16).reshape(4, 5) * 1000),
])
def test_images_round_trip(encoding, array):
    msg = image_to_msg(array, encoding, Time(sec=3), "cam")
    assert msg.header.frame_id == "cam" and msg.step == array.shape[1] * array[0, 0].size * array.itemsize
    assert np.array_equal(msg_to_image(msg), array)


def test_padded_rows_and_big_endian_depth_are_read():
    depth = np.array([[1.5, 2.5], [3.5, 4.5]], dtype=">f4")
    msg = image_to_msg(depth.astype(np.float32), "32FC1", Time(), "cam")
    msg.is_bigendian = 1
    rows = depth.tobytes()
    msg.step = 12   # 4 bytes of padding after each row of 8
    msg.data = rows[:8] + b"\0" * 4 + rows[8:] + b"\0" * 4
    assert np.array_equal(msg_to_image(msg), depth.astype(np.float32))


def test_wrong_encoding_and_truncated_data_are_clear_errors():
    msg = image_to_msg(np.zeros((2, 2), np.float32), "32FC1", Time(), "cam")
    msg.encoding = "yuv422"
    with pytest.raises(ValueError, match="unsupported image encoding 'yuv422'"):
        msg_to_image(msg)
    msg.encoding = "32FC1"
    msg.data = bytes(msg.data)[:5]
    with pytest.raises(ValueError, match="do not hold it"):
        msg_to_image(msg)
