# Time in seconds and nanoseconds since an epoch (here: simulated time).

# Seconds component, range [-2^31, 2^31).
int32 sec

# Nanoseconds component, range [0, 10^9).
uint32 nanosec
