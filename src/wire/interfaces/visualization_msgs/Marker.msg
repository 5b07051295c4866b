# A shape for RViz and Foxglove to draw.

int32 ARROW=0
int32 CUBE=1
int32 SPHERE=2
int32 CYLINDER=3
int32 LINE_STRIP=4
int32 LINE_LIST=5
int32 CUBE_LIST=6
int32 SPHERE_LIST=7
int32 POINTS=8
int32 TEXT_VIEW_FACING=9
int32 MESH_RESOURCE=10
int32 TRIANGLE_LIST=11
int32 ARROW_STRIP=12

int32 ADD=0
int32 MODIFY=0
int32 DELETE=2
int32 DELETEALL=3

# Header for timestamp and frame id.
std_msgs/Header header
# Namespace in which to place the object (with id, a unique name).
string ns
# Object ID, with the namespace.
int32 id
# Type of object.
int32 type
# 0 add/modify, 2 delete, 3 delete all.
int32 action
# Pose of the object in the frame of the header.
geometry_msgs/Pose pose
# Scale of the object; 1,1,1 means default (usually 1 meter square).
geometry_msgs/Vector3 scale
# Color of the object; in the range: [0.0-1.0]
std_msgs/ColorRGBA color
# How long the object should last before being automatically deleted; 0: forever.
builtin_interfaces/Duration lifetime
# Whether the marker is retransformed into its frame every timestep.
bool frame_locked

# For types that use them (POINTS, LINE_STRIP, ...).
geometry_msgs/Point[] points
# Either empty or one color per point.
std_msgs/ColorRGBA[] colors

# Texture resource for TRIANGLE_LIST markers.
string texture_resource
sensor_msgs/CompressedImage texture
UVCoordinate[] uv_coordinates

# Only used for text markers
string text

# Only used for MESH_RESOURCE markers.
string mesh_resource
MeshFile mesh_file
bool mesh_use_embedded_materials
