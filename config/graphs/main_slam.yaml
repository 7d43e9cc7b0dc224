description: >-
  cleanbot main job, SLAM part: the sample bag bags/sim_apartment (60 simulated TUM-layout frames with wheel
  odometry on /pose) replayed in lock-step through rgbd_frontend (visual + odometry edges), graph_backend (online,
  iSAM2) and map_builder; at the end the trajectory is written and scored against the bag's ground truth, and the
  maps (point cloud, OctoMap, TSDF mesh, occupancy grid) are written to results/main/sim_apartment_maps (thesis ch. 3).
nodes:
  - name: graph_backend
    package: cleanbot_slam
    executable: graph_backend
    parameters:
      - ../graph_backend.yaml
      - mode: online
        robust_kernel: huber
        kernel_parameter: 1.0
        save_trajectory_on_exit: results/main/sim_apartment_trajectory.txt
        ground_truth: bags/sim_apartment/groundtruth.txt
    stop_timeout_s: 60    # writes and scores the trajectory when it stops
  - name: map_builder
    package: cleanbot_slam
    executable: map_builder
    parameters: [../map_builder.yaml, {export_on_exit_dir: results/main/sim_apartment_maps, cloud_period_s: 0.0,
                                       octomap_resolution_m: 0.04, mesh_voxel_m: 0.03, max_range_m: 3.5,
                                       sensor_reliability: reliable}]   # no replayed frame lost
    stop_timeout_s: 300   # writes the point cloud, OctoMap, TSDF mesh and occupancy grid when it stops (72 s here)
  - name: rgbd_frontend
    package: cleanbot_slam
    executable: rgbd_frontend
    parameters: [../rgbd_frontend.yaml, {sensor_reliability: reliable}]
    remappings: {odom: /pose}   # the TUM robot sequences carry wheel odometry on /pose
  - name: bag_player
    package: cleanbot_slam
    executable: bag_player
    parameters: [../bag_player.yaml, {source: bags/sim_apartment/sim_apartment.bag, lock_step: true,
                                      wait_for_subscribers: 2}]
