"""The camera file's entries (config/tum_cameras.yaml) and the folder frames replayed with their depth scale
(issue 13 item 10)."""
from pathlib import Path

import numpy as np
import pytest
import yaml

from cleanbot_slam.replay import ReplayError, camera_depth_scale, camera_for_folder, folder_frames
from cleanbot_tools.tum import TUM_DEPTH_SCALE, load_depth, read_tum_folder


def test_the_camera_file_gives_each_camera_its_depth_scale(config_dir):
    cameras = yaml.safe_load((config_dir / "tum_cameras.yaml").read_text())
    scales = {name: camera_depth_scale(camera_for_folder(Path(f"rgbd_dataset_{name}_desk"), cameras), name)
              for name in ("freiburg1", "freiburg2", "freiburg3")}
    assert scales == {"freiburg1": 5000.0, "freiburg2": 5208.0, "freiburg3": 5000.0}
    assert camera_depth_scale({"fx": 1.0}) == TUM_DEPTH_SCALE   # an entry without one: TUM's documented 5000


GOOD = {"width": 640, "height": 480, "fx": 517.3, "fy": 516.5, "cx": 318.6, "cy": 255.3}


@pytest.mark.parametrize("entry, expected", [
    ({**GOOD, "depth_scale": -5000}, "depth scale must be a positive number"),
    ({**GOOD, "depth_scale": "5000 units"}, "depth scale must be a positive number"),
    ({**GOOD, "fx": 0.0}, "fx must be a positive finite number"),
    ({**GOOD, "fy": float("nan")}, "fy must be a positive finite number"),
    ({**GOOD, "cx": "middle"}, "cx must be a finite number"),
    ({**GOOD, "width": 640.5}, "width must be a positive whole number"),
    ({k: v for k, v in GOOD.items() if k != "height"}, "height must be a positive whole number"),
    ({**GOOD, "distortion": [0.1, 0.2]}, "distortion must be five finite numbers"),
    ("freiburg1", "expected a mapping"),
])
def test_a_bad_camera_entry_is_a_clear_error(entry, expected):
    with pytest.raises(ReplayError, match=f"camera 'mine': {expected}"):
        camera_for_folder(Path("anything"), {"mine": entry}, "mine")


def test_a_cameras_file_without_entries_is_a_clear_error():
    with pytest.raises(ReplayError, match="holds no camera entries"):
        camera_for_folder(Path("rgbd_dataset_freiburg1_xyz"), ["freiburg1"])


def test_folder_frames_use_the_depth_scale_and_stream_one_frame_at_a_time(shared_data_dir):
    folder = shared_data_dir / "tum" / "rgbd_dataset_freiburg1_xyz_first100"
    first = read_tum_folder(folder)[0]
    frames = folder_frames(folder, 0, 5208.0)
    frame = next(frames)
    np.testing.assert_array_equal(frame.depth_m, load_depth(first.depth_path, 5208.0))
    assert np.nanmedian(frame.depth_m) == pytest.approx(np.nanmedian(load_depth(first.depth_path)) * 5000 / 5208)
    frames.close()
