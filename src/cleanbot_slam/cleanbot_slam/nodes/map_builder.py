"""map_builder node: maps from the RGB-D frames at the backend's optimised poses (thesis Sec. 3.1.3).

Subscribes camera/rgb/image_color, camera/depth/image, camera/rgb/camera_info and trajectory (nav_msgs/Path of the
graph_backend: one pose per vertex, stamped with the depth image's time). Keeps the frames (every
keep_every_n_frames-th, at most max_frames) and rebuilds the maps from them whenever asked, so a loop closure
that moves the poses moves the map too.

Publishes map/cloud (sensor_msgs/PointCloud2, voxel-downsampled, latched) every cloud_period_s while the
trajectory changes, and map/grid (nav_msgs/OccupancyGrid, latched) after each occupancy_grid export. Service
~/export_map (cleanbot_msgs/ExportMap), kind: point_cloud (PLY), octomap (.bt), mesh (TSDF, PLY) or
occupancy_grid (<name>.yaml + <name>.pgm, the map_server format; the OctoMap projected between grid_min_z_m and
grid_max_z_m of the map's z axis, which is up when the SLAM runs with odometry on a robot).

Images and camera_info are subscribed best effort (sensor data: a best-effort camera and a reliable player alike).
Bad input is refused with its reason, once per episode, and changes nothing: a camera_info without valid
intrinsics or size (the last valid one stays; a valid one replaces it for the frames from then on), images of
another size than camera_info's, empty images, depth that cannot be metres or holds no valid pixel, zero,
repeated or earlier stamps, trajectories with invalid poses.
"""
from __future__ import annotations

import threading
import time
from pathlib import Path as FilePath

import numpy as np
from nav_msgs.msg import OccupancyGrid, Path
from rclpy.callback_groups import MutuallyExclusiveCallbackGroup
from sensor_msgs.msg import CameraInfo, Image, PointCloud2

from cleanbot_models.occupancy_map_file import check_occupancy_grid_path, write_occupancy_grid
from cleanbot_msgs.srv import ExportMap
from cleanbot_slam import maps
from cleanbot_slam.convert import CameraModel, describe_depth_values, pose_to_matrix, rgbd_from_msgs, stamp_to_s
from cleanbot_slam.nodes.rgbd_pairing import RgbdInput, RgbdPairing, declare_sensor_reliability, subscribe_sensor
from cleanbot_tools.grid_messages import occupancy_grid_msg
from cleanbot_tools.guarded_node import GuardedNode
from cleanbot_tools.node_main import run_node
from cleanbot_tools.parameters import declare
from cleanbot_tools.point_clouds import points_to_cloud
from cleanbot_tools.qos import LATCHED

KINDS = ("point_cloud", "octomap", "mesh", "occupancy_grid")
# The kinds whose writer accepts only some file names: asked before anything is built, so a request that cannot be
# written is refused at once instead of after seconds of ray casting.
PATH_CHECKS = {"octomap": maps.check_octomap_path, "occupancy_grid": check_occupancy_grid_path}


class MapBuilderNode(GuardedNode):
    def __init__(self, **node_options):
        super().__init__("map_builder", **node_options)
        p = lambda *a, **k: declare(self, *a, **k)  # noqa: E731
        self._voxel = p("cloud_voxel_m", 0.01, "voxel size of the point cloud", (0.001, 10.0))
        self._cloud_stride = p("cloud_pixel_stride", 2, "every n-th pixel goes into the cloud", (1, 64))
        self._octomap_resolution = p("octomap_resolution_m", 0.02, "OctoMap leaf size", (0.001, 10.0))
        self._octomap_stride = p("octomap_pixel_stride", 4, "every n-th pixel is ray-cast into the OctoMap", (1, 64))
        self._max_range = p("max_range_m", 4.0, "farthest depth used for the maps", (0.1, 100.0))
        self._mesh_voxel = p("mesh_voxel_m", 0.02, "TSDF voxel size", (0.001, 10.0))
        self._truncation = p("mesh_truncation_m", 0.08, "TSDF truncation distance", (0.001, 10.0))
        self._grid_resolution = p("grid_resolution_m", 0.05, "cell size of the 2D occupancy grid", (0.001, 10.0))
        self._grid_min_z = p("grid_min_z_m", 0.05, "lowest height (map z) that blocks the robot", (-100.0, 100.0))
        self._grid_max_z = p("grid_max_z_m", 0.5, "highest height (map z) that blocks the robot", (-100.0, 100.0))
        self._keep_every = p("keep_every_n_frames", 1, "keep every n-th frame for the maps", (1, 10000))
        self._max_frames = p("max_frames", 500, "frames kept (the oldest go first)", (1, 1000000))
        self._cloud_period = p("cloud_period_s", 2.0, "publish map/cloud this often while poses change (0: never)",
                               (0.0, 3600.0))
        self._tolerance = p("pose_stamp_tolerance_s", 0.002, "a frame takes the vertex pose stamped this close",
                            (0.0, 1.0))
        self._frame_id = p("map_frame", "map", "frame of the trajectory and the maps")
        self._export_dir = p("export_on_exit_dir", "", "write every map kind into this folder at exit ('' = no)")
        self._pairing = RgbdPairing(p("max_stamp_difference_s", 0.02, "colour and depth pair within this", (0.0, 1.0)))
        # stamp -> (rgb, depth as float16, the camera when it came, None if before the first camera_info)
        self._frames: dict[float, tuple[np.ndarray, np.ndarray, CameraModel | None]] = {}
        self._paired = 0
        self._received = [0, 0]
        self._trajectory: list[tuple[float, np.ndarray]] = []
        self._trajectory_changed = False
        # (what it was built from, OcTree) of the last OctoMap: an occupancy_grid export, the octomap export before
        # it and the exports at exit ray-cast the same frames at the same poses, seconds each.
        self._octomap_cache: tuple[tuple, object] | None = None
        # Building a map takes seconds: it runs in its own thread so the frames that arrive meanwhile are taken
        # (with one thread, images queued behind a 2 s cloud build were lost).
        self.executor_threads = 2
        self._lock = threading.Lock()
        receiving, building = MutuallyExclusiveCallbackGroup(), MutuallyExclusiveCallbackGroup()
        reliability = declare_sensor_reliability(self)
        subscribe_sensor(self, Image, "camera/rgb/image_color", self._on_rgb, reliability, callback_group=receiving)
        subscribe_sensor(self, Image, "camera/depth/image", self._on_depth, reliability, callback_group=receiving)
        info = subscribe_sensor(self, CameraInfo, "camera/rgb/camera_info", self._on_info, reliability,
                                callback_group=receiving)
        self._input = RgbdInput(self.get_logger(), info.topic_name)
        self.create_subscription(Path, "trajectory", self._on_trajectory, LATCHED, callback_group=receiving)
        self._cloud_pub = self.create_publisher(PointCloud2, "map/cloud", LATCHED)
        self._grid_pub = self.create_publisher(OccupancyGrid, "map/grid", LATCHED)
        self.create_service(ExportMap, "~/export_map", self._on_export, callback_group=building)
        if self._cloud_period > 0:
            self.create_timer(self._cloud_period, self._publish_cloud_if_changed, callback_group=building)

    def _on_info(self, msg: CameraInfo) -> None:
        self._input.take_info(msg)

    def _on_rgb(self, msg: Image) -> None:
        self._received[0] += 1
        if self._input.take_image(msg, "colour"):
            self._pairing.add_rgb(msg)
        self._store()

    def _on_depth(self, msg: Image) -> None:
        self._received[1] += 1
        if self._input.take_image(msg, "depth"):
            self._pairing.add_depth(msg)
        self._store()

    def _skip(self, stamp_s: float, reason: str, level: str = "error") -> None:
        self._input.problems.report(f"not mapping the frame at {stamp_s:.3f} s: {reason}", level,
                                    kind="frame " + self._input.problems.kind_of(reason))

    def _store(self) -> None:
        for rgb_msg, depth_msg, stamp_s in self._pairing.pairs():
            problem = self._input.problem_with(rgb_msg, depth_msg, stamp_s)
            if problem:
                self._skip(stamp_s, problem)
                continue
            self._paired += 1
            if (self._paired - 1) % self._keep_every:
                continue
            try:
                rgb, depth = rgbd_from_msgs(rgb_msg, depth_msg)
            except ValueError as exc:
                self._paired -= 1
                self._skip(stamp_s, str(exc))
                continue
            self._input.last_stamp_s = stamp_s
            if not np.isfinite(depth).any():
                self._skip(stamp_s, f"its depth image has no valid depth ({describe_depth_values(depth_msg)})",
                           "warning")
                continue
            self._input.problems.clear("frame", f"mapping frames again from the frame at {stamp_s:.3f} s")
            # Depth as float16 halves the memory; its 1 mm steps at 2 m are below the sensor's noise.
            with self._lock:
                self._frames[stamp_s] = (rgb, depth.astype(np.float16), self._input.camera)
                while len(self._frames) > self._max_frames:
                    del self._frames[min(self._frames)]

    def _on_trajectory(self, msg: Path) -> None:
        try:
            trajectory = sorted(((stamp_to_s(p.header.stamp), pose_to_matrix(p.pose)) for p in msg.poses),
                                key=lambda entry: entry[0])
        except ValueError as exc:
            self.get_logger().error(f"ignored a trajectory of {len(msg.poses)} poses: {exc}; keeping the previous one "
                                    f"({len(self._trajectory)} poses)")
            return
        with self._lock:
            self._trajectory = trajectory
            self._trajectory_changed = True

    def _posed_frames(self):
        """[(rgb, depth)], [pose], [intrinsics], [stamp]: the kept frames that have a vertex pose and a camera (their
        own, or for the frames that came before the first camera_info, the current one if its size fits)."""
        with self._lock:
            trajectory, kept = self._trajectory, sorted(self._frames.items(), key=lambda entry: entry[0])
        current = self._input.camera
        if not trajectory:
            return [], [], [], []
        stamps = np.array([s for s, _ in trajectory])
        frames, poses, intrinsics, frame_stamps = [], [], [], []
        for stamp, (rgb, depth, camera) in kept:
            camera = camera or current
            if camera is None or depth.shape != (camera.height, camera.width):
                continue
            k = int(np.argmin(np.abs(stamps - stamp)))
            if abs(stamps[k] - stamp) <= self._tolerance:
                frames.append((rgb, depth.astype(np.float32)))
                poses.append(trajectory[k][1])
                intrinsics.append(camera.intrinsics)
                frame_stamps.append(stamp)
        return frames, poses, intrinsics, frame_stamps

    def _publish_cloud_if_changed(self) -> None:
        if not self._trajectory_changed or self._input.camera is None:
            return
        self._trajectory_changed = False
        frames, poses, intrinsics, _ = self._posed_frames()
        if frames:
            cloud = maps.point_cloud(frames, poses, intrinsics, self._voxel, self._cloud_stride)
            self._cloud_pub.publish(points_to_cloud(np.asarray(cloud.points), self._frame_id,
                                                    self.get_clock().now().to_msg(), np.asarray(cloud.colors)))

    def _grid_msg(self, grid: np.ndarray, origin) -> OccupancyGrid:
        return occupancy_grid_msg(grid, self._grid_resolution, origin, self._frame_id, self.get_clock().now().to_msg())

    def _on_export(self, request: ExportMap.Request, response: ExportMap.Response):
        self._answer_export(request, response)
        if not response.success:
            self.get_logger().error(f"refused to export '{request.kind}' to '{request.path}': {response.message}")
        return response

    def _answer_export(self, request: ExportMap.Request, response: ExportMap.Response):
        response.success = False
        if request.kind not in KINDS:
            response.message = f"kind must be one of {', '.join(KINDS)}, got '{request.kind}'"
            return response
        if not request.path:
            response.message = "no path given"
            return response
        problem = _path_problem(request.kind, request.path)
        if problem:
            response.message = f"cannot write the {request.kind} to '{request.path}': {problem}"
            return response
        if self._input.camera is None:
            response.message = f"no valid camera_info received yet on {self._input.info_topic}"
            return response
        frames, poses, intrinsics, stamps = self._posed_frames()
        if not frames:
            response.message = (f"no frame has a pose yet ({len(self._frames)} frames kept, "
                                f"{len(self._trajectory)} poses on trajectory)")
            return response
        begin = time.perf_counter()
        try:
            what = self._export(request.kind, request.path, frames, poses, intrinsics, stamps)
        except (OSError, ValueError) as exc:
            response.message = f"cannot write the {request.kind} to '{request.path}': {exc}"
            return response
        response.success = True
        response.message = (f"wrote {what} from {len(frames)} frames to {request.path} "
                            f"in {time.perf_counter() - begin:.1f} s")
        self.get_logger().info(response.message)
        return response

    def _export(self, kind: str, path: str, frames, poses, k, stamps) -> str:
        if kind == "point_cloud":
            cloud = maps.point_cloud(frames, poses, k, self._voxel, self._cloud_stride)
            maps.write_point_cloud(cloud, path)
            return f"a point cloud of {len(cloud.points)} points"
        if kind == "mesh":
            mesh = maps.tsdf_mesh(frames, poses, k, self._mesh_voxel, self._truncation, self._max_range)
            maps.write_mesh(mesh, path)
            return f"a TSDF mesh of {len(mesh.triangles)} triangles"
        tree = self._octomap(frames, poses, k, stamps)
        if kind == "octomap":
            return f"an OctoMap of {maps.write_octomap(tree, path)} leaves"
        grid, origin = maps.occupancy_grid(tree, self._grid_resolution, self._grid_min_z, self._grid_max_z)
        write_occupancy_grid(grid, origin, self._grid_resolution, path)
        self._grid_pub.publish(self._grid_msg(grid, origin))
        return (f"an occupancy grid of {grid.shape[1]}x{grid.shape[0]} cells ({int((grid == maps.OCCUPIED).sum())} "
                f"occupied, {int((grid == maps.FREE).sum())} free)")

    def _octomap(self, frames, poses, k, stamps):
        """The OctoMap of these frames at these poses, built only when they differ from the last one's. The key is
        what the tree is made of: a frame's images never change once kept (a repeated stamp is refused), so its
        stamp stands for them; a new trajectory, a frame dropped or added, or another camera gives a new key.
        maps.write_octomap leaves the tree as built, so a grid projected after an octomap export is the grid of a
        fresh tree."""
        key = (tuple(stamps), np.asarray(poses).tobytes(), tuple(k))
        if self._octomap_cache is None or self._octomap_cache[0] != key:
            self._octomap_cache = None   # the old tree is freed before the new one is built
            begin = time.perf_counter()
            tree = maps.octomap(frames, poses, k, self._octomap_resolution, self._max_range, self._octomap_stride)
            self.get_logger().info(f"built an OctoMap from {len(frames)} frames in {time.perf_counter() - begin:.1f} s")
            self._octomap_cache = (key, tree)
        return self._octomap_cache[1]

    def destroy_node(self):
        self.get_logger().info(f"received {self._received[0]} colour and {self._received[1]} depth images, "
                               f"paired {self._paired}, kept {len(self._frames)} frames")
        if self._export_dir:
            self._export_all(FilePath(self._export_dir))
        super().destroy_node()

    def _export_all(self, folder: FilePath) -> None:
        frames, poses, intrinsics, stamps = self._posed_frames()
        if not frames:
            self.get_logger().error(f"no maps written to {folder}: no frame has a pose yet")
            return
        for kind, name in (("point_cloud", "cloud.ply"), ("octomap", "octomap.bt"), ("mesh", "mesh.ply"),
                           ("occupancy_grid", "grid.yaml")):
            try:
                what = self._export(kind, str(folder / name), frames, poses, intrinsics, stamps)
                self.get_logger().info(f"wrote {what} to {folder / name}")
            except (OSError, ValueError) as exc:
                self.get_logger().error(f"cannot write the {kind} to {folder / name}: {exc}")


def _path_problem(kind: str, path: str) -> str | None:
    """Why a map of this kind cannot be written under this name, or None."""
    if kind not in PATH_CHECKS:
        return None
    try:
        PATH_CHECKS[kind](path)
    except ValueError as exc:
        return str(exc)
    return None


def main(args=None):
    return run_node(MapBuilderNode, args)


if __name__ == "__main__":
    raise SystemExit(main())
