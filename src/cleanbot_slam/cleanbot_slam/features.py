"""Feature detection, description and matching (thesis Sec. 3.1.1.1): ORB (default), SIFT, AKAZE; FLANN with
Lowe's ratio test. SURF is patented and missing from every PyPI build of OpenCV, so it is not offered."""
from __future__ import annotations

import threading
from collections import OrderedDict
from dataclasses import dataclass

import cv2
import numpy as np

FEATURE_TYPES = ("orb", "sift", "akaze")


@dataclass(frozen=True, eq=False)   # compared (and hashed) by identity: the matcher keeps an index per frame
class Features:
    keypoints_uv: np.ndarray     # (N, 2) float32 pixel coordinates
    descriptors: np.ndarray      # (N, D) uint8 (binary) or float32
    binary: bool


# ORB pyramid levels. A keypoint found on level L sits on that level's pixel grid, 1.2^L pixels coarse, and the 3D
# point inherits the error: on the 100 real TUM frames (3 seeds) ATE 0.0159 m with 8 levels, 0.0141 m with 1
# (extraction 8 -> 4 ms). But one level gives up scale invariance, and on the simulator's smooth renderings it
# finds few matches (sample bag, 30 frames: 292 visual edges with 8 levels, 167 with 3, 39 with 1), so the
# default stays OpenCV's 8 and the TUM benchmark reports both.
ORB_PYRAMID_LEVELS = 8


def make_detector(kind: str = "orb", max_features: int = 1000, orb_pyramid_levels: int = ORB_PYRAMID_LEVELS):
    if kind == "orb":
        if orb_pyramid_levels < 1:
            raise ValueError(f"ORB needs at least one pyramid level, got {orb_pyramid_levels}")
        return cv2.ORB_create(nfeatures=max_features, nlevels=orb_pyramid_levels)
    if kind == "sift":
        return cv2.SIFT_create(nfeatures=max_features)
    if kind == "akaze":
        factory = getattr(cv2, "AKAZE_create", None) or getattr(getattr(cv2, "xfeatures2d", None), "AKAZE_create", None)
        if factory is None:
            raise ValueError("AKAZE is not in this OpenCV build (OpenCV 5 moved it to the contrib module)")
        return factory()
    raise ValueError(f"feature type must be one of {', '.join(FEATURE_TYPES)}, got '{kind}'")


# Smaller images give no features: ORB's pyramid fails with a cv2.error on an image 1 pixel high or wide, and an
# empty image fails every detector (issue 13: the node died on 0x0, 1x1 and 640x0 images).
MIN_IMAGE_SIDE_PX = 8


def _no_features(binary: bool) -> Features:
    width = 32 if binary else 128
    return Features(np.empty((0, 2), np.float32), np.empty((0, width), np.uint8 if binary else np.float32), binary)


def extract(detector, rgb: np.ndarray, binary: bool) -> Features:
    if rgb.ndim != 3 or rgb.shape[2] != 3:
        raise ValueError(f"colour image must be H x W x 3, got shape {rgb.shape}")
    if min(rgb.shape[:2]) < MIN_IMAGE_SIDE_PX:
        return _no_features(binary)
    gray = cv2.cvtColor(np.ascontiguousarray(rgb), cv2.COLOR_RGB2GRAY)
    keypoints, descriptors = detector.detectAndCompute(gray, None)
    if descriptors is None or not keypoints:
        return _no_features(binary)
    uv = np.array([k.pt for k in keypoints], dtype=np.float32)
    return Features(uv, descriptors, binary)


class Matcher:
    """FLANN: LSH for binary descriptors, KD-trees for float ones; Lowe's ratio test on the two nearest.
    A frame is matched against each of the next dozen frames (Sec. 3.1.1.4), so its index is built once, the
    first time it is a candidate, and kept for the most recently used frames (saves about a quarter of each
    match's time; the bound keeps a long run's memory flat).

    Building an index draws random numbers (LSH picks its hash bits, the KD-trees their split dimensions) from
    OpenCV's generator, which is per thread: which matching worker built a frame's index, and what that thread
    had built before, changed the matches (issue 13: two runs with the same seed 0.34 mm apart per pose with two
    workers). Each index is therefore built from its own seed (index_seed of match), reseeding the building
    thread's generator right before, so the matches are the same for any number of workers and any order."""

    INDEX_CACHE_FRAMES = 32

    def __init__(self, binary: bool, ratio: float = 0.8):
        if binary:
            self._index_params = dict(algorithm=6, table_number=6, key_size=12, multi_probe_level=1)   # LSH
        else:
            self._index_params = dict(algorithm=1, trees=4)                                            # KD-tree
        self.ratio = ratio
        self._indices: OrderedDict[Features, cv2.FlannBasedMatcher] = OrderedDict()
        self._lock = threading.Lock()
        self._build_lock = threading.Lock()

    def _index_of(self, train: Features, index_seed: int) -> cv2.FlannBasedMatcher:
        with self._lock:
            index = self._indices.get(train)
            if index is not None:
                self._indices.move_to_end(train)
                return index
        # Seeding and building under one lock: were OpenCV's generator ever shared between threads, no other
        # build could draw from it in between.
        with self._build_lock:
            cv2.setRNGSeed(int(index_seed) & 0x7FFFFFFF)
            index = cv2.FlannBasedMatcher(self._index_params, dict(checks=32))
            index.add([train.descriptors])
            index.train()
        with self._lock:
            self._indices[train] = index
            if len(self._indices) > self.INDEX_CACHE_FRAMES:
                self._indices.popitem(last=False)
        return index

    def match(self, query: Features, train: Features, index_seed: int = 0) -> np.ndarray:
        """(M, 2) index pairs (query, train) that pass the ratio test. index_seed: the seed of train's index (the
        same for every query matched against that frame, so a rebuilt index is the same index)."""
        if len(query.descriptors) < 2 or len(train.descriptors) < 2:
            return np.empty((0, 2), int)
        pairs = []
        for candidates in self._index_of(train, index_seed).knnMatch(query.descriptors, k=2):
            if len(candidates) == 2 and candidates[0].distance < self.ratio * candidates[1].distance:
                pairs.append((candidates[0].queryIdx, candidates[0].trainIdx))
        return np.array(pairs, dtype=int).reshape(-1, 2)
