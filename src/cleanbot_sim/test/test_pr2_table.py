"""The PR2 stand-in and the ch. 5 table, in-process: limits, execution, IK, wiping, what the head camera sees, and
the table's ground truth."""
import threading

import numpy as np
import pytest
import rclpy
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, ReliabilityPolicy

from cleanbot_models.scenario import TableSetup, find_scenario
from cleanbot_sim.manipulation import ManipulationSimulation
from cleanbot_sim.nodes.pr2_io import Pr2Interface, table_paint_grid
from cleanbot_sim.pr2 import RIGHT_ARM_JOINTS, TrajectoryRejected
from cleanbot_sim.table_surface import PAINT, TableSurface
from cleanbot_tools.stamps import s_to_stamp


@pytest.fixture(scope="module")
def sim():
    s = ManipulationSimulation(find_scenario("table"))
    yield s
    s.close()


def _pixel_of(sim, xyz):
    camera = sim.pr2.head_camera_pose()
    k = sim.config.camera
    optical = np.linalg.inv(camera) @ np.array([*xyz, 1.0])
    return k.project(optical[:3])[0]


def test_the_head_camera_sees_each_cells_colour_class(sim):
    rgb, depth = sim.render()
    xs, ys = sim.table.cell_centres()
    colors = sim.table.colors.astype(float)
    seen, agree = np.zeros(sim.table.classes.shape, bool), np.zeros(sim.table.classes.shape, bool)
    for r in range(sim.table.rows):
        for c in range(sim.table.cols):
            u, v = _pixel_of(sim, (xs[r, c], ys[r, c], sim.table.setup.top_z))
            if not (0 <= u < rgb.shape[1] and 0 <= v < rgb.shape[0]):
                continue
            pixel = rgb[int(round(v)), int(round(u))].astype(float)
            seen[r, c] = True
            agree[r, c] = np.argmin(np.linalg.norm(colors - pixel, axis=1)) == sim.table.classes[r, c]
    paint = seen & (sim.table.classes == PAINT)
    assert seen.sum() > 500 and paint.sum() > 20
    # Every cell shows its own class at its centre; a mirrored or shifted texture fails the paint cells.
    assert agree[seen].mean() > 0.98 and agree[paint].mean() > 0.95


def test_joint_limit_and_speed_violations_are_rejected_with_the_reason(sim):
    start = sim.pr2.arm_positions()
    bad = start.copy()
    bad[3] = 0.5   # elbow flex must stay in [-2.32, 0]
    with pytest.raises(TrajectoryRejected, match=r"r_elbow_flex_joint = 0.5000 rad is outside its limits"):
        sim.pr2.validate(RIGHT_ARM_JOINTS, [2.0], [bad])
    fast = start.copy()
    fast[0] += 1.0
    with pytest.raises(
        TrajectoryRejected, match=r"r_shoulder_pan_joint would move at 10.000 rad/s, above its limit of 2.088"
    ):
        sim.pr2.validate(RIGHT_ARM_JOINTS, [0.1], [fast])
    with pytest.raises(TrajectoryRejected, match="exactly the right-arm joints"):
        sim.pr2.validate(["l_elbow_flex_joint"] * 7, [1.0], [start])
    with pytest.raises(TrajectoryRejected, match="strictly increasing"):
        sim.pr2.validate(RIGHT_ARM_JOINTS, [1.0, 1.0], [start, start])


def test_a_valid_trajectory_is_followed_to_its_last_point(sim):
    start = sim.pr2.arm_positions()
    goal = start + np.array([0.3, 0.1, -0.2, 0.2, 0.5, 0.2, -0.4])
    names = list(reversed(RIGHT_ARM_JOINTS))   # any joint order is accepted
    trajectory = sim.pr2.validate(names, [1.0, 2.0], [((start + goal) / 2)[::-1], goal[::-1]])
    sim.pr2.start(trajectory, sim.time_s)
    midway = None
    while sim.pr2.moving:
        sim.step()
        if midway is None and sim.pr2._trajectory is not None and sim.time_s >= sim.pr2._trajectory_start_s + 1.0:
            midway = sim.pr2.arm_positions()
    assert np.allclose(sim.pr2.arm_positions(), goal, atol=1e-6)
    assert np.allclose(midway, (start + goal) / 2, atol=0.05)
    sim.pr2.start(sim.pr2.validate(RIGHT_ARM_JOINTS, [2.0], [start]), sim.time_s)
    while sim.pr2.moving:
        sim.step()


def _tool_over(sim, x, y, height):
    q = sim.pr2.inverse_kinematics(sim.tool_target_over(x, y, height))
    assert q is not None, (x, y, height)
    return q


def test_wiping_a_painted_cell_changes_its_class_and_the_next_image(sim):
    xs, ys = sim.table.cell_centres()
    paint = np.argwhere(sim.table.classes == PAINT)
    reach = np.hypot(xs[paint[:, 0], paint[:, 1]] - 0.55, ys[paint[:, 0], paint[:, 1]] + 0.2)
    r, c = paint[np.argmin(reach)]
    x, y = xs[r, c], ys[r, c]
    sim.table.p_change[PAINT] = 1.0
    start = sim.pr2.arm_positions()
    u, v = _pixel_of(sim, (x, y, sim.table.setup.top_z))
    before = sim.render()[0][int(round(v)), int(round(u))].astype(int)
    assert np.linalg.norm(before - sim.table.setup.paint_color) < 40
    above, down = _tool_over(sim, x, y, 0.05), _tool_over(sim, x, y, 0.0)
    points = [above, down, above, start]
    times = np.cumsum([2.0, 1.0, 1.0, 2.0])
    sim.pr2.start(sim.pr2.validate(RIGHT_ARM_JOINTS, times, points), sim.time_s)
    while sim.pr2.moving:
        sim.step()
    assert sim.table.classes[r, c] == sim.table.cloth[r, c]
    assert sim.changed_cells >= 1
    after = sim.render()[0][int(round(v)), int(round(u))].astype(int)
    cloth = sim.table.colors[sim.table.cloth[r, c]].astype(int)
    assert np.linalg.norm(after - cloth) < 40, (before, after)


def test_the_objects_scenario_shows_the_chair_and_the_car_where_they_stand():
    sim = ManipulationSimulation(find_scenario("objects"))
    try:
        assert sim.table is None and {p.name for p in sim.scenario.objects} >= {"chair_seat", "car_body"}
        rgb, depth = sim.render()
        camera = sim.pr2.head_camera_pose()
        k = sim.config.camera
        for name in ("chair_seat", "car_cabin"):
            part = next(p for p in sim.scenario.objects if p.name == name)
            top = np.array([*part.center[:2], part.center[2] + part.size[2] / 2, 1.0])
            optical = np.linalg.inv(camera) @ top
            u, v = (int(round(x)) for x in k.project(optical[:3])[0])
            assert 0 <= u < k.width and 0 <= v < k.height, name
            assert abs(depth[v, u] - optical[2]) < 0.02, name          # the camera sees that surface there
            assert np.linalg.norm(rgb[v, u].astype(float) - np.array(part.rgb) * 255) < 60, name
    finally:
        sim.close()


def _painted(grid) -> np.ndarray:
    return np.array(grid.data, dtype=np.int8).reshape(grid.info.height, grid.info.width) == 100


def test_the_ground_truth_grid_holds_one_cell_per_table_cell_and_follows_a_wipe():
    # 22 x 24 cells of about 2.04 cm: the size is not a whole number of the nominal 2 cm cells.
    table = TableSurface(TableSetup(center_xy=(0.52, -0.2), size_xy=(0.45, 0.49), cell_size_m=0.02, seed=1))
    grid = table_paint_grid(table, s_to_stamp(1.5))
    s = table.setup
    assert (grid.info.width, grid.info.height) == (table.cols, table.rows) and grid.header.frame_id == "map"
    assert grid.header.stamp.sec == 1 and grid.header.stamp.nanosec == 500_000_000
    origin = grid.info.origin.position
    assert np.allclose((origin.x, origin.y, origin.z),
                       (s.center_xy[0] - s.size_xy[0] / 2, s.center_xy[1] - s.size_xy[1] / 2, s.top_z))
    # The grid's cells are the surface's (size / cols), not cells of the nominal cell_size_m.
    xs, _ = table.cell_centres()
    assert np.allclose(origin.x + (np.arange(table.cols) + 0.5) * grid.info.resolution, xs[0])
    assert set(grid.data) == {0, 100}
    assert np.array_equal(_painted(grid), table.classes == PAINT) and _painted(grid).sum() > 20
    table.p_change[PAINT] = 1.0
    left = np.arange(table.cols)[None, :].repeat(table.rows, axis=0) < table.cols // 2
    assert (left & (table.classes == PAINT)).any()
    table.wipe(left)
    after = _painted(table_paint_grid(table, s_to_stamp(2.0)))
    assert after.sum() == (table.classes == PAINT).sum() < _painted(grid).sum()
    assert not after[left].any()


def test_a_table_whose_size_is_whole_cells_has_the_cell_size_as_resolution():
    table = TableSurface(TableSetup(size_xy=(0.8, 0.6), cell_size_m=0.02))
    grid = table_paint_grid(table, s_to_stamp(0.0))
    assert (grid.info.width, grid.info.height) == (40, 30) and grid.info.resolution == pytest.approx(0.02)


class _RecordingNode(Node):
    """The sim node's part Pr2Interface uses: its lock, and send, here recording what is sent."""

    def __init__(self, context):
        super().__init__("pr2_io_probe", context=context)
        self.lock, self.sent = threading.Lock(), []

    def send(self, publisher, message) -> None:
        publisher.publish(message)
        self.sent.append((publisher.topic_name, message))


def test_the_sim_publishes_the_table_paint_latched_at_start_and_again_after_each_change(ros_domain_id):
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=ros_domain_id)
    sim = ManipulationSimulation(find_scenario("table"))
    node = _RecordingNode(context)
    try:
        interface = Pr2Interface(node, sim, {})
        grids = [m for topic, m in node.sent if topic.endswith("ground_truth/table_paint")]
        assert len(grids) == 1 and _painted(grids[0]).sum() == (sim.table.classes == PAINT).sum()
        publisher = next(p for p in node.publishers if p.topic_name.endswith("ground_truth/table_paint"))
        qos = publisher.qos_profile
        assert (qos.durability, qos.reliability, qos.depth) == (DurabilityPolicy.TRANSIENT_LOCAL,
                                                                ReliabilityPolicy.RELIABLE, 1)
        interface.step()                  # nothing changed: nothing sent
        assert sum(topic.endswith("table_paint") for topic, _ in node.sent) == 1
        sim.table.p_change[PAINT] = 1.0
        sim.table.wipe(sim.table.classes == PAINT)
        interface.step()
        grids = [m for topic, m in node.sent if topic.endswith("ground_truth/table_paint")]
        assert len(grids) == 2 and not _painted(grids[-1]).any()
    finally:
        node.destroy_node()
        sim.close()
        rclpy.try_shutdown(context=context)
