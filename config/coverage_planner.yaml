# Defaults of the coverage_planner node (cleanbot_coverage).
/**:
  ros__parameters:
    scenario: objects
    scenario_dir: ""
    # What one goal may ask (README, coverage planner limits)
    max_cloud_points: 50000
    max_ik_samples: 1000
    max_gtsp_nodes: 8000
    method: curvature_gtsp
    cost_function: task_time
    ik_samples: 3
    first_step_ik_samples: 1
    seed: 0
    time_limit_s: 0.0
    gtsp_restarts: 1
    curvature_beta: 0.9
    task_time_joint_speed_rad_s: 2.0
    object_scan_service: /sim/scan_object
    object_scan_timeout_s: 10.0
    execute: false
    approach_speed_fraction: 0.5
    execution_time_scale: 1.001
    execution_timeout_s: 1800.0
    execution_record_timeout_s: 120.0
