# Defaults of the localizer node (cleanbot_dirt): Monte Carlo localisation, nav2_amcl's names where they mean the
# same (README, localisation).
/**:
  ros__parameters:
    particles: 500
    alpha1: 0.05
    alpha2: 0.01
    alpha3: 0.05
    alpha4: 0.01
    z_hit: 0.95
    z_rand: 0.05
    sigma_hit: 0.2
    laser_max_range: 6.0
    laser_likelihood_max_dist: 2.0
    max_beams: 60
    update_min_d: 0.05
    update_min_a: 0.1
    resample_below: 0.5
    global_frame_id: map
    odom_frame_id: odom
    base_frame_id: base_link
    max_odom_speed_m_s: 5.0
    transform_tolerance: 0.1
    initial_pose_x: 0.0
    initial_pose_y: 0.0
    initial_pose_a: 0.0
    initial_cov_xx: 0.25
    initial_cov_yy: 0.25
    initial_cov_aa: 0.07
    seed: 0
