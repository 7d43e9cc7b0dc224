"""An unexpected exception in a callback is logged with its context and dropped; the node keeps serving."""
import math

from std_msgs.msg import Float64
from std_srvs.srv import Trigger

from cleanbot_tools.guarded_node import GuardedNode
from cleanbot_tools.testing import wait_for


class _Fragile(GuardedNode):
    """Takes the square root of every number it hears; a negative one raises (math domain error)."""

    def __init__(self, context):
        super().__init__("fragile", context=context)
        self.roots = []
        self.create_subscription(Float64, "numbers", lambda msg: self.roots.append(math.sqrt(msg.data)), 10)
        self.create_service(Trigger, "~/explode", self._explode)

    def _explode(self, _request, _response):
        raise RuntimeError("the service broke")


def test_a_failing_subscription_drops_only_that_message(ros_context):
    fragile = ros_context.add(_Fragile(ros_context.context))
    probe = ros_context.node("numbers_probe")
    publisher = probe.create_publisher(Float64, "numbers", 10)
    wait_for(lambda: publisher.get_subscription_count() > 0, 10, "the fragile node's subscription")
    for value in (4.0, -1.0, -2.0, 9.0):
        publisher.publish(Float64(data=value))
    wait_for(lambda: len(fragile.roots) == 2, 10, "the two good numbers")
    assert fragile.roots == [2.0, 3.0]
    assert fragile.unexpected_errors == {"a message on 'numbers': ValueError": 2}


def test_a_failing_service_answers_with_the_reason_and_serves_again(ros_context):
    fragile = ros_context.add(_Fragile(ros_context.context))
    probe = ros_context.node("service_probe")
    for _ in range(2):
        response = ros_context.call(probe, Trigger, "/fragile/explode", Trigger.Request())
        assert not response.success
        assert "RuntimeError: the service broke" in response.message
    assert fragile.unexpected_errors["a request to '~/explode': RuntimeError"] == 2
