description: >-
  cleanbot main job, thesis ch. 6 on the simulated apartment: the vacuum robot localises with the localizer (Monte
  Carlo localisation on the laser, odometry noise on) and drives on that estimate. For three simulated days it
  drives the cleaning planner's full-coverage run over the kitchen and the east end of the living room while
  dirt_map learns the Poisson dirt map from its dirt sensor on the localiser's particles (Sec. 6.3.1); 20 simulated
  minutes pass between days. Then the cleaning planner plans one bounded-dirt run (d_max 9 at 95 %) on the learned
  map, the robot drives it, and cleaning_days prints what it cleaned, how long it took and the true dirt left there
  (the simulator's ground truth, for evaluation only), and writes results/main/cleaning_days.{json,png}. The
  cleaner removes everything it passes (p_clean 1.0), as the ch. 6 experiments assume.
environment: {}
nodes:
  - name: sim
    package: cleanbot_sim
    executable: sim
    parameters: [../sim.yaml, {real_time_factor: 4.0, seed: 2, p_clean: 1.0, max_linear_m_s: 0.4,
                                odom_alpha1: 0.02, odom_alpha2: 0.02, odom_alpha3: 0.02, odom_alpha4: 0.02}]
  - name: localizer
    package: cleanbot_dirt
    executable: localizer
    # resample_below 1.0: a resampling after every update, so every particle set dirt_map hears is equally weighted
    parameters: [../localizer.yaml, {use_sim_time: true, initial_pose_x: 1.0, initial_pose_y: 1.0,
                                      initial_cov_xx: 0.01, initial_cov_yy: 0.01, initial_cov_aa: 0.01,
                                      alpha1: 0.02, alpha2: 0.02, alpha3: 0.02, alpha4: 0.02, resample_below: 1.0}]
  - name: dirt_map
    package: cleanbot_dirt
    executable: dirt_map
    parameters: [../dirt_map.yaml, {use_sim_time: true, pose_source: particles}]
  - name: path_follower
    package: cleanbot_dirt
    executable: path_follower
    # dead_reckoning: between two estimates the follower steers on the last one moved by the odometry
    parameters: [../path_follower.yaml, {use_sim_time: true, pose_type: pose_with_covariance, dead_reckoning: true,
                                          exit_at_end: false, linear_speed_m_s: 0.4, timeout_s: 1800.0}]
  - name: cleaning_planner
    package: cleanbot_dirt
    executable: cleaning_planner
    parameters: [../cleaning_planner.yaml, {use_sim_time: true, speed_m_s: 0.4}]
  - name: cleaning_days
    package: cleanbot_dirt
    executable: cleaning_days
    required: true
    parameters: [../cleaning_days.yaml, {use_sim_time: true, learning_days: 3, day_s: 1200.0, d_max: 9.0,
                                          coverage_regions: [4.3, 0.3, 7.9, 2.95], output_dir: results/main}]
