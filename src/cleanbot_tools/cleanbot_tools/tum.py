"""TUM RGB-D benchmark files: trajectories ('timestamp tx ty tz qx qy qz qw' per line, '#' comments) and
dataset folders (rgb.txt / depth.txt lists, or an associate.txt of colour/depth pairs, colour PNGs, 16-bit depth
PNGs in units of 1/depth_scale m: 5000 by the TUM documentation, a per-camera entry of config/tum_cameras.yaml)."""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np
from scipy.spatial.transform import Rotation

from cleanbot_tools.files import atomic_write


class TumFormatError(ValueError):
    pass


def _data_lines(path: Path):
    """(line number, text, fields) of every line that is neither blank nor a '#' comment."""
    with open(path) as handle:
        for number, line in enumerate(handle, start=1):
            text = line.strip()
            if text and not text.startswith("#"):
                yield number, text, text.split()


def read_tum_trajectory(path: str | Path) -> tuple[np.ndarray, np.ndarray]:
    """(stamps (N,), poses (N, 4, 4)); a malformed line raises TumFormatError naming file and line."""
    path = Path(path)
    stamps, rows = [], []
    for number, text, fields in _data_lines(path):
        try:
            values = [float(v) for v in fields]
        except ValueError:
            values = []
        if len(values) != 8 or not np.isfinite(values).all():
            raise TumFormatError(f"{path} line {number}: expected 'timestamp tx ty tz qx qy qz qw', got '{text[:80]}'")
        stamps.append(values[0])
        rows.append(values[1:])
    if not rows:
        return np.empty(0), np.empty((0, 4, 4))
    data = np.asarray(rows)
    poses = np.tile(np.eye(4), (len(data), 1, 1))
    norms = np.linalg.norm(data[:, 3:], axis=1)
    bad = np.flatnonzero(norms < 1e-9)
    if bad.size:
        raise TumFormatError(f"{path}: pose at timestamp {stamps[bad[0]]} has a zero quaternion")
    poses[:, :3, :3] = Rotation.from_quat(data[:, 3:] / norms[:, None]).as_matrix()
    poses[:, :3, 3] = data[:, :3]
    return np.asarray(stamps), poses


def write_tum_trajectory(path: str | Path, stamps, poses) -> None:
    """Write atomically, in stamp order, with the precision the TUM tools use."""
    stamps = np.asarray(stamps, dtype=float)
    poses = np.asarray(poses, dtype=float).reshape(-1, 4, 4)
    if len(stamps) != len(poses):
        raise ValueError(f"{len(stamps)} stamps for {len(poses)} poses")
    order = np.argsort(stamps, kind="stable")
    quaternions = Rotation.from_matrix(poses[:, :3, :3]).as_quat() if len(poses) else np.empty((0, 4))
    with atomic_write(path) as handle:
        handle.write("# timestamp tx ty tz qx qy qz qw\n")
        for i in order:
            t = poses[i, :3, 3]
            q = quaternions[i]
            handle.write(
                f"{stamps[i]:.6f} {t[0]:.6f} {t[1]:.6f} {t[2]:.6f} {q[0]:.6f} {q[1]:.6f} {q[2]:.6f} {q[3]:.6f}\n"
            )


# Depth PNGs of the TUM benchmark store metres * 5000 (the benchmark's documentation); 0 means no reading. The
# camera file (config/tum_cameras.yaml) can give a camera its own factor.
TUM_DEPTH_SCALE = 5000.0
# Published excerpts often come with the pairs already made (TUM's associate.py rgb.txt depth.txt) and without the
# two lists; these names are read when rgb.txt or depth.txt is missing.
ASSOCIATION_FILES = ("associate.txt", "associations.txt")


@dataclass(frozen=True)
class RgbdFrame:
    stamp_s: float          # of the colour image
    rgb_path: Path
    depth_path: Path
    depth_stamp_s: float


def read_file_list(path: str | Path) -> list[tuple[float, str]]:
    """'timestamp filename' lines of rgb.txt / depth.txt; a malformed line raises TumFormatError with its number."""
    path = Path(path)
    entries = []
    for number, text, fields in _data_lines(path):
        try:
            stamp = float(fields[0])
        except ValueError:
            stamp = float("nan")
        if len(fields) != 2 or not np.isfinite(stamp):
            raise TumFormatError(f"{path} line {number}: expected 'timestamp filename', got '{text[:80]}'")
        entries.append((stamp, fields[1]))
    return entries


def read_association_file(path: str | Path) -> list[RgbdFrame]:
    """'rgb_stamp rgb_file depth_stamp depth_file' lines (file names relative to the file's folder), in colour-stamp
    order; a malformed line raises TumFormatError with its number."""
    path = Path(path)
    frames = []
    for number, text, fields in _data_lines(path):
        try:
            rgb_stamp, depth_stamp = float(fields[0]), float(fields[2])
        except (ValueError, IndexError):
            rgb_stamp = depth_stamp = float("nan")
        if len(fields) != 4 or not (np.isfinite(rgb_stamp) and np.isfinite(depth_stamp)):
            raise TumFormatError(
                f"{path} line {number}: expected 'rgb_stamp rgb_file depth_stamp depth_file', got '{text[:80]}'")
        if Path(fields[1]).parts[0] == "depth" and Path(fields[3]).parts[0] == "rgb":
            raise TumFormatError(f"{path} line {number}: the depth image comes first; expected the colour pair first "
                                 "('rgb_stamp rgb_file depth_stamp depth_file', associate.py rgb.txt depth.txt)")
        frames.append(RgbdFrame(rgb_stamp, path.parent / fields[1], path.parent / fields[3], depth_stamp))
    return sorted(frames, key=lambda f: f.stamp_s)


def associate(first_stamps, second_stamps, max_difference: float = 0.02, offset: float = 0.0) -> np.ndarray:
    """Index pairs (i, j) with |first[i] - (second[j] + offset)| < max_difference, closest pairs first, each
    index used once; sorted by the first stamp (the TUM tools' association, as their associate.py and
    evaluate_ate.py do it)."""
    first = np.asarray(first_stamps, float)
    second = np.asarray(second_stamps, float) + offset
    i, j = np.nonzero(np.abs(first[:, None] - second[None, :]) < max_difference)
    order = np.argsort(np.abs(first[i] - second[j]), kind="stable")
    used_first, used_second, pairs = set(), set(), []
    for k in order:
        a, b = int(i[k]), int(j[k])
        if a not in used_first and b not in used_second:
            used_first.add(a)
            used_second.add(b)
            pairs.append((a, b))
    pairs.sort()
    return np.array(pairs, dtype=int).reshape(-1, 2)


def is_tum_folder(path: str | Path) -> bool:
    """A folder with rgb.txt and depth.txt, or with an association file (ASSOCIATION_FILES)."""
    path = Path(path)
    return path.is_dir() and (all((path / name).is_file() for name in ("rgb.txt", "depth.txt"))
                              or any((path / name).is_file() for name in ASSOCIATION_FILES))


def read_tum_folder(folder: str | Path, max_difference: float = 0.02) -> list[RgbdFrame]:
    """Colour frames of a TUM dataset folder with the depth image nearest in time (within max_difference), from
    rgb.txt and depth.txt; without those two, the pairs of associate.txt as they are."""
    folder = Path(folder)
    missing = [name for name in ("rgb.txt", "depth.txt") if not (folder / name).is_file()]
    if missing:
        association = next((folder / name for name in ASSOCIATION_FILES if (folder / name).is_file()), None)
        if association is None:
            raise TumFormatError(f"{folder} is no TUM dataset folder: {missing[0]} is missing, and there is no "
                                 f"{' or '.join(ASSOCIATION_FILES)} of colour/depth pairs either")
        return read_association_file(association)
    rgb, depth = read_file_list(folder / "rgb.txt"), read_file_list(folder / "depth.txt")
    pairs = associate([s for s, _ in rgb], [s for s, _ in depth], max_difference)
    return [RgbdFrame(rgb[i][0], folder / rgb[i][1], folder / depth[j][1], depth[j][0]) for i, j in pairs]


def load_rgb(path: str | Path) -> np.ndarray:
    image = cv2.imread(str(path), cv2.IMREAD_COLOR)
    if image is None:
        raise TumFormatError(f"{path}: not a readable image")
    return cv2.cvtColor(image, cv2.COLOR_BGR2RGB)


def check_depth_scale(depth_scale) -> float:
    """A depth scale (PNG units per metre) must be a positive finite number; TumFormatError otherwise."""
    try:
        scale = float(depth_scale)
    except (TypeError, ValueError):
        scale = float("nan")
    if not np.isfinite(scale) or scale <= 0:
        raise TumFormatError(f"depth scale must be a positive number of PNG units per metre, got {depth_scale!r}")
    return scale


def load_depth(path: str | Path, depth_scale: float = TUM_DEPTH_SCALE) -> np.ndarray:
    """Depth in metres (float32, NaN = no reading) from a TUM 16-bit depth PNG storing metres * depth_scale."""
    scale = check_depth_scale(depth_scale)
    image = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
    if image is None or image.dtype != np.uint16 or image.ndim != 2:
        raise TumFormatError(f"{path}: expected a 16-bit single-channel depth PNG")
    depth = image.astype(np.float32) / np.float32(scale)
    depth[image == 0] = np.nan
    return depth


def ros1_typestore():
    """rosbags' ROS 1 Noetic typestore with tf/tfMessage added: TUM bags carry /tf in that type, which rosbags
    does not ship (its one-line definition is that of tf2_msgs/TFMessage)."""
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    store = get_typestore(Stores.ROS1_NOETIC)
    store.register(get_types_from_msg("geometry_msgs/TransformStamped[] transforms", "tf/msg/tfMessage"))
    return store
