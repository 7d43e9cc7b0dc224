"""PointCloud2 <-> numpy: the one reader and writer of clouds for every cleanbot package.

Reading takes any point_step, field offsets, row padding and byte order, with x, y, z as FLOAT32 or FLOAT64
fields (the other fields, e.g. rgb, are skipped); writing makes unorganised little-endian clouds, with an optional
packed rgb field.
"""
from __future__ import annotations

import numpy as np
from sensor_msgs.msg import PointCloud2, PointField

_FLOAT_TYPES = {PointField.FLOAT32: "f4", PointField.FLOAT64: "f8"}
_TYPE_NAMES = {PointField.INT8: "INT8", PointField.UINT8: "UINT8", PointField.INT16: "INT16",
               PointField.UINT16: "UINT16", PointField.INT32: "INT32", PointField.UINT32: "UINT32",
               PointField.FLOAT32: "FLOAT32", PointField.FLOAT64: "FLOAT64"}


def cloud_to_points(msg: PointCloud2) -> np.ndarray:
    """The (N, 3) float64 x, y, z of every point of the cloud, NaN points kept (the planner drops them and says
    how many). ValueError when the fields or the buffer do not describe a readable cloud."""
    fields = {field.name: field for field in msg.fields}
    missing = [axis for axis in "xyz" if axis not in fields]
    count = int(msg.width) * int(msg.height)
    if missing:
        if count == 0 and not msg.fields:   # an empty default message: no points rather than a malformed cloud
            return np.empty((0, 3))
        raise ValueError(f"the cloud has no field {', '.join(missing)} (fields: {sorted(fields) or 'none'})")
    order = ">" if msg.is_bigendian else "<"
    names, formats, offsets = [], [], []
    for axis in "xyz":
        field = fields[axis]
        if field.datatype not in _FLOAT_TYPES:
            raise ValueError(f"field {axis} is {_TYPE_NAMES.get(field.datatype, field.datatype)}, "
                             "expected FLOAT32 or FLOAT64")
        if field.count not in (0, 1):
            raise ValueError(f"field {axis} has count {field.count}, expected 1")
        size = int(_FLOAT_TYPES[field.datatype][1])
        if field.offset + size > msg.point_step:
            raise ValueError(f"field {axis} at offset {field.offset} does not fit in point_step {msg.point_step}")
        names.append(axis)
        formats.append(order + _FLOAT_TYPES[field.datatype])
        offsets.append(field.offset)
    if count == 0:
        return np.empty((0, 3))
    row_bytes = int(msg.width) * int(msg.point_step)
    if msg.row_step < row_bytes:
        raise ValueError(f"row_step {msg.row_step} is shorter than width x point_step = {row_bytes}")
    data = memoryview(bytes(msg.data)) if not isinstance(msg.data, (bytes, bytearray)) else memoryview(msg.data)
    needed = (int(msg.height) - 1) * int(msg.row_step) + row_bytes
    if len(data) < needed:
        raise ValueError(f"the cloud's data holds {len(data)} bytes, {msg.width}x{msg.height} points need {needed}")
    point = np.dtype({"names": names, "formats": formats, "offsets": offsets, "itemsize": int(msg.point_step)})
    rows = [np.frombuffer(data, point, count=int(msg.width), offset=r * int(msg.row_step))
            for r in range(int(msg.height))]
    structured = np.concatenate(rows) if len(rows) > 1 else rows[0]
    return np.stack([structured[axis].astype(np.float64) for axis in "xyz"], axis=1)


def points_to_cloud(points: np.ndarray, frame_id: str = "map", stamp=None,
                    colours: np.ndarray | None = None, double_precision: bool = False) -> PointCloud2:
    """An unorganised little-endian cloud of (N, 3) points: FLOAT32 x, y, z (12-byte points), and with colours
    ((N, 3) in [0, 1]) the packed 0x00RRGGBB "rgb" field rviz and PCL read (16-byte points). double_precision:
    FLOAT64 x, y, z (24-byte points, no colours), so a planner on the other side gets the very numbers sent."""
    if double_precision and colours is not None:
        raise ValueError("a double-precision cloud carries no colours")
    dtype, size = ("<f8", 8) if double_precision else ("<f4", 4)
    points = np.asarray(points, dtype=dtype).reshape(-1, 3)
    msg = PointCloud2()
    msg.header.frame_id = frame_id
    if stamp is not None:
        msg.header.stamp = stamp
    msg.height, msg.width = 1, len(points)
    datatype = PointField.FLOAT64 if double_precision else PointField.FLOAT32
    msg.fields = [PointField(name=axis, offset=size * k, datatype=datatype, count=1) for k, axis in enumerate("xyz")]
    if colours is None:
        msg.point_step, data = 3 * size, points.tobytes()
    else:
        colours = np.asarray(colours, float).reshape(-1, 3)
        if len(colours) != len(points):
            raise ValueError(f"{len(colours)} colours for {len(points)} points")
        msg.fields.append(PointField(name="rgb", offset=12, datatype=PointField.FLOAT32, count=1))
        channels = np.clip(np.round(colours * 255), 0, 255).astype(np.uint32)
        packed = np.empty(len(points), dtype=[("xyz", "<f4", 3), ("rgb", "<u4")])
        packed["xyz"], packed["rgb"] = points, (channels << np.array([16, 8, 0], np.uint32)).sum(axis=1)
        msg.point_step, data = 16, packed.tobytes()
    msg.is_bigendian, msg.row_step = False, msg.point_step * len(points)
    msg.is_dense = bool(np.isfinite(points).all())
    msg.data = data
    return msg
