description: >-
  The apartment with few visual features (thesis Sec. 3.2.4, robot SLAM): plain walls, furniture in a
  repetitive stripe pattern, a plain floor. Visual odometry struggles here; wheel odometry has to help.
base: apartment
appearance:
  floor: {texture: plain, color: [170, 165, 160]}
  walls: {texture: plain, color: [215, 215, 210]}
  boxes: {texture: stripes, color: [150, 120, 90]}
