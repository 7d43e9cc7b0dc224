"""coverage_planner node: plans a sponge path over an object surface for the PR2's right arm (thesis ch. 4).

Action plan_coverage (cleanbot_msgs/PlanCoverage). The goal's cloud (world frame, i.e. the simulator's `map`)
is planned when it holds points; an empty cloud with an object_name asks the object_scan_service
(cleanbot_msgs/ScanObject; the simulator's /sim/scan_object, or a real robot's head camera pipeline) for that
object's cloud, waiting object_scan_timeout_s for an answer. The scenario gives what a robot knows of its room and
itself: the collision scene and the PR2's base pose and home configuration. An empty method, cost_function or
ik_samples = 0 take the node's defaults (one cleanbot_coverage.coverage_plan.PlannerOptions, validated when the
node starts and again for every goal). Feedback: the planner's stage and progress (then "execution"). Result: the
sponge poses (end_effector_path), the timed joint trajectory over the connected components of the reachable
patches that checked transfers reach (the surface legs and the checked transfers between the components,
cleanbot_coverage.arm_motion) and the figures of Tables 4.1/4.2 of that whole motion; a goal the planner cannot
serve (empty, single-point or all-NaN cloud, no valid patch, nothing reachable, no scan service or an object it
does not know, unknown method or cost function) ends with success = false and the reason in message.

Limits (issue 13): a goal's cloud may hold max_cloud_points points, it may ask for max_ik_samples IK samples per
patch, and a Joint-GTSP component may have max_gtsp_nodes nodes; beyond them the goal ends at once with the reason.
A cancel, and SIGINT or SIGTERM, reach the planner's inner loops (cleanbot_coverage.interruption): the goal ends
within about a second (cancelled, or aborted when the node stops) and the node then exits.

With execute = true the trajectory then runs on arm_controller/execute_trajectory (the simulator's PR2), preceded
by a joint-space approach from the arm's current /joint_states. The joint states received after the approach are
judged as the planner judged its own motion (cleanbot_coverage.executed_motion, at the plan's MotionParameters):
which patches the sponge face touched, counted against the planned patches and against all reachable patches (the
coverage target, the reachable surface of Sec. 4.1.2), and whether a sponge pose or an arm link along that motion
entered the object or the scene; the message reports both. The record ends at the first state heard at the plan's
last configuration (a loaded machine delivers them late; up to execution_record_timeout_s after the arm's result),
and the message names any gaps in it (states lost on the way, across which the judge draws one straight line).
"""
from __future__ import annotations

import dataclasses
import threading
import time

import numpy as np
from rclpy.action import ActionServer, CancelResponse, GoalResponse
from rclpy.callback_groups import MutuallyExclusiveCallbackGroup, ReentrantCallbackGroup
from sensor_msgs.msg import JointState

from cleanbot_coverage.arm_collision import ArmCollision
from cleanbot_coverage.arm_kinematics import wrapped_difference
from cleanbot_coverage.collision_scene import CollisionScene
from cleanbot_coverage.convert import joint_trajectory, plan_to_result
from cleanbot_coverage.coverage_plan import (
    COST_FUNCTIONS,
    DEFAULT_FIRST_STEP_IK_SAMPLES,
    DEFAULT_GTSP_RESTARTS,
    DEFAULT_MAX_GTSP_NODES,
    METHODS,
    THESIS_JOINT_SPEED_RAD_S,
    CoveragePlanningError,
    PlannerOptions,
    arm_for_scenario,
    plan_coverage,
)
from cleanbot_coverage.executed_motion import after_approach, judge_executed_motion, record_gaps
from cleanbot_coverage.interruption import PlanInterrupted, check_interrupted, interruptible
from cleanbot_coverage.joint_costs import DEFAULT_BETA
from cleanbot_coverage.sponge_sweep import SpongeSweep
from cleanbot_models.scenario import find_scenario, scenario_object_names
from cleanbot_msgs.action import ExecuteTrajectory, PlanCoverage
from cleanbot_msgs.srv import ScanObject
from cleanbot_tools.actions import GoalRejected, GoalStopped, GoalTimedOut, RaceFreeActionClient, run_goal
from cleanbot_tools.errors import UserError
from cleanbot_tools.guarded_node import GuardedNode
from cleanbot_tools.node_main import run_node
from cleanbot_tools.parameters import declare
from cleanbot_tools.point_clouds import cloud_to_points

# Feedback goes out at most this often (the planner reports from inner loops).
FEEDBACK_PERIOD_S = 0.2


class CoveragePlannerNode(GuardedNode):
    def __init__(self, **node_options):
        super().__init__("coverage_planner", **node_options)
        p = lambda *a, **k: declare(self, *a, **k)  # noqa: E731
        scenario_name = p("scenario", "objects", "scenario whose PR2 pose and scene are planned for "
                                                 "(config/scenarios/<name>.yaml or a path)")
        scenario_dir = p("scenario_dir", "", "extra folder searched for scenarios before the installed ones")
        method = p("method", "curvature_gtsp", f"planner when a goal names none: one of {', '.join(METHODS)}")
        cost_function = p("cost_function", "task_time",
                          f"cost when a goal names none: one of {', '.join(COST_FUNCTIONS)}")
        # What one goal may ask (issue 13): beyond these a plan takes many minutes or more memory than a robot's
        # computer has. Measured here (2 cores): a 41k-point toy-car cloud's patches 43 s; 1000 IK samples per
        # patch, Curvature-GTSP, 12 s; the Joint-GTSP's all-pairs step 60 s at 4160 nodes (20 samples).
        self._max_cloud_points = p("max_cloud_points", 50000, "a goal's cloud may hold at most this many points "
                                   "(patches take about a minute at 50 000 here; downsample denser scans)",
                                   (3, 10_000_000))
        self._max_ik_samples = p("max_ik_samples", 1000, "a goal may ask for at most this many IK samples per patch",
                                 (1, 1_000_000))
        max_gtsp_nodes = p("max_gtsp_nodes", DEFAULT_MAX_GTSP_NODES, "Joint-GTSP: most nodes (IK samples of the "
                           "edge-end poses) of one component; its all-pairs matrices take 12 bytes per node pair",
                           (2, 1_000_000))
        ik_samples = p("ik_samples", 3, "IK samples per patch when a goal asks for 0", (1, 1000))
        first_step_ik_samples = p("first_step_ik_samples", DEFAULT_FIRST_STEP_IK_SAMPLES,
                                  "hierarchical_joint_gtsp: IK samples of its Joint-GTSP first step (the goal's "
                                  "ik_samples go to its layered second step)", (1, 1000))
        seed = p("seed", 0, "seed of the planner's random choices (set cover ties, IK restarts)", (0, 2**31 - 1))
        time_limit_s = p("time_limit_s", 0.0, "solver budget per plan in seconds (0: the planner's own)",
                         (0.0, 3600.0))
        gtsp_restarts = p("gtsp_restarts", DEFAULT_GTSP_RESTARTS, "independent runs of the GTSP improver per "
                          "component (Curvature- and Joint-GTSP); more cost proportionally more time", (1, 64))
        beta = p("curvature_beta", DEFAULT_BETA, "Curvature-GTSP: weight of the rotation against the distance (in "
                 "metres) in Eq. 4.6; the thesis's 0.9", (0.001, 0.999))
        joint_speed = p("task_time_joint_speed_rad_s", THESIS_JOINT_SPEED_RAD_S, "Eq. 4.3's omega for every joint "
                        "in the task-time cost and figures (the thesis's 2 rad/s; 0: the URDF velocity limits); the "
                        "executed trajectory keeps the URDF limits", (0.0, 100.0))
        self._scan_service = p("object_scan_service", "/sim/scan_object", "cleanbot_msgs/ScanObject service asked "
                               "for the cloud of a goal that names an object_name and holds no cloud")
        self._scan_timeout_s = p("object_scan_timeout_s", 10.0, "seconds to wait for the object scan service to "
                                 "appear and answer", (0.1, 600.0))
        self._execute = p("execute", False, "run the planned trajectory on arm_controller/execute_trajectory and "
                                            "report the patches the sponge touched")
        self._approach_speed_fraction = p("approach_speed_fraction", 0.5, "joint speed of the approach to the "
                                          "plan's first configuration, as a fraction of the velocity limits",
                                          (0.01, 1.0))
        self._time_scale = p("execution_time_scale", 1.001, "executed duration of each planned leg over its planned "
                             "duration: the planner times legs at the velocity limits, and a little slack keeps "
                             "the nanosecond rounding of time_from_start from pushing one over", (1.0, 100.0))
        self._execution_timeout_s = p("execution_timeout_s", 1800.0, "wall seconds to wait for the arm to finish "
                                      "beyond the trajectory's own duration", (1.0, 86400.0))
        self._record_timeout_s = p("execution_record_timeout_s", 120.0, "wall seconds to wait, after the arm's "
                                   "result, for the joint states still on their way (a loaded machine hears them "
                                   "late): the record ends at the first state at the plan's last configuration",
                                   (0.0, 3600.0))
        try:
            self._options = PlannerOptions(method=method, cost_function=cost_function, ik_samples=ik_samples,
                                           first_step_ik_samples=first_step_ik_samples, seed=seed,
                                           time_limit_s=time_limit_s or None, gtsp_restarts=gtsp_restarts, beta=beta,
                                           max_gtsp_nodes=max_gtsp_nodes, joint_speed_rad_s=joint_speed or None)
        except CoveragePlanningError as exc:
            raise UserError(f"parameters: {exc}") from None
        try:
            self._scenario = find_scenario(scenario_name, [scenario_dir])
            self._arm = arm_for_scenario(self._scenario)
        except (OSError, ValueError, UserError) as exc:
            raise UserError(f"parameter 'scenario': {exc}") from None
        self._scene = CollisionScene.from_scenario(self._scenario)
        self._arm_collision = ArmCollision(self._arm, self._scene)
        self._objects = scenario_object_names(self._scenario)
        if self._options.ik_samples > self._max_ik_samples:
            raise UserError(f"parameter 'ik_samples' = {self._options.ik_samples} is above max_ik_samples = "
                            f"{self._max_ik_samples}")
        self._last_feedback = 0.0

        # One goal at a time: planning takes seconds to minutes and execution owns the arm.
        self._busy = threading.Lock()
        self._joint_lock = threading.Lock()
        self._latest_arm: np.ndarray | None = None
        self._recorded: list[np.ndarray] | None = None
        self._recorded_stamps: list[float] = []
        # A deep queue: the executed motion is judged on every state, and a state lost while the callbacks fall
        # behind on a loaded machine leaves a chord that misses patches. 20 000 states are 50 s at the execution
        # test's 400 Hz (its plans take about 20 s), a few MB.
        self.create_subscription(JointState, "/joint_states", self._on_joint_states, 20000)
        # Goals go out from the execute callback's thread: rclpy's own client can lose the answer there.
        self._arm_client = RaceFreeActionClient(self, ExecuteTrajectory, "arm_controller/execute_trajectory")
        # The scan is asked for from the execute callback's thread too; its answer comes in on the other one.
        self._scan_client = self.create_client(ScanObject, self._scan_service,
                                               callback_group=MutuallyExclusiveCallbackGroup())
        # The execute callback blocks its thread; the second thread serves joint states and the answers.
        self.executor_threads = 2
        self._server = ActionServer(self, PlanCoverage, "plan_coverage", execute_callback=self._on_goal,
                                    goal_callback=self._on_goal_request,
                                    cancel_callback=lambda _h: CancelResponse.ACCEPT,
                                    callback_group=ReentrantCallbackGroup())
        self.get_logger().info(f"planning coverage in scenario '{self._scenario.name}' (objects: "
                               f"{', '.join(self._objects) or 'none'}, scanned by {self._scan_service}); default "
                               f"{method}/{cost_function}, {ik_samples} IK samples; "
                               f"execute {'on' if self._execute else 'off'}")

    # --- joint states ---------------------------------------------------------------------------
    def _on_joint_states(self, msg: JointState) -> None:
        names = list(msg.name)
        if not all(n in names for n in self._arm.joint_names) or len(msg.position) != len(names):
            return
        q = np.array([msg.position[names.index(n)] for n in self._arm.joint_names], float)
        with self._joint_lock:
            self._latest_arm = q
            if self._recorded is not None:
                self._recorded.append(q)
                self._recorded_stamps.append(msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9)

    # --- the action -----------------------------------------------------------------------------
    def _on_goal_request(self, _goal) -> GoalResponse:
        if self._busy.locked():
            self.get_logger().warning("rejected a plan_coverage goal: another one is being planned or executed")
            return GoalResponse.REJECT
        return GoalResponse.ACCEPT

    def _on_goal(self, goal_handle) -> PlanCoverage.Result:
        with self._busy:
            started = time.monotonic()
            try:
                with interruptible(lambda: goal_handle.is_cancel_requested or self.stop_requested.is_set()):
                    return self._serve(goal_handle)
            except PlanInterrupted:
                if goal_handle.is_cancel_requested:
                    goal_handle.canceled()
                    message = f"cancelled after {time.monotonic() - started:.1f} s"
                else:
                    goal_handle.abort()
                    message = "aborted: the node is shutting down"
                self.get_logger().info(f"plan_coverage goal {message}")
                return PlanCoverage.Result(success=False, message=message)

    def wait_until_idle(self, timeout_s: float) -> bool:
        """The goal being served (an action callback, not guarded) ends at its next check of stop_requested
        (interruption); then the guarded callbacks."""
        started = time.monotonic()
        if not self._busy.acquire(timeout=timeout_s):
            return False
        self._busy.release()
        return super().wait_until_idle(max(0.0, timeout_s - (time.monotonic() - started)))

    def _serve(self, goal_handle) -> PlanCoverage.Result:
        goal = goal_handle.request
        try:
            if int(goal.ik_samples) > self._max_ik_samples:
                raise ValueError(f"the goal asks for {goal.ik_samples} IK samples per patch, at most "
                                 f"{self._max_ik_samples} are served (parameter max_ik_samples)")
            options = dataclasses.replace(self._options, method=goal.method or self._options.method,
                                          cost_function=goal.cost_function or self._options.cost_function,
                                          ik_samples=int(goal.ik_samples) or self._options.ik_samples)
            points, what = self._goal_points(goal)
            if len(points) > self._max_cloud_points:
                raise ValueError(f"the {what} holds more than max_cloud_points = {self._max_cloud_points} points "
                                 f"(downsample it, e.g. to a 5 mm voxel grid, or raise the parameter)")
            plan = plan_coverage(points, options, self._scenario,
                                 progress=lambda stage, fraction: self._feedback(goal_handle, stage, fraction))
        except (CoveragePlanningError, ValueError) as exc:
            return self._fail(goal_handle, f"cannot plan coverage: {exc}")
        figures = plan.figures
        result = plan_to_result(plan, stamp=self.get_clock().now().to_msg())
        result.message = (f"{options.method}/{options.cost_function}, {options.ik_samples} IK samples, {what}: "
                          f"{figures.patch_count} patches, {figures.reachable_patch_count} reachable, "
                          f"{figures.planned_patch_count} planned; on the surface: task time "
                          f"{figures.surface_task_time_s:.2f} s, effort {figures.surface_effort_rad:.2f} rad, path "
                          f"{figures.surface_distance_m:.3f} m; executed: {figures.task_time_s:.2f} s, "
                          f"{figures.effort_rad:.2f} rad, {figures.euclidean_distance_m:.3f} m; calculated in "
                          f"{figures.calculation_time_s:.2f} s, motion built in {figures.motion_time_s:.2f} s")
        self.get_logger().info(result.message)
        if self._execute:
            executed, text = self._execute_plan(goal_handle, plan)
            result.success = executed
            result.message += f"; {text}"
            if executed:
                self.get_logger().info(text)
            else:
                self.get_logger().error(text)
        if result.success:
            goal_handle.succeed()
        else:
            goal_handle.abort()
        return result

    def _goal_points(self, goal) -> tuple[np.ndarray, str]:
        """The cloud to plan on and a few words saying what it is; ValueError for a goal without one."""
        declared = int(goal.cloud.width) * int(goal.cloud.height)
        if declared > self._max_cloud_points:   # before its buffer is parsed
            raise ValueError(f"the goal's cloud of {declared} points holds more than max_cloud_points = "
                             f"{self._max_cloud_points} (downsample it, e.g. to a 5 mm voxel grid, or raise the "
                             f"parameter)")
        points = cloud_to_points(goal.cloud)
        if len(points):
            return points, f"cloud of {len(points)} points"
        if not goal.object_name:
            raise ValueError("the goal's cloud is empty and it names no object_name "
                             f"(known in scenario '{self._scenario.name}': {', '.join(self._objects) or 'none'})")
        points = self._scan(goal.object_name)
        return points, f"'{goal.object_name}' as {self._scan_service} saw it ({len(points)} points)"

    def _scan(self, object_name: str) -> np.ndarray:
        """The object's cloud from the object scan service; ValueError when none answers or it cannot scan."""
        service, timeout_s = self._scan_service, self._scan_timeout_s
        deadline = time.monotonic() + timeout_s
        if not self._scan_client.wait_for_service(timeout_sec=timeout_s):
            raise ValueError(f"no {service} service answered within {timeout_s:g} s to scan '{object_name}' (is the "
                             f"simulator running? parameter object_scan_service)")
        future = self._scan_client.call_async(ScanObject.Request(object_name=object_name))
        answered = threading.Event()
        future.add_done_callback(lambda _f: answered.set())
        while not answered.wait(0.1):
            if time.monotonic() > deadline:
                self._scan_client.remove_pending_request(future)
                raise ValueError(f"{service} did not answer within {timeout_s:g} s to scan '{object_name}'")
            try:
                check_interrupted()
            except PlanInterrupted:
                self._scan_client.remove_pending_request(future)
                raise
        response = future.result()
        if not response.success:
            raise ValueError(f"{service} could not scan '{object_name}': {response.message}")
        return cloud_to_points(response.cloud)

    def _feedback(self, goal_handle, stage: str, fraction: float) -> None:
        check_interrupted()
        now = time.monotonic()
        # Every stage's start and end goes out, what lies between at most every FEEDBACK_PERIOD_S.
        if fraction in (0.0, 1.0) or now - self._last_feedback >= FEEDBACK_PERIOD_S:
            self._last_feedback = now
            goal_handle.publish_feedback(PlanCoverage.Feedback(stage=stage, progress=float(fraction)))

    def _fail(self, goal_handle, message: str) -> PlanCoverage.Result:
        self.get_logger().error(message)
        goal_handle.abort()
        return PlanCoverage.Result(success=False, message=message)

    # --- execution on the arm -------------------------------------------------------------------
    def _execute_plan(self, goal_handle, plan) -> tuple[bool, str]:
        """Run the plan on the arm; (success, what happened incl. the touched patches)."""
        if not self._arm_client.wait_for_server(timeout_sec=10.0):
            return False, "not executed: no arm_controller/execute_trajectory action server"
        deadline = time.monotonic() + 10.0
        while self._latest_arm is None and time.monotonic() < deadline:
            time.sleep(0.05)
        if self._latest_arm is None:
            return False, "not executed: no right-arm positions on /joint_states"
        q = np.asarray(plan.joint_positions, float)
        with self._joint_lock:
            start = self._latest_arm.copy()
            self._recorded, self._recorded_stamps = [], []
        times = self._execution_times(start, q, np.asarray(plan.times_s, float))
        try:
            self._feedback(goal_handle, "execution", 0.0)
            outcome, arm_result = self._run_on_arm(goal_handle, joint_trajectory(plan.joint_names, times, q),
                                                   times[-1])
            heard_end = outcome is None and self._wait_for_state_near(
                q[-1], max(1e-3, 2.0 * arm_result.max_position_error_rad), self._record_timeout_s)
        finally:
            with self._joint_lock:
                recorded, self._recorded = np.array([start, *self._recorded]), None
                stamps = np.array(self._recorded_stamps)
        if outcome is not None:
            return False, outcome
        report = self._execution_report(plan, recorded)
        gaps = record_gaps(stamps)
        if gaps.count:
            report += f"; {gaps.describe()}"
        if not heard_end:
            report += (f"; the joint states had not reached the plan's last configuration "
                       f"{self._record_timeout_s:g} s after the arm's result: judged on the {len(recorded)} heard")
        return True, report

    def _wait_for_state_near(self, configuration: np.ndarray, tolerance_rad: float, timeout_s: float) -> bool:
        """Wait until a recorded state lies within tolerance_rad of configuration in every joint. The states
        arrive in order, so that state comes after every state of the motion before it."""
        deadline = time.monotonic() + timeout_s
        while True:
            with self._joint_lock:
                last = self._recorded[-1] if self._recorded else None
            if last is not None and np.abs(wrapped_difference(last, configuration)).max() < tolerance_rad:
                return True
            if time.monotonic() > deadline or self.stop_requested.is_set():
                return False
            time.sleep(0.05)

    def _execution_times(self, start: np.ndarray, q: np.ndarray, plan_times_s: np.ndarray) -> np.ndarray:
        """The plan's times behind an approach from the current arm positions at approach_speed_fraction of the
        velocity limits (the simulator's controller takes its first segment from where the arm is)."""
        delta = np.abs(wrapped_difference(start, q[0]))
        approach_s = max(0.5, float(np.max(delta / (self._approach_speed_fraction * self._arm.limits.velocity_rad_s))))
        return approach_s + self._time_scale * (plan_times_s - plan_times_s[0])

    def _run_on_arm(self, goal_handle, trajectory, duration_s: float):
        """Send the trajectory and wait for its result: (None, the arm's result) on success, else (what went
        wrong, None)."""
        timeout_s = duration_s + self._execution_timeout_s
        try:
            arm_result = run_goal(self._arm_client, ExecuteTrajectory.Goal(trajectory=trajectory), timeout_s,
                                  lambda: goal_handle.is_cancel_requested or self.stop_requested.is_set(), poll_s=0.2)
        except GoalStopped:
            raise PlanInterrupted() from None
        except GoalRejected:
            return "not executed: the arm did not accept the trajectory", None
        except GoalTimedOut:
            return f"execution timed out after {timeout_s:.0f} s", None
        if not arm_result.success:
            return f"execution failed: {arm_result.message}", None
        return None, arm_result

    def _execution_report(self, plan, recorded: np.ndarray) -> str:
        """The motion after the approach, judged as the planner judged its own (executed_motion)."""
        executed = after_approach(recorded, np.asarray(plan.joint_positions, float)[0])
        sweep = SpongeSweep(self._arm, self._scene, plan.graph_parameters)
        report = judge_executed_motion(executed, self._arm, sweep, self._arm_collision,
                                       plan.options.motion_parameters, plan.touch_targets())
        return f"executed {len(recorded)} joint states: {report.describe()}"


def main(args=None):
    return run_node(CoveragePlannerNode, args)


if __name__ == "__main__":
    raise SystemExit(main())
