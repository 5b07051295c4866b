# Standard metadata for higher-level stamped data types.

# Time of the data.
builtin_interfaces/Time stamp

# Frame this data is associated with.
string frame_id
