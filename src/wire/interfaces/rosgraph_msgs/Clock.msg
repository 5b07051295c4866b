# Time source for a ROS graph running on simulated time (/clock).

builtin_interfaces/Time clock
