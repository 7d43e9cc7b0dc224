"""tour_solver under hostile requests: every bad request gets a clear answer, the node stays up and solves the next
good request correctly (issue 13: items 11, 12 and the hostile-input module)."""
import math

import numpy as np
import pytest

from cleanbot_msgs.srv import SolveTour
from helpers import CONFIG


def _request(costs: np.ndarray, **fields) -> SolveTour.Request:
    request = SolveTour.Request(costs=np.asarray(costs, float).ravel().tolist(), size=len(costs), closed=True,
                                start_node=-1, time_limit_s=0.0)
    for name, value in fields.items():
        setattr(request, name, value)
    return request


def _square(n: int) -> np.ndarray:
    """Costs of n points on a circle: the optimal closed tour visits them in order, of length n * chord."""
    angles = 2 * np.pi * np.arange(n) / n
    points = np.column_stack([np.cos(angles), np.sin(angles)])
    return np.linalg.norm(points[:, None] - points[None], axis=2)


def _assert_good_answer(ros_graph, node, n: int = 12) -> None:
    response = ros_graph.context.call(node, SolveTour, "/tour_solver/solve", _request(_square(n)), 60)
    assert response.success, response.message
    assert sorted(response.tour) == list(range(n))
    assert math.isclose(response.cost, n * 2 * math.sin(math.pi / n), rel_tol=1e-6), response.message


BAD_REQUESTS = {
    "size larger than the costs": lambda: _request(_square(4), size=5),
    "size zero": lambda: _request(np.zeros((0, 0)), size=0),
    "costs not square": lambda: SolveTour.Request(costs=[0.0, 1.0, 1.0], size=2, closed=True, start_node=-1),
    "a NaN cost": lambda: _request(np.where(np.eye(6, k=1) > 0, np.nan, _square(6))),
    "an infinite cost": lambda: _request(np.where(np.eye(6, k=1) > 0, np.inf, _square(6))),
    "a negative cost": lambda: _request(_square(6) - 5.0),
    "start node outside the problem": lambda: _request(_square(6), start_node=6),
    "an infinite time limit": lambda: _request(_square(30), time_limit_s=math.inf),
    "a NaN time limit": lambda: _request(_square(30), time_limit_s=math.nan),
    "a negative time limit": lambda: _request(_square(30), time_limit_s=-1.0),
    "more nodes than max_size": lambda: _request(_square(70)),
}


@pytest.mark.parametrize("backend", ["lkh", "ortools"])
def test_bad_requests_get_a_reason_and_the_next_good_one_is_solved(ros_graph, backend):
    solver = ros_graph.start_node("cleanbot_coverage", "tour_solver", params_file=CONFIG / "tour_solver.yaml",
                                  params={"backend": backend, "max_size": 64})
    node = ros_graph.context.node("tour_probe")
    _assert_good_answer(ros_graph, node)
    for kind, make in BAD_REQUESTS.items():
        response = ros_graph.context.call(node, SolveTour, "/tour_solver/solve", make(), 60)
        assert not response.success, f"{kind}: accepted ({response.message})"
        assert response.message and "internal error" not in response.message, f"{kind}: {response.message}"
        assert solver.is_running(), f"tour_solver died on {kind}:\n{solver.output()}"
        _assert_good_answer(ros_graph, node)


def test_a_tight_time_limit_after_a_small_problem_never_returns_the_old_tour(ros_graph):
    ros_graph.start_node("cleanbot_coverage", "tour_solver", params_file=CONFIG / "tour_solver.yaml",
                         params={"backend": "lkh"})
    node = ros_graph.context.node("tour_probe")
    _assert_good_answer(ros_graph, node, 20)
    points = np.random.default_rng(0).uniform(0, 100, (300, 2))
    costs = np.linalg.norm(points[:, None] - points[None], axis=2)
    response = ros_graph.context.call(node, SolveTour, "/tour_solver/solve", _request(costs, time_limit_s=0.05), 60)
    if response.success:
        assert sorted(response.tour) == list(range(300)), "the answer is no tour of the 300 nodes asked"
    else:
        assert "found no tour of these 300 nodes" in response.message, response.message
    _assert_good_answer(ros_graph, node, 20)
