# Defaults of the dirt_spots node (cleanbot_sim): dirty spots on a clean simulated floor and their prior, the
# thesis's Table 7.1 set-up (run the sim with scenario apartment_spots). The grid is dirt_map's (config/dirt_map.yaml):
# the apartment, 8 m x 6 m at 0.1 m. The five spots: cell centres in the living room, lambda_0 10..25.
/**:
  ros__parameters:
    resolution_m: 0.10
    width_cells: 80
    height_cells: 60
    origin_x_m: 0.0
    origin_y_m: 0.0
    spots: "2.05,1.55,10 2.55,2.25,15 3.05,1.35,20 3.55,2.05,25 2.25,2.85,15"
    seed: 0
    spread: true
    spread_service: /sim/spread_dirt
    frame_id: map
