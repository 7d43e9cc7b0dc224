"""Two of our nodes talking over cleanbot_msgs types: sim -> /dirt_sensor -> dirt_map -> /dirt_map."""
import numpy as np
from geometry_msgs.msg import PoseStamped, Twist
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from std_srvs.srv import Trigger

from cleanbot_msgs.msg import DirtMap, DirtSensorReading
from cleanbot_tools.testing import wait_for


def test_dirt_map_learns_which_cells_the_simulated_robot_cleaned(ros_graph, config_dir):
    ros_graph.start_node("cleanbot_sim", "sim", params_file=config_dir / "sim.yaml",
                         params={"real_time_factor": 2.0, "seed": 5})
    ros_graph.start_node(
        "cleanbot_dirt",
        "dirt_map",
        "-r",
        "pose:=/ground_truth/pose",
        params_file=config_dir / "dirt_map.yaml",
        params={"use_sim_time": True, "publish_period_s": 0.5},
    )
    node = ros_graph.context.node("dirt_probe")
    readings, maps, poses = [], [], []
    node.create_subscription(DirtSensorReading, "/dirt_sensor", readings.append, 50)
    node.create_subscription(PoseStamped, "/ground_truth/pose", poses.append, 50)
    latched = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL, reliability=ReliabilityPolicy.RELIABLE)
    node.create_subscription(DirtMap, "/dirt_map", maps.append, latched)
    cmd = node.create_publisher(Twist, "/cmd_vel", 10)
    end_traversal = node.create_client(Trigger, "/dirt_map/end_traversal")

    ros_graph.wait_for(lambda: poses and maps, 30, "ground truth and a first dirt map")
    start_x = poses[-1].pose.position.x
    forward = Twist()
    forward.linear.x = 0.3

    def driven() -> bool:
        cmd.publish(forward)
        return poses[-1].pose.position.x > start_x + 1.0

    wait_for(driven, 30, "the robot to drive 1 m along +x")
    cmd.publish(Twist())
    assert sum(r.count for r in readings) > 0, "the dirt sensor counted nothing while driving over dirt"
    assert all(r.interval_s > 0 for r in readings)

    ros_graph.wait_for(lambda: end_traversal.wait_for_service(timeout_sec=0.1), 10, "the end_traversal service")
    future = end_traversal.call_async(Trigger.Request())
    wait_for(future.done, 10, "end_traversal to answer")
    assert future.result().success
    count_before = len(maps)
    wait_for(lambda: len(maps) > count_before, 10, "a dirt map published after the traversal")

    dirt_map = maps[-1]
    assert (dirt_map.info.width, dirt_map.info.height) == (80, 60)
    assert dirt_map.info.resolution == np.float32(0.10)
    cleaned = np.array([t.sec > 0 or t.nanosec > 0 for t in dirt_map.last_cleaned]).reshape(60, 80)
    rows, cols = np.nonzero(cleaned)
    # The robot started at (1.0, 1.0) facing +x with a 0.30 m unit: cells around y = 1.0 from x = 1.0 on.
    assert cleaned[10, 12:19].all()
    assert rows.min() >= 8 and rows.max() <= 11 and cols.min() >= 9
    assert not cleaned[30:].any()
