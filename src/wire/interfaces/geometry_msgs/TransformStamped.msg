# A transform from coordinate frame header.frame_id to child_frame_id at
# the time header.stamp.

std_msgs/Header header

# The frame id of the child frame.
string child_frame_id

Transform transform
