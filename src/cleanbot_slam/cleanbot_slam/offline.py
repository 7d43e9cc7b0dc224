"""Running SLAM over a whole TUM folder without ROS, as the thesis evaluates it: every frame through the
frontend, one optimisation at the end, the trajectory of the camera's optical frame."""
from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from tqdm import tqdm

from cleanbot_slam.frontend import FrontendConfig, PinholeIntrinsics, RgbdFrontend
from cleanbot_slam.pose_graph import KIND_IDENTITY, PoseGraph
from cleanbot_tools.tum import load_depth, load_rgb, read_tum_folder


@dataclass(frozen=True)
class BuiltGraph:
    graph: PoseGraph
    frontend_s: float
    identity_edges: int


def build_pose_graph(folder: str | Path, intrinsics: PinholeIntrinsics, config: FrontendConfig = FrontendConfig(),
                     max_frames: int | None = None, progress: bool = False) -> BuiltGraph:
    """Every frame of a TUM folder through the frontend, collected into one pose graph (not optimised)."""
    frames = read_tum_folder(folder)[:max_frames]
    # Each vertex takes the depth image's stamp: the 3D points, and so the estimated motion, are the depth
    # camera's, and in fr1 depth and colour are up to 15 ms apart (on the 100 real frames, ATE 0.0238 m with
    # colour stamps, 0.0199 m with depth stamps). Decoding the PNGs is not timed.
    images = [(f.depth_stamp_s, load_rgb(f.rgb_path), load_depth(f.depth_path)) for f in frames]
    frontend = RgbdFrontend(intrinsics, config)
    graph = PoseGraph()
    identity = 0
    begin = time.perf_counter()
    for stamp, rgb, depth in tqdm(images, desc="frames", disable=not progress):
        result = frontend.add_frame(stamp, rgb, depth)
        graph.add_vertex(result.index, result.stamp_s, result.initial_pose)
        for edge in result.edges:
            graph.add_edge(edge)
            identity += edge.kind == KIND_IDENTITY
    elapsed = time.perf_counter() - begin
    frontend.close()
    return BuiltGraph(graph, elapsed, identity)


@dataclass(frozen=True)
class OfflineResult:
    stamps: np.ndarray
    poses: np.ndarray
    frontend_s: float
    backend_s: float
    frames: int
    edges: int
    identity_edges: int


def run_tum_folder(folder: str | Path, intrinsics: PinholeIntrinsics, config: FrontendConfig = FrontendConfig(),
                   robust_kernel: str = "huber", kernel_parameter: float = 1.0, max_frames: int | None = None,
                   progress: bool = False) -> OfflineResult:
    built = build_pose_graph(folder, intrinsics, config, max_frames, progress)
    graph, frontend_s, identity = built.graph, built.frontend_s, built.identity_edges
    optimised = graph.optimise(robust_kernel, kernel_parameter)
    vertices = sorted(optimised.poses)
    return OfflineResult(
        np.array([graph.stamps[v] for v in vertices]),
        np.array([optimised.poses[v] for v in vertices]),
        frontend_s,
        optimised.seconds,
        len(vertices),
        len(graph.edges),
        identity,
    )
