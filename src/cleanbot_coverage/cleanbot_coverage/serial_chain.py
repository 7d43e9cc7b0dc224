"""Compiled kinematics of a serial chain of revolute joints, taken from a pinocchio model, for the IK inner loops.

pinocchio computes the same forward kinematics and frame Jacobian, but every call from Python costs several
microseconds of binding and numpy overhead around a sub-microsecond computation; the null-space sampling and the
dense legs of a coverage plan make hundreds of thousands of such calls (Sec. 4.1.3, 100 IK samples per patch).
Here the chain's fixed placements and joint axes are read once from the pinocchio model and the damped least
squares descent runs wholly in numba. SerialChain.check_against checks the result against pinocchio at
construction, so a model this module does not describe (a prismatic joint, a branch) is refused, not mis-solved.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pinocchio as pin
from numba import njit

# pinocchio's revolute joint models about a principal axis (RUB: unbounded, i.e. continuous).
_AXIS_OF_JOINT = {"JointModelRX": 0, "JointModelRY": 1, "JointModelRZ": 2,
                  "JointModelRUBX": 0, "JointModelRUBY": 1, "JointModelRUBZ": 2}


@dataclass(frozen=True)
class SerialChain:
    """placement_rotation/translation[i]: joint i's frame in its parent's at zero angle; axis[i]: its rotation axis
    in its own frame; tool_rotation/translation: the tool frame in the last joint's frame. Angles are plain
    radians per joint (a continuous joint's angle, not pinocchio's cos/sin pair)."""
    placement_rotation: np.ndarray   # (n, 3, 3)
    placement_translation: np.ndarray   # (n, 3)
    axis: np.ndarray                 # (n, 3)
    tool_rotation: np.ndarray        # (3, 3)
    tool_translation: np.ndarray     # (3,)

    @staticmethod
    def from_pinocchio(model: pin.Model, frame_id: int) -> SerialChain:
        """The chain from the universe to the frame; every joint of the model must lie on it, each revolute about a
        principal axis, in order."""
        frame = model.frames[frame_id]
        chain, joint = [], frame.parentJoint
        while joint > 0:
            chain.append(joint)
            joint = model.parents[joint]
        chain.reverse()
        if chain != list(range(1, model.njoints)):
            raise ValueError("the model is not a single serial chain ending at the tool frame")
        axes = []
        for j in chain:
            name = model.joints[j].shortname()
            if name not in _AXIS_OF_JOINT:
                raise ValueError(f"joint {model.names[j]} is a {name}; only revolute joints about x, y or z are "
                                 "supported")
            axes.append(np.eye(3)[_AXIS_OF_JOINT[name]])
        return SerialChain(np.array([model.jointPlacements[j].rotation for j in chain]),
                           np.array([model.jointPlacements[j].translation for j in chain]),
                           np.array(axes), frame.placement.rotation.copy(), frame.placement.translation.copy())

    def forward(self, q: np.ndarray) -> np.ndarray:
        """Tool poses (4x4, in the model's root frame) of joint rows q ((7,) or (N, 7))."""
        q = np.asarray(q, float)
        poses = np.empty((q.reshape(-1, len(self.axis)).shape[0], 4, 4))
        _forward_many(q.reshape(-1, len(self.axis)), self.placement_rotation, self.placement_translation, self.axis,
                      self.tool_rotation, self.tool_translation, poses)
        return poses[0] if q.ndim == 1 else poses

    def check_against(self, model: pin.Model, frame_id: int, configuration_of, rng: np.random.Generator) -> None:
        """Raise ValueError unless forward kinematics and the Jacobian agree with pinocchio at random angles;
        configuration_of maps joint angles to pinocchio's configuration vector."""
        data = model.createData()
        for q in rng.uniform(-math.pi, math.pi, (8, len(self.axis))):
            jacobian = pin.computeFrameJacobian(model, data, configuration_of(q), frame_id, pin.LOCAL_WORLD_ALIGNED)
            expected = data.oMf[frame_id].homogeneous
            rotation, translation, ours = np.empty((3, 3)), np.empty(3), np.empty((6, len(self.axis)))
            _forward_and_jacobian(q, self.placement_rotation, self.placement_translation, self.axis,
                                  self.tool_rotation, self.tool_translation, rotation, translation, ours)
            if not (np.allclose(rotation, expected[:3, :3], atol=1e-9) and np.allclose(translation, expected[:3, 3],
                                                                                    atol=1e-9)
                    and np.allclose(ours, jacobian, atol=1e-9)):
                raise ValueError("the compiled chain does not reproduce pinocchio's kinematics of this model")


@njit(cache=True)
def _wrapped(angle: float) -> float:
    """cleanbot_models.planar.wrap_angles for one angle inside the compiled kernels (numba cannot call it)."""
    return (angle + math.pi) % (2 * math.pi) - math.pi


@njit(cache=True)
def _rotate_about_axis(axis, angle, out):
    """Rodrigues: the rotation by angle about the unit axis."""
    c, s = math.cos(angle), math.sin(angle)
    x, y, z = axis[0], axis[1], axis[2]
    t = 1.0 - c
    out[0, 0], out[0, 1], out[0, 2] = c + x * x * t, x * y * t - z * s, x * z * t + y * s
    out[1, 0], out[1, 1], out[1, 2] = y * x * t + z * s, c + y * y * t, y * z * t - x * s
    out[2, 0], out[2, 1], out[2, 2] = z * x * t - y * s, z * y * t + x * s, c + z * z * t


@njit(cache=True)
def _joint_frames(q, placement_rotation, placement_translation, axis, frames):
    """Into frames (n, 4, 4): each joint's frame in the root frame at angles q, after its own rotation (its
    origin and its axis are the same before and after). The 3x3 products are written out: numba's @ on such
    small matrices goes through BLAS and allocates, which cost twenty times the arithmetic."""
    current = np.eye(4)
    scratch = np.empty((3, 3))
    turn = np.empty((3, 3))
    for i in range(q.shape[0]):
        for r in range(3):
            current[r, 3] += (current[r, 0] * placement_translation[i, 0] + current[r, 1] * placement_translation[i, 1]
                              + current[r, 2] * placement_translation[i, 2])
        _multiply_3x3(current[:3, :3], placement_rotation[i], scratch)
        _rotate_about_axis(axis[i], q[i], turn)
        _multiply_3x3(scratch, turn, current[:3, :3])
        frames[i] = current


@njit(cache=True)
def _forward_and_jacobian(q, placement_rotation, placement_translation, axis, tool_rotation, tool_translation,
                          rotation, translation, jacobian):
    """Tool rotation and translation of q, and (when jacobian has rows) the 6 x n frame Jacobian in pinocchio's
    LOCAL_WORLD_ALIGNED convention: linear velocity of the tool origin over angular velocity, world axes."""
    n = q.shape[0]
    frames = np.empty((n, 4, 4))
    _joint_frames(q, placement_rotation, placement_translation, axis, frames)
    last = frames[n - 1]
    for r in range(3):
        translation[r] = last[r, 3] + (last[r, 0] * tool_translation[0] + last[r, 1] * tool_translation[1]
                                       + last[r, 2] * tool_translation[2])
    _multiply_3x3(last[:3, :3], tool_rotation, rotation)
    if jacobian.shape[0] == 6:
        for i in range(n):
            frame = frames[i]
            wx = frame[0, 0] * axis[i, 0] + frame[0, 1] * axis[i, 1] + frame[0, 2] * axis[i, 2]
            wy = frame[1, 0] * axis[i, 0] + frame[1, 1] * axis[i, 1] + frame[1, 2] * axis[i, 2]
            wz = frame[2, 0] * axis[i, 0] + frame[2, 1] * axis[i, 1] + frame[2, 2] * axis[i, 2]
            rx, ry, rz = translation[0] - frame[0, 3], translation[1] - frame[1, 3], translation[2] - frame[2, 3]
            jacobian[0, i] = wy * rz - wz * ry
            jacobian[1, i] = wz * rx - wx * rz
            jacobian[2, i] = wx * ry - wy * rx
            jacobian[3, i], jacobian[4, i], jacobian[5, i] = wx, wy, wz


@njit(cache=True)
def _multiply_4x4(a, b, out):
    for r in range(4):
        for c in range(4):
            out[r, c] = a[r, 0] * b[0, c] + a[r, 1] * b[1, c] + a[r, 2] * b[2, c] + a[r, 3] * b[3, c]


@njit(cache=True)
def _multiply_3x3(a, b, out):
    for r in range(3):
        for c in range(3):
            out[r, c] = a[r, 0] * b[0, c] + a[r, 1] * b[1, c] + a[r, 2] * b[2, c]


@njit(cache=True)
def _forward_many(rows, placement_rotation, placement_translation, axis, tool_rotation, tool_translation, poses):
    rotation, translation = np.empty((3, 3)), np.empty(3)
    no_jacobian = np.empty((0, rows.shape[1]))
    for k in range(rows.shape[0]):
        _forward_and_jacobian(rows[k], placement_rotation, placement_translation, axis, tool_rotation,
                              tool_translation, rotation, translation, no_jacobian)
        poses[k, :3, :3] = rotation
        poses[k, :3, 3] = translation
        poses[k, 3, :3] = 0.0
        poses[k, 3, 3] = 1.0


@njit(cache=True)
def rotation_log(rotation, out):
    """The rotation vector (axis times angle) of a rotation matrix, as pinocchio.log3, also near a half turn."""
    cosine = min(1.0, max(-1.0, (rotation[0, 0] + rotation[1, 1] + rotation[2, 2] - 1.0) / 2.0))
    angle = math.acos(cosine)
    vx = (rotation[2, 1] - rotation[1, 2]) / 2.0
    vy = (rotation[0, 2] - rotation[2, 0]) / 2.0
    vz = (rotation[1, 0] - rotation[0, 1]) / 2.0   # sin(angle) times the axis
    if angle < 1e-6:
        out[0], out[1], out[2] = vx, vy, vz
        return
    if angle < math.pi - 1e-4:
        scale = angle / math.sin(angle)
        out[0], out[1], out[2] = scale * vx, scale * vy, scale * vz
        return
    # Near a half turn sin(angle) vanishes: the axis from the symmetric part, R + R^T = 2 cos I + 2 (1 - cos) a a^T,
    # its sign from the skew part.
    best = 0
    for i in range(1, 3):
        if rotation[i, i] > rotation[best, best]:
            best = i
    column = np.empty(3)
    for i in range(3):
        column[i] = (rotation[i, best] + rotation[best, i]) / 2.0
    column[best] -= cosine
    norm = math.sqrt(column[0] ** 2 + column[1] ** 2 + column[2] ** 2)
    for i in range(3):
        column[i] /= norm
    if column[0] * vx + column[1] * vy + column[2] * vz < 0.0:
        for i in range(3):
            column[i] = -column[i]
    out[0], out[1], out[2] = angle * column[0], angle * column[1], angle * column[2]


@njit(cache=True)
def damped_least_squares_step(jacobian, error, free_index, damping, max_step_rad, q, lower, upper, continuous):
    """One damped least squares update of q in place over the free joints: step = J^T (J J^T + damping I)^-1 e,
    scaled so no joint moves more than max_step_rad, then the continuous joints wrapped to [-pi, pi) and the
    others clamped to their limits."""
    free = free_index.shape[0]
    reduced = np.empty((6, free))
    for row in range(6):
        for k in range(free):
            reduced[row, k] = jacobian[row, free_index[k]]
    # J J^T + damping I is symmetric positive definite: Cholesky, then two triangular solves.
    cholesky = np.zeros((6, 6))
    for i in range(6):
        for j in range(i + 1):
            total = damping if i == j else 0.0
            for k in range(free):
                total += reduced[i, k] * reduced[j, k]
            for k in range(j):
                total -= cholesky[i, k] * cholesky[j, k]
            cholesky[i, j] = math.sqrt(total) if i == j else total / cholesky[j, j]
    solution = np.empty(6)
    for i in range(6):
        total = error[i]
        for k in range(i):
            total -= cholesky[i, k] * solution[k]
        solution[i] = total / cholesky[i, i]
    for i in range(5, -1, -1):
        total = solution[i]
        for k in range(i + 1, 6):
            total -= cholesky[k, i] * solution[k]
        solution[i] = total / cholesky[i, i]
    step = np.empty(free)
    largest = 0.0
    for k in range(free):
        total = 0.0
        for row in range(6):
            total += reduced[row, k] * solution[row]
        step[k] = total
        largest = max(largest, abs(total))
    scale = max_step_rad / largest if largest > max_step_rad else 1.0
    for k in range(free):
        joint = free_index[k]
        value = q[joint] + scale * step[k]
        if continuous[joint]:
            value = _wrapped(value)
        else:
            value = min(max(value, lower[joint]), upper[joint])
        q[joint] = value


@njit(cache=True)
def descend(target_rotation, target_translation, q, free_index, placement_rotation, placement_translation, axis,
            tool_rotation, tool_translation, lower, upper, continuous, damping, max_step_rad, position_tolerance_m,
            rotation_tolerance_rad, max_iterations):
    """Damped least squares from q (updated in place) towards the tool pose; True once within both tolerances.
    The error is the position difference and log(R_target R^T), both in the root frame."""
    n = q.shape[0]
    rotation, translation, relative = np.empty((3, 3)), np.empty(3), np.empty((3, 3))
    jacobian = np.empty((6, n))
    error, rotation_error = np.empty(6), np.empty(3)
    position_tolerance_sq, rotation_tolerance_sq = position_tolerance_m ** 2, rotation_tolerance_rad ** 2
    for _ in range(max_iterations):
        _forward_and_jacobian(q, placement_rotation, placement_translation, axis, tool_rotation, tool_translation,
                              rotation, translation, jacobian)
        for i in range(3):
            error[i] = target_translation[i] - translation[i]
        for r in range(3):   # target_rotation @ rotation.T
            for c in range(3):
                relative[r, c] = (target_rotation[r, 0] * rotation[c, 0] + target_rotation[r, 1] * rotation[c, 1]
                                  + target_rotation[r, 2] * rotation[c, 2])
        rotation_log(relative, rotation_error)
        for i in range(3):
            error[3 + i] = rotation_error[i]
        if (error[0] ** 2 + error[1] ** 2 + error[2] ** 2 < position_tolerance_sq
                and error[3] ** 2 + error[4] ** 2 + error[5] ** 2 < rotation_tolerance_sq):
            return True
        damped_least_squares_step(jacobian, error, free_index, damping, max_step_rad, q, lower, upper, continuous)
    return False


@njit(cache=True)
def self_motion_samples(target_rotation, target_translation, first, redundant, trace_step_rad, count, uniform,
                        centre, centred_spacing_rad, distinct_rad, placement_rotation, placement_translation, axis,
                        tool_rotation, tool_translation, lower, upper, continuous, damping, max_step_rad,
                        position_tolerance_m, rotation_tolerance_rad, max_iterations):
    """Up to count distinct solutions of the tool pose on the self-motion through `first` (a solution), in the
    rows of the returned (count, n) array before the returned count; see Pr2RightArm.null_space_samples.

    The self-motion is parameterised by the joint `redundant`: from first it is traced in steps of trace_step_rad
    both ways (the other joints solved, warm started from the previous step) until IK fails or the joint's limit
    is reached; the samples are then placed on the traced interval (uniform: evenly over all of it; else
    centred_spacing_rad apart around `centre`, the window shifted into the interval where it sticks out), each
    solved from the nearest traced solution."""
    n = first.shape[0]
    free_index = np.array([j for j in range(n) if j != redundant], dtype=np.int64)
    most = int((upper[redundant] - lower[redundant]) / trace_step_rad) + 2
    traced = np.empty((2 * most + 1, n))   # row most + k: k steps from first
    traced[most] = first
    lowest, highest = 0, 0
    for direction in (1, -1):
        q = first.copy()
        k = 0
        while k < most:
            value = first[redundant] + direction * (k + 1) * trace_step_rad
            if value < lower[redundant] or value > upper[redundant]:
                break
            start = q.copy()
            start[redundant] = value
            if not descend(target_rotation, target_translation, start, free_index, placement_rotation,
                           placement_translation, axis, tool_rotation, tool_translation, lower, upper, continuous,
                           damping, max_step_rad, position_tolerance_m, rotation_tolerance_rad, max_iterations):
                break
            k += 1
            q = start
            traced[most + direction * k] = q
        if direction == 1:
            highest = k
        else:
            lowest = -k
    low = first[redundant] + lowest * trace_step_rad
    high = first[redundant] + highest * trace_step_rad
    width = high - low
    samples = np.empty((count, n))
    kept = 0
    for index in range(count):
        if uniform:
            value = low + (index + 0.5) * width / count
        else:
            spacing = min(centred_spacing_rad, width / count)
            half = (count - 1) / 2 * spacing
            middle = min(max(centre, low + half), high - half)
            value = middle + (index - (count - 1) / 2) * spacing
        # The traced solution nearest in the redundant joint (the lower one at a tie).
        step = lowest
        for k in range(lowest + 1, highest + 1):
            if abs(first[redundant] + k * trace_step_rad - value) < abs(first[redundant] + step * trace_step_rad
                                                                          - value):
                step = k
        q = traced[most + step].copy()
        q[redundant] = value
        if not descend(target_rotation, target_translation, q, free_index, placement_rotation, placement_translation,
                       axis, tool_rotation, tool_translation, lower, upper, continuous, damping, max_step_rad,
                       position_tolerance_m, rotation_tolerance_rad, max_iterations):
            continue
        duplicate = False
        for other in range(kept):
            same = True
            for j in range(n):
                difference = _wrapped(q[j] - samples[other, j])
                if abs(difference) >= distinct_rad:
                    same = False
                    break
            if same:
                duplicate = True
                break
        if not duplicate:
            samples[kept] = q
            kept += 1
    return samples, kept


@njit(cache=True)
def link_poses_near_boxes(q, placement_rotation, placement_translation, axis, root, link_joint, link_placement,
                          sphere_centre, sphere_radius, box_low, box_high, poses, near):
    """The poses (root @ joint frame @ link placement) of links fixed to the chain's joints at angles q into
    poses (L, 4, 4), and into near (L, B) which boxes [box_low, box_high] each link's bounding sphere overlaps.
    link_joint[l]: the index of the joint link l rides on; link_placement[l]: its pose in that joint's frame
    (after the joint's rotation); sphere_centre / sphere_radius: in the link's frame."""
    frames = np.empty((q.shape[0], 4, 4))
    _joint_frames(q, placement_rotation, placement_translation, axis, frames)
    rooted = np.empty((4, 4))
    centre = np.empty(3)
    for link in range(link_joint.shape[0]):
        _multiply_4x4(root, frames[link_joint[link]], rooted)
        _multiply_4x4(rooted, link_placement[link], poses[link])
        pose = poses[link]
        radius = sphere_radius[link]
        for r in range(3):
            centre[r] = (pose[r, 0] * sphere_centre[link, 0] + pose[r, 1] * sphere_centre[link, 1]
                         + pose[r, 2] * sphere_centre[link, 2] + pose[r, 3])
        for box in range(box_low.shape[0]):
            inside = True
            for r in range(3):
                if centre[r] + radius < box_low[box, r] or centre[r] - radius > box_high[box, r]:
                    inside = False
                    break
            near[link, box] = inside
