# Full state of the deploying boom after one solver step.
#
# Plane of motion: frame header.frame_id ("boom_base"), x along the guide
# (deployment direction), y up, origin at the guide exit (the root node).
# On a turning base (config [base]) the frame is "boom_hub": the hub's
# non-rotating frame, origin on its axis; /tf turns boom_base in it.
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
# Axial force N along the section normal (Reissner), tension positive [N].
float64[] axial_force
# Shear force Q across the section [N].
float64[] shear_force
# Bending moment [N m].
float64[] bending_moment

# Mechanical energies [J].
float64 kinetic_energy
float64 strain_energy
float64 gravitational_energy

# Energy balance of the last step [J]. With E = kinetic + strain +
# gravitational energy, energy_change = grid_kinetic_work + grid_strain_work
# + grid_gravity_work + hub_work - dissipated_energy + energy_residual.
# Change of E over the step, E(t2) - E(t1) [J].
float64 energy_change
# Work of gravity on the nodal motion over the step [J].
float64 gravity_work
# Kinetic energy the moving grid puts in or takes out, material carried through the guide exit included [J].
float64 grid_kinetic_work
# Strain energy change from the change of element length as the grid moves [J].
float64 grid_strain_work
# Gravitational energy change as the grid moves [J].
float64 grid_gravity_work
# Energy dissipated by the Kelvin-Voigt damping over the step, >= 0 [J].
float64 dissipated_energy
# Work of a turning hub on the beam through the clamped root over the step (0 for a fixed base) [J].
float64 hub_work
# What no term above explains (zero to Newton tolerance for a solved step) [J].
float64 energy_residual

# Reaction of the guide on the beam at the exit, averaged over the last
# step, in frame boom_base (x along the guide); zero after release.
# Force along the guide, the drive force (positive pushes the beam out) [N].
float64 reaction_axial_force
# Force across the guide [N].
float64 reaction_transverse_force
# Moment on the beam, counter-clockwise [N m].
float64 reaction_moment

# The hub carrying the guide (config [base]; zeros for a fixed base).
# Hub angle psi, counter-clockwise from x: the guide points along it [rad].
float64 hub_angle
# Applied hub rate [rad/s].
float64 hub_rate
# Commanded hub rate [rad/s] (0 for a free hub).
float64 commanded_hub_rate

# Newton-Raphson iterations of the last step (summed over its sub-steps).
uint32 newton_iterations
# Final scaled residual norm of the last Newton solve (dimensionless).
float64 newton_residual
# Commands refused since the start (non-finite values).
uint64 rejected_commands
# Commands beyond the speed limit since the start (clamped to it).
uint64 clamped_commands
