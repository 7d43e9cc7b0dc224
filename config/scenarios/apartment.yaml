description: >-
  An 8 m x 6 m apartment for the vacuum robot: a living room (west), a kitchen (south-east) and an entrance
  hall (north-east), connected by doorways; table legs, a sofa and kitchen cabinets. The kitchen and the
  entrance get dirty much faster than the living room (thesis ch. 6 set-up).
floor: {min: [0.0, 0.0], max: [8.0, 6.0]}
walls:
  # outer walls
  - {from: [0.0, 0.0], to: [8.0, 0.0]}
  - {from: [8.0, 0.0], to: [8.0, 6.0]}
  - {from: [8.0, 6.0], to: [0.0, 6.0]}
  - {from: [0.0, 6.0], to: [0.0, 0.0]}
  # living room | kitchen and hall, doorways at y 1.0-1.9 and 4.0-4.9
  - {from: [5.0, 0.0], to: [5.0, 1.0]}
  - {from: [5.0, 1.9], to: [5.0, 4.0]}
  - {from: [5.0, 4.9], to: [5.0, 6.0]}
  # kitchen | hall, doorway at x 6.5-7.4
  - {from: [5.0, 3.0], to: [6.5, 3.0]}
  - {from: [7.4, 3.0], to: [8.0, 3.0]}
boxes:
  - {name: table_leg_1, center: [2.0, 3.5], size: [0.05, 0.05, 0.7]}
  - {name: table_leg_2, center: [3.0, 3.5], size: [0.05, 0.05, 0.7]}
  - {name: table_leg_3, center: [2.0, 4.3], size: [0.05, 0.05, 0.7]}
  - {name: table_leg_4, center: [3.0, 4.3], size: [0.05, 0.05, 0.7]}
  - {name: sofa, center: [1.0, 5.6], size: [1.6, 0.6, 0.8]}
  - {name: kitchen_cabinets, center: [6.6, 0.35], size: [2.6, 0.6, 0.9]}
  - {name: wardrobe, center: [7.7, 5.0], size: [0.5, 1.2, 2.0]}
robot: {start: [1.0, 1.0, 0.0]}
dock: [0.3, 1.0, 0.0]         # against the west wall behind the start, facing into the room
dirt:
  cell_size_m: 0.10
  base_rate_per_h: 0.5
  regions:
    - {name: kitchen, min: [5.05, 0.65], max: [8.0, 2.95], rate_per_h: 20.0}
    - {name: entrance, min: [5.05, 3.05], max: [7.4, 6.0], rate_per_h: 30.0}
  initial_pollution_h: 2.0
  p_clean: 0.8                # the simulator's p_clean parameter, when given, wins (config/sim.yaml: -1, this one)
appearance:
  # Feature-rich: posters on the walls, textured furniture, tiled floor.
  floor: {texture: tiles, color: [180, 170, 150]}
  walls: {texture: posters, color: [210, 205, 195]}
  boxes: {texture: noise, color: [120, 90, 60]}
