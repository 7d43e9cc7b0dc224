description: >-
  Thesis ch. 5, second set-up: the table covered with a blue and yellow cloth and brown paint (K = 3 colour
  classes); the paint is harder to remove than on the plain table.
base: table
table:
  # 0.45 x 0.49 m: 11 x 12 whole 4 cm cells, the thesis's 132 (Table 5.1), all within the right arm's reach
  # with the sponge flat (the earlier 0.46 x 0.70 m table held 187 cells, 30 of them out of reach).
  center: [0.52, -0.2]
  size: [0.45, 0.49]
  height_m: 0.6
  cell_size_m: 0.01
  cloth_colors: [[40, 70, 170], [235, 205, 60]]
  paint_color: [110, 70, 40]
  paint_spots: 7
  spot_radius_m: 0.05
  p_remove_paint: 0.8
  # The noise of Fig. 5.5b, off here (TableSetup): smear_probability: 0.0 (the chance a wipe that removes
  # paint smears it onto a 4-neighbour), image_noise_std: 0.0 (Gaussian, 0..255, on every RGB channel).
  seed: 2
