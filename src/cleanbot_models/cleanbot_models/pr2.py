"""The PR2 as data: the model file, the right arm's joints, the tool and head-camera links, and the sponge it holds.

The arm planner (pinocchio) and the simulator (pybullet) both load this URDF and use these names, so what the
planner plans is what the simulated robot executes. A real PR2's description names the same joints and links.
"""
from __future__ import annotations

import functools
import math
import sysconfig
from dataclasses import dataclass
from pathlib import Path

import numpy as np

RIGHT_ARM_JOINTS = ("r_shoulder_pan_joint", "r_shoulder_lift_joint", "r_upper_arm_roll_joint", "r_elbow_flex_joint",
                    "r_forearm_roll_joint", "r_wrist_flex_joint", "r_wrist_roll_joint")
TOOL_LINK = "r_gripper_tool_frame"
# The thesis's PR2 carried a Kinect on its head. Ours looks along the URDF's wide-stereo optical frame, set
# HEAD_CAMERA_AHEAD_M in front of it: pybullet's CPU renderer can freeze for good when the camera sits inside
# a mesh (bullet3 issue 2297), and the wide-stereo frame lies inside the head's (seen here at head tilt 0.95).
HEAD_CAMERA_LINK = "wide_stereo_optical_frame"
HEAD_CAMERA_AHEAD_M = 0.10


def pr2_urdf() -> Path:
    """pr2.urdf as shipped by the example-robot-data wheel (its meshes use package://example-robot-data/...)."""
    share = Path(sysconfig.get_paths()["purelib"]) / "cmeel.prefix" / "share"
    path = share / "example-robot-data" / "robots" / "pr2_description" / "urdf" / "pr2.urdf"
    if not path.is_file():
        raise FileNotFoundError(f"the PR2 model is missing ({path}); install example-robot-data (scripts/setup.sh)")
    return path


def pr2_mesh_package_dir() -> Path:
    """The folder that package://example-robot-data/... mesh paths of pr2_urdf() resolve against."""
    return pr2_urdf().parents[4]


@functools.lru_cache(maxsize=1)
def _head_camera_chain():
    """The whole PR2 in pinocchio and the head camera's frame in it (built once: about 0.1 s)."""
    import pinocchio as pin  # here, not at the top: the other models need no kinematics library

    model = pin.buildModelFromUrdf(str(pr2_urdf()))
    return model, model.getFrameId(HEAD_CAMERA_LINK)


def head_camera_position(base_xy_yaw, torso_m: float, head_pan_tilt) -> np.ndarray:
    """World position of the PR2's head camera (HEAD_CAMERA_AHEAD_M along the optical frame's z, its view axis) for
    a base pose (x, y, yaw), torso lift and head pan / tilt, by the URDF's chain in double precision: the viewpoint
    of the simulator's object scans and of the arm planner's surface normals, the same number for both."""
    import pinocchio as pin

    model, frame = _head_camera_chain()
    q = pin.neutral(model)
    for name, value in (("torso_lift_joint", torso_m), ("head_pan_joint", head_pan_tilt[0]),
                        ("head_tilt_joint", head_pan_tilt[1])):
        q[model.joints[model.getJointId(name)].idx_q] = value
    data = model.createData()
    pin.framesForwardKinematics(model, data, q)
    optical = data.oMf[frame]
    position = optical.translation + HEAD_CAMERA_AHEAD_M * optical.rotation[:, 2]
    x, y, yaw = (float(v) for v in base_xy_yaw)
    world_from_base = np.eye(4)
    world_from_base[:2, :2] = [[math.cos(yaw), -math.sin(yaw)], [math.sin(yaw), math.cos(yaw)]]
    world_from_base[:2, 3] = x, y
    return (world_from_base @ np.append(position, 1.0))[:3]


@dataclass(frozen=True)
class Sponge:
    """A sponge held in the gripper: its contact face lies `reach_m` along the tool frame's x axis (out of the
    gripper), facing that way; face_size across it."""
    face_size: tuple[float, float] = (0.09, 0.06)
    thickness_m: float = 0.04
    reach_m: float = 0.05

    def face_pose(self, tool_pose: np.ndarray) -> np.ndarray:
        """The contact face: origin at its centre, z along tool x (into the wiped surface)."""
        face = np.eye(4)
        face[:3, 0] = tool_pose[:3, 1]
        face[:3, 1] = tool_pose[:3, 2]
        face[:3, 2] = tool_pose[:3, 0]
        face[:3, 3] = tool_pose[:3, 3] + self.reach_m * tool_pose[:3, 0]
        return face
