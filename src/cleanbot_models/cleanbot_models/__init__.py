"""cleanbot_models: the robots and the world as data, below every other cleanbot package.

What several packages need to agree on lives here once: the PR2 description the arm planner and the simulator
share (pr2), the scenario / scene description and its lookup (scenario), the odometry motion model of the
simulator's noise, the SLAM odometry edges and the localiser (odometry_motion_model), the floor grid and the
cleaning unit's footprint (grid, cleaning_unit), and planar pose helpers (planar). Nothing here imports rclpy,
a message package or pybullet, so a planner built on these models runs on a real robot as well.
"""
