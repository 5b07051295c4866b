# Full state of the deploying boom after one solver step.
#
# Plane of motion: frame header.frame_id ("boom_base"), x along the guide
# (deployment direction), y up, origin at the guide exit (the root node).
# All quantities in SI units; angles in radians, counter-clockwise from x.

# Values of `phase`.
uint8 PHASE_DEPLOYING=0   # applied speed > 0
uint8 PHASE_HOLDING=1     # applied speed == 0, root clamped
uint8 PHASE_RETRACTING=2  # applied speed < 0
uint8 PHASE_RELEASED=3    # root clamp removed, beam in free flight

# stamp: simulated time of this state.
std_msgs/Header header

# Number of completed solver steps.
uint64 step

# Deployed length L(t) [m].
float64 deployed_length
# Deployment speed applied by the mechanism, after limits [m/s].
float64 applied_speed
# Deployment speed last commanded [m/s].
float64 commanded_speed
# One of PHASE_*.
uint8 phase

# Nodes, root node first, tip node last (elements + 1 entries).
# Position [m].
float64[] x
float64[] y
# Cross-section rotation [rad].
float64[] theta

# Stress resultants per element, root element first.
# Axial force along the element chord, tension positive [N].
float64[] axial_force
# Shear force [N].
float64[] shear_force
# Bending moment [N m].
float64[] bending_moment

# Mechanical energies [J].
float64 kinetic_energy
float64 strain_energy
float64 gravitational_energy

# Newton-Raphson iterations of the last step (summed over its sub-steps).
uint32 newton_iterations
# Final scaled residual norm of the last Newton solve (dimensionless).
float64 newton_residual
# Commands refused since the start (non-finite values).
uint64 rejected_commands
