# Defaults of the rgbd_frontend node (cleanbot_slam).
/**:
  ros__parameters:
    feature_type: orb
    max_features: 1000
    orb_pyramid_levels: 8
    ratio: 0.8
    min_depth_m: 0.3
    max_depth_m: 5.0
    ransac_iterations: 200
    min_inliers: 15
    pixel_sigma: 0.5
    candidates_predecessors: 8
    candidates_geodesic: 2
    candidates_random: 3
    geodesic_depth: 3
    identity_information: 1.0e-06
    workers: 2
    seed: 0
    use_visual: true
    odometry_alpha1: 0.05
    odometry_alpha2: 0.01
    odometry_alpha3: 0.05
    odometry_alpha4: 0.01
    odometry_min_translation_sigma_m: 0.002
    odometry_min_rotation_sigma_rad: 0.002
    odometry_planar_sigma_m: 0.01
    odometry_planar_sigma_rad: 0.01
    keyframe_translation_m: 0.0
    keyframe_rotation_rad: 0.0
    odometry_gate_chi2: 22.5
    use_odometry: true
    base_frame: base_link
    max_odometry_gap_s: 0.1
    odometry_wait_s: 1.0
    max_stamp_difference_s: 0.02
    map_frame: map
    camera_info_timeout_s: 5.0
    sensor_reliability: best_effort   # reliable: lose no frame of bag_player (nothing from the simulator)
