# The state of a set of joints: one entry per joint in each array,
# in the order of `name` (position [m or rad], velocity [m/s or rad/s],
# effort [N or N m]); arrays may be empty if a quantity is not known.

std_msgs/Header header

string[] name
float64[] position
float64[] velocity
float64[] effort
