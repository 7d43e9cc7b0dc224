description: >-
  An empty 4 m x 3 m room, nothing in it but its walls: the plainest of the thesis's artificial environments
  (Fig. 7.5), for the ch. 7 simulation experiments. A clean floor without pollution; the benchmarks make cells dirty
  (the simulator's ~/spread_dirt).
floor: {min: [0.0, 0.0], max: [4.0, 3.0]}
walls:
  - {from: [0.0, 0.0], to: [4.0, 0.0]}
  - {from: [4.0, 0.0], to: [4.0, 3.0]}
  - {from: [4.0, 3.0], to: [0.0, 3.0]}
  - {from: [0.0, 3.0], to: [0.0, 0.0]}
boxes: []
robot: {start: [0.8, 1.5, 0.0]}
dock: [0.3, 1.5, 0.0]         # against the west wall, facing into the room
dirt:
  cell_size_m: 0.10
  base_rate_per_h: 0.0
  regions: []
  initial_pollution_h: 0.0
  p_clean: 0.8
appearance:
  floor: {texture: tiles, color: [180, 170, 150]}
  walls: {texture: posters, color: [210, 205, 195]}
  boxes: {texture: noise, color: [120, 90, 60]}
