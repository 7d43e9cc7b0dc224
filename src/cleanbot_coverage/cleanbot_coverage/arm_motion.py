"""The executed arm motion of a coverage plan: dense legs over the surface, and transfers between the components.

A joint trajectory controller (the simulator's PR2 too, cleanbot_sim.pr2.Pr2.advance) moves in straight joint-space
lines between the rows it is given. Between two path poses up to r = 10 cm apart such a line leaves the straight
edge whose sweep the Euclidean graph checked for collisions (Sec. 4.1.2), and mid-leg the sponge dips into the
surface. So the plan's rows are dense:

- Surface legs: sponge poses every waypoint_spacing_m along each edge (position straight from patch centre to
  patch centre and the normal blended, as SpongeSweep checked it; the sponge's x turned from the departure's
  travel direction to the arrival's), solved by Pr2RightArm.follow_poses: warm started, on one branch of the
  self-motion, arriving at the IK sample the planner chose. A leg that stays on one patch (a turn, or a change of
  null-space sample) gets waypoints every waypoint_turn_rad / waypoint_joint_step_rad instead.
  A leg whose sweep hits the scene is redone sliding with the edge's direction, else as a lift-off transfer, else
  arriving with the sponge's x flipped (the thesis's x along the travel direction, up to the face's symmetry: a
  wrist roll of pi carried along the rest of the path, see surface_rows). A leg that none of these makes free ends
  the component's motion there: the rest of its path becomes a piece of its own, reached by a transfer like a
  component (or left out like one), so that no executed row collides.
- Transfers (the graph's components are joined by no checked edge, Sec. 4.1.2): retreat along the normal by a
  standoff, one straight joint-space line to the same standoff above the next component's first pose (else a
  straight Cartesian line, else up to via_heights_m above the higher end, across and down: round the chair seat's
  edge to its front face, where both straight lines cut through the seat), approach along its normal. The
  sponge's sweep along the forward kinematics of the whole transfer (the joint motion sampled every
  check_step_rad) is checked against the scene with the graph's CollisionScene / SpongeSweep; a blocked transfer
  tries the next entry (another component, or the same one entered from its other end), then a higher standoff,
  then a detour through a home configuration (hovering above the object, or the scenario's arm_start); where the
  current end has no way home either, the sponge goes back over its piece to the latest contact that has one. A
  component of a single patch is a tap: approach, touch (held tap_dwell_s, so that the contact is more than an
  instant), retreat. The plan begins with an approach and ends with a retreat, both counted as transfers.
- Timing: every row pair gets the Eq. 4.3 time at the URDF velocity limits (the slowest joint at its limit), so
  the dense rows run as fast as the arm allows along the checked path.

Every motion is checked for the sponge and, given an ArmCollision, for the arm's links (the thesis's graph checks
the end effector only; executed, the forearm and gripper then passed through the toy car beside the chair).
"""
from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
from scipy.spatial.transform import Rotation, Slerp

from cleanbot_coverage.arm_collision import ArmCollision
from cleanbot_coverage.arm_kinematics import Pr2RightArm, surface_tool_pose, wrapped_difference
from cleanbot_coverage.euclidean_graph import EuclideanGraph
from cleanbot_coverage.interruption import check_interrupted
from cleanbot_coverage.joint_costs import effort, task_time
from cleanbot_coverage.sponge_sweep import SpongeSweep
from cleanbot_coverage.touch import densify_joint_path, sponge_face_poses


@dataclass(frozen=True)
class MotionParameters:
    """waypoint_spacing_m / waypoint_turn_rad / waypoint_joint_step_rad: the largest move, turn of the sponge and
    joint change between two rows of a surface leg. standoffs_m: the retreat heights a transfer tries, lowest first.
    tap_dwell_s: how long the sponge rests on a single-patch component. check_step_rad: the largest joint change
    between two collision-checked poses of a transfer. candidates_per_standoff: how many of the cheapest entries a
    transfer tries at each standoff but the highest (where it tries all). via_heights_m: how high above the higher
    of its lifted ends a transfer goes round where the straight lines between them are blocked, lowest first.
    arm_check_step_rad: the largest joint change between two configurations whose arm links are checked (a point
    of the forearm 0.4 m from the elbow moves 1.2 cm per step)."""
    waypoint_spacing_m: float = 0.01
    waypoint_turn_rad: float = math.radians(5.0)
    waypoint_joint_step_rad: float = 0.05
    standoffs_m: tuple[float, ...] = (0.02, 0.05, 0.15)
    tap_dwell_s: float = 0.1
    check_step_rad: float = 0.01
    candidates_per_standoff: int = 6
    via_heights_m: tuple[float, ...] = (0.1, 0.25)
    arm_check_step_rad: float = 0.03

    def __post_init__(self):
        steps = (self.waypoint_spacing_m, self.waypoint_turn_rad, self.waypoint_joint_step_rad, self.check_step_rad,
                 self.arm_check_step_rad)
        if min(steps) <= 0 or not self.standoffs_m or min(self.standoffs_m) <= 0:
            raise ValueError("waypoint steps, check steps and the standoffs must be positive")
        if min(self.via_heights_m, default=1.0) <= 0:
            raise ValueError("via_heights_m must be positive")
        if self.tap_dwell_s < 0 or self.candidates_per_standoff < 1:
            raise ValueError("tap_dwell_s must not be negative and candidates_per_standoff at least 1")


@dataclass
class ComponentPath:
    """One component's planned path: (patch, travel direction) per row and the chosen joints (m, 7)."""
    poses: list[tuple[int, np.ndarray]]
    joints: np.ndarray

    def reversed(self) -> ComponentPath:
        # Eqs. 4.2, 4.3 and 4.6 are symmetric: the path run backwards costs the same.
        return ComponentPath(self.poses[::-1], self.joints[::-1].copy())


@dataclass
class Motion:
    """The rows of the executed trajectory. row_patch[k]: the patch under the sponge at row k (-1 between patches
    and off the surface); transfer[k]: the leg arriving at row k belongs to a transfer; dwell_s[k]: extra seconds
    the leg arriving at row k takes (a tap's rest)."""
    targets: list[np.ndarray] = field(default_factory=list)
    joints: list[np.ndarray] = field(default_factory=list)
    row_patch: list[int] = field(default_factory=list)
    transfer: list[bool] = field(default_factory=list)
    dwell_s: list[float] = field(default_factory=list)
    unconverged_waypoints: int = 0

    def add(self, targets, joints, patches, transfer: bool, dwell_s: float = 0.0) -> None:
        for k, (target, q, patch) in enumerate(zip(targets, joints, patches)):
            self.targets.append(np.asarray(target, float))
            self.joints.append(np.asarray(q, float))
            self.row_patch.append(int(patch))
            self.transfer.append(transfer)
            self.dwell_s.append(dwell_s if k == 0 else 0.0)


@dataclass(frozen=True)
class Transfer:
    """The rows from a component's last pose (excluded) to the next one's first pose (included)."""
    targets: np.ndarray
    joints: np.ndarray
    patches: np.ndarray
    standoff_m: float


class MotionBuilder:
    """Turns the planned component paths into the dense, timed, checked rows of one trajectory (module docstring)."""

    def __init__(self, graph: EuclideanGraph, arm: Pr2RightArm, sweep: SpongeSweep,
                 parameters: MotionParameters = MotionParameters(), home_configurations=(),
                 arm_collision: ArmCollision | None = None):
        """home_configurations: joints away from the object through which a transfer goes where no direct one is
        free, first choice first (plan_on_graph: hovering above the object, then the scenario's arm_start).
        arm_collision: the arm's links checked along every motion besides the sponge (None: the sponge only)."""
        self.graph, self.arm, self.sweep, self.parameters = graph, arm, sweep, parameters
        self.arm_collision = arm_collision
        self.homes = [arm.normalise(np.asarray(q, float)) for q in home_configurations]
        self._lifts: dict = {}
        self._home_routes: dict = {}

    # --- poses ----------------------------------------------------------------------------------------------
    def pose(self, patch: int, direction: np.ndarray) -> np.ndarray:
        return self.graph.tool_pose(patch, direction)

    def surface_leg(self, start: tuple[int, np.ndarray], start_q: np.ndarray, end: tuple[int, np.ndarray],
                    end_q: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, int]:
        """(targets, joints, patches, unconverged) of the rows after start up to end (included) along the edge."""
        p = self.parameters
        centres, normals = self.graph.patches.centres, self.graph.patches.normals
        (a, _), (b, _) = start, end
        start_pose, end_pose = self.pose(*start), self.pose(*end)
        turn = math.acos(np.clip((np.trace(start_pose[:3, :3].T @ end_pose[:3, :3]) - 1) / 2, -1.0, 1.0))
        joint_step = float(np.abs(wrapped_difference(start_q, end_q)).max())
        steps = max(1, math.ceil(np.linalg.norm(centres[b] - centres[a]) / p.waypoint_spacing_m),
                    math.ceil(turn / p.waypoint_turn_rad), math.ceil(joint_step / p.waypoint_joint_step_rad))
        targets = []
        for t in np.arange(1, steps) / steps:
            normal = (1 - t) * normals[a] + t * normals[b]
            x = (1 - t) * start_pose[:3, 0] + t * end_pose[:3, 0]
            try:
                targets.append(surface_tool_pose((1 - t) * centres[a] + t * centres[b], normal, x))
            except ValueError:   # x turned half way round, or opposite normals: travel along the edge instead
                targets.append(surface_tool_pose((1 - t) * centres[a] + t * centres[b], normal,
                                                 centres[b] - centres[a] if a != b else start_pose[:3, 1]))
        joints, converged = (self.arm.follow_poses(np.array(targets), start_q, end_q) if targets
                             else (np.empty((0, 7)), np.empty(0, bool)))
        targets = np.array(targets + [end_pose]).reshape(-1, 4, 4)
        patches = np.array([-1] * (steps - 1) + [b])
        return targets, np.vstack([joints, end_q[None]]), patches, int((~converged).sum())

    def turned(self, pose_key: tuple[int, np.ndarray], q: np.ndarray, direction: np.ndarray) -> np.ndarray:
        """The joints q of the sponge on pose_key's patch, travelling along pose_key's direction, turned about the
        normal to travel along direction (a wrist roll: Pr2RightArm.rotate_about_tool_z)."""
        patch, current = pose_key
        return self.arm.rotate_about_tool_z(q, self.graph.yaw_of(patch, direction) - self.graph.yaw_of(patch, current))

    def surface_rows(self, path: ComponentPath, motion: Motion) -> tuple[ComponentPath, ComponentPath | None]:
        """The component's path after its first pose, leg by leg; returns the path as executed and the rest of the
        planned path that could not be executed from there (None when all of it was). A leg whose sweep hits the
        scene (turning the sponge while it slides, near a second surface) is redone

        1. as the graph checked it: turn on the departure patch to the edge's direction, slide with that
           direction, turn on the arrival patch;
        2. else lifted off, turned in the air and set down (a transfer);
        3. else arriving with the sponge's x flipped: the face is a rectangle centred on the tool frame, so x and -x
           wipe the same footprint, and a half turn about the normal (which passes through the sponge lying
           across the edge, e.g. upright on the chair's back, its end in the seat, where the lift is blocked too)
           becomes almost no turn. The flip is a wrist roll of pi carried along the rest of the path: the legs
           after it keep the planned joint differences, so their Eq. 4.2/4.3 costs and their sweeps are the
           planned ones. It comes last because it also turns the component's exit, from which build() chose the
           transfers on (on the toy car, flipping where a lift was free left a 10-patch component unreached);
        4. else the motion stops before the leg, and the planned path from the leg's arrival on is returned as
           the rest (unflipped: it starts afresh from a transfer; see _rest)."""
        centres = self.graph.patches.centres
        poses, joints = [path.poses[0]], [path.joints[0]]
        flipped = False
        for k in range(1, len(path.poses)):
            check_interrupted()
            start, start_q = poses[-1], joints[-1]
            end, end_q = path.poses[k], path.joints[k]
            if flipped:
                end, end_q = (end[0], -end[1]), self.arm.rotate_about_tool_z(end_q, math.pi)
            (a, _), (b, _) = start, end
            leg = [self.surface_leg(start, start_q, end, end_q)]
            if a != b and self._leg_collides(start_q, leg):
                travel = centres[b] - centres[a]
                slide_start = self.turned(start, start_q, travel)
                slide_end = self.turned(end, end_q, travel)
                straight = [self.surface_leg(start, start_q, (a, travel), slide_start),
                            self.surface_leg((a, travel), slide_start, (b, travel), slide_end),
                            self.surface_leg((b, travel), slide_end, end, end_q)]
                if not self._leg_collides(start_q, straight):
                    leg = straight
                else:
                    hop = self.first_free_transfer(start, start_q, end, end_q)
                    if hop is not None:
                        motion.add(hop.targets, hop.joints, hop.patches, transfer=True)
                        poses.append(end)
                        joints.append(end_q)
                        continue
                    flipped_end = (b, -end[1])
                    flipped_q = self.arm.rotate_about_tool_z(end_q, math.pi)
                    flip = [self.surface_leg(start, start_q, flipped_end, flipped_q)]
                    if self._leg_collides(start_q, flip):
                        return ComponentPath(poses, np.array(joints).reshape(-1, 7)), self._rest(path, k)
                    leg, end, end_q, flipped = flip, flipped_end, flipped_q, not flipped
            for targets, leg_joints, patches, failed in leg:
                motion.add(targets, leg_joints, patches, transfer=False)
                motion.unconverged_waypoints += failed
            poses.append(end)
            joints.append(end_q)
        return ComponentPath(poses, np.array(joints).reshape(-1, 7)), None

    def _rest(self, path: ComponentPath, k: int) -> ComponentPath | None:
        """The path from its k-th pose on, less the leading poses the sponge cannot be set down on (their lift is
        blocked, e.g. the gripper in the seat beside the backrest): a piece starts with an approach."""
        while k < len(path.poses) and not self.can_lift(path.poses[k], path.joints[k]):
            k += 1
        return ComponentPath(path.poses[k:], path.joints[k:].copy()) if k < len(path.poses) else None

    def can_lift(self, pose_key, q) -> bool:
        """Whether the sponge can lift off this contact pose, at some standoff, without hitting the scene."""
        return any(self.lift(pose_key, q, standoff) is not None for standoff in self.parameters.standoffs_m)

    def first_free_transfer(self, end, end_q, start, start_q) -> Transfer | None:
        for standoff in self.parameters.standoffs_m:
            moved = self.transfer(end, end_q, start, start_q, standoff)
            if moved is not None:
                return moved
        return None

    def _leg_collides(self, start_q: np.ndarray, pieces) -> bool:
        joints = np.vstack([start_q[None]] + [piece[1] for piece in pieces])
        return self.motion_collides(joints)

    # --- lifting off and transfers --------------------------------------------------------------------------
    def lift(self, pose_key: tuple[int, np.ndarray], q: np.ndarray, standoff_m: float
             ) -> tuple[np.ndarray, np.ndarray] | None:
        """(targets, joints) of the sponge lifted standoff_m off the contact pose, waypoint_spacing_m apart (the
        contact pose itself excluded), the orientation kept: along the normal, or where that sweep hits the scene
        (a patch next to a second surface, such as the chair's back just above the seat) half way between the
        normal and straight up. None when neither has IK solutions all along and a free sweep."""
        key = (pose_key[0], tuple(np.round(pose_key[1], 9)), tuple(np.round(q, 9)), standoff_m)
        if key not in self._lifts:
            self._lifts[key] = None
            contact = self.pose(*pose_key)
            normal = -contact[:3, 2]
            upward = normal + np.array([0.0, 0.0, 1.0])
            directions = [normal] + ([upward / np.linalg.norm(upward)] if np.linalg.norm(upward) > 0.5 else [])
            steps = max(1, math.ceil(standoff_m / self.parameters.waypoint_spacing_m))
            for direction in directions:
                targets = np.repeat(contact[None], steps, axis=0)
                targets[:, :3, 3] += np.outer(standoff_m * np.arange(1, steps + 1) / steps, direction)
                joints, converged = self.arm.follow_poses(targets, q)
                if converged.all() and not self.motion_collides(np.vstack([q[None], joints])):
                    self._lifts[key] = (targets, joints)
                    break
        return self._lifts[key]

    def transfer(self, end: tuple[int, np.ndarray], end_q: np.ndarray, start: tuple[int, np.ndarray],
                 start_q: np.ndarray, standoff_m: float) -> Transfer | None:
        """Retreat from end, joint-space line, approach to start; None when IK fails or the sponge's sweep along
        the forward kinematics of the motion hits the scene."""
        retreat = self.lift(end, end_q, standoff_m)
        approach = self.lift(start, start_q, standoff_m)
        if retreat is None or approach is None:
            return None
        # Between the lifted poses: the straight joint-space line, or where the sponge's arc along it hits the
        # object, a straight Cartesian line (orientation slerped) solved like a surface leg, or the raised route.
        def routes():
            yield np.empty((0, 4, 4))
            yield self._cartesian_line(retreat[0][-1], approach[0][-1])
            for height in self.parameters.via_heights_m:
                yield self._raised_line(retreat[0][-1], approach[0][-1], height)

        for between in routes():
            middle_q = np.empty((0, 7))
            if len(between):
                middle_q, converged = self.arm.follow_poses(between, retreat[1][-1], approach[1][-1])
                if not converged.all():
                    continue
            targets = np.concatenate([retreat[0], between, approach[0][::-1], [self.pose(*start)]])
            joints = np.concatenate([retreat[1], middle_q, approach[1][::-1], [start_q]])
            if not self.motion_collides(np.vstack([end_q[None], joints])):
                break
        else:
            return None
        patches = np.array([-1] * (len(joints) - 1) + [start[0]])
        return Transfer(targets, joints, patches, standoff_m)

    def home_route(self, pose_key: tuple[int, np.ndarray], q: np.ndarray
                   ) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
        """(lift targets, lift joints, home) of the first home reached from this contact pose by the lowest free
        lift and one joint-space line, the sweep free; None when no home is."""
        key = (pose_key[0], tuple(np.round(pose_key[1], 9)), tuple(np.round(q, 9)))
        if key not in self._home_routes:
            self._home_routes[key] = None
            for home in self.homes:
                for standoff in self.parameters.standoffs_m:
                    lifted = self.lift(pose_key, q, standoff)
                    if lifted is not None and not self.motion_collides(np.vstack([q[None], lifted[1], home[None]])):
                        self._home_routes[key] = (lifted[0], lifted[1], home)
                        break
                if self._home_routes[key] is not None:
                    break
        return self._home_routes[key]

    def transfer_via_home(self, end: tuple[int, np.ndarray], end_q: np.ndarray, start: tuple[int, np.ndarray],
                          start_q: np.ndarray) -> Transfer | None:
        """Retreat from end to a home configuration and on from there to start (home_route both ways); where the
        two ends reach different homes, straight to the one start reaches, else from home to home. None when
        neither is free."""
        out, back = self.home_route(end, end_q), self.home_route(start, start_q)
        if out is None or back is None:
            return None
        homes = [back[2]]
        if not np.array_equal(out[2], back[2]):
            if self.motion_collides(np.vstack([end_q[None], out[1], back[2][None]])):
                if self.motion_collides(np.vstack([out[2][None], back[2][None]])):
                    return None
                homes = [out[2], back[2]]
        joints = np.concatenate([out[1], homes, back[1][::-1], [start_q]])
        targets = np.concatenate([out[0], [self.arm.forward(home) for home in homes], back[0][::-1],
                                  [self.pose(*start)]])
        return Transfer(targets, joints, np.array([-1] * (len(joints) - 1) + [start[0]]),
                        float(self.parameters.standoffs_m[-1]))

    def _cartesian_line(self, start_pose: np.ndarray, end_pose: np.ndarray) -> np.ndarray:
        """Poses from start_pose (excluded) to end_pose (excluded), waypoint_spacing_m / waypoint_turn_rad apart."""
        key_rotations = Rotation.from_matrix(np.array([start_pose[:3, :3], end_pose[:3, :3]]))
        turn = float((key_rotations[0].inv() * key_rotations[1]).magnitude())
        distance = np.linalg.norm(end_pose[:3, 3] - start_pose[:3, 3])
        steps = max(2, math.ceil(distance / self.parameters.waypoint_spacing_m),
                    math.ceil(turn / self.parameters.waypoint_turn_rad))
        t = np.arange(1, steps) / steps
        poses = np.repeat(np.eye(4)[None], len(t), axis=0)
        poses[:, :3, :3] = Slerp([0.0, 1.0], key_rotations)(t).as_matrix()
        poses[:, :3, 3] = (1 - t)[:, None] * start_pose[:3, 3] + t[:, None] * end_pose[:3, 3]
        return poses

    def _raised_line(self, start_pose: np.ndarray, end_pose: np.ndarray, height_m: float) -> np.ndarray:
        """Poses from start_pose (excluded) straight up to height_m above the higher of the two ends, across
        (orientation slerped) and down to end_pose (excluded)."""
        top = max(start_pose[2, 3], end_pose[2, 3]) + height_m
        above_start, above_end = start_pose.copy(), end_pose.copy()
        above_start[2, 3] = above_end[2, 3] = top
        return np.concatenate([self._cartesian_line(start_pose, above_start), [above_start],
                               self._cartesian_line(above_start, above_end), [above_end],
                               self._cartesian_line(above_end, end_pose)])

    def motion_collides(self, joints: np.ndarray) -> bool:
        """Whether the sponge, or an arm link (with arm_collision), hits the scene along the straight joint-space
        lines between the rows."""
        if self.sweep.colliding_mask(self.swept_faces(joints)).any():
            return True
        return self.arm_collision is not None and bool(self.arm_collision.colliding_mask(
            densify_joint_path(joints, self.arm.limits.continuous, self.parameters.arm_check_step_rad)).any())

    def swept_faces(self, joints: np.ndarray) -> np.ndarray:
        """Sponge face poses along the straight joint-space lines between the rows, check_step_rad apart."""
        return sponge_face_poses(self.arm, densify_joint_path(joints, self.arm.limits.continuous,
                                                             self.parameters.check_step_rad))

    def end_lift(self, pose_key, q, approach: bool) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
        """The plan's first approach (approach=True: rows from the standoff down to the contact) or last retreat,
        at the lowest standoff whose sweep is free."""
        for standoff in self.parameters.standoffs_m:
            lifted = self.lift(pose_key, q, standoff)
            if lifted is None:
                continue
            if approach:
                return (np.concatenate([lifted[0][::-1], [self.pose(*pose_key)]]),
                        np.vstack([lifted[1][::-1], q[None]]), np.array([-1] * len(lifted[1]) + [pose_key[0]]))
            return lifted[0], lifted[1], np.full(len(lifted[1]), -1)
        return None

    def backtrack_home(self, motion: Motion) -> ComponentPath | None:
        """Where the end of the motion has no way home (its lifts or the lines from them blocked), the sponge goes
        back over the executed rows (all checked already, transfers too) to the latest contact row from which
        home_route finds one; the rows back are added as a transfer. Returns that contact as a one-pose path, or
        None when no row has a way home."""
        last = len(motion.joints) - 1
        for row in range(last - 1, -1, -1):
            patch = motion.row_patch[row]
            if patch < 0:
                continue
            key = (patch, motion.targets[row][:3, 0].copy())
            if self.home_route(key, motion.joints[row]) is not None:
                rows = list(range(last - 1, row - 1, -1))
                motion.add([motion.targets[k] for k in rows], [motion.joints[k] for k in rows],
                           [motion.row_patch[k] for k in rows], transfer=True)
                return ComponentPath([key], np.asarray(motion.joints[row])[None].copy())
        return None

    # --- the whole trajectory ---------------------------------------------------------------------------------
    def build(self, paths: list[ComponentPath],
              entry_cost: Callable[[ComponentPath, ComponentPath], float]) -> tuple[Motion, list[int]]:
        """The motion over the component paths: the first (the largest component) as planned, then greedily the
        cheapest entry (entry_cost from the current path's end to a candidate path's start, either direction of
        every remaining piece) whose transfer is free. A path whose motion stops at a blocked leg (surface_rows)
        leaves the rest as one more piece. Returns the motion and, per executed piece in order, the index of the
        path it belongs to; a piece no free transfer reaches is left out."""
        p = self.parameters
        pieces = list(paths)
        owner = list(range(len(paths)))   # the path each piece belongs to
        # The first piece: the first path (the largest component), entered at the end that has a free approach,
        # less leading poses that have none (_rest).
        first_index = 0
        current = next((trimmed for trimmed in (self._rest(paths[0], 0), self._rest(paths[0].reversed(), 0))
                        if trimmed is not None), paths[0])
        motion, visited = Motion(), [first_index]
        first = self.end_lift(current.poses[0], current.joints[0], approach=True)
        if first is None:
            motion.add([self.pose(*current.poses[0])], current.joints[:1], [current.poses[0][0]], transfer=True)
        else:
            motion.add(*first, transfer=True)
        if len(current.poses) == 1:   # a tap
            motion.add(motion.targets[-1:], motion.joints[-1:], motion.row_patch[-1:], transfer=True,
                       dwell_s=p.tap_dwell_s)
        remaining = [k for k in range(len(pieces)) if k != first_index]
        backtracked = False   # the last move was a backtrack: stuck again there, the motion ends

        def execute(piece: ComponentPath, index: int) -> ComponentPath:
            executed, rest = self.surface_rows(piece, motion)
            if rest is not None:
                pieces.append(rest)
                owner.append(owner[index])
                remaining.append(len(pieces) - 1)
            return executed

        current = execute(current, first_index)
        while remaining:
            check_interrupted()
            # Entries whose lift is blocked at every standoff are no option; an entry whose component cannot be
            # left again (its exit lift blocked) goes last, since from there no other component is reachable, and
            # before it those whose exit has no way home (such as a tap on a chair leg under the seat).
            options = sorted(((not self.can_lift(candidate.poses[-1], candidate.joints[-1]),
                               self.home_route(candidate.poses[-1], candidate.joints[-1]) is None,
                               entry_cost(current, candidate), index, candidate)
                              for index in remaining for candidate in (pieces[index], pieces[index].reversed())
                              if self.can_lift(candidate.poses[0], candidate.joints[0])),
                             key=lambda option: option[:4])
            options = [option[2:] for option in options]
            chosen = None
            for level, standoff in enumerate(p.standoffs_m):
                tries = options if level == len(p.standoffs_m) - 1 else options[:p.candidates_per_standoff]
                for _, index, candidate in tries:
                    check_interrupted()
                    moved = self.transfer(current.poses[-1], current.joints[-1], candidate.poses[0],
                                          candidate.joints[0], standoff)
                    if moved is not None:
                        chosen = (index, candidate, moved)
                        break
                if chosen is not None:
                    break
            if chosen is None:   # stuck here: through the home configuration, cheapest entry first
                for _, index, candidate in options:
                    check_interrupted()
                    moved = self.transfer_via_home(current.poses[-1], current.joints[-1], candidate.poses[0],
                                                   candidate.joints[0])
                    if moved is not None:
                        chosen = (index, candidate, moved)
                        break
            if chosen is None and options and not backtracked:   # still stuck: back to where a way home starts
                back = self.backtrack_home(motion)
                if back is not None:
                    current, backtracked = back, True
                    continue
            if chosen is None:
                break
            backtracked = False
            index, candidate, moved = chosen
            tap = len(candidate.poses) == 1
            motion.add(moved.targets, moved.joints, moved.patches, transfer=True)
            if tap:   # rest on the patch: the leg arriving at the repeated contact row takes tap_dwell_s
                motion.add(moved.targets[-1:], moved.joints[-1:], moved.patches[-1:], transfer=True,
                           dwell_s=p.tap_dwell_s)
            remaining.remove(index)
            current = execute(candidate, index)
            visited.append(owner[index])
        last = self.end_lift(current.poses[-1], current.joints[-1], approach=False)
        if last is not None:
            motion.add(*last, transfer=True)
        return motion, visited

def motion_timing(motion: Motion, arm: Pr2RightArm) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(kept row indices, times_s from 0, leg efforts) of the motion: Eq. 4.3 per leg at the velocity limits plus
    the legs' dwell; a row that repeats its predecessor without a dwell is dropped."""
    joints = np.array(motion.joints)
    keep = [0]
    for k in range(1, len(joints)):
        if motion.dwell_s[k] > 0 or not np.allclose(joints[k], joints[keep[-1]], atol=1e-12):
            keep.append(k)
    kept = joints[keep]
    velocity, continuous = arm.limits.velocity_rad_s, arm.limits.continuous
    legs_s = task_time(kept[:-1], kept[1:], velocity, continuous) + np.array(motion.dwell_s)[keep[1:]] \
        if len(kept) > 1 else np.empty(0)
    legs_rad = effort(kept[:-1], kept[1:], continuous) if len(kept) > 1 else np.empty(0)
    return np.array(keep, int), np.concatenate([[0.0], np.cumsum(legs_s)]), legs_rad
