"""TSPLIB/GTSPLIB readers on the real files and on malformed input."""
import numpy as np
import pytest

from cleanbot_coverage.tsplib import (
    TsplibFormatError,
    coordinate_distances,
    gtsplib_clusters,
    parse_tsplib,
    random_euclidean_gtsp,
    read_tsplib,
)

HEADER = ["NAME : tiny", "TYPE : TSP", "DIMENSION : 3", "EDGE_WEIGHT_TYPE : EUC_2D", "NODE_COORD_SECTION"]
COORDINATES = ["1 0 0", "2 3 4", "3 0 10"]


def test_berlin52_reads_with_tsplib_integer_distances(shared_data_dir):
    instance = read_tsplib(shared_data_dir / "tsplib" / "berlin52.tsp")
    assert instance.name == "berlin52" and instance.problem_type == "TSP" and instance.dimension == 52
    assert instance.costs.dtype == np.int64 and (instance.costs == instance.costs.T).all()
    # nodes 1 (565, 575) and 2 (25, 185): sqrt(540^2 + 390^2) = 666.1 -> 666
    assert instance.costs[0, 1] == 666 and instance.clusters is None


def test_every_gtsplib_file_partitions_its_nodes_into_its_sets(shared_data_dir):
    files = sorted((shared_data_dir / "gtsplib").glob("*.gtsp"))
    assert len(files) == 21
    for path in files:
        instance = read_tsplib(path)
        members = np.concatenate(instance.clusters)
        assert sorted(members) == list(range(instance.dimension)), path.name
        assert len(instance.clusters) == (instance.dimension + 4) // 5 == int(path.name.split(next(
            c for c in path.name if c.isalpha()))[0]), path.name


def test_the_gtsplib_clustering_rule_gives_every_shared_instances_sets_in_their_order(shared_data_dir):
    # The generated large instances of benchmarks/tsp_solvers.py rest on this rule (issue 16, item 7).
    files = sorted((shared_data_dir / "gtsplib").glob("*.gtsp"))
    assert len(files) >= 21
    for path in files:
        instance = read_tsplib(path)
        mine = gtsplib_clusters(instance.costs)
        assert [sorted(c.tolist()) for c in mine] == [sorted(c.tolist()) for c in instance.clusters], path.name


def test_a_random_gtsplib_style_instance_partitions_its_points_into_n_over_5_sets():
    instance = random_euclidean_gtsp(103, np.random.default_rng(0))
    assert instance.name == "21rand103" and instance.costs.shape == (103, 103)
    assert len(instance.clusters) == 21
    assert sorted(np.concatenate(instance.clusters).tolist()) == list(range(103))
    assert (np.diag(instance.costs) == 0).all() and (instance.costs == instance.costs.T).all()


def test_gtsplib_costs_equal_the_tsplib_costs_of_the_same_nodes(shared_data_dir):
    gtsp = read_tsplib(shared_data_dir / "gtsplib" / "11eil51.gtsp")
    tsp = read_tsplib(shared_data_dir / "tsplib" / "eil51.tsp")
    assert (gtsp.costs == tsp.costs).all()
    assert list(gtsp.clusters[-1]) == [4, 8, 9, 29, 37, 48]   # "11 5 9 10 30 38 49 -1", 1-based


def test_ceil_att_and_geo_distances_follow_tsplib():
    points = np.array([[0.0, 0.0], [3.0, 4.1]])
    assert coordinate_distances(points, "CEIL_2D")[0, 1] == 6          # ceil(5.08)
    assert coordinate_distances(points, "EUC_2D")[0, 1] == 5
    # ATT: r = sqrt((10^2) / 10) = 3.162, nint 3 < r -> 4
    assert coordinate_distances(np.array([[0.0, 0.0], [10.0, 0.0]]), "ATT")[0, 1] == 4
    # GEO: one degree of latitude is RRR * PI / 180 = 111.32 km -> int(111.32 + 1) = 112; DDD.MM: 0.30 is 30'
    geo = coordinate_distances(np.array([[0.0, 0.0], [1.0, 0.0], [0.30, 0.0]]), "GEO")
    assert geo[0, 1] == 112 and geo[0, 2] == 56 and geo[0, 0] == 0


def test_explicit_upper_row_matrix_is_mirrored():
    lines = ["NAME : m", "TYPE : TSP", "DIMENSION : 3", "EDGE_WEIGHT_TYPE : EXPLICIT",
             "EDGE_WEIGHT_FORMAT : UPPER_ROW", "EDGE_WEIGHT_SECTION", "1 2", "3", "EOF"]
    costs = parse_tsplib(lines).costs
    assert costs.tolist() == [[0, 1, 2], [1, 0, 3], [2, 3, 0]]


def test_explicit_full_matrix_keeps_asymmetry():
    lines = ["NAME : a", "TYPE : ATSP", "DIMENSION : 2", "EDGE_WEIGHT_TYPE : EXPLICIT",
             "EDGE_WEIGHT_FORMAT : FULL_MATRIX", "EDGE_WEIGHT_SECTION", "0 5 7 0", "EOF"]
    assert parse_tsplib(lines).costs.tolist() == [[0, 5], [7, 0]]


@pytest.mark.parametrize("lines,message", [
    (HEADER[:2] + HEADER[3:] + COORDINATES, "no DIMENSION"),
    (HEADER + ["1 0 0", "2 3 x", "3 0 10"], "line 7: coordinates are not numbers"),
    (HEADER + ["1 0 0", "2 3", "3 0 10"], "line 7: expected '<node> x y'"),
    (HEADER + ["1 0 0", "2 3 4"], "lacks nodes 3"),
    (HEADER + ["1 0 0", "2 3 4", "7 0 10"], "line 8: node 7 is outside 1..3"),
    (HEADER[:3] + ["EDGE_WEIGHT_TYPE : XRAY1", "NODE_COORD_SECTION"] + COORDINATES, "XRAY1 is not supported"),
    (["TYPE : SOP"] + HEADER[2:] + COORDINATES, "TYPE SOP"),
    (["hello world"] + HEADER + COORDINATES, "line 1: expected 'KEY : value'"),
])
def test_malformed_tsplib_files_say_what_and_where(lines, message):
    with pytest.raises(TsplibFormatError, match=message):
        parse_tsplib(lines, "bad.tsp")


GTSP = ["NAME : g", "TYPE : GTSP", "DIMENSION : 3", "GTSP_SETS : 2", "EDGE_WEIGHT_TYPE : EUC_2D",
        "NODE_COORD_SECTION", *COORDINATES, "GTSP_SET_SECTION"]


def test_a_gtsp_set_may_continue_over_lines():
    instance = parse_tsplib(GTSP + ["1 1", "3 -1", "2 2 -1", "EOF"])
    assert [list(c) for c in instance.clusters] == [[0, 2], [1]]


@pytest.mark.parametrize("sets,message", [
    (["1 1 3 -1", "2 2"], "set 2 does not end with -1"),
    (["1 1 3 -1", "2 3 2 -1"], "node 3 is in set 1 and set 2"),
    (["1 1 2 3 -1"], "GTSP_SETS is 2, GTSP_SET_SECTION has 1"),
    (["1 1 -1", "3 2 3 -1"], "set id 3 is outside"),
    (["1 1 -1", "2 -1"], "set 2 is empty"),
    (["1 1 -1", "2 2 9 -1"], "node 9 of set 2 is outside"),
])
def test_malformed_gtsp_sets_say_what_and_where(sets, message):
    with pytest.raises(TsplibFormatError, match=message):
        parse_tsplib(GTSP + sets, "bad.gtsp")


def test_a_missing_file_is_a_format_error(tmp_path):
    with pytest.raises(TsplibFormatError, match="cannot read"):
        read_tsplib(tmp_path / "none.tsp")
