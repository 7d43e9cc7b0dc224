# The figures of thesis Tables 4.1 / 4.2 for one coverage plan.
float64 euclidean_distance_m
float64 task_time_s
# Effort: sum of absolute joint-angle changes along the path (Eq. 4.2), in rad.
float64 effort_rad
float64 calculation_time_s
uint32 patch_count
uint32 reachable_patch_count
