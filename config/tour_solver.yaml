# Defaults of the tour_solver node (cleanbot_coverage).
/**:
  ros__parameters:
    runs: 1
    max_size: 5000
    backend: lkh
    seed: 0
