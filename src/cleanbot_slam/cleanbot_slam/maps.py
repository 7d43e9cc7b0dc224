"""Maps from RGB-D frames and their poses (thesis Sec. 3.1.3): a coloured point cloud (voxel-downsampled, PLY), an
OctoMap with free and occupied space by ray casting (the real OctoMap library, .bt), and a TSDF mesh (Open3D,
PLY; Open3D 0.20's ScalableTSDFVolume integrates nothing, so the pinned 0.19 is used). Files are written atomically."""
from __future__ import annotations

import tempfile
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from cleanbot_models.occupancy_map_file import FREE, OCCUPIED, UNKNOWN
from cleanbot_models.pinhole import PinholeIntrinsics, frame_points
from cleanbot_tools.files import atomic_path


def _transform(points: np.ndarray, pose: np.ndarray) -> np.ndarray:
    return points @ pose[:3, :3].T + pose[:3, 3]


Intrinsics = PinholeIntrinsics | Sequence[PinholeIntrinsics]


def _per_frame(k: Intrinsics, count: int) -> list[PinholeIntrinsics]:
    """The intrinsics of each frame: one camera for all, or one per frame (a camera_info that changed)."""
    if isinstance(k, PinholeIntrinsics):
        return [k] * count
    k = list(k)
    if len(k) != count:
        raise ValueError(f"{len(k)} intrinsics for {count} frames")
    return k


def point_cloud(frames, poses, k: Intrinsics, voxel_m: float = 0.01, stride: int = 2):
    """Open3D point cloud in the map frame of all frames (rgb, depth_m), voxel-downsampled. k: the camera's
    intrinsics, or one per frame (so for octomap and tsdf_mesh)."""
    import open3d as o3d
    all_points, all_colours = [], []
    for (rgb, depth), pose, frame_k in zip(frames, poses, _per_frame(k, len(frames))):
        points, colours = frame_points(depth, rgb, frame_k, stride=stride)
        all_points.append(_transform(points, pose))
        all_colours.append(colours)
    cloud = o3d.geometry.PointCloud()
    cloud.points = o3d.utility.Vector3dVector(np.concatenate(all_points) if all_points else np.empty((0, 3)))
    cloud.colors = o3d.utility.Vector3dVector(np.concatenate(all_colours) if all_colours else np.empty((0, 3)))
    return cloud.voxel_down_sample(voxel_m) if len(cloud.points) else cloud


def write_point_cloud(cloud, path: str | Path) -> None:
    import open3d as o3d
    with atomic_path(path) as tmp:
        if not o3d.io.write_point_cloud(str(tmp), cloud):
            raise OSError(f"cannot write point cloud to {path}")


def octomap(frames, poses, k: Intrinsics, resolution_m: float = 0.02, max_range_m: float = 4.0, stride: int = 4):
    """OcTree with every frame's points inserted by ray casting from the camera (free space along each ray)."""
    import octomap as om
    tree = om.OcTree(resolution_m)
    for (rgb, depth), pose, frame_k in zip(frames, poses, _per_frame(k, len(frames))):
        points, _ = frame_points(depth, rgb, frame_k, max_range_m, stride)
        if len(points):
            tree.insertPointCloud(_transform(points, pose).astype(np.float64), pose[:3, 3].astype(np.float64),
                                  maxrange=max_range_m)
    tree.updateInnerOccupancy()
    return tree


def occupancy_at(tree, point) -> str:
    """'occupied', 'free' or 'unknown' at a point of the map."""
    node = tree.search(np.asarray(point, dtype=np.float64))
    try:
        return "occupied" if tree.isNodeOccupied(node) else "free"
    except Exception:   # the bindings raise for points never observed
        return "unknown"


def check_octomap_path(path: str | Path) -> Path:
    """The path as a Path if an OctoMap can be written there by name, else ValueError (map_builder asks before it
    builds the tree, which takes seconds)."""
    path = Path(path)
    if path.suffix != ".bt":
        raise ValueError(f"OctoMaps are written as binary .bt files, got '{path.name}'")
    return path


def _copy_octree(tree):
    """The same OcTree, every node's log-odds included, through a full .ot file (the bindings have no copy)."""
    import octomap as om
    with tempfile.TemporaryDirectory() as folder:
        path = str(Path(folder) / "tree.ot").encode()
        if not tree.write(path):
            raise OSError("cannot copy the OctoMap through a temporary .ot file")
        return om.OcTree.read(path)


def write_octomap(tree, path: str | Path) -> int:
    """Write the tree as a binary .bt file and return the leaves written. writeBinary turns the tree it writes into
    its pruned maximum-likelihood form, which moves the float32 faces of some leaves across the occupancy grid's
    edges: a copy is written, so the caller's tree stays as built (map_builder projects its grid from the same
    tree after writing it)."""
    path = check_octomap_path(path)
    written = _copy_octree(tree)
    with atomic_path(path) as tmp:
        if not written.writeBinary(str(tmp).encode()):
            raise OSError(f"cannot write OctoMap to {path}")
    return written.getNumLeafNodes()


def tsdf_mesh(frames, poses, k: Intrinsics, voxel_m: float = 0.02, truncation_m: float = 0.08,
              max_depth_m: float = 3.0):
    """Triangle mesh from a scalable TSDF volume (Open3D 0.19)."""
    import open3d as o3d
    volume = o3d.pipelines.integration.ScalableTSDFVolume(
        voxel_length=voxel_m, sdf_trunc=truncation_m, color_type=o3d.pipelines.integration.TSDFVolumeColorType.RGB8)
    for (rgb, depth), pose, frame_k in zip(frames, poses, _per_frame(k, len(frames))):
        height, width = depth.shape
        intrinsic = o3d.camera.PinholeCameraIntrinsic(width, height, frame_k.fx, frame_k.fy, frame_k.cx, frame_k.cy)
        image = o3d.geometry.RGBDImage.create_from_color_and_depth(
            o3d.geometry.Image(np.ascontiguousarray(rgb)),
            o3d.geometry.Image(np.nan_to_num(depth, nan=0.0).astype(np.float32)),
            depth_scale=1.0,
            depth_trunc=max_depth_m,
            convert_rgb_to_intensity=False,
        )
        volume.integrate(image, intrinsic, np.linalg.inv(pose))
    mesh = volume.extract_triangle_mesh()
    mesh.compute_vertex_normals()
    return mesh


def write_mesh(mesh, path: str | Path) -> None:
    import open3d as o3d
    with atomic_path(path) as tmp:
        if not o3d.io.write_triangle_mesh(str(tmp), mesh):
            raise OSError(f"cannot write mesh to {path}")


def occupancy_grid(tree, resolution_m: float, min_z_m: float, max_z_m: float) -> tuple[np.ndarray, tuple[float, float]]:
    """2D projection of an OctoMap for a floor robot (Sec. 3.1.3): a cell is occupied where any occupied voxel
    lies between min_z_m and max_z_m of the map's z axis (the robot's height band), else free where a free voxel
    does, else unknown. Returns (grid[row=y, col=x] of int8, (origin_x, origin_y) of cell (0, 0)'s corner)."""
    if resolution_m <= 0 or max_z_m <= min_z_m:
        raise ValueError("the grid needs a positive resolution and max_z_m above min_z_m")
    leaves = []
    for leaf in tree.begin_leafs():
        centre, size = leaf.getCoordinate(), leaf.getSize()
        # Strict overlap: a floor voxel whose top face is exactly at min_z_m is floor, not an obstacle.
        if centre[2] + size / 2 > min_z_m + 1e-9 and centre[2] - size / 2 < max_z_m - 1e-9:
            leaves.append((centre[0], centre[1], size, tree.isNodeOccupied(leaf)))
    if not leaves:
        return np.full((0, 0), UNKNOWN, np.int8), (0.0, 0.0)
    data = np.array(leaves, dtype=float)
    low = data[:, :2] - data[:, 2:3] / 2
    high = data[:, :2] + data[:, 2:3] / 2
    origin = np.floor(low.min(axis=0) / resolution_m) * resolution_m
    shape = np.ceil((high.max(axis=0) - origin) / resolution_m).astype(int)
    grid = np.full((shape[1], shape[0]), UNKNOWN, np.int8)
    # Free first, occupied last, so an obstacle anywhere in the band wins over the free space around it.
    for occupied in (False, True):
        for x, y, size, _ in data[data[:, 3] == occupied]:
            c0, r0 = np.floor(((x - size / 2, y - size / 2) - origin) / resolution_m + 1e-9).astype(int)
            c1, r1 = np.ceil(((x + size / 2, y + size / 2) - origin) / resolution_m - 1e-9).astype(int)
            grid[r0:max(r1, r0 + 1), c0:max(c1, c0 + 1)] = OCCUPIED if occupied else FREE
    return grid, (float(origin[0]), float(origin[1]))
