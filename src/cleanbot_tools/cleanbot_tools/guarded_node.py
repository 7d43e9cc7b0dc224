"""What an unexpected error in a callback does, decided once for every cleanbot node.

A node's callbacks turn the errors they expect (bad input: ValueError and its kin) into a logged reason
themselves. Anything else (a cv2.error on a degenerate image, a gtsam RuntimeError, an OSError of a full disk, a
bug) must not end the process and lose what the node learned. GuardedNode wraps every subscription, timer and
service callback it creates:

- the exception is logged as an error with its context: which callback (topic, service or timer), the exception
  type and message, and the innermost frame of our code; the full traceback once per callback and exception
  type (at the next occurrences one line, with a count), so a stream of bad messages does not flood the log;
- that message is dropped (a subscription), that tick skipped (a timer), or the service answers with
  success = false and the reason in message where its response has those fields;
- the node keeps running, with its state as it was before the failing call (callbacks validate before they
  change state; see each node).

run_node (node_main) is the backstop for callbacks created another way (action servers): an exception that still
reaches the executor is logged the same way and the node goes on spinning.

Stopping: on SIGINT or SIGTERM run_node stops dispatching callbacks, sets stop_requested and gives the node
wait_until_idle(STOP_GRACE_S) before it destroys it: the guarded callbacks still running in the executor's threads
end first, so destroy_node never pulls a resource (the simulator's physics world) from under one; a callback that
starts after the stop request does nothing (a service answers that the node is stopping). A callback that runs
long (a coverage plan) checks stop_requested and ends early; a node with callbacks created another way (an action
server) extends wait_until_idle to wait for them too.
"""
from __future__ import annotations

import functools
import threading
import traceback
from collections import Counter

from rclpy.node import Node


class GuardedNode(Node):
    """A Node whose subscription, timer and service callbacks never end the process (module docstring).
    unexpected_errors counts the exceptions caught, by callback."""

    def __init__(self, node_name: str, **kwargs):
        super().__init__(node_name, **kwargs)
        self.unexpected_errors: Counter[str] = Counter()
        self.stop_requested = threading.Event()
        self._running = 0   # guarded callbacks in progress, in any thread
        self._running_changed = threading.Condition()

    def wait_until_idle(self, timeout_s: float) -> bool:
        """Wait up to timeout_s until no guarded callback runs; True when none does."""
        with self._running_changed:
            return self._running_changed.wait_for(lambda: self._running == 0, timeout=timeout_s)

    def _enter(self) -> None:
        # A multi-threaded executor hands a callback to a worker thread that may start it only after run_node
        # has set stop_requested and found the node idle; counted first, then checking the stop, such a late
        # callback either is waited for or skips its work, and never runs after destroy_node (the simulator's
        # step on a closed physics world: pybullet's "Not connected").
        with self._running_changed:
            self._running += 1

    def _leave(self) -> None:
        with self._running_changed:
            self._running -= 1
            self._running_changed.notify_all()

    def create_subscription(self, msg_type, topic, callback, qos_profile, **kwargs):
        return super().create_subscription(msg_type, topic, self.guarded(callback, f"a message on '{topic}'"),
                                           qos_profile, **kwargs)

    def create_timer(self, timer_period_sec, callback, *args, **kwargs):
        return super().create_timer(timer_period_sec, self.guarded(callback, "a timer tick"), *args, **kwargs)

    def create_service(self, srv_type, srv_name, callback, **kwargs):
        return super().create_service(srv_type, srv_name, self._guarded_service(callback, srv_name), **kwargs)

    def guarded(self, callback, what: str):
        """callback wrapped so that an unexpected exception is logged (with `what` it was handling) and dropped."""
        @functools.wraps(callback)
        def run(*args, **kwargs):
            self._enter()
            try:
                if self.stop_requested.is_set():   # dispatched before the stop, started after it: see _enter
                    return None
                return callback(*args, **kwargs)
            except Exception as exc:   # the point of the guard: nothing else may end the node
                self.report_unexpected_error(exc, what)
                return None
            finally:
                self._leave()
        return run

    def _guarded_service(self, callback, service: str):
        @functools.wraps(callback)
        def run(request, response):
            self._enter()
            try:
                if self.stop_requested.is_set():
                    return _failed(response, "the node is stopping")
                return callback(request, response)
            except Exception as exc:   # as above: the client gets an answer, the node goes on
                reason = self.report_unexpected_error(exc, f"a request to '{service}'")
                return _failed(response, f"internal error: {reason}")
            finally:
                self._leave()
        return run

    def report_unexpected_error(self, exc: BaseException, what: str) -> str:
        """Log an exception that escaped a callback; returns the one-line reason."""
        key = f"{what}: {type(exc).__name__}"
        self.unexpected_errors[key] += 1
        count = self.unexpected_errors[key]
        reason = f"{type(exc).__name__}: {_first_line(exc)}{_where(exc)}"
        if count == 1:
            details = "".join(traceback.format_exception(type(exc), exc, exc.__traceback__)).rstrip()
            self.get_logger().error(f"unexpected error while handling {what}, dropped it and kept running: "
                                    f"{reason}\n{details}")
        else:
            self.get_logger().error(f"unexpected error while handling {what} ({count} so far), dropped it: {reason}")
        return reason


def _failed(response, message: str):
    """The response with success = false and the reason in message, where its type has those fields."""
    if hasattr(response, "success"):
        response.success = False
    if hasattr(response, "message"):
        response.message = message
    return response


def _first_line(exc: BaseException) -> str:
    lines = [line.strip() for line in str(exc).splitlines() if line.strip()]
    return lines[0] if lines else "(no message)"


def _where(exc: BaseException) -> str:
    """' (at module.py:123 in function)' for the innermost frame in a cleanbot module, else ''."""
    frames = [f for f in traceback.extract_tb(exc.__traceback__) if "cleanbot_" in f.filename]
    if not frames:
        return ""
    frame = frames[-1]
    return f" (at {frame.filename.rsplit('/', 1)[-1]}:{frame.lineno} in {frame.name})"
