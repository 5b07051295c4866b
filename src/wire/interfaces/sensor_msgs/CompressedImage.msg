# A compressed image.

std_msgs/Header header # stamp: acquisition time; frame_id: optical frame

string format          # jpeg, png, qoi, ...
uint8[] data           # the compressed image buffer
