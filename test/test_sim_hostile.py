"""The simulator against hostile input: bad commands, requests and parameter changes are refused with a reason,
change nothing, and the simulator answers the next good input correctly."""
import math

import numpy as np
import pytest
from geometry_msgs.msg import PoseStamped, Twist
from rcl_interfaces.msg import Parameter as ParameterMsg
from rcl_interfaces.msg import ParameterType, ParameterValue
from rcl_interfaces.srv import SetParameters
from rclpy.parameter import Parameter
from rosgraph_msgs.msg import Clock
from std_srvs.srv import Trigger

from cleanbot_msgs.srv import GetDirtMap, SetSeed, SpreadDirt
from cleanbot_tools.stamps import stamp_to_s
from cleanbot_tools.testing import wait_for
from helpers import CONFIG


def _speed_over_a_second(truths: list) -> float:
    """The robot's speed along x over the next simulated second of ground-truth poses (m/s)."""
    start = truths[-1]
    start_s = stamp_to_s(start.header.stamp)
    wait_for(lambda: stamp_to_s(truths[-1].header.stamp) - start_s > 1.0, 20, "1 s of driving")
    end = truths[-1]
    return (end.pose.position.x - start.pose.position.x) / (stamp_to_s(end.header.stamp) - start_s)


def test_the_simulator_survives_every_kind_of_bad_input_and_answers_the_next_good_one(ros_graph):
    sim = ros_graph.start_node("cleanbot_sim", "sim", params_file=CONFIG / "sim.yaml",
                               params={"real_time_factor": 2.0, "scan_rate_hz": 0.0, "cmd_vel_timeout_s": 60.0})
    ctx = ros_graph.context
    node = ctx.node("hostile_probe")
    clocks, truths = [], []
    node.create_subscription(Clock, "/clock", clocks.append, 100)
    node.create_subscription(PoseStamped, "/ground_truth/pose", truths.append, 1000)
    cmd = node.create_publisher(Twist, "/cmd_vel", 10)
    ros_graph.wait_for(lambda: clocks and truths and cmd.get_subscription_count(), 30, "the simulator")

    def floor() -> tuple[np.ndarray, float, float]:
        """The ground truth's dirt per cell, the floor's total rate (specks per second) and the time it is of."""
        grid = ctx.call(node, GetDirtMap, "/ground_truth/dirt", GetDirtMap.Request()).map
        return np.array(grid.expected_dirt), float(np.sum(grid.rate_per_s)), stamp_to_s(grid.header.stamp)

    def unchanged_since(before) -> None:
        """Nothing but Eq. 6.1's arrivals since `before` (dirt falls all the time): no cell lost dirt, and the
        floor gained no more than the arrivals over the elapsed time allow (5 sigma)."""
        (then, rate, then_s), (now, _, now_s) = before, floor()
        expected = rate * (now_s - then_s)
        assert (now >= then).all() and now.sum() - then.sum() <= expected + 5 * math.sqrt(expected) + 1, \
            (now.sum() - then.sum(), expected)

    def spread(**fields) -> SpreadDirt.Response:
        return ctx.call(node, SpreadDirt, "/sim/spread_dirt", SpreadDirt.Request(**fields))

    def still_good(kind: str) -> None:
        """Alive, the clock runs, and a good request does exactly what it says."""
        assert sim.is_running(), kind
        seen = len(clocks)
        wait_for(lambda: len(clocks) > seen + 5, 10, f"the clock to run after {kind}")
        before = floor()
        response = spread(x_m=[2.05], y_m=[3.05], amount=[7])
        assert response.success and response.specks_added == 7, (kind, response.message)
        after, _, _ = floor()
        cell = int(np.argmax(after - before[0]))
        assert 7 <= after[cell] - before[0][cell] <= 8, kind    # 7, and the odd speck falling at 0.5 an hour
        unchanged_since((before[0] + np.eye(1, len(after), cell)[0] * 7, *before[1:]))

    def refused(kind: str, response, why: str) -> None:
        assert not response.success and why in response.message, (kind, response.message)

    def twist(v, w=0.0) -> Twist:
        msg = Twist()
        msg.linear.x, msg.angular.z = v, w
        return msg

    # 1-3. commands: NaN, infinite (ignored, the robot stays), huge (clamped to the top speed)
    for kind, command in (("a NaN command", twist(math.nan)), ("an infinite turn", twist(0.0, math.inf)),
                          ("a NaN turn with a speed", twist(0.2, math.nan))):
        x = truths[-1].pose.position.x
        cmd.publish(command)
        sim.wait_for_output("ignored /cmd_vel with non-finite values", 10)
        still_good(kind)
        assert truths[-1].pose.position.x == pytest.approx(x, abs=1e-9), kind
    cmd.publish(twist(1e300))
    wait_for(lambda: truths[-1].pose.position.x > 1.05, 30, "the robot to move on a huge command")
    speed = _speed_over_a_second(truths)
    assert speed <= 0.5 + 1e-6, speed           # max_linear_m_s of config/sim.yaml
    cmd.publish(twist(0.0))

    def stopped():   # the unit cleans while the robot slows down: count the dirt once it stands
        recent = truths[-10:]
        return len(recent) == 10 and len({round(t.pose.position.x, 9) for t in recent}) == 1
    wait_for(stopped, 20, "the robot to stand")
    still_good("a huge command")

    # 4-8. spread_dirt: outside the map, NaN points, mismatched lists, bad and absurd times
    total = floor()
    refused("a point outside", spread(x_m=[50.0], y_m=[1.0], amount=[3]), "outside the dirt map")
    refused("a NaN point", spread(x_m=[math.nan], y_m=[1.0], amount=[3]), "outside the dirt map")
    refused("an infinite point", spread(x_m=[1.0], y_m=[-math.inf], amount=[3]), "outside the dirt map")
    refused("lists of different lengths", spread(x_m=[1.0, 2.0], y_m=[1.0], amount=[3]), "same length")
    for advance in (math.nan, -1.0, math.inf):
        refused(f"advance_time_s {advance}", spread(advance_time_s=advance), "advance_time_s must be")
    refused("more pollution than a generator can draw", spread(advance_time_s=1e300), "ask for less time")
    unchanged_since(total)     # a refused spread_dirt changed nothing
    still_good("bad spread_dirt requests")

    # 9. set_seed out of range
    for seed in (-1, 2**31, 2**62):
        response = ctx.call(node, SetSeed, "/sim/set_seed", SetSeed.Request(seed=seed))
        assert not response.success and "seed must be in" in response.message
    still_good("bad seeds")

    # 10-12. parameters: read-only, out of range, wrong type, unknown
    def set_parameters(*parameters):
        return ctx.call(node, SetParameters, "/sim/set_parameters",
                        SetParameters.Request(parameters=list(parameters))).results

    wrong_type = ParameterMsg(name="max_linear_m_s", value=ParameterValue(type=ParameterType.PARAMETER_STRING,
                                                                           string_value="fast"))
    for kind, parameter, why in (
            ("a read-only parameter", Parameter("rate_hz", value=1000.0).to_parameter_msg(), "read-only"),
            ("a speed out of range", Parameter("max_linear_m_s", value=-1.0).to_parameter_msg(), "max_linear_m_s"),
            ("a real-time factor out of range", Parameter("real_time_factor", value=1e9).to_parameter_msg(),
             "real_time_factor"),
            ("a speed of the wrong type", wrong_type, "Wrong parameter type"),
    ):
        (result,) = set_parameters(parameter)
        assert not result.successful and why in result.reason, (kind, result.reason)
    (result,) = set_parameters(Parameter("no_such_parameter", value=1.0).to_parameter_msg())
    assert not result.successful
    still_good("bad parameter changes")

    # 13. reset in a burst: the robot is back at the start each time, the clock goes on
    before_s = stamp_to_s(truths[-1].header.stamp)
    for _ in range(5):
        assert ctx.call(node, Trigger, "/sim/reset", Trigger.Request()).success
    wait_for(lambda: stamp_to_s(truths[-1].header.stamp) > before_s + 0.1, 10, "poses after the resets")
    assert truths[-1].pose.position.x == pytest.approx(1.0) and truths[-1].pose.position.y == pytest.approx(1.0)
    still_good("resets in a burst")

    # The next good command drives as commanded.
    cmd.publish(twist(0.3))
    wait_for(lambda: truths[-1].pose.position.x > 1.1, 30, "the robot to drive after it all")
    assert _speed_over_a_second(truths) == pytest.approx(0.3, abs=0.01)
    assert "Traceback" not in sim.output() and "unexpected error" not in sim.output()
    assert sim.stop() == 0
