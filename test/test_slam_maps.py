"""Maps over topics from the 100 real TUM frames: bag_player -> rgbd_frontend -> graph_backend (online, iSAM2)
-> map_builder, which writes the point cloud, OctoMap, TSDF mesh and occupancy grid at the SLAM poses, publishes
map/cloud, and whose OctoMap has the desk occupied and the space in front of the camera free."""
import numpy as np
from nav_msgs.msg import OccupancyGrid, Path
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import PointCloud2

from cleanbot_msgs.srv import ExportMap
from cleanbot_slam.frontend import PinholeIntrinsics
from cleanbot_slam.maps import frame_points, occupancy_at
from cleanbot_tools.tum import load_depth, load_rgb, read_tum_folder
from helpers import CONFIG

FR1 = PinholeIntrinsics(517.306408, 516.469215, 318.643040, 255.313989)
LATCHED = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL, reliability=ReliabilityPolicy.RELIABLE)


def test_maps_from_the_replayed_frames_at_the_slam_poses(ros_graph, shared_data_dir, tmp_path):
    import octomap as om
    import open3d as o3d
    folder = shared_data_dir / "tum" / "rgbd_dataset_freiburg1_xyz_first100"
    ros_graph.start_node("cleanbot_slam", "graph_backend", params_file=CONFIG / "graph_backend.yaml",
                         params={"mode": "online", "robust_kernel": "huber", "kernel_parameter": 1.0})
    builder = ros_graph.start_node("cleanbot_slam", "map_builder", params_file=CONFIG / "map_builder.yaml",
                                   params={"cloud_period_s": 5.0, "grid_min_z_m": 0.3, "grid_max_z_m": 3.0,
                                           # every replayed frame in the map: best effort may drop some on a
                                           # loaded machine
                                           "sensor_reliability": "reliable"})
    ros_graph.start_node("cleanbot_slam", "rgbd_frontend", params_file=CONFIG / "rgbd_frontend.yaml",
                         params={"sensor_reliability": "reliable"})
    node = ros_graph.context.node("map_probe")
    clouds, paths, grids = [], [], []
    node.create_subscription(PointCloud2, "/map/cloud", clouds.append, LATCHED)
    node.create_subscription(Path, "/trajectory", paths.append, LATCHED)
    node.create_subscription(OccupancyGrid, "/map/grid", grids.append, LATCHED)
    player = ros_graph.start_node("cleanbot_slam", "bag_player", params_file=CONFIG / "bag_player.yaml",
                                  params={"source": str(folder), "lock_step": True, "camera": "freiburg1",
                                          "wait_for_subscribers": 2})   # the frontend and the map builder
    frames = read_tum_folder(folder)
    ros_graph.wait_for(lambda: not player.is_running(), 240, "the replay to finish")
    # It ended by itself: stopped, not dead, for the waits below (one of them failed on the finished player when the
    # map builder's 5-s cloud had not come out before the replay's end).
    assert player.stop() == 0, player.output()
    # online mode: the trajectory follows every frame, without asking for an optimisation
    ros_graph.wait_for(lambda: paths and len(paths[-1].poses) == len(frames), 30, "the whole online trajectory")
    ros_graph.wait_for(lambda: clouds and clouds[-1].width > 10000, 30, "a point cloud on map/cloud")
    assert clouds[-1].header.frame_id == "map" and clouds[-1].point_step == 16

    def ask(kind, path, timeout_s=180):
        return ros_graph.context.call(node, ExportMap, "/map_builder/export_map",
                                      ExportMap.Request(kind=kind, path=str(path)), timeout_s)

    def export(kind, path):
        response = ask(kind, path)
        assert response.success, response.message
        assert f"from {len(frames)} frames" in response.message, response.message
        return response

    # The trajectory can be complete before map_builder has taken the last images out of its queue (on a loaded
    # machine 91 of 95 were in when the first export came): wait until its map holds every replayed frame.
    def holds_every_frame() -> bool:
        response = ask("point_cloud", tmp_path / "cloud.ply")
        return response.success and f"from {len(frames)} frames" in response.message

    ros_graph.wait_for(holds_every_frame, 60, "map_builder to hold every replayed frame")
    assert len(o3d.io.read_point_cloud(str(tmp_path / "cloud.ply")).points) > 10000
    export("mesh", tmp_path / "mesh.ply")
    assert len(o3d.io.read_triangle_mesh(str(tmp_path / "mesh.ply")).triangles) > 1000
    export("octomap", tmp_path / "map.bt")
    tree = om.OcTree(str(tmp_path / "map.bt").encode())
    # The map is the first camera's frame (no odometry on the handheld sequence): the desk surface at the image
    # centre of frame 0 is occupied, the point half-way to it free.
    points, _ = frame_points(load_depth(frames[0].depth_path), load_rgb(frames[0].rgb_path), FR1, stride=1)
    surface = points[np.argmin(np.hypot(points[:, 0], points[:, 1]))]
    assert occupancy_at(tree, surface) == "occupied"
    assert occupancy_at(tree, 0.5 * surface) == "free"
    # Without odometry the map's z axis is the first camera's view direction: the grid is the view seen from
    # behind the camera, the band 0.3-3 m deep holding the desk.
    export("occupancy_grid", tmp_path / "grid.yaml")
    assert (tmp_path / "grid.pgm").stat().st_size > 100
    ros_graph.wait_for(lambda: grids, 10, "map/grid")
    assert {-1, 0, 100} <= set(grids[-1].data)
    bad = ask("voxels", tmp_path / "x", 30)
    assert not bad.success and "kind must be one of" in bad.message
    bad = ask("octomap", tmp_path / "map.txt", 60)
    assert not bad.success and ".bt" in bad.message
    # The ray casting (seconds) ran once: the grid came from the octomap export's tree, the refused requests built
    # nothing.
    assert builder.output().count("built an OctoMap") == 1, builder.output()
