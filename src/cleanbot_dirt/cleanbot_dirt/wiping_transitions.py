"""The learned effect of wiping (thesis Sec. 5.1.4): a counting matrix T of pixel-wise colour-class transitions.

t_ij counts the pixels of a wiped and re-observed cell that were of class i before the wipe and of class j after
it. Every entry starts at a small prior count, the belief that all transitions are equally likely; the estimate of
P(s'_a = j | s_a = i, a) is the row-normalised T (Eq. 5.8), its variance Eq. 5.9, and learning ends when every
entry's variance is below beta (Eq. 5.10; the thesis's beta = 0.01).

The matrices are saved atomically as .npz (counts, prior, class colours in Lab) so that the next table starts
from what this one taught.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from cleanbot_tools.files import atomic_write

# Sec. 5.2: learning stops when max Var(P-hat) < beta.
THESIS_BETA = 0.01
# The prior count of every t_ij: small against the hundreds of pixels one wiped cell adds.
DEFAULT_PRIOR_COUNT = 0.5


@dataclass(frozen=True)
class TransitionCounts:
    """T (K, K) of Sec. 5.1.4: counts[i, j] pixels seen to go from class i to class j, the prior included."""
    counts: np.ndarray
    prior_count: float = DEFAULT_PRIOR_COUNT

    @staticmethod
    def uniform(classes: int, prior_count: float = DEFAULT_PRIOR_COUNT) -> TransitionCounts:
        """No observation yet: every transition equally likely."""
        if classes < 1:
            raise ValueError(f"a transition matrix needs at least one colour class, got {classes}")
        if not prior_count > 0:
            raise ValueError(f"the prior count must be positive, got {prior_count}")
        return TransitionCounts(np.full((classes, classes), float(prior_count)), float(prior_count))

    @property
    def classes(self) -> int:
        return len(self.counts)

    def observed(self, before: np.ndarray, after: np.ndarray) -> TransitionCounts:
        """T with one count more per pixel pair: before[n] and after[n] are the classes (0..K-1) of one point of
        the table plane before and after the wipe. Refuses labels outside 0..K-1 and unpaired arrays (and then
        changes nothing)."""
        before, after = np.asarray(before).ravel(), np.asarray(after).ravel()
        if before.shape != after.shape:
            raise ValueError(f"{len(before)} pixels before the wipe but {len(after)} after: they must be paired")
        for name, labels in (("before", before), ("after", after)):
            if labels.size and (not np.issubdtype(labels.dtype, np.integer) or labels.min() < 0
                                or labels.max() >= self.classes):
                raise ValueError(f"class labels {name} the wipe must be integers in 0..{self.classes - 1}")
        counts = self.counts.copy()
        np.add.at(counts, (before, after), 1.0)
        return TransitionCounts(counts, self.prior_count)

    def estimate(self) -> np.ndarray:
        """P-hat[i, j] = t_ij / sum_j' t_ij' (Eq. 5.8): each row a distribution over the class after the wipe."""
        return self.counts / self.counts.sum(axis=1, keepdims=True)

    def variance(self) -> np.ndarray:
        """Var(P-hat[i, j]) = P-hat (1 - P-hat) / (sum_j' t_ij' - 1) (Eq. 5.9); infinite for a row of at most one
        count, whose estimate says nothing yet."""
        totals = self.counts.sum(axis=1, keepdims=True)
        p = self.estimate()
        with np.errstate(divide="ignore"):
            return np.where(totals > 1.0, p * (1.0 - p) / np.maximum(totals - 1.0, 1e-300), np.inf)

    def unconverged_classes(self, beta: float = THESIS_BETA) -> np.ndarray:
        """The classes i whose row still has an entry with variance >= beta: the ones to learn more about."""
        return np.flatnonzero(self.variance().max(axis=1) >= beta)

    def has_converged(self, beta: float = THESIS_BETA) -> bool:
        """max_ij Var(P-hat[i, j]) < beta (Eq. 5.10)."""
        return bool(self.variance().max() < beta)

    def observed_pixels(self) -> np.ndarray:
        """Pixels observed per class before the wipe, without the prior."""
        return self.counts.sum(axis=1) - self.classes * self.prior_count


def save_transitions(path: Path, transitions: TransitionCounts, class_colours_lab: np.ndarray | None = None) -> None:
    """Write T, its prior and (optionally) the classes' mean Lab colours atomically as .npz."""
    colours = np.zeros((0, 3)) if class_colours_lab is None else np.asarray(class_colours_lab, float)
    with atomic_write(Path(path), "wb") as handle:
        np.savez(handle, counts=transitions.counts, prior_count=transitions.prior_count, class_colours_lab=colours)


def load_transitions(path: Path) -> tuple[TransitionCounts, np.ndarray]:
    """T and the class colours (Lab; (0, 3) when none were saved) from save_transitions; ValueError with the path
    for a file that is not such a matrix."""
    try:
        with np.load(Path(path)) as data:
            counts, prior = np.asarray(data["counts"], float), float(data["prior_count"])
            colours = np.asarray(data["class_colours_lab"], float)
    except (OSError, KeyError, ValueError) as exc:
        raise ValueError(f"{path}: not a saved transition matrix ({exc})") from None
    if counts.ndim != 2 or counts.shape[0] != counts.shape[1] or not np.all(np.isfinite(counts)) \
            or np.any(counts <= 0) or not prior > 0:
        raise ValueError(f"{path}: the counts must be a square matrix of positive numbers, got shape {counts.shape}")
    return TransitionCounts(counts, prior), colours
