"""dirt_map as a real process: every reading is paired with the poses of its interval, a pose jump is a gap, the
learned map survives an unwritable file, and runs of the main graph are repeatable and accumulate (Eq. 6.6)."""
import math
import re

import numpy as np
from geometry_msgs.msg import PoseStamped
from rclpy.qos import QoSProfile, ReliabilityPolicy
from std_srvs.srv import Trigger

from cleanbot_dirt.poisson_dirt_map import PoissonDirtMap
from cleanbot_models.grid import GridGeometry
from cleanbot_msgs.msg import DirtSensorReading
from cleanbot_msgs.srv import ExportMap
from cleanbot_tools.stamps import s_to_stamp
from cleanbot_tools.testing import wait_for
from helpers import CLEANBOT, CONFIG

DEEP = QoSProfile(depth=5000, reliability=ReliabilityPolicy.RELIABLE)
GRID = GridGeometry(0.10, 80, 60)


class Feed:
    """Poses and dirt readings into a dirt_map from the test, as the simulator or a robot would send them."""

    def __init__(self, ros_graph, name: str):
        self.node = ros_graph.context.node(name)
        self.ros_graph = ros_graph
        self.poses = self.node.create_publisher(PoseStamped, "/pose", DEEP)
        self.readings = self.node.create_publisher(DirtSensorReading, "/dirt_sensor", DEEP)
        ros_graph.wait_for(lambda: self.poses.get_subscription_count() and self.readings.get_subscription_count(),
                           30, "dirt_map's subscriptions")

    def pose(self, t, x, y, yaw=0.0, frame="map"):
        msg = PoseStamped()
        msg.header.stamp, msg.header.frame_id = s_to_stamp(t), frame
        msg.pose.position.x, msg.pose.position.y = float(x), float(y)
        msg.pose.orientation.z, msg.pose.orientation.w = math.sin(yaw / 2), math.cos(yaw / 2)
        self.poses.publish(msg)

    def reading(self, t, interval_s, count):
        msg = DirtSensorReading(count=int(count), interval_s=float(interval_s))
        msg.header.stamp, msg.header.frame_id = s_to_stamp(t), "base_link"
        self.readings.publish(msg)

    def export(self, path="") -> ExportMap.Response:
        return self.ros_graph.context.call(self.node, ExportMap, "/dirt_map/export",
                                           ExportMap.Request(kind="dirt_map", path=str(path)))

    def progress(self) -> tuple[int, str]:
        """(readings used, dropped text) as the node reports them with an export to /dev/null's neighbour."""
        message = self.export(self.ros_graph.log_dir / "progress.npz").message
        used = int(re.search(r"(\d+) dirt readings used", message).group(1))
        return used, message.split("dropped: ", 1)[1].rstrip(")")

    def wait_until_handled(self, readings: int, timeout_s=60.0):
        def handled():
            used, dropped = self.progress()
            return used + sum(int(n) for n in re.findall(r" (\d+)(?:,|$)", dropped)) >= readings
        wait_for(handled, timeout_s, f"dirt_map to handle {readings} readings")

    def end_traversal(self):
        return self.ros_graph.context.call(self.node, Trigger, "/dirt_map/end_traversal", Trigger.Request())


def _start_dirt_map(ros_graph, name="dirt_map", **params):
    return ros_graph.start_node("cleanbot_dirt", "dirt_map", name=name, params_file=CONFIG / "dirt_map.yaml",
                                params={"publish_period_s": 0.2, **params})


def _line(t0, x0, y, seconds, speed=0.3, rate_hz=50.0):
    return [(t0 + k / rate_hz, x0 + speed * k / rate_hz, y) for k in range(1, int(seconds * rate_hz) + 1)]


def test_a_pose_jump_across_the_map_is_a_gap_and_bad_readings_are_reported(ros_graph, tmp_path):
    process = _start_dirt_map(ros_graph)
    feed = Feed(ros_graph, "jump_feed")
    # Along y = 1.05 for 2 s, then the pose jumps to y = 4.05 (a relocalisation) and goes on for 2 s.
    poses = _line(0.0, 1.0, 1.05, 2.0) + [(t, x, 4.05) for t, x, _ in _line(2.0, 1.6, 0.0, 2.0)]
    for t, x, y in poses:
        feed.pose(t, x, y)
    for k in range(1, 41):
        feed.reading(0.1 * k, 0.1, 2)
    feed.reading(4.05, float("nan"), 3)
    feed.reading(4.06, -0.5, 3)
    feed.wait_until_handled(42)
    assert feed.end_traversal().success
    assert feed.export(tmp_path / "map.npz").success
    cleaned = np.isfinite(PoissonDirtMap.load(tmp_path / "map.npz").last_cleaned_s)
    rows = np.flatnonzero(cleaned.any(axis=1))
    assert set(rows) <= {9, 10, 11, 39, 40, 41}, rows        # the two lanes, nothing swept between them
    assert cleaned[10].sum() >= 5 and cleaned[40].sum() >= 5
    process.wait_for_output("pose jump: dropped the reading at 2.100 s (a gap: no cells cleaned)", 10)
    process.wait_for_output("interval_s nan is not a positive number", 10)
    used, dropped = feed.progress()
    assert used == 39 and dropped == "bad interval 2, pose jump 1"


def _stream(seed: int):
    """A robot driving three lanes through the kitchen at 0.3 m/s, poses at 50 Hz, a dirt reading every 0.1 s,
    from 600 s on."""
    corners = [(5.3, 1.05), (7.7, 1.05), (7.7, 1.35), (5.3, 1.35), (5.3, 1.65), (7.7, 1.65)]
    points = [(*corners[0], 0.0)]
    for a, b in zip(corners, corners[1:]):
        a, b = np.array(a), np.array(b)
        steps = int(round(np.linalg.norm(b - a) / 0.006))
        yaw = math.atan2(b[1] - a[1], b[0] - a[0])    # facing where it drives, as a robot does
        points += [(*(a + (b - a) * k / steps), yaw) for k in range(1, steps + 1)]
    poses = [(round(600.0 + 0.02 * (k + 1), 6), *p) for k, p in enumerate(points)]
    rng = np.random.default_rng(seed)
    readings = [(round(600.0 + 0.1 * k, 6), 0.1, int(c)) for k, c in
                enumerate(rng.poisson(3.0, int((poses[-1][0] - 600.0) / 0.1 + 1e-6)), start=1)]
    return poses, readings


def _prior_map(path):
    """A map from an earlier run: every cell cleaned at 0 s, so this run's cleanings are samples of Eq. 6.6."""
    PoissonDirtMap(GRID, last_cleaned_s=np.zeros(GRID.shape)).save(path)


def _learn(ros_graph, tmp_path, name, order):
    map_file = tmp_path / f"{name}.npz"
    _prior_map(map_file)
    process = _start_dirt_map(ros_graph, name="dirt_map", map_file=str(map_file))
    feed = Feed(ros_graph, f"{name}_feed")
    poses, readings = _stream(seed=7)
    if order == "interleaved":     # as a simulator sends them, in one burst
        events = sorted([(p[0], 0, p) for p in poses] + [(r[0], 1, r) for r in readings])
        for _t, kind, item in events:
            (feed.pose if kind == 0 else feed.reading)(*item)
    else:                          # every reading before any pose: the pose stream far behind
        for r in readings:
            feed.reading(*r)
        for p in poses:
            feed.pose(*p)
    feed.wait_until_handled(len(readings))
    used, dropped = feed.progress()
    assert feed.end_traversal().success
    assert process.stop() == 0
    return used, dropped, len(readings), PoissonDirtMap.load(map_file)


def test_the_map_depends_on_the_messages_alone_and_loses_none_of_them(ros_graph, tmp_path):
    results = [_learn(ros_graph, tmp_path, name, order)
               for name, order in (("a", "interleaved"), ("b", "readings first"))]
    for used, dropped, sent, _map in results:
        assert (used, dropped) == (sent, "none")
    (_, _, _, a), (_, _, _, b) = results
    assert a.sample_count.sum() > 150
    for field in ("dirt_sum", "exposure_s", "last_cleaned_s", "sample_count"):
        assert np.array_equal(getattr(a, field), getattr(b, field), equal_nan=True), field


def test_an_unwritable_export_is_refused_and_an_unwritable_map_file_falls_back(ros_graph, tmp_path):
    blocker = tmp_path / "a_file"
    blocker.write_text("not a folder")
    process = _start_dirt_map(ros_graph, map_file=str(blocker / "map.npz"))
    process.wait_for_output("is not writable; at exit the map goes to a fallback file", 20)
    feed = Feed(ros_graph, "export_feed")
    for t, x, y in _line(0.0, 1.0, 1.05, 1.0):
        feed.pose(t, x, y)
    for k in range(1, 11):
        feed.reading(0.1 * k, 0.1, 1)
    feed.wait_until_handled(10)
    for path in (blocker / "map.npz", tmp_path, "/proc/cleanbot_dirt_map.npz"):
        response = feed.export(path)
        assert not response.success and "cannot write" in response.message, path
        assert process.is_running()
    assert feed.export(tmp_path / "good.npz").success                # the node lives and the next export works
    assert feed.end_traversal().success
    assert process.stop() == 0
    saved = re.search(r"saved the dirt map to (\S+) instead", process.output())
    assert saved, process.output()
    fallback = PoissonDirtMap.load(saved.group(1))
    assert str(ros_graph.log_dir) in saved.group(1)
    assert np.isfinite(fallback.last_cleaned_s).sum() >= 3           # what the run learned is kept


def _main_graph(tmp_path, name: str, seed: int) -> str:
    """The main graph's shape on a short route: sim (lock-step, world carried over) + dirt_map + path_follower."""
    graph = tmp_path / f"{name}.yaml"
    graph.write_text(f"""
nodes:
  - name: sim
    package: cleanbot_sim
    executable: sim
    parameters: [{CONFIG / 'sim.yaml'}, {{real_time_factor: 8.0, seed: {seed}, odom_alpha1: 0.01, scan_rate_hz: 0.0,
                 world_state_file: {tmp_path / name}_world.npz, resume_after_s: 3600.0, lock_step_period_s: 0.05,
                 wait_for_subscribers: "dirt_sensor ground_truth/pose:2"}}]
  - name: dirt_map
    package: cleanbot_dirt
    executable: dirt_map
    parameters: [{CONFIG / 'dirt_map.yaml'}, {{use_sim_time: true, map_file: {tmp_path / name}_map.npz}}]
    remappings: {{pose: /ground_truth/pose}}
  - name: path_follower
    package: cleanbot_dirt
    executable: path_follower
    parameters: [{CONFIG / 'path_follower.yaml'}, {{use_sim_time: true, lock_step: true, control_rate_hz: 20.0,
                 waypoints: [4.0, 1.0, 4.0, 1.45, 6.5, 1.45, 6.5, 1.9, 5.6, 1.9]}}]
    remappings: {{pose: /ground_truth/pose}}
""")
    return str(graph)


def _launch(ros_graph, graph: str) -> str:
    launcher = ros_graph.start_command("launch", [str(CLEANBOT), "launch", graph, "--timeout", "240"])
    wait_for(lambda: not launcher.is_running(), 280, "the graph to finish", launcher.output)
    assert launcher.process.returncode == 0, launcher.output()
    return launcher.output()


def test_runs_with_one_seed_are_identical_and_runs_on_one_file_accumulate(ros_graph, tmp_path):
    first = _launch(ros_graph, _main_graph(tmp_path, "a", seed=3))
    _launch(ros_graph, _main_graph(tmp_path, "b", seed=3))
    a, b = PoissonDirtMap.load(tmp_path / "a_map.npz"), PoissonDirtMap.load(tmp_path / "b_map.npz")
    assert "dropped: none" in first and "readings lost" not in first
    cleaned = np.isfinite(a.last_cleaned_s)
    assert cleaned.sum() > 80
    for field in ("dirt_sum", "exposure_s", "last_cleaned_s", "sample_count"):
        assert np.array_equal(getattr(a, field), getattr(b, field), equal_nan=True), field

    second = _launch(ros_graph, _main_graph(tmp_path, "a", seed=3))   # the same files: the world goes on
    assert "resumed the world" in second and "does not continue the map's" not in second
    again = PoissonDirtMap.load(tmp_path / "a_map.npz")
    sampled = again.sample_count > 0
    assert sampled.sum() > 0.9 * cleaned.sum()
    # Eq. 6.6 over both runs: each sample's interval reaches from the first run's cleaning to the second's.
    assert np.allclose(again.exposure_s[sampled], again.last_cleaned_s[sampled] - a.last_cleaned_s[sampled])
    assert np.all(again.exposure_s[sampled] > 3600.0)
    xs, _ys = GRID.cell_centres()
    kitchen = again.rate_per_s()[sampled & (xs > 5.1)] * 3600.0     # truly 20 particles/h, 0.5 in the living room
    living = again.rate_per_s()[sampled & (xs < 4.9)] * 3600.0
    assert kitchen.size > 30 and 10.0 < np.median(kitchen) < 30.0
    assert np.median(living) < 2.0


def test_a_restarted_dirt_map_goes_on_from_its_file_with_the_same_estimates(ros_graph, tmp_path):
    from rclpy.qos import DurabilityPolicy

    from cleanbot_msgs.msg import DirtMap

    map_file = tmp_path / "map.npz"
    _prior_map(map_file)
    first = _start_dirt_map(ros_graph, map_file=str(map_file))
    feed = Feed(ros_graph, "restart_feed")
    poses, readings = _stream(seed=5)
    for p in poses:
        feed.pose(*p)
    for r in readings:
        feed.reading(*r)
    feed.wait_until_handled(len(readings))
    assert feed.end_traversal().success
    assert first.stop() == 0
    saved = PoissonDirtMap.load(map_file)
    assert saved.sample_count.sum() > 150

    second = _start_dirt_map(ros_graph, map_file=str(map_file))
    second.wait_for_output(f"loaded dirt map from {map_file}: {saved.observed_cells()} cells learned from "
                           f"{saved.sample_count.sum()} samples", 20)
    maps = []
    feed.node.create_subscription(DirtMap, "/dirt_map", maps.append, QoSProfile(
        depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL, reliability=ReliabilityPolicy.RELIABLE))
    assert feed.export(tmp_path / "restarted.npz").success
    restarted = PoissonDirtMap.load(tmp_path / "restarted.npz")
    for field in ("dirt_sum", "exposure_s", "last_cleaned_s", "sample_count"):
        assert np.array_equal(getattr(saved, field), getattr(restarted, field), equal_nan=True), field
    assert restarted.time_s == saved.time_s and np.array_equal(restarted.rate_per_s(), saved.rate_per_s())
    # What it publishes (once it has a pose) holds the same rates, and a stop without new input leaves the file so.
    feed.pose(poses[-1][0] + 1.0, *poses[-1][1:])
    wait_for(lambda: maps, 20, "the restarted node's dirt map")
    assert np.array_equal(np.asarray(maps[-1].rate_per_s), saved.rate_per_s().astype(np.float32).ravel())
    assert second.stop() == 0
    again = PoissonDirtMap.load(map_file)
    for field in ("dirt_sum", "exposure_s", "last_cleaned_s", "sample_count"):
        assert np.array_equal(getattr(saved, field), getattr(again, field), equal_nan=True), field


def test_a_corrupt_map_file_is_reported_and_not_overwritten(ros_graph, tmp_path):
    map_file = tmp_path / "map.npz"
    _prior_map(map_file)
    for content, why in ((b"not a dirt map", "it is not a .npz archive"),
                         (map_file.read_bytes()[:400], "cannot be read")):      # cut off mid-write by another tool
        map_file.write_bytes(content)
        process = _start_dirt_map(ros_graph, map_file=str(map_file))
        wait_for(lambda p=process: not p.is_running(), 30, "dirt_map to refuse its map file", process.output)
        assert process.stop() == 2, process.output()
        assert f"dirt map file '{map_file}' cannot be read" in process.output() and why in process.output()
        assert "Traceback" not in process.output()
        assert map_file.read_bytes() == content
