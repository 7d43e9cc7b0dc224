"""The evaluate_sequence command as a user runs it: a process on the real TUM frames, its table, files and errors."""
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

import cleanbot_slam
import cleanbot_tools
from cleanbot_tools.errors import UserError

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


def _command() -> list[str]:
    """The installed console script when there is one, else the module from the interpreter's path."""
    from cleanbot_tools.ament import find_executable
    try:
        return [str(find_executable("cleanbot_slam", "evaluate_sequence"))]
    except UserError:
        return [sys.executable, "-m", "cleanbot_slam.evaluate_sequence"]


def _run(*args, cwd, timeout=240) -> subprocess.CompletedProcess:
    # The child imports the very packages this test imported (installed ones, or sources on a relative
    # PYTHONPATH, which would not hold in the child's working directory).
    roots = [str(Path(module.__file__).resolve().parents[1]) for module in (cleanbot_slam, cleanbot_tools)]
    path = os.pathsep.join([*roots, *filter(None, os.environ.get("PYTHONPATH", "").split(os.pathsep))])
    return subprocess.run([*_command(), *map(str, args)], capture_output=True, text=True, timeout=timeout, cwd=cwd,
                          env={**os.environ, "PYTHONPATH": path, "PYTHONUNBUFFERED": "1"})


@pytest.fixture(scope="module")
def tum_folder(shared_data_dir):
    return shared_data_dir / "tum" / "rgbd_dataset_freiburg1_xyz_first100"


def test_twenty_real_frames_give_a_results_table_trajectory_and_plots(tum_folder, tmp_path):
    out = tmp_path / "out"
    done = _run(tum_folder, "--features", "orb", "--max-frames", 20, "--seed", 3, "--out", out, cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    assert "Traceback" not in done.stderr
    header, row = done.stdout.splitlines()[:2]
    for column in ("features", "frames", "edges", "ATE RMSE (m)", "ATE mean (m)", "ATE max (m)", "RPE (m/s)",
                   "frontend fps", "backend s"):
        assert column in header
    fields = row.split()
    assert fields[:3] == ["orb", "3", "20"]
    ate_rmse_m = float(fields[4])
    assert 0.0 < ate_rmse_m < 0.03
    assert fields[7] == "-"    # 20 frames span 0.7 s: no RPE over 1 s
    trajectory = (out / "trajectory_orb_seed3.txt").read_text().splitlines()
    assert trajectory[0].startswith("#") and len(trajectory) == 21
    for plot in ("top_view_orb_seed3.png", "error_over_time_orb_seed3.png"):
        data = (out / plot).read_bytes()
        assert data[:8] == PNG_SIGNATURE and len(data) > 10_000
    record = json.loads((out / "results.json").read_text())
    assert record["runs"][0]["ate_rmse_m"] == pytest.approx(ate_rmse_m, abs=1e-5)
    assert record["runs"][0]["seed"] == 3 and record["max_frames"] == 20


def test_output_goes_to_results_and_the_folder_name_by_default(tum_folder, tmp_path):
    done = _run(tum_folder, "--max-frames", 3, cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    assert (tmp_path / "results" / tum_folder.name / "trajectory_orb_seed0.txt").is_file()


@pytest.mark.parametrize("case, expected", [
    ("missing folder", "does not exist or is not a folder"),
    ("no ground truth", "no ground truth"),
    ("unknown feature type", "unknown feature type 'surf': choose from orb, sift"),
    ("malformed rgb.txt", "rgb.txt line 5: expected 'timestamp filename'"),
    ("unknown camera", "give --camera with one of freiburg1, freiburg2, freiburg3"),
    ("no matching workers", "--workers must be within 1..64, got 0"),
    ("17 pyramid levels", "--orb-pyramid-levels must be within 1..16, got 17"),
    ("missing cameras file", "cameras file"),
    ("only rgb.txt", "depth.txt is missing, and there is no associate.txt"),
    ("malformed associate.txt", "associate.txt line 2: expected 'rgb_stamp rgb_file depth_stamp depth_file'"),
])
def test_bad_input_is_one_clear_line_and_status_2(case, expected, tum_folder, tmp_path):
    folder = tmp_path / "rgbd_dataset_freiburg1_xyz_copy"
    folder.mkdir()
    for name in ("rgb.txt", "depth.txt", "groundtruth.txt"):
        (folder / name).write_text((tum_folder / name).read_text())
    for name in ("rgb", "depth"):
        (folder / name).symlink_to(tum_folder / name)
    args = [folder]
    if case == "missing folder":
        args = [tmp_path / "no_such_folder"]
    elif case == "no ground truth":
        (folder / "groundtruth.txt").unlink()
    elif case == "unknown feature type":
        args += ["--features", "orb", "surf"]
    elif case == "malformed rgb.txt":
        lines = (folder / "rgb.txt").read_text().splitlines()
        lines[4] = "1305031102.175304 rgb/1305031102.175304.png trailing"
        (folder / "rgb.txt").write_text("\n".join(lines) + "\n")
    elif case == "unknown camera":
        args = [folder.rename(tmp_path / "my_own_sequence")]
    elif case == "no matching workers":
        args += ["--workers", 0]
    elif case == "17 pyramid levels":
        args += ["--orb-pyramid-levels", 17]
    elif case == "missing cameras file":
        args += ["--cameras-file", tmp_path / "no_cameras.yaml"]
    elif case == "only rgb.txt":
        (folder / "depth.txt").unlink()
    elif case == "malformed associate.txt":
        (folder / "rgb.txt").unlink()
        (folder / "associate.txt").write_text("# rgb depth\n1305031102.175304 rgb/1305031102.175304.png\n")
    done = _run(*args, "--out", tmp_path / "out", cwd=tmp_path, timeout=60)
    assert done.returncode == 2, done.stdout + done.stderr
    assert "Traceback" not in done.stderr
    errors = [line for line in done.stderr.splitlines() if line.strip()]
    assert len(errors) == 1 and errors[0].startswith("evaluate_sequence: error: ") and expected in errors[0], (
        done.stderr
    )
    assert not (tmp_path / "out").exists()


def test_one_and_two_matching_workers_give_bit_identical_trajectories_for_seed_0(tum_folder, tmp_path):
    """Issue 13 item 9: the result may not depend on the worker count (the frontend seeds each match itself)."""
    runs = {}
    for workers in (1, 2):
        out = tmp_path / f"workers{workers}"
        done = _run(tum_folder, "--max-frames", 30, "--seed", 0, "--workers", workers, "--out", out, cwd=tmp_path)
        assert done.returncode == 0, done.stderr
        record = json.loads((out / "results.json").read_text())
        assert record["workers"] == workers
        runs[workers] = ((out / "trajectory_orb_seed0.txt").read_text(), record["runs"][0]["ate_rmse_m"])
    assert runs[1] == runs[2]


def test_orb_pyramid_levels_reach_the_frontend(tum_folder, tmp_path):
    trajectories = {}
    for levels in (1, 8):
        out = tmp_path / f"levels{levels}"
        done = _run(tum_folder, "--max-frames", 12, "--orb-pyramid-levels", levels, "--out", out, cwd=tmp_path)
        assert done.returncode == 0, done.stderr
        assert json.loads((out / "results.json").read_text())["orb_pyramid_levels"] == levels
        trajectories[levels] = (out / "trajectory_orb_seed0.txt").read_text()
    assert trajectories[1] != trajectories[8]


def _linked_copy(tum_folder, folder):
    folder.mkdir()
    for name in ("rgb.txt", "depth.txt", "groundtruth.txt"):
        (folder / name).write_text((tum_folder / name).read_text())
    for name in ("rgb", "depth"):
        (folder / name).symlink_to(tum_folder / name)
    return folder


def test_a_folder_with_only_associate_txt_is_evaluated_like_the_lists(tum_folder, tmp_path):
    """Issue 13 item 8: the published excerpts' associate.txt instead of rgb.txt and depth.txt."""
    from cleanbot_tools.tum import read_tum_folder
    folder = _linked_copy(tum_folder, tmp_path / "rgbd_dataset_freiburg1_xyz_associated")
    lines = [f"{f.stamp_s:.6f} rgb/{f.rgb_path.name} {f.depth_stamp_s:.6f} depth/{f.depth_path.name}"
             for f in read_tum_folder(folder)]
    (folder / "rgb.txt").unlink()
    (folder / "depth.txt").unlink()
    (folder / "associate.txt").write_text("\n".join(lines) + "\n")
    listed = _run(tum_folder, "--max-frames", 8, "--out", tmp_path / "listed", cwd=tmp_path)
    associated = _run(folder, "--max-frames", 8, "--out", tmp_path / "associated", cwd=tmp_path)
    assert listed.returncode == 0 and associated.returncode == 0, associated.stderr
    assert ((tmp_path / "associated" / "trajectory_orb_seed0.txt").read_text()
            == (tmp_path / "listed" / "trajectory_orb_seed0.txt").read_text())


def test_freiburg2_depth_is_read_with_its_own_depth_scale(tum_folder, tmp_path):
    """Issue 13 item 10: the camera file's depth_scale (5208 for freiburg2, TUM's 5000 for the others)."""
    scales = {}
    for name in ("freiburg1", "freiburg2"):
        folder = _linked_copy(tum_folder, tmp_path / f"rgbd_dataset_{name}_copy")
        done = _run(folder, "--max-frames", 4, "--out", tmp_path / name, cwd=tmp_path)
        assert done.returncode == 0, done.stderr
        scales[name] = json.loads((tmp_path / name / "results.json").read_text())["depth_scale"]
    assert scales == {"freiburg1": 5000.0, "freiburg2": 5208.0}
