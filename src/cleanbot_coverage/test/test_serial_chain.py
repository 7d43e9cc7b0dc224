"""The compiled chain kinematics against pinocchio on the real PR2 model, and its refusal of other models."""
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from scipy.spatial.transform import Rotation

from cleanbot_coverage.arm_kinematics import Pr2RightArm
from cleanbot_coverage.serial_chain import SerialChain, rotation_log
from cleanbot_models.pr2 import pr2_urdf
from cleanbot_models.scenario import load_scenario

CONFIG = Path(__file__).resolve().parents[3] / "config" / "scenarios"


@pytest.fixture(scope="module")
def arm():
    setup = load_scenario("objects", [CONFIG]).pr2
    return Pr2RightArm(setup.base_xy_yaw, setup.torso_m)


def test_batched_forward_kinematics_is_pinocchios(arm):
    rng = np.random.default_rng(4)
    rows = np.array([arm.random_configuration(rng) for _ in range(50)])
    poses = arm.forward(rows)
    for q, pose in zip(rows, poses):
        pin.framesForwardKinematics(arm.model, arm.data, arm._pin_configuration(q))
        expected = arm.world_from_base @ arm.data.oMf[arm._frame].homogeneous
        np.testing.assert_allclose(pose, expected, atol=1e-12)
    np.testing.assert_allclose(arm.forward(rows[0]), poses[0], atol=0)


@pytest.mark.parametrize("rotation_vector", [
    [0.3, -0.2, 0.9], [1e-9, 0.0, 0.0], [0.0, 0.0, 0.0],
    list(np.array([1.0, 2.0, -3.0]) / np.sqrt(14) * (np.pi - 1e-6)),   # close to a half turn
    [0.0, np.pi - 1e-9, 0.0], [np.pi, 0.0, 0.0]])
def test_rotation_log_is_pinocchios_log3_also_near_a_half_turn(rotation_vector):
    matrix = Rotation.from_rotvec(rotation_vector).as_matrix()
    out = np.empty(3)
    rotation_log(matrix, out)
    assert np.allclose(Rotation.from_rotvec(out).as_matrix(), matrix, atol=1e-9)
    # acos resolves an angle next to pi only to about sqrt(machine epsilon); the IK tolerance is 1e-3 rad.
    assert np.linalg.norm(out) == pytest.approx(np.linalg.norm(pin.log3(matrix)), abs=1e-7)


def test_a_model_that_is_not_one_revolute_chain_is_refused():
    full = pin.buildModelFromUrdf(str(pr2_urdf()))   # the whole PR2: a tree, with prismatic joints
    with pytest.raises(ValueError, match="serial chain"):
        SerialChain.from_pinocchio(full, full.getFrameId("r_gripper_tool_frame"))
    prismatic = pin.Model()
    joint = prismatic.addJoint(0, pin.JointModelPX(), pin.SE3.Identity(), "slide")
    frame = prismatic.addFrame(pin.Frame("tool", joint, 0, pin.SE3.Identity(), pin.FrameType.OP_FRAME))
    with pytest.raises(ValueError, match="revolute"):
        SerialChain.from_pinocchio(prismatic, frame)
