"""The arm-link collision check (coal on the URDF's meshes) against pinocchio's placements and pybullet's verdict."""
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from cleanbot_coverage.arm_collision import ARM_LINK_PREFIXES, ArmCollision
from cleanbot_coverage.arm_kinematics import Pr2RightArm
from cleanbot_coverage.collision_scene import CollisionScene
from cleanbot_coverage.serial_chain import link_poses_near_boxes
from cleanbot_models.pr2 import pr2_urdf
from cleanbot_models.scenario import load_scenario
from cleanbot_sim.bullet import pybullet as p
from cleanbot_sim.manipulation import ManipulationSimulation

CONFIG = Path(__file__).resolve().parents[3] / "config" / "scenarios"


@pytest.fixture(scope="module")
def setup():
    scenario = load_scenario("objects", [CONFIG])
    arm = Pr2RightArm(scenario.pr2.base_xy_yaw, scenario.pr2.torso_m)
    return scenario, arm, ArmCollision(arm, CollisionScene.from_scenario(scenario))


def _configurations_near_the_objects(arm, count, seed):
    """Random in-limit configurations whose sponge is within 30 cm of the chair or the toy car."""
    rng, found = np.random.default_rng(seed), []
    while len(found) < count:
        q = arm.random_configuration(rng)
        tip = arm.forward(q)[:3, 3]
        if 0.3 < tip[0] < 1.0 and -0.8 < tip[1] < 0.5 and 0.3 < tip[2] < 1.1:
            found.append(q)
    return np.array(found)


def test_compiled_link_placements_are_pinocchios(setup):
    _, arm, check = setup
    urdf = pr2_urdf()
    geometry = pin.buildGeomFromUrdf(arm.model, str(urdf), pin.COLLISION, package_dirs=[str(urdf.parents[4])])
    data = geometry.createData()
    chain, scene = arm._chain, check.scene
    for q in _configurations_near_the_objects(arm, 10, seed=1):
        pin.updateGeometryPlacements(arm.model, arm.data, geometry, data, arm._pin_configuration(q))
        poses = np.empty((len(check.links), 4, 4))
        near = np.zeros((len(check.links), len(scene.names)), np.bool_)
        link_poses_near_boxes(q, chain.placement_rotation, chain.placement_translation, chain.axis,
                              arm.world_from_base, check._link_joint, check._link_placement, check._centres,
                              check._radii, scene.box_low, scene.box_high, poses, near)
        for link, pose in zip(check.links, poses):
            expected = arm.world_from_base @ data.oMg[geometry.getGeometryId(link.name)].homogeneous
            np.testing.assert_allclose(pose, expected, atol=1e-12)


def test_verdicts_agree_with_pybullet_on_the_simulators_meshes(setup):
    scenario, arm, check = setup
    sim = ManipulationSimulation(scenario)
    try:
        client, robot = sim.world.client, sim.pr2.body
        links = [j for j in range(p.getNumJoints(robot, physicsClientId=client))
                 if p.getJointInfo(robot, j, physicsClientId=client)[12].decode().startswith(ARM_LINK_PREFIXES)]
        bodies = [b for b in range(p.getNumBodies(physicsClientId=client)) if b != robot]
        rows = _configurations_near_the_objects(arm, 300, seed=2)
        ours = check.colliding_mask(rows)
        theirs = []
        for q in rows:
            sim.pr2.set_arm(q)
            theirs.append(any(p.getClosestPoints(robot, body, 0.0, linkIndexA=link, physicsClientId=client)
                              for body in bodies for link in links))
        theirs = np.array(theirs)
    finally:
        sim.close()
    assert 20 < theirs.sum() < 280          # the sample holds both verdicts
    assert np.mean(ours == theirs) >= 0.97, (ours.sum(), theirs.sum(), int((ours != theirs).sum()))
