"""cleanbot_dirt: where the dirt is and how cleaning removes it (thesis ch. 5-7). Pure core; nodes in nodes/."""
