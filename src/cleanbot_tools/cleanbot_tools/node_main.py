"""The one entry-point helper every cleanbot node's main() uses: init, build, spin, clean shutdown.

A bad command line or parameters file, or a node whose parameters fail validation, ends with one line
on stderr and status 2 instead of a traceback. A node that finishes its own work (it sets a `finished`
future) ends the process with its `exit_code`. An unexpected exception in a callback is logged and the node
keeps running (guarded_node). SIGINT and SIGTERM stop the node cleanly: it is destroyed
(and can log its summary and save its files) before the ROS context shuts down.
"""
from __future__ import annotations

import re
import signal
import sys
from collections.abc import Callable

import rclpy
from rclpy.executors import ExternalShutdownException, MultiThreadedExecutor, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions

from cleanbot_tools.ament import ensure_ament_prefix
from cleanbot_tools.errors import UserError
from cleanbot_tools.guarded_node import GuardedNode

# How long a stopping node's running callbacks get to end before the node is destroyed.
STOP_GRACE_S = 5.0


def run_node(make_node: Callable[[], Node], args: list[str] | None = None, threads: int = 1) -> int:
    name = _executable_name(make_node)
    ensure_ament_prefix()
    try:
        # Our own signal handling: rclpy's would shut the context down before the node is destroyed.
        rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    except Exception as exc:  # rcl reports bad --ros-args or parameter files as RCLError
        print(f"{name}: error: bad ROS arguments: {_first_line(exc)}", file=sys.stderr)
        return 2
    stop = []
    # The handler only takes note: raising from it could interrupt a callback half-way.
    previous = {
        sig: signal.signal(sig, lambda signum, _frame: stop.append(signum)) for sig in (signal.SIGINT, signal.SIGTERM)
    }
    node = None
    try:
        try:
            node = make_node()
        except (UserError, ValueError, TypeError) as exc:
            print(f"{name}: error: {_first_line(exc)}", file=sys.stderr)
            return 2
        # A node may ask for more threads once it knows what it serves (the sim node for the PR2's action).
        threads = int(getattr(node, "executor_threads", threads))
        executor = MultiThreadedExecutor(num_threads=threads) if threads > 1 else SingleThreadedExecutor()
        executor.add_node(node)
        finished = getattr(node, "finished", None)
        # Short waits: a Python signal handler runs only when the wait returns to the interpreter, and a
        # node on simulated time may have nothing to wake it once the clock stops.
        while rclpy.ok() and not stop and not (finished is not None and finished.done()):
            try:
                executor.spin_once(timeout_sec=0.2)
            except (KeyboardInterrupt, ExternalShutdownException):
                raise
            except Exception as exc:   # a callback outside GuardedNode's wrappers (guarded_node docstring)
                _report(node, exc)
        return int(getattr(node, "exit_code", 0)) if finished is not None and finished.done() else 0
    except (KeyboardInterrupt, ExternalShutdownException):
        return 0
    finally:
        # A second signal during clean-up should not interrupt the files being saved.
        for sig in previous:
            signal.signal(sig, signal.SIG_IGN)
        if node is not None:
            if isinstance(node, GuardedNode):   # a long callback ends early and is waited for (guarded_node)
                node.stop_requested.set()
                if not node.wait_until_idle(STOP_GRACE_S):
                    node.get_logger().warning(f"a callback still runs {STOP_GRACE_S:g} s after the stop request")
            node.destroy_node()
        rclpy.try_shutdown()


def _report(node: Node, exc: Exception) -> None:
    if isinstance(node, GuardedNode):
        node.report_unexpected_error(exc, "a callback")
    else:
        node.get_logger().error(f"unexpected error in a callback, kept running: {type(exc).__name__}: {exc}")


def _executable_name(make_node) -> str:
    """GraphBackendNode -> graph_backend: the name a user typed to start it."""
    name = getattr(make_node, "__name__", "node").removesuffix("Node") or "node"
    return re.sub(r"(?<!^)(?=[A-Z])", "_", name).lower()


def _first_line(exc: BaseException) -> str:
    text = str(exc).strip() or type(exc).__name__
    lines = [line.strip() for line in text.splitlines() if line.strip()]
    return lines[0] if lines else text
