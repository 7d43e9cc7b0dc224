"""dirt_map against hostile input: every kind of bad pose, reading and request is refused with a reason, changes
nothing, and the node goes on learning from the next good input."""
import math
import re

import numpy as np
from geometry_msgs.msg import PoseStamped
from rclpy.qos import QoSProfile, ReliabilityPolicy
from std_srvs.srv import Trigger

from cleanbot_dirt.poisson_dirt_map import PoissonDirtMap
from cleanbot_msgs.msg import DirtSensorReading
from cleanbot_msgs.srv import ExportMap
from cleanbot_tools.stamps import s_to_stamp
from cleanbot_tools.testing import wait_for
from helpers import CONFIG

DEEP = QoSProfile(depth=5000, reliability=ReliabilityPolicy.RELIABLE)


class Robot:
    """Drives a straight line along y = 1.05 and sends what a simulator would, with hostile messages in between."""

    def __init__(self, ros_graph, process):
        self.ros_graph, self.process = ros_graph, process
        self.node = ros_graph.context.node("hostile_feed")
        self.poses = self.node.create_publisher(PoseStamped, "/pose", DEEP)
        self.readings = self.node.create_publisher(DirtSensorReading, "/dirt_sensor", DEEP)
        ros_graph.wait_for(lambda: self.poses.get_subscription_count() and self.readings.get_subscription_count(),
                           30, "dirt_map's subscriptions")
        self.t, self.x, self.sent = 0.0, 1.0, 0

    def pose_msg(self, t, x, y=1.05, frame="map", qz=0.0, qw=1.0):
        msg = PoseStamped()
        msg.header.frame_id = frame
        msg.header.stamp = s_to_stamp(t) if t >= 0 else s_to_stamp(0.0)
        if t < 0:
            msg.header.stamp.sec = -5
        msg.pose.position.x, msg.pose.position.y = x, y
        msg.pose.orientation.z, msg.pose.orientation.w = qz, qw
        return msg

    def reading_msg(self, t, interval, count=1):
        msg = DirtSensorReading(count=count, interval_s=interval)
        msg.header.frame_id = "base_link"
        if t >= 0:
            msg.header.stamp = s_to_stamp(t)
        else:
            msg.header.stamp.sec = -5
        return msg

    def drive(self, seconds=0.4):
        """Good input: poses at 50 Hz at 0.3 m/s and a reading every 0.1 s."""
        for k in range(1, int(round(seconds * 50)) + 1):
            self.x += 0.006
            self.poses.publish(self.pose_msg(self.t + 0.02 * k, self.x))
            if k % 5 == 0:
                self.readings.publish(self.reading_msg(self.t + 0.02 * k, 0.1, 2))
                self.sent += 1
        self.t += seconds

    def export(self, path, kind="dirt_map") -> ExportMap.Response:
        return self.ros_graph.context.call(self.node, ExportMap, "/dirt_map/export",
                                           ExportMap.Request(kind=kind, path=str(path)))

    def report(self):
        """(readings used, {problem kind: count}) from the node's own account."""
        message = self.export(self.ros_graph.log_dir / "progress.npz").message
        used = int(re.search(r"(\d+) dirt readings used", message).group(1))
        dropped = message.split("dropped: ", 1)[1].rstrip(")")
        kinds = {} if dropped == "none" else {k: int(n) for k, n in re.findall(r"([a-z ]+) (\d+)(?:, |$)", dropped)}
        return used, kinds


def test_dirt_map_survives_every_kind_of_bad_input_and_keeps_learning(ros_graph, tmp_path):
    process = ros_graph.start_node("cleanbot_dirt", "dirt_map", params_file=CONFIG / "dirt_map.yaml",
                                   params={"publish_period_s": 0.2, "max_count_rate_per_s": 10000.0})
    robot = Robot(ros_graph, process)
    robot.drive()
    wait_for(lambda: robot.report()[0] == robot.sent, 30, "the first good readings")

    def hostile(kind: str, expected_problem: str | None, log_text: str | None, send):
        before_used, before_kinds = robot.report()
        send()
        robot.drive()          # the next good input
        def settled():
            used, kinds = robot.report()
            return used == robot.sent and (expected_problem is None or
                                           kinds.get(expected_problem, 0) > before_kinds.get(expected_problem, 0))
        wait_for(settled, 30, f"dirt_map to go on after {kind}", lambda: str(robot.report()) + process.output())
        if log_text:
            process.wait_for_output(log_text, 10)
        assert process.is_running(), kind

    t = lambda dt=0.01: robot.t + dt  # noqa: E731  a stamp just after the latest good one
    poses, readings = robot.poses.publish, robot.readings.publish
    hostile("a NaN pose", "bad pose", "NaN, infinite or negative",
            lambda: poses(robot.pose_msg(t(), math.nan)))
    hostile("an infinite pose", "bad pose", None, lambda: poses(robot.pose_msg(t(), robot.x, math.inf)))
    hostile("a pose in another frame", "pose in another frame", "pose in frame 'odom', the dirt map is in 'map'",
            lambda: poses(robot.pose_msg(t(), robot.x, frame="odom")))
    hostile("a pose without a frame", "pose in another frame", None,
            lambda: poses(robot.pose_msg(t(), robot.x, frame="")))
    hostile("a pose from the past", "pose out of order", "is older than the latest",
            lambda: poses(robot.pose_msg(t(-1.0), robot.x)))
    hostile("a pose with a zero quaternion", None, None,
            lambda: poses(robot.pose_msg(t(), robot.x, qz=0.0, qw=0.0)))
    hostile("a reading with a NaN interval", "bad interval", "interval_s nan",
            lambda: readings(robot.reading_msg(t(), math.nan)))
    hostile("a reading with a negative interval", "bad interval", None,
            lambda: readings(robot.reading_msg(t(), -0.1)))
    hostile("a reading with an infinite interval", "bad interval", None,
            lambda: readings(robot.reading_msg(t(), math.inf)))
    hostile("a reading with a negative stamp", "bad stamp", "not a finite, non-negative time",
            lambda: readings(robot.reading_msg(-1.0, 0.1)))
    hostile("a reading from the past", "reading out of order", "is not after the previous reading",
            lambda: readings(robot.reading_msg(t(-1.0), 0.1)))
    hostile("a reading reaching back a day", "overlapping interval", "reaches back into the previous",
            lambda: readings(robot.reading_msg(t(0.05), 86400.0)))
    hostile("a count no sensor can give", "implausible count", "max_count_rate_per_s",
            lambda: readings(robot.reading_msg(t(0.05), 0.05, 2**32 - 1)))

    def teleport():   # the pose jumps 30 m and back within the next reading's interval, which is then a gap
        poses(robot.pose_msg(t(0.005), robot.x + 30.0))
        poses(robot.pose_msg(t(0.01), robot.x))
        robot.sent -= 1
    hostile("a pose jump", "pose jump", "(a gap: no cells cleaned)", teleport)

    for kind, path, why in (("point_cloud", tmp_path / "x.ply", "exports kind 'dirt_map'"),
                            ("dirt_map", "", "no path given"),
                            ("dirt_map", "/proc/dirt_map.npz", "cannot write"),
                            ("dirt_map", tmp_path, "cannot write")):
        response = robot.export(path, kind)
        assert not response.success and why in response.message, (kind, path, response.message)
    for _ in range(3):   # traversals ended in a burst, one of them empty
        ros_graph.context.call(robot.node, Trigger, "/dirt_map/end_traversal", Trigger.Request())
    robot.drive(1.0)
    wait_for(lambda: robot.report()[0] == robot.sent, 30, "the readings after the requests")

    # What was learned is what the good input taught: the lane along y = 1.05, nothing else.
    assert ros_graph.context.call(robot.node, Trigger, "/dirt_map/end_traversal", Trigger.Request()).success
    assert robot.export(tmp_path / "final.npz").success
    cleaned = np.isfinite(PoissonDirtMap.load(tmp_path / "final.npz").last_cleaned_s)
    rows, cols = np.nonzero(cleaned)
    assert set(rows) <= {9, 10, 11} and cols.min() >= 9 and cols.max() <= int(robot.x / 0.1) + 2
    lane = cleaned[10, 11:int(robot.x / 0.1) - 1]
    assert lane.mean() > 0.9, lane     # the gap of the pose jump is 3 cm of a 10 cm cell
    assert "Traceback" not in process.output() and "unexpected error" not in process.output()
    assert process.stop() == 0
