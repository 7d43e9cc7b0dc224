import math

import numpy as np
import pytest

from cleanbot_dirt.sensor_paths import (
    BAD_COUNT,
    BAD_INTERVAL,
    BAD_POSE,
    BAD_STAMP,
    NO_MOTION,
    OVERLAP,
    POSE_JUMP,
    POSE_ORDER,
    READING_GAP,
    READING_ORDER,
    Dropped,
    ReadingPaths,
    SweptPath,
)


def _drive(seconds=2.0, rate_hz=50.0, speed=0.3):
    """Poses of a robot driving along +x from (1, 1) and turning slowly, as the simulator publishes them."""
    stamps = np.arange(1, int(seconds * rate_hz) + 1) / rate_hz
    return [(t, (1.0 + speed * t, 1.0 + 0.02 * t, 0.1 * t)) for t in stamps]


def _readings(seconds=2.0, period=0.1):
    return [(k * period, period, k % 4) for k in range(1, int(round(seconds / period)) + 1)]


def _feed(paths, events):
    out = []
    for kind, item in events:
        out += paths.add_pose(*item) if kind == "pose" else paths.add_reading(*item)
    return out + paths.flush()


def test_each_reading_gets_the_same_path_whatever_the_order_the_topics_arrive_in():
    poses, readings = _drive(), _readings()
    orders = {
        "poses first": [("pose", p) for p in poses] + [("reading", r) for r in readings],
        "readings first": [("reading", r) for r in readings] + [("pose", p) for p in poses],
    }
    rng = np.random.default_rng(4)
    for shuffle in range(3):   # the two streams interleaved at random, each in its own order
        flags = rng.permutation([True] * len(poses) + [False] * len(readings))
        pose_iter, reading_iter = iter(poses), iter(readings)
        orders[f"shuffle {shuffle}"] = [("pose", next(pose_iter)) if f else ("reading", next(reading_iter))
                                        for f in flags]
    results = {name: _feed(ReadingPaths(max_speed_m_s=1.0), events) for name, events in orders.items()}
    reference = results["poses first"]
    assert len(reference) == len(readings) and all(isinstance(r, SweptPath) for r in reference)
    for name, result in results.items():
        assert len(result) == len(reference), name
        for a, b in zip(result, reference):
            assert a.stamp_s == b.stamp_s and a.count == b.count, name
            assert np.array_equal(a.poses, b.poses) and np.array_equal(a.stamps_s, b.stamps_s), name


def test_a_path_spans_exactly_the_readings_interval():
    result = _feed(ReadingPaths(1.0), [("pose", p) for p in _drive()] + [("reading", r) for r in _readings()])
    second = result[1]                       # interval (0.1, 0.2]: the poses at 0.10, 0.12, ..., 0.20
    assert second.stamps_s[0] == pytest.approx(0.1) and second.stamps_s[-1] == pytest.approx(0.2)
    assert len(second.poses) == 6
    assert second.poses[-1][0] == pytest.approx(1.0 + 0.3 * 0.2)


def test_reading_ends_between_poses_are_interpolated():
    poses = [(t, (t, 0.0, 0.0)) for t in (0.0, 0.3, 0.6, 0.9)]
    out = _feed(ReadingPaths(2.0), [("pose", p) for p in poses] + [("reading", (0.5, 0.4, 3))])
    (path,) = out
    assert path.stamps_s.tolist() == pytest.approx([0.1, 0.3, 0.5])
    assert path.poses[:, 0].tolist() == pytest.approx([0.1, 0.3, 0.5])


def test_lost_poses_are_bridged_but_a_jump_is_a_gap():
    poses = _drive()
    lost = [p for p in poses if not 0.5 < p[0] < 0.7]   # ten poses lost: bridged, the robot is slow enough
    jumped = [(t, (x + (3.0 if t > 1.01 else 0.0), y, yaw)) for t, (x, y, yaw) in poses]   # teleported at t = 1.02
    readings = [("reading", r) for r in _readings()]
    bridged = _feed(ReadingPaths(1.0), [("pose", p) for p in lost] + readings)
    assert all(isinstance(r, SweptPath) for r in bridged)
    out = _feed(ReadingPaths(1.0), [("pose", p) for p in jumped] + readings)
    dropped = [r for r in out if isinstance(r, Dropped)]
    assert [(d.kind, round(d.stamp_s, 3)) for d in dropped] == [(POSE_JUMP, 1.1)]
    assert "moved 3.0" in dropped[0].detail and "max_speed_m_s 1 allows" in dropped[0].detail
    assert sum(isinstance(r, SweptPath) for r in out) == len(readings) - 1


@pytest.mark.parametrize("reading,kind,why", [
    ((0.2, math.nan, 1), BAD_INTERVAL, "not a positive number"),
    ((0.2, -0.1, 1), BAD_INTERVAL, "not a positive number"),
    ((0.2, 0.0, 1), BAD_INTERVAL, "not a positive number"),
    ((0.2, math.inf, 1), BAD_INTERVAL, "not a positive number"),
    ((-1.0, 0.1, 1), BAD_STAMP, "not a finite, non-negative time"),
    ((0.2, 0.1, 10**9), BAD_COUNT, "max_count_rate_per_s"),
])
def test_bad_readings_are_dropped_with_the_reason(reading, kind, why):
    paths = ReadingPaths(1.0, max_count_rate_per_s=1e4)
    for p in _drive():
        paths.add_pose(*p)
    (out,) = paths.add_reading(*reading)
    assert out.kind == kind and why in out.detail
    assert isinstance(paths.add_reading(0.3, 0.1, 2)[0], SweptPath)   # the next good one is used


def test_readings_out_of_order_or_overlapping_the_previous_are_dropped():
    paths = ReadingPaths(1.0)
    for p in _drive():
        paths.add_pose(*p)
    assert isinstance(paths.add_reading(0.5, 0.1, 1)[0], SweptPath)
    assert paths.add_reading(0.5, 0.1, 1)[0].kind == READING_ORDER
    assert paths.add_reading(0.3, 0.1, 1)[0].kind == READING_ORDER
    assert paths.add_reading(0.6, 1e6, 1)[0].kind == OVERLAP
    assert isinstance(paths.add_reading(0.6, 0.1, 1)[0], SweptPath)
    gap, path = paths.add_reading(0.9, 0.1, 1)            # (0.6, 0.8] never arrived
    assert gap.kind == READING_GAP and "about 2 readings" in gap.detail and isinstance(path, SweptPath)


def test_bad_and_repeated_poses():
    paths = ReadingPaths(1.0)
    assert paths.add_pose(math.nan, (0.0, 0.0, 0.0))[0].kind == BAD_POSE
    assert paths.add_pose(0.1, (math.inf, 0.0, 0.0))[0].kind == BAD_POSE
    assert paths.add_pose(0.1, (0.0, 0.0, 0.0)) == []
    assert paths.add_pose(0.1, (0.0, 0.0, 0.0)) == []            # the same stamp again: nothing new
    assert paths.add_pose(0.05, (0.0, 0.0, 0.0))[0].kind == POSE_ORDER


def test_readings_no_pose_covers_are_dropped_after_max_wait_or_at_the_end():
    paths = ReadingPaths(1.0, max_wait_s=1.0)
    assert paths.add_reading(0.1, 0.1, 1) == []                  # waits for its poses
    out = []
    for r in _readings(1.3)[1:]:
        out += paths.add_reading(*r)
    assert [d.kind for d in out] == [NO_MOTION, NO_MOTION]      # 0.1 and 0.2: more than 1 s of readings behind
    assert paths.pending == 11
    assert all(d.kind == NO_MOTION for d in paths.flush()) and paths.pending == 0


def test_memory_stays_bounded_over_a_long_drive():
    paths = ReadingPaths(1.0)
    for k in range(1, 20001):
        t = k / 50.0
        paths.add_pose(t, (0.001 * k, 0.0, 0.0))
        if k % 5 == 0:
            paths.add_reading(t, 0.1, 0)
    assert len(paths._stamps) < 20


def test_a_path_carries_the_particles_of_the_first_set_at_or_after_the_readings_end():
    paths = ReadingPaths(1.0)
    sets = {t: np.full((k, 3), t) for t, k in ((0.0, 1), (0.15, 3), (0.3, 500), (0.45, 2))}
    out = []
    for t, offsets in sets.items():
        out += paths.add_pose(t, (1.0 + 0.3 * t, 1.0, 0.0), offsets)
        if t == 0.0:
            out += paths.add_reading(0.1, 0.1, 1) + paths.add_reading(0.2, 0.1, 1) + paths.add_reading(0.3, 0.1, 1)
    assert [round(p.stamp_s, 2) for p in out] == [0.1, 0.2, 0.3]
    assert [p.particles is sets[t] for p, t in zip(out, (0.15, 0.3, 0.3))] == [True] * 3
    assert ReadingPaths(1.0).add_pose(0.0, (0.0, 0.0, 0.0)) == []     # a single pose: no particles
    single = _feed(ReadingPaths(1.0), [("pose", p) for p in _drive()] + [("reading", r) for r in _readings()])
    assert all(p.particles is None for p in single)
