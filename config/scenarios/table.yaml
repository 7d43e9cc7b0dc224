description: >-
  Thesis ch. 5, first set-up: a white table in front of the PR2 with orange paint the sponge can remove
  (K = 2 colour classes). The whole table is within reach of the right arm.
floor: {min: [-1.0, -1.5], max: [2.5, 1.5]}
walls:
  - {from: [2.4, -1.5], to: [2.4, 1.5], height_m: 2.5}
robot: {type: pr2, base: [0.0, 0.0, 0.0], torso_m: 0.2, head_pan_tilt: [-0.35, 1.0],
        arm_start: [-2.0, 0.0, -1.5, -1.8, 0.0, -1.0, 0.0]}   # arm out of the camera's view
table:
  center: [0.58, -0.2]
  size: [0.46, 0.7]
  height_m: 0.6
  cell_size_m: 0.02
  cloth_colors: [[245, 245, 240]]
  paint_color: [235, 120, 25]
  paint_spots: 6
  spot_radius_m: 0.05
  p_remove_paint: 0.93
  seed: 1
appearance:
  floor: {texture: tiles, color: [180, 170, 150]}
  walls: {texture: plain, color: [200, 205, 210]}
