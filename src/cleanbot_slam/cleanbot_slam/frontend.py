"""The RGB-D frontend (thesis Sec. 3.1.1): features with depth, matching against candidate frames, RANSAC
transforms, and the pose-graph vertices and edges that result (no ROS here; the rgbd_frontend node wraps it)."""
from __future__ import annotations

import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field

import numpy as np

from cleanbot_models.odometry_motion_model import OdometryMotionModel
from cleanbot_models.pinhole import PinholeIntrinsics
from cleanbot_slam.candidates import CandidatePolicy, select_candidates
from cleanbot_slam.features import ORB_PYRAMID_LEVELS, Features, Matcher, extract, make_detector
from cleanbot_slam.odometry_edges import odometry_edge
from cleanbot_slam.pose_graph import KIND_IDENTITY, KIND_VISUAL, Edge
from cleanbot_slam.rigid import (
    estimate_rigid_transform,
    information_in_local_frame,
    point_covariances,
    squared_mahalanobis,
)

# The random streams of one run, each derived from (seed, what it is for, frame indices) by numpy's SeedSequence:
# a frame's candidates, a pair's RANSAC samples and a frame's matcher index depend on the seed and the frames
# alone, never on how many workers ran or in which order they finished (issue 13 item 9).
STREAM_CANDIDATES, STREAM_RANSAC, STREAM_INDEX = 0, 1, 2


def random_stream(seed: int, *key: int) -> np.random.Generator:
    """The generator of one random choice of a run: `key` names it, e.g. (STREAM_RANSAC, new frame, old frame)."""
    return np.random.default_rng(np.random.SeedSequence(seed, spawn_key=key))


def index_seed(seed: int, frame_index: int) -> int:
    """Seed (31 bits, as OpenCV takes it) of the matcher index of one frame."""
    return int(np.random.SeedSequence(seed, spawn_key=(STREAM_INDEX, frame_index)).generate_state(1)[0] >> 1)


@dataclass(frozen=True)
class FrontendConfig:
    feature_type: str = "orb"
    max_features: int = 1000
    orb_pyramid_levels: int = ORB_PYRAMID_LEVELS
    ratio: float = 0.8
    min_depth_m: float = 0.3
    max_depth_m: float = 5.0
    ransac_iterations: int = 200
    min_inliers: int = 15
    pixel_sigma: float = 0.5    # keypoint position noise; 0.5 px: ATE 0.0176 m on the 100 real frames, 1 px: 0.0202 m
    candidates: CandidatePolicy = CandidatePolicy()
    # With neither a match nor odometry the new frame is tied to its predecessor by an identity edge this weak.
    identity_information: float = 1e-6
    workers: int = 2                 # matching threads; the result is the same for any number (issue 13 item 9)
    seed: int = 0
    use_visual: bool = True          # False: odometry edges only (the "odometry only" row of Table 3.5)
    odometry: OdometryMotionModel = OdometryMotionModel()
    # Keyframes (0 = every frame is one): a frame becomes a keyframe when it is this far from the last one;
    # only keyframes are geodesic and random loop-closure candidates.
    keyframe_translation_m: float = 0.0
    keyframe_rotation_rad: float = 0.0
    # With odometry at both frames, a visual edge whose motion disagrees with the odometry's by more than this
    # Mahalanobis distance (squared, under the odometry covariance) is a false match and dropped (0: no gate).
    # 22.5 is the chi-square(6) 0.999 quantile.
    odometry_gate_chi2: float = 22.5


@dataclass(frozen=True)
class OdometrySample:
    """Wheel odometry at a frame's time: base_link in odom, and the camera's optical frame in base_link."""
    base_pose: np.ndarray
    base_from_camera: np.ndarray

    @property
    def camera_pose(self) -> np.ndarray:
        return self.base_pose @ self.base_from_camera


@dataclass
class FrameData:
    index: int
    stamp_s: float
    features: Features          # only keypoints with a valid depth
    points: np.ndarray          # (N, 3) in the optical frame
    covariances: np.ndarray     # (N, 3, 3)


@dataclass
class FrameResult:
    index: int
    stamp_s: float
    initial_pose: np.ndarray
    edges: list[Edge]
    keypoints: int
    is_keyframe: bool = True
    odometry: OdometrySample | None = None
    seconds: dict = field(default_factory=dict)


class RgbdFrontend:
    def __init__(self, intrinsics: PinholeIntrinsics, config: FrontendConfig = FrontendConfig()):
        self.k, self.config = intrinsics, config
        self._detector = make_detector(config.feature_type, config.max_features, config.orb_pyramid_levels)
        self._binary = config.feature_type in ("orb", "akaze")
        self._matcher = Matcher(self._binary, config.ratio)
        self._pool = ThreadPoolExecutor(max_workers=max(1, config.workers))
        self.frames: list[FrameData] = []
        self.poses: list[np.ndarray] = []
        self.neighbours: dict[int, set[int]] = {}
        self.keyframes: set[int] = set()
        self._last_odometry: tuple[int, OdometrySample] | None = None
        self._odometry_at: dict[int, OdometrySample] = {}
        self.gated_edges = 0

    def close(self) -> None:
        self._pool.shutdown()

    def set_intrinsics(self, intrinsics: PinholeIntrinsics) -> None:
        """New camera intrinsics for the frames from now on (a corrected camera_info); the earlier frames keep the
        3D points they were back-projected with."""
        self.k = intrinsics

    def points_from_depth(self, features: Features, depth: np.ndarray) -> tuple[Features, np.ndarray]:
        """Keep keypoints whose pixel has a valid depth in range; back-project them (Sec. 3.1.1.1)."""
        if depth.ndim != 2:
            raise ValueError(f"depth must be a 2D image, got shape {depth.shape}")
        uv = features.keypoints_uv
        if len(uv) == 0:
            return features, np.empty((0, 3))
        cols = np.clip(np.rint(uv[:, 0]).astype(int), 0, depth.shape[1] - 1)
        rows = np.clip(np.rint(uv[:, 1]).astype(int), 0, depth.shape[0] - 1)
        z = depth[rows, cols].astype(float)
        valid = np.isfinite(z) & (z >= self.config.min_depth_m) & (z <= self.config.max_depth_m)
        uv, z = uv[valid], z[valid]
        points = np.stack([(uv[:, 0] - self.k.cx) * z / self.k.fx, (uv[:, 1] - self.k.cy) * z / self.k.fy, z], axis=1)
        return Features(uv, features.descriptors[valid], features.binary), points

    def add_frame(self, stamp_s: float, rgb: np.ndarray, depth: np.ndarray,
                  odometry: OdometrySample | None = None) -> FrameResult:
        """One RGB-D frame (and the odometry at its time, if the robot has any) -> its vertex and edges.
        ValueError (and nothing changed) for images of different sizes."""
        if rgb.shape[:2] != depth.shape[:2]:
            raise ValueError(f"colour {rgb.shape[1]}x{rgb.shape[0]} and depth {depth.shape[1]}x{depth.shape[0]} "
                             "images differ in size")
        begin = time.perf_counter()
        if self.config.use_visual:
            features, points = self.points_from_depth(extract(self._detector, rgb, self._binary), depth)
        else:
            features, points = Features(np.empty((0, 2)), np.empty((0, 0)), self._binary), np.empty((0, 3))
        frame = FrameData(len(self.frames), float(stamp_s), features, points,
                          point_covariances(points, self.k.fx, self.config.pixel_sigma))
        extracted = time.perf_counter()
        edges = self._visual_edges(frame) if self.config.use_visual and len(points) else []
        matched = time.perf_counter()
        if odometry is not None and self.config.odometry_gate_chi2 > 0:
            edges = [e for e in edges if self._agrees_with_odometry(e, odometry)]
        if odometry is not None and self._last_odometry is not None:
            previous, sample = self._last_odometry
            edges.append(odometry_edge(previous, frame.index, sample.base_pose, odometry.base_pose,
                                       odometry.base_from_camera, self.config.odometry))
        pose = self._initial_pose(frame.index, edges, odometry)
        if frame.index > 0 and not edges:
            information = np.eye(6) * self.config.identity_information
            edges.append(Edge(frame.index - 1, frame.index, np.eye(4), information, KIND_IDENTITY, 0))
        self.frames.append(frame)
        self.poses.append(pose)
        if odometry is not None:
            self._last_odometry = (frame.index, odometry)
            self._odometry_at[frame.index] = odometry
        keyframe = self._is_keyframe(frame.index, pose)
        if keyframe:
            self.keyframes.add(frame.index)
        self.neighbours[frame.index] = {e.from_id for e in edges}
        for e in edges:
            self.neighbours.setdefault(e.from_id, set()).add(frame.index)
        return FrameResult(frame.index, frame.stamp_s, pose, edges, len(points), keyframe, odometry,
                           {"extract": extracted - begin, "match": matched - extracted})

    def _agrees_with_odometry(self, edge: Edge, odometry: OdometrySample) -> bool:
        """Odometry gate for a visual edge (robot SLAM, Sec. 3.2.4): repetitive patterns match wrongly with many
        inliers, and one such edge pulls the whole graph; the odometry between the two frames says where the camera
        can have gone."""
        old = self._odometry_at.get(edge.from_id)
        if old is None:
            return True
        predicted = odometry_edge(edge.from_id, edge.to_id, old.base_pose, odometry.base_pose,
                                  odometry.base_from_camera, self.config.odometry)
        if (
            squared_mahalanobis(predicted.relative, edge.relative, predicted.information)
            <= self.config.odometry_gate_chi2
        ):
            return True
        self.gated_edges += 1
        return False

    def _visual_edges(self, frame: FrameData) -> list[Edge]:
        keyframes = self.keyframes if self._keyframes_enabled else None
        seed = self.config.seed
        candidates = select_candidates(frame.index, self.neighbours, self.config.candidates,
                                       random_stream(seed, STREAM_CANDIDATES, frame.index), keyframes)
        return [e for e in self._pool.map(lambda c: self._match(frame, self.frames[c]), candidates) if e is not None]

    def _initial_pose(self, index: int, edges: list[Edge], odometry: OdometrySample | None) -> np.ndarray:
        """Through the visual edge to the most recent matched frame, else through odometry, else the previous
        pose. The first frame of a robot with odometry starts at its odometry pose, so map and odom coincide at
        the start (REP-105); without odometry the map is the first camera frame."""
        if index == 0:
            return odometry.camera_pose.copy() if odometry is not None else np.eye(4)
        visual = [e for e in edges if e.kind == KIND_VISUAL]
        if not visual:
            visual = [e for e in edges if e.kind != KIND_IDENTITY]
        if visual:
            best = max(visual, key=lambda e: e.from_id)
            return self.poses[best.from_id] @ best.relative
        return self.poses[-1].copy()

    @property
    def _keyframes_enabled(self) -> bool:
        return self.config.keyframe_translation_m > 0 or self.config.keyframe_rotation_rad > 0

    def _is_keyframe(self, index: int, pose: np.ndarray) -> bool:
        if not self._keyframes_enabled or not self.keyframes:
            return True
        last = self.poses[max(self.keyframes)]
        relative = np.linalg.inv(last) @ pose
        angle = float(np.arccos(np.clip((np.trace(relative[:3, :3]) - 1.0) / 2.0, -1.0, 1.0)))
        return (
            self.config.keyframe_translation_m > 0
            and np.linalg.norm(relative[:3, 3]) >= self.config.keyframe_translation_m
        ) or (self.config.keyframe_rotation_rad > 0 and angle >= self.config.keyframe_rotation_rad)

    def _match(self, new: FrameData, old: FrameData) -> Edge | None:
        """One candidate pair, on a worker thread: everything random in it comes from the pair's own streams."""
        seed = self.config.seed
        pairs = self._matcher.match(new.features, old.features, index_seed(seed, old.index))
        if len(pairs) < self.config.min_inliers:
            return None
        estimate = estimate_rigid_transform(new.points[pairs[:, 0]], old.points[pairs[:, 1]],
                                            new.covariances[pairs[:, 0]], old.covariances[pairs[:, 1]],
                                            random_stream(seed, STREAM_RANSAC, new.index, old.index),
                                            self.config.ransac_iterations,
                                            self.config.min_inliers)
        if estimate is None:
            return None
        information = information_in_local_frame(estimate.transform, estimate.information)
        return Edge(old.index, new.index, estimate.transform, information, KIND_VISUAL, len(estimate.inliers))

