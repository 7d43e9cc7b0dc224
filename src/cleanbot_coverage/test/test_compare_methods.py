"""The main job's coverage comparison command: a table with both methods, JSON written; bad input is one line."""
import json

from cleanbot_coverage.compare_methods import main


def test_the_table_compares_tsp_and_curvature_gtsp_on_the_toy_car(tmp_path, capsys):
    out = tmp_path / "figures.json"
    assert main(["--object", "toy_car", "--ik-samples", "1", "--output", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "euclidean_tsp" in printed and "curvature_gtsp" in printed and "task time s" in printed
    rows = {r["method"]: r for r in json.loads(out.read_text())["rows"]}
    # Both methods plan the same patches and graph; which of them each reaches, and the comparison of the
    # methods, is test_planners.py's.
    for row in rows.values():
        assert row["patch_count"] == rows["euclidean_tsp"]["patch_count"] > 0 and row["planned_patch_count"] > 0
        assert row["surface_task_time_s"] > 0 and row["colliding_pose_count"] == 0
        assert row["arm_colliding_pose_count"] == 0


def test_an_unknown_object_is_a_one_line_error(capsys):
    assert main(["--object", "piano"]) == 2
    error = capsys.readouterr().err
    assert "compare_coverage_methods: error:" in error and "chair" in error and "Traceback" not in error
