"""PointCloud2 <-> numpy for any layout and byte order, with and without colours."""
import numpy as np
import pytest
from sensor_msgs.msg import PointCloud2, PointField

from cleanbot_tools.point_clouds import cloud_to_points, points_to_cloud


def _packed_cloud(points, *, big_endian=False, dtype="f4", point_step=32, offsets=(4, 12, 20), height=1,
                  row_padding=0):
    """A cloud with x, y, z at the given offsets inside a wider point (an intensity byte pattern in between)."""
    points = np.asarray(points, float)
    order = ">" if big_endian else "<"
    width = len(points) // height
    row_step = width * point_step + row_padding
    buffer = bytearray(b"\xab" * (row_step * height))
    for k, p in enumerate(points):
        row, column = divmod(k, width)
        for axis, offset in enumerate(offsets):
            start = row * row_step + column * point_step + offset
            buffer[start:start + int(dtype[1])] = np.array(p[axis], order + dtype).tobytes()
    datatype = PointField.FLOAT32 if dtype == "f4" else PointField.FLOAT64
    msg = PointCloud2(height=height, width=width, point_step=point_step, row_step=row_step, is_bigendian=big_endian)
    msg.fields = [
        PointField(name=name, offset=offset, datatype=datatype, count=1) for name, offset in zip("xyz", offsets)
    ]
    msg.fields.insert(1, PointField(name="intensity", offset=0, datatype=PointField.UINT8, count=1))
    msg.data = bytes(buffer)
    return msg


POINTS = np.array([[0.5, -0.25, 1.0], [1.5, 2.0, -3.25], [np.nan, 0.0, 0.0], [0.125, 0.0625, 7.0]])


@pytest.mark.parametrize("big_endian", [False, True])
@pytest.mark.parametrize("dtype", ["f4", "f8"])
def test_cloud_with_offsets_padding_and_either_byte_order_reads_back_exactly(big_endian, dtype):
    msg = _packed_cloud(POINTS, big_endian=big_endian, dtype=dtype, height=2, row_padding=6)
    np.testing.assert_array_equal(cloud_to_points(msg), POINTS)


def test_points_to_cloud_round_trips_through_the_reader():
    msg = points_to_cloud(POINTS)
    assert msg.point_step == 12 and not msg.is_dense
    np.testing.assert_array_equal(cloud_to_points(msg), POINTS.astype(np.float32).astype(float))


def test_empty_default_cloud_is_no_points_not_an_error():
    assert cloud_to_points(PointCloud2()).shape == (0, 3)
    assert cloud_to_points(points_to_cloud(np.empty((0, 3)))).shape == (0, 3)


def test_malformed_clouds_say_what_is_wrong():
    msg = _packed_cloud(POINTS)
    msg.fields = [f for f in msg.fields if f.name != "z"]
    with pytest.raises(ValueError, match="no field z"):
        cloud_to_points(msg)
    msg = _packed_cloud(POINTS)
    msg.data = msg.data[:-40]
    with pytest.raises(ValueError, match="need"):
        cloud_to_points(msg)
    msg = _packed_cloud(POINTS)
    msg.fields[0].datatype = PointField.INT16
    with pytest.raises(ValueError, match="field x is INT16"):
        cloud_to_points(msg)


def test_coloured_clouds_pack_rgb_as_rviz_reads_it():
    colours = np.array([[1.0, 0.0, 0.0], [0.0, 0.5, 1.0], [0.2, 0.4, 0.6], [0.0, 0.0, 0.0]])
    msg = points_to_cloud(POINTS, "odom", colours=colours)
    assert msg.header.frame_id == "odom" and msg.point_step == 16
    assert [f.name for f in msg.fields] == ["x", "y", "z", "rgb"]
    np.testing.assert_array_equal(cloud_to_points(msg), POINTS.astype(np.float32).astype(float))
    rgb = np.frombuffer(bytes(msg.data), dtype=[("xyz", "<f4", 3), ("rgb", "<u4")])["rgb"]
    assert [hex(v) for v in rgb] == ["0xff0000", "0x80ff", "0x336699", "0x0"]
    with pytest.raises(ValueError, match="3 colours for 4 points"):
        points_to_cloud(POINTS, colours=colours[:3])


def test_a_double_precision_cloud_carries_every_bit_of_the_points():
    points = np.random.default_rng(3).normal(size=(50, 3)) / 3.0
    single, double = points_to_cloud(points), points_to_cloud(points, double_precision=True)
    assert double.point_step == 24 and not np.array_equal(cloud_to_points(single), points)
    assert np.array_equal(cloud_to_points(double), points)
    with pytest.raises(ValueError, match="no colours"):
        points_to_cloud(points, colours=np.zeros((50, 3)), double_precision=True)
