"""map -> odom for the simulator alone: composed with odom -> base_link from /tf it is the ground-truth pose."""
import math

import numpy as np
import pytest
from geometry_msgs.msg import PoseStamped, Twist
from tf2_msgs.msg import TFMessage

from cleanbot_tools.testing import wait_for
from cleanbot_tools.transforms import pose_to_matrix, transform_to_matrix


def _stamp(header) -> int:
    return header.stamp.sec * 1_000_000_000 + header.stamp.nanosec


def _start(ros_graph, config_dir, **params):
    ros_graph.start_node("cleanbot_sim", "sim", params_file=config_dir / "sim.yaml",
                         params={"real_time_factor": 2.0, "scan_rate_hz": 0.0, "cmd_vel_timeout_s": 60.0,
                                 **{f"odom_alpha{i}": 0.2 for i in range(1, 5)}, **params})
    node = ros_graph.context.node("tf_probe")
    tfs, truths = [], []
    node.create_subscription(TFMessage, "/tf", tfs.append, 500)
    node.create_subscription(PoseStamped, "/ground_truth/pose", truths.append, 500)
    cmd = node.create_publisher(Twist, "/cmd_vel", 10)
    ros_graph.wait_for(lambda: tfs and truths and cmd.get_subscription_count(), 30, "/tf, ground truth, cmd_vel")
    twist = Twist()
    twist.linear.x, twist.angular.z = 0.3, 0.5
    start_x = truths[-1].pose.position.x

    def driven():
        cmd.publish(twist)
        return abs(truths[-1].pose.position.x - start_x) > 0.5

    wait_for(driven, 60, "the robot to drive half a metre")
    return list(tfs), list(truths)


def _by_stamp(tfs, parent, child):
    return {_stamp(t.header): transform_to_matrix(t.transform) for msg in tfs for t in msg.transforms
            if t.header.frame_id == parent and t.child_frame_id == child}


def test_map_to_odom_from_the_ground_truth_closes_the_tf_tree(ros_graph, config_dir):
    tfs, truths = _start(ros_graph, config_dir, publish_map_to_odom=True)
    map_odom, odom_base = _by_stamp(tfs, "map", "odom"), _by_stamp(tfs, "odom", "base_link")
    pairs = [(t, map_odom[_stamp(t.header)] @ odom_base[_stamp(t.header)]) for t in truths
             if _stamp(t.header) in map_odom and _stamp(t.header) in odom_base]
    assert len(pairs) > 20
    for truth, composed in pairs:
        expected = pose_to_matrix(truth.pose)
        assert np.allclose(composed[:3, 3], expected[:3, 3], atol=1e-6)
        assert np.allclose(composed[:3, :3], expected[:3, :3], atol=1e-6)
    # With noisy odometry, odom drifts from the map: map -> odom is not a constant offset.
    first, last = map_odom[min(map_odom)], map_odom[max(map_odom)]
    drift = math.hypot(*(last[:2, 3] - first[:2, 3]))
    assert drift > 1e-4


def test_map_to_odom_is_left_to_localisation_by_default(ros_graph, config_dir):
    tfs, _truths = _start(ros_graph, config_dir)
    assert _by_stamp(tfs, "odom", "base_link")
    assert not _by_stamp(tfs, "map", "odom")


@pytest.mark.parametrize("unused", [None])
def test_the_main_graph_publishes_map_to_odom_for_the_simulator_alone(unused):
    from cleanbot_tools.graph import load_graph
    from helpers import CONFIG
    sim = next(n for n in load_graph(CONFIG / "graphs" / "main.yaml").nodes if n.name == "sim")
    assert sim.parameter_values["publish_map_to_odom"] is True
