"""Running SLAM over a whole TUM folder without ROS, as the thesis evaluates it: every frame through the
frontend, one optimisation at the end, the trajectory of the camera's optical frame.

Frames are streamed: a thread decodes the PNGs a few frames ahead (decode_ahead) while the frontend works, so at
most DECODE_AHEAD + 2 decoded frames (2.8 MB each at 640x480) are in memory whatever the sequence's length, and the
frontend's time is that of its own calls only (decoding, about 17 ms a frame, is not timed).
"""
from __future__ import annotations

import queue
import resource
import threading
import time
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from tqdm import tqdm

from cleanbot_slam.frontend import FrontendConfig, PinholeIntrinsics, RgbdFrontend
from cleanbot_slam.pose_graph import KIND_IDENTITY, PoseGraph
from cleanbot_tools.tum import TUM_DEPTH_SCALE, RgbdFrame, load_depth, load_rgb, read_tum_folder

DECODE_AHEAD = 4   # decoded frames waiting for the frontend at most


def decode_ahead(frames: Sequence[RgbdFrame], depth_scale: float = TUM_DEPTH_SCALE,
                 ahead: int = DECODE_AHEAD) -> Iterator[tuple[float, np.ndarray, np.ndarray]]:
    """(depth stamp, rgb, depth in metres) of each frame, decoded by a background thread at most `ahead` frames
    before the consumer (cv2 releases the GIL while it decodes). A decoding error is raised to the consumer at that
    frame; closing the iterator early stops the thread."""
    ready: queue.Queue = queue.Queue(maxsize=max(1, ahead))
    stop = threading.Event()
    done = object()

    def put(item) -> bool:
        while not stop.is_set():
            try:
                ready.put(item, timeout=0.1)
                return True
            except queue.Full:
                continue
        return False

    def decode() -> None:
        try:
            for frame in frames:
                if not put((frame.depth_stamp_s, load_rgb(frame.rgb_path), load_depth(frame.depth_path, depth_scale))):
                    return
        except Exception as exc:   # handed to the consumer, which raises it where that frame was due
            put(exc)
            return
        put(done)

    thread = threading.Thread(target=decode, name="decode-ahead", daemon=True)
    thread.start()
    try:
        while True:
            item = ready.get()
            if item is done:
                return
            if isinstance(item, Exception):
                raise item
            yield item
    finally:
        stop.set()
        thread.join()


@dataclass(frozen=True)
class BuiltGraph:
    graph: PoseGraph
    frontend_s: float                 # the frontend's own calls, summed
    identity_edges: int
    frame_seconds: np.ndarray = field(default_factory=lambda: np.empty(0))   # frontend time of frame k
    decode_wait_s: float = 0.0        # time the frontend waited for a decoded frame (0 when decoding keeps ahead)
    frame_edges: np.ndarray = field(default_factory=lambda: np.empty(0, int))   # edges frame k added


def build_pose_graph(folder: str | Path, intrinsics: PinholeIntrinsics, config: FrontendConfig = FrontendConfig(),
                     max_frames: int | None = None, progress: bool = False,
                     depth_scale: float = TUM_DEPTH_SCALE) -> BuiltGraph:
    """Every frame of a TUM folder through the frontend, collected into one pose graph (not optimised)."""
    frames = read_tum_folder(folder)[:max_frames]
    # Each vertex takes the depth image's stamp: the 3D points, and so the estimated motion, are the depth
    # camera's, and in fr1 depth and colour are up to 15 ms apart (on the 100 real frames, ATE 0.0238 m with
    # colour stamps, 0.0199 m with depth stamps).
    frontend = RgbdFrontend(intrinsics, config)
    graph = PoseGraph()
    identity = 0
    seconds = np.zeros(len(frames))
    frame_edges = np.zeros(len(frames), int)
    waited = 0.0
    decoded = decode_ahead(frames, depth_scale)
    try:
        for k in tqdm(range(len(frames)), desc="frames", disable=not progress):
            asked = time.perf_counter()
            stamp, rgb, depth = next(decoded)
            begin = time.perf_counter()
            result = frontend.add_frame(stamp, rgb, depth)
            seconds[k] = time.perf_counter() - begin
            frame_edges[k] = len(result.edges)
            waited += begin - asked
            del rgb, depth   # the frontend keeps only the features: nothing holds the images past this frame
            graph.add_vertex(result.index, result.stamp_s, result.initial_pose)
            for edge in result.edges:
                graph.add_edge(edge)
                identity += edge.kind == KIND_IDENTITY
    finally:
        decoded.close()
        frontend.close()
    return BuiltGraph(graph, float(seconds.sum()), identity, seconds, waited, frame_edges)


@dataclass(frozen=True)
class OfflineResult:
    stamps: np.ndarray
    poses: np.ndarray
    frontend_s: float
    backend_s: float
    frames: int
    edges: int
    identity_edges: int
    frame_seconds: np.ndarray = field(default_factory=lambda: np.empty(0))
    backend_iterations: int = 0
    decode_wait_s: float = 0.0
    frontend_peak_rss_mb: float = 0.0   # the process's peak memory before the optimisation (frames, features)
    frame_edges: np.ndarray = field(default_factory=lambda: np.empty(0, int))


def peak_rss_mb() -> float:
    """The process's peak resident memory so far (Linux reports ru_maxrss in KiB)."""
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def run_tum_folder(folder: str | Path, intrinsics: PinholeIntrinsics, config: FrontendConfig = FrontendConfig(),
                   robust_kernel: str = "huber", kernel_parameter: float = 1.0, max_frames: int | None = None,
                   progress: bool = False, depth_scale: float = TUM_DEPTH_SCALE) -> OfflineResult:
    built = build_pose_graph(folder, intrinsics, config, max_frames, progress, depth_scale)
    frontend_peak = peak_rss_mb()
    graph = built.graph
    optimised = graph.optimise(robust_kernel, kernel_parameter)
    vertices = sorted(optimised.poses)
    return OfflineResult(
        np.array([graph.stamps[v] for v in vertices]),
        np.array([optimised.poses[v] for v in vertices]),
        built.frontend_s,
        optimised.seconds,
        len(vertices),
        len(graph.edges),
        built.identity_edges,
        built.frame_seconds,
        optimised.iterations,
        built.decode_wait_s,
        frontend_peak,
        built.frame_edges,
    )
