"""The test harness's service call: a repeatable request whose answer is lost is asked again, one that is not
repeatable is sent once. The lost answer is made certain: the server answers the first request only after the
harness has given up on it (rclpy's server can drop an answer to a client it has not matched yet)."""
import threading
import time

import pytest
from rcl_interfaces.msg import SetParametersResult
from rcl_interfaces.srv import SetParameters
from rclpy.callback_groups import ReentrantCallbackGroup
from std_srvs.srv import Trigger

from cleanbot_tools.testing import ANSWER_RETRY_S, RosTestContext


@pytest.fixture
def context(ros_domain_id):
    context = RosTestContext(ros_domain_id)
    yield context
    context.shutdown()


def _late_first_answer_server(context, service_type, name, answer):
    """A service that answers its first request 1.5 x ANSWER_RETRY_S late and every later one at once; the list
    it returns counts the requests."""
    requests, lock = [], threading.Lock()

    def serve(_request, response):
        with lock:
            requests.append(time.monotonic())
            first = len(requests) == 1
        if first:
            time.sleep(1.5 * ANSWER_RETRY_S)
        return answer(response, first)
    node = context.node(f"{name}_server")
    node.create_service(service_type, name, serve, callback_group=ReentrantCallbackGroup())
    return requests


def test_a_repeatable_request_is_sent_again_when_its_answer_does_not_come(context):
    def answer(response, first):
        response.results = [SetParametersResult(successful=True, reason="first" if first else "again")]
        return response
    requests = _late_first_answer_server(context, SetParameters, "probe_set_parameters", answer)
    started = time.monotonic()
    response = context.call(context.node("caller"), SetParameters, "probe_set_parameters", SetParameters.Request(),
                            timeout_s=20.0)
    assert response.results[0].reason == "again" and len(requests) == 2
    assert time.monotonic() - started < 1.5 * ANSWER_RETRY_S
    time.sleep(max(0.0, requests[0] + 1.6 * ANSWER_RETRY_S - time.monotonic()))   # the late answer goes out


def test_a_request_that_is_not_repeatable_is_sent_once_and_waited_for(context):
    def answer(response, first):
        response.success, response.message = True, "first" if first else "again"
        return response
    requests = _late_first_answer_server(context, Trigger, "probe_trigger", answer)
    response = context.call(context.node("caller"), Trigger, "probe_trigger", Trigger.Request(), timeout_s=20.0)
    assert response.message == "first" and len(requests) == 1
