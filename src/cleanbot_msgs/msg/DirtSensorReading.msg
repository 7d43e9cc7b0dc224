# Reading of the vacuum robot's dirt sensor (thesis Sec. 7.2.2): particles detected during one interval.
std_msgs/Header header
# Number of dirt particles the sensor counted between the previous reading and header.stamp.
uint32 count
# Length of the interval the count covers, in seconds.
float32 interval_s
