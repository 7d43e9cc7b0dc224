description: >-
  Objects for surface coverage (thesis ch. 4) in front of the PR2: a chair-like, mostly planar object (seat and
  backrest) and a toy-car-like complex object (body, cabin, wheels) standing on a low stand.
floor: {min: [-1.0, -1.5], max: [2.5, 1.5]}
walls:
  - {from: [2.4, -1.5], to: [2.4, 1.5], height_m: 2.5}
robot: {type: pr2, base: [0.0, 0.0, 0.0], torso_m: 0.2, head_pan_tilt: [-0.35, 0.95],
        arm_start: [-2.0, 0.0, -1.5, -1.8, 0.0, -1.0, 0.0]}   # arm out of the camera's view
objects:
  # chair-like: a seat and a backrest on four legs, seat top at 0.55 m
  - {name: chair_seat, kind: box, center: [0.62, -0.45, 0.53], size: [0.34, 0.34, 0.04], color: [150, 95, 55]}
  - {name: chair_back, kind: box, center: [0.81, -0.45, 0.75], size: [0.04, 0.34, 0.40], color: [150, 95, 55]}
  - {name: chair_leg_1, kind: box, center: [0.47, -0.6, 0.255], size: [0.03, 0.03, 0.51], color: [90, 60, 35]}
  - {name: chair_leg_2, kind: box, center: [0.77, -0.6, 0.255], size: [0.03, 0.03, 0.51], color: [90, 60, 35]}
  - {name: chair_leg_3, kind: box, center: [0.47, -0.3, 0.255], size: [0.03, 0.03, 0.51], color: [90, 60, 35]}
  - {name: chair_leg_4, kind: box, center: [0.77, -0.3, 0.255], size: [0.03, 0.03, 0.51], color: [90, 60, 35]}
  # toy-car-like: body, cabin and four wheels on a stand, about 0.5 m long
  - {name: stand, kind: box, center: [0.62, 0.10, 0.20], size: [0.22, 0.40, 0.40], color: [120, 120, 125]}
  - {name: car_body, kind: box, center: [0.62, 0.10, 0.47], size: [0.26, 0.50, 0.14], color: [200, 30, 30]}
  - {name: car_cabin, kind: box, center: [0.62, 0.14, 0.60], size: [0.22, 0.24, 0.12], color: [210, 210, 230]}
  - {name: wheel_fl, kind: cylinder, center: [0.47, -0.04, 0.42], size: [0.06, 0.04], rpy: [0.0, 1.5708, 0.0], color: [25, 25, 25]}
  - {name: wheel_fr, kind: cylinder, center: [0.77, -0.04, 0.42], size: [0.06, 0.04], rpy: [0.0, 1.5708, 0.0], color: [25, 25, 25]}
  - {name: wheel_rl, kind: cylinder, center: [0.47, 0.24, 0.42], size: [0.06, 0.04], rpy: [0.0, 1.5708, 0.0], color: [25, 25, 25]}
  - {name: wheel_rr, kind: cylinder, center: [0.77, 0.24, 0.42], size: [0.06, 0.04], rpy: [0.0, 1.5708, 0.0], color: [25, 25, 25]}
appearance:
  floor: {texture: tiles, color: [180, 170, 150]}
  walls: {texture: plain, color: [200, 205, 210]}
