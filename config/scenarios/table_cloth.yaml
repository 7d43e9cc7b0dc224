description: >-
  Thesis ch. 5, second set-up: the table covered with a blue and yellow cloth and brown paint (K = 3 colour
  classes); the paint is harder to remove than on the plain table.
base: table
table:
  center: [0.58, -0.2]
  size: [0.46, 0.7]
  height_m: 0.6
  cell_size_m: 0.02
  cloth_colors: [[40, 70, 170], [235, 205, 60]]
  paint_color: [110, 70, 40]
  paint_spots: 7
  spot_radius_m: 0.05
  p_remove_paint: 0.8
  seed: 2
