"""Benchmark: the cost of SLAM on long sequences (issue 13 items 6 and 7): backend seconds against the number of
vertices, the frontend's milliseconds per frame against the frame index (flat: the candidates per frame are
bounded), and the peak memory of a whole run, at two or more lengths.

    nice -n 10 .venv/bin/python benchmarks/slam_scaling.py [--lengths 1000 3000] [--seed 0] [--width 640 --height 480]
        [--gauges 100 200 250]

The shared data has 100 real frames only, so the long sequences are recorded with the simulator: record_tum_bag
drives the vacuum robot around the living-room loop of the apartment, again and again, at up to 0.3 m/s with the
camera at 30 Hz as in the TUM sequences (3000 frames: 25 m, over two rounds), into results/slam_scaling/ (once; later
runs reuse it); the bag is converted into a TUM
folder (colour PNG, 16-bit depth PNG at 5000 units per metre, rgb.txt, depth.txt, groundtruth.txt) with a camera
file of the simulator's intrinsics. Each length is the first N frames of that drive, run by the evaluate_sequence
command itself as a child process (ORB, Huber 1.0, one seed): the path a user takes, whose results.json gives the
backend seconds, LM iterations and the process's peak memory (before the optimisation: frames and features; and in
all, with gtsam's linear systems), and whose frame_times file the frontend's time of every frame. The real 100
frames of fr1/xyz run the same way, for a row on real data.

--gauges also times the backend's Levenberg-Marquardt on synthetic graphs (poses on a helix, 8 predecessors and 3
random earlier poses per pose, as the frontend's candidates) with the gauge as a hard constraint
(gtsam.noiseModel.Constrained.All, before the fix) and as the tight isotropic prior the backend now uses.
Writes results/benchmarks/slam_scaling.json.
"""
from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).parent))
from common import machine, versions, write_result  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "results" / "slam_scaling"
# The living-room loop of benchmarks/robot_slam.py (10.8 m from and back to (1, 1)), driven three times.
LOOP = ["4.0,1.0", "4.2,2.7", "1.5,2.7", "1.0,1.3", "2.5,1.0"]
DEPTH_SCALE = 5000.0
SIM_CAMERA = "cleanbot_sim"


def record_sequence(frames: int, width: int, height: int, seed: int) -> Path:
    """The simulator drive as a TUM folder (recorded and converted once); returns the folder."""
    name = f"sim_apartment_{frames}" + ("" if (width, height) == (640, 480) else f"_{width}x{height}")
    folder = OUT / name
    if (folder / "camera.yaml").is_file():
        return folder
    bag_folder = OUT / f"{name}_bag"
    bag = bag_folder / f"{name}.bag"
    if not bag.is_file():
        recorder = Path(sys.prefix) / "lib" / "cleanbot_sim" / "record_tum_bag"
        command = [str(recorder), "--output", str(bag_folder), "--name", name, "--frames", str(frames),
                   "--waypoints", *(LOOP * 3), "--width", str(width), "--height", str(height),
                   "--compression", "lz4", "--seed", str(seed)]
        print(f"recording {frames} frames: {' '.join(command)}", file=sys.stderr)
        subprocess.run(command, check=True)
    bag_to_tum_folder(bag, bag_folder / "groundtruth.txt", folder)
    return folder


def bag_to_tum_folder(bag: Path, groundtruth: Path, folder: Path) -> None:
    """A TUM-layout ROS 1 bag as a TUM folder, and camera.yaml with its intrinsics (written last: the folder is
    complete once it exists)."""
    import cv2
    from rosbags.highlevel import AnyReader
    from tqdm import tqdm

    from cleanbot_tools.files import atomic_write
    from cleanbot_tools.tum import ros1_typestore

    for sub in ("rgb", "depth"):
        (folder / sub).mkdir(parents=True, exist_ok=True)
    lists = {"rgb": [], "depth": []}
    camera = None
    with AnyReader([bag], default_typestore=ros1_typestore()) as reader:
        wanted = [c for c in reader.connections
                  if c.topic in ("/camera/rgb/image_color", "/camera/depth/image", "/camera/rgb/camera_info")]
        for connection, _, raw in tqdm(reader.messages(wanted), desc="bag -> TUM folder", file=sys.stderr,
                                       total=sum(c.msgcount for c in wanted)):
            msg = reader.deserialize(raw, connection.msgtype)
            stamp = msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9
            if connection.topic == "/camera/rgb/camera_info":
                k = msg.K   # ROS 1 field name
                camera = camera or {"width": int(msg.width), "height": int(msg.height), "fx": float(k[0]),
                                    "fy": float(k[4]), "cx": float(k[2]), "cy": float(k[5]),
                                    "distortion": [0.0] * 5, "depth_scale": DEPTH_SCALE}
                continue
            data = np.frombuffer(msg.data, np.uint8)
            if connection.topic == "/camera/rgb/image_color":
                image = cv2.cvtColor(data.reshape(msg.height, msg.width, 3), cv2.COLOR_RGB2BGR)
                kind = "rgb"
            else:
                depth = data.view(np.float32).reshape(msg.height, msg.width)
                depth = np.where(np.isfinite(depth) & (depth > 0), depth, 0.0)
                image = np.clip(np.rint(depth * DEPTH_SCALE), 0, 65535).astype(np.uint16)
                kind = "depth"
            name = f"{kind}/{stamp:.6f}.png"
            cv2.imwrite(str(folder / name), image)
            lists[kind].append(f"{stamp:.6f} {name}\n")
    for kind, lines in lists.items():
        with atomic_write(folder / f"{kind}.txt") as handle:
            handle.write(f"# {kind} images of {bag.name}\n# timestamp filename\n" + "".join(lines))
    (folder / "groundtruth.txt").write_text(groundtruth.read_text())
    with atomic_write(folder / "camera.yaml") as handle:
        handle.write(f"{SIM_CAMERA}: {json.dumps(camera)}\n")


def evaluate(folder: Path, frames: int | None, seed: int, out: Path, camera_args: list[str]) -> dict:
    """One evaluate_sequence run as a child process: its figures, wall time and per-frame frontend times."""
    command = [sys.executable, "-m", "cleanbot_slam.evaluate_sequence", str(folder), "--features", "orb", "--seed",
               str(seed), "--robust-kernel", "huber", "--out", str(out), *camera_args]
    if frames:
        command += ["--max-frames", str(frames)]
    print(f"running {' '.join(command)}", file=sys.stderr)
    began = time.perf_counter()
    subprocess.run(command, check=True)
    wall_s = time.perf_counter() - began
    run = json.loads((out / "results.json").read_text())["runs"][0]
    frame_ms, frame_edges = np.loadtxt(out / f"frame_times_orb_seed{seed}.txt", usecols=(2, 3), ndmin=2).T
    kept = ("frames", "edges", "identity_edges", "ate_rmse_m", "backend_s", "backend_iterations", "frontend_fps",
            "peak_rss_mb", "frontend_peak_rss_mb")
    return {"folder": str(folder), **{key: run[key] for key in kept}, "wall_s": wall_s, "frame_ms": frame_ms.tolist(),
            "frame_edges": frame_edges.tolist()}


def frame_cost_bins(frame_ms: np.ndarray, frame_edges: np.ndarray, bins: int) -> list[dict]:
    bounds = np.linspace(0, len(frame_ms), bins + 1).astype(int)
    return [{"first": int(a), "last": int(b - 1), "mean_ms": float(frame_ms[a:b].mean()),
             "median_ms": float(np.median(frame_ms[a:b])), "p90_ms": float(np.percentile(frame_ms[a:b], 90)),
             "edges_per_frame": float(frame_edges[a:b].mean()), "max_edges": int(frame_edges[a:b].max())}
            for a, b in zip(bounds[:-1], bounds[1:])]


def gauge_timings(sizes: list[int], seed: int) -> list[dict]:
    """LM on synthetic graphs, the gauge as a hard constraint and as the isotropic prior (module docstring)."""
    import gtsam
    from scipy.spatial.transform import Rotation

    from cleanbot_slam.pose_graph import GAUGE_SIGMA, between_factor
    from cleanbot_slam.pose_graph import Edge as GraphEdge

    def pose(t, rotvec):
        matrix = np.eye(4)
        matrix[:3, :3] = Rotation.from_rotvec(rotvec).as_matrix()
        matrix[:3, 3] = t
        return matrix

    rows = []
    for n in sizes:
        # The graphs of test_pose_graph._random_loop_graph, in the same order of random draws.
        rng = np.random.default_rng(seed)
        angles = np.linspace(0, 4 * np.pi, n)
        truth = [pose((3 * np.cos(a), 3 * np.sin(a), 0.01 * k), (0, 0, a + np.pi / 2)) for k, a in enumerate(angles)]
        information = np.diag([1 / 0.01**2] * 3 + [1 / 0.005**2] * 3)

        def noisy(j, k, truth=truth, rng=rng):
            return np.linalg.inv(truth[j]) @ truth[k] @ pose(rng.normal(0, 0.01, 3), rng.normal(0, 0.005, 3))

        values, edges, estimate = gtsam.Values(), [], truth[0]
        values.insert(0, gtsam.Pose3(truth[0]))
        for k in range(1, n):
            estimate = estimate @ noisy(k - 1, k)
            values.insert(k, gtsam.Pose3(estimate))
            edges += [GraphEdge(j, k, noisy(j, k), information) for j in range(max(0, k - 8), k)]
            for j in (int(j) for j in rng.choice(k, size=min(k, 3), replace=False)):
                if j < k - 8:
                    edges.append(GraphEdge(j, k, noisy(j, k), information))
        row = {"poses": n, "edges": len(edges)}
        for label, model in (("constrained_s", gtsam.noiseModel.Constrained.All(6)),
                             ("isotropic_s", gtsam.noiseModel.Isotropic.Sigma(6, GAUGE_SIGMA))):
            graph = gtsam.NonlinearFactorGraph()
            graph.add(gtsam.PriorFactorPose3(0, gtsam.Pose3(truth[0]), model))
            for edge in edges:
                graph.add(between_factor(edge, "huber", 1.0))
            began = time.perf_counter()
            optimiser = gtsam.LevenbergMarquardtOptimizer(graph, values, gtsam.LevenbergMarquardtParams())
            result = optimiser.optimize()
            row[label] = time.perf_counter() - began
            row[label.replace("_s", "_error")] = graph.error(result)
            print(f"gauge {label[:-2]}: {n} poses, {row[label]:.2f} s", file=sys.stderr)
        rows.append(row)
    return rows


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--lengths", type=int, nargs="*", default=[1000, 3000],
                        help="frames of the simulator drive (none: the gauge timing only)")
    parser.add_argument("--seed", type=int, default=0, help="simulator (recording) and frontend seed")
    parser.add_argument("--width", type=int, default=640)
    parser.add_argument("--height", type=int, default=480)
    parser.add_argument("--bins", type=int, default=10, help="frame-index bins of the per-frame frontend cost")
    parser.add_argument("--gauges", type=int, nargs="*", default=[], help="synthetic graph sizes for the gauge timing")
    parser.add_argument("--no-real", action="store_true", help="skip the 100 real fr1/xyz frames")
    parser.add_argument(
        "--data",
        default=os.environ.get("CLEANBOT_DATA", str(ROOT / ".." / "shared" / "data")),
    )
    args = parser.parse_args()
    rows = []
    real = Path(args.data) / "tum" / "rgbd_dataset_freiburg1_xyz_first100"
    if args.lengths:
        folder = record_sequence(max(args.lengths), args.width, args.height, args.seed)
        sim_camera = ["--cameras-file", str(folder / "camera.yaml"), "--camera", SIM_CAMERA]
    if args.lengths and not args.no_real and real.is_dir():
        rows.append({"sequence": "fr1/xyz (real)", **evaluate(real, None, args.seed, OUT / "eval_real100", [])})
    for length in sorted(args.lengths):
        rows.append({"sequence": f"sim apartment {args.width}x{args.height}",
                     **evaluate(folder, length, args.seed, OUT / f"eval_sim{length}", sim_camera)})
    for row in rows:
        row["frame_cost_bins"] = frame_cost_bins(np.asarray(row["frame_ms"]), np.asarray(row["frame_edges"]), args.bins)
    gauges = gauge_timings(args.gauges, args.seed) if args.gauges else []

    if rows:
        print(f"{'sequence':>26} {'vertices':>8} {'edges':>6} {'backend s':>9} {'LM it':>5} {'s/it':>6} "
              f"{'frontend ms/frame':>17} {'wall s':>7} {'peak MB before LM':>17} {'peak MB':>7} {'ATE (m)':>8}")
        for row in rows:
            per_iteration = row["backend_s"] / max(row["backend_iterations"], 1)
            print(f"{row['sequence']:>26} {row['frames']:>8} {row['edges']:>6} {row['backend_s']:>9.2f} "
                  f"{row['backend_iterations']:>5} {per_iteration:>6.2f} {np.mean(row['frame_ms']):>17.1f} "
                  f"{row['wall_s']:>7.0f} {row['frontend_peak_rss_mb']:>17.0f} {row['peak_rss_mb']:>7.0f} "
                  f"{row['ate_rmse_m']:>8.4f}")
        longest = max(rows, key=lambda r: r["frames"])
        print(f"\nfrontend ms per frame against the frame index ({longest['sequence']}, {longest['frames']} frames):")
        print(f"{'frames':>11} {'mean ms':>8} {'median ms':>9} {'p90 ms':>7} {'edges/frame':>11} {'max edges':>9}")
        for b in longest["frame_cost_bins"]:
            print(f"{b['first']:>5}-{b['last']:<5} {b['mean_ms']:>8.1f} {b['median_ms']:>9.1f} {b['p90_ms']:>7.1f} "
                  f"{b['edges_per_frame']:>11.2f} {b['max_edges']:>9}")
    if gauges:
        print(f"\n{'poses':>6} {'edges':>6} {'LM s, Constrained.All':>21} {'LM s, isotropic':>15}")
        for g in gauges:
            print(f"{g['poses']:>6} {g['edges']:>6} {g['constrained_s']:>21.2f} {g['isotropic_s']:>15.2f}")
    info = machine()
    print(f"machine: {info['cpu']}, {info['cores']} cores; seed {args.seed}; children's peak "
          f"{resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024:.0f} MB")
    for row in rows:
        del row["frame_ms"], row["frame_edges"]   # the bins carry them; the per-frame files stay in eval_*
    result = {"rows": rows, "gauges": gauges, "machine": info, "seed": args.seed, "camera": [args.width, args.height],
              "versions": versions("opencv-python-headless", "gtsam", "numpy", "pybullet")}
    print(f"wrote {write_result('slam_scaling' if rows else 'slam_scaling_gauges', result)}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
