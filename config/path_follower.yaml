# Defaults of the path_follower node (cleanbot_dirt). No waypoints: the node waits for a path on `path`.
/**:
  ros__parameters:
    waypoints: []
    linear_speed_m_s: 0.3
    angular_gain: 2.5
    max_angular_rad_s: 1.5
    turn_in_place_rad: 0.5
    tolerance_m: 0.05
    timeout_s: 300.0
    control_rate_hz: 20.0
    lock_step: false
    exit_at_end: true
    pose_type: pose_stamped
    dead_reckoning: false
    bumper_backoff_s: 1.0
    backoff_speed_m_s: 0.1
    bumps_before_skip: 3
