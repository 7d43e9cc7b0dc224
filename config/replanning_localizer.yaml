# Defaults of the replanning_localizer node (cleanbot_dirt): the joint pose + dirt filter and the replanning of
# thesis ch. 7. The localizer's parameters (config/localizer.yaml) and the cleaning planner's tour parameters
# (config/cleaning_planner.yaml) mean the same here; the thesis's Table 7.1 set-up: K 500, d_max 5, 99 %.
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
    d_max: 5.0
    confidence: 0.99
    p_clean: 0.8
    unit_width_m: 0.3
    unit_depth_m: 0.05
    unit_offset_m: 0.0
    count_floor: 0.1
    replan_interval_s: 2.0
    max_dirt_count: 100000
    poor_fit_per_beam: 0.25
    belief_file: ''
    exit_when_finished: false
    route_tolerance_m: 0.15
    robot_radius_m: 0.17
    roadmap_resolution_m: 0.10
    unknown_is_free: false
    safety_margin_m: 0.05
    dock_x: 0.3
    dock_y: 1.0
    speed_m_s: 0.3
    reach_m: 0.08
    max_trials: 10
    search_trials: 3
    solver_time_limit_s: 0.0
