"""Inverse kinematics of the PR2's right arm for coverage planning (thesis Sec. 4.1.2-4.1.3, 4.2).

The model is the real PR2 of example-robot-data (the same URDF the simulator loads, cleanbot_models.pr2) in
pinocchio, reduced to the 7 right-arm joints: the base stands at the scenario's pose, the torso lift is fixed at
torso_m (as the simulator sets it) and every other joint at its neutral value.

The tool frame is the sponge's contact face (cleanbot_models.pr2.Sponge.face_pose): its origin is the centre
of the face, z points out of the gripper into the wiped surface, i.e. against the surface normal, and x is the
direction of travel (Sec. 4.2: "the x-axis is oriented with respect to the direction of travel and the z-axis with
respect to the surface normal").

Joint vectors are 7 angles in RIGHT_ARM_JOINTS order; the two continuous joints (forearm roll, wrist roll) are kept
wrapped to [-pi, pi). The arm is redundant (7 joints for a 6-DoF pose): null_space_samples returns up to m distinct
joint solutions of one pose, the IK samples that the Joint-GTSP (Sec. 4.1.3) and the layered graph of the
Curvature-GTSP (Sec. 4.2, Figure 4.5) put in each cluster or layer.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pinocchio as pin
from numba import njit

from cleanbot_coverage.serial_chain import SerialChain, descend, self_motion_samples
from cleanbot_models.planar import wrap_angles
from cleanbot_models.pr2 import RIGHT_ARM_JOINTS, TOOL_LINK, Sponge, head_camera_position, pr2_urdf

SPONGE_FRAME = "sponge_face"
# The joint that parameterises the self-motion of the arm. The thesis sampled the null space by fixing one joint
# (Sec. 4.4, "fixing one joint and then using OpenRAVE"); the upper-arm roll has the widest range (-3.9..0.8 rad).
REDUNDANCY_JOINT = "r_upper_arm_roll_joint"
WRIST_ROLL_JOINT = "r_wrist_roll_joint"


@dataclass(frozen=True)
class ArmLimits:
    """Per joint (RIGHT_ARM_JOINTS order): URDF position limits (ignored where continuous) and velocity limits."""
    names: tuple[str, ...]
    lower: np.ndarray
    upper: np.ndarray
    continuous: np.ndarray      # bool
    velocity_rad_s: np.ndarray

    def within(self, q: np.ndarray, tolerance: float = 1e-9) -> bool:
        bounded = ~self.continuous
        return bool(np.all(q[bounded] >= self.lower[bounded] - tolerance)
                    and np.all(q[bounded] <= self.upper[bounded] + tolerance))


@dataclass(frozen=True)
class IkSettings:
    """Damped least squares (Levenberg-Marquardt style) on the frame Jacobian, with random restarts.

    position_tolerance_m / rotation_tolerance_rad: when a solve counts as converged.
    damping: lambda^2 of (J J^T + lambda^2 I); small, since the PR2 arm rarely sits at a singularity.
    max_step_rad: largest change of any joint per iteration (keeps the linearisation valid).
    """
    position_tolerance_m: float = 1e-4
    rotation_tolerance_rad: float = 1e-3
    damping: float = 1e-4
    max_step_rad: float = 0.4
    max_iterations: int = 60
    restarts: int = 12
    # Step of the trace along the self-motion manifold when collecting null-space samples.
    trace_step_rad: float = 0.12
    # Samples closer than this in every joint (wrapped) count as the same solution.
    distinct_rad: float = 1e-3


def surface_tool_pose(point: np.ndarray, normal: np.ndarray, travel_direction: np.ndarray,
                      standoff_m: float = 0.0) -> np.ndarray:
    """The sponge-face pose (4x4, world) on a surface point: z against the outward normal, x along the travel
    direction projected into the tangent plane, origin standoff_m above the point along the normal."""
    z = -np.asarray(normal, float)
    norm = np.linalg.norm(z)
    if not np.isfinite(norm) or norm < 1e-12:
        raise ValueError(f"the surface normal {normal} has no direction")
    z /= norm
    travel = np.asarray(travel_direction, float)
    x = travel - (travel @ z) * z
    if np.linalg.norm(x) < 1e-9 * max(1.0, np.linalg.norm(travel)):
        raise ValueError(f"the travel direction {travel_direction} is parallel to the surface normal {normal}")
    x /= np.linalg.norm(x)
    pose = np.eye(4)
    pose[:3, 0], pose[:3, 1], pose[:3, 2] = x, np.cross(z, x), z
    pose[:3, 3] = np.asarray(point, float) - standoff_m * z
    return pose


def reference_tangent(normal: np.ndarray) -> np.ndarray:
    """A fixed tangent direction of a surface with this normal: the travel direction of a patch's yaw 0.

    World x projected into the tangent plane, or world y where the normal is (nearly) along x.
    """
    n = np.asarray(normal, float) / np.linalg.norm(normal)
    axis = np.array([1.0, 0.0, 0.0]) if abs(n[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    tangent = axis - (axis @ n) * n
    return tangent / np.linalg.norm(tangent)


def wrapped_difference(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """b - a the short way round, in [-pi, pi) (the signed version of Eq. 4.1)."""
    return wrap_angles(np.asarray(b) - np.asarray(a))


def _rotation_error(target_rotation: np.ndarray, rotation: np.ndarray) -> np.ndarray:
    return pin.log3(target_rotation @ rotation.T)


class Pr2RightArm:
    """Forward and inverse kinematics of the PR2 right arm, tool frame at the sponge face, in the world frame."""

    def __init__(self, base_xy_yaw=(0.0, 0.0, 0.0), torso_m: float = 0.2, sponge: Sponge = Sponge(),
                 settings: IkSettings = IkSettings()):
        self.settings = settings
        self.sponge = sponge
        self.base_xy_yaw = tuple(float(v) for v in base_xy_yaw)
        full = pin.buildModelFromUrdf(str(pr2_urdf()))
        torso = full.joints[full.getJointId("torso_lift_joint")]
        torso_lower = full.lowerPositionLimit[torso.idx_q]
        torso_upper = full.upperPositionLimit[torso.idx_q]
        if not torso_lower <= torso_m <= torso_upper:
            raise ValueError(f"torso_m = {torso_m} m is outside the torso lift's range [{torso_lower}, {torso_upper}]")
        self.torso_m = float(torso_m)
        reference = pin.neutral(full)
        reference[torso.idx_q] = torso_m
        arm_ids = [full.getJointId(name) for name in RIGHT_ARM_JOINTS]
        locked = [j for j in range(1, full.njoints) if j not in arm_ids]
        model = pin.buildReducedModel(full, locked, reference)
        # The sponge face rides on the tool frame (Sponge.face_pose is the one definition of that offset).
        tool = model.frames[model.getFrameId(TOOL_LINK)]
        gripper_from_face = pin.SE3(sponge.face_pose(np.eye(4)))
        model.addFrame(pin.Frame(SPONGE_FRAME, tool.parentJoint, tool.parentFrame,
                                 tool.placement * gripper_from_face, pin.FrameType.OP_FRAME))
        self.model, self.data = model, model.createData()
        self._frame = model.getFrameId(SPONGE_FRAME)
        self._gripper_frame = model.getFrameId(TOOL_LINK)

        # Where each of the 7 angles goes in pinocchio's configuration (continuous joints take cos, sin).
        joints = [model.joints[model.getJointId(name)] for name in RIGHT_ARM_JOINTS]
        continuous = np.array([j.nq == 2 for j in joints])
        self._continuous = continuous
        self._joint_q = np.array([j.idx_q for j in joints], np.int64)
        lower = np.array([-np.pi if c else model.lowerPositionLimit[j.idx_q] for j, c in zip(joints, continuous)])
        upper = np.array([np.pi if c else model.upperPositionLimit[j.idx_q] for j, c in zip(joints, continuous)])
        velocity = np.array([model.velocityLimit[j.idx_v] for j in joints])
        self.limits = ArmLimits(RIGHT_ARM_JOINTS, lower, upper, continuous, velocity)
        self._redundant = RIGHT_ARM_JOINTS.index(REDUNDANCY_JOINT)
        self._wrist_roll = RIGHT_ARM_JOINTS.index(WRIST_ROLL_JOINT)
        # The IK's inner loop runs compiled on the same chain (serial_chain), checked against pinocchio here.
        self._chain = SerialChain.from_pinocchio(model, self._frame)
        self._chain.check_against(model, self._frame, self._pin_configuration, np.random.default_rng(0))

        yaw = self.base_xy_yaw[2]
        world_from_base = np.eye(4)
        world_from_base[:2, :2] = [[math.cos(yaw), -math.sin(yaw)], [math.sin(yaw), math.cos(yaw)]]
        world_from_base[:2, 3] = self.base_xy_yaw[:2]
        self.world_from_base = world_from_base
        self._base_from_world = np.linalg.inv(world_from_base)
        self.tool_z_is_wrist_roll_axis = self._check_wrist_roll_axis()
        self._init_reach_bound()

    @property
    def joint_names(self) -> tuple[str, ...]:
        return RIGHT_ARM_JOINTS

    # --- configurations ----------------------------------------------------------------------
    def _pin_configuration(self, q: np.ndarray) -> np.ndarray:
        config = np.empty(self.model.nq)
        _fill_pin_configuration(q, self._continuous, self._joint_q, config)
        return config

    def normalise(self, q: np.ndarray) -> np.ndarray:
        """Continuous joints wrapped to [-pi, pi), the others clamped to their limits."""
        q = np.array(q, float)
        q[self._continuous] = wrap_angles(q[self._continuous])
        bounded = ~self._continuous
        q[bounded] = np.clip(q[bounded], self.limits.lower[bounded], self.limits.upper[bounded])
        return q

    def random_configuration(self, rng: np.random.Generator) -> np.ndarray:
        """Uniform within the limits; the wrist flex kept away from 0, where forearm and wrist roll align."""
        upper = self.limits.upper.copy()
        upper[RIGHT_ARM_JOINTS.index("r_wrist_flex_joint")] = -0.2
        return rng.uniform(self.limits.lower, upper)

    def middle_configuration(self) -> np.ndarray:
        """The middle of every joint range (0 for the continuous joints): the first seed when none is given."""
        q = (self.limits.lower + self.limits.upper) / 2
        q[self._continuous] = 0.0
        return q

    # --- forward kinematics --------------------------------------------------------------------
    def link_pose(self, link: str) -> np.ndarray:
        """The world pose of a URDF link the arm does not move (base_link, head links), with the torso as set: the
        URDF's root (base_footprint, on the floor) is where base_xy_yaw puts it, base_link lies above it."""
        if not self.model.existFrame(link):
            raise ValueError(f"the PR2 model has no frame '{link}'")
        pin.framesForwardKinematics(self.model, self.data, self._pin_configuration(self.middle_configuration()))
        return self.world_from_base @ self.data.oMf[self.model.getFrameId(link)].homogeneous

    def forward(self, q: np.ndarray) -> np.ndarray:
        """World pose (4x4) of the sponge face at joints q (7,), or poses (N, 4, 4) at joint rows q (N, 7)."""
        return self.world_from_base @ self._chain.forward(q)

    def gripper_pose(self, q: np.ndarray) -> np.ndarray:
        """World pose (4x4) of r_gripper_tool_frame, the frame the simulator reports as the tool pose."""
        pin.framesForwardKinematics(self.model, self.data, self._pin_configuration(np.asarray(q, float)))
        return self.world_from_base @ self.data.oMf[self._gripper_frame].homogeneous

    def head_camera_position(self, head_pan_tilt=(0.0, 0.7)) -> np.ndarray:
        """World position of the simulator's head camera (HEAD_CAMERA_AHEAD_M in front of the wide-stereo optical
        frame) at this head pan and tilt: the viewpoint towards which surface normals are oriented."""
        return head_camera_position(self.base_xy_yaw, self.torso_m, head_pan_tilt)

    def pose_error(self, q: np.ndarray, target: np.ndarray) -> tuple[float, float]:
        """(position error m, rotation error rad) of the sponge face at q against a world target."""
        pose = self.forward(q)
        return (float(np.linalg.norm(target[:3, 3] - pose[:3, 3])),
                float(np.linalg.norm(_rotation_error(target[:3, :3], pose[:3, :3]))))

    # --- a necessary condition for reachability --------------------------------------------------
    def _init_reach_bound(self) -> None:
        """The wrist centre (where the wrist flex and roll axes meet) sits at a fixed point of the sponge frame, and
        no further from the shoulder pan joint than the links between them reach when stretched out."""
        model = self.model
        joint_ids = [model.getJointId(name) for name in RIGHT_ARM_JOINTS]
        wrist_flex = joint_ids[RIGHT_ARM_JOINTS.index("r_wrist_flex_joint")]
        wrist_roll = joint_ids[self._wrist_roll]
        if np.linalg.norm(model.jointPlacements[wrist_roll].translation) > 1e-12:
            raise ValueError("the reach bound assumes the wrist flex and roll joints share an origin")
        self._shoulder_in_base = model.jointPlacements[joint_ids[0]].translation.copy()
        self._stretched_reach_m = float(sum(np.linalg.norm(model.jointPlacements[j].translation)
                                            for j in joint_ids[1:joint_ids.index(wrist_flex) + 1]))
        face_in_wrist = model.frames[self._frame].placement   # relative to the wrist roll joint
        self._wrist_in_face = face_in_wrist.inverse().translation.copy()

    def within_reach(self, target: np.ndarray) -> bool:
        """False when no configuration can put the sponge at target (its wrist centre is out of the arm's reach);
        True says nothing more than that IK is worth trying."""
        target_base = self._to_base(target)
        wrist = target_base[:3, :3] @ self._wrist_in_face + target_base[:3, 3]
        return bool(np.linalg.norm(wrist - self._shoulder_in_base) <= self._stretched_reach_m + 1e-9)

    # --- inverse kinematics --------------------------------------------------------------------
    def _descend(self, target_base: np.ndarray, q: np.ndarray, free: np.ndarray) -> tuple[np.ndarray, bool]:
        """Damped least squares from q over the free joints, projected onto the limits each step (compiled:
        serial_chain.descend)."""
        s, chain, limits = self.settings, self._chain, self.limits
        q = np.array(q, float)     # updated in place
        converged = descend(np.ascontiguousarray(target_base[:3, :3]), np.ascontiguousarray(target_base[:3, 3]), q,
                            np.flatnonzero(free), chain.placement_rotation, chain.placement_translation, chain.axis,
                            chain.tool_rotation, chain.tool_translation, limits.lower, limits.upper,
                            limits.continuous, s.damping, s.max_step_rad, s.position_tolerance_m,
                            s.rotation_tolerance_rad, s.max_iterations)
        return q, bool(converged)

    def _to_base(self, target: np.ndarray) -> np.ndarray:
        target = np.asarray(target, float)
        if target.shape != (4, 4) or not np.isfinite(target).all():
            raise ValueError(f"an IK target is a finite 4x4 pose, got shape {target.shape}")
        return self._base_from_world @ target

    def solve(self, target: np.ndarray, rng: np.random.Generator | None = None, seed: np.ndarray | None = None,
              restarts: int | None = None) -> np.ndarray | None:
        """Joint angles that put the sponge face at target (4x4, world), or None when no restart converges.

        Tries seed (default: the middle of the joint ranges) first, then `restarts` random configurations; a target
        whose wrist centre lies beyond the stretched arm returns None at once (within_reach).
        """
        if not self.within_reach(target):
            return None
        target_base = self._to_base(target)
        rng = np.random.default_rng(0) if rng is None else rng
        free = np.ones(7, bool)
        start = self.middle_configuration() if seed is None else self.normalise(seed)
        for _ in range(1 + (self.settings.restarts if restarts is None else restarts)):
            q, converged = self._descend(target_base, start, free)
            if converged:
                return q
            start = self.random_configuration(rng)
        return None

    def null_space_samples(self, target: np.ndarray, count: int, rng: np.random.Generator | None = None,
                           seed: np.ndarray | None = None, placement: str = "centred",
                           centred_spacing_rad: float = 0.3) -> np.ndarray:
        """Up to `count` distinct joint solutions of one sponge pose (rows of a (k, 7) array, k <= count; k = 0 when
        the pose is unreachable), all on the self-motion manifold through the first solution found.

        The redundancy is parameterised by the upper-arm roll (REDUNDANCY_JOINT): from the first solution the
        manifold is traced in steps of trace_step_rad in both directions (6-joint IK with that joint fixed, warm
        started from the previous step) until IK fails or the joint limit is reached. The samples are then placed
        on that interval as the thesis did (Sec. 4.4): "centred" puts them centred_spacing_rad apart around the
        middle of the joint's range (the thesis's few samples "around the center of the configuration space", so
        that neighbouring patches get like configurations), the window shifted into the interval where it sticks
        out; "uniform" spreads them evenly over all of the interval (its 100 samples). Around the middle of each
        pose's own interval instead, the chair's plans took 4-22 % more task time and effort (1 and 3 samples,
        seeds 0 and 1, every method).
        """
        if count < 1:
            raise ValueError(f"count must be at least 1, got {count}")
        if placement not in ("centred", "uniform"):
            raise ValueError(f"placement is 'centred' or 'uniform', got '{placement}'")
        r = self._redundant
        centre = (self.limits.lower[r] + self.limits.upper[r]) / 2
        first = self.solve(target, rng, seed)
        if first is None:
            return np.empty((0, 7))
        target_base = self._to_base(target)
        s, chain, limits = self.settings, self._chain, self.limits
        samples, kept = self_motion_samples(
            np.ascontiguousarray(target_base[:3, :3]), np.ascontiguousarray(target_base[:3, 3]), first,
            self._redundant, s.trace_step_rad, count, placement == "uniform", centre, centred_spacing_rad,
            s.distinct_rad,
            chain.placement_rotation, chain.placement_translation, chain.axis, chain.tool_rotation,
            chain.tool_translation, limits.lower, limits.upper, limits.continuous, s.damping, s.max_step_rad,
            s.position_tolerance_m, s.rotation_tolerance_rad, s.max_iterations)
        return samples[:kept].copy()

    def follow_poses(self, targets: np.ndarray, start_q: np.ndarray, end_q: np.ndarray | None = None
                     ) -> tuple[np.ndarray, np.ndarray]:
        """Joint solutions along a sequence of nearby sponge poses (targets (n, 4, 4), world), leaving start_q
        (a solution of the pose before targets[0]) towards end_q (a solution of the last target; None: stay on
        start_q's self-motion).

        The executed motion has to follow a Cartesian path (a collision-checked sweep over the surface, a
        retreat along the normal), not the straight joint-space line between its ends. Each pose is solved with
        the redundancy joint (REDUNDANCY_JOINT, the null-space parameter of null_space_samples) held at its value
        interpolated linearly from start_q to end_q, warm started from the previous solution plus the same share
        of the joint-space difference: the arm stays on one branch of the self-motion and arrives at end_q.
        Returns (n, 7) solutions and a converged mask; a pose whose 6-joint solve fails is tried with all 7
        joints free, and one that still fails keeps the straight joint-space interpolation (converged False)."""
        targets = np.asarray(targets, float).reshape(-1, 4, 4)
        start_q = np.asarray(start_q, float)
        count = len(targets)
        delta = np.zeros(7)
        if end_q is not None:
            end_q = np.asarray(end_q, float)
            delta = end_q - start_q
            delta[self._continuous] = wrapped_difference(start_q, end_q)[self._continuous]
        free_all, free_six = np.ones(7, bool), np.ones(7, bool)
        free_six[self._redundant] = False
        solutions = np.empty((count, 7))
        converged = np.zeros(count, bool)
        previous = start_q
        for k in range(count):
            share = (k + 1) / count
            seed = previous + delta / count
            seed[self._redundant] = start_q[self._redundant] + share * delta[self._redundant]
            target_base = self._to_base(targets[k])
            q, ok = self._descend(target_base, self.normalise(seed), free_six)
            if not ok:
                q, ok = self._descend(target_base, self.normalise(seed), free_all)
            if not ok:
                q = self.normalise(start_q + share * delta)
            solutions[k], converged[k] = q, ok
            previous = q
        return solutions, converged

    # --- the free rotation about the surface normal ------------------------------------------------
    def _check_wrist_roll_axis(self) -> bool:
        """Whether the wrist roll turns the sponge face about its own z axis, which holds for the PR2 (the roll
        axis is the gripper's x, and the face sits on that axis facing along it)."""
        q = self.middle_configuration()
        q[RIGHT_ARM_JOINTS.index("r_wrist_flex_joint")] = -1.0
        angle = 0.7
        turned = self.rotate_about_tool_z(q, angle, check=False)
        expected = self.forward(q) @ _z_rotation(angle)
        return bool(np.allclose(self.forward(turned), expected, atol=1e-9))

    def rotate_about_tool_z(self, q: np.ndarray, angle_rad: float, check: bool = True) -> np.ndarray:
        """The solution of the target turned by angle_rad about the sponge's z (target @ Rz(angle)): only the
        wrist roll changes. This turns one IK solution of a patch into the solution for any travel direction over
        it, so null-space samples are computed once per patch, not once per edge end (Sec. 4.1.3)."""
        if check and not self.tool_z_is_wrist_roll_axis:
            raise ValueError("the wrist roll axis is not the tool's z axis for this tool")
        q = np.array(q, float)
        q[..., self._wrist_roll] = wrap_angles(q[..., self._wrist_roll] + angle_rad)
        return q


@njit(cache=True)
def _fill_pin_configuration(q, continuous, joint_q, config):
    """pinocchio's configuration of the 7 angles: a revolute joint's angle at its index, a continuous joint's
    (cos, sin) at its index and the next."""
    for joint in range(q.shape[0]):
        if continuous[joint]:
            config[joint_q[joint]] = math.cos(q[joint])
            config[joint_q[joint] + 1] = math.sin(q[joint])
        else:
            config[joint_q[joint]] = q[joint]


def _z_rotation(angle: float) -> np.ndarray:
    rotation = np.eye(4)
    c, s = math.cos(angle), math.sin(angle)
    rotation[:2, :2] = [[c, -s], [s, c]]
    return rotation
