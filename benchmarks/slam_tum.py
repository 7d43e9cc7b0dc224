"""Benchmark: RGB-D SLAM on the 100 real TUM fr1/xyz frames, ORB and SIFT, repeated with fixed seeds.

    .venv/bin/python benchmarks/slam_tum.py [--repetitions 10] [--features orb orb:1 sift] [--data ../shared/data]

Each repetition runs the whole pipeline offline in lock-step (every frame through the frontend, one
optimisation at the end, as the thesis evaluates; the same core the nodes run, without DDS) with seed = repetition.
Reports ATE mean and standard deviation (TUM definition), frontend frames per second (PNG decoding excluded),
backend time and peak memory, beside RGBDSLAM's 0.01408 m on the same span. Writes results/benchmarks/slam_tum.json.
"""
from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).parent))
from common import machine, versions, write_result  # noqa: E402

RGBDSLAM_ATE_M = 0.01408   # the thesis system's published trajectory over the span of these 100 frames
FR1 = (517.306408, 516.469215, 318.643040, 255.313989)


def run_one_feature_type(kind: str, repetitions: int, folder: Path) -> dict:
    from tqdm import tqdm

    from cleanbot_slam.evaluation import absolute_trajectory_error
    from cleanbot_slam.frontend import FrontendConfig, PinholeIntrinsics
    from cleanbot_slam.offline import run_tum_folder
    from cleanbot_tools.tum import read_tum_trajectory

    ground_truth = read_tum_trajectory(folder / "groundtruth.txt")
    # "orb:L" is ORB with L pyramid levels (the frontend's default is 8).
    feature_type, _, levels = kind.partition(":")
    extra = {"orb_pyramid_levels": int(levels)} if levels else {}
    ates, fps, backend = [], [], []
    for seed in tqdm(range(repetitions), desc=kind, file=sys.stderr):
        config = FrontendConfig(feature_type=feature_type, seed=seed, **extra)
        result = run_tum_folder(folder, PinholeIntrinsics(*FR1), config, "huber", 1.0)
        ates.append(absolute_trajectory_error(*ground_truth, result.stamps, result.poses).rmse_m)
        fps.append(result.frames / result.frontend_s)
        backend.append(result.backend_s)
    return {"features": kind, "repetitions": repetitions, "ate_mean_m": float(np.mean(ates)),
            "ate_std_m": float(np.std(ates)), "ate_m": ates, "frontend_fps_mean": float(np.mean(fps)),
            "backend_s_mean": float(np.mean(backend)),
            "peak_rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--repetitions", type=int, default=10)
    parser.add_argument("--features", nargs="+", default=["orb", "orb:1", "sift"],
                        help="feature types; orb:L is ORB with L pyramid levels")
    parser.add_argument(
        "--data",
        default=os.environ.get("CLEANBOT_DATA", str(Path(__file__).resolve().parents[1] / ".." / "shared" / "data")),
    )
    parser.add_argument("--child", help=argparse.SUPPRESS)
    args = parser.parse_args()
    folder = Path(args.data) / "tum" / "rgbd_dataset_freiburg1_xyz_first100"
    if not folder.is_dir():
        print(f"slam_tum: {folder} not found; set CLEANBOT_DATA=/path/to/shared/data", file=sys.stderr)
        return 2
    if args.child:   # one feature type per process, so each peak memory is its own
        print(json.dumps(run_one_feature_type(args.child, args.repetitions, folder)))
        return 0
    rows = []
    for kind in args.features:
        out = subprocess.run([sys.executable, __file__, "--child", kind, "--repetitions", str(args.repetitions),
                              "--data", args.data], capture_output=True, text=True, check=True)
        rows.append(json.loads(out.stdout.strip().splitlines()[-1]))
    print(f"{'features':>8} {'ATE mean (m)':>13} {'ATE std (m)':>12} {'RGBDSLAM (m)':>13} {'frontend fps':>13} "
          f"{'backend s':>10} {'peak MB':>8}")
    for row in rows:
        print(f"{row['features']:>8} {row['ate_mean_m']:>13.5f} {row['ate_std_m']:>12.5f} {RGBDSLAM_ATE_M:>13.5f} "
              f"{row['frontend_fps_mean']:>13.1f} {row['backend_s_mean']:>10.2f} {row['peak_rss_mb']:>8.0f}")
    info = machine()
    print(f"machine: {info['cpu']}, {info['cores']} cores; seeds 0..{args.repetitions - 1}; 100 frames of fr1/xyz")
    result = {"rows": rows, "machine": info, "rgbdslam_ate_m": RGBDSLAM_ATE_M,
              "versions": versions("opencv-python-headless", "gtsam", "numpy")}
    print(f"wrote {write_result('slam_tum', result)}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
