description: >-
  cleanbot main job: the vacuum robot drives a path through the living room into the kitchen of the simulated
  apartment while dirt_map learns the Poisson dirt map from its dirt sensor (thesis Sec. 6.1.3). The simulator
  carries its world over to the next run (results/main/sim_world.npz, two simulated hours later) and the dirt map
  its learned sums and clocks (results/main/dirt_map.npz), so every further run of the main job adds a sample of
  Eq. 6.6 to each cell it cleans. Nothing localises here, so the simulator publishes map -> odom from its ground
  truth (RViz shows the robot on /map). The simulator starts its clock once dirt_map and path_follower listen
  and then runs in lock-step with path_follower, and dirt_map pairs every reading with its poses: every reading
  counts, and a run is the same for the same seed and the same files, however loaded the machine.
environment: {}
nodes:
  - name: sim
    package: cleanbot_sim
    executable: sim
    parameters: [../sim.yaml, {real_time_factor: 4.0, seed: 1, odom_alpha1: 0.01, odom_alpha3: 0.01,
                                camera_rate_hz: 2.0, camera_width: 320, camera_height: 240,
                                publish_map_to_odom: true, world_state_file: results/main/sim_world.npz,
                                resume_after_s: 7200.0, lock_step_period_s: 0.05,
                                wait_for_subscribers: "dirt_sensor ground_truth/pose:2"}]
  - name: dirt_map
    package: cleanbot_dirt
    executable: dirt_map
    parameters: [../dirt_map.yaml, {use_sim_time: true, map_file: results/main/dirt_map.npz}]
    remappings: {pose: /ground_truth/pose}
  - name: path_follower
    package: cleanbot_dirt
    executable: path_follower
    parameters:
      - ../path_follower.yaml
      - use_sim_time: true
        lock_step: true           # one command per 0.05 s pose, which the simulator waits for
        control_rate_hz: 20.0
        waypoints: [4.0, 1.0, 4.0, 1.45, 7.5, 1.45, 7.5, 2.0, 5.6, 2.0, 5.6, 2.5, 7.5, 2.5]
    remappings: {pose: /ground_truth/pose}
