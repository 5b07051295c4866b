# An array of poses that represents a path.

std_msgs/Header header

geometry_msgs/PoseStamped[] poses
