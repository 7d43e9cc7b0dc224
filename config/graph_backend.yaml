# Defaults of the graph_backend node (cleanbot_slam).
/**:
  ros__parameters:
    robust_kernel: none
    kernel_parameter: 10.0
    optimize_every_n_updates: 0
    max_iterations: 100
    map_frame: map
    save_trajectory_on_exit: ""
    ground_truth: ""
    mode: offline
    odom_frame: odom
    publish_map_to_odom: true
