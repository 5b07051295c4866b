//! The spatial rod on the Downer & Park moving grid: variable-length
//! elements between the guide exit and the tip, deployed and retracted by
//! the planar core's drive, held or released at the ends of travel, with a
//! tip body, every step audited by its energy balance.
//!
//! # What is the planar core's, and called from it
//!
//! * The phantom grid and its kinetic matrices `M1`, `M2`, `M3` per element
//!   ([`GridInstant::element_kinetic`], Eq. 31), with the transport
//!   velocity `c(X) = V (1 - X/L)` of the material relative to the grid.
//! * The drive: the applied speed law under the command, the speed and
//!   acceleration limits, the braking toward the ends of travel and the
//!   sub-step shortened to end on them ([`travel::plan`]), with the length
//!   advanced by the trapezoidal rule `L2 = L1 + h (V1 + V2)/2`.
//! * The grid velocities and the kinetic energy of the translations on any
//!   grid, the transport part `Phi` and the clamped root's kinematic
//!   momentum (`core::dynamics::observe::Kinematics`, three fields per node:
//!   here `x, y, z`, all of density `rhoA`, the tip body's `(m, m, m)` on
//!   the tip node).
//!
//! # The step
//!
//! **Translations** are the planar core's Hamilton's-law step (its Eqs.
//! 43-44, `core::dynamics`) in each of the three components: with the
//! nodal positions `q` (inertial) and momenta `p`, over a sub-step `h` on
//! the midpoint grid (`L_h`, `V_h`),
//!
//! ```text
//!   a = M1 q_dot + M2 q_bar,   b = M2^T q_dot + M3 q_bar - f + F,
//!   2/h (a - p1) - b = 0,      p2 = p1 + h b,                           (G1)
//! ```
//!
//! (the planar core's `r = p1 - a + h/2 b` times `-2/h`, commensurate with
//! the rotations' rows; its `p2 = a + h/2 b` is taken as `p1 + h b`, equal
//! at the solution, so that the momentum changes by `h b` exactly,
//! whatever Newton's residual), `f` the translational part of the spatial
//! discrete force ([`super::discrete`]) at the midpoint element length
//! `l_h`, `F` the weights `rhoA g l_h/2` per element end (plus `m g` of a
//! tip body on the tip node). A tip body of mass `m` is a part of `M1` on the tip node's
//! diagonal (`a_n += m q_dot_n`): the tip node is a material point (its
//! transport speed is 0), as in the planar core.
//!
//! **Rotations** are nodal rigid bodies as in the fixed-length step
//! ([`super::dynamics`], Eqs. D2-D4): the Cayley increment `tau_i`,
//! `R_i2 = cay(tau_i) R_i1`, the spatial angular momentum
//! `pi_i2 = cay(tau_i) (2 I_i tau_i / h - pi_i1)` with `I_i = R_i1 J_i
//! R_i1^T` and `(pi_i2 - pi_i1)/h + m_i = 0`. The body inertia `J_i =
//! l_i diag(rho J, rho I_y, rho I_z)` (`l_i` the node's share of the
//! element lengths) is taken on the midpoint grid; a tip body adds its
//! `diag(Jx, Jy, Jz)` to the tip node's. The angular momenta `pi_i` are the
//! state (as `p` is for the translations): the angular velocity of a state
//! on a grid is `W_i = J_i(l)^-1 R_i^T pi_i`.
//!
//! **The rotary transport.** The material passing a grid node spins at
//! `W + c K` (`K` the curvature): the nodal rigid bodies carry the
//! material's momentum `pi_i = R_i J_i (W_i + c_i K_i)`, the elements a
//! gyroscopic and a centrifugal term on their curvature, and the clamped
//! root the spin of the material leaving the guide ("The rotary
//! transport" below, (R1)-(R9)); where the grid stands (`c = 0`), after a
//! release and on a turning hub every term of it is skipped.
//!
//! The unknowns of a sub-step are `(dx_i, tau_i)` per free node (the
//! clamped root is the guide's: at the origin with the axes of
//! `boom_base`); the system is block tridiagonal in 6x6 blocks, solved by
//! Newton with its exact tangent (the kinetic part of (G1) is
//! `2/h (M1/h + M2/2) - M2^T/h - M3/2` per component).
//!
//! # The energy balance
//!
//! With the grid frozen at the midpoint, the step conserves the Jacobi
//! integral `H = E - Phi` exactly: the translations by the planar core's
//! argument (`core::dynamics::observe`), the rotations by the rigid-body
//! identity `T_rot,2 - T_rot,1 = tau . (pi_2 - pi_1)/h` at the midpoint
//! inertia, the discrete force by `g . v = W_2 - W_1 + D` at `l_h`. Hence,
//! exactly, with the grids `g_1`, `g_h`, `g_2`,
//!
//! ```text
//!   E(z2, g2) - E(z1, g1) = [E(z2, g2) - E(z2, gh)] + [E(z1, gh) - E(z1, g1)]
//!                           + Phi(z2, gh) - Phi(z1, gh) - D + residual
//! ```
//!
//! booked in the planar core's [`EnergyBalance`] with the same meaning:
//! `grid_kinetic` (the explicit change of `T` as the grid moves, the
//! rotational part included, and the `Phi` terms), `grid_strain`,
//! `grid_gravity`, `dissipation` (Kelvin-Voigt on the material strain
//! rate, each state's strains on its own grid, so that the grid's stretch
//! of an unstrained rod is not damped; its stress works on the step's
//! increments through the strains on the midpoint grid, and the difference
//! of that work and the dissipation, its work on the grid's stretch, goes
//! to `grid_strain`, as in the planar core) and the `residual`. Events (an end of travel, the release) change the grid
//! at a fixed state; their jump goes into the grid terms.
//!
//! # A turning hub (`base.mode = "prescribed"` or `"free"`)
//!
//! The planar core's hub (`core::dynamics::hub`, called) turns the guide
//! about the z axis: its rate follows the command through
//! `base.max_angular_acceleration` or a `base.spin_up`, its angle by the
//! trapezoidal rule. The unknowns stay inertial; the clamped root node
//! sits where the hub puts it at both ends of every sub-step,
//!
//! ```text
//!   r_0 = r e(psi),   R_0 = R_z(psi),   e(psi) = (cos psi, sin psi, 0),  (H1)
//! ```
//!
//! so its increments are prescribed: `du_0 = r (e(psi_2) - e(psi_1))` and
//! the Cayley vector `tau_0` with `cay(tau_0) R_0,1 = R_z(psi_2)`, that is
//! `tau_0 = 2 tan((psi_2 - psi_1)/2) e3` (formed from the relative
//! quaternion, so that the root's rotation stays on the hub's angle). The
//! material leaves the guide with the guide's velocity `u_0 = r Omega
//! e(psi)'` plus the transport `V r'` (the translations' root velocity of
//! `Kinematics`, its z component 0), and the root's rigid body turns with
//! the hub: `pi_0 = R J_0 R^T Omega e3 = J_0,z Omega e3` on its grid, its
//! rotational energy `J_0,z(l) Omega^2 / 2` on any grid `l`. Nothing else
//! changes: the centrifugal stiffening, the Coriolis and Euler forces, and
//! out of the plane the coning of a spinning rod under gravity along z,
//! are the inertia of the inertial motion. The rod starts turning rigidly
//! with the hub at `base.initial_rate` (the planar core's start: `p_y =
//! rhoA Omega M1 x`, `pi_i = J_i Omega e3`, the tip body's `m Omega x_n`).
//!
//! **The hub's work.** The frozen-grid argument of the energy balance
//! with the root's rows kept gives, for the translations, the planar
//! core's term (its module docs, "A turning hub"): the clamp's impulse
//! `J = p_0(z_2, g_h) - p_0(z_1, g_h) - h b_0` on the root's step velocity,
//! less the inertia the root's consistent mass drives through the
//! difference of that step velocity and the mean of its end velocities,
//!
//! ```text
//!   W_t = J . du_0 / h - kappa rhoA l_h eps . (u0_2 - u0_1),
//!   eps = du_0 / h - (u0_1 + u0_2)/2.                                    (H2)
//! ```
//!
//! For the root's rigid body: the discrete gradient gives `g . v = W_2 -
//! W_1 + D` over all nodes' increments, the free nodes' rotation rows
//! `(pi_2 - pi_1)/h + g_i = 0` turn their part into their rotational
//! energy's change, and what is left of the root is its moment `g_0` (the
//! element's, held by the clamp) on `tau_0` and its own spin's energy
//! change at the midpoint inertia, `J_0,z(l_h) (Omega_2^2 - Omega_1^2)/2`.
//! With the clamp's moment impulse `M = h g_0 + J_0,z(l_h) (Omega_2 -
//! Omega_1) e3` that is
//!
//! ```text
//!   W_r = M . tau_0 / h - J_0,z (Omega_2 - Omega_1) (tau_0,z / h - (Omega_1 + Omega_2)/2),  (H3)
//! ```
//!
//! the work of the clamp's moment on the root's step rotation, less the
//! difference of `tau_0 / h` (`2 tan(dpsi/2)/h`) and the trapezoidal mean
//! rate, `O(h^2)`. `W_t + W_r` is booked as [`EnergyBalance::hub_work`],
//! and the residual `change - grid terms + dissipation - hub_work`
//! measures only what the solve failed to conserve, so the step control
//! refuses a dishonest step on a turning hub as on a fixed one. The
//! reaction is the clamp's impulse over the step (each state's root
//! momentum on its own grid, the root's spin change included) in the
//! guide's axes at the sub-step's mid angle, as the planar one. After a
//! release the hub turns on (a prescribed hub keeps following its
//! drive) and the rod flies off with the root's momentum and spin.
//!
//! **A free hub** (`base.mode = "free"`) of inertia `J` is driven by the
//! rod only, as the planar core's: its angular momentum changes by minus
//! the clamp's torque impulse about the axis,
//!
//! ```text
//!   J (Omega_2 - Omega_1) = -tau,   tau = M_z + (r0_bar x F)_z,
//!   psi_2 = psi_1 + h (Omega_1 + Omega_2)/2,                             (H4)
//! ```
//!
//! with the clamp's force and moment impulses `F`, `M` (the reaction's,
//! each state's root momentum on its own grid, the root's spin change
//! included) and the lever arm `r0_bar` at the midpoint of the root's
//! positions. The end angle `psi_2` is one more unknown of the sub-step,
//! coupled to the rod only through the root: found by the secant method
//! on (H4), each evaluation one solve of the rod (warm started) with the
//! root at `psi_2` ([`SpatialDeployment::solve_free_hub`]), so the cost
//! stays linear in the element count. The free nodes' moments balance
//! exactly about their midpoint positions (the discrete gradient); the
//! root's kinematic momentum differs from the midpoint relation's `M1 dq /
//! h` by `O(h^2)`, so hub and rod keep their total angular momentum to
//! second order, the defect at the root (`tests/spatial_hub.rs`). After a
//! release the free hub coasts at its rate.
//!
//! # Events and step control
//!
//! As the planar core: a sub-step that fails (Newton, a singular tangent,
//! the energy audit beyond `energy_tolerance` of the run's energy scale) is
//! halved and retried; after a success the sub-step doubles again, up to
//! `time_step`. Below `min_time_step` the step is refused with the typed
//! [`SpatialDynamicsError`] of the last failure, and (unlike the planar
//! core, which keeps the sub-steps accepted before) the state, time and
//! books are put back to where the step started. At `max_length` the
//! speed is set to zero or (`at_full_length = "release"`) the root is
//! released: it becomes free with the material momentum it carries and
//! the spin of the hub (none on a fixed base), the grid stops, and the rod
//! flies on with the tip body.
//!
//! A remainder of a step shorter than `travel::NEGLIGIBLE_SUB_STEP` of it
//! (the rounding of the braking law's stop time) is not integrated, as in
//! the planar core.
//!
//! # The round-off floor of Newton
//!
//! The sub-step could not be cut below about 1e-4 s (measured: Newton
//! stalled at a scaled residual of 1e-12 to 1e-10, above its tolerance,
//! from h = 1.25e-4 s down, on a straight rod accelerating from rest, n =
//! 12, `EA = 1e4`; the stalled rows were translations, their residual
//! wandering by 2e-9 N from iteration to iteration at 1.25e-4 s against
//! terms `2 a / h` of 25 N, and the floor rose as `1/h`). Not the
//! cancellation of `a - p1` in (G1): its rounding is `eps` of `2 a / h`,
//! 6e-15 N, and `2 a / h`, `2 p1 / h` are in the rows' scale. The cause is
//! the `beta` term of (D6) (`core::spatial::discrete`):
//! `beta = (W_2 - W_1 - g0 . P v) / |P v|^2` carries the rounding of
//! `W_2 - W_1`, and the
//! strains are formed from the chord `r_b - r_a` of positions of size
//! `|r|`, rounded to `eps |r|`, so `delta W = eps |r| S` (`S` the
//! stress); over the non-rigid increment `|P v| = l_h |dE|` (`dE` the
//! step's strain change, of order `h`) the force carries `delta W / (l_h
//! |dE|)`, of order `1/h`: `2.2e-16 * 1 m * 10 N / (0.042 m * |dE|)`,
//! the measured 2e-9 N for a strain change `|dE|` of 2.6e-5 in the step
//! (0.2 /s; not measured term by term). The fixed floor of
//! [`NewtonScale`] (`eps` times the stiffest section constant) does not
//! see it. Hence, once Newton's increments have come within `1e3`
//! tolerances, the translation rows' scale is raised to `64 / tolerance`
//! times that round-off (`SpatialDeployment::beta_round_off`, at least
//! `sqrt(eps)` of strain change assumed), and the step has converged when
//! two successive residuals are within tolerance of it: the increment
//! between them is then the solve of a residual at round-off, itself
//! round-off (the increment test stalled with the residual, at 1e-12 to
//! 2e-12). The test no longer asks of Newton more than the force can
//! give, and it accepts nothing unconverged: the energy audit of every
//! step still refuses a step beyond `energy_tolerance`, and on the rod
//! above it closes at 2.5e-14 of the energy scale or better at every step
//! from 1e-3 to 6.25e-5 s, uncut, in 2 to 3 solves a step
//! (`tests/spatial_deploy_small_steps.rs`). The cure in the
//! discrete gradient itself is now there: (D6') of `core::spatial::discrete`
//! forms `W_2 - W_1` from the strain increments, not as a difference of two
//! totals (the start strains formed once per sub-step in `prepare`), and the
//! end chord from the start chord and the increments
//! (`relative_end_state`); the raised scale above is kept as a guard.
//!
//! # The converged check
//!
//! Newton's last assembly of a sub-step only finds its residual within
//! tolerance; its tangent would never be used. So where one of the two
//! convergence tests can pass (the last increment within tolerance, or
//! within `1e3` tolerances with the last residual over its round-off
//! within tolerance; elsewhere neither can), the residual is assembled alone
//! (`SpatialDeployment::assemble_with` without the tangent, the element's
//! force by `discrete::discrete_force_residual`: the same operations as
//! the full evaluation's force, so the same residual bit for bit); should
//! the test fail after all, the residual is assembled again with its
//! tangent, the same numbers, before the solve. The iterates and the
//! Newton counts are those of the full assembly in every iteration
//! (`deploy/converged_check.rs` steps both side by side).
//!
//! Measured (callgrind, `benches/spatial_step.rs`, `deploy_step/spatial`:
//! the STEM boom deploying at 0.02 m/s, h = 1 ms, 2.8 Newton iterations
//! and 3.8 assemblies a step, the mean of the 40 warm-up steps): at 1,000
//! elements 59.97 million instructions a step with the tangent at the
//! check, 51.86 million with the residual alone (-13.5 %); at 24 elements
//! 1.496 and 1.301 million (-13.0 %). The element's residual alone costs
//! 2,018 instructions against the full evaluation's 9,054. In the tests'
//! 240 steps of the STEM boom (deploying, stopped, retracting, deploying
//! again) and 400 of a damped rod with the high-frequency dissipation
//! through its release into free flight, every check converged: none
//! needed the second assembly.
//!
//! # Length goals
//!
//! [`SpatialDeployment::set_length_goal`] with the planar semantics: the
//! planar drive's `StopAt` plan, the planar refusals
//! (`LengthGoal::accept`, one rule for both models).
//!
//! # The retraction to the stub against the planar model (measured)
//!
//! In the plane the two models converge toward each other at second order
//! in the deployment, the stop and the hold, and (from rest) in the
//! retraction to the stub. After a deployment, an abrupt stop and a hold,
//! the retraction did not converge at h = 4 to 0.5 ms. The cause is not
//! the rotary inertia nor its transport term (left out then; the difference is
//! the same to 1 % for `rhoI` 1e-10 and 1e-8), nor the stub event (it
//! grows before the stub, also with the drive braking gently): the
//! retraction multiplies the vibration energy (0.08 J at full length;
//! on the 0.2 m stub 0.9 to 1.5 J braking at 20 m/s^2, 2.5 to 6.4 J
//! stopping abruptly, varying with `h` in each model alone: not
//! converged at these steps) and raises the frequencies (`1/L^2` in
//! bending, `1/L` axially) until, on the stub's 17 mm elements, the
//! strain energy alternates from step to step (`omega h > 2`). What
//! departs first is the energy (h = 1 ms, 20 m/s^2): the two runs agree to
//! 3 digits down to L = 0.5 m (40 mm elements), then the spatial one
//! gains more from the grid (0.526 against 0.518 J at 0.4 m, 1.47 against
//! 1.33 J at 0.2 m), and the shapes part at every node alike (1e-6 m at
//! 0.7 m to 1e-4 m at 0.2 m), not first at the root, where the material
//! leaves, nor at the tip. Two
//! energy-conserving schemes represent the modes the step does not
//! resolve with O(1) differences of phase, so their shapes differ there
//! at the modes' amplitude; their energies still converge (12 % and 4 %
//! apart at 1 and 0.5 ms). With the modes resolved (the retraction from
//! rest at h = 1, 0.5, 0.25 ms) the shapes and energies converge at second
//! order (`tests/spatial_deploy_retraction.rs`).
//!
//! # In-plane agreement with the planar model: convergence, not round-off
//!
//! With all loads in the plane the spatial run stays in the plane exactly
//! (`z`, `qx`, `qy` exact zeros) and its drive is the planar one bit for
//! bit, but its shape cannot equal the planar `Simulation`'s to round-off:
//! the two are different second-order schemes of the same equations.
//!
//! 1. *The rotation update.* A node's rigid body steps by the Cayley map:
//!    in the plane `tau = 2 tan(dtheta/2) e3` and (D4) gives `(pi_1 +
//!    pi_2)/2 = J 2 tan(dtheta/2) / h`; the planar angle field steps
//!    linearly, `(p_1 + p_2)/2 = M1 dtheta/h + M2 theta_bar`. The discrete
//!    angular velocities differ by the factor `1 + dtheta^2/12`.
//! 2. *The rotary inertia.* Lumped per node here, with the nodal
//!    curvature (R1) in its transport, consistent (`rhoI M1`, `M2`, `M3`)
//!    in the planar core: a difference of the semi-discrete models of
//!    order `rhoI l^2`, which falls with the mesh. Without the transport
//!    (before (R1)-(R9)) it was of order `rhoI` and stayed: the tip of a
//!    heavy section deploying at 1 m/s (`rhoI` 1e-4 and 1e-3, `(n, h)` from
//!    (6, 4 ms) to (48, 0.5 ms)) stayed 4.4e-6 and 4.2e-5 m from the planar
//!    one (halvings 1.3 and 1.5); with it 7.1e-7 and 7.1e-6 m, falling by
//!    3.7 and 3.9 at the finest halving (`tests/spatial_rotary_transport.rs`).
//! 3. *The discrete gradient.* Here (D6), `g = P^T g0 + beta G P v`;
//!    in the planar core the averaged stress on the exact strain difference
//!    `B_bar` (`core::element`). Both give `g . dq = W_2 - W_1` exactly and
//!    are the midpoint gradient to O(h^2), but they are different
//!    functions of the two states.
//! 4. *Newton* stops at the relative tolerance 1e-12 in both, not at
//!    `eps`, from different starts and in different unknowns: even one
//!    scheme in two codes would agree per step to the tolerance, not to
//!    round-off, and the retraction amplifies differences.
//!
//! Agreement to round-off would take the exponential map with `(pi_1 +
//! pi_2)/2 = J log(R_1^T R_2)/h`, the consistent rotary inertia with its
//! transport, a spatial discrete gradient whose planar reduction is the
//! planar force term for term, and Newton to `eps` in both: a different
//! spatial scheme (and (D6) is the one whose momentum exactness is
//! proven). What the tests measure instead: the same drive bit for bit,
//! exact planarity, and convergence of shapes and energies to each other
//! at second order (`tests/spatial_deploy.rs`,
//! `tests/spatial_deploy_retraction.rs`), up to the model difference 2
//! above.
//!
//! # The rotary transport
//!
//! The material point at `X` has the velocity `u + c r'` and the body
//! angular velocity `W + c K` on the moving grid (`c(X) = V (1 - X/L)`, `R'
//! = R [K]x`). With lumped nodal inertias `J_i` and the nodal curvature
//!
//! ```text
//!   K_i = mean of psi_e / l over the node's elements (one at the root, two inside),   (R1)
//! ```
//!
//! (`psi_e = log(R_a^T R_b)` has the same components in the frames of both
//! of its nodes, so `K_i` is the body frame's of node `i`; the element's
//! own curvature `K_e = psi_e / l` is its strain, (E1) of
//! [`super::element`]: no other interpolation is introduced, and at second
//! order in `l` it is `K(X_i)`, as a nodal difference `log(R_i^T R_i+1)/l`
//! one-sidedly would not be), the rotational kinetic energy and the
//! material momentum of node `i` are
//!
//! ```text
//!   T_rot = 1/2 sum_i (W_i + c_i K_i) . J_i (W_i + c_i K_i),
//!   Pi_i  = J_i (W_i + c_i K_i),    pi_i = R_i Pi_i.                           (R2)
//! ```
//!
//! The momenta stay the state: `T_rot = 1/2 sum Pi_i . J_i^-1 Pi_i` is what
//! [`SpatialDeployment::energies`] books, unchanged. On a frozen grid the
//! Jacobi integral's rotational part is
//!
//! ```text
//!   H_rot = Pi . W - T_rot = 1/2 sum_i Pi_i . J_i^-1 Pi_i - c_i K_i . Pi_i
//!         = 1/2 W . J W - 1/2 c^2 K . J K,      Phi_rot = sum_i c_i K_i . Pi_i,     (R3)
//! ```
//!
//! the transport part `Phi_rot = T_rot - H_rot`, as `Phi` of the
//! translations (`c r' . p`). The root clamped to a fixed base has `W_0 =
//! 0`: its material momentum `Pi_0 = J_0 c_0 K_0` is kinematic (as the
//! translations' root momentum), its energy `1/2 c_0^2 K_0 . J_0 K_0` and
//! its part of `H` the centrifugal `-1/2 c_0^2 K_0 . J_0 K_0` on element 0's
//! curvature.
//!
//! **The step.** The free node's velocity relation, in the body frame
//! (`Tau = R_1^T tau`, `Pi_k = R_k^T pi_k`), with the two states' mean
//! nodal curvature `Kbar_i = (K_i1 + K_i2)/2` (each state's on the
//! midpoint grid `l_h`),
//!
//! ```text
//!   J Tau / h = Pibar - c J Kbar,    i.e.   pi_2 = cay(tau) (2 I tau / h - pi_1 + 2 c R_1 J Kbar)   (R4)
//! ```
//!
//! (with the high-frequency dissipation's (X6), `J (Tau/h + c Kbar) = Pi_1 +
//! theta dPi`: the offset is `cay(tau) c R_1 J Kbar / theta`), so that
//! `T0_2 - T0_1 = dPi . J^-1 Pibar = tau . dpi / h + c dPi . Kbar` (the
//! identity of [`super::dynamics`], D5, plus the offset), and the balance
//! `dpi = -h m` is untouched. Then `Delta H_rot = -sum_i tau_i . m_i - sum_i
//! c_i (K_i2 - K_i1) . Pibar_i` (with `Kbar` the mean, `dPi . Kbar - Delta
//! (K . Pi) = -(K_2 - K_1) . Pibar`), so the elements must carry a discrete
//! gradient of the curvature functional
//!
//! ```text
//!   U_e(K_e) = -Lambda_e . K_e - 1/2 K_e . Q_e K_e,
//!   Lambda_e = sum_(free i in e) c_i Pibar_i / 2,    Q_0 = c_0^2 J_0 (the root), else 0,   (R5)
//! ```
//!
//! (`sum_e Lambda_e . dK_e = sum_i c_i Pibar_i . dK_i` by (R1)), with
//! `Lambda` held at its value of the iterate. Its continuous gradient at a
//! state has only moments, `S R_m x / l` on node a and its opposite on b,
//! `x = Lambda + Q K` (`delta K = R_m^T S Dtheta / l`, (E5) of
//! [`super::element`]); it annihilates the rigid increments already (no
//! force; equal and opposite moments), so the discrete gradient is its
//! mean at the two states corrected along the relative increment `d =
//! (tau_b - tau_a)/2` alone:
//!
//! ```text
//!   m_e = mbar - beta d,   beta = (U_e2 - U_e1 + 2 mbar . d) / (2 |d|^2),
//!   U_e2 - U_e1 = -Lambda . dK - 1/2 dK . Q (K_1 + K_2)  (exact: quadratic in K),   (R6)
//! ```
//!
//! `m_e` on node a, `-m_e` on node b: `g . v = U_e2 - U_e1` exactly, no
//! force and no net moment, so the linear and angular momentum balances
//! are those of the step without it (exact in free flight, where the term
//! is off anyway; with the root clamped the clamp's impulse takes the
//! rest). At `|d|^2 < 1e-28` (a rigid relative increment to round-off)
//! `beta` is not formed. `beta d` is `O(|v|^2)` as (D6)'s correction.
//! Summing, `Delta H = 0` on the frozen grid exactly: the free nodes'
//! `-sum c_i dK_i . Pibar_i` cancels `sum_e Lambda_e . dK_e`, the root's
//! `-1/2 c_0^2 Delta (K_0 . J_0 K_0)` its `Q` term.
//!
//! **The audit** books, with the translations' `Phi`, `Phi_rot(z_2, g_h) -
//! Phi_rot(z_1, g_h)` in `grid_kinetic` (the root's part `c_0^2 K_0 . J_0
//! K_0`), and the root's kinematic spin energy in each state's kinetic
//! energy on each grid (R7); the clamp's moment impulse gains the change
//! of the root's kinematic spin, `pi_0,2 - pi_0,1` (R8), the spin flux the
//! guide supplies. Measured (`tests/spatial_rotary_transport.rs`, `rhoI =
//! 1e-3`, `rhoI / (rhoA l^2)` 0.6, abrupt stops at 1e4 m/s^2 and the
//! retraction to the stub, h = 1 ms): the largest step residual 8.2e-14 of
//! the scale in the plane, 7.2e-14 out of it, 8.7e-14 with `chi = 0.5`.
//!
//! **The tangent (R9)** carries the offset's dependence on `tau_i` through
//! `cay(tau)` and through `Kbar_i` (the end curvatures of the node's
//! elements, `dK_e2 = S_2 R_m2^T (A_b dtau_b - A_a dtau_a) / l`, (E5) of
//! [`super::element`]), and the elements' moments' dependence on the nodal
//! momenta through `Lambda_e` (`dPi_2 / dtau = k J R_1^T / h`, `k = 2 /
//! (1 + chi)`), all within the block-tridiagonal pattern; it leaves out
//! the elements' moments' own dependence on the curvature at fixed
//! `Lambda` (of order `Lambda / l` against the stiffness `D / l`), so
//! Newton converges linearly at that small rate; the residual and the
//! audit are exact. Measured (the heavy section of the tests out of the
//! plane, `rhoI` 1e-4
//! and 1e-3, 24 elements, deploying at 1 m/s, h = 1 ms): 3.00 Newton
//! iterations a step, as without the transport (3.98 and 4.94 before the
//! tangent had these terms). The cost of a deploying step (callgrind, the
//! STEM boom of `benches/spatial_step.rs` at 24 elements, 0.02 m/s, the
//! test profile: 200 steps after 40): 2.56 million instructions against
//! 2.15 million without the transport (+19 %; 2.34 million, +9 %, without
//! its tangent), the same 2.775 Newton iterations a step.
//!
//! **A turning hub** (`base.mode` prescribed or free) does not carry the
//! transport: its root spins with
//! the hub, `W_0 = Omega e3`, and the term `c_0 W_0 . J_0 K_0` of the
//! root's energy, driven by the hub's rate, would enter the hub's work
//! (H3) and a free hub's balance (H4); not derived here, so there the rod
//! is as before, `W_grid` only (a model difference of order `rhoI c^2 /
//! EI`).
//!
//! # The high-frequency dissipation (`solver.high_frequency_dissipation`)
//!
//! `chi` in [0, 1] (0: the conserving scheme above, its numbers bit for
//! bit: every term below is skipped, not added as a zero). The planar
//! core's scheme (its module docs, "High-frequency dissipation") has two
//! terms, and neither carries over alone:
//!
//! * *The stress term alone* (a Kelvin-Voigt stress of damping time
//!   `chi h / 2`) leaves an unresolved mode's velocity undamped. On one
//!   mode `x'' + c x' + omega^2 x = 0`, `c = chi h omega^2 / 2`, the
//!   midpoint rule multiplies the two eigen-solutions `s` of `s^2 + c s +
//!   omega^2 = 0` by `(1 + h s/2) / (1 - h s/2)`; for `W = omega h -> inf`,
//!   `h s_1 -> -chi W^2 / 2` and `h s_2 -> -2 / chi`:
//!
//!   ```text
//!     lambda_1 = (1 - chi W^2/4) / (1 + chi W^2/4) -> -1,
//!     lambda_2 -> -(1 - chi) / (1 + chi),                                (X1)
//!   ```
//!
//!   so at the stub's `W = 80` and `chi = 1`, `|lambda_1| = 0.99875`: the
//!   mode is not dissipated. The velocity term is what makes the pair the
//!   theta method (`rho_inf = (1 - chi)/(1 + chi)` for both).
//!
//! * *The velocity term* `dw = dp` alone breaks the angular momentum,
//!   whatever is done to the rotations' velocity relation. In free flight
//!   (`M2 = M3 = 0`) the translations' relation becomes `M1 dq / h = p_1 +
//!   theta dp`, `theta = (1 + chi)/2`, and the balances (D3 of
//!   [`super::dynamics`]) stay, so with the momentum identity of
//!   [`super::dynamics`] ("Momenta")
//!
//!   ```text
//!     L_2 - L_1 = sum_i dq_i x (p_1 + p_2)_i / 2 + rbar_i x dp_i + dpi_i
//!               = -chi/2 sum_i dq_i x dp_i,                               (X2)
//!   ```
//!
//!   the rest cancelling as in the conserving step (`M1` symmetric with
//!   scalar blocks; the discrete gradient balances its moments about
//!   `rbar`). The rotations enter `L` only through `dpi_i = -h m_i`, which
//!   a dissipative relation between `tau_i` and `pi_i` leaves as it is: it
//!   cannot cancel (X2). For a tumbling rod `dp_i` is centripetal and `dq_i`
//!   tangential, so (X2) is of first order and of one sign: the planar
//!   core, which has this term, measured 1.1e-3 of `L` in 2 s at `chi = 1`,
//!   `h = 1e-4` (`tests/high_frequency_dissipation.rs`).
//!
//! **What is here.** The stress term, carried by the closed-form damping
//! of [`super::discrete`] (K1-K3, its momenta exact) with the damping time
//! `beam.damping_time + chi h / 2` (so it follows the grid as the physical
//! damping does), and the translations' relation (G1) with a velocity term
//! `w`:
//!
//! ```text
//!   2/h (a - p1) - b - chi/h w = 0,    p2 = p1 + h b,
//!   i.e.  a = p1 + h b/2 + chi/2 w,    dw = h b - M2 dq,
//! ```
//!
//! so that the momentum still changes by `h b` exactly. With the root
//! clamped (`L` is not conserved there) `w = dw`, the planar core's term;
//! in free flight `w` is `dw` projected off the six rigid motions of the
//! increments in the `M1^-1` metric: the three rotations about the centre
//! of mass's step and the three translations,
//!
//! ```text
//!   w = dw - M1 Y beta - M1 T t,   (Y beta)_i = beta x dq'_i,   (T t)_i = t,
//!   dq'_i = dq_i - dc,   dc = sum_i m_i dq_i / M,   m_i = sum_j (M1)_ij,   M = sum_i m_i,
//!   G' beta = s',   G' = Y^T M1 Y = tr(S') I - S',   S' = sum_i dq'_i v'_i^T,
//!   s' = sum_i dq'_i x dw_i,   v' = M1 dq',   t = W / M,   W = sum_i dw_i,           (X3)
//! ```
//!
//! (`m_i` the lumped masses, the tip body's on the tip node; `dc` the step
//! of the centre of mass, exactly so: `sum_i m_i r_i` is `int rhoA r ds`
//! for positions linear in each element.) The two families are
//! `M1`-orthogonal, `T^T M1 Y beta = beta x sum_i m_i dq'_i = 0`, so the
//! projection splits into the 3x3 `G'` and `t`; `M1 Y beta = beta x v'_i`
//! node by node (`M1` has scalar blocks) and `M1 T t = m_i t`. Then
//!
//! ```text
//!   sum_i w_i = W - beta x sum_i v'_i - M t = 0          (sum_i v'_i = 0),
//!   sum_i dq_i x w_i = sum_i dq'_i x w_i = s' - G' beta = 0,
//! ```
//!
//! the first because `sum_i v'_i = sum_j m_j dq'_j = 0`, the second with
//! `dq' x (beta x v') = beta (dq' . v') - v' (dq' . beta)` summed. The
//! second is (X2) with `w` in place of `dp`: the angular momentum about
//! the origin changes exactly by the loads' torque. The first makes the
//! centre of mass move with the mean momentum: in free flight (`M2 = M3 =
//! 0`) `a = M1 dq / h`, and summing the relation over the nodes, `sum_i
//! (M1 dq)_i = M dc`,
//!
//! ```text
//!   M dc / h = sum_i (p1 + h b/2 + chi/2 w)_i = (P_1 + P_2) / 2,
//! ```
//!
//! the trapezoidal rule on `c' = P / M` with `P_2 = P_1 + h sum_i b_i`
//! (the internal forces sum to zero): under a uniform gravity `c(t) = c_0 +
//! v_0 t + g t^2/2` exactly, and the angular momentum about the centre of
//! mass, `L_c = L - c x P`, changes by `dL - dc x P_bar - c_bar x dP = 0`
//! (gravity's torque about the origin is `h c_bar x M g`). With the
//! rotations alone projected off, `sum_i w_i = -beta x M dc`, and `L_c`
//! drifted by `chi/2 dc x sum_i w_i` a step, of first order (measured on
//! the tumbling rod of `tests/spatial_high_frequency_dissipation.rs`, 2 s
//! at `chi = 0.5`, `h = 1e-3`: the centre of mass 2.5e-4 m off its closed
//! form, `L_c` off by 6.0e-5 of 2.3 kg m^2/s; now 1e-15 m and 1e-11). The
//! linear momentum is untouched (`p2 = p1 + h b`). The energy: on the
//! midpoint grid `dw = M1 du`, `du` the change of the grid velocities, and
//! `dq / h = u_bar + chi/2 M1^-1 w`, so the kinetic energy of the
//! translations changes by `dq . dp / h - chi/2 dp . M1^-1 w`, where `dp
//! . M1^-1 w = w . M1^-1 w + beta . Y^T w + t . T^T w = w . M1^-1 w`:
//!
//! ```text
//!   D_chi,kin = chi/2 w . M1^-1 w = chi/2 x . M1 x >= 0,   x = du - Y beta - T t   (w = dw: x = du).
//! ```
//!
//! `G'` is singular for collinear relative increments (a
//! straight rod stretching or turning about its own line: no rotation to
//! project off about that line, and `s'` has no component along it); `G' +
//! 2 eps tr(S') I` keeps `beta` bounded (X4), at the cost of `Y^T w = 2
//! eps tr(S') beta`, round-off. Increments all equal (`dq' = 0`) give
//! `beta = 0`; the translations' part stays.
//!
//! **The tangent.** Besides the local terms (the translation rows of the
//! discrete force's Jacobian and of `M2^T/h + M3/2` times `1 + chi`, `+
//! chi/h M2`, and in free flight `chi/h M1 [beta]x`), `beta`, `t` and `dc`
//! depend on every node's increments. The residual's part `chi/h (beta x
//! v'_i + m_i t)` changes by `-chi/h [v'_i]x d beta + chi/h m_i (dW/M -
//! [beta]x d dc)` besides the local term, with `d dc = sum_j m_j ddq_j / M`
//! and `d beta = G'^-1 C_r^T dz`,
//!
//! ```text
//!   C_r^T dz = d s' - dG' beta
//!            = sum_i dq'_i x ddw_i + sum_j A_j ddq_j,
//!   A_j = -[dw_j - m_j W / M]x - 2 beta v'_j^T + (v'_j . beta) I + v'_j beta^T,
//!   C_t^T dz = dW - [beta]x sum_j m_j ddq_j,   ddw = h db - M2 ddq,          (X5)
//! ```
//!
//! (`(1 + 2 eps)` on the trace term with (X4);
//! `dS' = sum_j (ddq_j v'_j^T + v'_j ddq_j^T)` since `sum_j v'_j = 0`
//! takes the `d dc` terms out, and `-d dc x W` of `d s'` gives the `m_j W / M` of `A_j`.) The tangent
//! is the block-tridiagonal `K` plus `U C^T` of rank 6, `U = [-chi/h [v']x
//! G'^-1, chi/h m_i / M I]`, `C = [C_r, C_t]`, solved by the block
//! factorization with six more right-hand sides in the same sweep and a
//! 6x6 capacitance (Sherman-Morrison-Woodbury,
//! [`SpatialTridiagonal::solve_with_low_rank_update`]), still linear in
//! the elements. The elements leave `sum_i dq_i x ddw_i` and `dW` in the
//! columns of `C`; `- dc x dW` turns the first into `sum_i dq'_i x ddw_i`.
//! In free flight `dW = 0` (the discrete force's translation invariance:
//! its nodal forces sum to zero at every state), formed anyway.
//!
//! **The rotations' velocity term.** With the Cayley midpoint rule alone
//! torsion and the nodal rigid bodies would get the stress term only,
//! (X1): their high modes damped at `|lambda_1|` above. The nodal rigid
//! body's relation (D4 of [`super::dynamics`]) is, in the body frame
//! (`Pi = R^T pi`, `Tau = R_1^T tau`; `R_2^T pi_2 = R_1^T cay(tau)^T
//! pi_2`), the midpoint rule `J Tau / h = (Pi_1 + Pi_2)/2`; the velocity
//! term makes it the theta method,
//!
//! ```text
//!   J Tau / h = Pi_1 + theta dPi,   dPi = Pi_2 - Pi_1,   theta = (1 + chi)/2,
//!   i.e.  pi_2 = cay(tau) (I tau / (theta h) - (1 - theta)/theta pi_1),     (X6)
//! ```
//!
//! `I = R_1 J R_1^T` the midpoint inertia, so that with the stress term a
//! torsional mode's step is the theta method, as the axial one is. The
//! balance `(pi_2 - pi_1)/h + m = 0` is untouched, so the angular momentum
//! is exact as before: the rotations enter `L` only through `dpi_i = -h
//! m_i`, whatever relates `tau_i` to `pi_i` (the discrete gradient
//! balances its moments about `rbar` for any increments), and nothing has
//! to be projected off for it. The energy: `tau . pi = Tau . Pi` for
//! either state (`cay(tau) tau = tau`), so `tau . dpi / h = Tau . dPi / h`,
//! and at the midpoint inertia
//!
//! ```text
//!   T_rot,2 - T_rot,1 = dPi . J^-1 (Pi_1 + Pi_2)/2 = Tau . dPi / h - D_chi,rot,
//!   D_chi,rot = chi/2 sum_i dPi_i . J_i^-1 dPi_i >= 0,
//! ```
//!
//! booked with the translations' `D_chi,kin`. Its price: a rigid rotation
//! whose nodal body angular momenta change (a rod tumbling about an axis
//! that is not a principal one of its nodal bodies: `dPi = h Pi x W` by
//! Euler's equations) loses `chi h^2/2 |Pi x W|^2_J^-1` a step, of the
//! order of the nodal rotary inertia (1e-5 of the translations' for a
//! boom); the translations' projection has no counterpart here, because
//! `L` needs none. With the rod's own torque the nodal body's relation is
//! (X6) with `pi'_1 = (1 - theta)/theta pi_1`, `I' = I/(2 theta)` in the
//! conserving form, so its tangent is the conserving one's
//! (`SpatialDeployment::rigid_body`).
//!
//! **The audit** books [`EnergyBalance::numerical_dissipation`]: the
//! stress term's share `chi h / (2 eta)` of the Kelvin-Voigt dissipation
//! (`eta` its whole damping time; the dissipation is linear in it) plus
//! `D_chi,kin` and `D_chi,rot` from the two states (`du` from their
//! momenta on the midpoint grid; in free flight `beta` from `G' beta =
//! sum_i dq'_i x (M1 du)_i` and `t = sum_i (M1 du)_i / M` with the step's
//! `dq`), all sums of squares; the stress term's work on the grid's
//! stretch goes to `grid_strain` with the physical damping's. The residual
//! then measures only what the solve failed to satisfy (at round-off:
//! `tests/spatial_high_frequency_dissipation.rs`). The fixed-length rod
//! ([`super::dynamics`]) has no such setting.
//!
//! **A prescribed turning hub (X7).** The root is clamped to the hub, so
//! the velocity term is the clamped rod's, `w = dw` on the free nodes'
//! translations and (X6) on the free nodal bodies (the root's body is the
//! hub's: its rotation and `pi_0` are prescribed, its rows not solved).
//! The translations' relation is the planar core's, component by
//! component, with the same consistent mass `M1`, so the planar argument
//! (its module docs, (P5)) carries over unchanged: with the root's grid
//! velocity `u_0` prescribed and changing by `du_0` over the step, `dw_f =
//! (M1 du)_f`, the Schur complement `S = kappa rhoA l_h` of `M1` at the
//! root (with the tip body's correction, `Kinematics::root_schur`) and
//! `x = du - S_v du_0` (`S_v` the field the consistent mass drags along
//! with a unit root velocity, `x_0 = 0`),
//!
//! ```text
//!   dH = hub_work - D - D_chi,
//!   D_chi,kin = chi/2 x^T M1 x = chi/2 (du^T M1 du - sum_k S du_0,k^2) >= 0,    (X7)
//! ```
//!
//! the hub's work (H3) the same expression as without the dissipation
//! (the clamp's impulse is the root rows' `dp - h b`, which the velocity
//! term does not enter; the root body's moment likewise), `D_chi,rot` the
//! free nodes' (X6) sum as on a fixed base. Counting `chi/2 S du_0^2` as
//! dissipation left the balance open by it every step (3.0e-8 of the
//! scale on the deploying spin-up of `tests/spatial_hub.rs` at `chi =
//! 0.5`; 6e-15 with (X7)).
//!
//! **A free hub** (`base.mode = "free"`) is still refused with `chi > 0`
//! here. The planar model keeps it now ((P6) of `core::dynamics`): the
//! velocity term changes the angular momentum of beam and hub about the
//! axis by `-chi/2 sum_j (y_j - s_j y_0) . w_j` over the free nodes, the
//! free nodes' rotation `y_j = J dq_j` less the part `s_j y_0` the root's
//! rotation drags along (`s = -M1_ff^-1 M1_f0`), and the projection of
//! `w` off `M1 y` with that field keeps it (measured there: the drift of
//! 1.8e-4 at `chi = 0.5`, h = 1 ms, goes to the conserving scheme's
//! 9e-9), its energy share a sum of squares in the frame of the root's
//! drag, its tangent one column carried beside the right-hand side. The
//! same here is the z component: `y_j = e_z x dq_j` of the translations,
//! `s` per translation field of the rod's `M1`, one column beside the six
//! of (X3) (rank one on a hub not yet released), and the rotations' rows
//! unprojected as in the planar model; it is not built yet.
//!
//! **Measured** (h = 1 ms, the undamped default strip in the spatial
//! model, `tests/spatial_high_frequency_dissipation.rs`): on the 0.1 m
//! stub excited to 4.03 J (an abrupt stop of a 2 m/s retraction plus the
//! first axial mode's shape at 20 m/s), held 2 s: `chi = 0` takes 7.14
//! Newton iterations a step, `chi = 1` 1.25 (3.02 before (X6): the
//! twist's and the nodal bodies' high modes were left ringing), neither
//! cuts; `chi = 1` leaves -1.1e-6 J (the static sag's energy, below the
//! straight stub's zero; 1.5e-4 J before (X6)), the 4.0346 J it booked as
//! dissipated closing the balance to 1.3e-11 J. The spectral radius per step of one element's axial and
//! torsional modes is the theta method's at `omega h` from 0.5 to 40
//! (the torsional one the midpoint rule's with the stress term's damping
//! before (X6): 0.99875 at `omega h = 80`, `chi = 1`); a
//! tumbling bent rod in free flight keeps its angular momentum to 1.6e-11
//! of 2.3 kg m^2/s over 2000 steps at `chi` = 0.5 and 1, about the origin
//! and about the centre of mass, and (with and without an oblique
//! gravity) its centre of mass on `c_0 + v_0 t + g t^2/2` to 1.1e-14 m
//! over 2 s and 24 m. Issue 21's random
//! speed commands on the undamped default boom at `chi = 1` keep the tip
//! within 1.000000 L over 60 s and over 600 s (at `chi = 0` the 600 s
//! soak was measured before at 8.0 Newton iterations a step and 2.2 %
//! cut).
//!
//! # Not here
//!
//! The rotary transport on a turning hub (above, "The rotary
//! transport"); the high-frequency dissipation on a turning hub. (`core::Simulation` carries this rod as its spatial variant,
//! [`super::model`]; the snapshot is written in `observe`.)

use nalgebra::{Matrix2, Matrix3, SMatrix, SVector, Vector3};

use crate::core::dynamics::command::DriveCommands;
use crate::core::dynamics::hub::{consistent_first_moment, FreeHubSecant, Hub, HubState};
use crate::core::dynamics::observe::Kinematics;
use crate::core::dynamics::travel::{self, TravelEvent};
use crate::core::dynamics::MAX_HUB_ITERATIONS;
use crate::core::grid::{GridInstant, KineticMatrices, TransportModel};
use crate::core::params::{AtFullLength, BaseParams, DeploymentParams, TipParams};
use crate::core::snapshot::EnergyBalance;

use super::discrete::{
    discrete_force_from_strains, discrete_force_residual, end_state, KelvinVoigt, N,
};
use super::dynamics::{
    NewtonScale, SpatialDynamicsError, SpatialEnergies, SpatialNodeState, RESIDUAL_HISTORY,
};
use super::element::{force_energy_and_strains, ElementState, SpatialSection};
use super::linalg::SpatialTridiagonal;
use super::rotation::Quat;

/// The snapshot and the run-time settings `core::Simulation` reads and sets.
mod observe;

/// The high-frequency dissipation's velocity term, its tangent and its
/// booking (module docs).
mod dissipation;

/// Setting the state of a rod at rest on its grid.
mod state;

/// The rotary transport: the nodal curvatures, the rigid bodies' offset,
/// the elements' gyroscopic and centrifugal terms and the audit's flux
/// (module docs, (R1)-(R9)).
mod transport;

/// The converged check's residual alone against the full assembly (tests).
#[cfg(test)]
mod converged_check;

/// A uniform spatial rod deployed from a guide, and the settings of its
/// time step.
#[derive(Debug, Clone, PartialEq)]
pub struct SpatialDeploymentProblem {
    pub section: SpatialSection,
    /// rhoA [kg/m].
    pub mass_per_length: f64,
    /// `[rho J, rho I_y, rho I_z]` about the section axes [kg m].
    pub rotary_inertia_per_length: [f64; 3],
    pub elements: usize,
    /// The drive and the travel (the planar model's `[deployment]`).
    pub deployment: DeploymentParams,
    /// The hub carrying the guide (the planar model's `[base]`).
    pub base: BaseParams,
    /// [m/s^2], x along the guide, y up, z out of the plane.
    pub gravity: [f64; 3],
    /// Kelvin-Voigt damping time \[s\] (0: none).
    pub damping_time: f64,
    /// `chi` in [0, 1] of the high-frequency dissipation (module docs; 0:
    /// the conserving scheme).
    pub high_frequency_dissipation: f64,
    /// The tip body (`[tip]`: mass, `[Jx, Jy, Jz]` about the section axes
    /// at the tip), if any.
    pub tip: Option<TipParams>,
    /// \[s\]
    pub time_step: f64,
    /// The smallest sub-step the step control cuts down to \[s\].
    pub min_time_step: f64,
    /// Relative Newton tolerance on residual and increment.
    pub newton_tolerance: f64,
    pub max_newton_iterations: u32,
    /// The largest energy-balance residual of a sub-step accepted, relative
    /// to the run's energy scale.
    pub energy_tolerance: f64,
}

/// What one [`SpatialDeployment::step`] did.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct SpatialDeployStepInfo {
    /// Newton iterations (solves), summed over the sub-steps accepted.
    pub newton_iterations: u32,
    /// The scaled residual of the last converged sub-step.
    pub residual: f64,
    /// The scaled residual at each of the first [`RESIDUAL_HISTORY`]
    /// assemblies of the last sub-step accepted (0 beyond its last).
    pub residual_history: [f64; RESIDUAL_HISTORY],
    pub sub_steps: u32,
    /// Times a sub-step was halved.
    pub cuts: u32,
    /// The root was released in this step.
    pub released: bool,
    /// The length goal in force was reached in this step (the rod at rest
    /// on its target, the goal ended).
    pub reached_target: bool,
    /// The energy balance of the step, summed over its sub-steps and
    /// events.
    pub balance: EnergyBalance,
    /// The guide's reaction on the rod over the step (zero after release).
    pub reaction: SpatialGuideReaction,
}

/// The reaction of the guide on the clamped root, averaged over a step, in
/// the axes of `boom_base` (x along the guide; on a turning hub the guide's
/// axes at each sub-step's mid angle): the clamp's impulse over
/// the step divided by the step. The force is the root row's of (G1),
/// `(p_root(t2) - p_root(t1))/h - b_root`, the momentum flux of the
/// material pushed out (`rhoA V^2` along the guide) included; the moment is
/// the element's internal moment on the root plus the change of the
/// root's spin (zero on a fixed base, where its rigid body is held at
/// rest).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct SpatialGuideReaction {
    /// [N]
    pub force: [f64; 3],
    /// [N m]
    pub moment: [f64; 3],
}

/// The state at the start of a step, put back if the step is refused.
#[derive(Debug, Clone)]
struct Saved {
    r: Vec<f64>,
    q: Vec<Quat<f64>>,
    p: Vec<f64>,
    pi: Vec<Vector3<f64>>,
    length: f64,
    speed: f64,
    commands: DriveCommands,
    released: bool,
    energy: SpatialEnergies,
    energy_scale: f64,
    dissipated: f64,
    time: f64,
    hub_state: HubState,
}

/// The deploying spatial rod; all storage is allocated in [`Self::new`].
#[derive(Debug, Clone)]
pub struct SpatialDeployment {
    problem: SpatialDeploymentProblem,
    density: [f64; 3],
    time: f64,
    steps: u64,
    cuts: u64,
    length: f64,
    speed: f64,
    /// The commands in force (speed, goal, hub rate) and their counts.
    commands: DriveCommands,
    released: bool,
    /// Positions, 3 per node.
    r: Vec<f64>,
    q: Vec<Quat<f64>>,
    /// Translational momenta, 3 per node (the clamped root's: kinematic).
    p: Vec<f64>,
    /// Spatial angular momenta.
    pi: Vec<Vector3<f64>>,
    energy: SpatialEnergies,
    energy_scale: f64,
    dissipated: f64,
    kinematics: Kinematics,
    /// The hub carrying the guide and its state.
    hub: Hub,
    hub_state: HubState,
    // Workspace.
    /// The hub at the end of the sub-step being solved.
    hub_end: HubState,
    /// A free hub's last secant slope `dB/dpsi_2` of its momentum balance
    /// (0: none yet).
    hub_slope: f64,
    kinematics2: Kinematics,
    r2: Vec<f64>,
    q2: Vec<Quat<f64>>,
    p2: Vec<f64>,
    pi2: Vec<Vector3<f64>>,
    a: Vec<f64>,
    b: Vec<f64>,
    z: Vec<f64>,
    /// The increments of the last sub-step accepted and its length (0:
    /// none since the start or a restore).
    z_prev: Vec<f64>,
    prev_h: f64,
    res: Vec<f64>,
    jac: SpatialTridiagonal,
    kinetic: Vec<KineticMatrices>,
    start_force: Vec<SVector<f64, N>>,
    /// The start state's strains `(Gamma, K)` per element, formed once per
    /// sub-step in `prepare` for (D6') of every assembly.
    start_strains: Vec<[f64; 6]>,
    /// The largest terms of the translation and rotation rows of the last
    /// assembly.
    row_scale: [f64; 2],
    damping: Vec<KelvinVoigt>,
    spatial_inertia: Vec<Matrix3<f64>>,
    saved: Saved,
    /// The high-frequency dissipation's workspace (empty at `chi = 0`).
    hfd: dissipation::Workspace,
    /// The rotary transport's workspace.
    transport: transport::Workspace,
    /// Test builds: the converged checks' counts, and the full assembly at
    /// every check on demand (module docs, "The converged check").
    #[cfg(test)]
    check: converged_check::Probe,
}

impl SpatialDeployment {
    /// The rod of `deployment.initial_length`, straight along x, moving
    /// with the phantom beam at the initial applied speed (the tip body
    /// with it), without spin.
    pub fn new(problem: SpatialDeploymentProblem) -> Result<Self, SpatialDynamicsError> {
        validate(&problem)?;
        let n = problem.elements;
        let d = &problem.deployment;
        let speed = d.speed.clamp(-d.max_speed, d.max_speed);
        let density = [problem.mass_per_length; 3];
        let tip = problem.tip.map(|t| [t.mass; 3]);
        let (hub, hub_state) = Hub::new(&problem.base);
        let energy_scale = characteristic_energy(&problem, &hub, hub_state);
        let unit = Quat::identity();
        let vec3 = vec![Vector3::zeros(); n + 1];
        let mut rod = Self {
            density,
            time: 0.0,
            steps: 0,
            cuts: 0,
            length: d.initial_length,
            speed,
            commands: DriveCommands::new(d.speed, hub.initial_command(hub_state)),
            released: false,
            r: vec![0.0; 3 * (n + 1)],
            q: vec![unit; n + 1],
            p: vec![0.0; 3 * (n + 1)],
            pi: vec3.clone(),
            energy: SpatialEnergies::default(),
            energy_scale,
            dissipated: 0.0,
            kinematics: Kinematics::new(n + 1, tip),
            hub,
            hub_state,
            hub_end: hub_state,
            hub_slope: 0.0,
            kinematics2: Kinematics::new(n + 1, tip),
            r2: vec![0.0; 3 * (n + 1)],
            q2: vec![unit; n + 1],
            p2: vec![0.0; 3 * (n + 1)],
            pi2: vec3.clone(),
            a: vec![0.0; 3 * (n + 1)],
            b: vec![0.0; 3 * (n + 1)],
            z: vec![0.0; 6 * (n + 1)],
            z_prev: vec![0.0; 6 * (n + 1)],
            prev_h: 0.0,
            res: vec![0.0; 6 * (n + 1)],
            jac: SpatialTridiagonal::new(n + 1),
            kinetic: vec![
                KineticMatrices {
                    m1: Matrix2::zeros(),
                    m2: Matrix2::zeros(),
                    m3: Matrix2::zeros(),
                };
                n
            ],
            start_force: vec![SVector::zeros(); n],
            start_strains: vec![[0.0; 6]; n],
            row_scale: [0.0; 2],
            // Buffers for any Kelvin-Voigt stress: the physical one or the
            // dissipation's stress term.
            damping: KelvinVoigt::buffers(
                n,
                problem.damping_time + problem.high_frequency_dissipation,
            ),
            spatial_inertia: vec![Matrix3::zeros(); n + 1],
            saved: Saved {
                r: vec![0.0; 3 * (n + 1)],
                q: vec![unit; n + 1],
                p: vec![0.0; 3 * (n + 1)],
                pi: vec3,
                length: 0.0,
                speed: 0.0,
                commands: DriveCommands::new(0.0, 0.0),
                released: false,
                energy: SpatialEnergies::default(),
                energy_scale: 0.0,
                dissipated: 0.0,
                time: 0.0,
                hub_state,
            },
            hfd: dissipation::Workspace::new(n, problem.high_frequency_dissipation),
            transport: transport::Workspace::new(n),
            #[cfg(test)]
            check: converged_check::Probe::default(),
            problem,
        };
        rod.move_with_the_phantom(speed);
        rod.observe_state();
        Ok(rod)
    }

    /// The initial state of [`Self::new`]: straight along the guide (from
    /// the hub's rim), moving with the phantom beam at `speed` and turning
    /// rigidly with the hub (the planar core's start): `p_x = rhoA V int
    /// N_i`, `p_y = rhoA Omega int N_i x` (the consistent `M1 x`, exact for
    /// the linear `x`), `pi_i = J_i Omega e3`, the tip body with the tip
    /// node.
    fn move_with_the_phantom(&mut self, speed: f64) {
        let n = self.problem.elements;
        let l = self.length / n as f64;
        let radius = if self.hub.moving {
            self.hub.radius
        } else {
            0.0
        };
        let rate = self.hub_state.rate;
        for i in 0..=n {
            self.r[3 * i] = radius + i as f64 * l;
            self.p[3 * i] = self.density[0] * speed * self.share(i, l);
        }
        if rate != 0.0 {
            for i in 0..=n {
                let m1x = consistent_first_moment(i, n, l, |j| self.r[3 * j]);
                self.p[3 * i + 1] = self.density[1] * rate * m1x;
                self.pi[i] = Vector3::new(0.0, 0.0, self.body_inertia(i, l)[2] * rate);
            }
        }
        if let Some(t) = &self.problem.tip {
            self.p[3 * n] += t.mass * speed;
            self.p[3 * n + 1] += t.mass * rate * self.r[3 * n];
        }
    }

    pub fn problem(&self) -> &SpatialDeploymentProblem {
        &self.problem
    }

    pub fn time(&self) -> f64 {
        self.time
    }

    pub fn steps(&self) -> u64 {
        self.steps
    }

    /// Sub-step halvings summed over the steps accepted.
    pub fn cuts(&self) -> u64 {
        self.cuts
    }

    pub fn nodes(&self) -> usize {
        self.q.len()
    }

    /// The energy dissipated by the Kelvin-Voigt damping since the start \[J\].
    pub fn dissipated_energy(&self) -> f64 {
        self.dissipated
    }

    /// The state of node `i`: position, rotation, the grid velocity (the
    /// velocity of the grid point, `u` of `core::grid`; the material's is
    /// `u + c r'`) and the spatial angular velocity `R W` of its rigid body.
    pub fn node(&self, i: usize) -> SpatialNodeState {
        let grid = self.grid();
        let l = grid.element_length();
        let first = self.first_free();
        let body = self.q[i].rotate_back(&self.pi[i].into());
        let j = self.body_inertia(i, l);
        let w = self.grid_angular_velocity(i, [0, 1, 2].map(|k| body[k] / j[k]));
        SpatialNodeState {
            position: [self.r[3 * i], self.r[3 * i + 1], self.r[3 * i + 2]],
            rotation: self.q[i].with_positive_scalar().to_array(),
            velocity: if i >= first {
                [0, 1, 2].map(|k| self.kinematics.velocity(3 * i + k, &grid))
            } else {
                self.root_velocity(self.hub_state).unwrap_or([0.0; 3])
            },
            angular_velocity: self.q[i].rotate(&w),
        }
    }

    /// The material velocity of the tip [m/s] (its grid velocity: the tip
    /// is a material point).
    pub fn tip_velocity(&self) -> [f64; 3] {
        let grid = self.grid();
        let n = self.problem.elements;
        [0, 1, 2].map(|k| self.kinematics.velocity(3 * n + k, &grid))
    }

    /// Kinetic (translations and rotations, the tip body's included),
    /// strain and gravitational energy of the state on its grid \[J\].
    pub fn energies(&self) -> SpatialEnergies {
        self.energy
    }

    /// `P = sum_i p_i` [kg m/s], the tip body's included (a clamped root's
    /// momentum is the material momentum there).
    pub fn linear_momentum(&self) -> [f64; 3] {
        let mut out = [0.0; 3];
        for node in self.p.chunks_exact(3) {
            for k in 0..3 {
                out[k] += node[k];
            }
        }
        out
    }

    /// `L = sum_i r_i x p_i + pi_i` about the origin [kg m^2/s].
    pub fn angular_momentum(&self) -> [f64; 3] {
        let mut out = Vector3::zeros();
        for (i, pi) in self.pi.iter().enumerate() {
            let r = Vector3::new(self.r[3 * i], self.r[3 * i + 1], self.r[3 * i + 2]);
            let p = Vector3::new(self.p[3 * i], self.p[3 * i + 1], self.p[3 * i + 2]);
            out += r.cross(&p) + pi;
        }
        out.into()
    }

    /// The nodal weights of the current state's grid, `rhoA g l_i` (plus
    /// `m g` on the tip node), [N].
    pub fn nodal_weight(&self, i: usize) -> [f64; 3] {
        let l = self.length / self.problem.elements as f64;
        self.weight(i, l)
    }

    fn weight(&self, i: usize, l: f64) -> [f64; 3] {
        let mut mass = self.density[0] * self.share(i, l);
        if i == self.problem.elements {
            mass += self.problem.tip.map_or(0.0, |t| t.mass);
        }
        self.problem.gravity.map(|g| mass * g)
    }

    /// The node's share of the element lengths `l`.
    fn share(&self, i: usize, l: f64) -> f64 {
        if i == 0 || i == self.problem.elements {
            0.5 * l
        } else {
            l
        }
    }

    /// The body inertia `J_i` of node `i` on elements of length `l`.
    fn body_inertia(&self, i: usize, l: f64) -> [f64; 3] {
        let share = self.share(i, l);
        let mut j = self
            .problem
            .rotary_inertia_per_length
            .map(|rho| rho * share);
        if i == self.problem.elements {
            if let Some(t) = &self.problem.tip {
                for (jk, tk) in j.iter_mut().zip(t.inertia) {
                    *jk += tk;
                }
            }
        }
        j
    }

    fn first_free(&self) -> usize {
        usize::from(!self.released)
    }

    fn grid_at(&self, length: f64, speed: f64) -> GridInstant {
        GridInstant {
            length,
            speed: if self.released { 0.0 } else { speed },
            elements: self.problem.elements,
            transport: TransportModel::RelativeToGrid,
        }
    }

    fn element_of(r: &[f64], q: &[Quat<f64>], e: usize) -> ElementState {
        ElementState {
            ra: [r[3 * e], r[3 * e + 1], r[3 * e + 2]],
            qa: q[e],
            rb: [r[3 * e + 3], r[3 * e + 4], r[3 * e + 5]],
            qb: q[e + 1],
        }
    }

    /// `1/2 sum W . J W` of the rotations `q`, momenta `pi` on elements of
    /// length `l`; a root clamped to a turning hub turns at the hub's rate
    /// `root_rate` about z on any grid, `1/2 J_0,z(l) Omega^2`.
    fn rotational_energy(
        &self,
        q: &[Quat<f64>],
        pi: &[Vector3<f64>],
        l: f64,
        root_rate: Option<f64>,
    ) -> f64 {
        let mut sum = 0.0;
        for (i, (q, pi)) in q.iter().zip(pi).enumerate() {
            let j = self.body_inertia(i, l);
            if let (0, Some(rate)) = (i, root_rate) {
                sum += 0.5 * j[2] * rate * rate;
                continue;
            }
            if i == 0 && !self.released && !self.hub.moving {
                // Clamped to a fixed base: the material's spin there is
                // kinematic (`root_transport_energy`).
                continue;
            }
            let body = q.rotate_back(&(*pi).into());
            sum += 0.5 * (0..3).map(|k| body[k] * body[k] / j[k]).sum::<f64>();
        }
        sum
    }

    /// The hub's rate if the root is clamped to a turning hub.
    fn clamped_root_rate(&self, s: HubState) -> Option<f64> {
        (self.hub.moving && !self.released).then_some(s.rate)
    }

    /// The translational velocity `u_0` of a root clamped to the hub in
    /// state `s` (`None` for a fixed base).
    fn root_velocity(&self, s: HubState) -> Option<[f64; 3]> {
        self.hub.root_velocity(s).map(|[x, y, _]| [x, y, 0.0])
    }

    /// The spatial angular momentum `J_0,z(l) Omega e3` of a root clamped
    /// to the hub in state `s`, on elements of length `l` (`R_z(psi)`
    /// leaves `e3`, so `R J R^T e3 = J_z e3`).
    fn root_spin(&self, s: HubState, l: f64) -> Vector3<f64> {
        Vector3::new(0.0, 0.0, self.body_inertia(0, l)[2] * s.rate)
    }

    /// The root's increments to where the hub puts it at `hub_end`: the
    /// position `r e(psi_2)` less the start's, and the Cayley vector `tau_0`
    /// with `cay(tau_0) q_0 = R_z(psi_2)` (from the relative quaternion, so
    /// that the root's rotation does not drift from the hub's angle).
    fn prescribe_root(&mut self) {
        let [x, y, _] = self.hub.root_pose(self.hub_end);
        let target = [x, y, 0.0];
        let (sin, cos) = (0.5 * self.hub_end.angle).sin_cos();
        let turn = Quat {
            w: cos,
            v: [0.0, 0.0, sin],
        } * self.q[0].conj();
        let turn = turn.with_positive_scalar();
        for (k, target) in target.into_iter().enumerate() {
            self.z[k] = target - self.r[k];
            self.z[3 + k] = 2.0 * turn.v[k] / turn.w;
        }
    }

    /// Whether node `i` moves in the sub-step: free, or the root on a
    /// turning hub.
    fn moves(&self, i: usize) -> bool {
        i >= self.first_free() || self.clamped_root_rate(self.hub_end).is_some()
    }

    fn strain_energy(&self, r: &[f64], q: &[Quat<f64>], l: f64) -> f64 {
        (0..self.problem.elements)
            .map(|e| Self::element_of(r, q, e).energy(&self.problem.section, l))
            .sum()
    }

    /// `-sum_i F_i . r_i` on elements of length `l`.
    fn gravitational_energy(&self, r: &[f64], l: f64) -> f64 {
        let mut sum = 0.0;
        for i in 0..self.q.len() {
            let f = self.weight(i, l);
            sum -= (0..3).map(|k| f[k] * r[3 * i + k]).sum::<f64>();
        }
        sum
    }

    /// Observes the state on its grid: velocities, energies, and a clamped
    /// root's kinematic momentum.
    fn observe_state(&mut self) {
        let grid = self.grid();
        let first = self.first_free();
        let root_velocity = self.root_velocity(self.hub_state);
        self.kinematics
            .observe(&self.r, &self.p, &grid, &self.density, first, root_velocity);
        let l = grid.element_length();
        if !self.released {
            let root = self.kinematics.root_momentum(&self.r, &grid, &self.density);
            self.p[..3].copy_from_slice(&root);
            if self.hub.moving {
                self.pi[0] = self.root_spin(self.hub_state, l);
            } else if self.carries_transport(&grid) || self.pi[0] != Vector3::zeros() {
                self.pi[0] = self.root_transport_momentum(&self.q, &grid);
            }
        }
        let rate = self.clamped_root_rate(self.hub_state);
        let mut rotational = self.rotational_energy(&self.q, &self.pi, l, rate);
        if let Some(root) = self.root_transport_energy(&self.q, &grid) {
            rotational += root;
        }
        self.energy = SpatialEnergies {
            kinetic: self.kinematics.energy(&grid).kinetic + rotational,
            strain: self.strain_energy(&self.r, &self.q, l),
            gravity: self.gravitational_energy(&self.r, l),
        };
        let e = &self.energy;
        self.energy_scale = self
            .energy_scale
            .max(e.kinetic + e.strain + e.gravity.abs());
    }

    /// One time step of `time_step` (module docs): sub-steps planned by the
    /// drive, halved while they fail, events applied at their ends; refused
    /// below `min_time_step` with the state as it was before the call.
    pub fn step(&mut self) -> Result<SpatialDeployStepInfo, SpatialDynamicsError> {
        self.save();
        let h_total = self.problem.time_step;
        let min_step = self.problem.min_time_step;
        let mut info = SpatialDeployStepInfo::default();
        let mut remaining = h_total;
        let mut sub = h_total;
        while remaining > 1e-12 * h_total {
            let h_try = sub.min(remaining);
            let plan = self.plan_substep(h_try);
            self.hub_end =
                self.hub
                    .advance(self.hub_state, self.time, plan.h, self.commands.hub_rate);
            if plan.h <= travel::NEGLIGIBLE_SUB_STEP * h_total {
                // At the end of travel already: the event, no integration.
                self.apply_event(plan.event, &mut info);
                if plan.event == TravelEvent::None {
                    break;
                }
                continue;
            }
            match self.sub_step(plan.h, plan.end_speed, &mut info.residual_history) {
                Ok((iterations, residual, balance, impulse)) => {
                    info.balance.add(&balance);
                    for k in 0..3 {
                        info.reaction.force[k] += impulse.force[k];
                        info.reaction.moment[k] += impulse.moment[k];
                    }
                    info.newton_iterations += iterations;
                    info.residual = residual;
                    info.sub_steps += 1;
                    remaining -= plan.h;
                    self.time += plan.h;
                    self.track_length_goal();
                    self.apply_event(plan.event, &mut info);
                    sub = (2.0 * sub).min(h_total);
                }
                Err(error) => {
                    info.cuts += 1;
                    sub = 0.5 * h_try;
                    if sub < min_step {
                        self.restore();
                        return Err(error);
                    }
                }
            }
        }
        for k in 0..3 {
            info.reaction.force[k] /= h_total;
            info.reaction.moment[k] /= h_total;
        }
        self.time = self.saved.time + h_total;
        self.steps += 1;
        self.cuts += u64::from(info.cuts);
        Ok(info)
    }
}

impl SpatialDeployment {
    /// Applies an end-of-travel event or a goal's arrival; the energy jump of the grid change
    /// at the fixed state goes into the grid terms.
    fn apply_event(&mut self, event: TravelEvent, info: &mut SpatialDeployStepInfo) {
        let d = &self.problem.deployment;
        let (min_length, max_length, at_full) = (d.min_length, d.max_length, d.at_full_length);
        match event {
            TravelEvent::None => return,
            TravelEvent::ReachTarget => {
                if let Some(target) = self.commands.reach_target() {
                    self.length = target;
                }
                info.reached_target = true;
            }
            TravelEvent::ReachMax => {
                self.length = max_length;
                if at_full == AtFullLength::Release {
                    // Free, with the material momentum it carries and (a
                    // clamped node) no spin.
                    self.released = true;
                    info.released = true;
                }
            }
            TravelEvent::ReachMin => self.length = min_length,
        }
        self.speed = 0.0;
        let before = self.energy;
        self.observe_state();
        let after = self.energy;
        let balance = &mut info.balance;
        balance.grid_kinetic += after.kinetic - before.kinetic;
        balance.grid_strain += after.strain - before.strain;
        balance.grid_gravity += after.gravity - before.gravity;
        balance.change += after.total() - before.total();
    }

    /// One audited sub-step of `h` ending at the applied speed `v2`: Newton
    /// iterations, last scaled residual, the balance and the clamp's
    /// impulse; on success the state is advanced, on failure it is
    /// untouched.
    fn sub_step(
        &mut self,
        h: f64,
        v2: f64,
        history: &mut [f64; RESIDUAL_HISTORY],
    ) -> Result<(u32, f64, EnergyBalance, SpatialGuideReaction), SpatialDynamicsError> {
        let (l1, v1) = (self.length, if self.released { 0.0 } else { self.speed });
        let v2 = if self.released { 0.0 } else { v2 };
        let l2 = l1 + 0.5 * h * (v1 + v2);
        let start_grid = self.grid();
        let mid = self.grid_at(0.5 * (l1 + l2), 0.5 * (v1 + v2));
        let end = self.grid_at(l2, v2);
        self.prepare(h, &mid, [start_grid.element_length(), end.element_length()]);
        *history = [0.0; RESIDUAL_HISTORY];
        let (iterations, residual) = match self.hub.free_inertia {
            Some(inertia) if !self.released => {
                self.solve_free_hub(h, [&start_grid, &mid, &end], inertia, history)?
            }
            _ => self.solve_rod(h, &start_grid, &mid, history, true)?,
        };
        self.end_state();
        let turning = self.clamped_root_rate(self.hub_end).is_some();
        if turning {
            self.pi2[0] = self.root_spin(self.hub_end, end.element_length());
        }
        let (end_energy, balance) = self.audit(h, &mid, &end)?;
        // The root's row at the converged iterate (module docs of
        // [`SpatialGuideReaction`]): `b_0`, and the element's moment on it
        // (the root's rotation rows hold only that while it is clamped),
        // plus the change of a turning root's own spin.
        let root_b = [self.b[0], self.b[1], self.b[2]];
        let root_p = [self.p[0], self.p[1], self.p[2]];
        let mut impulse = SpatialGuideReaction::default();
        if !self.released {
            impulse.moment = [3, 4, 5].map(|k| h * self.res[k]);
        }
        if turning {
            for k in 0..3 {
                impulse.moment[k] += self.pi2[0][k] - self.pi[0][k];
            }
        }
        // Commit.
        if !self.released {
            self.length = l2;
            self.speed = v2;
        }
        std::mem::swap(&mut self.r, &mut self.r2);
        std::mem::swap(&mut self.q, &mut self.q2);
        std::mem::swap(&mut self.p, &mut self.p2);
        std::mem::swap(&mut self.pi, &mut self.pi2);
        std::mem::swap(&mut self.kinematics, &mut self.kinematics2);
        self.z_prev.copy_from_slice(&self.z);
        self.prev_h = h;
        if !self.released {
            let root = self.kinematics.root_momentum(&self.r, &end, &self.density);
            self.p[..3].copy_from_slice(&root);
            impulse.force = [0, 1, 2].map(|k| root[k] - root_p[k] - h * root_b[k]);
            if !turning && (self.carries_transport(&end) || self.pi[0] != Vector3::zeros()) {
                // The material's spin at the clamped root, kinematic (R2):
                // its change is the clamp's too.
                let spin = self.root_transport_momentum(&self.q, &end);
                for k in 0..3 {
                    impulse.moment[k] += spin[k] - self.pi[0][k];
                }
                self.pi[0] = spin;
            }
        }
        if self.hub.moving && !self.released {
            let mid_angle = 0.5 * (self.hub_state.angle + self.hub_end.angle);
            impulse.force = in_guide_frame(impulse.force, mid_angle);
            impulse.moment = in_guide_frame(impulse.moment, mid_angle);
        }
        self.hub_state = self.hub_end;
        self.energy = end_energy;
        self.dissipated += balance.dissipation;
        let e = &end_energy;
        self.energy_scale = self
            .energy_scale
            .max(e.kinetic + e.strain + e.gravity.abs());
        Ok((iterations, residual, balance, impulse))
    }

    /// Newton on the sub-step with the hub's end state `hub_end` given.
    /// With `predict`, Newton starts from the last sub-step's increments
    /// scaled to this one (the planar core's extrapolation), or from the
    /// velocities of the start; otherwise from the increments it holds (a
    /// free hub's next angle, the root's prescribed again). Should the
    /// start lie outside the basin of the solution (an unresolved mode
    /// reverses within the step), once more from the start state itself.
    fn solve_rod(
        &mut self,
        h: f64,
        start_grid: &GridInstant,
        mid: &GridInstant,
        history: &mut [f64; RESIDUAL_HISTORY],
        predict: bool,
    ) -> Result<(u32, f64), SpatialDynamicsError> {
        if predict {
            self.predict(h, start_grid, true);
        } else if self.clamped_root_rate(self.hub_end).is_some() {
            self.prescribe_root();
        }
        match self.newton(h, mid, history) {
            Err(SpatialDynamicsError::NewtonFailure { iterations, .. }) => {
                self.predict(h, start_grid, false);
                let (more, residual) = self.newton(h, mid, history)?;
                Ok((iterations + more, residual))
            }
            done => done,
        }
    }

    /// A free hub's sub-step (module docs, "A free hub"): the end angle
    /// `psi_2` is the root of the hub's angular momentum balance `B(psi_2) =
    /// J (Omega_2 - Omega_1) + tau(psi_2)`, `Omega_2 = 2 (psi_2 - psi_1)/h -
    /// Omega_1`, each evaluation a solve of the rod with its root at `psi_2`
    /// (warm started), found by the secant method from the last sub-step's
    /// slope (or `2 J / h`); accepted below `newton_tolerance` of the
    /// angular momenta of the hub and the rod (or of the torque's terms),
    /// as the planar core's.
    fn solve_free_hub(
        &mut self,
        h: f64,
        [start_grid, mid, end]: [&GridInstant; 3],
        inertia: f64,
        history: &mut [f64; RESIDUAL_HISTORY],
    ) -> Result<(u32, f64), SpatialDynamicsError> {
        let start = self.hub_state;
        let tol = self.problem.newton_tolerance;
        let mut scale = inertia * start.rate.abs();
        for (i, pi) in self.pi.iter().enumerate() {
            let (r, p) = (&self.r[3 * i..3 * i + 3], &self.p[3 * i..3 * i + 3]);
            scale += (r[0] * p[1]).abs() + (r[1] * p[0]).abs() + pi[2].abs();
        }
        let tolerance = tol * scale.max(f64::MIN_POSITIVE);
        let mut secant = FreeHubSecant::start(start, h, inertia, self.hub_slope);
        let (mut iterations, mut residual) = (0, f64::NAN);
        for solve in 0..MAX_HUB_ITERATIONS {
            self.hub_end = Hub::free_end(start, h, secant.angle);
            let (inner, last) = self.solve_rod(h, start_grid, mid, history, solve == 0)?;
            iterations += inner;
            residual = last;
            let (torque, torque_scale) = self.hub_torque_impulse(h, end);
            let balance = inertia * (self.hub_end.rate - start.rate) + torque;
            if !balance.is_finite() {
                break;
            }
            let allowed = tolerance.max(tol * torque_scale);
            if let Some(slope) = secant.converged(balance, allowed) {
                self.hub_slope = slope;
                return Ok((iterations, residual));
            }
        }
        Err(SpatialDynamicsError::NewtonFailure {
            time: self.time,
            residual,
            iterations,
            sub_step: h,
            min_step: self.problem.min_time_step,
        })
    }

    /// The torque impulse about the hub axis of the clamp on the rod over
    /// the sub-step just solved, `M_z + r0_bar x F` (the clamp's moment and
    /// force impulses, each state's root momenta on its own grid, the lever
    /// arm `r0_bar` the midpoint of the root's positions), and the scale of
    /// its terms. Leaves the end state in `r2`, `q2` and observed in
    /// `kinematics2` on the `end` grid.
    fn hub_torque_impulse(&mut self, h: f64, end: &GridInstant) -> (f64, f64) {
        self.end_state();
        let spin = self.root_spin(self.hub_end, end.element_length())[2];
        let root_velocity = self.root_velocity(self.hub_end);
        self.kinematics2
            .observe(&self.r2, &self.p2, end, &self.density, 1, root_velocity);
        let root = self.kinematics2.root_momentum(&self.r2, end, &self.density);
        let force = [0, 1].map(|k| root[k] - self.p[k] - h * self.b[k]);
        let moment = h * self.res[5] + spin - self.pi[0][2];
        let (x, y) = (
            0.5 * (self.r[0] + self.r2[0]),
            0.5 * (self.r[1] + self.r2[1]),
        );
        let term = |k: usize| root[k].abs() + self.p[k].abs() + (h * self.b[k]).abs();
        (
            moment + x * force[1] - y * force[0],
            (h * self.res[5]).abs()
                + spin.abs()
                + self.pi[0][2].abs()
                + x.abs() * term(1)
                + y.abs() * term(0),
        )
    }

    /// The start state's element forces and energies and the damping on
    /// the midpoint grid `mid` (the material strain rate from the start
    /// and end element lengths `[l1, l2]`), the kinetic matrices and the
    /// nodal inertias.
    fn prepare(&mut self, h: f64, mid: &GridInstant, [l1, l2]: [f64; 2]) {
        let n = self.problem.elements;
        let lh = mid.element_length();
        let weight = lh * self.stress_damping_time(h) / h;
        for e in 0..n {
            let start = Self::element_of(&self.r, &self.q, e);
            let (force, _, strains) = force_energy_and_strains(&self.problem.section, &start, lh);
            self.start_force[e] = force;
            self.start_strains[e] = strains;
            self.kinetic[e] = mid.element_kinetic(e);
            if let Some(kv) = self.damping.get_mut(e) {
                *kv = KelvinVoigt::at_start(&self.problem.section, lh, &start, weight)
                    .on_moving_grid([lh / l1, lh / l2]);
            }
        }
        for i in 0..=n {
            let rot = self.q[i].matrix();
            let j = Matrix3::from_diagonal(&Vector3::from(self.body_inertia(i, lh)));
            self.spatial_inertia[i] = rot * j * rot.transpose();
        }
        self.prepare_transport(mid);
    }

    /// Newton's start `z`: `extrapolate`, the last sub-step's increments
    /// times `h / h_prev` (if there was one since the start, else `h (u,
    /// omega)` from the start grid's velocities); otherwise zero. A root
    /// clamped to a turning hub gets its prescribed increments
    /// ([`Self::prescribe_root`]), which Newton leaves as they are.
    fn predict(&mut self, h: f64, start_grid: &GridInstant, extrapolate: bool) {
        self.predict_free(h, start_grid, extrapolate);
        if self.clamped_root_rate(self.hub_end).is_some() {
            self.prescribe_root();
        }
    }

    /// [`Self::predict`] of the free nodes; the clamped root's increments
    /// zero.
    fn predict_free(&mut self, h: f64, start_grid: &GridInstant, extrapolate: bool) {
        let first = self.first_free();
        if !extrapolate {
            self.z.fill(0.0);
            return;
        }
        if self.prev_h > 0.0 {
            let ratio = h / self.prev_h;
            for (i, (z, prev)) in self.z.iter_mut().zip(&self.z_prev).enumerate() {
                *z = if i >= 6 * first { ratio * prev } else { 0.0 };
            }
            return;
        }
        let l1 = start_grid.element_length();
        for i in 0..self.q.len() {
            let free = if i >= first { h } else { 0.0 };
            let body = self.q[i].rotate_back(&self.pi[i].into());
            let j1 = self.body_inertia(i, l1);
            let omega = self.q[i].rotate(&[0, 1, 2].map(|k| body[k] / j1[k]));
            for (k, omega) in omega.iter().enumerate() {
                let u = if i >= first {
                    self.kinematics.velocity(3 * i + k, start_grid)
                } else {
                    0.0
                };
                self.z[6 * i + k] = free * u;
                self.z[6 * i + 3 + k] = free * omega;
            }
        }
    }

    /// Newton on (G1) and the rigid bodies; returns the solves and the last
    /// scaled residual.
    fn newton(
        &mut self,
        h: f64,
        mid: &GridInstant,
        history: &mut [f64; RESIDUAL_HISTORY],
    ) -> Result<(u32, f64), SpatialDynamicsError> {
        let tol = self.problem.newton_tolerance;
        let first = self.first_free();
        let length_scale = self
            .r
            .iter()
            .fold(self.problem.deployment.max_length, |a, x| a.max(x.abs()));
        let max_iterations = self.problem.max_newton_iterations;
        let mut increment = f64::INFINITY;
        let mut residual = f64::INFINITY;
        let mut previous_above_round_off = f64::INFINITY;
        for iteration in 0..=max_iterations {
            // Where one of the two tests below can pass, the residual
            // alone: the tangent is formed only if it fails (module docs,
            // "The converged check").
            let check = iteration > 0
                && (increment <= tol
                    || (increment <= 1e3 * tol && previous_above_round_off <= tol));
            #[cfg(test)]
            let check = self.check.count(check);
            residual = self.assemble_with(h, mid, !check);
            if let Some(slot) = history.get_mut(iteration as usize) {
                *slot = residual;
            }
            if !residual.is_finite() {
                break;
            }
            if iteration > 0 && residual <= tol && increment <= tol {
                return Ok((iteration, residual));
            }
            // Within round-off's reach, the residual over the round-off of
            // the discrete force (module docs, "The round-off floor of
            // Newton"): converged when it and the one that produced the
            // last increment are both within tolerance.
            let above_round_off = if iteration > 0 && increment <= 1e3 * tol {
                self.scaled_residual_above_round_off(h, mid.element_length())
            } else {
                f64::INFINITY
            };
            if above_round_off <= tol && previous_above_round_off <= tol {
                return Ok((iteration, above_round_off));
            }
            previous_above_round_off = above_round_off;
            if iteration == max_iterations {
                break;
            }
            if check {
                // The same residual again, bit for bit, with its tangent.
                #[cfg(test)]
                {
                    self.check.misses += 1;
                }
                self.assemble_with(h, mid, true);
            }
            for x in self.res.iter_mut() {
                *x = -*x;
            }
            let solved = if self.hfd.low_rank {
                let hfd = &mut self.hfd;
                self.jac
                    .solve_with_low_rank_update(first, &mut self.res, &mut hfd.u, &hfd.c)
            } else {
                self.jac.solve_in_place(first, &mut self.res)
            };
            if let Err(e) = solved {
                return Err(SpatialDynamicsError::SingularTangent {
                    time: self.time,
                    node: e.node,
                    sub_step: h,
                    min_step: self.problem.min_time_step,
                });
            }
            increment = 0.0;
            let mut sum = 0.0;
            for i in 6 * first..self.z.len() {
                let scale = if i % 6 < 3 { length_scale } else { 1.0 };
                increment = increment.max(self.res[i].abs() / scale);
                sum += self.res[i];
                self.z[i] += self.res[i];
            }
            if !sum.is_finite() {
                break;
            }
        }
        Err(SpatialDynamicsError::NewtonFailure {
            time: self.time,
            residual,
            iterations: max_iterations,
            sub_step: h,
            min_step: self.problem.min_time_step,
        })
    }

    fn element_unknowns(&self, e: usize) -> [f64; N] {
        std::array::from_fn(|k| self.z[6 * e + k])
    }

    /// Assembles the residual of (G1) and of the rigid bodies into `res`,
    /// its tangent into `jac`, `p2` and `pi2` of the iterate; returns the
    /// largest residual of the free nodes, translations and rotations each
    /// scaled by the largest of their terms.
    #[cfg(test)]
    fn assemble(&mut self, h: f64, mid: &GridInstant) -> f64 {
        self.assemble_with(h, mid, true)
    }

    /// [`Self::assemble`], with the tangent only if `tangent`: without it
    /// the residual, `p2`, `pi2` and the returned scaled residual are the
    /// same bit for bit (the element's force by
    /// [`discrete_force_residual`]), and `jac` (and the high-frequency
    /// dissipation's rank-6 part) hold nothing usable until the next
    /// assembly with the tangent.
    fn assemble_with(&mut self, h: f64, mid: &GridInstant, tangent: bool) -> f64 {
        let n = self.problem.elements;
        let mu = self.density[0];
        let lh = mid.element_length();
        let first = self.first_free();
        if tangent {
            self.jac.clear();
        }
        self.res.fill(0.0);
        self.a.fill(0.0);
        self.b.fill(0.0);
        let mut scale = [0.0f64; 2];
        let tip_mass = self.problem.tip.map_or(0.0, |t| t.mass);
        let chi = self.problem.high_frequency_dissipation;
        self.hfd.clear();
        for e in 0..n {
            let force = self.element_force(e, h, lh, tangent);
            let km = self.kinetic[e];
            for c in 0..3 {
                let q1 = [self.r[3 * e + c], self.r[3 * e + 3 + c]];
                let dq = [self.z[6 * e + c], self.z[6 * e + 6 + c]];
                let qbar = [q1[0] + 0.5 * dq[0], q1[1] + 0.5 * dq[1]];
                let qdot = [dq[0] / h, dq[1] / h];
                for side in 0..2 {
                    let node = e + side;
                    let (m1, m2, m3) = (&km.m1, &km.m2, &km.m3);
                    if chi > 0.0 {
                        self.hfd.add_products(3 * node + c, mu, [m1, m2], side, dq);
                    }
                    self.a[3 * node + c] += mu
                        * (m1[(side, 0)] * qdot[0]
                            + m1[(side, 1)] * qdot[1]
                            + m2[(side, 0)] * qbar[0]
                            + m2[(side, 1)] * qbar[1]);
                    self.b[3 * node + c] += mu
                        * (m2[(0, side)] * qdot[0]
                            + m2[(1, side)] * qdot[1]
                            + m3[(side, 0)] * qbar[0]
                            + m3[(side, 1)] * qbar[1])
                        - force[6 * side + c];
                    self.res[6 * node + 3 + c] += force[6 * side + 3 + c];
                    if node >= first {
                        scale[0] = scale[0].max(force[6 * side + c].abs());
                        scale[1] = scale[1].max(force[6 * side + 3 + c].abs());
                    }
                }
            }
        }
        for i in 0..=n {
            for (c, weight) in self.weight(i, lh).into_iter().enumerate() {
                let dof = 3 * i + c;
                if i == n {
                    self.a[dof] += tip_mass * self.z[6 * i + c] / h;
                }
                self.b[dof] += weight;
                self.res[6 * i + c] = 2.0 / h * (self.a[dof] - self.p[dof]) - self.b[dof];
                self.p2[dof] = self.p[dof] + h * self.b[dof];
                if i >= first {
                    let terms = [2.0 * self.a[dof] / h, 2.0 * self.p[dof] / h, weight];
                    for t in terms {
                        scale[0] = scale[0].max(t.abs());
                    }
                }
            }
        }
        if chi > 0.0 {
            self.add_velocity_term(h, first, tangent);
        }
        self.pi2[0] = self.pi[0];
        if self.transport.on {
            self.transport_end_frames();
        }
        for i in first..=n {
            let tau = [self.z[6 * i + 3], self.z[6 * i + 4], self.z[6 * i + 5]];
            let (mut spin2, mut jr) = self.rigid_body(i, &tau, h);
            if self.transport.on {
                self.add_transport_to_rigid_body(i, &tau, h, lh, (&mut spin2, &mut jr));
            }
            if tangent {
                self.jac.add_rotation_block(i, &jr);
            }
            for c in 0..3 {
                self.res[6 * i + 3 + c] += (spin2[c] - self.pi[i][c]) / h;
                scale[1] = scale[1]
                    .max(spin2[c].abs() / h)
                    .max(self.pi[i][c].abs() / h);
            }
            self.pi2[i] = spin2;
        }
        if self.transport.on {
            self.add_transport_moments((h, lh), tangent, &mut scale);
        }
        self.row_scale = scale;
        self.scaled_residual(scale, lh, h)
    }

    /// Element `e`'s discrete force at the iterate on the midpoint grid
    /// (element length `lh`); with `tangent`, its Jacobian with the
    /// kinetic part (and a tip body's mass) added into `jac`.
    fn element_force(&mut self, e: usize, h: f64, lh: f64, tangent: bool) -> SVector<f64, N> {
        let inc = self.element_unknowns(e);
        let start = Self::element_of(&self.r, &self.q, e);
        let (section, damping) = (&self.problem.section, self.damping.get(e));
        let (start_force, start_strains) = (&self.start_force[e], &self.start_strains[e]);
        if !tangent {
            return discrete_force_residual(
                section,
                lh,
                &start,
                start_force,
                start_strains,
                damping,
                &inc,
            );
        }
        let d = discrete_force_from_strains(
            section,
            lh,
            &start,
            start_force,
            start_strains,
            damping,
            &inc,
        );
        let mut k = self.element_tangent(e, &d.jacobian, h);
        let tip_mass = self.problem.tip.map_or(0.0, |t| t.mass);
        if e + 1 == self.problem.elements && tip_mass > 0.0 {
            for c in 0..3 {
                k[(6 + c, 6 + c)] += 2.0 * tip_mass / (h * h);
            }
        }
        let zero = Matrix3::zeros();
        self.jac.add_element(e, &k, [&zero, &zero]);
        d.force
    }

    /// The scaled residual of the last assembly with the translation rows'
    /// scale raised to the round-off of the discrete force's `beta` term
    /// (module docs, "The round-off floor of Newton"): at least `64 /
    /// tolerance` times `max_e delta_W_e / (l_h |dE_e|)`, so that a residual
    /// at that round-off is `tolerance / 64` of the scale, as for the
    /// other floors ([`NewtonScale`]).
    fn scaled_residual_above_round_off(&self, h: f64, lh: f64) -> f64 {
        let floor = 64.0 / self.problem.newton_tolerance * self.beta_round_off(lh);
        let scale = [self.row_scale[0].max(floor), self.row_scale[1]];
        self.scaled_residual(scale, lh, h)
    }

    /// The round-off [N] of the `beta` term of (D6) in the translation rows
    /// at the current iterate, the largest over the elements: `delta_W /
    /// (l_h |dE|)`, with `delta_W = eps |r| |S|` the rounding of `W_2 - W_1`
    /// (the strains are formed from the chord of positions of size `|r|`,
    /// rounded to `eps |r|`: `delta Gamma = eps |r| / l_h`, times the
    /// stress `S`, the largest of `C Gamma` and `D K / l_h` of both
    /// states, times `l_h`) and `|dE|` the step's strain change, the
    /// largest of `|dGamma|` and `l_h |dK|` (the non-rigid increment `P v`
    /// is `l_h |dE|` long). `|dE|` is taken at least `sqrt(eps)`: a nearly
    /// rigid increment does not lift the floor beyond `sqrt(eps)` of its
    /// stress times `|r| / l_h`.
    fn beta_round_off(&self, lh: f64) -> f64 {
        let section = &self.problem.section;
        let (c, d) = (section.force_stiffness(), section.moment_stiffness());
        let mut worst = 0.0f64;
        for e in 0..self.problem.elements {
            let start = Self::element_of(&self.r, &self.q, e);
            let end = end_state(&start, &self.element_unknowns(e));
            let (s1, s2) = (start.strains(lh), end.strains(lh));
            let (mut stress, mut change) = (0.0f64, 0.0f64);
            for i in 0..3 {
                stress = stress
                    .max((c[i] * s1.gamma[i]).abs())
                    .max((c[i] * s2.gamma[i]).abs())
                    .max((d[i] * s1.kappa[i]).abs() / lh)
                    .max((d[i] * s2.kappa[i]).abs() / lh);
                change = change
                    .max((s2.gamma[i] - s1.gamma[i]).abs())
                    .max(lh * (s2.kappa[i] - s1.kappa[i]).abs());
            }
            let size = start
                .ra
                .iter()
                .chain(&end.rb)
                .chain(&end.ra)
                .chain(&start.rb)
                .fold(lh, |a, x| a.max(x.abs()));
            let rounding = f64::EPSILON * size * stress;
            worst = worst.max(rounding / (lh * change.max(f64::EPSILON.sqrt())));
        }
        worst
    }

    /// The largest residual of the free rows over its scale (as the
    /// fixed-length step, [`NewtonScale`]).
    fn scaled_residual(&self, scale: [f64; 2], l: f64, h: f64) -> f64 {
        let newton = NewtonScale {
            section: &self.problem.section,
            element_length: l,
            elements: self.problem.elements as f64,
            tolerance: self.problem.newton_tolerance,
            damping_time: self.stress_damping_time(h),
            h,
        };
        newton.scaled_residual(&self.res, self.first_free(), scale)
    }

    /// The converged end state's positions and rotations into `r2`, `q2`
    /// (`p2`, `pi2` are the last assembly's).
    fn end_state(&mut self) {
        for i in 0..self.q.len() {
            let free = self.moves(i);
            for k in 0..3 {
                let dx = if free { self.z[6 * i + k] } else { 0.0 };
                self.r2[3 * i + k] = self.r[3 * i + k] + dx;
            }
            self.q2[i] = if free {
                let tau = [self.z[6 * i + 3], self.z[6 * i + 4], self.z[6 * i + 5]];
                (Quat::cayley(&tau) * self.q[i]).normalized()
            } else {
                self.q[i]
            };
        }
    }

    /// The energy balance of the converged sub-step (module docs) and the
    /// end state's energies; observes the end state's velocities in
    /// `kinematics2`. Refused if the residual is beyond
    /// `energy_tolerance` of the energy scale.
    fn audit(
        &mut self,
        h: f64,
        mid: &GridInstant,
        end: &GridInstant,
    ) -> Result<(SpatialEnergies, EnergyBalance), SpatialDynamicsError> {
        let (lh, l2) = (mid.element_length(), end.element_length());
        let first = self.first_free();
        let root_velocity = self.root_velocity(self.hub_end);
        self.kinematics2
            .observe(&self.r2, &self.p2, end, &self.density, first, root_velocity);
        let rates = (
            self.clamped_root_rate(self.hub_state),
            self.clamped_root_rate(self.hub_end),
        );
        let (k1h, k2h, k2) = (
            self.kinematics.energy(mid),
            self.kinematics2.energy(mid),
            self.kinematics2.energy(end),
        );
        let mut rot = (
            self.rotational_energy(&self.q, &self.pi, lh, rates.0),
            self.rotational_energy(&self.q2, &self.pi2, lh, rates.1),
            self.rotational_energy(&self.q2, &self.pi2, l2, rates.1),
        );
        self.add_root_transport_energies(&mut rot, mid, end);
        let strain = (
            self.strain_energy(&self.r, &self.q, lh),
            self.strain_energy(&self.r2, &self.q2, lh),
            self.strain_energy(&self.r2, &self.q2, l2),
        );
        let gravity = (
            self.gravitational_energy(&self.r, lh),
            self.gravitational_energy(&self.r2, lh),
            self.gravitational_energy(&self.r2, l2),
        );
        let (mut damping_work, mut dissipation) = (0.0, 0.0);
        // (`dissipation`: what all of the Kelvin-Voigt stress dissipates.)
        for (e, kv) in self.damping.iter().enumerate() {
            let start = Self::element_of(&self.r, &self.q, e);
            let (work, d) = kv.work_and_dissipation(&start, &self.element_unknowns(e), lh);
            damping_work += work;
            dissipation += d;
        }
        // The high-frequency dissipation's share (module docs): its stress
        // term's part of the Kelvin-Voigt dissipation (linear in the damping
        // time) and its velocity term's sum of squares.
        let chi = self.problem.high_frequency_dissipation;
        let (physical, numerical_dissipation) = self.split_dissipation(h, mid, dissipation);
        let start = self.energy;
        let end_energy = SpatialEnergies {
            kinetic: k2.kinetic + rot.2,
            strain: strain.2,
            gravity: gravity.2,
        };
        let mut balance = EnergyBalance {
            change: end_energy.total() - start.total(),
            gravity_work: -(gravity.1 - gravity.0),
            grid_kinetic: (end_energy.kinetic - (k2h.kinetic + rot.1))
                + ((k1h.kinetic + rot.0) - start.kinetic)
                + (k2h.transport - k1h.transport),
            grid_strain: (strain.2 - strain.1) + (strain.0 - start.strain)
                - (damping_work - dissipation),
            grid_gravity: (gravity.2 - gravity.1) + (gravity.0 - start.gravity),
            dissipation: physical,
            hub_work: if rates.1.is_some() {
                self.hub_work(h, mid)
            } else {
                0.0
            },
            numerical_dissipation,
            ..EnergyBalance::default()
        };
        self.book_transport_flux(&mut balance, lh);
        balance.residual =
            balance.change - balance.grid_kinetic - balance.grid_strain - balance.grid_gravity
                + balance.dissipation
                - balance.hub_work;
        if chi > 0.0 {
            balance.residual += balance.numerical_dissipation;
        }
        let magnitude = end_energy.kinetic + end_energy.strain + end_energy.gravity.abs();
        let grid = balance.grid_kinetic.abs() + balance.grid_strain.abs() + balance.hub_work.abs();
        let scale = self
            .energy_scale
            .max(magnitude)
            .max(grid + balance.grid_gravity.abs());
        let allowed = self.problem.energy_tolerance * scale;
        if balance.residual.is_nan() || balance.residual.abs() > allowed {
            return Err(SpatialDynamicsError::EnergyBalance {
                time: self.time,
                residual: balance.residual,
                allowed,
                sub_step: h,
                min_step: self.problem.min_time_step,
            });
        }
        Ok((end_energy, balance))
    }

    /// The work of the turning hub on the rod over a sub-step (module
    /// docs, (H3)): the planar core's for the translations (the clamp's
    /// impulse `J` on the root's step velocity, less `kappa rhoA l_h eps .
    /// (u0_2 - u0_1)`, on the midpoint grid), and for the root's rigid body
    /// the clamp's moment impulse `M` on its step rotation `tau_0 / h`, less
    /// `J_0,z (Omega_2 - Omega_1) (tau_0,z / h - (Omega_1 + Omega_2)/2)`,
    /// both at the midpoint inertia. `kinematics`, `kinematics2` hold the
    /// start and end states; `res` the converged residual (the root's
    /// rotation rows: the element's moment `g_0` on it).
    fn hub_work(&self, h: f64, mid: &GridInstant) -> f64 {
        let lh = mid.element_length();
        let (p_start, p_end) = (
            self.kinematics.root_momentum(&self.r, mid, &self.density),
            self.kinematics2.root_momentum(&self.r2, mid, &self.density),
        );
        let u1 = self.root_velocity(self.hub_state).unwrap_or([0.0; 3]);
        let u2 = self.root_velocity(self.hub_end).unwrap_or([0.0; 3]);
        let translations: f64 = (0..3)
            .map(|k| {
                let impulse = (p_end[k] - p_start[k]) - h * self.b[k];
                let kappa = self.kinematics.root_schur(k, mid);
                let step_velocity = (self.r2[k] - self.r[k]) / h;
                let eps = step_velocity - 0.5 * (u1[k] + u2[k]);
                impulse * step_velocity - kappa * self.density[k] * lh * eps * (u2[k] - u1[k])
            })
            .sum();
        let jz = self.body_inertia(0, lh)[2];
        let (w1, w2) = (self.hub_state.rate, self.hub_end.rate);
        let spin = jz * (w2 - w1);
        let rotation: f64 = (0..3)
            .map(|k| {
                let moment = h * self.res[3 + k] + if k == 2 { spin } else { 0.0 };
                moment * self.z[3 + k] / h
            })
            .sum::<f64>()
            - spin * (self.z[5] / h - 0.5 * (w1 + w2));
        translations + rotation
    }

    fn save(&mut self) {
        let s = &mut self.saved;
        s.r.copy_from_slice(&self.r);
        s.q.copy_from_slice(&self.q);
        s.p.copy_from_slice(&self.p);
        s.pi.copy_from_slice(&self.pi);
        s.length = self.length;
        s.speed = self.speed;
        s.commands = self.commands;
        s.released = self.released;
        s.energy = self.energy;
        s.energy_scale = self.energy_scale;
        s.dissipated = self.dissipated;
        s.time = self.time;
        s.hub_state = self.hub_state;
    }

    /// Puts back what [`Self::save`] kept and observes it again.
    fn restore(&mut self) {
        let s = &self.saved;
        self.r.copy_from_slice(&s.r);
        self.q.copy_from_slice(&s.q);
        self.p.copy_from_slice(&s.p);
        self.pi.copy_from_slice(&s.pi);
        self.length = s.length;
        self.speed = s.speed;
        self.commands = s.commands;
        self.released = s.released;
        self.dissipated = s.dissipated;
        self.time = s.time;
        self.hub_state = s.hub_state;
        self.prev_h = 0.0;
        let (energy, scale) = (s.energy, s.energy_scale);
        self.observe_state();
        self.energy = energy;
        self.energy_scale = scale;
    }
}

/// The run's characteristic energy, the least energy scale of the audit
/// (as the planar core's): `rhoA L (|g| L + V_max^2) + EI / L`, the
/// stiffest bending, plus the tip body's `m (|g| L + V_max^2)`, plus, on a
/// turning hub, the kinetic energy of the rod and the tip body turning
/// rigidly at the hub's design rate.
fn characteristic_energy(problem: &SpatialDeploymentProblem, hub: &Hub, start: HubState) -> f64 {
    let d = &problem.deployment;
    let g = problem.gravity.iter().map(|g| g * g).sum::<f64>().sqrt();
    let s = &problem.section;
    let stiffest = s.torsion.max(s.bending_y).max(s.bending_z);
    let (length_max, v_max) = (d.max_length, d.max_speed);
    let mut energy = problem.mass_per_length * length_max * (g * length_max + v_max * v_max)
        + stiffest / length_max;
    if let Some(t) = &problem.tip {
        energy += t.mass * (g * length_max + v_max * v_max);
    }
    if hub.moving {
        let (reach, rate) = (hub.radius + length_max, hub.design_rate(start));
        energy += problem.mass_per_length * length_max * (reach * rate).powi(2);
        if let Some(t) = &problem.tip {
            energy += t.mass * (reach * rate).powi(2) + t.inertia[2] * rate * rate;
        }
    }
    energy
}

/// The inertial vector `v` in the guide's axes at the hub angle `psi`
/// (`R_z(psi)^T v`).
fn in_guide_frame(v: [f64; 3], psi: f64) -> [f64; 3] {
    let (sin, cos) = psi.sin_cos();
    [cos * v[0] + sin * v[1], -sin * v[0] + cos * v[1], v[2]]
}

/// Adds the kinetic part of the tangent of (G1), `rhoA (2/h (M1/h + M2/2)
/// - M2^T/h - M3/2)` per component, to an element's 12x12 tangent.
fn add_kinetic_tangent(k: &mut SMatrix<f64, N, N>, km: &KineticMatrices, mu: f64, h: f64) {
    for i in 0..2 {
        for j in 0..2 {
            let c = mu
                * (2.0 / h * (km.m1[(i, j)] / h + 0.5 * km.m2[(i, j)])
                    - km.m2[(j, i)] / h
                    - 0.5 * km.m3[(i, j)]);
            for comp in 0..3 {
                k[(6 * i + comp, 6 * j + comp)] += c;
            }
        }
    }
}

fn validate(p: &SpatialDeploymentProblem) -> Result<(), SpatialDynamicsError> {
    let invalid = |what: &'static str, value: String, accepted: &'static str| {
        Err(SpatialDynamicsError::Invalid {
            what,
            value,
            accepted,
        })
    };
    let s = &p.section;
    let d = &p.deployment;
    let positive = [
        ("section.axial", s.axial),
        ("section.shear_y", s.shear_y),
        ("section.shear_z", s.shear_z),
        ("section.torsion", s.torsion),
        ("section.bending_y", s.bending_y),
        ("section.bending_z", s.bending_z),
        ("mass_per_length", p.mass_per_length),
        (
            "rotary_inertia_per_length[0]",
            p.rotary_inertia_per_length[0],
        ),
        (
            "rotary_inertia_per_length[1]",
            p.rotary_inertia_per_length[1],
        ),
        (
            "rotary_inertia_per_length[2]",
            p.rotary_inertia_per_length[2],
        ),
        ("deployment.min_length", d.min_length),
        ("deployment.max_speed", d.max_speed),
        ("deployment.max_acceleration", d.max_acceleration),
        ("time_step", p.time_step),
        ("min_time_step", p.min_time_step),
        ("newton_tolerance", p.newton_tolerance),
        ("energy_tolerance", p.energy_tolerance),
    ];
    for (what, v) in positive {
        if !(v.is_finite() && v > 0.0) {
            return invalid(what, format!("{v:?}"), "a finite number > 0");
        }
    }
    if !(d.min_length <= d.initial_length && d.initial_length <= d.max_length) {
        return invalid(
            "deployment.initial_length",
            format!("{:?}", d.initial_length),
            "within [deployment.min_length, deployment.max_length]",
        );
    }
    if !d.speed.is_finite() {
        return invalid(
            "deployment.speed",
            format!("{:?}", d.speed),
            "a finite number",
        );
    }
    if !(p.damping_time.is_finite() && p.damping_time >= 0.0) {
        return invalid(
            "damping_time",
            format!("{:?}", p.damping_time),
            "a finite number >= 0 [s]",
        );
    }
    dissipation::validate(p)?;
    if p.elements == 0 || p.max_newton_iterations == 0 {
        return invalid(
            "elements, max_newton_iterations",
            format!("{}, {}", p.elements, p.max_newton_iterations),
            "at least 1 each",
        );
    }
    if !p.gravity.iter().all(|g| g.is_finite()) {
        return invalid(
            "gravity",
            format!("{:?}", p.gravity),
            "three finite numbers [m/s^2]",
        );
    }
    // The hub's radius, rate limits and mode: the planar model's rules and
    // messages.
    p.base.validate()?;
    if let Some(t) = &p.tip {
        let all = std::iter::once(t.mass).chain(t.inertia);
        if !all.into_iter().all(|x| x.is_finite() && x >= 0.0) {
            return invalid(
                "tip",
                format!("mass {:?}, inertia {:?}", t.mass, t.inertia),
                "finite numbers >= 0 [kg], [kg m^2]",
            );
        }
    }
    Ok(())
}
