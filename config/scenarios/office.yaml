description: >-
  A 5 m x 3.5 m office floor: a 1 m corridor along the south wall and two offices north of it (2.5 m x 2.5 m, a desk
  against each north wall), through 0.9 m doors: the corridor-and-rooms kind of the thesis's artificial
  environments (Fig. 7.5), for the ch. 7 simulation experiments. A clean floor without pollution.
floor: {min: [0.0, 0.0], max: [5.0, 3.5]}
walls:
  - {from: [0.0, 0.0], to: [5.0, 0.0]}
  - {from: [5.0, 0.0], to: [5.0, 3.5]}
  - {from: [5.0, 3.5], to: [0.0, 3.5]}
  - {from: [0.0, 3.5], to: [0.0, 0.0]}
  # corridor | offices at y 1.0, doors at x 0.8-1.7 and 3.3-4.2
  - {from: [0.0, 1.0], to: [0.8, 1.0]}
  - {from: [1.7, 1.0], to: [3.3, 1.0]}
  - {from: [4.2, 1.0], to: [5.0, 1.0]}
  # office | office
  - {from: [2.5, 1.0], to: [2.5, 3.5]}
boxes:
  - {name: desk_west, center: [1.25, 3.15], size: [1.2, 0.6, 0.75]}
  - {name: desk_east, center: [3.75, 3.15], size: [1.2, 0.6, 0.75]}
robot: {start: [0.8, 0.5, 0.0]}
dock: [0.3, 0.5, 0.0]         # at the corridor's west end, facing along it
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
