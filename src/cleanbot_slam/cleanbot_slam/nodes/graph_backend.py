"""graph_backend node: collects pose-graph updates and optimises them with gtsam (thesis Sec. 3.1.2).

Subscribes: pose_graph/updates (cleanbot_msgs/PoseGraphUpdate). Publishes: trajectory (nav_msgs/Path,
latched) and, when the vertices carry odometry poses, map -> odom on /tf (REP-105). Services: ~/optimize
(std_srvs/Trigger), ~/save_trajectory (cleanbot_msgs/SaveTrajectory).
mode "offline": Levenberg-Marquardt over the whole graph, only when asked (or every optimize_every_n_updates),
as the thesis evaluates. mode "online": iSAM2 takes every update incrementally and the trajectory and
map -> odom follow each frame.

Each update is checked whole before any part of it is applied (pose_graph.BackendGraph): a rejected one is one
error line with the reason and changes nothing. A restarted frontend numbers its vertices from 0 again: an
update with vertex 0 and no edge to earlier vertices begins a new run (a warning says so), kept beside the
earlier ones; any other repeated vertex id is a duplicate and rejected.
"""
from __future__ import annotations

import numpy as np
from nav_msgs.msg import Path
from rclpy.qos import QoSProfile
from std_srvs.srv import Trigger
from tf2_msgs.msg import TFMessage

from cleanbot_msgs.msg import PoseGraphUpdate
from cleanbot_msgs.srv import SaveTrajectory
from cleanbot_slam import convert
from cleanbot_slam.evaluation import absolute_trajectory_error, relative_pose_error
from cleanbot_slam.nodes.qos import POSE_GRAPH_QOS
from cleanbot_slam.pose_graph import ROBUST_KERNELS, BackendGraph, Vertex
from cleanbot_tools.errors import UserError
from cleanbot_tools.guarded_node import GuardedNode
from cleanbot_tools.node_main import run_node
from cleanbot_tools.parameters import declare
from cleanbot_tools.qos import LATCHED
from cleanbot_tools.transforms import matrix_transform
from cleanbot_tools.tum import read_tum_trajectory, write_tum_trajectory


class GraphBackendNode(GuardedNode):
    def __init__(self, **node_options):
        super().__init__("graph_backend", **node_options)
        p = lambda *a, **k: declare(self, *a, **k)  # noqa: E731
        self._kernel = p("robust_kernel", "none", f"robust kernel of every edge: {', '.join(ROBUST_KERNELS)}")
        if self._kernel not in ROBUST_KERNELS:
            raise UserError(f"parameter 'robust_kernel' must be one of {ROBUST_KERNELS}, got '{self._kernel}'")
        self._kernel_parameter = p("kernel_parameter", 10.0, "Huber threshold or DCS phi", (1e-6, 1e6))
        self._every_n = p("optimize_every_n_updates", 0, "optimise after this many updates (0: only on request)",
                          (0, 1000000))
        self._max_iterations = p("max_iterations", 100, "Levenberg-Marquardt iteration cap", (1, 100000))
        self._frame_id = p("map_frame", "map", "frame of the optimised trajectory")
        self._save_on_exit = p(
            "save_trajectory_on_exit", "", "optimise and write the TUM trajectory here at exit ('' = no)"
        )
        self._ground_truth = p("ground_truth", "", "TUM ground truth to score the trajectory against at exit ('' = no)")
        self._mode = p("mode", "offline", "offline (LM when asked) or online (iSAM2 every update)")
        if self._mode not in ("offline", "online"):
            raise UserError(f"parameter 'mode' must be 'offline' or 'online', got '{self._mode}'")
        self._odom_frame = p("odom_frame", "odom", "frame of the odometry poses, child of map -> odom")
        self._publish_tf = p("publish_map_to_odom", True, "publish map -> odom on /tf when vertices have odometry")
        self._store = BackendGraph(self._mode == "online", self._kernel, self._kernel_parameter)
        self._graph = self._store.graph   # every accepted vertex (by graph key) and edge
        self._online = self._store.online
        self._optimised: dict[int, np.ndarray] = {}
        self._odom_poses: dict[int, np.ndarray] = {}
        self._update_seconds: list[float] = []
        self._updates = 0
        self._path_pub = self.create_publisher(Path, "trajectory", LATCHED)
        self._tf_pub = self.create_publisher(TFMessage, "/tf", QoSProfile(depth=100))
        self.create_subscription(PoseGraphUpdate, "pose_graph/updates", self._on_update, POSE_GRAPH_QOS)
        self.create_service(Trigger, "~/optimize", self._on_optimize)
        self.create_service(SaveTrajectory, "~/save_trajectory", self._on_save)

    def _on_update(self, msg: PoseGraphUpdate) -> None:
        ids = [int(n.id) for n in msg.nodes]
        try:
            vertices = [Vertex(int(n.id), convert.stamp_to_s(n.stamp), convert.pose_to_matrix(n.pose))
                        for n in msg.nodes]
            odometry = {int(n.id): convert.pose_to_matrix(n.odom_pose) for n in msg.nodes if n.has_odom_pose}
            edges = [convert.edge_from_msg(e) for e in msg.edges]
            applied = self._store.apply(vertices, edges)
        except ValueError as exc:
            self.get_logger().error(f"rejected a pose-graph update (vertices {ids[:5]}{'...' if len(ids) > 5 else ''}"
                                    f", {len(msg.edges)} edges), the graph is unchanged: {exc}")
            return
        if applied.new_run and applied.run > 0:
            self.get_logger().warning(
                f"vertex 0 came again with no edge to earlier vertices: the frontend restarted, run {applied.run} "
                f"begins at graph vertex {applied.keys[0]} (the {len(self._graph.initial) - len(applied.keys)} "
                "vertices of the earlier runs stay; the new run is anchored at its own first pose)")
        for vertex_id, pose in odometry.items():
            self._odom_poses[applied.keys[vertex_id]] = pose
        if self._online is not None:
            self._update_seconds.append(applied.seconds)
        self._updates += 1
        if self._online is not None:
            self._optimised = self._online.poses()
            self._publish()
        elif self._every_n and self._updates % self._every_n == 0:
            self._optimise()

    def _publish(self) -> None:
        now_s = self.get_clock().now().nanoseconds * 1e-9
        self._path_pub.publish(convert.path_msg(self._graph.stamps, self._optimised, self._frame_id, now_s))
        with_odometry = [v for v in self._odom_poses if v in self._optimised]
        if self._publish_tf and with_odometry:
            # map -> odom = (camera in map) (camera in odom)^-1 at the newest vertex that has both.
            latest = max(with_odometry, key=lambda v: self._graph.stamps[v])
            map_from_odom = self._optimised[latest] @ np.linalg.inv(self._odom_poses[latest])
            transform = matrix_transform(map_from_odom, convert.s_to_stamp(self._graph.stamps[latest]),
                                         self._frame_id, self._odom_frame)
            self._tf_pub.publish(TFMessage(transforms=[transform]))

    def _optimise(self) -> tuple[bool, str]:
        """(success, summary); a graph gtsam cannot optimise is an error line, and the last estimate stays."""
        try:
            result = self._store.optimise(self._max_iterations)
        except ValueError as exc:
            message = f"optimisation of {len(self._graph.initial)} poses failed, the last estimate stays: {exc}"
            self.get_logger().error(message)
            return False, message
        self._optimised = result.poses
        self._publish()
        runs = self._store.run + 1
        summary = (f"optimised {len(self._graph.initial)} poses, {len(self._graph.edges)} edges in "
                   f"{result.seconds * 1000:.1f} ms ({result.iterations} iterations, error "
                   f"{result.initial_error:.4g} -> {result.final_error:.4g})" + (f", {runs} runs" if runs > 1 else ""))
        self.get_logger().info(summary)
        return True, summary

    def _on_optimize(self, _request, response):
        if not self._graph.initial:
            response.success, response.message = False, "the pose graph is empty"
            return response
        response.success, response.message = self._optimise()
        return response

    def _on_save(self, request: SaveTrajectory.Request, response: SaveTrajectory.Response):
        if not request.path:
            response.success, response.message = False, "no path given"
            return response
        poses = self._optimised or self._graph.initial
        vertices = sorted(poses, key=lambda v: self._graph.stamps[v])
        try:
            write_tum_trajectory(request.path, [self._graph.stamps[v] for v in vertices], [poses[v] for v in vertices])
        except OSError as exc:
            response.success, response.message = False, f"cannot write '{request.path}': {exc}"
            return response
        which = "optimised" if self._optimised else "initial (not optimised yet)"
        response.success, response.pose_count = True, len(vertices)
        response.message = f"wrote {len(vertices)} {which} poses to {request.path}"
        return response


    def destroy_node(self):
        if self._update_seconds:
            ms = 1000 * np.array(self._update_seconds)
            self.get_logger().info(f"online updates: {len(ms)}, mean {ms.mean():.1f} ms, max {ms.max():.1f} ms")
        if self._save_on_exit and self._graph.initial:
            # Offline mode optimises once now; online mode keeps the incremental estimate it published.
            if (self._online is None or not self._optimised) and not self._optimise()[0]:
                self.get_logger().error(f"writing the {'last' if self._optimised else 'initial'} estimate instead")
            estimate = self._optimised or self._graph.initial
            vertices = sorted(estimate, key=lambda v: self._graph.stamps[v])
            stamps = [self._graph.stamps[v] for v in vertices]
            poses = [estimate[v] for v in vertices]
            try:
                write_tum_trajectory(self._save_on_exit, stamps, poses)
                self.get_logger().info(f"wrote {len(vertices)} poses to {self._save_on_exit}")
            except OSError as exc:
                self.get_logger().error(f"cannot write the trajectory to '{self._save_on_exit}': {exc}")
            if self._ground_truth:
                try:
                    ate = absolute_trajectory_error(*read_tum_trajectory(self._ground_truth), stamps, poses)
                    rpe = relative_pose_error(*read_tum_trajectory(self._ground_truth), stamps, poses)
                    self.get_logger().info(
                        f"ATE {ate.rmse_m:.4f} m RMSE over {ate.pairs} poses (max {ate.max_m:.4f} m); "
                        f"RPE {rpe.translation_rmse_m:.4f} m / {rpe.rotation_rmse_deg:.2f} deg per "
                        f"{rpe.interval_s:g} s, against {self._ground_truth}"
                    )
                except (OSError, ValueError) as exc:
                    self.get_logger().error(f"cannot score against the ground truth: {exc}")
        super().destroy_node()


def main(args=None):
    return run_node(GraphBackendNode, args)


if __name__ == "__main__":
    raise SystemExit(main())
