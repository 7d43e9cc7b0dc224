# The figures of thesis Tables 4.1 / 4.2 for one coverage plan.
# Of the whole executed motion (dense legs over the surface and the transfers between components):
float64 euclidean_distance_m
float64 task_time_s
# Effort: sum of absolute joint-angle changes along the path (Eq. 4.2), in rad.
float64 effort_rad
# The thesis's calculation time: solving for the coverage path given the Euclidean graph (IK samples, costs,
# tour solver, layered shortest path), in s.
float64 calculation_time_s
uint32 patch_count
uint32 reachable_patch_count
# Of the solver's paths over the surface, every component (the thesis's table rows); the task time at the
# planner's joint speed (Eq. 4.3 with the thesis's omega = 2 rad/s for every joint unless set otherwise), and at
# the URDF velocity limits:
float64 surface_distance_m
float64 surface_task_time_s
float64 surface_task_time_urdf_s
float64 surface_effort_rad
# Building the executed motion after the calculation (dense IK legs, transfers, collision checks), in s.
float64 motion_time_s
# Patches the executed motion visits; sponge poses along it that intersect the scene, and arm configurations that
# put an arm link into it (0 and 0 for a safe plan; -1: the links were not checked).
uint32 planned_patch_count
uint32 colliding_pose_count
int32 arm_colliding_pose_count
