"""The main job's coverage comparison command: a table with both methods, JSON written; bad input is one line."""
import json

from cleanbot_coverage.compare_methods import main


def test_the_table_compares_tsp_and_curvature_gtsp_on_the_toy_car(tmp_path, capsys):
    out = tmp_path / "figures.json"
    assert main(["--object", "toy_car", "--ik-samples", "1", "--output", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "euclidean_tsp" in printed and "curvature_gtsp" in printed and "task time s" in printed
    rows = {r["method"]: r for r in json.loads(out.read_text())["rows"]}
    assert rows["euclidean_tsp"]["planned_patch_count"] == rows["curvature_gtsp"]["planned_patch_count"] > 0
    # Sec. 4.3: the TSP minimises the Euclidean path; the GTSP the task time (Eq. 4.3).
    assert rows["euclidean_tsp"]["euclidean_distance_m"] <= rows["curvature_gtsp"]["euclidean_distance_m"]
    assert rows["curvature_gtsp"]["task_time_s"] < rows["euclidean_tsp"]["task_time_s"]


def test_an_unknown_object_is_a_one_line_error(capsys):
    assert main(["--object", "piano"]) == 2
    error = capsys.readouterr().err
    assert "compare_coverage_methods: error:" in error and "chair" in error and "Traceback" not in error
