description: >-
  Thesis ch. 5, first set-up: a white table in front of the PR2 with orange paint the sponge can remove
  (K = 2 colour classes). As in the thesis, the whole table is within reach of the right arm: the torso is
  low (0.1 m) and the table top overhangs the base's front by 4 cm (the simulator's table is a solid box).
floor: {min: [-1.0, -1.5], max: [2.5, 1.5]}
walls:
  - {from: [2.4, -1.5], to: [2.4, 1.5], height_m: 2.5}
robot: {type: pr2, base: [0.0, 0.0, 0.0], torso_m: 0.1, head_pan_tilt: [-0.35, 1.0],
        arm_start: [-2.0, 0.0, -1.5, -1.8, 0.0, -1.0, 0.0]}   # arm out of the camera's view
table:
  # 0.45 x 0.49 m: 11 x 12 whole 4 cm cells, the thesis's 132 (Table 5.1), all within the right arm's reach
  # with the sponge flat (the earlier 0.46 x 0.70 m table held 187 cells, 30 of them out of reach).
  center: [0.52, -0.2]
  size: [0.45, 0.49]
  height_m: 0.6
  cell_size_m: 0.01
  cloth_colors: [[245, 245, 240]]
  paint_color: [235, 120, 25]
  paint_spots: 3
  spot_radius_m: 0.05
  p_remove_paint: 0.93
  # The noise of Fig. 5.5b, off here (TableSetup): smear_probability: 0.0 (the chance a wipe that removes
  # paint smears it onto a 4-neighbour), image_noise_std: 0.0 (Gaussian, 0..255, on every RGB channel).
  seed: 1
appearance:
  floor: {texture: tiles, color: [180, 170, 150]}
  walls: {texture: plain, color: [200, 205, 210]}
