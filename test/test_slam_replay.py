"""SLAM over topics on the 100 real TUM frames: bag_player (folder, and a ROS 1 bag in the TUM layout) ->
rgbd_frontend -> graph_backend -> a saved TUM trajectory, scored with the benchmark's ATE."""
import pytest
from std_srvs.srv import Trigger

from cleanbot_msgs.srv import SaveTrajectory
from cleanbot_slam.evaluation import absolute_trajectory_error
from cleanbot_slam.frontend import PinholeIntrinsics
from cleanbot_tools.testing import wait_for
from cleanbot_tools.tum import load_depth, load_rgb, read_tum_folder, read_tum_trajectory
from helpers import CONFIG

FR1 = PinholeIntrinsics(517.306408, 516.469215, 318.643040, 255.313989)
FOLDER = ("tum", "rgbd_dataset_freiburg1_xyz_first100")


def _tum_bag_from_folder(folder, path):
    """A ROS 1 bag with the TUM topics and types, written from the folder's frames."""
    from cleanbot_sim.tum_bag import TumBagWriter
    with TumBagWriter(path, "lz4") as bag:
        for frame in read_tum_folder(folder):
            bag.write_frame(frame.depth_stamp_s, load_rgb(frame.rgb_path), load_depth(frame.depth_path), FR1,
                            "openni_rgb_optical_frame")
    return path


def _ros2_bag_from_ros1_bag(ros1_bag, path, storage):
    """The same messages in a ROS 2 bag (sqlite3 or mcap), as `ros2 bag record` of the TUM topics would write."""
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import Stores, get_typestore

    from cleanbot_slam.replay import bag_messages
    store = get_typestore(Stores.ROS2_JAZZY)
    plugin = {"sqlite3": StoragePlugin.SQLITE3, "mcap": StoragePlugin.MCAP}[storage]
    connections = {}
    with Writer(path, version=9, storage_plugin=plugin) as writer:
        for message in bag_messages(ros1_bag):
            if message.topic not in connections:
                connections[message.topic] = writer.add_connection(message.topic, message.msgtype, typestore=store)
            writer.write(connections[message.topic], int(round(message.stamp_s * 1e9)), message.cdr)
    return path


@pytest.fixture(scope="module")
def ros1_bag(shared_data_dir, tmp_path_factory):
    """The folder's frames as a ROS 1 bag, written once for the module: the ros1_bag, both ros2 and the truncated-bag
    tests read it (seconds of PNG decoding and lz4 each time it was written per test); none of them changes it."""
    path = tmp_path_factory.mktemp("bag") / "fr1_xyz_first100.bag"
    return _tum_bag_from_folder(shared_data_dir.joinpath(*FOLDER), path)


def _replay_source(source, folder, request, tmp_path):
    """The path bag_player replays for this source: the folder, the ROS 1 bag, or a ROS 2 bag made from it."""
    if source == "folder":
        return folder
    bag = request.getfixturevalue("ros1_bag")   # only the bag sources pay for writing it
    if source == "ros1_bag":
        return bag
    return _ros2_bag_from_ros1_bag(bag, tmp_path / f"fr1_xyz_first100_{source}", source[5:])


@pytest.mark.parametrize("source", ["folder", "ros1_bag", "ros2_sqlite3", "ros2_mcap"])
def test_replayed_real_frames_give_a_trajectory_within_3_cm_ate(ros_graph, shared_data_dir, tmp_path, source,
                                                              request):
    folder = shared_data_dir.joinpath(*FOLDER)
    path = _replay_source(source, folder, request, tmp_path)
    ros_graph.start_node("cleanbot_slam", "graph_backend", params_file=CONFIG / "graph_backend.yaml",
                         params={"robust_kernel": "huber", "kernel_parameter": 1.0})
    # Reliable, as for every bag replay: a best-effort frontend that loses a frame (here the first of the mcap
    # replay, on a loaded machine) leaves the lock-step player waiting 30 s for its update, and the test fails.
    ros_graph.start_node("cleanbot_slam", "rgbd_frontend", params_file=CONFIG / "rgbd_frontend.yaml",
                         params={"sensor_reliability": "reliable"})
    # The probe's participant is discovered while the frames replay, not after, when the services are called.
    node = ros_graph.context.node("slam_probe")
    player = ros_graph.start_node("cleanbot_slam", "bag_player", params_file=CONFIG / "bag_player.yaml",
                                  params={"source": str(path), "lock_step": True, "camera": "freiburg1"})
    frames = len(read_tum_folder(folder))   # the colour frames with a depth image within 0.02 s
    ros_graph.wait_for(lambda: not player.is_running(), 240, "the replay to finish")
    assert player.process.returncode == 0, player.output()
    assert f"replay finished: {frames} colour frames" in player.output()
    assert ros_graph.context.call(node, Trigger, "/graph_backend/optimize", Trigger.Request(), 60).success
    target = tmp_path / "trajectory.txt"
    saved = ros_graph.context.call(node, SaveTrajectory, "/graph_backend/save_trajectory",
                                   SaveTrajectory.Request(path=str(target)))
    assert saved.success and saved.pose_count == frames, saved.message
    ate = absolute_trajectory_error(*read_tum_trajectory(folder / "groundtruth.txt"), *read_tum_trajectory(target))
    assert ate.pairs >= frames - 2
    assert ate.rmse_m < 0.03, ate.rmse_m


def test_a_truncated_bag_is_a_clear_error(ros_graph, ros1_bag, tmp_path):
    truncated = tmp_path / "truncated.bag"
    truncated.write_bytes(ros1_bag.read_bytes()[: ros1_bag.stat().st_size // 2])
    player = ros_graph.start_node("cleanbot_slam", "bag_player", params_file=CONFIG / "bag_player.yaml",
                                  params={"source": str(truncated), "wait_for_subscribers": 0})
    wait_for(lambda: not player.is_running(), 60, "the player to stop")
    assert player.process.returncode != 0
    assert "Traceback" not in player.output()
    assert "truncated" in player.output() or "cannot read bag" in player.output()
