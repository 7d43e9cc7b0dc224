"""An action client without rclpy 7.1's lost-response race, for every cleanbot node and test that sends goals.

rclpy's ActionClient sends a request (goal, cancel, result) and only then files the future its response completes.
An executor thread that takes the response in between finds no future, logs "Ignoring unexpected goal response.
There may be more than one action server ...", and the caller's future never completes (ros2/rclpy#1123; the
7.1.6 wheels pinned here have no lock against it). It happens when the request is sent from a thread other
than the one that executes the client, as a node's long-running action callback does: the coverage planner's
execution test lost the simulator's answer to a trajectory goal this way ("the arm did not accept the trajectory").

RaceFreeActionClient sends and files under one lock, and its execute() waits for that lock before it looks a
response up: a response exists only once its request was sent inside the lock, so its future is filed by then.
"""
from __future__ import annotations

import threading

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
