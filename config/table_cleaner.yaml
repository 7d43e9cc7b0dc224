# Defaults of the table_cleaner node (cleanbot_dirt; thesis ch. 5).
/**:
  ros__parameters:
    scenario: table
    scenario_dir: ""
    arm_frame: base_link
    classes: 2
    clustering: em
    alpha: 0.5             # ours: the thesis gives no value for Eq. 5.4's trade-off
    beta: 0.01             # Eq. 5.10, the thesis's value
    stop_change: 0.03      # Sec. 5.1.5, the thesis's value
    cell_size_m: 0.04      # the thesis's 4 cm cells
    max_learning_actions: 12
    max_rounds: 8
    max_arm_failures: 2
    speed_fraction: 0.5
    view_timeout_s: 10.0
    arm_timeout_s: 600.0
    transitions_dir: results/table_cleaner
    seed: 0
