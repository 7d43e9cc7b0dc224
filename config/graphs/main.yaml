description: >-
  cleanbot main job: the vacuum robot drives a path through the living room into the kitchen of the simulated
  apartment while dirt_map learns the Poisson dirt map from its dirt sensor (thesis Sec. 6.1.3).
environment: {}
nodes:
  - name: sim
    package: cleanbot_sim
    executable: sim
    parameters: [../sim.yaml, {real_time_factor: 4.0, seed: 1, odom_alpha1: 0.01, odom_alpha3: 0.01,
                                camera_rate_hz: 2.0, camera_width: 320, camera_height: 240}]
  - name: dirt_map
    package: cleanbot_dirt
    executable: dirt_map
    parameters: [../dirt_map.yaml, {use_sim_time: true, map_file: results/main/dirt_map.npz}]
    remappings: {pose: /ground_truth/pose}
  - name: drive_path
    package: cleanbot_sim
    executable: drive_path
    parameters:
      - ../drive_path.yaml
      - use_sim_time: true
        waypoints: [4.0, 1.0, 4.0, 1.45, 7.5, 1.45, 7.5, 2.0, 5.6, 2.0, 5.6, 2.5, 7.5, 2.5]
    remappings: {pose: /ground_truth/pose}
