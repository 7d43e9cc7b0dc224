description: >-
  Thesis ch. 5 on the simulated PR2: the sim (scenario table, head camera 640 x 480 at 2 Hz), table_cleaner and one
  clean_table goal from clean_table_client (K = 2, the learned policy). The client prints the stages, the learned
  P-hat and the stop reason, writes results/table_cleaning/result.json and ends the graph; the learned counts go
  to results/table_cleaning/wiping_transitions_k2.{npz,png}. The cloth: scenario table_cloth and classes 3.
nodes:
  - name: sim
    package: cleanbot_sim
    executable: sim
    parameters: [../sim.yaml, {scenario: table, real_time_factor: 2.0, camera_rate_hz: 2.0}]
    required: false
  - name: table_cleaner
    package: cleanbot_dirt
    executable: table_cleaner
    parameters: [../table_cleaner.yaml, {scenario: table, transitions_dir: results/table_cleaning}]
    required: false
  - name: clean_table_client
    package: cleanbot_dirt
    executable: clean_table_client
    parameters: [../clean_table_client.yaml, {classes: 2, result_file: results/table_cleaning/result.json}]
