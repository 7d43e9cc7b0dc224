description: >-
  Live RGB-D SLAM on the simulator (thesis ch. 3 on a robot, Sec. 3.2.4): the vacuum robot drives the sample bag's
  route through the apartment's living room while rgbd_frontend matches the simulator's camera frames (best
  effort, as a camera driver publishes them) and adds odometry edges from /odom and /tf_static, graph_backend
  optimises online (iSAM2) and map_builder keeps the frames for the maps. When path_follower reaches the last
  waypoint the graph stops; map_builder writes the point cloud, OctoMap, TSDF mesh and occupancy grid to
  results/live_slam_maps and graph_backend the trajectory to results/live_slam_trajectory.txt.
  test/test_live_slam.py starts these nodes from this file and scores the trajectory against /ground_truth/pose.
nodes:
  - name: sim
    package: cleanbot_sim
    executable: sim
    parameters: [../sim.yaml, {scenario: apartment, real_time_factor: 1.0, seed: 2, camera_rate_hz: 10.0,
                                camera_width: 320, camera_height: 240, scan_rate_hz: 0.0,
                                odom_alpha1: 0.02, odom_alpha2: 0.02, odom_alpha3: 0.02, odom_alpha4: 0.02}]
  - name: graph_backend
    package: cleanbot_slam
    executable: graph_backend
    parameters:
      - ../graph_backend.yaml
      - use_sim_time: true
        mode: online
        robust_kernel: huber
        kernel_parameter: 1.0
        save_trajectory_on_exit: results/live_slam_trajectory.txt
    stop_timeout_s: 60    # writes the trajectory when it stops
  - name: map_builder
    package: cleanbot_slam
    executable: map_builder
    parameters: [../map_builder.yaml, {use_sim_time: true, cloud_period_s: 0.0, octomap_resolution_m: 0.05,
                                       octomap_pixel_stride: 6, max_range_m: 3.5, keep_every_n_frames: 2,
                                       export_on_exit_dir: results/live_slam_maps}]
    stop_timeout_s: 120   # writes the point cloud, OctoMap, TSDF mesh and occupancy grid when it stops
  - name: rgbd_frontend
    package: cleanbot_slam
    executable: rgbd_frontend
    parameters: [../rgbd_frontend.yaml, {use_sim_time: true}]
  - name: path_follower
    package: cleanbot_dirt
    executable: path_follower
    parameters: [../path_follower.yaml, {use_sim_time: true, waypoints: [2.2, 1.0, 2.6, 1.6], linear_speed_m_s: 0.3}]
    remappings: {pose: /ground_truth/pose}
