"""cleanbot_slam: RGB-D SLAM after thesis ch. 3. Pure core; nodes in nodes/."""
