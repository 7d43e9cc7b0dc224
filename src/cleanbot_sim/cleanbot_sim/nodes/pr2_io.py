"""The sim node's topics, services and action for the PR2: /joint_states, the head RGB-D camera, the head
camera's object scan (~/scan_object, cleanbot_msgs/ScanObject: the cloud of a scenario object as the head sees it,
cleanbot_sim.object_scanner; the coverage planner's input), the right arm's trajectory action
(arm_controller/execute_trajectory) and topic (arm_controller/command), and, where the scenario has a table,
ground_truth/table_paint (for evaluation only: nav_msgs/OccupancyGrid in map, one cell per table cell, 100 paint,
0 cloth; latched, sent at start and whenever a wipe changes a cell)."""
from __future__ import annotations

import math
import time

import numpy as np
from nav_msgs.msg import OccupancyGrid
from rclpy.action import ActionServer, CancelResponse, GoalResponse
from rclpy.callback_groups import ReentrantCallbackGroup
from sensor_msgs.msg import JointState
from tf2_msgs.msg import TFMessage
from trajectory_msgs.msg import JointTrajectory

from cleanbot_models.pr2 import head_camera_position
from cleanbot_msgs.action import ExecuteTrajectory
from cleanbot_msgs.srv import ScanObject
from cleanbot_sim.manipulation import ManipulationSimulation
from cleanbot_sim.nodes.sim_common import CameraPublisher, Periodic
from cleanbot_sim.object_scanner import sample_object_cloud
from cleanbot_sim.pr2 import TrajectoryRejected
from cleanbot_sim.robot_frames import matrix_transform
from cleanbot_sim.table_surface import PAINT, TableSurface
from cleanbot_tools.grid_messages import occupancy_grid_msg
from cleanbot_tools.point_clouds import points_to_cloud
from cleanbot_tools.qos import LATCHED
from cleanbot_tools.stamps import s_to_stamp

HEAD_CAMERA_FRAME = "head_camera_optical_frame"
# The head camera's double-precision position and pybullet's single-precision pose of it agree to this (object_scanner).
HEAD_CAMERA_AGREEMENT_M = 1e-5


def _trajectory_arrays(msg: JointTrajectory):
    times = [p.time_from_start.sec + p.time_from_start.nanosec * 1e-9 for p in msg.points]
    positions = [list(p.positions) for p in msg.points]
    widths = {len(q) for q in positions}
    if len(widths) > 1 or (widths and widths.pop() != len(msg.joint_names)):
        raise TrajectoryRejected(f"every point needs one position per joint ({len(msg.joint_names)})")
    return msg.joint_names, times, positions


def table_paint_grid(table: TableSurface, stamp) -> OccupancyGrid:
    """The table's true paint (ground_truth/table_paint): one grid cell per TableSurface cell, 100 paint, 0 cloth,
    in map, its origin the table top's low-x low-y corner. The resolution is the surface's cell pitch along x
    (size / cols: the setup's cell_size_m where the size is a whole number of cells; the grid must cover the
    surface's cells, not cells of the nominal size)."""
    s = table.setup
    cells = np.where(table.classes == PAINT, 100, 0)
    msg = occupancy_grid_msg(cells, s.size_xy[0] / table.cols,
                             (s.center_xy[0] - s.size_xy[0] / 2, s.center_xy[1] - s.size_xy[1] / 2), "map", stamp)
    msg.info.origin.position.z = float(s.top_z)
    return msg


# Seconds of /joint_states the publisher's history keeps for a reader that falls behind (reliable, keep last).
JOINT_STATES_HISTORY_S = 60.0
MIN_JOINT_STATES_DEPTH = 2000


class Pr2Interface:
    def __init__(self, node, sim: ManipulationSimulation, periods: dict):
        self.node, self.sim = node, sim
        self._periodic = Periodic(periods)
        # A minute of states: a subscriber that judges the executed motion from every state (coverage_planner) fell
        # behind on a loaded machine and lost the states a shorter history overwrote (a 20-deep one; in CI a
        # 2000-deep one at 400 Hz: 6206 of about 17 000 heard, 19 % of the patches judged touched). About 1.2 kB a
        # state (30 joints): 24 000 at 400 Hz are some 28 MB.
        depth = MIN_JOINT_STATES_DEPTH
        if periods.get("joint_states"):
            depth = max(depth, math.ceil(JOINT_STATES_HISTORY_S / periods["joint_states"]))
        self._joint_pub = node.create_publisher(JointState, "/joint_states", depth)
        self._camera = CameraPublisher(node, sim.config.camera, HEAD_CAMERA_FRAME) if periods.get("camera") else None
        self._tf_pub = node.create_publisher(TFMessage, "/tf", 20)
        node.create_subscription(JointTrajectory, "arm_controller/command", self._on_command, 10)
        self._action = ActionServer(node, ExecuteTrajectory, "arm_controller/execute_trajectory",
                                    execute_callback=self._execute, goal_callback=lambda _goal: GoalResponse.ACCEPT,
                                    cancel_callback=lambda _handle: CancelResponse.ACCEPT,
                                    callback_group=ReentrantCallbackGroup())
        viewpoint = self._scan_viewpoint()
        # The scan looks from the URDF's chain in double precision; it must be the camera pybullet renders from.
        rendered = sim.pr2.head_camera_pose()[:3, 3]
        if np.abs(viewpoint - rendered).max() > HEAD_CAMERA_AGREEMENT_M:
            node.get_logger().warning(f"the object scan's head camera {viewpoint.round(4).tolist()} is not the "
                                      f"rendered one {rendered.round(4).tolist()}")
        node.create_service(ScanObject, "~/scan_object", self._on_scan_object)
        self._table_paint_pub, self._table_paint_version = None, None
        if sim.table is not None:
            self._table_paint_pub = node.create_publisher(OccupancyGrid, "ground_truth/table_paint", LATCHED)
            self._send_table_paint()

    def _send_table_paint(self) -> None:
        self.node.send(self._table_paint_pub, table_paint_grid(self.sim.table, s_to_stamp(self.sim.time_s)))
        self._table_paint_version = self.sim.table.version

    def describe(self) -> str:
        scenario, table = self.sim.scenario, self.sim.table
        what = (f"table {table.cols}x{table.rows} cells, {int((table.classes == PAINT).sum())} with paint" if table
                else f"{len(scenario.objects)} object parts")
        k = self.sim.config.camera
        camera = (f"head camera {k.width}x{k.height} at {1 / self._periodic.periods['camera']:g} Hz" if self._camera
                  else "head camera off")
        return f"scenario '{scenario.name}' (PR2, base fixed): {what}; {camera}"

    # --- the head camera's object scan ----------------------------------------------------------
    def _scan_viewpoint(self) -> np.ndarray:
        """Where the head camera is now: the scenario's base pose, the simulated torso lift and head pan / tilt."""
        with self.node.lock:
            names, positions = self.sim.pr2.joint_states()
        joint = dict(zip(names, positions))
        return head_camera_position(self.sim.scenario.pr2.base_xy_yaw, joint["torso_lift_joint"],
                                    (joint["head_pan_joint"], joint["head_tilt_joint"]))

    def _on_scan_object(self, request: ScanObject.Request, response: ScanObject.Response) -> ScanObject.Response:
        viewpoint = self._scan_viewpoint()
        try:
            # Between two steps of the world: the scan's ray tests run in a pybullet world of their own.
            with self.node.lock:
                points = sample_object_cloud(self.sim.scenario, request.object_name, viewpoint)
                stamp = s_to_stamp(self.sim.time_s)
        except ValueError as exc:
            response.success, response.message = False, str(exc)
            self.node.get_logger().error(f"scan_object: {exc}")
            return response
        response.success = True
        response.cloud = points_to_cloud(points, "map", stamp)
        response.message = (f"'{request.object_name}': {len(points)} points seen from the head camera at "
                            f"{viewpoint.round(4).tolist()}")
        self.node.get_logger().info(f"scan_object: {response.message}")
        return response

    # --- trajectories --------------------------------------------------------------------------
    def _start(self, msg: JointTrajectory):
        """Validate and start a trajectory; TrajectoryRejected (with the reason) when it is not acceptable."""
        names, times, positions = _trajectory_arrays(msg)
        with self.node.lock:
            if self.sim.pr2.moving:
                raise TrajectoryRejected("the arm is executing another trajectory")
            trajectory = self.sim.pr2.validate(names, times, positions)
            self.sim.pr2.start(trajectory, self.sim.time_s)
            counts = (self.sim.wiped_cells, self.sim.changed_cells)
        return trajectory, counts

    def _on_command(self, msg: JointTrajectory) -> None:
        try:
            self._start(msg)
        except TrajectoryRejected as exc:
            self.node.get_logger().error(f"rejected arm trajectory: {exc}")

    def _execute(self, goal_handle):
        result = ExecuteTrajectory.Result()
        try:
            trajectory, (wiped_before, changed_before) = self._start(goal_handle.request.trajectory)
        except TrajectoryRejected as exc:
            result.success, result.message = False, f"rejected: {exc}"
            self.node.get_logger().error(f"rejected arm trajectory: {exc}")
            goal_handle.abort()
            return result
        feedback = ExecuteTrajectory.Feedback()
        start_s = self.sim.time_s
        while True:
            with self.node.lock:
                moving = self.sim.pr2.moving
                elapsed = self.sim.time_s - start_s
            if not moving:
                break
            if goal_handle.is_cancel_requested:
                with self.node.lock:
                    self.sim.pr2.cancel()
                goal_handle.canceled()
                result.message = f"cancelled after {elapsed:.2f} s"
                return result
            feedback.time_from_start_s = elapsed
            feedback.progress = float(min(1.0, elapsed / trajectory.times_s[-1]))
            goal_handle.publish_feedback(feedback)
            time.sleep(0.02)
        with self.node.lock:
            reached = self.sim.pr2.arm_positions()
            wiped, changed = self.sim.wiped_cells - wiped_before, self.sim.changed_cells - changed_before
        error = np.abs(np.angle(np.exp(1j * (reached - trajectory.positions[-1]))))
        result.success, result.max_position_error_rad = True, float(error.max())
        result.cells_wiped, result.cells_changed = wiped, changed
        result.message = (f"executed {len(trajectory.times_s)} points in {trajectory.times_s[-1]:.2f} s; "
                          f"sponge came onto {wiped} cells, {changed} changed colour")
        goal_handle.succeed()
        return result

    # --- one simulation step -------------------------------------------------------------------
    def step(self) -> None:
        sim, send = self.sim, self.node.send
        sim.step()
        stamp = s_to_stamp(sim.time_s)
        if self._table_paint_pub is not None and sim.table.version != self._table_paint_version:
            self._send_table_paint()
        if self._periodic.due("joint_states", sim.time_s):
            names, positions = sim.pr2.joint_states()
            msg = JointState(name=names, position=positions.tolist())
            msg.header.stamp = stamp
            send(self._joint_pub, msg)
        if self._camera is not None and self._periodic.due("camera", sim.time_s):
            base = sim.pr2.link_pose("base_link")
            send(self._tf_pub, TFMessage(transforms=[
                matrix_transform(base, stamp, "map", "base_link"),
                matrix_transform(np.linalg.inv(base) @ sim.pr2.head_camera_pose(), stamp, "base_link",
                                 HEAD_CAMERA_FRAME)]))
            self._camera.publish(*self._camera.timed_render(sim.render), stamp)

    def summary(self) -> str:
        camera = self._camera.summary() if self._camera else ""
        return f"sponge came onto {self.sim.wiped_cells} table cells, {self.sim.changed_cells} changed colour{camera}"

