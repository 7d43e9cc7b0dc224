"""Hostile input to the real graph_backend executable (issue 13 items 11 and 13), offline and online: each kind of bad
pose-graph update is one clear error line, changes nothing, and the node answers the next good update correctly;
a restarted frontend (vertex ids from 0 again) begins a new run instead of corrupting the trajectory or having
every later update rejected."""
from __future__ import annotations

import math

import numpy as np
import pytest
from nav_msgs.msg import Path
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from std_srvs.srv import Trigger

from cleanbot_msgs.msg import PoseGraphEdge, PoseGraphNode, PoseGraphUpdate
from cleanbot_slam.nodes.qos import POSE_GRAPH_QOS
from helpers import CONFIG

NODE_TIMEOUT_S = 30
REJECTED = "rejected a pose-graph update"


def _vertex(vertex_id: int, stamp_s: float, x: float, quaternion=(0.0, 0.0, 0.0, 1.0)) -> PoseGraphNode:
    vertex = PoseGraphNode(id=vertex_id)
    vertex.stamp.sec, vertex.stamp.nanosec = int(stamp_s), int(round((stamp_s % 1) * 1e9))
    vertex.pose.position.x = float(x)
    vertex.pose.orientation.x, vertex.pose.orientation.y, vertex.pose.orientation.z, vertex.pose.orientation.w = (
        quaternion)
    return vertex


def _edge(a: int, b: int, information=None, step: float = 1.0, kind: int = PoseGraphEdge.KIND_VISUAL) -> PoseGraphEdge:
    edge = PoseGraphEdge(from_id=a, to_id=b, kind=kind, inlier_count=40)
    edge.relative_pose.position.x = step
    edge.relative_pose.orientation.w = 1.0
    edge.information = (np.eye(6) * 1e4 if information is None else np.asarray(information, float)).ravel()
    return edge


def _update(vertices=(), edges=()) -> PoseGraphUpdate:
    return PoseGraphUpdate(nodes=list(vertices), edges=list(edges))


class BackendUnderTest:
    """The graph_backend process, a publisher of updates, and the trajectories it publishes."""

    def __init__(self, ros_graph, mode: str):
        self.graph, self.mode = ros_graph, mode
        self.process = ros_graph.start_node("cleanbot_slam", "graph_backend", params_file=CONFIG / "graph_backend.yaml",
                                            params={"mode": mode})
        self.node = ros_graph.context.node(f"hostile_{mode}")
        self.publisher = self.node.create_publisher(PoseGraphUpdate, "pose_graph/updates", POSE_GRAPH_QOS)
        self.paths: list[Path] = []
        latched = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL,
                             reliability=ReliabilityPolicy.RELIABLE)
        self.node.create_subscription(Path, "trajectory", self.paths.append, latched)
        ros_graph.wait_for(lambda: self.publisher.get_subscription_count() > 0, NODE_TIMEOUT_S,
                           "graph_backend to subscribe to pose_graph/updates")
        self.expected_x: list[float] = []   # the optimised x of every vertex so far, in stamp order
        self.next_id, self.next_stamp = 0, 100.0
        self.edges = 0

    def rejections(self) -> int:
        return self.process.output().count(REJECTED)

    def send(self, update: PoseGraphUpdate) -> None:
        self.publisher.publish(update)

    def send_good(self, count: int = 1) -> None:
        """The next vertices of the current run: initial guesses drift by 0.9 m, the edges say 1 m."""
        for _ in range(count):
            k = self.next_id
            origin = self.expected_x[-k] if k else (self.expected_x[-1] + 10.0 if self.expected_x else 0.0)
            edges = [_edge(k - 1, k)] if k else []
            self.send(_update([_vertex(k, self.next_stamp, origin + 0.9 * k)], edges))
            self.expected_x.append(origin + k)
            self.edges += len(edges)
            self.next_id, self.next_stamp = k + 1, self.next_stamp + 1.0

    def restart_frontend(self) -> None:
        self.next_id = 0

    def send_bad(self, *updates: PoseGraphUpdate, reason: str) -> str:
        """Send the updates (the last one is to be rejected), and return the rejection's log line."""
        before = self.rejections()
        for update in updates:
            self.send(update)
        self.graph.wait_for(lambda: self.rejections() > before, NODE_TIMEOUT_S, f"the rejection of '{reason}'")
        line = [line for line in self.process.output().splitlines() if REJECTED in line][before]
        assert "ERROR" in line and "the graph is unchanged" in line, line
        if self.mode == "offline":   # nothing of the update stayed: the same vertices and edges as before
            response = self.graph.context.call(self.node, Trigger, "/graph_backend/optimize", Trigger.Request())
            assert response.message.startswith(f"optimised {len(self.expected_x)} poses, {self.edges} edges"), (
                f"{reason}: {response.message}")
        return line

    def trajectory_x(self) -> list[float]:
        """The trajectory's x after the updates sent so far (offline: after ~/optimize)."""
        count = len(self.expected_x)
        if self.mode == "offline":
            # Updates and service requests travel apart: ask again until the optimisation has every vertex.
            def optimised_all() -> bool:
                self.paths.clear()
                response = self.graph.context.call(self.node, Trigger, "/graph_backend/optimize", Trigger.Request())
                assert response.success or "empty" in response.message, response.message
                return response.message.startswith(f"optimised {count} poses")
            self.graph.wait_for(optimised_all, NODE_TIMEOUT_S, f"an optimisation of {count} poses")
        self.graph.wait_for(lambda: self.paths and len(self.paths[-1].poses) == count, NODE_TIMEOUT_S,
                            f"a trajectory of {count} poses")
        return [round(p.pose.position.x, 4) for p in self.paths[-1].poses]

    def assert_answers_correctly(self) -> None:
        self.send_good()
        assert self.trajectory_x() == [round(x, 4) for x in self.expected_x]
        assert self.process.is_running(), self.process.output()
        assert "Traceback" not in self.process.output(), self.process.output()


# Each kind of bad input: the updates to send (given the next vertex id k and its stamp) and a word its error names.
def _bad_inputs(k: int, stamp: float, x: float):
    vertex = _vertex(k, stamp, x)
    return {
        "information with NaN": (
            [_update([vertex], [_edge(k - 1, k, np.full((6, 6), math.nan))])], "positive definite"),
        "an edge to an unknown vertex beside a good one": (
            [_update([vertex], [_edge(k - 1, k), _edge(k + 50, k)])], f"vertex {k + 50} is not in the graph"),
        "a self-loop": ([_update([vertex], [_edge(k - 1, k), _edge(k, k, step=0.25)])], "self-loop"),
        "information 1e300": ([_update([vertex], [_edge(k - 1, k, np.eye(6) * 1e300)])], "outside"),
        "information 1e-300": ([_update([vertex], [_edge(k - 1, k, np.eye(6) * 1e-300)])], "outside"),
        "information not positive definite": (
            [_update([vertex], [_edge(k - 1, k, np.diag([1e4] * 5 + [-1.0]))])], "positive definite"),
        "a duplicate vertex id": ([_update([_vertex(k - 1, stamp, x + 5.0)], [_edge(k - 2, k - 1)])],
                                  "already in the graph"),
        "the same vertex twice in one update": ([_update([vertex, _vertex(k, stamp + 0.5, x)], [_edge(k - 1, k)])],
                                                "appears 2 times"),
        # Item 11: online, iSAM2 died on a vertex without edges followed by an edge to it.
        "a vertex without edges, then an edge to it": (
            [_update([vertex]), _update([], [_edge(k - 1, k)])], "no edge that ties it"),
        "a zero quaternion": ([_update([_vertex(k, stamp, x, (0.0, 0.0, 0.0, 0.0))], [_edge(k - 1, k)])],
                              "quaternion"),
        "a position of 1e300 m": ([_update([_vertex(k, stamp, 1e300)], [_edge(k - 1, k)])], "beyond"),
        "an unknown edge kind": ([_update([vertex], [_edge(k - 1, k, kind=9)])], "kind 9"),
        "an empty update": ([_update()], "neither vertices nor edges"),
    }


@pytest.mark.parametrize("mode", ["offline", "online"])
def test_every_kind_of_bad_update_is_refused_whole_and_the_next_good_one_is_answered_correctly(ros_graph, mode):
    backend = BackendUnderTest(ros_graph, mode)
    backend.send_good(3)
    assert backend.trajectory_x() == [0.0, 1.0, 2.0]
    kinds = list(_bad_inputs(1, 0.0, 0.0))
    for kind in kinds:
        k = backend.next_id
        updates, named = _bad_inputs(k, backend.next_stamp, backend.expected_x[-1] + 0.9)[kind]
        rejections = backend.rejections()
        line = backend.send_bad(*updates, reason=kind)
        assert named in line, f"{kind}: {line}"
        if kind == "a vertex without edges, then an edge to it":
            # The edge alone is refused too (its vertex never entered the graph).
            backend.graph.wait_for(lambda n=rejections: backend.rejections() >= n + 2, NODE_TIMEOUT_S,
                                   "both rejections")
        backend.assert_answers_correctly()
    assert len(kinds) >= 8


@pytest.mark.parametrize("mode", ["offline", "online"])
def test_a_restarted_frontend_begins_a_new_run_and_later_updates_are_taken(ros_graph, mode):
    backend = BackendUnderTest(ros_graph, mode)
    backend.send_good(4)
    assert backend.trajectory_x() == [0.0, 1.0, 2.0, 3.0]
    backend.restart_frontend()     # vertex 0 again, 10 m further, no edges: the first frame of a new run
    backend.send_good(3)
    assert backend.trajectory_x() == [0.0, 1.0, 2.0, 3.0, 13.0, 14.0, 15.0]
    backend.process.wait_for_output("the frontend restarted, run 1 begins", NODE_TIMEOUT_S)
    assert REJECTED not in backend.process.output()
    # Within the new run a repeated id is still a duplicate.
    line = backend.send_bad(_update([_vertex(1, backend.next_stamp, 20.0)], [_edge(0, 1)]), reason="duplicate")
    assert "vertex 1 is already in the graph (run 1)" in line
    backend.assert_answers_correctly()
