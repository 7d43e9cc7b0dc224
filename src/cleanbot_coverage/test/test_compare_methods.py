"""The main job's coverage comparison command: a table with both methods on a scanned cloud, JSON written; bad
input is one line."""
import json
from pathlib import Path

import pytest

from cleanbot_coverage.compare_methods import main
from cleanbot_sim.object_scanner import main as scan_object

CONFIG = Path(__file__).resolve().parents[3] / "config" / "scenarios"


@pytest.fixture(scope="module")
def toy_car_cloud(tmp_path_factory):
    path = tmp_path_factory.mktemp("clouds") / "toy_car.npy"
    assert scan_object(["--scenario", str(CONFIG / "objects.yaml"), "--object", "toy_car", "--output", str(path)]) == 0
    return path


def test_the_table_compares_tsp_and_curvature_gtsp_on_the_toy_car(tmp_path, capsys, toy_car_cloud):
    out = tmp_path / "figures.json"
    assert main(["--object", "toy_car", "--cloud", str(toy_car_cloud), "--ik-samples", "1", "--output", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "euclidean_tsp" in printed and "curvature_gtsp" in printed and "task time s" in printed
    written = json.loads(out.read_text())
    assert (written["object"], written["cloud"]) == ("toy_car", str(toy_car_cloud))
    rows = {r["method"]: r for r in written["rows"]}
    # Both methods plan the same patches and graph; which of them each reaches, and the comparison of the
    # methods, is test_planners.py's.
    for row in rows.values():
        assert row["patch_count"] == rows["euclidean_tsp"]["patch_count"] > 0 and row["planned_patch_count"] > 0
        assert row["surface_task_time_s"] > 0 and row["colliding_pose_count"] == 0
        assert row["arm_colliding_pose_count"] == 0


def test_an_unknown_object_a_missing_cloud_and_bad_options_are_one_line_errors(tmp_path, capsys, toy_car_cloud):
    assert main(["--object", "piano", "--cloud", str(toy_car_cloud)]) == 2
    error = capsys.readouterr().err
    assert "compare_coverage_methods: error:" in error and "chair" in error and "Traceback" not in error
    assert main(["--object", "toy_car", "--cloud", str(tmp_path / "none.npy")]) == 2
    assert "does not exist" in capsys.readouterr().err
    assert main(["--object", "toy_car", "--cloud", str(toy_car_cloud), "--ik-samples", "0"]) == 2
    assert "ik_samples must be a whole number of at least 1" in capsys.readouterr().err
