"""Procedural surface textures, so the simulated RGB camera sees real visual features (or, on purpose, few).

  posters  rectangles and discs of many colours: rich in corners (the feature-rich apartment)
  noise    smooth multi-scale noise: texture without sharp corners
  stripes  one repeated vertical stripe pattern: features that all look alike (ambiguous matches)
  tiles    floor tiles with grout lines: repetitive
  plain    one colour: no features at all
"""
from __future__ import annotations

import hashlib
import tempfile
from pathlib import Path

import cv2
import numpy as np

from cleanbot_models.scenario import TEXTURE_KINDS

KINDS = TEXTURE_KINDS   # the names a scenario may use; each has a generator below
SIZE = 256


def texture_image(kind: str, seed: int, color=(200, 200, 200)) -> np.ndarray:
    """An RGB uint8 image (SIZE x SIZE) of the given kind; the same seed always gives the same image."""
    if kind not in KINDS:
        raise ValueError(f"unknown texture '{kind}' (known: {', '.join(KINDS)})")
    rng = np.random.default_rng(seed)
    base = np.array(color, dtype=np.float32)
    if kind == "plain":
        return np.broadcast_to(base, (SIZE, SIZE, 3)).astype(np.uint8)
    if kind == "stripes":
        column = np.where((np.arange(SIZE) // 16) % 2 == 0, 1.0, 0.55)
        return (np.tile(column[None, :, None], (SIZE, 1, 1)) * base).astype(np.uint8)
    if kind == "tiles":
        image = np.tile(base, (SIZE, SIZE, 1))
        grout = (np.arange(SIZE) % 64) < 3
        image[grout, :] *= 0.5
        image[:, grout] *= 0.5
        return image.astype(np.uint8)
    image = np.zeros((SIZE, SIZE, 3), dtype=np.float32)
    # Posters are flat shapes on a flat ground: their corners are the features, and flat colour keeps the
    # recorded bags compressible.
    for scale in (() if kind in ("posters", "sparse") else (4, 16, 64)):
        layer = rng.uniform(-1, 1, (scale, scale, 3)).astype(np.float32)
        image += cv2.resize(layer, (SIZE, SIZE), interpolation=cv2.INTER_CUBIC) * (48.0 / np.sqrt(scale / 4))
    image += base
    if kind in ("posters", "sparse"):
        # "sparse": a few marks on a plain wall, the few salient features of the thesis's industrial hall.
        for _ in range(18 if kind == "posters" else 10):
            x0, y0 = rng.integers(0, SIZE - 24, 2)
            w, h = rng.integers(12, 72, 2)
            cv2.rectangle(image, (int(x0), int(y0)), (int(x0 + w), int(y0 + h)), rng.uniform(0, 255, 3).tolist(), -1)
        for _ in range(10 if kind == "posters" else 4):
            centre = tuple(int(v) for v in rng.integers(0, SIZE, 2))
            cv2.circle(image, centre, int(rng.integers(4, 20)), rng.uniform(0, 255, 3).tolist(), -1)
    return np.clip(image, 0, 255).astype(np.uint8)


def texture_folder() -> Path:
    """Where textures are written for pybullet, which loads them only from files."""
    folder = Path(tempfile.gettempdir()) / "cleanbot-textures"
    folder.mkdir(parents=True, exist_ok=True)
    return folder


def texture_file(kind: str, seed: int, color=(200, 200, 200)) -> Path:
    """The texture as a PNG in the texture folder. Named by the image's content, so a file left by an older
    version of a texture kind is never taken for the current one."""
    image = texture_image(kind, seed, color)
    key = hashlib.sha1(image.tobytes()).hexdigest()[:16]
    path = texture_folder() / f"{kind}-{key}.png"
    if not path.exists():
        tmp = path.with_suffix(f".{np.random.default_rng().integers(1 << 30)}.png")
        cv2.imwrite(str(tmp), cv2.cvtColor(image, cv2.COLOR_RGB2BGR))
        tmp.replace(path)  # atomic: parallel simulators never read half a file
    return path
