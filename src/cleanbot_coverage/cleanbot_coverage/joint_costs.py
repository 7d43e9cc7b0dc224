"""Cost functions of the coverage planners (thesis Sec. 4.1.3 and 4.2).

    joint_displacement   Eq. 4.1: per-joint displacement between two configurations
    effort               Eq. 4.2: sum over the joints of the displacement
    task_time            Eq. 4.3: the slowest joint's displacement over its velocity limit
    rotation_distance    Eq. 4.5: Park's metric ||log(R1 R2^T)|| on SO(3)
    curvature_cost       Eq. 4.6: (1 - beta) ||x1 - x2|| + beta Phi(R1, R2)

All take batches: configurations as (..., 7) arrays and broadcast like numpy, so a (a, 1, 7) against a (1, b, 7)
array gives the (a, b) matrix of costs between two layers or clusters. effort and task_time are compiled
generalised ufuncs (numba.guvectorize) over the same Eq. 4.1: the layered graph of 100 IK samples per pose asks for
a million of them per plan, where numpy's ten passes over (a, b, 7) temporaries took most of a second.

Eq. 4.1 takes the short way round for every joint. That holds only for the PR2's continuous joints (forearm
roll, wrist roll): a bounded joint cannot pass through its limit, and the upper-arm roll spans 4.7 rad, so the
short way round can cross it. `continuous` says which joints wrap; the others move by the plain difference.
"""
from __future__ import annotations

import math

import numpy as np
from numba import guvectorize, njit

COST_FUNCTIONS = ("effort", "task_time")
# The thesis's weight between Euclidean distance and rotation in Eq. 4.6 (Sec. 4.4), favouring smooth curvature.
DEFAULT_BETA = 0.9


def joint_displacement(a: np.ndarray, b: np.ndarray, continuous: np.ndarray | None = None) -> np.ndarray:
    """Eq. 4.1: |b - a| per joint, the short way round (min{|d|, 2 pi - |d|}) where `continuous` (all joints
    when None)."""
    difference = np.abs(np.asarray(b, float) - np.asarray(a, float))
    wrapped = np.minimum(difference % (2 * np.pi), 2 * np.pi - difference % (2 * np.pi))
    if continuous is None:
        return wrapped
    return np.where(np.asarray(continuous, bool), wrapped, difference)


# No cache=True here: two test processes compiling these at once wrote a numba cache whose gufunc segfaulted when a
# later process loaded it (fresh clone, 2026-12-18); compiling them at import costs well under a second.
@njit
def _displacement(a: float, b: float, wraps: bool) -> float:
    """Eq. 4.1 for one joint, as joint_displacement."""
    difference = abs(b - a)
    if not wraps:
        return difference
    turned = difference % (2 * math.pi)
    return min(turned, 2 * math.pi - turned)


@guvectorize(["void(float64[:], float64[:], boolean[:], float64[:])"], "(n),(n),(n)->()")
def _effort(a, b, continuous, out):
    total = 0.0
    for joint in range(a.shape[0]):
        total += _displacement(a[joint], b[joint], continuous[joint])
    out[0] = total


@guvectorize(["void(float64[:], float64[:], float64[:], boolean[:], float64[:])"], "(n),(n),(n),(n)->()")
def _task_time(a, b, velocity, continuous, out):
    slowest = 0.0
    for joint in range(a.shape[0]):
        slowest = max(slowest, _displacement(a[joint], b[joint], continuous[joint]) / velocity[joint])
    out[0] = slowest


def _wrapping(continuous, joints: int) -> np.ndarray:
    return np.ones(joints, bool) if continuous is None else np.asarray(continuous, bool)


def effort(a: np.ndarray, b: np.ndarray, continuous: np.ndarray | None = None) -> np.ndarray:
    """Eq. 4.2: the manipulation effort of moving from a to b, sum_m Delta q_m (rad)."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    return _effort(a, b, _wrapping(continuous, a.shape[-1]))


def task_time(a: np.ndarray, b: np.ndarray, velocity_rad_s: np.ndarray,
              continuous: np.ndarray | None = None) -> np.ndarray:
    """Eq. 4.3: the time of moving from a to b with every joint at most at its velocity limit omega_m,
    max_m Delta q_m / omega_m (s); joints move together, so the slowest one sets the time."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    velocity = np.asarray(velocity_rad_s, float)
    if velocity.shape[-1:] != a.shape[-1:] or not (velocity > 0).all():
        raise ValueError(f"need one positive velocity limit per joint, got {velocity}")
    return _task_time(a, b, velocity, _wrapping(continuous, a.shape[-1]))


def joint_cost(name: str, a: np.ndarray, b: np.ndarray, velocity_rad_s: np.ndarray,
               continuous: np.ndarray | None = None) -> np.ndarray:
    """The cost function named `name` (COST_FUNCTIONS): 'effort' (Eq. 4.2) or 'task_time' (Eq. 4.3)."""
    if name == "effort":
        return effort(a, b, continuous)
    if name == "task_time":
        return task_time(a, b, velocity_rad_s, continuous)
    raise ValueError(f"unknown cost function '{name}' (known: {', '.join(COST_FUNCTIONS)})")


def rotation_distance(r1: np.ndarray, r2: np.ndarray) -> np.ndarray:
    """Eq. 4.5: Phi(R1, R2) = ||log(R1 R2^T)||, the angle of the rotation between them, in [0, pi]. Batched over
    leading axes of (..., 3, 3) arrays; the angle comes from the trace (cos = (tr - 1) / 2), clipped against
    rounding."""
    relative = np.asarray(r1, float) @ np.swapaxes(np.asarray(r2, float), -1, -2)
    cosine = (np.trace(relative, axis1=-2, axis2=-1) - 1.0) / 2.0
    return np.arccos(np.clip(cosine, -1.0, 1.0))


def curvature_cost(x1: np.ndarray, r1: np.ndarray, x2: np.ndarray, r2: np.ndarray,
                   beta: float = DEFAULT_BETA) -> np.ndarray:
    """Eq. 4.6: (1 - beta) ||x1 - x2|| + beta Phi(R1, R2) between two end-effector poses; beta in (0, 1) keeps
    it a metric (Sec. 4.2)."""
    if not 0.0 < beta < 1.0:
        raise ValueError(f"beta must lie in (0, 1) for Eq. 4.6 to be a metric, got {beta}")
    distance = np.linalg.norm(np.asarray(x1, float) - np.asarray(x2, float), axis=-1)
    return (1.0 - beta) * distance + beta * rotation_distance(r1, r2)
