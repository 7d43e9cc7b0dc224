"""An unexpected exception in a callback is logged with its context and dropped; the node keeps serving."""
import math
import time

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


class _Slow(GuardedNode):
    """A timer whose tick takes half a second: what a stopping node must wait for before it is destroyed."""

    def __init__(self, context):
        super().__init__("slow", context=context)
        self.ticks_started, self.ticks_ended = 0, 0
        self.create_timer(0.05, self._tick)

    def _tick(self):
        self.ticks_started += 1
        time.sleep(0.5)
        self.ticks_ended += 1


def test_wait_until_idle_waits_for_a_running_callback(ros_context):
    slow = ros_context.add(_Slow(ros_context.context))
    wait_for(lambda: slow.ticks_started > slow.ticks_ended, 10, "a tick to be running")
    assert not slow.wait_until_idle(0.0)   # a tick is running: not idle at once
    ros_context.executor.remove_node(slow)   # no new ticks, as run_node stops spinning before it waits
    assert slow.wait_until_idle(5.0)
    assert slow.ticks_started == slow.ticks_ended


def test_a_callback_that_starts_after_the_stop_request_does_nothing(ros_context):
    # A worker thread may start a dispatched tick after run_node found the node idle and went on to destroy it.
    fragile = ros_context.add(_Fragile(ros_context.context))
    fragile.stop_requested.set()
    heard = []
    late_tick = fragile.guarded(lambda: heard.append("tick"), "a timer tick")
    assert late_tick() is None
    assert heard == []
    serve = fragile._guarded_service(lambda request, response: Trigger.Response(success=True, message="served"),
                                     "~/explode")
    response = serve(Trigger.Request(), Trigger.Response())
    assert not response.success and response.message == "the node is stopping"
    assert fragile.wait_until_idle(0.0)
