# Defaults of the cleaning_planner node (cleanbot_dirt): bounded-dirt and bounded-time cleaning runs (thesis
# Sec. 6.2) on the learned dirt map. The dock matches the apartment scenario's robot start.
/**:
  ros__parameters:
    robot_radius_m: 0.17
    roadmap_resolution_m: 0.10
    unknown_is_free: false
    safety_margin_m: 0.05
    dock_x: 0.3
    dock_y: 1.0
    speed_m_s: 0.3
    reach_m: 0.08
    cleaning_width_m: 0.30
    lane_overlap_m: 0.025
    max_trials: 10
    search_trials: 3
    solver_time_limit_s: 0.0
    bounded_time_search: bisection
    seed: 0
    frame_id: map
