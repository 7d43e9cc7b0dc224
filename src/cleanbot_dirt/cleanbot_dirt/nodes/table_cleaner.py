"""table_cleaner node: the PR2 cleans the table in front of it, learning what wiping does (thesis ch. 5).

Action clean_table (cleanbot_msgs/CleanTable): one run of cleanbot_dirt.table_cleaning (perceive, learn, act,
verify; or the sweeping baseline), feedback per stage, a result with the learned matrix, the cells wiped, the
times and the stop reason. The learned counts are saved atomically to transitions_dir/wiping_transitions_k<K>.npz
(with a PNG of P-hat beside it) and a goal with reuse_learned starts from them on the next table.

What the cleaner sees and moves (nothing else; it never reads the arm action's cells_wiped / cells_changed, which
are the simulator's ground truth):
- the head RGB-D camera: camera/rgb/image_color (rgb8 or bgr8), camera/depth/image (32FC1 metres or 16UC1
  millimetres, REP-118), camera/rgb/camera_info, sensor-data QoS; a view is the first colour and depth pair with
  equal stamps received after the request;
- /tf: the transform arm_frame -> the images' frame, as a direct parent -> child pair (the simulator's base_link ->
  head_camera_optical_frame; a robot with a longer chain needs it flattened by a tf relay);
- /joint_states for the right arm, and arm_controller/execute_trajectory (cleanbot_msgs/ExecuteTrajectory) to wipe.
The arm model is Pr2RightArm with the scenario's torso height (parameter scenario), its world the URDF's root
(base_footprint) under arm_frame; the views are moved there through the URDF's fixed base_footprint -> arm_frame.

A goal the cleaner cannot serve ends with success = false and the reason: no table in view, a table out of the
arm's reach, K larger than the colours present, no view (no depth image, no camera_info, no transform) within
view_timeout_s, no arm; an arm motion that aborts is recovered from inside the run (the arm parks again, the table
is observed again) and only max_arm_failures failures in a row end it: success = false, the goal aborted, the
stop reason saying why, and what was learned up to then in the result and saved.
"""
from __future__ import annotations

import dataclasses
import threading
import time
from collections import deque
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure
from rclpy.action import ActionServer, CancelResponse, GoalResponse
from rclpy.callback_groups import MutuallyExclusiveCallbackGroup, ReentrantCallbackGroup
from sensor_msgs.msg import CameraInfo, Image, JointState
from tf2_msgs.msg import TFMessage

from cleanbot_coverage.arm_kinematics import Pr2RightArm, wrapped_difference
from cleanbot_coverage.convert import joint_trajectory
from cleanbot_dirt.plots import draw_transition_matrix
from cleanbot_dirt.table_cleaning import (
    ArmMotionFailed,
    TableCleaningParameters,
    TableCleaningReport,
    clean_table,
    sweep_table,
)
from cleanbot_dirt.table_perception import TableNotFound, TableParameters
from cleanbot_dirt.wiping_motion import WipingMotionParameters
from cleanbot_dirt.wiping_policy import DEFAULT_ALPHA, THESIS_STOP_CHANGE
from cleanbot_dirt.wiping_transitions import THESIS_BETA, load_transitions, save_transitions
from cleanbot_models.pinhole import frame_points
from cleanbot_models.scenario import find_scenario
from cleanbot_msgs.action import CleanTable, ExecuteTrajectory
from cleanbot_slam.convert import camera_from_info, rgbd_from_msgs
from cleanbot_tools.actions import GoalNotDone, GoalStopped, RaceFreeActionClient, run_goal
from cleanbot_tools.errors import UserError
from cleanbot_tools.files import save_figure_png
from cleanbot_tools.guarded_node import GuardedNode
from cleanbot_tools.node_main import run_node
from cleanbot_tools.parameters import declare
from cleanbot_tools.qos import sensor_subscription
from cleanbot_tools.stamps import stamp_to_s
from cleanbot_tools.transforms import transform_to_matrix

POLICIES = ("learned", "sweeping")
# After a failed arm motion the arm counts as stopped once the joint states of this many (simulated) seconds agree;
# the history kept covers that up to 1000 states a second.
AT_REST_S = 0.3
ARM_HISTORY_STATES = 400


class ViewUnavailable(RuntimeError):
    """No complete view (colour, depth, intrinsics, transform) arrived in time; the message says what is missing."""


class _RosTable:
    """The TableRobot of cleanbot_dirt.table_cleaning over the node's topics and the arm action."""

    def __init__(self, node: TableCleanerNode, goal_handle):
        self.node, self.goal_handle = node, goal_handle

    def observe(self) -> tuple[np.ndarray, np.ndarray]:
        if self.goal_handle.is_cancel_requested or self.node.stop_requested.is_set():
            raise GoalStopped("before the next view")
        return self.node.fresh_view()

    def execute(self, trajectory) -> float:
        return self.node.run_on_arm(self.goal_handle, trajectory)

    def arm_positions(self) -> np.ndarray:
        return self.node.arm_positions()


class TableCleanerNode(GuardedNode):
    def __init__(self, **node_options):
        super().__init__("table_cleaner", **node_options)
        p = lambda *a, **k: declare(self, *a, **k)  # noqa: E731
        scenario_name = p("scenario", "table", "scenario whose PR2 torso height the arm model takes "
                                               "(config/scenarios/<name>.yaml or a path)")
        scenario_dir = p("scenario_dir", "", "extra folder searched for scenarios before the installed ones")
        self._arm_frame = p("arm_frame", "base_link", "frame of the arm model and of the table's points (the "
                            "parent of the camera frame on /tf)")
        self._classes = p("classes", 2, "colour classes K when a goal asks for 0 (2: a plain table with paint; 3: "
                          "a two-coloured cloth)", (1, 16))
        self._clustering = p("clustering", "em", "colour clustering when a goal names none: em or kmeans")
        self._alpha = p("alpha", DEFAULT_ALPHA, "Eq. 5.4: weight of the expected change against the tool's travel "
                        "in metres (ours; the thesis gives none)", (0.0, 1.0))
        beta = p("beta", THESIS_BETA, "Eq. 5.10: learning ends when every variance of P-hat is below this",
                 (1e-9, 1.0))
        stop_change = p("stop_change", THESIS_STOP_CHANGE, "Sec. 5.1.5: a plan ends when no wipe lowers the "
                        "expected cleanable cells (Eq. 5.11, weighted) by this much", (1e-6, 10.0))
        cell_size = p("cell_size_m", 0.04, "side of a table cell (the thesis: one tool footprint, 4 cm)",
                      (0.005, 0.5))
        max_learning = p("max_learning_actions", 12, "learning actions at most before acting anyway", (0, 1000))
        max_rounds = p("max_rounds", 8, "plan / wipe / observe rounds at most", (1, 1000))
        max_failures = p("max_arm_failures", 2, "arm motions that fail in a row before the run stops", (1, 100))
        speed = p("speed_fraction", 0.5, "arm speed as a fraction of the URDF velocity limits", (0.01, 1.0))
        self._view_timeout_s = p("view_timeout_s", 10.0, "seconds to wait for a complete fresh view (colour, "
                                 "depth, camera_info, transform)", (0.1, 600.0))
        self._arm_timeout_s = p("arm_timeout_s", 600.0, "seconds to wait for the arm beyond a trajectory's own "
                                "duration", (1.0, 86400.0))
        self._transitions_dir = Path(p("transitions_dir", "results/table_cleaner", "folder of the learned "
                                       "transition counts (wiping_transitions_k<K>.npz) and their PNG"))
        self._seed = p("seed", 0, "seed of the run's random choices (RANSAC, clustering, IK restarts)",
                       (0, 2**31 - 1))
        try:
            self._cleaning = TableCleaningParameters(
                classes=self._classes, clustering=self._clustering, beta=beta, alpha=self._alpha,
                stop_change=stop_change, max_learning_actions=max_learning, max_rounds=max_rounds,
                max_arm_failures=max_failures, table=TableParameters(cell_size_m=cell_size),
                motion=WipingMotionParameters(speed_fraction=speed))
        except ValueError as exc:
            raise UserError(f"parameters: {exc}") from None
        try:
            scenario = find_scenario(scenario_name, [scenario_dir])
            if scenario.pr2 is None:
                raise ValueError(f"scenario '{scenario.name}' has no PR2")
            self._arm = Pr2RightArm((0.0, 0.0, 0.0), scenario.pr2.torso_m)
            # The arm model's frame is the URDF's root on the floor; arm_frame (base_link) lies 5 cm above it.
            self._model_from_arm_frame = self._arm.link_pose(self._arm_frame)
        except (OSError, ValueError, UserError) as exc:
            raise UserError(f"parameter 'scenario': {exc}") from None

        self._lock = threading.Condition()
        self._rgb: dict[float, Image] = {}
        self._depth: dict[float, Image] = {}
        self._info: CameraInfo | None = None
        self._camera_transforms: dict[str, np.ndarray] = {}
        self._arm_q: np.ndarray | None = None
        self._arm_stamp = -np.inf
        self._arm_history: deque[tuple[float, np.ndarray]] = deque(maxlen=ARM_HISTORY_STATES)
        # The stamp of the first joint state heard at the end of the last arm motion: a view must be newer (frames
        # rendered while the arm was still in view may arrive after the arm's result).
        self._settled_stamp = -np.inf
        self._frames_seen = 0
        sensors = ReentrantCallbackGroup()
        qos = sensor_subscription()
        self.create_subscription(Image, "camera/rgb/image_color", lambda m: self._on_image(m, self._rgb), qos,
                                 callback_group=sensors)
        self.create_subscription(Image, "camera/depth/image", lambda m: self._on_image(m, self._depth), qos,
                                 callback_group=sensors)
        self.create_subscription(CameraInfo, "camera/rgb/camera_info", self._on_info, qos, callback_group=sensors)
        self.create_subscription(TFMessage, "/tf", self._on_tf, 100, callback_group=sensors)
        self.create_subscription(JointState, "/joint_states", self._on_joint_states, 50, callback_group=sensors)
        self._arm_client = RaceFreeActionClient(self, ExecuteTrajectory, "arm_controller/execute_trajectory",
                                                callback_group=MutuallyExclusiveCallbackGroup())
        self._busy = threading.Lock()
        self.executor_threads = 4
        self._server = ActionServer(self, CleanTable, "clean_table", execute_callback=self._on_goal,
                                    goal_callback=self._on_goal_request,
                                    cancel_callback=lambda _h: CancelResponse.ACCEPT,
                                    callback_group=ReentrantCallbackGroup())
        self.get_logger().info(f"cleaning tables for the PR2 of scenario '{scenario.name}' (torso "
                               f"{scenario.pr2.torso_m:g} m, arm frame {self._arm_frame}); K = {self._classes}, "
                               f"{self._clustering}, alpha {self._alpha:g}; learned transitions in "
                               f"{self._transitions_dir}")

    # --- sensors -------------------------------------------------------------------------------
    def _on_image(self, msg: Image, store: dict) -> None:
        with self._lock:
            store[stamp_to_s(msg.header.stamp)] = msg
            while len(store) > 8:
                store.pop(min(store))
            self._lock.notify_all()

    def _on_info(self, msg: CameraInfo) -> None:
        with self._lock:
            self._info = msg

    def _on_tf(self, msg: TFMessage) -> None:
        with self._lock:
            for t in msg.transforms:
                if t.header.frame_id == self._arm_frame:
                    self._camera_transforms[t.child_frame_id] = transform_to_matrix(t.transform)

    def _on_joint_states(self, msg: JointState) -> None:
        names = list(msg.name)
        if all(n in names for n in self._arm.joint_names) and len(msg.position) == len(names):
            with self._lock:
                self._arm_q = np.array([msg.position[names.index(n)] for n in self._arm.joint_names], float)
                self._arm_stamp = stamp_to_s(msg.header.stamp)
                self._arm_history.append((self._arm_stamp, self._arm_q))
                self._lock.notify_all()

    def fresh_view(self) -> tuple[np.ndarray, np.ndarray]:
        """Points (arm frame) and colours (0..1) of the first colour / depth pair stamped after this call and after
        the arm settled."""
        deadline = time.monotonic() + self._view_timeout_s
        with self._lock:
            after = max([*self._rgb, *self._depth, self._settled_stamp], default=-np.inf)
            while True:
                paired = sorted(s for s in self._rgb if s in self._depth and s > after)
                if paired and self._info is not None:
                    rgb_msg, depth_msg, info = self._rgb[paired[0]], self._depth[paired[0]], self._info
                    camera = self._camera_transforms.get(rgb_msg.header.frame_id)
                    if camera is not None:
                        break
                if self.stop_requested.is_set() or not self._lock.wait(max(0.0, deadline - time.monotonic())):
                    raise ViewUnavailable(self._missing(after))
        # The SLAM package's converters, the one decoding of an RGB-D pair and a CameraInfo (REP-118 depth in
        # 32FC1 metres or 16UC1 millimetres; bgr8 turned to rgb; sizes and intrinsics checked).
        try:
            rgb, depth = rgbd_from_msgs(rgb_msg, depth_msg)
        except ValueError as exc:
            raise ViewUnavailable(str(exc)) from exc
        try:
            intrinsics = camera_from_info(info).intrinsics
        except ValueError as exc:
            raise ViewUnavailable(f"the camera_info is unusable: {exc}") from exc
        optical, colours = frame_points(depth, rgb, intrinsics, max_depth_m=np.inf, stride=1)
        model_from_camera = self._model_from_arm_frame @ camera
        return optical @ model_from_camera[:3, :3].T + model_from_camera[:3, 3], colours

    def _missing(self, after: float) -> str:
        new_rgb = sum(s > after for s in self._rgb)
        new_depth = sum(s > after for s in self._depth)
        parts = []
        if not new_rgb:
            parts.append("no colour image on camera/rgb/image_color")
        if not new_depth:
            parts.append("no depth image on camera/depth/image")
        if new_rgb and new_depth:
            parts.append("no colour and depth images with equal stamps")
        if self._info is None:
            parts.append("no camera/rgb/camera_info")
        frames = {m.header.frame_id for m in self._rgb.values()}
        if frames and not frames & set(self._camera_transforms):
            parts.append(f"no /tf from {self._arm_frame} to {', '.join(sorted(frames))}")
        return f"no view of the table within {self._view_timeout_s:g} s: {'; '.join(parts) or 'unknown'}"

    def arm_positions(self) -> np.ndarray:
        deadline = time.monotonic() + self._view_timeout_s
        with self._lock:
            while self._arm_q is None:
                if not self._lock.wait(0.1) and time.monotonic() > deadline:
                    raise ArmMotionFailed(f"no right-arm positions on /joint_states within "
                                          f"{self._view_timeout_s:g} s")
            return self._arm_q.copy()

    # --- the arm -------------------------------------------------------------------------------
    def run_on_arm(self, goal_handle, trajectory) -> float:
        """Run a WipingTrajectory; the seconds it took (the trajectory's duration). Raises ArmMotionFailed."""
        if not self._arm_client.wait_for_server(timeout_sec=10.0):
            raise ArmMotionFailed("no arm_controller/execute_trajectory action server")
        # The controller starts from where the arm is: the trajectory's first row is that configuration.
        message = joint_trajectory(self._arm.joint_names, trajectory.times_s[1:], trajectory.joints[1:])
        try:
            result = run_goal(self._arm_client, ExecuteTrajectory.Goal(trajectory=message),
                              trajectory.duration_s + self._arm_timeout_s,
                              lambda: goal_handle.is_cancel_requested or self.stop_requested.is_set())
        except GoalStopped:
            raise      # the clean_table goal is cancelled or the node stops: the run ends (not an arm failure)
        except GoalNotDone as exc:
            self._wait_until_settled(None)
            raise ArmMotionFailed(f"the arm's trajectory: {exc}") from None
        if not result.success:
            self._wait_until_settled(None)
            raise ArmMotionFailed(f"the arm did not finish the trajectory: {result.message or 'no reason given'}")
        self._wait_until_settled(trajectory.joints[-1])
        return trajectory.duration_s

    def _wait_until_settled(self, final: np.ndarray | None, tolerance_rad: float = 1e-3) -> None:
        """Wait (up to view_timeout_s) until the joint states heard show the arm at `final`, or, with None (a motion
        that failed: where it stopped is unknown), at rest for AT_REST_S of their stamps; the next view, and
        arm_positions() for the next trajectory, are then newer than that (the states of a loaded machine arrive
        late: the recovery after a cancel once started from a stale state and was refused as too fast)."""
        deadline = time.monotonic() + self._view_timeout_s
        with self._lock:
            before = self._arm_stamp
            while time.monotonic() < deadline and not self.stop_requested.is_set():
                if self._arm_q is not None and self._arm_stamp > before:
                    if final is not None and np.abs(wrapped_difference(self._arm_q, final)).max() < tolerance_rad:
                        break
                    if final is None and self._at_rest():
                        break
                self._lock.wait(0.1)
            self._settled_stamp = self._arm_stamp

    def _at_rest(self, tolerance_rad: float = 1e-4) -> bool:
        """Whether the states heard over the last AT_REST_S (by their stamps) all equal the newest one."""
        newest_stamp, newest = self._arm_history[-1]
        if newest_stamp - self._arm_history[0][0] < AT_REST_S:
            return False
        return all(np.abs(wrapped_difference(q, newest)).max() < tolerance_rad
                   for stamp, q in self._arm_history if stamp >= newest_stamp - AT_REST_S)

    # --- goals ---------------------------------------------------------------------------------
    def _on_goal_request(self, _goal) -> GoalResponse:
        if self._busy.locked():
            self.get_logger().warning("rejected a clean_table goal: another table is being cleaned")
            return GoalResponse.REJECT
        return GoalResponse.ACCEPT

    def _transitions_path(self, classes: int) -> Path:
        return self._transitions_dir / f"wiping_transitions_k{classes}.npz"

    def _on_goal(self, goal_handle) -> CleanTable.Result:
        with self._busy:
            try:
                return self._serve(goal_handle)
            except GoalStopped as exc:
                why = "cancelled" if goal_handle.is_cancel_requested else "aborted: the node is stopping"
                message = f"{why} ({exc})"
            except (TableNotFound, ValueError, ViewUnavailable, ArmMotionFailed) as exc:
                message = f"cannot clean the table: {exc}"
            except Exception as exc:   # noqa: BLE001 - a goal never ends the node
                self.unexpected_errors["clean_table"] += 1
                message = f"cannot clean the table: unexpected {type(exc).__name__}: {exc}"
            self.get_logger().error(message)
            if goal_handle.is_cancel_requested:
                goal_handle.canceled()
            else:
                goal_handle.abort()
            return CleanTable.Result(success=False, message=message, stop_reason=message)

    def _serve(self, goal_handle) -> CleanTable.Result:
        goal = goal_handle.request
        policy = goal.policy or "learned"
        if policy not in POLICIES:
            raise ValueError(f"unknown policy '{policy}' (one of {', '.join(POLICIES)})")
        classes = int(goal.classes) or self._classes
        parameters = dataclasses.replace(self._cleaning, classes=classes,
                                         clustering=goal.clustering or self._clustering,
                                         alpha=float(goal.alpha) if goal.alpha >= 0 else self._alpha)
        transitions = None
        if goal.reuse_learned and self._transitions_path(classes).exists():
            transitions, _ = load_transitions(self._transitions_path(classes))
        robot = _RosTable(self, goal_handle)
        rng = np.random.default_rng(self._seed)

        def progress(stage: str, text: str) -> None:
            goal_handle.publish_feedback(CleanTable.Feedback(stage=stage, text=text))
            self.get_logger().info(f"{stage}: {text}")

        if policy == "learned":
            report = clean_table(robot, self._arm, parameters, rng, transitions, progress)
        else:
            report = sweep_table(robot, self._arm, parameters, rng)
        result = self._result(report, classes)
        if policy == "learned" and report.transitions is not None:
            result.transitions_file = str(self._save(report, classes))
        result.message = (f"{policy}: {report.cell_count} cells ({report.reachable_cells} within reach), "
                          f"{len(report.learning_cells)} learning cells, {report.cleaning_steps} cleaning steps in "
                          f"{len(report.rounds)} rounds; execution {report.execution_time_s:.1f} s (arm "
                          f"{report.motion_time_s:.1f} s); {report.stop_reason}")
        # A run the arm stopped keeps what it learned (saved above) and says so; the goal ends aborted.
        if report.completed:
            self.get_logger().info(result.message)
            goal_handle.succeed()
        else:
            self.get_logger().error(result.message)
            goal_handle.abort()
        return result

    def _result(self, report: TableCleaningReport, classes: int) -> CleanTable.Result:
        result = CleanTable.Result(success=report.completed, stop_reason=report.stop_reason, cells=report.cell_count,
                                   reachable_cells=report.reachable_cells, classes=classes,
                                   rounds=len(report.rounds), cleaning_steps=report.cleaning_steps,
                                   converged=report.converged, learning_time_s=report.learning_time_s,
                                   execution_time_s=report.execution_time_s, motion_time_s=report.motion_time_s,
                                   perception_time_s=report.perception_time_s,
                                   planning_time_s=report.planning_time_s, arm_failures=report.arm_failures)
        result.learning_cells = [int(c) for c in report.learning_cells]
        result.cells_wiped = [int(c) for r in report.rounds for c in r]
        if report.transitions is not None:
            result.transition = report.transitions.estimate().ravel().tolist()
            result.transition_counts = report.transitions.counts.ravel().tolist()
        return result

    def _save(self, report: TableCleaningReport, classes: int) -> Path:
        path = self._transitions_path(classes)
        path.parent.mkdir(parents=True, exist_ok=True)
        save_transitions(path, report.transitions, report.class_colours_lab)
        figure = Figure(figsize=(4.8, 4.2))
        draw_transition_matrix(figure.add_subplot(1, 1, 1), report.transitions.estimate(),
                               title=f"learned P-hat, K = {classes} ({len(report.learning_cells)} learning cells)")
        figure.tight_layout()
        save_figure_png(figure, path.with_suffix(".png"))
        return path


def main(args=None):
    return run_node(TableCleanerNode, args)


if __name__ == "__main__":
    raise SystemExit(main())
