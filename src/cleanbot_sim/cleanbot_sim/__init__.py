"""cleanbot_sim: a pybullet world with a vacuum robot and floor dirt. Pure core; nodes in nodes/."""
