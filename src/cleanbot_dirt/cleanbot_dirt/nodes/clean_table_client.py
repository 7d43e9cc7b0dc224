"""clean_table_client: sends one clean_table goal (cleanbot_msgs/CleanTable) to the table_cleaner, prints its
feedback and result (the learned P-hat, the cells wiped, the times, the stop reason), writes the result as JSON to
`result_file` (atomically; '' writes none) and exits 0 when the goal succeeded, 1 when it did not or no server
answered within `server_timeout_s`. The goal's fields are its parameters (0 / '' / a negative alpha: the
cleaner's own). For a shell without the ros2 CLI, and for config/graphs/table_cleaning.yaml."""
from __future__ import annotations

import json
import time

import numpy as np
from rclpy.task import Future

from cleanbot_msgs.action import CleanTable
from cleanbot_tools.actions import RaceFreeActionClient
from cleanbot_tools.files import atomic_write
from cleanbot_tools.guarded_node import GuardedNode
from cleanbot_tools.node_main import run_node
from cleanbot_tools.parameters import declare

# Seconds between seeing the action server and sending the goal, and the most the goal's answer may take.
SERVER_SETTLE_S = 1.0
GOAL_ANSWER_TIMEOUT_S = 30.0
RESULT_FIELDS = ("success", "message", "stop_reason", "cells", "reachable_cells", "classes", "rounds",
                 "cleaning_steps", "converged", "transitions_file", "learning_time_s", "execution_time_s",
                 "motion_time_s", "perception_time_s", "planning_time_s")


class CleanTableClientNode(GuardedNode):
    def __init__(self, **node_options):
        super().__init__("clean_table_client", **node_options)
        p = lambda *a, **k: declare(self, *a, **k)  # noqa: E731
        self._goal = CleanTable.Goal(
            classes=p("classes", 0, "colour classes K (0: the cleaner's parameter)", (0, 16)),
            clustering=p("clustering", "", "em or kmeans ('': the cleaner's parameter)"),
            policy=p("policy", "learned", "learned or sweeping"),
            alpha=p("alpha", -1.0, "Eq. 5.4's trade-off (negative: the cleaner's parameter)", (-1.0, 1.0)),
            reuse_learned=p("reuse_learned", False, "start from the counts the cleaner saved for this K"))
        self._action = p("action", "/clean_table", "the table_cleaner's action")
        self._server_timeout_s = p("server_timeout_s", 60.0, "seconds to wait for the action server", (0.1, 3600.0))
        self._result_file = p("result_file", "", "write the result here as JSON ('': none)")
        self.finished, self.exit_code = Future(), 1
        self._client = RaceFreeActionClient(self, CleanTable, self._action)
        self._started = time.monotonic()
        self._seen_at: float | None = None
        self._sent_at: float | None = None
        self._answered = False
        self.create_timer(0.2, self._tick)

    def _tick(self) -> None:
        if self.finished.done():
            return
        now = time.monotonic()
        if self._sent_at is not None:
            if not self._answered and now - self._sent_at > GOAL_ANSWER_TIMEOUT_S:
                self.get_logger().error(f"{self._action} did not answer the goal within {GOAL_ANSWER_TIMEOUT_S:g} s")
                self.finished.set_result(None)
            return
        if self._client.server_is_ready():
            # A server seen from here may not yet have matched our response reader, and would drop its answer.
            self._seen_at = self._seen_at or now
            if now - self._seen_at < SERVER_SETTLE_S:
                return
            self._sent_at = now
            self.get_logger().info(f"sending a {self._goal.policy} goal to {self._action}")
            future = self._client.send_goal_async(self._goal, feedback_callback=self._on_feedback)
            future.add_done_callback(self._on_answer)
        elif now - self._started > self._server_timeout_s:
            self.get_logger().error(f"no {self._action} action server within {self._server_timeout_s:g} s "
                                    "(is table_cleaner running?)")
            self.finished.set_result(None)

    def _on_feedback(self, msg) -> None:
        self.get_logger().info(f"[{msg.feedback.stage}] {msg.feedback.text}")

    def _on_answer(self, future) -> None:
        self._answered = True
        handle = future.result()
        if not handle.accepted:
            self.get_logger().error("the goal was rejected (the cleaner is busy with another table)")
            self.finished.set_result(None)
            return
        handle.get_result_async().add_done_callback(self._on_result)

    def _on_result(self, future) -> None:
        result = future.result().result
        summary = {name: getattr(result, name) for name in RESULT_FIELDS}
        summary.update(learning_cells=list(result.learning_cells), cells_wiped=list(result.cells_wiped),
                       arm_failures=list(result.arm_failures))
        if result.transition:
            k = int(round(len(result.transition) ** 0.5))
            summary["transition"] = np.reshape(result.transition, (k, k)).round(4).tolist()
        log = self.get_logger().info if result.success else self.get_logger().error
        log(result.message)
        if "transition" in summary:
            log(f"learned P-hat (rows before, columns after): {summary['transition']}")
        if self._result_file:
            with atomic_write(self._result_file) as handle:
                json.dump(summary, handle, indent=2)
        self.exit_code = 0 if result.success else 1
        self.finished.set_result(result)


def main(args=None):
    return run_node(CleanTableClientNode, args)


if __name__ == "__main__":
    raise SystemExit(main())
