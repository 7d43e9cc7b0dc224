"""Evaluation plots on a real trajectory: RGBDSLAM's published fr1/xyz estimate against the benchmark's ground truth."""
import numpy as np
import pytest

from cleanbot_slam.evaluation import absolute_trajectory_error
from cleanbot_slam.plots import plot_error_over_time, plot_trajectory_top_view
from cleanbot_tools.tum import associate, read_tum_trajectory

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


@pytest.fixture(scope="module")
def rgbdslam_and_ground_truth(shared_data_dir):
    tum = shared_data_dir / "tum"
    return (read_tum_trajectory(tum / "rgbd_dataset_freiburg1_xyz_first100" / "groundtruth.txt"),
            read_tum_trajectory(tum / "reference" / "freiburg1_xyz-rgbdslam.txt"))


def _png_size(path):
    """(width, height) from the IHDR chunk, which a valid PNG has right after its signature."""
    data = path.read_bytes()
    assert data[:8] == PNG_SIGNATURE and data[12:16] == b"IHDR", f"{path} is no PNG"
    return int.from_bytes(data[16:20], "big"), int.from_bytes(data[20:24], "big")


@pytest.mark.parametrize("plot", [plot_trajectory_top_view, plot_error_over_time])
def test_plot_of_the_rgbdslam_reference_is_a_png_with_the_benchmarks_ate(plot, rgbdslam_and_ground_truth, tmp_path):
    ground_truth, estimate = rgbdslam_and_ground_truth
    path = tmp_path / "plots" / f"{plot.__name__}.png"
    ate = plot(path, *ground_truth, *estimate, label="RGBDSLAM")
    assert ate.rmse_m == pytest.approx(0.01347, abs=1e-5) and ate.pairs == 786
    width, height = _png_size(path)
    assert (width, height) == (640, 480)
    assert path.stat().st_size > 10_000   # a drawn figure, not an empty canvas
    # Written atomically: nothing but the PNG is left in the folder.
    assert [p.name for p in path.parent.iterdir()] == [path.name]


def test_plots_show_what_the_ate_scores(rgbdslam_and_ground_truth, tmp_path):
    ground_truth, estimate = rgbdslam_and_ground_truth
    ate = absolute_trajectory_error(*ground_truth, *estimate)
    assert plot_error_over_time(tmp_path / "e.png", *ground_truth, *estimate).errors_m.tolist() == ate.errors_m.tolist()
    # The alignment the top view applies to the whole estimate is the ATE's: at the associated poses it gives
    # exactly the aligned positions the ATE measured.
    pairs = associate(ground_truth[0], estimate[0])
    assert np.allclose(ate.aligned(estimate[1][pairs[:, 1], :3, 3]), ate.aligned_positions)


def test_a_plot_that_fails_leaves_no_file(rgbdslam_and_ground_truth, tmp_path):
    ground_truth, estimate = rgbdslam_and_ground_truth
    stamps, poses = estimate
    with pytest.raises(ValueError, match="match the ground truth"):
        plot_trajectory_top_view(tmp_path / "top.png", *ground_truth, stamps + 1000.0, poses)
    assert list(tmp_path.iterdir()) == []
