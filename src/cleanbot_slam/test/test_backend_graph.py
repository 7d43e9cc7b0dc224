"""BackendGraph, what the graph_backend node keeps (issue 13 items 11 and 13): whole updates are checked before any
part is applied, duplicates and self-loops are refused, and a restarted frontend begins a new run."""
import copy

import numpy as np
import pytest

from cleanbot_slam.pose_graph import KIND_VISUAL, BackendGraph, Edge, UpdateRejected, Vertex

STEP = np.eye(4)
STEP[0, 3] = 1.0


def _x(x: float) -> np.ndarray:
    pose = np.eye(4)
    pose[0, 3] = x
    return pose


def _edge(a: int, b: int, information=None, step: float = 1.0) -> Edge:
    return Edge(a, b, _x(step), np.eye(6) * 1e4 if information is None else information, KIND_VISUAL, 40)


def _chain(store: BackendGraph, ids, start_x: float = 0.0, stamp0: float = 100.0, drift: float = 0.9) -> None:
    """Vertex ids in order, initial guesses drifting (x = start + drift * k), each edge saying 1 m."""
    for k, vertex in enumerate(ids):
        edges = [_edge(ids[k - 1], vertex)] if k else []
        store.apply([Vertex(vertex, stamp0 + k, _x(start_x + drift * k))], edges)


def _state(store: BackendGraph):
    graph = store.graph
    return (copy.deepcopy(graph.stamps), {k: v.copy() for k, v in graph.initial.items()}, len(graph.edges),
            store.run, dict(store._run_keys))


def _same(a, b) -> bool:
    return (a[0] == b[0] and a[1].keys() == b[1].keys() and all(np.array_equal(a[1][k], b[1][k]) for k in a[1])
            and a[2:] == b[2:])


@pytest.mark.parametrize("online", [False, True], ids=["offline", "online"])
@pytest.mark.parametrize("case", ["nan information", "edge to an unknown vertex", "self-loop", "information 1e300",
                                  "duplicate vertex", "vertex twice in one update", "vertex without an edge",
                                  "unknown edge kind", "empty update", "sheared pose"])
def test_a_rejected_update_changes_nothing_and_the_next_good_one_goes_through(online, case):
    store = BackendGraph(online=online)
    _chain(store, [0, 1, 2])
    before = _state(store)
    vertex = Vertex(3, 103.0, _x(2.7))
    bad = {
        "nan information": ([vertex], [_edge(2, 3, np.full((6, 6), np.nan))]),
        "edge to an unknown vertex": ([vertex], [_edge(2, 3), _edge(7, 3)]),
        "self-loop": ([vertex], [_edge(2, 3), _edge(3, 3, step=0.25)]),
        "information 1e300": ([vertex], [_edge(2, 3, np.eye(6) * 1e300)]),
        "duplicate vertex": ([Vertex(2, 103.0, _x(7.0))], [_edge(1, 2)]),
        "vertex twice in one update": ([vertex, Vertex(3, 104.0, _x(3.0))], [_edge(2, 3)]),
        "vertex without an edge": ([vertex], []),
        "unknown edge kind": ([vertex], [Edge(2, 3, _x(1.0), np.eye(6) * 1e4, 7, 0)]),
        "empty update": ([], []),
        "sheared pose": ([Vertex(3, 103.0, _x(2.7) + np.triu(np.ones((4, 4)), 1) * 0.3)], [_edge(2, 3)]),
    }[case]
    with pytest.raises(UpdateRejected):
        store.apply(*bad)
    assert _same(_state(store), before)
    if online:
        assert sorted(store.online.stamps) == [0, 1, 2]
    store.apply([vertex], [_edge(2, 3)])
    poses = store.online.poses() if online else store.optimise().poses
    assert [round(poses[v][0, 3], 4) for v in range(4)] == [0.0, 1.0, 2.0, 3.0]


def test_after_an_information_of_1e300_was_refused_the_optimisation_still_moves_the_poses():
    store = BackendGraph()
    _chain(store, [0, 1, 2])
    with pytest.raises(UpdateRejected, match="outside"):
        store.apply([], [_edge(0, 2, np.eye(6) * 1e300, step=2.0)])
    result = store.optimise()
    assert result.iterations > 0 and result.final_error < 1e-6 < result.initial_error
    assert round(result.poses[2][0, 3], 6) == 2.0


def test_an_edge_only_update_between_known_vertices_is_a_loop_closure():
    store = BackendGraph()
    _chain(store, [0, 1, 2])
    applied = store.apply([], [_edge(0, 2, step=2.0)])
    assert applied.keys == {} and not applied.new_run and len(store.graph.edges) == 3


@pytest.mark.parametrize("online", [False, True], ids=["offline", "online"])
def test_a_restarted_frontend_begins_a_new_run_and_both_runs_stay_correct(online):
    store = BackendGraph(online=online)
    _chain(store, [0, 1, 2, 3])
    # The restarted frontend numbers from 0 again, 10 s later, starting at x = 10 (its own first pose).
    first = store.apply([Vertex(0, 200.0, _x(10.0))], [])
    assert first.new_run and first.run == 1 and first.keys == {0: 4}
    for k in (1, 2):
        applied = store.apply([Vertex(k, 200.0 + k, _x(10.0 + 0.9 * k))], [_edge(k - 1, k)])
        assert applied.run == 1 and not applied.new_run
    poses = store.online.poses() if online else store.optimise().poses
    assert [round(poses[v][0, 3], 4) for v in range(7)] == [0.0, 1.0, 2.0, 3.0, 10.0, 11.0, 12.0]
    assert [store.run_of[v] for v in range(7)] == [0, 0, 0, 0, 1, 1, 1]
    assert [store.frontend_id[v] for v in range(7)] == [0, 1, 2, 3, 0, 1, 2]
    assert [store.graph.stamps[v] for v in range(7)] == [100.0, 101.0, 102.0, 103.0, 200.0, 201.0, 202.0]


def test_a_repeated_vertex_with_an_edge_to_earlier_vertices_is_a_duplicate_not_a_restart():
    store = BackendGraph()
    _chain(store, [0, 1, 2])
    with pytest.raises(UpdateRejected, match="vertex 0 is already in the graph .run 0.: ids are unique"):
        store.apply([Vertex(0, 103.0, _x(5.0))], [_edge(2, 0)])
    with pytest.raises(UpdateRejected, match="vertex 1 is already in the graph"):
        store.apply([Vertex(1, 103.0, _x(5.0))], [])
    assert store.run == 0 and len(store.graph.initial) == 3


def test_in_a_new_run_edges_reach_only_its_own_vertices():
    store = BackendGraph()
    _chain(store, [0, 1, 2, 3])
    store.apply([Vertex(0, 200.0, np.eye(4))], [])
    with pytest.raises(UpdateRejected, match="vertex 3 is not in the graph .run 1."):
        store.apply([Vertex(1, 201.0, np.eye(4))], [_edge(0, 1), _edge(3, 1)])


def test_the_first_update_of_an_empty_graph_may_start_at_any_id():
    store = BackendGraph()
    with pytest.raises(UpdateRejected, match="vertex 4 is not in the graph"):
        store.apply([Vertex(5, 105.0, np.eye(4))], [_edge(4, 5)])
    assert store.graph.initial == {}
    applied = store.apply([Vertex(6, 106.0, np.eye(4))], [])
    assert applied.new_run and applied.run == 0 and applied.keys == {6: 0}
