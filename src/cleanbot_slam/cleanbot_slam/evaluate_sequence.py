"""evaluate_sequence: SLAM over a whole TUM sequence offline, scored against its ground truth (thesis Sec. 3.2.1).

    ros2 run cleanbot_slam evaluate_sequence <TUM folder> [--ground-truth F] [--features orb sift ...]
        [--repetitions N] [--seed S] [--robust-kernel huber] [--max-frames N] [--orb-pyramid-levels L]
        [--workers W] [--camera NAME] [--cameras-file F] [--out DIR]

Each run takes every frame through the frontend and optimises once at the end (offline.run_tum_folder, as the
thesis evaluates), with seed S, S+1, ... for the repetitions. Frames are decoded a few ahead while the frontend
works, so memory stays flat in the sequence's length. It prints a results table (ATE and RPE as the TUM
benchmark tools define them; frontend frames per second without the decoding; backend seconds; the process's peak
memory) and writes, per feature type and seed, the TUM trajectory, a top view against the ground truth and the
error over time (PNG), the frontend's milliseconds per frame (frame_times_*.txt), plus results.json, to --out
(default results/<folder name>).
Camera intrinsics and the depth scale come from config/tum_cameras.yaml (or --cameras-file), chosen by
'freiburgN' in the folder's name or by --camera. A folder without rgb.txt and depth.txt is read from its
associate.txt ('rgb_stamp rgb_file depth_stamp depth_file' per line).
"""
from __future__ import annotations

import argparse
import json
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from cleanbot_tools.errors import UserError

PROGRAM = "evaluate_sequence"


@dataclass(frozen=True)
class RunFigures:
    features: str
    seed: int
    frames: int
    edges: int
    identity_edges: int
    ate_rmse_m: float
    ate_mean_m: float
    ate_max_m: float
    ate_pairs: int
    rpe_translation_m: float | None     # per second; None when the trajectory spans less than 1 s
    rpe_rotation_deg: float | None
    frontend_fps: float
    backend_s: float
    backend_iterations: int = 0
    peak_rss_mb: float = 0.0           # of the process, at the end of this run
    frontend_peak_rss_mb: float = 0.0  # of the process, before this run's optimisation


def build_parser() -> argparse.ArgumentParser:
    from cleanbot_slam.frontend import FrontendConfig
    from cleanbot_slam.pose_graph import ROBUST_KERNELS
    defaults = FrontendConfig()
    parser = argparse.ArgumentParser(prog=PROGRAM, description=__doc__.split("\n\n")[0])
    parser.add_argument("folder", type=Path, help="TUM dataset folder (rgb.txt, depth.txt, rgb/, depth/)")
    parser.add_argument(
        "--ground-truth", type=Path, help="TUM trajectory to score against (default: <folder>/groundtruth.txt)"
    )
    parser.add_argument("--features", nargs="+", default=["orb"], metavar="TYPE", help="feature types, one run each")
    parser.add_argument("--repetitions", type=int, default=1, help="runs per feature type, seeds S, S+1, ...")
    parser.add_argument("--seed", type=int, default=0, help="seed of the first repetition")
    parser.add_argument("--robust-kernel", default="huber", choices=ROBUST_KERNELS, help="kernel of the optimisation")
    parser.add_argument("--kernel-parameter", type=float, default=1.0, help="Huber threshold or DCS parameter")
    parser.add_argument("--max-frames", type=int, default=None, help="only the first N frames")
    parser.add_argument("--orb-pyramid-levels", type=int, default=defaults.orb_pyramid_levels, metavar="L",
                        help="ORB pyramid levels, as the rgbd_frontend parameter (1: most precise on the TUM frames)")
    parser.add_argument("--workers", type=int, default=defaults.workers, metavar="W",
                        help="threads matching against the candidate frames, as the rgbd_frontend parameter")
    parser.add_argument(
        "--camera", default="", help="intrinsics entry of tum_cameras.yaml (default: from the folder's name)"
    )
    parser.add_argument("--cameras-file", type=Path, help="camera file (default: the installed tum_cameras.yaml)")
    parser.add_argument("--out", type=Path, help="output folder (default: results/<folder name>)")
    return parser


def check_arguments(args: argparse.Namespace) -> Path:
    """Everything a user can get wrong, before minutes of computing; returns the ground-truth file."""
    from cleanbot_slam.features import FEATURE_TYPES
    if not args.folder.is_dir():
        raise UserError(f"TUM folder '{args.folder}' does not exist or is not a folder")
    ground_truth = args.ground_truth or args.folder / "groundtruth.txt"
    if not ground_truth.is_file():
        hint = "" if args.ground_truth else "; give one with --ground-truth FILE"
        raise UserError(f"no ground truth: '{ground_truth}' does not exist{hint}")
    unknown = [kind for kind in args.features if kind not in FEATURE_TYPES]
    if unknown:
        raise UserError(f"unknown feature type '{unknown[0]}': choose from {', '.join(FEATURE_TYPES)}")
    if args.repetitions < 1:
        raise UserError(f"--repetitions must be at least 1, got {args.repetitions}")
    if args.max_frames is not None and args.max_frames < 3:
        raise UserError(f"--max-frames must be at least 3 (the ATE needs three poses), got {args.max_frames}")
    # The ranges of the rgbd_frontend parameters of the same names.
    if not 1 <= args.orb_pyramid_levels <= 16:
        raise UserError(f"--orb-pyramid-levels must be within 1..16, got {args.orb_pyramid_levels}")
    if not 1 <= args.workers <= 64:
        raise UserError(f"--workers must be within 1..64, got {args.workers}")
    if args.cameras_file is not None and not args.cameras_file.is_file():
        raise UserError(f"cameras file '{args.cameras_file}' does not exist")
    return ground_truth


def camera_intrinsics(folder: Path, name: str, cameras_file: Path | None = None):
    """(PinholeIntrinsics, depth scale) of the folder's camera entry."""
    from ament_index_python.packages import PackageNotFoundError, get_package_share_directory

    from cleanbot_slam.frontend import PinholeIntrinsics
    from cleanbot_slam.replay import ReplayError, camera_depth_scale, camera_for_folder
    from cleanbot_tools.ament import ensure_ament_prefix
    from cleanbot_tools.yaml_file import read_yaml

    if cameras_file is None:
        ensure_ament_prefix()
        try:
            cameras_file = Path(get_package_share_directory("cleanbot_slam")) / "tum_cameras.yaml"
        except PackageNotFoundError:
            raise UserError("cleanbot_slam is not installed (no share/cleanbot_slam/tum_cameras.yaml); "
                            "run scripts/setup.sh, or give --cameras-file") from None
    cameras = read_yaml(cameras_file, "cameras file")
    if not name and isinstance(cameras, dict) and not any(key in folder.name for key in cameras):
        raise UserError(f"no camera intrinsics for '{folder.name}' (its name has no {'/'.join(cameras)}): "
                        f"give --camera with one of {', '.join(cameras)}")
    try:
        camera = camera_for_folder(folder, cameras, name)
        depth_scale = camera_depth_scale(camera, name)
    except ReplayError as exc:
        raise UserError(f"{cameras_file}: {exc}") from None
    return PinholeIntrinsics(camera["fx"], camera["fy"], camera["cx"], camera["cy"]), depth_scale


def evaluate(args: argparse.Namespace) -> tuple[list[RunFigures], Path]:
    from tqdm import tqdm

    from cleanbot_slam.evaluation import relative_pose_error
    from cleanbot_slam.frontend import FrontendConfig
    from cleanbot_slam.offline import peak_rss_mb, run_tum_folder
    from cleanbot_slam.plots import plot_error_over_time, plot_trajectory_top_view
    from cleanbot_tools.tum import read_tum_folder, read_tum_trajectory, write_tum_trajectory

    ground_truth_file = check_arguments(args)
    ground_truth = read_tum_trajectory(ground_truth_file)
    if len(ground_truth[0]) < 3:
        raise UserError(f"ground truth '{ground_truth_file}' has {len(ground_truth[0])} poses; the ATE needs three")
    if not read_tum_folder(args.folder):
        raise UserError(f"TUM folder '{args.folder}' has no colour frame with a depth image within 0.02 s")
    intrinsics, depth_scale = camera_intrinsics(args.folder, args.camera, args.cameras_file)
    out = args.out or Path("results") / args.folder.resolve().name
    runs = [(kind, args.seed + r) for kind in args.features for r in range(args.repetitions)]
    figures = []
    for kind, seed in tqdm(runs, desc="runs", file=sys.stderr):
        config = FrontendConfig(feature_type=kind, seed=seed, orb_pyramid_levels=args.orb_pyramid_levels,
                                workers=args.workers)
        result = run_tum_folder(args.folder, intrinsics, config, args.robust_kernel, args.kernel_parameter,
                                args.max_frames, progress=True, depth_scale=depth_scale)
        name = f"{kind}_seed{seed}"
        write_tum_trajectory(out / f"trajectory_{name}.txt", result.stamps, result.poses)
        write_frame_times(out / f"frame_times_{name}.txt", result.stamps, result.frame_seconds, result.frame_edges)
        label = f"{kind.upper()} seed {seed}"
        ate = plot_trajectory_top_view(out / f"top_view_{name}.png", *ground_truth, result.stamps, result.poses, label)
        plot_error_over_time(out / f"error_over_time_{name}.png", *ground_truth, result.stamps, result.poses, label)
        try:
            rpe = relative_pose_error(*ground_truth, result.stamps, result.poses, interval_s=1.0)
            rpe_translation, rpe_rotation = rpe.translation_rmse_m, rpe.rotation_rmse_deg
        except ValueError:   # shorter than the 1 s interval: RPE per second is undefined, not zero
            rpe_translation = rpe_rotation = None
        figures.append(RunFigures(kind, seed, result.frames, result.edges, result.identity_edges, ate.rmse_m,
                                  ate.mean_m, ate.max_m, ate.pairs, rpe_translation, rpe_rotation,
                                  result.frames / max(result.frontend_s, 1e-9), result.backend_s,
                                  result.backend_iterations, peak_rss_mb(), result.frontend_peak_rss_mb))
    write_results_json(out / "results.json", args, ground_truth_file, figures, depth_scale)
    return figures, out


def write_frame_times(path: Path, stamps, frame_seconds, frame_edges) -> None:
    """The frontend's time for each frame (decoding excluded) and the edges it added, in frame order: the cost
    against the frame index."""
    from cleanbot_tools.files import atomic_write
    with atomic_write(path) as handle:
        handle.write("# frame stamp_s frontend_ms edges\n")
        for k, (stamp, seconds, edges) in enumerate(zip(stamps, frame_seconds, frame_edges)):
            handle.write(f"{k} {stamp:.6f} {seconds * 1000:.3f} {edges}\n")




def write_results_json(
    path: Path, args: argparse.Namespace, ground_truth_file: Path, figures: list[RunFigures], depth_scale: float
) -> None:
    from cleanbot_tools.files import atomic_write
    record = {"folder": str(args.folder.resolve()), "ground_truth": str(ground_truth_file.resolve()),
              "robust_kernel": args.robust_kernel, "kernel_parameter": args.kernel_parameter,
              "max_frames": args.max_frames, "orb_pyramid_levels": args.orb_pyramid_levels, "workers": args.workers,
              "depth_scale": depth_scale, "runs": [vars(f) for f in figures]}
    with atomic_write(path) as handle:
        json.dump(record, handle, indent=2)
        handle.write("\n")


def results_table(figures: list[RunFigures]) -> str:
    def optional(value: float | None, width: int, digits: int) -> str:
        return f"{'-':>{width}}" if value is None else f"{value:>{width}.{digits}f}"

    lines = [f"{'features':>8} {'seed':>5} {'frames':>6} {'edges':>6} {'ATE RMSE (m)':>12} {'ATE mean (m)':>12} "
             f"{'ATE max (m)':>11} {'RPE (m/s)':>9} {'RPE (deg/s)':>11} {'frontend fps':>12} {'backend s':>9} "
             f"{'peak MB':>7}"]
    for f in figures:
        lines.append(
            f"{f.features:>8} {f.seed:>5} {f.frames:>6} {f.edges:>6} {f.ate_rmse_m:>12.5f} {f.ate_mean_m:>12.5f} "
            f"{f.ate_max_m:>11.5f} {optional(f.rpe_translation_m, 9, 5)} {optional(f.rpe_rotation_deg, 11, 3)} "
            f"{f.frontend_fps:>12.1f} {f.backend_s:>9.2f} {f.peak_rss_mb:>7.0f}"
        )
    for kind in dict.fromkeys(f.features for f in figures):
        ates = [f.ate_rmse_m for f in figures if f.features == kind]
        if len(ates) > 1:
            lines.append(f"{kind}: ATE RMSE {np.mean(ates):.5f} +- {np.std(ates):.5f} m over {len(ates)} seeds")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        figures, out = evaluate(args)
    except (UserError, ValueError, OSError) as exc:
        # ValueError: what the core raises for bad data (TumFormatError names file and line).
        print(f"{PROGRAM}: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        return 130
    print(results_table(figures))
    print(f"wrote {out}/: trajectories, top views, errors over time, results.json")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
