"""The introspection verbs of the cleanbot command: list topics, print messages, measure publishing rates."""
from __future__ import annotations

import statistics
import sys
import time

import rclpy
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

from cleanbot_tools.errors import UserError
from cleanbot_tools.message_types import import_message_type, message_to_text


def _wait_for_topic_type(node: Node, topic: str, timeout_s: float) -> str:
    deadline = time.monotonic() + timeout_s
    while True:
        types = dict(node.get_topic_names_and_types()).get(topic)
        if types:
            return types[0]
        if time.monotonic() > deadline:
            raise UserError(f"topic '{topic}' not seen within {timeout_s:g} s (is a node publishing it on "
                            "this ROS_DOMAIN_ID?); give its type with --type to wait longer")
        rclpy.spin_once(node, timeout_sec=0.1)


def _qos_matching_publishers(node: Node, topic: str) -> QoSProfile:
    """Best effort reaches reliable and best-effort publishers; latched topics need transient local."""
    qos = QoSProfile(depth=10, reliability=ReliabilityPolicy.BEST_EFFORT)
    publishers = node.get_publishers_info_by_topic(topic)
    if publishers and all(p.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL for p in publishers):
        qos.durability = DurabilityPolicy.TRANSIENT_LOCAL
        if all(p.qos_profile.reliability == ReliabilityPolicy.RELIABLE for p in publishers):
            qos.reliability = ReliabilityPolicy.RELIABLE
    return qos


def list_topics(wait_s: float, show_types: bool, out=sys.stdout) -> int:
    with _cli_node("cleanbot_topics") as node:
        end = time.monotonic() + wait_s
        while time.monotonic() < end:  # discovery needs a moment before the graph is known
            rclpy.spin_once(node, timeout_sec=0.05)
        for name, types in sorted(node.get_topic_names_and_types()):
            out.write(f"{name} [{', '.join(types)}]\n" if show_types else f"{name}\n")
    return 0


def echo_topic(topic: str, type_name: str | None, count: int, timeout_s: float, max_array: int, out=sys.stdout) -> int:
    with _cli_node("cleanbot_echo") as node:
        type_name = type_name or _wait_for_topic_type(node, topic, timeout_s)
        message_type = import_message_type(type_name)
        received = []

        def on_message(message):
            received.append(1)
            out.write(message_to_text(message, max_array) + "\n---\n")
            out.flush()

        node.create_subscription(message_type, topic, on_message, _qos_matching_publishers(node, topic))
        deadline = time.monotonic() + timeout_s if count else None
        while not count or len(received) < count:
            rclpy.spin_once(node, timeout_sec=0.1)
            if deadline and not received and time.monotonic() > deadline:
                raise UserError(f"no message on '{topic}' within {timeout_s:g} s")
    return 0


def measure_rate(topic: str, type_name: str | None, window: int, duration_s: float, timeout_s: float,
                 out=sys.stdout) -> int:
    """Print the mean rate, its spread and the extreme intervals once per second, like `ros2 topic hz`."""
    with _cli_node("cleanbot_hz") as node:
        type_name = type_name or _wait_for_topic_type(node, topic, timeout_s)
        arrivals: list[float] = []
        node.create_subscription(import_message_type(type_name), topic,
                                 lambda _raw: arrivals.append(time.monotonic()),
                                 _qos_matching_publishers(node, topic), raw=True)
        start = time.monotonic()
        next_report = start + 1.0
        while duration_s <= 0 or time.monotonic() - start < duration_s:
            rclpy.spin_once(node, timeout_sec=0.05)
            if time.monotonic() >= next_report:
                next_report += 1.0
                recent = arrivals[-(window + 1):]
                if len(recent) < 2:
                    if not arrivals and time.monotonic() - start > timeout_s:
                        raise UserError(f"no message on '{topic}' within {timeout_s:g} s")
                    out.write("no new messages\n" if arrivals else "waiting for messages\n")
                    continue
                intervals = [b - a for a, b in zip(recent, recent[1:])]
                mean = statistics.fmean(intervals)
                spread = statistics.pstdev(intervals)
                out.write(f"average rate: {1.0 / mean:.3f} Hz  min: {min(intervals):.4f}s  max: {max(intervals):.4f}s  "
                          f"std dev: {spread:.5f}s  window: {len(recent)}\n")
                out.flush()
    return 0


class _cli_node:
    """A throw-away node for one introspection verb (this process's only node), shut down on exit."""

    def __init__(self, name: str):
        self._name = name

    def __enter__(self) -> Node:
        rclpy.init()
        self._node = Node(self._name, start_parameter_services=False)
        return self._node

    def __exit__(self, *exc) -> None:
        self._node.destroy_node()
        rclpy.try_shutdown()
