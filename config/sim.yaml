# Defaults of the sim node (cleanbot_sim). Each key is described by `ros2 param describe` / the node's source.
/**:
  ros__parameters:
    scenario: apartment
    scenario_dir: ""
    rate_hz: 50.0
    real_time_factor: 1.0
    seed: 0
    max_linear_m_s: 0.5
    max_angular_rad_s: 4.2
    max_linear_accel_m_s2: 1.0
    max_angular_accel_rad_s2: 8.0
    odom_alpha1: 0.0
    odom_alpha2: 0.0
    odom_alpha3: 0.0
    odom_alpha4: 0.0
    odom_variance_xy_m2: 0.0001
    odom_variance_yaw_rad2: 0.001
    cmd_vel_timeout_s: 0.5
    cleaning_width_m: 0.30
    cleaning_depth_m: 0.05
    cleaning_offset_m: 0.0
    p_clean: 0.8
    dirt_sensor_period_s: 0.1
    odom_frame: odom
    base_frame: base_link
