description: >-
  The apartment with few visual features (thesis Sec. 3.2.4, robot SLAM): nearly plain walls with a few
  marks, furniture in a repetitive stripe pattern, a floor of plain tiles (a repetitive grid). Visual odometry
  struggles here; wheel odometry has to help.
base: apartment
appearance:
  floor: {texture: tiles, color: [170, 165, 160]}
  walls: {texture: sparse, color: [215, 215, 210]}
  boxes: {texture: stripes, color: [150, 120, 90]}
