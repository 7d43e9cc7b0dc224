"""The PR2 stand-in: the real PR2 model of example-robot-data in pybullet, base fixed, right arm driven by
joint trajectories that must respect the URDF's joint and velocity limits; a head RGB-D camera.

Execution is kinematic: between trajectory points the joints move linearly in time and are set each step,
so the arm follows the accepted trajectory exactly (a real controller would add tracking error).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from cleanbot_models.planar import wrap_angle
from cleanbot_models.pr2 import HEAD_CAMERA_AHEAD_M, HEAD_CAMERA_LINK, RIGHT_ARM_JOINTS, TOOL_LINK, pr2_urdf
from cleanbot_sim.bullet import pybullet as p
from cleanbot_sim.quiet import quiet_output
from cleanbot_sim.textures import texture_file


class TrajectoryRejected(ValueError):
    pass


@dataclass(frozen=True)
class JointLimit:
    name: str
    lower: float
    upper: float
    velocity: float
    continuous: bool

    def violates(self, position: float) -> bool:
        return not self.continuous and not self.lower - 1e-9 <= position <= self.upper + 1e-9


@dataclass(frozen=True)
class ArmTrajectory:
    """Joint positions (points x 7, in RIGHT_ARM_JOINTS order) reached at times (s from the start)."""
    times_s: np.ndarray
    positions: np.ndarray


class Pr2:
    def __init__(self, client: int, base_xy_yaw=(0.0, 0.0, 0.0), torso_m: float = 0.2, head_pan_tilt=(0.0, 0.6),
                 arm_start=None):
        self.client = client
        urdf = pr2_urdf()
        with quiet_output():   # pybullet warns once per link without inertia
            p.setAdditionalSearchPath(str(urdf.parents[3]), physicsClientId=client)
            self.body = p.loadURDF(str(urdf), basePosition=(base_xy_yaw[0], base_xy_yaw[1], 0.0),
                                   baseOrientation=p.getQuaternionFromEuler((0, 0, base_xy_yaw[2])),
                                   useFixedBase=True, physicsClientId=client)
        self._joint_index, self._link_index, self.limits = {}, {}, {}
        for j in range(p.getNumJoints(self.body, physicsClientId=client)):
            info = p.getJointInfo(self.body, j, physicsClientId=client)
            name, link = info[1].decode(), info[12].decode()
            self._joint_index[name], self._link_index[link] = j, j
            if name in RIGHT_ARM_JOINTS:
                continuous = info[8] > info[9]   # pybullet reports continuous joints with lower > upper
                self.limits[name] = JointLimit(name, float(info[8]), float(info[9]), float(info[11]), continuous)
        missing = [n for n in RIGHT_ARM_JOINTS if n not in self.limits] + [
            n for n in (TOOL_LINK, HEAD_CAMERA_LINK) if n not in self._link_index]
        if missing:
            raise ValueError(f"the PR2 model lacks {missing}")
        # The STL meshes carry no material, which the CPU renderer draws black: give every link a grey texture.
        grey = p.loadTexture(str(texture_file("plain", 0, (190, 190, 195))), physicsClientId=client)
        for j in range(-1, p.getNumJoints(self.body, physicsClientId=client)):
            p.changeVisualShape(self.body, j, textureUniqueId=grey, rgbaColor=(1, 1, 1, 1), physicsClientId=client)
        self._set("torso_lift_joint", torso_m)
        self._set("head_pan_joint", head_pan_tilt[0])
        self._set("head_tilt_joint", head_pan_tilt[1])
        start = np.zeros(7) if arm_start is None else np.asarray(arm_start, float)
        self._check_positions(start, "the start configuration")
        self.set_arm(start)
        self._trajectory: ArmTrajectory | None = None
        self._trajectory_start_s = 0.0

    def _set(self, joint: str, value: float) -> None:
        p.resetJointState(self.body, self._joint_index[joint], value, physicsClientId=self.client)

    def set_arm(self, positions) -> None:
        for name, value in zip(RIGHT_ARM_JOINTS, positions):
            self._set(name, float(value))

    def arm_positions(self) -> np.ndarray:
        return np.array([p.getJointState(self.body, self._joint_index[n], physicsClientId=self.client)[0]
                         for n in RIGHT_ARM_JOINTS])

    def joint_states(self) -> tuple[list[str], np.ndarray]:
        """Names and positions of every movable joint (for /joint_states)."""
        names = [n for n, j in self._joint_index.items()
                 if p.getJointInfo(self.body, j, physicsClientId=self.client)[2] != p.JOINT_FIXED]
        return names, np.array([p.getJointState(self.body, self._joint_index[n], physicsClientId=self.client)[0]
                                for n in names])

    def link_pose(self, link: str) -> np.ndarray:
        state = p.getLinkState(self.body, self._link_index[link], computeForwardKinematics=True,
                               physicsClientId=self.client)
        matrix = np.eye(4)
        matrix[:3, :3] = np.array(p.getMatrixFromQuaternion(state[5])).reshape(3, 3)
        matrix[:3, 3] = state[4]
        return matrix

    def tool_pose(self) -> np.ndarray:
        return self.link_pose(TOOL_LINK)

    def head_camera_pose(self) -> np.ndarray:
        """world_from_optical of the head camera (z forward, x right, y down, as the URDF's optical frame)."""
        pose = self.link_pose(HEAD_CAMERA_LINK)
        pose[:3, 3] += HEAD_CAMERA_AHEAD_M * pose[:3, 2]
        return pose

    def inverse_kinematics(self, tool_target: np.ndarray, iterations: int = 200, seed=None) -> np.ndarray | None:
        """Right-arm joints that put the tool frame at tool_target (4x4), or None when none within 2 mm / 2 deg.

        Damped least squares on pybullet's Jacobian of the arm joints alone (torso and head stay put), clamped
        to the joint limits. A helper for tests and demos, not the coverage planner's IK.
        """
        from scipy.spatial.transform import Rotation
        movable = [j for j in range(p.getNumJoints(self.body, physicsClientId=self.client))
                   if p.getJointInfo(self.body, j, physicsClientId=self.client)[2] != p.JOINT_FIXED]
        columns = [movable.index(self._joint_index[n]) for n in RIGHT_ARM_JOINTS]
        saved = self.arm_positions()
        q = saved.copy() if seed is None else np.asarray(seed, float)
        lower = np.array([-np.inf if self.limits[n].continuous else self.limits[n].lower for n in RIGHT_ARM_JOINTS])
        upper = np.array([np.inf if self.limits[n].continuous else self.limits[n].upper for n in RIGHT_ARM_JOINTS])
        found = None
        for _ in range(iterations):
            self.set_arm(q)
            pose = self.tool_pose()
            position_error = tool_target[:3, 3] - pose[:3, 3]
            rotation_error = Rotation.from_matrix(tool_target[:3, :3] @ pose[:3, :3].T).as_rotvec()
            if np.linalg.norm(position_error) < 0.002 and np.degrees(np.linalg.norm(rotation_error)) < 2.0:
                found = q.copy()
                break
            all_q = [p.getJointState(self.body, j, physicsClientId=self.client)[0] for j in movable]
            linear, angular = p.calculateJacobian(
                self.body,
                self._link_index[TOOL_LINK],
                [0.0, 0.0, 0.0],
                all_q,
                [0.0] * len(movable),
                [0.0] * len(movable),
                physicsClientId=self.client,
            )
            jacobian = np.vstack([np.asarray(linear)[:, columns], np.asarray(angular)[:, columns]])
            error = np.concatenate([position_error, rotation_error])
            step = jacobian.T @ np.linalg.solve(jacobian @ jacobian.T + 1e-3 * np.eye(6), error)
            q = np.clip(q + np.clip(step, -0.3, 0.3), lower, upper)
        self.set_arm(saved)
        return found

    def _name_of(self, joint_index: int) -> str:
        return next(n for n, j in self._joint_index.items() if j == joint_index)

    # --- trajectories --------------------------------------------------------------------------
    def _check_positions(self, positions: np.ndarray, where: str) -> None:
        for name, value in zip(RIGHT_ARM_JOINTS, positions):
            if not math.isfinite(value):
                raise TrajectoryRejected(f"{where}: {name} is not a finite number")
            limit = self.limits[name]
            if limit.violates(value):
                raise TrajectoryRejected(f"{where}: {name} = {value:.4f} rad is outside its limits "
                                         f"[{limit.lower:.4f}, {limit.upper:.4f}]")

    def validate(self, joint_names, times_s, positions) -> ArmTrajectory:
        """Reorder to RIGHT_ARM_JOINTS and check limits, times and speeds; TrajectoryRejected says what is wrong."""
        joint_names = list(joint_names)
        if sorted(joint_names) != sorted(RIGHT_ARM_JOINTS):
            raise TrajectoryRejected(f"a trajectory must name exactly the right-arm joints {list(RIGHT_ARM_JOINTS)}, "
                                     f"got {joint_names}")
        order = [joint_names.index(n) for n in RIGHT_ARM_JOINTS]
        times = np.asarray(times_s, float)
        q = np.asarray(positions, float).reshape(len(times), -1) if len(times) else np.empty((0, 7))
        if len(times) == 0:
            raise TrajectoryRejected("the trajectory has no points")
        if q.shape[1] != 7:
            raise TrajectoryRejected(f"every point needs 7 positions, got {q.shape[1]}")
        q = q[:, order]
        if not np.isfinite(times).all() or times[0] <= 0 or np.any(np.diff(times) <= 0):
            raise TrajectoryRejected("time_from_start must be positive and strictly increasing")
        previous, previous_t = self.arm_positions(), 0.0
        for k, (t, point) in enumerate(zip(times, q)):
            self._check_positions(point, f"point {k}")
            for name, a, b in zip(RIGHT_ARM_JOINTS, previous, point):
                limit = self.limits[name]
                speed = abs(_joint_delta(a, b, limit.continuous)) / (t - previous_t)
                if speed > limit.velocity * (1 + 1e-6):
                    raise TrajectoryRejected(f"point {k}: {name} would move at {speed:.3f} rad/s, above its limit of "
                                             f"{limit.velocity:.3f} rad/s")
            previous, previous_t = point, t
        return ArmTrajectory(times, q)

    def start(self, trajectory: ArmTrajectory, now_s: float) -> None:
        self._trajectory = ArmTrajectory(np.concatenate([[0.0], trajectory.times_s]),
                                         np.vstack([self.arm_positions(), trajectory.positions]))
        self._trajectory_start_s = now_s

    @property
    def moving(self) -> bool:
        return self._trajectory is not None

    def cancel(self) -> None:
        self._trajectory = None

    def advance(self, now_s: float) -> float:
        """Set the arm where the running trajectory says it is at now_s; returns the fraction done (1: finished)."""
        if self._trajectory is None:
            return 1.0
        times, q = self._trajectory.times_s, self._trajectory.positions
        t = now_s - self._trajectory_start_s
        if t >= times[-1]:
            self.set_arm(q[-1])
            self._trajectory = None
            return 1.0
        k = int(np.searchsorted(times, t, side="right")) - 1
        alpha = (t - times[k]) / (times[k + 1] - times[k])
        deltas = [_joint_delta(a, b, self.limits[n].continuous) for n, a, b in zip(RIGHT_ARM_JOINTS, q[k], q[k + 1])]
        self.set_arm(q[k] + alpha * np.array(deltas))
        return t / times[-1]


def _joint_delta(a: float, b: float, continuous: bool) -> float:
    """b - a, the short way round for continuous joints."""
    delta = b - a
    return wrap_angle(delta) if continuous else delta
