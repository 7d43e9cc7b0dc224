"""tour_solver node: solves travelling-salesman problems on request (service ~/solve, cleanbot_msgs/SolveTour).

It offers the solver layer's TSP (cleanbot_coverage.tsp.solve_tsp, thesis Sec. 2.4) to any client on the ROS
graph: a full cost matrix in (symmetric or asymmetric), an open or closed tour, optionally from a fixed start node,
and the tour and its cost out. No cleanbot node calls it yet; the coverage planner calls the solver layer in its own
process. A request's time_limit_s > 0 bounds the solver; 0 leaves the budget to the `runs` parameter.
"""
from __future__ import annotations

import numpy as np

from cleanbot_coverage.tsp import BACKENDS, DEFAULT_BACKEND, solve_tsp
from cleanbot_msgs.srv import SolveTour
from cleanbot_tools.guarded_node import GuardedNode
from cleanbot_tools.node_main import run_node
from cleanbot_tools.parameters import declare


class TourSolverNode(GuardedNode):
    def __init__(self, **node_options):
        super().__init__("tour_solver", **node_options)
        self._runs = declare(self, "runs", 1, "LKH runs per problem (more: better tours, more time)", (1, 1000))
        self._max_size = declare(self, "max_size", 5000, "largest problem accepted", (1, 100000))
        self._backend = declare(self, "backend", DEFAULT_BACKEND, f"TSP solver: one of {', '.join(BACKENDS)}")
        self._seed = declare(self, "seed", 0, "seed of the solver's random choices", (0, 2**31 - 1))
        if self._backend not in BACKENDS:
            self.get_logger().error(f"unknown backend '{self._backend}', using '{DEFAULT_BACKEND}'")
            self._backend = DEFAULT_BACKEND
        self.create_service(SolveTour, "~/solve", self._on_solve)

    def _on_solve(self, request: SolveTour.Request, response: SolveTour.Response):
        n = int(request.size)
        costs = np.asarray(request.costs, dtype=float)
        if n < 1 or n > self._max_size or costs.size != n * n:
            response.success = False
            response.message = (f"costs has {costs.size} values, size {n} needs {n * n} "
                                f"(size must be 1..{self._max_size})")
            return response
        start = None if request.start_node < 0 else int(request.start_node)
        if not np.isfinite(request.time_limit_s) or request.time_limit_s < 0:
            response.success = False
            response.message = f"time_limit_s must be a finite number of seconds >= 0, got {request.time_limit_s}"
            self.get_logger().error(f"rejected a tour request: {response.message}")
            return response
        time_limit_s = float(request.time_limit_s) if request.time_limit_s > 0 else None
        try:
            tour = solve_tsp(costs.reshape(n, n), closed=request.closed, start=start, runs=self._runs,
                             time_limit_s=time_limit_s, backend=self._backend, seed=self._seed)
        except ValueError as exc:
            response.success, response.message = False, str(exc)
            self.get_logger().error(f"rejected a tour request: {exc}")
            return response
        response.success, response.tour, response.cost = True, list(tour.order), tour.cost
        response.message = (f"{'closed' if tour.closed else 'open'} tour of {n} nodes, cost {tour.cost:.6g}, "
                            f"{tour.backend}, {tour.seconds * 1000:.1f} ms")
        self.get_logger().info(response.message)
        return response


def main(args=None):
    return run_node(TourSolverNode, args)


if __name__ == "__main__":
    raise SystemExit(main())
