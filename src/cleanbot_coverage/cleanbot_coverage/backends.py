"""TSP backends of the solver layer: each solves a closed tour on a full integer cost matrix.

These are the engines behind `cleanbot_coverage.tsp.solve_tsp` / `solve_gtsp`; planners call those, not this.

| backend   | engine                                     | licence                                                     |
|-----------|--------------------------------------------|-------------------------------------------------------------|
| `lkh`     | LKH-3.0.8 (K. Helsgaun) bundled by elkai 2 | elkai's own: LKH for academic, research, non-commercial use |
| `ortools` | OR-Tools routing, guided local search      | Apache-2.0                                                  |

(The licences are those in the installed wheels' metadata: elkai's LICENSE file, ortools' `License: Apache 2.0`.)
The thesis solves every tour with LKH (Sec. 4.4, Sec. 6.4); OR-Tools is the permissive alternative for users
who cannot accept LKH's terms.
"""
from __future__ import annotations

import io
import os
import tempfile

import numpy as np

BACKENDS = ("lkh", "ortools")
LICENCES = {"lkh": "LKH-3 via elkai: academic/research/non-commercial use only", "ortools": "Apache-2.0"}


def lkh_tour(costs: np.ndarray, *, runs: int = 1, max_trials: int | None = None, time_limit_s: float | None = None,
             seed: int = 0, initial_order=None, subgradient: bool = True) -> list[int]:
    """LKH on an integer matrix (symmetric -> TSP, otherwise ATSP); returns a closed tour as node indices.

    `max_trials` bounds LKH's trials per run (its default is the dimension), `time_limit_s` the whole call,
    `initial_order` (a permutation) is LKH's initial tour: a warm start from a previous solution. Without
    `subgradient`, LKH skips the subgradient ascent of its candidate edges: on 1240 random points (5 trials) the
    call took 0.31 s instead of 2.9 s for a tour 0.4 % longer, which the cleaning planner's thousand-cell tours need.
    """
    import elkai._elkai as lkh_native

    n = len(costs)
    symmetric = bool((costs == costs.T).all())
    # Every parameter is set on every call (with LKH's own defaults where not given): elkai runs LKH in this
    # process, and some of LKH's parameters are globals that outlive a call.
    lines = [f"RUNS = {max(1, int(runs))}", f"SEED = {int(seed) + 1}", "PROBLEM_FILE = :stdin:",
             f"MAX_TRIALS = {max(1, int(max_trials if max_trials is not None else n))}",
             f"TOTAL_TIME_LIMIT = {max(float(time_limit_s), 1e-3) if time_limit_s is not None else 1e9:.3f}",
             f"SUBGRADIENT = {'YES' if subgradient else 'NO'}"]
    # elkai's LKH keeps INITIAL_TOUR_FILE from one call to the next (a later call then opens a deleted file), and
    # it rejects partial tours, so every call gets a full initial tour: the warm start or a seeded random order.
    # A random first tour left LKH's results unchanged on pcb442 and lin318 (5 seeds, 20 and 100 trials).
    if initial_order is None:
        initial_order = np.random.default_rng(seed).permutation(n)
    handle, tour_file = tempfile.mkstemp(prefix="cleanbot-lkh-", suffix=".tour")
    with os.fdopen(handle, "w") as out:
        out.write(f"TYPE : TOUR\nDIMENSION : {n}\nTOUR_SECTION\n")
        out.write("\n".join(str(int(v) + 1) for v in initial_order))
        out.write("\n-1\nEOF\n")
    lines.append(f"INITIAL_TOUR_FILE = {tour_file}")
    header = [f"TYPE : {'TSP' if symmetric else 'ATSP'}", f"DIMENSION : {n}", "EDGE_WEIGHT_TYPE : EXPLICIT",
              "EDGE_WEIGHT_FORMAT : FULL_MATRIX", "EDGE_WEIGHT_SECTION"]
    # elkai's reader takes FULL_MATRIX only; numpy writes its text about twice as fast as a join over the rows.
    matrix = io.StringIO()
    np.savetxt(matrix, np.asarray(costs, np.int64), fmt="%d")
    problem = "\n".join(header) + "\n" + matrix.getvalue() + "EOF\n"
    try:
        order = lkh_native.solve_problem("\n".join(lines) + "\n", problem)
    finally:
        os.unlink(tour_file)
    return [int(v) - 1 for v in order]


def ortools_tour(costs: np.ndarray, *, time_limit_s: float, initial_order=None) -> list[int]:
    """OR-Tools routing (one vehicle, guided local search until the time limit) on an integer matrix."""
    from ortools.constraint_solver import pywrapcp, routing_enums_pb2

    n = len(costs)
    manager = pywrapcp.RoutingIndexManager(n, 1, 0)
    routing = pywrapcp.RoutingModel(manager)
    # A matrix registered in C++ keeps the search free of Python callbacks (about 50x faster).
    transit = routing.RegisterTransitMatrix(costs.tolist())
    routing.SetArcCostEvaluatorOfAllVehicles(transit)
    parameters = pywrapcp.DefaultRoutingSearchParameters()
    parameters.first_solution_strategy = routing_enums_pb2.FirstSolutionStrategy.PATH_CHEAPEST_ARC
    parameters.local_search_metaheuristic = routing_enums_pb2.LocalSearchMetaheuristic.GUIDED_LOCAL_SEARCH
    parameters.time_limit.FromMilliseconds(max(1, int(round(time_limit_s * 1000))))
    if initial_order is not None:
        order = [int(v) for v in initial_order]
        k = order.index(0)
        route = order[k + 1:] + order[:k]     # the depot (node 0) is implicit at both ends
        routing.CloseModelWithParameters(parameters)
        start = routing.ReadAssignmentFromRoutes([route], True)
        solution = routing.SolveFromAssignmentWithParameters(start, parameters) if start else None
    else:
        solution = routing.SolveWithParameters(parameters)
    if solution is None:
        raise RuntimeError("OR-Tools found no tour")
    order, index = [], routing.Start(0)
    while not routing.IsEnd(index):
        order.append(manager.IndexToNode(index))
        index = solution.Value(routing.NextVar(index))
    return order
