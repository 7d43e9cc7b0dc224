import math

from cleanbot_models.steering import FollowerGains, follow_command
from cleanbot_sim.diff_drive import integrate


def test_follower_reaches_waypoints_behind_and_beside_the_robot():
    gains = FollowerGains()
    pose = (0.0, 0.0, 0.0)
    for goal in [(-1.0, 0.5), (1.0, 1.0), (1.0, -1.0)]:
        for _ in range(3000):
            v, w, reached = follow_command(pose, goal, gains)
            if reached:
                break
            pose = integrate(pose, v, w, 0.02)
        assert reached, goal
        assert math.dist(pose[:2], goal) <= gains.tolerance_m
