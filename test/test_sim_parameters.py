"""Parameters set at run time are applied or refused with a reason, never accepted and ignored."""
import time

import pytest
from geometry_msgs.msg import PoseStamped, Twist
from rcl_interfaces.srv import DescribeParameters, SetParameters
from rclpy.parameter import Parameter
from rosgraph_msgs.msg import Clock

from cleanbot_tools.testing import wait_for


def _stamp_s(msg) -> float:
    return msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9


def _set(ros_graph, node, **values):
    request = SetParameters.Request(parameters=[Parameter(k, value=v).to_parameter_msg() for k, v in values.items()])
    return ros_graph.context.call(node, SetParameters, "/sim/set_parameters", request).results


def _clock_rate(clocks, wall_s: float) -> float:
    """Simulated seconds per wall second over the next wall_s seconds."""
    def sim_s():
        return clocks[-1].clock.sec + clocks[-1].clock.nanosec * 1e-9
    start_sim, start_wall = sim_s(), time.monotonic()
    time.sleep(wall_s)
    return (sim_s() - start_sim) / (time.monotonic() - start_wall)


def test_a_read_only_parameter_is_refused_with_the_reason(ros_graph, config_dir):
    ros_graph.start_node("cleanbot_sim", "sim", params_file=config_dir / "sim.yaml", params={"scan_rate_hz": 0.0})
    node = ros_graph.context.node("param_probe")
    (result,) = _set(ros_graph, node, rate_hz=10.0)
    assert not result.successful and "read-only" in result.reason and "rate_hz" in result.reason
    (result,) = _set(ros_graph, node, max_linear_m_s=50.0)          # dynamic, but outside its range
    assert not result.successful and "max_linear_m_s" in result.reason
    described = ros_graph.context.call(node, DescribeParameters, "/sim/describe_parameters",
                                       DescribeParameters.Request(names=["rate_hz", "max_linear_m_s"])).descriptors
    assert described[0].read_only and "restart the node" in described[0].additional_constraints
    assert not described[1].read_only


def test_the_top_speed_set_at_run_time_is_the_speed_driven(ros_graph, config_dir):
    ros_graph.start_node("cleanbot_sim", "sim", params_file=config_dir / "sim.yaml",
                         params={"real_time_factor": 2.0, "scan_rate_hz": 0.0, "cmd_vel_timeout_s": 60.0})
    node = ros_graph.context.node("speed_probe")
    truths = []
    node.create_subscription(PoseStamped, "/ground_truth/pose", truths.append, 1000)
    cmd = node.create_publisher(Twist, "/cmd_vel", 10)
    ros_graph.wait_for(lambda: truths and cmd.get_subscription_count(), 30, "ground truth and cmd_vel")
    (result,) = _set(ros_graph, node, max_linear_m_s=0.05)
    assert result.successful, result.reason
    forward = Twist()
    forward.linear.x = 0.3
    start_x = truths[-1].pose.position.x

    def moving():
        cmd.publish(forward)
        return truths[-1].pose.position.x > start_x + 0.01

    wait_for(moving, 30, "the robot to move")
    begin = truths[-1]
    wait_for(lambda: _stamp_s(truths[-1]) - _stamp_s(begin) > 3.0, 30, "3 s of simulated driving")
    end = truths[-1]
    speed = (end.pose.position.x - begin.pose.position.x) / (_stamp_s(end) - _stamp_s(begin))
    assert speed == pytest.approx(0.05, abs=0.002)   # commanded 0.3, limited to the new top speed


def test_the_real_time_factor_set_at_run_time_paces_the_clock(ros_graph, config_dir):
    ros_graph.start_node("cleanbot_sim", "sim", params_file=config_dir / "sim.yaml",
                         params={"real_time_factor": 1.0, "scan_rate_hz": 0.0})
    node = ros_graph.context.node("rtf_probe")
    clocks = []
    node.create_subscription(Clock, "/clock", clocks.append, 100)
    ros_graph.wait_for(lambda: len(clocks) > 10, 30, "the clock")
    before = _clock_rate(clocks, 2.0)
    (result,) = _set(ros_graph, node, real_time_factor=0.2)
    assert result.successful, result.reason
    time.sleep(0.3)
    after = _clock_rate(clocks, 3.0)
    assert after == pytest.approx(0.2, abs=0.06) and after < 0.5 * before, (before, after)
