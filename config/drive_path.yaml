# Defaults of the drive_path node (cleanbot_sim).
/**:
  ros__parameters:
    waypoints: [1.0, 1.0]
    linear_speed_m_s: 0.3
    angular_gain: 2.5
    max_angular_rad_s: 1.5
    turn_in_place_rad: 0.5
    tolerance_m: 0.05
    timeout_s: 300.0
    control_rate_hz: 20.0
    lock_step: false
