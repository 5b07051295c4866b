# Full state of the deploying boom after one solver step.
#
# Frame header.frame_id ("boom_base"): x along the guide (deployment
# direction), y up, z out of the plane of the planar model, origin at the
# guide exit (the root node).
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
# Cross-section rotation about z [rad]: the planar model's section angle;
# in the spatial model the rotation about z of the section normal
# projected on the x-y plane (z, qw..qz below give the full pose).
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
# What no term above explains (zero to Newton tolerance for a solved step;
# numerical_dissipation, appended below, is one more term of the balance:
# energy_change = ... - dissipated_energy - numerical_dissipation + energy_residual) [J].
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

# Appended for the spatial model (older recordings end above; a reader
# gives them the planar values below).
# Per node, root first: position out of the plane [m] (0 in the planar model).
float64[] z
# Per node: the section orientation, the unit quaternion qw + qx i + qy j + qz k
# turning the axes of header.frame_id onto the section axes (1: the section
# normal, 2 and 3: y and z at the guide exit). The planar model: the rotation
# about z by theta, qw = cos(theta/2), qz = sin(theta/2), qx = qy = 0.
float64[] qw
float64[] qx
float64[] qy
float64[] qz

# Per element, root element first, in the section frame (0 in the planar model).
# Shear force along the section's 3-axis [N].
float64[] lateral_shear_force
# Torque about the section normal [N m].
float64[] torsional_moment
# Bending moment about the section's 2-axis (out of the plane) [N m].
float64[] lateral_bending_moment

# The guide's reaction out of the plane, as the reaction_* above (0 in the planar model).
# Force along z [N].
float64 reaction_lateral_force
# Moment about x, the guide's axis [N m].
float64 reaction_torsional_moment
# Moment about y [N m].
float64 reaction_lateral_moment

# Energy taken out by the scheme's high-frequency dissipation over the last
# step (solver.high_frequency_dissipation; >= 0, 0 for the conserving scheme) [J].
float64 numerical_dissipation
