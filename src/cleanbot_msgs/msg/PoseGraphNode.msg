# One vertex of the SLAM pose graph (thesis Sec. 3.1.2): a camera pose at the time of one frame.
# id is unique and increasing within one run of the frontend.
uint64 id
# Stamp of the RGB image the vertex belongs to.
builtin_interfaces/Time stamp
# Initial guess of the camera pose in the map frame (optical frame, REP-103).
geometry_msgs/Pose pose
# True when the frontend selected this frame as a keyframe.
bool is_keyframe
# Wheel odometry of the camera at this vertex: the optical frame's pose in the odom frame (REP-105), so the
# backend can publish map -> odom. Only meaningful where has_odom_pose is true.
bool has_odom_pose
geometry_msgs/Pose odom_pose
