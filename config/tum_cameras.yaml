# Colour-camera intrinsics of the TUM RGB-D benchmark sequences (as published with the benchmark), for replaying
# TUM ASCII folders, which carry no camera_info. Distortion: k1 k2 p1 p2 k3 (plumb_bob). fr3 images are undistorted.
freiburg1: {width: 640, height: 480, fx: 517.306408, fy: 516.469215, cx: 318.643040, cy: 255.313989,
            distortion: [0.262383, -0.953104, -0.005358, 0.002628, 1.163314]}
freiburg2: {width: 640, height: 480, fx: 520.908620, fy: 521.007327, cx: 325.141442, cy: 249.701764,
            distortion: [0.231222, -0.784899, -0.003257, -0.000105, 0.917205]}
freiburg3: {width: 640, height: 480, fx: 535.4, fy: 539.2, cx: 320.1, cy: 247.6,
            distortion: [0.0, 0.0, 0.0, 0.0, 0.0]}
