description: >-
  cleanbot main job, SLAM part: the sample bag bags/sim_apartment (60 simulated TUM-layout frames) replayed in
  lock-step through rgbd_frontend and graph_backend; at the end the optimised trajectory is written and scored
  against the bag's ground truth (thesis ch. 3).
nodes:
  - name: graph_backend
    package: cleanbot_slam
    executable: graph_backend
    parameters:
      - ../graph_backend.yaml
      - robust_kernel: huber
        kernel_parameter: 1.0
        save_trajectory_on_exit: results/main/sim_apartment_trajectory.txt
        ground_truth: bags/sim_apartment/groundtruth.txt
  - name: rgbd_frontend
    package: cleanbot_slam
    executable: rgbd_frontend
    parameters: [../rgbd_frontend.yaml]
  - name: bag_player
    package: cleanbot_slam
    executable: bag_player
    parameters: [../bag_player.yaml, {source: bags/sim_apartment/sim_apartment.bag, lock_step: true}]
