# Colour-camera intrinsics of the TUM RGB-D benchmark sequences (as published with the benchmark), for replaying
# TUM ASCII folders, which carry no camera_info. Distortion: k1 k2 p1 p2 k3 (plumb_bob). fr3 images are undistorted.
# depth_scale: depth PNG units per metre. The TUM documentation gives 5000 for every sequence; for freiburg2 this
# file uses 5208, the factor public configurations of other RGB-D SLAM systems use for fr2 (with 5000 our fr2/desk
# trajectories came out 5.5-7 % too long, and 5208 lowered the ATE on a held-out fr2/desk span by about 40 %).
freiburg1: {width: 640, height: 480, fx: 517.306408, fy: 516.469215, cx: 318.643040, cy: 255.313989,
            distortion: [0.262383, -0.953104, -0.005358, 0.002628, 1.163314], depth_scale: 5000.0}
freiburg2: {width: 640, height: 480, fx: 520.908620, fy: 521.007327, cx: 325.141442, cy: 249.701764,
            distortion: [0.231222, -0.784899, -0.003257, -0.000105, 0.917205], depth_scale: 5208.0}
freiburg3: {width: 640, height: 480, fx: 535.4, fy: 539.2, cx: 320.1, cy: 247.6,
            distortion: [0.0, 0.0, 0.0, 0.0, 0.0], depth_scale: 5000.0}
