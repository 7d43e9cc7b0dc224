"""The odometry gate of robot SLAM on real TUM frames: a visual edge that agrees with the odometry is kept, one
that contradicts it (the odometry says the camera stood still while it moved a few centimetres, as after a false
match of a repetitive pattern) is dropped, and the odometry edge carries the frame instead."""
import numpy as np
import pytest

from cleanbot_slam.frontend import FrontendConfig, OdometrySample, PinholeIntrinsics, RgbdFrontend
from cleanbot_slam.pose_graph import KIND_ODOMETRY, KIND_VISUAL
from cleanbot_tools.tum import associate, load_depth, load_rgb, read_tum_folder, read_tum_trajectory

FR1 = PinholeIntrinsics(517.306408, 516.469215, 318.643040, 255.313989)


@pytest.fixture(scope="module")
def frames_with_truth(shared_data_dir):
    folder = shared_data_dir / "tum" / "rgbd_dataset_freiburg1_xyz_first100"
    frames = read_tum_folder(folder)[:12:6]          # about 0.2 s apart: a few centimetres of motion
    stamps, poses = read_tum_trajectory(folder / "groundtruth.txt")
    pairs = associate([f.depth_stamp_s for f in frames], stamps, 0.02)
    return [(frames[i], poses[j]) for i, j in pairs]


def _edge_kinds(frames_with_truth, odometry_poses, gate):
    frontend = RgbdFrontend(FR1, FrontendConfig(odometry_gate_chi2=gate))
    try:
        results = [frontend.add_frame(f.depth_stamp_s, load_rgb(f.rgb_path), load_depth(f.depth_path),
                                      OdometrySample(pose, np.eye(4)))
                   for (f, _), pose in zip(frames_with_truth, odometry_poses)]
    finally:
        frontend.close()
    return sorted(e.kind for e in results[1].edges), frontend.gated_edges


def test_a_visual_edge_that_agrees_with_the_odometry_is_kept(frames_with_truth):
    truth = [pose for _, pose in frames_with_truth]
    kinds, gated = _edge_kinds(frames_with_truth, truth, 22.5)
    assert kinds == [KIND_VISUAL, KIND_ODOMETRY] and gated == 0


def test_a_visual_edge_that_contradicts_the_odometry_is_dropped(frames_with_truth):
    moved = np.linalg.norm(frames_with_truth[1][1][:3, 3] - frames_with_truth[0][1][:3, 3])
    assert moved > 0.02
    standing_still = [np.eye(4), np.eye(4)]
    kinds, gated = _edge_kinds(frames_with_truth, standing_still, 22.5)
    assert kinds == [KIND_ODOMETRY] and gated == 1
    kinds, gated = _edge_kinds(frames_with_truth, standing_still, 0.0)    # gate off: the visual edge stays
    assert kinds == [KIND_VISUAL, KIND_ODOMETRY] and gated == 0
