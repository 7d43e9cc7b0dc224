"""Evaluation plots of a trajectory against its ground truth (Sec. 3.2.1), as PNG files.

Both plots measure with evaluation.absolute_trajectory_error, so what they show is exactly what the ATE scores:
the same association (within max_difference), the same rigid alignment, the same per-pose errors. Figures are
built on matplotlib's Agg canvas directly (no pyplot, so no display and no global figure state) and written
atomically.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from cleanbot_slam.evaluation import AteResult, absolute_trajectory_error
from cleanbot_tools.files import save_figure_png

FIGURE_SIZE_IN = (6.4, 4.8)
DPI = 100


def _finish(figure, axes, path) -> None:
    """Grid, legend and layout shared by every plot, then the atomic PNG write."""
    axes.grid(True, linewidth=0.3)
    axes.legend(loc="best", fontsize="small")
    figure.tight_layout()
    save_figure_png(figure, path, DPI)


def plot_trajectory_top_view(path: str | Path, gt_stamps, gt_poses, est_stamps, est_poses, label: str = "estimate",
                             max_difference: float = 0.02) -> AteResult:
    """x-y view of the whole estimate after the ATE's alignment, over the ground truth of the span it covers;
    the ATE in the title. Returns the ATE it shows."""
    ate = absolute_trajectory_error(gt_stamps, gt_poses, est_stamps, est_poses, max_difference)
    gt_stamps, gt_poses = np.asarray(gt_stamps, float), np.asarray(gt_poses, float)
    est_stamps, est_poses = np.asarray(est_stamps, float), np.asarray(est_poses, float)
    # The ground truth may cover far more than the estimate (the whole sequence for a 100-frame excerpt):
    # show only the part the estimate is scored against.
    span = (gt_stamps >= ate.stamps.min() - max_difference) & (gt_stamps <= ate.stamps.max() + max_difference)
    ground_truth = gt_poses[span, :3, 3]
    estimate = ate.aligned(est_poses[np.argsort(est_stamps, kind="stable"), :3, 3])

    figure = Figure(figsize=FIGURE_SIZE_IN)
    axes = figure.add_subplot()
    axes.plot(ground_truth[:, 0], ground_truth[:, 1], color="black", linewidth=1.5, label="ground truth")
    axes.plot(estimate[:, 0], estimate[:, 1], color="tab:blue", linewidth=1.0, label=f"{label} (aligned)")
    # The difference ATE measures, pair by pair.
    axes.plot(np.stack([ate.ground_truth_positions[:, 0], ate.aligned_positions[:, 0]]),
              np.stack([ate.ground_truth_positions[:, 1], ate.aligned_positions[:, 1]]),
              color="tab:red", linewidth=0.5, alpha=0.6)
    axes.plot(*ground_truth[0, :2], marker="o", color="black", linestyle="none", label="start")
    axes.set_aspect("equal", adjustable="datalim")
    axes.set_xlabel("x (m)")
    axes.set_ylabel("y (m)")
    axes.set_title(f"{label}: ATE RMSE {ate.rmse_m:.5f} m over {ate.pairs} poses")
    _finish(figure, axes, path)
    return ate


def plot_error_over_time(path: str | Path, gt_stamps, gt_poses, est_stamps, est_poses, label: str = "estimate",
                         max_difference: float = 0.02) -> AteResult:
    """Translational error of each associated pose after the ATE's alignment, against the time since the first
    one, with the RMSE as a line. Returns the ATE it shows."""
    ate = absolute_trajectory_error(gt_stamps, gt_poses, est_stamps, est_poses, max_difference)
    seconds = ate.stamps - ate.stamps[0]

    figure = Figure(figsize=FIGURE_SIZE_IN)
    axes = figure.add_subplot()
    axes.plot(seconds, ate.errors_m, color="tab:blue", linewidth=1.0, marker=".", markersize=3,
              label="translational error")
    axes.axhline(ate.rmse_m, color="tab:red", linewidth=1.0, linestyle="--", label=f"RMSE {ate.rmse_m:.5f} m")
    axes.set_xlim(0.0, max(float(seconds[-1]), 1e-3))
    axes.set_ylim(0.0, 1.1 * ate.max_m if ate.max_m > 0 else 1e-3)
    axes.set_xlabel(f"time since {ate.stamps[0]:.3f} s (s)")
    axes.set_ylabel("error (m)")
    axes.set_title(f"{label}: ATE mean {ate.mean_m:.5f} m, max {ate.max_m:.5f} m")
    _finish(figure, axes, path)
    return ate
