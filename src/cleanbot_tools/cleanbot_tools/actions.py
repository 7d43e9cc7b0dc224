"""An action client without rclpy 7.1's lost-response race, for every cleanbot node and test that sends goals.

rclpy's ActionClient sends a request (goal, cancel, result) and only then files the future its response completes.
An executor thread that takes the response in between finds no future, logs "Ignoring unexpected goal response.
There may be more than one action server ...", and the caller's future never completes (ros2/rclpy#1123; the
7.1.6 wheels pinned here have no lock against it). It happens when the request is sent from a thread other
than the one that executes the client, as a node's long-running action callback does: the coverage planner's
execution test lost the simulator's answer to a trajectory goal this way ("the arm did not accept the trajectory").

RaceFreeActionClient sends and files under one lock, and its execute() waits for that lock before it looks a
response up: a response exists only once its request was sent inside the lock, so its future is filed by then.

run_goal: send one goal from a thread that may block (an action callback) and wait for its result, cancelling it
when the caller stops or its time is up; the node's other executor threads deliver the answers.
"""
from __future__ import annotations

import threading
import time
from collections.abc import Callable

from rclpy.action import ActionClient


class RaceFreeActionClient(ActionClient):
    """rclpy.action.ActionClient, with every response found by the request that asked for it (module docstring)."""

    def __init__(self, *args, **kwargs):
        self._filing = threading.Lock()
        super().__init__(*args, **kwargs)

    def send_goal_async(self, *args, **kwargs):
        with self._filing:
            return super().send_goal_async(*args, **kwargs)

    def _cancel_goal_async(self, goal_handle):
        with self._filing:
            return super()._cancel_goal_async(goal_handle)

    def _get_result_async(self, goal_handle):
        with self._filing:
            return super()._get_result_async(goal_handle)

    async def execute(self, taken_data):
        # A barrier, not a critical section: the lock is not held across the feedback callbacks super() awaits.
        with self._filing:
            pass
        await super().execute(taken_data)


class GoalNotDone(RuntimeError):
    """A goal that did not run to its result: not accepted, stopped by the caller or out of time (the message)."""


class GoalRejected(GoalNotDone):
    """The server did not accept the goal in time."""


class GoalTimedOut(GoalNotDone):
    """No result in time; the goal was cancelled."""


class GoalStopped(GoalNotDone):
    """The caller's stop() became true while the goal ran; the goal was cancelled."""


def run_goal(client: ActionClient, goal, timeout_s: float, stop: Callable[[], bool] = lambda: False,
             answer_timeout_s: float = 10.0, poll_s: float = 0.1):
    """Send goal and return the server's result message once it ends (whatever its status; success is the
    result's to say). Raises GoalRejected when the server does not accept it within answer_timeout_s, GoalTimedOut
    when the result does not come within timeout_s, GoalStopped when stop() turns true first (both cancel it)."""
    answered = threading.Event()
    sent = client.send_goal_async(goal)
    sent.add_done_callback(lambda _f: answered.set())
    if not answered.wait(answer_timeout_s) or not sent.result().accepted:
        raise GoalRejected("the goal was not accepted")
    handle = sent.result()
    finished = threading.Event()
    result = handle.get_result_async()
    result.add_done_callback(lambda _f: finished.set())
    deadline = time.monotonic() + timeout_s
    while not finished.wait(poll_s):
        if stop():
            handle.cancel_goal_async()
            raise GoalStopped("during a goal, which was cancelled")
        if time.monotonic() > deadline:
            handle.cancel_goal_async()
            raise GoalTimedOut(f"no result within {timeout_s:.0f} s; the goal was cancelled")
    return result.result().result
