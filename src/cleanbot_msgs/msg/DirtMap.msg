# Poisson dirt map of the floor (thesis ch. 6): a grid of cells, each with its own polluting rate.
std_msgs/Header header
# Grid geometry, as in nav_msgs/OccupancyGrid: resolution in m/cell, origin of cell (0, 0), size in cells.
nav_msgs/MapMetaData info
# Per cell, row-major (index = y * width + x):
# learned rate of dirt arriving, in particles per second (Poisson intensity lambda).
float32[] rate_per_s
# expected dirt present at header.stamp given the rate and the time since the cell was last cleaned.
float32[] expected_dirt
# time the cell was last cleaned (zero time when never cleaned).
builtin_interfaces/Time[] last_cleaned
