"""cleaning_days node: the ch. 6 cycle on a robot, run to its end: learn the dirt map over some days, then clean.

Each learning day the robot drives the cleaning planner's full-coverage run (its ~/plan, policy full_coverage, over
`coverage_regions` or the whole floor) on the path follower, and the dirt map closes the traversal (its
~/end_traversal: Eq. 6.6 gets one sample per cleaned cell; the first traversal starts the cells' clocks). Between
days `day_s` of simulated time pass (the simulator's ~/spread_dirt with a time advance; with `spread_dirt_service`
empty, on a robot, the node waits that long). Then it plans one run of `policy` (bounded_dirt at d_max, or
bounded_time at tau_max) on the learned map, drives it, and prints what it cleaned and how long it took; with a
ground-truth service (the simulator's) also the true dirt left in the cleaned cells. It writes `output_dir`/
cleaning_days.json, cleaning_days.png (the learned map with the run) and cleaning_days.npz (the learned map the run
was planned on, with the simulator's true dirt of that moment), then exits 0 (1 when a step failed).

Clients: cleaning_planner/plan, dirt_map/end_traversal (one or more dirt maps), sim/spread_dirt, ground_truth/dirt
(names are parameters). Publishes path (nav_msgs/Path, latched) for the path follower and listens to its
path_follower/status (std_msgs/String, latched: "<state> <paths heard>").
"""
from __future__ import annotations

import json
import math
import threading
import time
from pathlib import Path

import numpy as np
from nav_msgs.msg import OccupancyGrid
from nav_msgs.msg import Path as PathMsg
from rclpy.task import Future
from std_msgs.msg import String
from std_srvs.srv import Trigger

from cleanbot_dirt.convert import dirt_arrays_from_msg, occupancy_from_msg
from cleanbot_dirt.plots import plot_dirt_map
from cleanbot_msgs.msg import DirtMap, WeightedRegion
from cleanbot_msgs.srv import GetDirtMap, PlanCleaning, SpreadDirt
from cleanbot_tools.errors import UserError
from cleanbot_tools.files import atomic_write
from cleanbot_tools.guarded_node import GuardedNode
from cleanbot_tools.node_main import run_node
from cleanbot_tools.parameters import declare
from cleanbot_tools.qos import LATCHED
from cleanbot_tools.stamps import stamp_to_s

# Services whose request may be sent twice (a plan, a read of the true floor), and after how long without an answer
# (_call); ending a traversal or advancing the simulated day must happen once.
REPEATABLE_SERVICES = frozenset({"plan", "ground_truth"})
ANSWER_RETRY_S = 10.0


class StepFailed(RuntimeError):
    """A step of the cycle that did not work out, with the reason."""


class CleaningDaysNode(GuardedNode):
    def __init__(self, **node_options):
        super().__init__("cleaning_days", **node_options)
        p = lambda *a, **k: declare(self, *a, **k)  # noqa: E731
        self._days = p("learning_days", 3, "full-coverage traversals before cleaning (the first starts the clocks)",
                       (1, 1000))
        self._day_s = p("day_s", 1200.0, "simulated (or waited) time between traversals (s)", (0.0, 1e7))
        flat = p("coverage_regions", [0.0, 0.0, 0.0, 0.0], "rectangles to learn on, flat min_x, min_y, max_x, "
                 "max_y, ... (all zero: the whole floor)")
        if len(flat) % 4 or not all(math.isfinite(v) for v in flat):
            raise UserError(f"parameter 'coverage_regions' needs groups of four finite values, got {list(flat)}")
        self._regions = [WeightedRegion(min_x=flat[k], min_y=flat[k + 1], max_x=flat[k + 2], max_y=flat[k + 3],
                                        weight=1.0) for k in range(0, len(flat), 4) if any(flat[k:k + 4])]
        self._policy = p("policy", "bounded_dirt", "the cleaning run: bounded_dirt or bounded_time")
        if self._policy not in ("bounded_dirt", "bounded_time"):
            raise UserError(f"parameter 'policy' must be bounded_dirt or bounded_time, not '{self._policy}'")
        self._d_max = p("d_max", 9.0, "bounded dirt: most dirt a cell may keep", (0.0, 1e9))
        self._tau_max = p("tau_max_s", 300.0, "bounded time: the run must take less (s)", (0.0, 1e9))
        self._confidence = p("confidence", 0.95, "1 - delta of the bounded-dirt policy", (0.0, 1.0))
        self._drive_timeout = p("drive_timeout_s", 3600.0, "give a drive up after this long (s, node clock)",
                                (1.0, 1e7))
        self._output_dir = Path(p("output_dir", "results/cleaning_days", "where the JSON and the PNG go"))
        names = {key: p(f"{key}_service", default, f"the {what} service ('' = none)") for key, default, what in (
            ("plan", "/cleaning_planner/plan", "cleaning planner's"),
            ("spread_dirt", "/sim/spread_dirt", "simulator's time advance"),
            ("ground_truth", "/ground_truth/dirt", "simulator's ground-truth dirt"))}
        self._service_clients = {key: self.create_client(kind, name) for (key, name), kind in zip(
            names.items(), (PlanCleaning, SpreadDirt, GetDirtMap)) if name}
        # Every dirt map that learns (one on the particles, one on the ground truth for a comparison, ...).
        ends = p("end_traversal_services", ["/dirt_map/end_traversal"], "the dirt maps' end-of-traversal services")
        for k, name in enumerate(ends):
            self._service_clients[f"end_traversal {k}"] = self.create_client(Trigger, name)
        if "plan" not in self._service_clients or not ends:
            raise UserError("the plan service and at least one end_traversal service are needed")
        self._ends = [f"end_traversal {k}" for k in range(len(ends))]
        self._path_pub = self.create_publisher(PathMsg, "path", LATCHED)
        self._status = ""
        self._dirt_msg: DirtMap | None = None
        self._map_msg: OccupancyGrid | None = None
        self.create_subscription(String, "path_follower/status", self._on_status, LATCHED)
        self.create_subscription(DirtMap, "dirt_map", self._on_dirt_map, LATCHED)
        self.create_subscription(OccupancyGrid, "map", self._on_map, LATCHED)
        self.finished = Future()
        self.exit_code = 0
        self._paths_sent = 0
        # The cycle starts once the node spins (its service answers come through the executor).
        self._starter = self.create_timer(0.1, self._start)

    def _start(self) -> None:
        self._starter.cancel()
        threading.Thread(target=self._run, daemon=True).start()

    def _on_status(self, msg: String) -> None:
        self._status = msg.data

    def _on_dirt_map(self, msg: DirtMap) -> None:
        self._dirt_msg = msg

    def _on_map(self, msg: OccupancyGrid) -> None:
        self._map_msg = msg

    # --- the cycle (in its own thread; the executor answers the futures) ---------------------------
    def _run(self) -> None:
        try:
            summary = self._cycle()
            self._write(summary)
        except StepFailed as exc:
            self.get_logger().error(f"stopped: {exc}")
            self.exit_code = 1
        except Exception as exc:  # noqa: BLE001 - reported, then the node ends with status 1
            self.report_unexpected_error(exc, "the cleaning cycle")
            self.exit_code = 1
        self.finished.set_result(True)

    def _cycle(self) -> dict:
        log = self.get_logger()
        for key, client in self._service_clients.items():
            self._wait(lambda c=client: c.wait_for_service(timeout_sec=0.1), 120, f"the {key} service")
        self._wait(lambda: self._status.startswith(("idle", "reached")), 60, "the path follower")
        self._paths_sent = int(self._status.split()[1])   # paths the follower heard before (a latched one)
        days = []
        for day in range(1, self._days + 1):
            if day > 1:
                self._advance()
            coverage = self._plan(PlanCleaning.Request(policy="full_coverage", regions=self._regions))
            began = self._now()
            self._drive(coverage.path)
            ended = [self._call(key, Trigger.Request()).message for key in self._ends]
            days.append({"day": day, "length_m": coverage.length_m, "drive_s": self._now() - began,
                         "dirt_map": "; ".join(ended)})
            log.info(f"day {day}: {coverage.length_m:.1f} m of full coverage in {self._now() - began:.0f} s; "
                     f"{'; '.join(ended)}")
        self._advance()
        # The planner plans on the dirt map it last heard: wait for one stamped after the time advance.
        now = self._now()
        self._wait(lambda: self._dirt_msg is not None and stamp_to_s(self._dirt_msg.header.stamp) >= now - 1e-3, 60,
                   "a dirt map after the time advance")
        time.sleep(0.5)
        learned = self._dirt_msg
        truth_before = self._ground_truth()
        request = PlanCleaning.Request(policy=self._policy, d_max=self._d_max, tau_max=self._tau_max,
                                       confidence=self._confidence)
        plan = self._plan(request)
        began = self._now()
        self._drive(plan.path)
        took = self._now() - began
        truth_after = self._ground_truth()
        grid, expected, rate, _ = dirt_arrays_from_msg(learned)
        cells = [divmod(int(c), grid.width) for c in plan.cells]
        # cells the learning traversals cleaned (a time of last cleaning): the others have no estimate of their own
        seen = np.array([t.sec > 0 or t.nanosec > 0 for t in learned.last_cleaned], bool).reshape(grid.shape)
        self._maps = {"learned_expected_dirt": expected, "learned_rate_per_s": rate, "learned_seen": seen}
        if truth_before is not None:
            self._maps["true_dirt_at_planning"] = truth_before
        summary = {"learning_days": days, "day_s": self._day_s, "policy": self._policy, "d_max": self._d_max,
                   "tau_max_s": self._tau_max, "confidence": self._confidence, "cells_cleaned": len(cells),
                   "planned_length_m": plan.length_m, "planned_duration_s": plan.duration_s, "drive_s": took,
                   "planning_time_s": plan.planning_time_s, "unreachable_cells": plan.unreachable_cells,
                   "plan_message": plan.message}
        line = (f"cleaned {len(cells)} cells ({plan.message}): {plan.length_m:.1f} m, planned {plan.duration_s:.0f} s, "
                f"drove {took:.0f} s, planned in {plan.planning_time_s:.2f} s")
        if truth_before is not None and truth_after is not None and cells:
            rows, cols = np.array(cells).T
            before, after = truth_before[rows, cols], truth_after[rows, cols]
            summary.update(true_dirt_before_max=float(before.max()), true_dirt_after_max=float(after.max()),
                           true_dirt_removed=float(before.sum() - after.sum()),
                           cells_above_d_max_after=int((after > self._d_max).sum()))
            line += (f"; true dirt in those cells: max {before.max():.0f} -> {after.max():.0f}, "
                     f"{int((after > self._d_max).sum())} above d_max after")
            # Which ones, so that a miss can be looked at on the plot (a wall-side cell, a pose given up).
            centres_x, centres_y = grid.cell_centres()
            above = [{"x": round(float(x), 3), "y": round(float(y), 3), "before": float(b), "after": float(a)}
                     for x, y, b, a in zip(centres_x[rows, cols], centres_y[rows, cols], before, after)
                     if a > self._d_max]
            summary["cells_above_d_max"] = above
            if above:
                line += " (" + ", ".join(f"({c['x']:.2f}, {c['y']:.2f}): {c['before']:.0f} -> {c['after']:.0f}"
                                         for c in above) + ")"
        log.info(line)
        self._plot_data = (grid, expected, plan, cells)
        return summary

    def _plan(self, request: PlanCleaning.Request, wait_s: float = 60.0) -> PlanCleaning.Response:
        """The planner's answer; while it has no map or dirt map yet (it is starting), ask again."""
        deadline = time.monotonic() + wait_s
        while True:
            answer = self._call("plan", request)
            if answer.success:
                return answer
            if not answer.message.startswith(("no map yet", "no dirt map yet")) or time.monotonic() > deadline:
                raise StepFailed(f"the planner refused {request.policy}: {answer.message}")
            time.sleep(0.5)

    def _drive(self, path: PathMsg) -> None:
        self._paths_sent += 1
        self._path_pub.publish(path)
        target = f"reached {self._paths_sent}"
        self._wait(lambda: self._status == target or (self._status.startswith(("timed_out", "stopped", "refused"))
                                                      and self._status.endswith(f" {self._paths_sent}")),
                   self._drive_timeout, "the drive's end", clock=True)
        if self._status != target:
            raise StepFailed(f"the path follower did not finish the drive: {self._status}")

    def _advance(self) -> None:
        if self._day_s <= 0:
            return
        if "spread_dirt" in self._service_clients:
            answer = self._call("spread_dirt", SpreadDirt.Request(advance_time_s=self._day_s))
            if not answer.success:
                raise StepFailed(f"the simulator did not advance its time: {answer.message}")
        else:
            time.sleep(self._day_s)

    def _ground_truth(self) -> np.ndarray | None:
        if "ground_truth" not in self._service_clients:
            return None
        answer = self._call("ground_truth", GetDirtMap.Request())
        _, amounts, _, _ = dirt_arrays_from_msg(answer.map)
        return amounts

    def _call(self, key: str, request, timeout_s: float = 600.0):
        """The service's answer. A server that has not yet matched our response reader drops its answer (rclpy's
        "failed to send response (timeout)": the planner, just started, refused a first request so and the cycle
        waited for ever); requests that are safe to repeat (REPEATABLE_SERVICES) are sent again every
        ANSWER_RETRY_S without an answer."""
        client = self._service_clients[key]
        deadline = time.monotonic() + timeout_s
        while True:
            future = client.call_async(request)
            attempt_s = ANSWER_RETRY_S if key in REPEATABLE_SERVICES else timeout_s
            try:
                self._wait(future.done, max(0.1, min(attempt_s, deadline - time.monotonic())),
                           f"the answer of the {key} service")
                return future.result()
            except StepFailed:
                client.remove_pending_request(future)
                if key not in REPEATABLE_SERVICES or time.monotonic() >= deadline or self.stop_requested.is_set():
                    raise

    def _now(self) -> float:
        return self.get_clock().now().nanoseconds * 1e-9

    def _wait(self, predicate, timeout_s: float, what: str, clock: bool = False) -> None:
        """Poll until predicate holds; the deadline is on the node's clock (simulated time) with clock."""
        start = self._now() if clock else time.monotonic()
        while not predicate():
            if self.stop_requested.is_set():
                raise StepFailed("stopped by the user")
            elapsed = (self._now() if clock else time.monotonic()) - start
            if elapsed > timeout_s:
                raise StepFailed(f"timed out after {timeout_s:g} s waiting for {what}")
            time.sleep(0.05)

    def _write(self, summary: dict) -> None:
        self._output_dir.mkdir(parents=True, exist_ok=True)
        with atomic_write(self._output_dir / "cleaning_days.json") as out:
            json.dump(summary, out, indent=2)
        grid, expected, plan, cells = self._plot_data
        # The maps the run was planned on (and the floor's true dirt then, from the simulator): what a later run
        # can start from, e.g. the main job's high-confidence cleaning (benchmarks/high_confidence_cleaning.py).
        with atomic_write(self._output_dir / "cleaning_days.npz", "wb") as out:
            np.savez(out, resolution_m=grid.resolution_m, width=grid.width, height=grid.height,
                     origin_x_m=grid.origin_x_m, origin_y_m=grid.origin_y_m, **self._maps)
        route = np.array([[q.pose.position.x, q.pose.position.y] for q in plan.path.poses])
        occupancy = occupancy_grid = None
        if self._map_msg is not None:
            occupancy, occupancy_grid = occupancy_from_msg(self._map_msg)
        title = (f"learned dirt after {self._days} days; {self._policy}: {len(cells)} cells, {plan.length_m:.1f} m, "
                 f"tau {plan.duration_s:.0f} s")
        png = plot_dirt_map(self._output_dir / "cleaning_days.png", grid, expected, title, occupancy=occupancy,
                            occupancy_grid=occupancy_grid, route_xy=route, cells=cells)
        self.get_logger().info(f"wrote {self._output_dir / 'cleaning_days.json'} and {png}")


def main(args=None):
    return run_node(CleaningDaysNode, args)


if __name__ == "__main__":
    raise SystemExit(main())
