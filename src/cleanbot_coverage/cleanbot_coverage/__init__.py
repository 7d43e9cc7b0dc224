"""cleanbot_coverage: coverage of 3D surfaces (thesis ch. 4) and the TSP solver layer. Pure core; nodes in nodes/."""
