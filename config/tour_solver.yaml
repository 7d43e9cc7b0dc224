# Defaults of the tour_solver node (cleanbot_coverage).
/**:
  ros__parameters:
    runs: 10
    max_size: 5000
