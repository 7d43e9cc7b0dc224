# What the frontend adds to the pose graph after one frame: new vertices and the edges that reach them.
std_msgs/Header header
cleanbot_msgs/PoseGraphNode[] nodes
cleanbot_msgs/PoseGraphEdge[] edges
