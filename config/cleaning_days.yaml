# Defaults of the cleaning_days node (cleanbot_dirt): learn the dirt map over some days, then clean once.
/**:
  ros__parameters:
    learning_days: 3
    day_s: 1200.0
    coverage_regions: [0.0, 0.0, 0.0, 0.0]
    policy: bounded_dirt
    d_max: 9.0
    tau_max_s: 300.0
    confidence: 0.95
    drive_timeout_s: 3600.0
    output_dir: results/cleaning_days
    plan_service: /cleaning_planner/plan
    end_traversal_services: [/dirt_map/end_traversal]
    spread_dirt_service: /sim/spread_dirt
    ground_truth_service: /ground_truth/dirt
