"""dirt_map learning from the localizer's particles (pose_source: particles; thesis Sec. 6.3.1, issue 14 items 2 and
6): on the simulator with the real localizer it learns what learning on the true pose learns; it keeps up with
500 particles; bad particle sets are refused and change nothing; the map is also an OccupancyGrid for RViz."""
import math
import re
import time

import numpy as np
from geometry_msgs.msg import Pose, PoseArray, PoseWithCovarianceStamped
from nav_msgs.msg import OccupancyGrid
from rclpy.qos import QoSProfile, ReliabilityPolicy
from std_srvs.srv import Trigger

from cleanbot_dirt.poisson_dirt_map import PoissonDirtMap
from cleanbot_models.grid import GridGeometry
from cleanbot_msgs.msg import DirtMap, DirtSensorReading
from cleanbot_msgs.srv import ExportMap
from cleanbot_tools.qos import LATCHED
from cleanbot_tools.stamps import s_to_stamp
from cleanbot_tools.testing import wait_for
from helpers import CONFIG, start_sim_and_localizer

DEEP = QoSProfile(depth=5000, reliability=ReliabilityPolicy.RELIABLE)
GRID = GridGeometry(0.10, 80, 60)
START = (1.0, 1.0, 0.0)   # the apartment's start pose
# Two lanes whose edges (y +- 0.15 m) lie on cell borders, so that no cell is swept by half, the threshold of a
# cleaning (min_covered_fraction), where a centimetre of localisation error would decide.
ROUTE = [3.0, 1.05, 3.0, 1.55, 1.5, 1.55]


def _prior_map(path):
    """A map from an earlier run: every cell cleaned at 0 s, so this run's cleanings are samples of Eq. 6.6."""
    PoissonDirtMap(GRID, last_cleaned_s=np.zeros(GRID.shape)).save(path)


def test_learning_on_the_localizers_particles_matches_learning_on_the_true_pose(ros_graph, tmp_path):
    """sim -> localizer (500 particles) -> dirt_map (pose_source: particles), and beside it a dirt_map on the ground
    truth pose, both on the same readings of one drive: the two maps agree."""
    for name in ("particles", "truth"):
        _prior_map(tmp_path / f"{name}.npz")
    localizer = start_sim_and_localizer(ros_graph)
    learners = {
        "particles": ros_graph.start_node("cleanbot_dirt", "dirt_map", name="dirt_map",
                                          params_file=CONFIG / "dirt_map.yaml",
                                          params={"use_sim_time": True, "pose_source": "particles",
                                                  "map_file": str(tmp_path / "particles.npz")}),
        "truth": ros_graph.start_node("cleanbot_dirt", "dirt_map", "-r", "pose:=/ground_truth/pose",
                                      "-r", "dirt_map:=/dirt_map_truth", "-r", "dirt_map/grid:=/dirt_map_truth/grid",
                                      name="dirt_map_truth", params_file=CONFIG / "dirt_map.yaml",
                                      params={"use_sim_time": True, "map_file": str(tmp_path / "truth.npz")}),
    }
    probe = ros_graph.context.node("dirt_map_probe")
    maps = {"particles": [], "truth": []}
    probe.create_subscription(DirtMap, "/dirt_map", maps["particles"].append, LATCHED)
    probe.create_subscription(DirtMap, "/dirt_map_truth", maps["truth"].append, LATCHED)
    localizer.wait_for_output("map of", 30)
    # A dirt_map publishes once it has a pose: both are to learn before the robot moves. The localizer publishes
    # particles at a filter update, on the robot's motion or the first scan after an initialisation, which may
    # have come before dirt_map heard the localizer: tell the localizer its start pose (again) until it has.
    initial = probe.create_publisher(PoseWithCovarianceStamped, "/initialpose", 10)
    told = PoseWithCovarianceStamped()
    told.header.frame_id = "map"
    told.pose.pose.position.x, told.pose.pose.position.y = START[0], START[1]
    told.pose.pose.orientation.w = 1.0
    told.pose.covariance = (np.diag([0.01, 0.01, 0.0, 0.0, 0.0, 0.01])).ravel().tolist()

    def both_learning() -> bool:
        if not maps["particles"]:
            initial.publish(told)
        return bool(maps["particles"] and maps["truth"])
    ros_graph.wait_for(lambda: both_learning() or time.sleep(0.5), 60, "both dirt maps")
    drive = ros_graph.start_node("cleanbot_dirt", "path_follower", "-r", "pose:=/ground_truth/pose",
                                 params_file=CONFIG / "path_follower.yaml",
                                 params={"use_sim_time": True, "waypoints": ROUTE})
    ros_graph.wait_for(lambda: not drive.is_running(), 180, "path_follower to reach its last waypoint")
    assert drive.stop() == 0, drive.output()
    ros_graph.processes[0].stop()      # the simulator: no more readings
    for name, process in learners.items():
        assert process.stop(20.0) == 0, process.output()
        assert "Traceback" not in process.output(), name
    counted = {name: int(re.search(r"dirt map: .*, (\d+) particles counted", p.output()).group(1))
               for name, p in learners.items()}
    truth, particles = (PoissonDirtMap.load(tmp_path / f"{name}.npz") for name in ("truth", "particles"))
    sampled_truth, sampled_particles = truth.sample_count > 0, particles.sample_count > 0
    both = sampled_truth & sampled_particles
    overlap = both.sum() / (sampled_truth | sampled_particles).sum()
    dirt_difference = np.abs(truth.dirt_sum - particles.dirt_sum).sum() / truth.dirt_sum.sum()
    rate_truth, rate_particles = truth.rate_per_s()[both], particles.rate_per_s()[both]
    rate_difference = np.abs(rate_truth - rate_particles).sum() / rate_truth.sum()
    near = [_around(m.dirt_sum) for m in (truth, particles)]
    near_difference = np.abs(near[0] - near[1]).sum() / near[0].sum()
    print(f"dirt counted: {counted}; cells sampled: truth {sampled_truth.sum()}, particles "
          f"{sampled_particles.sum()}, overlap {overlap:.2f}; dirt learned: truth {truth.dirt_sum.sum():.0f}, "
          f"particles {particles.dirt_sum.sum():.0f}, cell-wise difference {dirt_difference:.2f} of the total; "
          f"rates of the cells both sampled differ by {rate_difference:.2f} of their total; the dirt within 0.15 m "
          f"of each cell by {near_difference:.2f}")
    assert sampled_truth.sum() > 60 and truth.dirt_sum.sum() > 20
    # What the particles' learner misses: the readings after the localizer's last update of the drive (the last
    # few centimetres before the robot stopped; it publishes again only when the robot moves on).
    assert counted["particles"] >= 0.9 * counted["truth"]
    assert overlap > 0.8
    # Under uncertainty part of the dirt goes to cells the unit probably missed (expected coverage below
    # min_covered_fraction), which get no sample: less dirt is learned, none is made up.
    assert 0.75 * truth.dirt_sum.sum() < particles.dirt_sum.sum() < 1.05 * truth.dirt_sum.sum()
    # A pose 2 cm off along the track alone moves 0.29 of the dirt into the next cells (10 cm cells, 3 cm of track
    # per reading; the localizer is 1-2 cm off, its particles spread by 1-3 cm): cell by cell the maps differ by
    # about that, over a few cells they agree.
    assert dirt_difference < 0.5 and rate_difference < 0.5
    assert near_difference < 0.25


def _around(cells: np.ndarray) -> np.ndarray:
    """The sum over each cell's 3 x 3 neighbourhood (0.3 m, the width of the unit)."""
    padded = np.pad(cells, 1)
    return sum(padded[1 + dr:padded.shape[0] - 1 + dr, 1 + dc:padded.shape[1] - 1 + dc]
               for dr in (-1, 0, 1) for dc in (-1, 0, 1))


class ParticleFeed:
    """Particle sets and dirt readings into a dirt_map from the test, as the localizer and the simulator send them."""

    def __init__(self, ros_graph, name: str):
        self.ros_graph, self.node = ros_graph, ros_graph.context.node(name)
        self.particles = self.node.create_publisher(PoseArray, "/particles", QoSProfile(
            depth=1000, reliability=ReliabilityPolicy.RELIABLE))
        self.readings = self.node.create_publisher(DirtSensorReading, "/dirt_sensor", DEEP)
        ros_graph.wait_for(lambda: self.particles.get_subscription_count() and self.readings.get_subscription_count(),
                           30, "dirt_map's subscriptions")
        self.sent = 0

    @staticmethod
    def cloud_msg(t, cloud, frame="map") -> PoseArray:
        msg = PoseArray()
        msg.header.stamp, msg.header.frame_id = s_to_stamp(t), frame
        poses = []
        for x, y, yaw in cloud:
            pose = Pose()
            pose.position.x, pose.position.y = float(x), float(y)
            pose.orientation.z, pose.orientation.w = math.sin(yaw / 2), math.cos(yaw / 2)
            poses.append(pose)
        msg.poses = poses
        return msg

    def drive(self, seconds, sizes=(500,), lanes=((1.0, 2.05), (7.0, 2.05), (7.0, 2.55), (1.0, 2.55)), rng=None):
        """Along the lanes' corners at 0.3 m/s: a particle set every 5 cm (the localizer's update_min_d) around the
        track, each of the next size in sizes."""
        rng = rng or np.random.default_rng(0)
        corners = np.array(lanes, float)
        along = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(corners, axis=0).T))])
        headings = np.arctan2(*np.diff(corners, axis=0).T[::-1])
        for k in range(int(seconds * 6) + 1):
            t = k / 6.0
            s = min(0.3 * t, along[-1])
            leg = min(int(np.searchsorted(along, s, side="right")) - 1, len(headings) - 1)
            track = [np.interp(s, along, corners[:, 0]), np.interp(s, along, corners[:, 1]), headings[leg]]
            spread = rng.normal(0.0, [0.01, 0.01, 0.01], (sizes[k % len(sizes)], 3))
            yield t, self.cloud_msg(t, np.array(track) + spread - spread.mean(axis=0))   # the mean on the track

    def reading(self, t, count=2):
        msg = DirtSensorReading(count=count, interval_s=0.1)
        msg.header.stamp, msg.header.frame_id = s_to_stamp(t), "base_link"
        self.readings.publish(msg)
        self.sent += 1

    def progress(self, node="dirt_map") -> tuple[int, int, str]:
        """(readings used, waiting for poses, dropped text) from an export's answer."""
        message = self.ros_graph.context.call(self.node, ExportMap, f"/{node}/export", ExportMap.Request(
            kind="dirt_map", path=str(self.ros_graph.log_dir / "progress.npz"))).message
        used, waiting = re.search(r"(\d+) dirt readings used, (\d+) waiting", message).groups()
        return int(used), int(waiting), message.split("dropped: ", 1)[1].rstrip(")")


def _start_particles_learner(ros_graph, **params):
    return ros_graph.start_node("cleanbot_dirt", "dirt_map", params_file=CONFIG / "dirt_map.yaml",
                                params={"pose_source": "particles", "publish_period_s": 0.2, **params})


def test_500_particles_at_10_hz_readings_are_learned_faster_than_real_time(ros_graph):
    process = _start_particles_learner(ros_graph)
    feed = ParticleFeed(ros_graph, "throughput_feed")
    seconds = 40.0
    sets = list(feed.drive(seconds))               # built before the clock starts: the test's own work
    readings = [round(0.1 * k, 6) for k in range(1, int(seconds * 10))]
    events = sorted([(t, 0, msg) for t, msg in sets] + [(t, 1, t) for t in readings], key=lambda e: e[:2])
    began = time.monotonic()
    for _t, kind, item in events:
        feed.particles.publish(item) if kind == 0 else feed.reading(item)
    wait_for(lambda: feed.progress()[0] == len(readings), 120, "dirt_map to use every reading",
             lambda: str(feed.progress()) + process.output())
    took = time.monotonic() - began
    assert feed.progress()[2] == "none"
    assert process.stop() == 0
    busy = float(re.search(r"handling the particles and readings took ([0-9.]+) s", process.output()).group(1))
    print(f"dirt_map learned {seconds:g} s of driving ({len(sets)} sets of 500 particles, {len(readings)} readings) "
          f"in {took:.1f} s from the first message to the last reading used ({seconds / took:.1f} x real time, "
          f"the test's publishing included); its callbacks took {busy:.2f} s ({seconds / busy:.0f} x real time)")
    assert took < seconds and busy < 0.5 * seconds


def test_bad_particle_sets_are_refused_change_nothing_and_the_view_shows_the_lane(ros_graph, tmp_path):
    process = _start_particles_learner(ros_graph, view_max_dirt=0.0)
    feed = ParticleFeed(ros_graph, "hostile_particle_feed")
    bad = {  # stamp: a set that, were it taken, would move the robot 3 m away or poison the mean
        0.25: ParticleFeed.cloud_msg(0.25, []),
        0.75: ParticleFeed.cloud_msg(0.75, [(1.2, 2.05, 0.0), (math.nan, 2.05, 0.0)]),
        1.25: ParticleFeed.cloud_msg(1.25, [(1.4, 5.05, 0.0)] * 10, frame="odom"),
        1.75: ParticleFeed.cloud_msg(1.75, [(1.5, 5.05, 0.0)] * 10, frame=""),
        2.25: ParticleFeed.cloud_msg(2.25, [(1.7, 2.05, 0.0), (1.7, math.inf, 0.0)]),
    }
    # Sets of any size (1, 7, 500) are taken as they come.
    good = list(feed.drive(3.0, sizes=(1, 7, 500)))
    events = sorted([(t, 0, m) for t, m in good] + [(t, 0, m) for t, m in bad.items()] +
                    [(round(0.1 * k, 6), 1, None) for k in range(1, 30)], key=lambda e: (e[0], e[1]))
    for t, kind, msg in events:
        feed.particles.publish(msg) if kind == 0 else feed.reading(t)
    wait_for(lambda: feed.progress()[0] == feed.sent, 30, "dirt_map to use every good reading",
             lambda: str(feed.progress()) + process.output())
    assert feed.progress()[2] == "bad particle set 3, particles in another frame 2"
    for reason in ("bad particle set: ignored the particle set at 0.250 s: 0 particles: a particle set needs at "
                   "least one particle", "particles in another frame: ignored the particle set at 1.250 s: "
                   "particles in frame 'odom', the dirt map is in 'map'"):
        process.wait_for_output(reason, 10)
    assert process.is_running()

    assert feed.ros_graph.context.call(feed.node, Trigger, "/dirt_map/end_traversal", Trigger.Request()).success
    views = []
    feed.node.create_subscription(OccupancyGrid, "/dirt_map/grid", views.append, LATCHED)   # a late RViz
    # the latched view, or the one the closing of the traversal publishes after it (a loaded CI machine once gave the
    # probe a view without the lane's last two cells, which the exported map below had)
    def lane_in_view() -> bool:
        if not views:
            return False
        cells = np.array(views[-1].data, np.int8).reshape(views[-1].info.height, views[-1].info.width)
        return bool((cells[20, 11:18] >= 0).all())
    wait_for(lambda: views, 10, "the latched dirt-map view")
    wait_for(lane_in_view, 10, "a dirt-map view with the lane")
    assert feed.ros_graph.context.call(feed.node, ExportMap, "/dirt_map/export", ExportMap.Request(
        kind="dirt_map", path=str(tmp_path / "map.npz"))).success
    cleaned = np.isfinite(PoissonDirtMap.load(tmp_path / "map.npz").last_cleaned_s)
    rows, cols = np.nonzero(cleaned)
    assert set(rows) <= {19, 20, 21} and cols.min() >= 9 and cols.max() <= 20   # the lane, nothing 3 m away
    assert cleaned[20, 11:18].all()
    view = views[-1]
    cells = np.array(view.data, np.int8).reshape(view.info.height, view.info.width)
    assert view.header.frame_id == "map" and (view.info.width, view.info.height) == (80, 60)
    assert view.info.resolution == np.float32(0.10)
    assert (cells[:15] == -1).all() and (cells[30:] == -1).all() and (cells[20, 11:18] >= 0).all()
    assert cells.max() <= 100
    assert "Traceback" not in process.output()
    assert process.stop() == 0


def test_a_pose_source_that_is_neither_pose_nor_particles_is_refused_at_start(ros_graph):
    process = ros_graph.start_node("cleanbot_dirt", "dirt_map", params_file=CONFIG / "dirt_map.yaml",
                                   params={"pose_source": "amcl"})
    wait_for(lambda: not process.is_running(), 30, "dirt_map to refuse its parameters")
    assert process.stop() == 2
    assert "parameter 'pose_source' must be 'pose' or 'particles', not 'amcl'" in process.output()
    assert "Traceback" not in process.output()
