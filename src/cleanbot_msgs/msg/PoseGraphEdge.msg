# One constraint of the pose graph (thesis Sec. 3.1.1.3 / 3.2.4): the pose of `to_id` expressed in `from_id`.
uint8 KIND_VISUAL=0
uint8 KIND_ODOMETRY=1
# Fallback when neither features nor odometry give a constraint: identity with a huge covariance.
uint8 KIND_IDENTITY=2

uint64 from_id
uint64 to_id
uint8 kind
geometry_msgs/Pose relative_pose
# 6x6 information matrix, row-major, ordering (x, y, z, roll, pitch, yaw) with rotations about fixed axes
# (the tangent-space order of geometry_msgs/PoseWithCovariance).
float64[36] information
# Feature matches that agreed with the transform (0 for odometry and identity edges).
uint32 inlier_count
