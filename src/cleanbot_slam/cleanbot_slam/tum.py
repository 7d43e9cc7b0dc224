"""TUM RGB-D trajectory files: 'timestamp tx ty tz qx qy qz qw' per line, '#' comments."""
from __future__ import annotations

from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

from cleanbot_tools.files import atomic_write


class TumFormatError(ValueError):
    pass


def read_tum_trajectory(path: str | Path) -> tuple[np.ndarray, np.ndarray]:
    """(stamps (N,), poses (N, 4, 4)); a malformed line raises TumFormatError naming file and line."""
    path = Path(path)
    stamps, rows = [], []
    with open(path) as handle:
        for number, line in enumerate(handle, start=1):
            text = line.strip()
            if not text or text.startswith("#"):
                continue
            fields = text.split()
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
            handle.write(f"{stamps[i]:.6f} {t[0]:.6f} {t[1]:.6f} {t[2]:.6f} {q[0]:.6f} {q[1]:.6f} {q[2]:.6f} {q[3]:.6f}\n")
