"""The action client keeps a response that arrives before its request is filed (ros2/rclpy#1123).

The race is made certain: the fake transport hands the goal response to another thread, as an executor would,
before send_goal_async has filed the future. rclpy's own client is the control: it drops the response."""
import threading

import pytest
import rclpy
from rclpy.action import ActionClient

from cleanbot_msgs.action import ExecuteTrajectory
from cleanbot_tools.actions import RaceFreeActionClient

SEQUENCE_NUMBER = 7


class _AnswersBeforeFiling:
    """A client handle whose goal request is answered on another thread at once; the answering thread gets half a
    second before the request returns to send_goal_async."""

    def __init__(self, client):
        self.client, self.answered = client, None

    def send_goal_request(self, request):
        response = ExecuteTrajectory.Impl.SendGoalService.Response(accepted=True)
        self.answered = threading.Thread(
            target=_run, args=(self.client.execute({"goal": (SEQUENCE_NUMBER, response)}),)
        )
        self.answered.start()
        self.answered.join(timeout=0.5)
        return SEQUENCE_NUMBER


def _run(coroutine):
    try:
        coroutine.send(None)
    except StopIteration:
        pass


@pytest.fixture
def node(ros_domain_id):
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=ros_domain_id)
    node = rclpy.create_node("action_race_probe", context=context)
    yield node
    node.destroy_node()
    rclpy.try_shutdown(context=context)


def _goal_future(node, client_type):
    client = client_type(node, ExecuteTrajectory, "arm_controller/execute_trajectory")
    real, fake = client._client_handle, _AnswersBeforeFiling(client)
    client._client_handle = fake
    try:
        future = client.send_goal_async(ExecuteTrajectory.Goal())
        fake.answered.join(timeout=5.0)
        assert not fake.answered.is_alive()
        return future
    finally:
        client._client_handle = real
        client.destroy()


def test_a_goal_response_taken_before_the_request_is_filed_completes_the_future(node):
    future = _goal_future(node, RaceFreeActionClient)
    assert future.done() and future.result().accepted


def test_rclpys_own_client_loses_that_response(node):
    # The control: the same sequence of events is the bug, so the test above can fail.
    assert not _goal_future(node, ActionClient).done()
