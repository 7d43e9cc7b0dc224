"""The PR2 head camera's view of a scenario object as a point cloud: the simulated sensor the coverage planner's
input comes from (the thesis planned on one Kinect view of each object, Sec. 4.4).

The surfaces of the object's boxes and cylinders are sampled on a regular grid spacing_m apart, and a point is kept
when the line of sight from the head camera reaches it unobstructed: ray tests in a pybullet world of the scenario
(walls, furniture and the objects' parts, no robot: the arm is held out of the view while the head looks). That
gives the points a depth image from the head would hold, without the renderer's pixel quantisation, and with
exact ground truth; optional Gaussian noise along every axis stands in for a depth sensor's.

The viewpoint is the head camera of the PR2 model (cleanbot_models.pr2: HEAD_CAMERA_AHEAD_M in front of the
wide-stereo optical frame), placed by the URDF's kinematic chain in double precision (head_camera_position). pybullet
reports link poses in single precision (Pr2.head_camera_pose is off by up to 1e-7 m), and lines of sight that
graze an edge are that sensitive: from pybullet's pose the toy car's cloud at 1 cm spacing lost 2 of its 2719
points. The coverage planner orients its patch normals towards the same point (the same function), so the clouds
are those its benchmark figures were measured on.

    scan_object --scenario objects --object chair --output results/main/chair_cloud.npy

writes the cloud (N x 3, map frame, float64) as .npy, or as .ply / .pcd (Open3D), atomically; the sim node serves
the same scan as its ~/scan_object service (nodes/pr2_io.py).
"""
from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

import numpy as np

from cleanbot_models.pr2 import head_camera_position
from cleanbot_models.scenario import DEFAULT_PR2_SCENARIO, ObjectPart, Scenario, object_parts, part_rotation
from cleanbot_sim.bullet import pybullet as p
from cleanbot_sim.world import BulletWorld
from cleanbot_tools.errors import UserError
from cleanbot_tools.files import atomic_path, atomic_write

CLOUD_SUFFIXES = (".npy", ".ply", ".pcd")


def scenario_head_camera_position(scenario: Scenario) -> np.ndarray:
    """The head camera of the scenario's PR2 as the scenario sets it up (base, torso, head pan and tilt)."""
    setup = scenario.pr2
    if setup is None:
        raise ValueError(f"scenario '{scenario.name}' has no PR2 (robot: {{type: pr2, ...}}) to look from")
    return head_camera_position(setup.base_xy_yaw, setup.torso_m, setup.head_pan_tilt)


def sample_part_surface(part: ObjectPart, spacing_m: float) -> np.ndarray:
    """Points on the whole surface of a box or cylinder part, about spacing_m apart, in the world frame."""
    if part.kind == "box":
        local = _box_surface(np.asarray(part.size, float), spacing_m)
    elif part.kind == "cylinder":
        local = _cylinder_surface(part.size[0], part.size[1], spacing_m)
    else:
        raise ValueError(f"part '{part.name}': unknown kind '{part.kind}'")
    return local @ part_rotation(part).T + np.asarray(part.center, float)


def _grid(length: float, spacing: float) -> np.ndarray:
    return np.linspace(-length / 2, length / 2, max(2, math.ceil(length / spacing) + 1))


def _box_surface(size: np.ndarray, spacing: float) -> np.ndarray:
    faces = []
    for axis in range(3):
        u, v = [a for a in range(3) if a != axis]
        gu, gv = np.meshgrid(_grid(size[u], spacing), _grid(size[v], spacing), indexing="ij")
        for sign in (-1.0, 1.0):
            face = np.empty((gu.size, 3))
            face[:, axis], face[:, u], face[:, v] = sign * size[axis] / 2, gu.ravel(), gv.ravel()
            faces.append(face)
    return np.vstack(faces)


def _cylinder_surface(radius: float, length: float, spacing: float) -> np.ndarray:
    angles = np.linspace(0, 2 * np.pi, max(8, math.ceil(2 * np.pi * radius / spacing)), endpoint=False)
    heights = _grid(length, spacing)
    a, h = np.meshgrid(angles, heights, indexing="ij")
    side = np.column_stack([radius * np.cos(a.ravel()), radius * np.sin(a.ravel()), h.ravel()])
    caps = [np.zeros((1, 2))]
    for ring_radius in np.linspace(0, radius, max(2, math.ceil(radius / spacing) + 1))[1:]:
        ring = np.linspace(0, 2 * np.pi, max(6, math.ceil(2 * np.pi * ring_radius / spacing)), endpoint=False)
        caps.append(np.column_stack([ring_radius * np.cos(ring), ring_radius * np.sin(ring)]))
    disc = np.vstack(caps)
    return np.vstack([side] + [np.column_stack([disc, np.full(len(disc), z)]) for z in (-length / 2, length / 2)])


def visible_from(scenario: Scenario, points: np.ndarray, viewpoint: np.ndarray,
                 tolerance_m: float = 0.002) -> np.ndarray:
    """Mask of the points the line of sight from viewpoint reaches before anything else of the scene (ray tests
    in a pybullet world of the scenario; walls, furniture and object parts, no robot)."""
    world = BulletWorld(scenario, visuals=False, with_vacuum=False)
    try:
        offsets = points - viewpoint
        distances = np.linalg.norm(offsets, axis=1)
        beyond_m = 0.01   # rays end past the point so that the surface it lies on is hit
        ends = points + offsets / distances[:, None] * beyond_m
        visible = np.zeros(len(points), bool)
        batch = 8192   # below pybullet's limit on rays per rayTestBatch
        for start in range(0, len(points), batch):
            chunk = slice(start, start + batch)
            count = len(points[chunk])
            hits = p.rayTestBatch([viewpoint.tolist()] * count, ends[chunk].tolist(), physicsClientId=world.client)
            fraction = np.array([1.0 if hit[0] < 0 else hit[2] for hit in hits])
            visible[chunk] = fraction * (distances[chunk] + beyond_m) >= distances[chunk] - tolerance_m
        return visible
    finally:
        world.close()


def sample_object_cloud(scenario: Scenario, object_name: str, viewpoint, spacing_m: float = 0.01,
                        noise_std_m: float = 0.0, rng: np.random.Generator | None = None) -> np.ndarray:
    """The cloud (N x 3) of a scenario object as seen from viewpoint: its parts' surfaces sampled spacing_m apart,
    only where the line of sight reaches them, plus optional Gaussian noise along every axis (a depth sensor's).
    ValueError for an unknown object, a bad spacing or an object not seen at all."""
    if not spacing_m > 0:
        raise ValueError(f"spacing_m must be positive, got {spacing_m}")
    if noise_std_m < 0:
        raise ValueError(f"noise_std_m must not be negative, got {noise_std_m}")
    viewpoint = np.asarray(viewpoint, float).reshape(3)
    points = np.vstack([sample_part_surface(part, spacing_m) for part in object_parts(scenario, object_name)])
    points = np.unique(np.round(points, 6), axis=0)   # box edges are sampled by both faces that meet there
    points = points[visible_from(scenario, points, viewpoint)]
    if len(points) == 0:
        raise ValueError(f"no point of '{object_name}' is visible from {viewpoint.tolist()}")
    if noise_std_m > 0:
        rng = np.random.default_rng(0) if rng is None else rng
        points = points + rng.normal(0.0, noise_std_m, points.shape)
    return points


def write_cloud(points: np.ndarray, path: str | Path) -> Path:
    """The cloud (N x 3) as .npy (float64, exactly as sampled) or .ply / .pcd (Open3D), written atomically."""
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix not in CLOUD_SUFFIXES:
        raise UserError(f"cloud file '{path}': expected one of {', '.join(CLOUD_SUFFIXES)}")
    points = np.asarray(points, float).reshape(-1, 3)
    if suffix == ".npy":
        with atomic_write(path, "wb") as handle:
            np.save(handle, points)
        return path
    import open3d as o3d
    cloud = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(points))
    with atomic_path(path) as tmp:
        if not o3d.io.write_point_cloud(str(tmp), cloud):
            raise OSError(f"cannot write the cloud to '{path}'")
    return path


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="scan_object", description=__doc__.split("\n\n")[0])
    parser.add_argument("--scenario", default=DEFAULT_PR2_SCENARIO,
                        help="scenario name (config/scenarios/<name>.yaml) or path of a scenario file")
    parser.add_argument("--scenario-dir", default="", help="extra folder searched for scenarios first")
    parser.add_argument("--object", required=True, help="scenario object (chair, toy_car, or a part name)")
    parser.add_argument("--output", required=True, help=f"cloud file to write ({', '.join(CLOUD_SUFFIXES)})")
    parser.add_argument("--spacing-m", type=float, default=0.01, help="distance of the surface samples")
    parser.add_argument("--noise-std-m", type=float, default=0.0, help="Gaussian noise of every coordinate")
    parser.add_argument("--seed", type=int, default=0, help="seed of the noise")
    return parser


def main(argv: list[str] | None = None) -> int:
    from cleanbot_models.scenario import find_scenario
    from cleanbot_tools.ament import ensure_ament_prefix

    ensure_ament_prefix()
    args = build_parser().parse_args(argv)
    try:
        if Path(args.output).suffix.lower() not in CLOUD_SUFFIXES:
            raise UserError(f"--output '{args.output}': expected one of {', '.join(CLOUD_SUFFIXES)}")
        scenario = find_scenario(args.scenario, [args.scenario_dir])
        viewpoint = scenario_head_camera_position(scenario)
        points = sample_object_cloud(scenario, args.object, viewpoint, args.spacing_m, args.noise_std_m,
                                     np.random.default_rng(args.seed))
        path = write_cloud(points, args.output)
    except (UserError, ValueError, OSError) as exc:
        print(f"scan_object: error: {exc}", file=sys.stderr)
        return 2
    print(f"scan_object: '{args.object}' in scenario '{scenario.name}' from the head camera at "
          f"{np.round(viewpoint, 4).tolist()}: {len(points)} points -> {path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
