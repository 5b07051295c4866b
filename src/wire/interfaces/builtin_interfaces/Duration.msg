# Duration defines a period between two time points.
# Negative durations are represented by a negative sec with a positive nanosec.

# Seconds component, range is valid over any possible int32 value.
int32 sec

# Nanoseconds component in the range of [0, 10e9).
uint32 nanosec
