# Defaults of the dirt_map node (cleanbot_dirt). The grid matches the apartment scenario's floor.
/**:
  ros__parameters:
    resolution_m: 0.10
    width_cells: 80
    height_cells: 60
    origin_x_m: 0.0
    origin_y_m: 0.0
    cleaning_width_m: 0.30
    cleaning_depth_m: 0.05
    cleaning_offset_m: 0.0
    min_covered_fraction: 0.5
    epsilon_rate_per_s: 1.0e-06
    frame_id: map
    map_file: ""
    publish_period_s: 1.0
    max_speed_m_s: 1.0
    max_count_rate_per_s: 100000.0
    pose_source: pose
    view_max_dirt: 0.0
