# Defaults of the map_builder node (cleanbot_slam).
/**:
  ros__parameters:
    cloud_voxel_m: 0.01
    cloud_pixel_stride: 2
    octomap_resolution_m: 0.02
    octomap_pixel_stride: 4
    max_range_m: 4.0
    mesh_voxel_m: 0.02
    mesh_truncation_m: 0.08
    grid_resolution_m: 0.05
    grid_min_z_m: 0.05
    grid_max_z_m: 0.5
    keep_every_n_frames: 1
    max_frames: 500
    cloud_period_s: 2.0
    pose_stamp_tolerance_s: 0.002
    map_frame: map
    export_on_exit_dir: ""
    max_stamp_difference_s: 0.02
    sensor_reliability: best_effort   # reliable: lose no frame of bag_player (nothing from the simulator)
