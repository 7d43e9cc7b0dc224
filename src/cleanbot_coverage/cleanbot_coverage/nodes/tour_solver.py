"""tour_solver node: solves travelling-salesman problems on request (service ~/solve, cleanbot_msgs/SolveTour).

The same solver layer serves the coverage planner (ch. 4) and the cleaning policies (ch. 6, 7).
"""
from __future__ import annotations

import numpy as np
from cleanbot_msgs.srv import SolveTour
from rclpy.node import Node

from cleanbot_coverage.tsp import solve_tsp
from cleanbot_tools.node_main import run_node
from cleanbot_tools.parameters import declare


class TourSolverNode(Node):
    def __init__(self, **node_options):
        super().__init__("tour_solver", **node_options)
        self._runs = declare(self, "runs", 10, "LKH runs per problem (more: better tours, more time)", (1, 1000))
        self._max_size = declare(self, "max_size", 5000, "largest problem accepted", (1, 100000))
        self.create_service(SolveTour, "~/solve", self._on_solve)

    def _on_solve(self, request: SolveTour.Request, response: SolveTour.Response):
        n = int(request.size)
        costs = np.asarray(request.costs, dtype=float)
        if n < 1 or n > self._max_size or costs.size != n * n:
            response.success = False
            response.message = f"costs has {costs.size} values, size {n} needs {n * n} (size must be 1..{self._max_size})"
            return response
        start = None if request.start_node < 0 else int(request.start_node)
        try:
            tour = solve_tsp(costs.reshape(n, n), closed=request.closed, start=start, runs=self._runs)
        except ValueError as exc:
            response.success, response.message = False, str(exc)
            self.get_logger().error(f"rejected a tour request: {exc}")
            return response
        response.success, response.tour, response.cost = True, list(tour.order), tour.cost
        response.message = f"{'closed' if tour.closed else 'open'} tour of {n} nodes, cost {tour.cost:.6g}, {tour.seconds * 1000:.1f} ms"
        self.get_logger().info(response.message)
        return response


def main(args=None):
    return run_node(TourSolverNode, args)


if __name__ == "__main__":
    raise SystemExit(main())
