description: >-
  The apartment of apartment_spots (a clean floor, the ch. 7 set-up), but the robot is given the occupancy grid our
  own RGB-D SLAM built of it (maps/apartment_slam.yaml, made by benchmarks/apartment_slam_map.py from a simulated
  drive through the three rooms) instead of the walls: the "recorded" map of thesis Fig. 7.5. The simulator's
  physics, laser and dirt stay the true walls; localisation and planning see the map with its errors.
base: apartment_spots
robot_map: maps/apartment_slam.yaml
