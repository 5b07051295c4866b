//! The space-time finite-element integrator of Hamilton's law (paper Sec. IV),
//! with an energy-momentum internal force and an energy audit of every step.
//!
//! # Discrete equations
//!
//! Nodal values `q = (x_I, y_I, theta_I)` are inertial positions and section
//! angles at the moving grid nodes (see [`super::grid`]). Over a step
//! `[t1, t2]`, `h = t2 - t1`, they are interpolated bilinearly in space and
//! time (Eq. 28), so `q_dot = (q2 - q1) / h` along the grid and the midpoint
//! configuration is `q_bar = (q1 + q2) / 2`. Hamilton's law (Eq. 14) with the
//! kinetic energy `T = 1/2 q_dot^T M1 q_dot + q_dot^T M2 q + 1/2 q^T M3 q`
//! (Eqs. 23, 29, 31), the boundary terms with discrete momenta (Eqs. 33-35)
//! and one-point (midpoint) integration in time of the external force and
//! the `M3` term (Eqs. 36, 41) gives, with
//!
//! ```text
//!   a = M1 q_dot + M2 q_bar                          (momentum of the step)
//!   b = M2^T q_dot + M3 q_bar - f(q1, q2) + F_G      (force of the step)
//! ```
//!
//! the pair
//!
//! ```text
//!   r(q2) = p1 - a + h/2 b = 0      (Eq. 43: solved for q2 by Newton)
//!   p2    = a + h/2 b = p1 + h b    (Eq. 44: explicit momentum update)
//! ```
//!
//! **What replaced the paper's internal force.** Eqs. (36) and (41)
//! evaluate the internal force at the midpoint, `S_u(q_bar)`: the implicit
//! midpoint rule, which for a geometrically nonlinear beam neither conserves
//! nor bounds the energy (measured: a held or retracted boom gained up to
//! 1e11 J and every step still "converged"; Simo & Tarnow 1992). The step
//! uses instead the discrete gradient `f(q1, q2)` of [`super::element`],
//! whose work over the step is exactly the change of strain energy (plus the
//! Kelvin-Voigt dissipation, if `beam.damping_time > 0`). With the length
//! held the scheme then conserves `T + W + G` exactly (to Newton
//! tolerance): the energy is bounded at any step size, for any amplitude,
//! and the stiff axial and shear modes that no practical step resolves can
//! no longer pump it up. It stays second order and implicit; Newton uses
//! the consistent tangent of the new force,
//! `E = dr/dq2 = A12 - h/2 df/dq2` (Eq. 46 with `h/4 K_S` replaced), and
//! stops when both the scaled residual and the scaled increment are below
//! `solver.newton_tolerance` (Eq. 47).
//!
//! Written out, the coefficient matrices are
//! `A11 = M1/h - (M2 + M2^T)/2 + h/4 M3`, `A12 = -M1/h - M2/2 + M2^T/2 + h/4 M3`,
//! `A21 = -M1/h + M2/2 - M2^T/2 + h/4 M3`, `A22 = M1/h + (M2 + M2^T)/2 + h/4 M3`:
//! the structure of Eqs. (30a)-(30d). Our `M2` is defined by
//! `int N^T rhoA c N' dX` and the factors 1/2 on it are what exact time
//! integration of the bilinear interpolation gives; the paper's printed
//! `M2 + M2^T` corresponds to a differently normalised `M2`.
//!
//! All matrices, the element length of the internal force and the gravity
//! loads are evaluated at the midpoint of the grid motion,
//! `L_h = (L1 + L2) / 2`, `V_h = (V1 + V2) / 2`, and the length advances by
//! the trapezoidal rule `L2 = L1 + h (V1 + V2) / 2`; with this pairing a
//! straight beam deploying without load is an exact discrete solution at any
//! speed history (`tests/straight_deployment.rs`). The assembly and the
//! one-pass solve are in [`assembly`], the drive in [`travel`], the energies
//! and velocities in [`observe`].
//!
//! # The reaction at the guide exit
//!
//! The clamped root's row of Eq. (43) is not solved (its `q` is prescribed);
//! its residual is the clamp's impulse. With the root momentum taken at the
//! end of every step as the projection of the material velocity,
//! `p_root = [M1 u + M2 q]_root` (Eq. 34), the guide's average force and
//! moment over the step are `R = (p_root(t2) - p_root(t1))/h - b_root`.
//! Since the nodal forces of every element sum to zero and the columns of
//! `M2^T`, `M3` sum to zero, the total momentum then changes by exactly
//! `P2 - P1 = h (M_h g + R)` (`M_h = rhoA L_h`) up to the Newton residual
//! (`tests/guide_reaction.rs`). `R` includes the momentum flux of the
//! material pushed through the exit (`rhoA V^2` along the guide).
//!
//! # A turning hub (`base.mode = "prescribed"` or `"free"`)
//!
//! The paper's guide is fixed; [`hub`] mounts it on the rim of a hub of
//! radius `r` turning about the z axis. The unknowns stay inertial, so the
//! beam's equations do not change at all: the clamped root node simply sits
//! where the hub puts it, `q_0 = phi(psi) = (r cos psi, r sin psi, psi)`, at
//! both ends of every step, and the material leaves the guide with the
//! guide's velocity `u_0 = phi'(psi) Omega` plus `V q'(0)` (the transport
//! velocity of [`super::grid`] at the root). Centrifugal stiffening, the
//! in-plane centrifugal softening, the Coriolis and Euler forces all come out
//! of the inertial kinetic energy; `tests/rotating_base.rs` checks them
//! against the rotating-frame equations solved independently.
//!
//! What changes is the energy balance: the clamp now moves, and does work.
//! Repeating the frozen-grid argument of [`observe`] with the root's rows
//! kept (its grid velocity `u_0` prescribed, the free nodes' solved from
//! `M1 u = p - M2 q`), the Jacobi integral of the step changes by
//!
//! ```text
//!   dH = -D + J . (q0_2 - q0_1)/h - kappa rho l_h eps . (u0_2 - u0_1),
//!   eps = (q0_2 - q0_1)/h - (u0_1 + u0_2)/2,
//! ```
//!
//! with `J` the clamp's impulse of the step (the reaction below, times `h`)
//! and `kappa rho l_h` the Schur complement of `M1` at the root (the inertia
//! the root's consistent mass drives; `kappa = 1/3 + d_1/6` with `d` the
//! response of the free grid velocities to a unit root velocity, see
//! [`observe::Kinematics`]). The first term is the work of the clamp's force
//! and moment on the root's step velocity; the second corrects for the step
//! velocity of the root (a chord of the hub's circle) differing from the mean
//! of its end velocities: zero at `r = 0` with the trapezoidal hub angle,
//! `O(h^2)` otherwise. Both are reported together as
//! [`EnergyBalance::hub_work`], so that a step's residual still measures
//! only what the solve failed to conserve, and the step control refuses a
//! dishonest step on a turning hub exactly as on a fixed one. The reaction is
//! reported in the guide frame at the sub-step's mid angle.
//!
//! A free hub (`"free"`) of inertia `J` is driven only by the beam: its
//! angular momentum changes by minus the clamp's torque impulse about the
//! axis, `J (Omega_2 - Omega_1) = -tau`, `tau = J_theta + q0_bar x J_xy`
//! with the midpoint `q0_bar` of the root's positions, and its angle
//! follows the trapezoidal rule `psi_2 = psi_1 + h (Omega_1 + Omega_2)/2`.
//! The end angle `psi_2` is thus one more unknown of the step, coupled to
//! the beam only through the root; it is found by the secant method on
//! that scalar balance, each evaluation one beam sub-step solved (warm
//! started) with the root at `phi(psi_2)`, so the cost stays linear in the
//! element count. With the lever arm at the midpoint, the hub's and the
//! beam's angular momenta change by opposite amounts up to the beam's own
//! second-order defect (see [`super::element`]); the material is brought
//! from the hub axis, where the stowed boom is taken to sit with no
//! angular momentum, to the guide's velocity by the clamp, so that the
//! total of hub and deployed beam is what is conserved, during deployment
//! too (`tests/rotating_base.rs`).
//!
//! # Deviations from the paper, each argued by a test
//!
//! * Transport velocity `c(X) = V (1 - X/L)` along the material coordinate
//!   instead of `V^a = T_1j V_j` (Eqs. 25-26): see [`super::grid`] and the
//!   deploying-cantilever test against an independent Galerkin solution.
//! * No extrapolation (Eq. 39): the internal force is computed in total form
//!   from the two states of the step at the step's element length
//!   ([`super::element`]); the unknowns are defined on the moving grid by
//!   construction, so there is nothing to map. For an elastic material the
//!   paper's incremental update agrees with the total form to first order in
//!   the strain increment; the total form is the geometrically exact one, and
//!   the static tests against shooting solutions decide.
//! * Variable speed (notes, Sec. 4): exact through the time-dependent `c`
//!   in the inertial kinetic energy; checked against the Galerkin solution
//!   of the full linear equation with a sinusoidal speed.
//! * The internal force of Eqs. (36), (41): the discrete gradient above.
//!
//! # High-frequency dissipation (`solver.high_frequency_dissipation`)
//!
//! The conserving scheme keeps every mode's energy, including the modes no
//! practical step resolves: the undamped default boom on its 0.1 m stub has
//! an axial mode at `omega h = 87` at `h = 1 ms`, which the moving grid
//! pumps (600 s of random speed commands left 53.9 J on the stub and the
//! tip at 1.0051 L in the run of `tests/high_frequency_dissipation.rs`,
//! 20-27 J and 0.2-0.4 % in issue 21's) and which, once excited, costs
//! Newton 23 iterations a step and cuts 7 % of the steps (held on the stub
//! from that state). `chi = solver.high_frequency_dissipation` in [0, 1]
//! adds a dissipation after Armero & Romero (CMAME 190, 2001, Parts I and
//! II): introduced through the algorithmic stress and the velocity
//! relation of the step, exactly zero at `chi = 0`, a sum of squares for
//! any nonlinear state. With `theta = (1 + chi)/2`:
//!
//! ```text
//!   stresses:  sigma = C (Gamma_1 + Gamma_2)/2 + chi/2 C (Gamma_2 - Gamma_1)   (likewise M)
//!   velocity:  a = p_bar + chi/2 dw,    dw = dp - M2 dq,   dp = p2 - p1 = h b
//!   i.e.       r(q2) = p1 - a + theta h b - chi/2 M2 dq = 0,    p2 = p1 + h b
//! ```
//!
//! The stress term is a Kelvin-Voigt stress of damping time `chi h / 2`
//! (added to `beam.damping_time` in [`StressWeights`], so it follows the
//! grid as the physical one does); the velocity term makes the step
//! velocity `u_step = (q2 - q1)/h` differ from the mean of the end
//! velocities by `chi/2 M1^-1 dw`. Repeating the argument of [`observe`]
//! with `u_bar = u_step - chi/2 M1^-1 dw`, the Jacobi integral of the step
//! changes by
//!
//! ```text
//!   dH = -D - D_chi,   D_chi = sum_e l_h chi/(2h) (dGamma^T C dGamma + EI dkappa^2)
//!                              + chi/2 du^T M1 du  >= 0,
//! ```
//!
//! `du` the change of the grid velocities between the two states, both on
//! the midpoint grid (`du = M1^-1 dw` there; zero at a clamped root; in
//! free flight projected off the rigid rotation, (P3) below, on a free hub
//! off the rotation about the hub axis, (P6)). The
//! audit computes `D_chi` from the two states and books it as
//! [`EnergyBalance::numerical_dissipation`], so the residual still
//! measures only what the solve failed to satisfy and the step control
//! refuses a dishonest step as before (the stress term's work on the
//! grid's stretch goes to `grid_strain`, as the physical damping's does).
//! The internal forces keep the form `B_bar^T sigma` and the velocity term
//! changes no momentum (`p2 = p1 + h b` as before): the total linear
//! momentum changes exactly by the weight and the clamp's impulse. The
//! tangent is `E = A12 - theta h df/dq2` with the kinetic part `-M1/h -
//! theta M2 + theta M2^T + theta h/2 M3`; at `chi = 0` every expression
//! reduces to the conserving scheme's numbers, bit for bit (the golden
//! recordings replay unchanged).
//!
//! **Spectral analysis.** For the linear oscillator `x'' + omega^2 x = 0`
//! (one mode; no transport) the two relations are the theta method on
//! `x' = v, v' = -omega^2 x`, i.e. on `z' = -i omega z`, `z = x + i v /
//! omega`, so every step multiplies `z` by
//!
//! ```text
//!   lambda = (1 - i (1 - theta) W) / (1 + i theta W),   W = omega h,
//!   |lambda|^2 = (1 + (1 - theta)^2 W^2) / (1 + theta^2 W^2)      (the energy ratio per step)
//! ```
//!
//! the spectral radius `rho = |lambda|`, decreasing in `W` from 1 to
//! `rho_inf = (1 - theta)/theta = (1 - chi)/(1 + chi)` (0 at `chi = 1`:
//! backward Euler's annihilation). For small `W`, `|lambda|^2 = 1 - chi
//! W^2 + O(W^4)`: a resolved mode is damped at the ratio `zeta = chi omega
//! h / 2`; its phase per step, `W - ((1 - theta)^3 + theta^3) W^3 / 3 +
//! ...`, keeps the conserving scheme's order (`W^3 / 12` there).
//! At `h = 1 ms`:
//!
//! | chi | rho at the stub's axial mode (W = 87) | rho_inf | zeta of the first bending mode at full length (4.55 rad/s) |
//! |---|---|---|---|
//! | 0.05 | 0.905 | 0.905 | 0.011 % |
//! | 0.2 | 0.667 | 0.667 | 0.046 % |
//! | 1 | 0.0115 | 0 | 0.23 % |
//!
//! (the strip's material damping is 0.5 %). `chi = 0.2` takes the held
//! stub's Newton iterations from 23 to 1.3 a step and its cuts from 7 % to
//! 0.05 %, and keeps the tip of the random-command soak within 1.00000 L
//! (`tests/high_frequency_dissipation.rs`, which checks the energy ratio
//! per step of a single axial mode against `|lambda|^2` above).
//!
//! **Why this first-order variant.** The paper's text was not at hand; the
//! scheme above follows its principle and its analysis is given in full
//! here. It is of first order for `chi > 0` (EDMC-1's order; EDMC-2 is of
//! second). It was chosen because its dissipation is a sum of squares of
//! quantities the step already has, exact for any nonlinear state, so the
//! audit closes at round-off; it needs no history (no stress or velocity
//! of the step before, which restarts, replay, events and cut sub-steps
//! would have to carry), so the assembly stays one pass and the conserving
//! path unchanged; one parameter sets `rho_inf` in closed form. A
//! second-order variant must make the dissipative terms vanish faster on
//! resolved motion, which takes such a history or a second stage; it is
//! left for later. Its price, stated above, is the damping of resolved
//! modes at `chi omega h / 2`.
//!
//! **Angular momentum: the projection in free flight.** With `p_bar =
//! a - chi/2 dw` the step changes the angular momentum `L = sum_i q_i x
//! p_i + p_theta_i` by
//!
//! ```text
//!   dL = sum_i (q_bar_i x dp_i + dp_theta_i) + sum_i dq_i x p_bar_i
//!      = h (torque of the loads) + (1/h) sum_ij M1_ij dq_i x dq_j - chi/2 sum_i dq_i x dw_i
//! ```
//!
//! (free flight: `a = M1 dq / h`, no transport). The first sum is the
//! conserving scheme's exact torque balance (the internal forces exert
//! none); the second is zero (`M1` symmetric, the cross product
//! antisymmetric); the rotations' rows enter only through `dp_theta = h
//! b_theta`, the same with or without the velocity term, so the theta
//! field's `dw` stays as it is. What is left, `-chi/2 sum_i dq_i x dw_i =
//! -chi/2 y . dw` with the rotation field of the increments `y_i = J dq_i
//! = (-dq_y, dq_x)`, is a defect of first order in the step (free flight of
//! `paper-ex1-nu100`, angular momentum about the origin against gravity's
//! angular impulse, 2 s: 2.2e-2 of it at `chi = 0.5`, `h = 1e-4`; the
//! conserving scheme 2e-8). Projecting the rotation alone off leaves a
//! second defect: `sum_i w_i` is not zero, so the centre of mass does not
//! move with the mean momentum and the angular momentum about it, `L_c =
//! L - c x P`, drifts by `chi/2 dc x sum_i w_i` a step (measured: 4.8e-4
//! of it in 2 s at `chi = 0.5`, `h = 1e-4`). After release the
//! translations' velocity term is therefore projected off the three rigid
//! motions of the plane in the `M1^-1` metric, the rotation about the
//! centre of mass's step and the two translations:
//!
//! ```text
//!   (P1)  w = dw - beta M1 y' - m t   (translations),   w_theta = dw_theta
//!         y'_i = J dq'_i,   dq'_i = dq_i - dc,   dc = sum_i m_i dq_i / M,   (m t)_i = m_i t
//!   (P2)  beta = (y' . dw) / g',   g' = y'^T M1 y' = dq'^T M1 dq',   t = W / M,   W = sum_i dw_i
//!         (so y' . w = 0 and sum_i w_i = 0)
//!         r(q2) = p1 - a + h/2 b + chi/2 w = 0,   p2 = p1 + h b
//! ```
//!
//! (`m_i = sum_j (M1)_ij` the lumped masses, the tip body's mass on the
//! tip, `M` their sum; `sum_i m_i q_i` is `int rhoA r ds` for positions
//! linear in each element, so `dc` is the step of the centre of mass. `M1 y'
//! = J M1 dq'`: the mass acts alike on both translations. The two families
//! are `M1`-orthogonal, `sum_i m_i J dq'_i = J (M dc - M dc) = 0`, so
//! `beta` and `t` are found apart.) `y' . dw = y . dw - (J dc) . W`, from
//! the residual pass's `y . dw` and `W`. Then `sum_i dq_i x w_i = sum_i
//! dq'_i x w_i + dc x sum_i w_i = 0`: `dL` is the loads' torque exactly (the
//! same test measures 1.1e-7 over 20,000 steps at `chi = 0.5`, the
//! conserving scheme's round-off, 5e-8 for both at a Newton tolerance of
//! 1e-14); and summing the translations' relation over the nodes (free
//! flight: `a = M1 dq / h`, `sum_i (M1 dq)_i = M dc`),
//!
//! ```text
//!   M dc / h = (P_1 + P_2) / 2,
//! ```
//!
//! the trapezoidal rule on `c' = P / M`: under gravity
//! `c(t) = c_0 + v_0 t + g t^2/2` exactly (the internal forces sum to
//! zero, `P_2 = P_1 + h M g`), and `L_c` changes by `dL - dc x P_bar -
//! c_bar x dP = 0`. The linear momentum is unchanged (`p2 = p1 + h b`). `g' > 0` unless the increments
//! are all equal (a pure translation: no rotation to project off, `beta =
//! 0`, the translations' part stays): the one rotation of the plane never
//! makes it singular otherwise, so the spatial model's regularization of
//! its 3x3 `G'` (a straight rod's collinear increments) has no counterpart
//! here. The velocity term's share of the energy argument becomes `chi/2
//! (M1^-1 w) . dw = chi/2 w . M1^-1 w + chi/2 (beta y' . w + t . sum_i
//! w_i)`, and both are zero:
//!
//! ```text
//!   (P3)  D_kin = chi/2 x^T M1 x >= 0,   x = du - beta y' - t,
//!         beta = (y'^T M1 du) / g',   t = sum_i (M1 du)_i / M,
//! ```
//!
//! `du` the change of the grid velocities on the midpoint grid as above
//! (`M1 du = dw`, hence the same `beta`, `t` and `x = M1^-1 w`), computed
//! from the two states by the audit. `beta`, `t` and `dc` couple all
//! nodes, so the tangent has a rank-3 part; with `E0` the
//! block-tridiagonal tangent of the unprojected residual and `-chi/2
//! (beta J v'_i + m_i t)` the residual's projection (`v' = M1 dq'`),
//!
//! ```text
//!   (P4)  dr/dq2 = E0 - chi/2 beta M1 J + U C^T,
//!         U = -chi/2 [M1 y' / g',  m e_x / M,  m e_y / M],
//!         c_r^T ddq = d(y' . dw) - beta dg'
//!                   = sum_i (J^T (dw_i - m_i t) - 2 beta v'_i) . ddq_i + h y'^T (db/dq2) ddq,
//!         c_t^T ddq = dW - beta J sum_i m_i ddq_i,   dW = h sum_i (db_i/dq2) ddq
//! ```
//!
//! (`d dq'_i = ddq_i - d dc` gives the `m_i t` of `c_r`, `dg' = 2 v' .
//! ddq` since `sum_i v'_i = 0`, and `-chi/2 beta J dv'_i` the local part
//! and `c_t`'s `-beta J` term; `dW = 0` in free flight, the internal
//! forces summing to zero at every state, formed anyway.) The local part
//! `-chi/2 beta M1 J` is block tridiagonal and joins `E0` element by
//! element (`E0'`); the rank-3 part is solved by Sherman, Morrison and
//! Woodbury, `x = x0 - Z (I + C^T Z)^-1 C^T x0` with `x0 = E0'^-1 (-r)` and
//! `Z = E0'^-1 U`, the block Thomas elimination carrying the three
//! columns of `U` beside the right-hand side
//! ([`super::linalg::BlockThomas::eliminate_with_columns`]). Since `beta`
//! and `t` need `b` of every node before any row can be finished, a
//! projected assembly is two passes: a residual pass for `y . dw` and `W`
//! (`b` does not depend on them), then the pass with the projection and
//! the tangent. Clamped runs (before release) and `chi = 0` never take
//! this path and keep their numbers bit for bit.
//!
//! **A prescribed turning hub (`base.mode = "prescribed"`).** The root is
//! clamped to the hub, so the velocity term is the clamped one, `w = dw`
//! on the free rows, no projection (the hub exerts whatever torque keeps
//! its rate, so no angular momentum is to be kept). What changes is that
//! the root's grid velocity `u_0` now changes over the step, and the
//! clamp does work. Repeating the argument of "A turning hub" above with
//! the velocity term (frozen matrices of the midpoint grid, `M = M1`
//! there, `d = u_bar - u_step`, the root's rows kept): `dH = h b . d + J
//! u_bar_0 - D_stress = du^T M d + J . u_step_0 - D_stress`, with `d_0 =
//! -eps` prescribed and the free rows' velocity relation `(M (d + chi/2
//! du))_f = 0` (`dw_f = (M du)_f`). With `s = -M_ff^-1 M_f0` (the free grid
//! velocities' response to a unit root velocity, `d` of
//! [`observe::Kinematics`]) and the Schur complement `S = M_00 + M_0f s =
//! kappa rho l_h`, `d_f = s d_0 - chi/2 M_ff^-1 (M du)_f`, hence `(M d)_0 =
//! -S eps + chi/2 s^T (M du)_f` and
//!
//! ```text
//!   du^T M d = -chi/2 x_f^T M_ff x_f - S eps du_0,     x_f = du_f - s du_0,
//!   (P5)  dH = hub_work - D - D_chi,
//!         D_kin = chi/2 x^T M1 x = chi/2 (du^T M1 du - S du_0^2) >= 0   (per field x, y, theta),
//! ```
//!
//! (`(M du)_f = M_ff x_f`; `x = du - S_v du_0` with `S_v = (1, s)`, `x_0 =
//! 0`, and `x^T M S_v = 0`, `S_v^T M S_v = S`, give the second form). The
//! hub's work is the same expression as without the dissipation (the
//! clamp's impulse `J` is the root row's `dp - h b`, which the velocity
//! term does not enter), and `D_kin` is a sum of squares in the frame of
//! the root's motion: the velocity change relative to the field `S_v du_0`
//! the consistent mass drags along with the root, which is what the beam
//! does not follow. At a fixed root (`du_0 = 0`) it is the clamped `D_kin`
//! above, bit for bit; the part `chi/2 S du_0^2` that the audit counted
//! before this was inertia the hub drives, not dissipation, and left the
//! balance open by it every step (`tests/high_frequency_dissipation.rs`:
//! 4.8e-8 of the energy scale on the prescribed spinning deployment,
//! 6e-11 with it, the conserving scheme's 2.3e-11 on the same moving
//! grid, and 1e-14 on the spin-up manoeuvre at full length).
//!
//! **A free hub (`base.mode = "free"`).** The root is clamped to a hub
//! that only the beam drives, so hub and beam together keep their angular
//! momentum about the axis (the conserving scheme to its internal force's
//! second-order defect, "A turning hub" above). The velocity term breaks
//! that at first order: the free-flight argument above repeated with the
//! root's row kept (the clamp's torque impulse `tau` passes between beam
//! and hub unchanged, the hub's balance `J dOmega = -tau` is the same) and
//! the root's mean momentum from the frozen-grid relation above, `(M1
//! (u_bar - u_step))_0 = -S eps + chi/2 s^T w_f`, gives
//!
//! ```text
//!   dL_hub + dL_beam = (conserving scheme's) - chi/2 sum_{j free} (y_j - s_j y_0) . w_j,
//!   y_j = J dq_j,
//! ```
//!
//! (measured with `w = dw`: 3.5e-4, 1.8e-4 of the angular momentum over
//! the free-hub deployment of `tests/rotating_base.rs`, r = 0.3, J = 0.5,
//! at `chi = 0.5`, h = 2 ms, 1 ms). The second part is the root's: its
//! rotation `y_0` drags the free nodes' velocities along with `s` (the
//! response of [`observe::Kinematics`], `s = -M1_ff^-1 M1_f0`). With the
//! increments relative to that drag, `dq'_j = dq_j - s_j dq_0` (`dq'_0 =
//! 0`, `s_0 = 1`), and `z_j = J dq'_j`, the velocity term of the free
//! translations' rows is projected off `M1 z` (the rotation about the hub
//! axis), and only that (the hub's bearing takes the linear momentum):
//!
//! ```text
//!   (P6)  w_f = dw_f - beta (M1 y)_f = dw_f - beta M1_ff z_f,   w_theta = dw_theta,
//!         beta = (z . dw) / g,   g = z^T M1 z = dq'^T M1 dq',
//!         z . dw = y . dw - (J dq_0) . sum_j s_j dw_j   (free nodes; so z . w = 0)
//!         r(q2) = p1 - a + h/2 b + chi/2 w = 0 (free rows),   p2 = p1 + h b
//! ```
//!
//! (`M1_ff z_f = M1_ff y_f + M1_f0 y_0 = (M1 y)_f`: `w = dw - beta M1 y`
//! with the full `y`, the hub's own rotation `y_0` included.)
//! Then `sum_{j free} (y_j - s_j y_0) . w_j = z . w = 0`: hub and beam keep
//! their angular momentum as the conserving scheme does
//! (`tests/high_frequency_dissipation.rs`: 3.2e-8, 8.6e-9 at `chi = 0.5`,
//! h = 2 ms, 1 ms, the conserving 3.2e-8, 9.5e-9; a projection off the
//! free nodes' `y_j` alone, without the drag, left 4.2e-7, 2.0e-7). Its
//! energy share, in (P5)'s argument with `(M1 d)_f = -chi/2 w_f` and
//! `w_f = M1_ff x'`, `x' = x_f - beta z_f`:
//!
//! ```text
//!   du^T M1 d = -S eps du_0 - chi/2 x_f^T M1_ff x' = -S eps du_0 - chi/2 x'^T M1_ff x'
//!               (x_f^T M1_ff x' = x'^T M1_ff x' + beta z_f^T w_f, and z_f^T w_f = 0),
//!   (P6') dH = hub_work - D - D_chi,
//!         D_kin = chi/2 x'^T M1_ff x' = chi/2 (du^T M1 du - S du_0^2 - beta^2 g) >= 0,
//!         beta = z^T M1 du / g   (z^T M1 du = z_f^T M1_ff x_f = z . dw)
//! ```
//!
//! a sum of squares again: the projection's share vanishes because it is
//! taken in the metric of `M1_ff` off a field, `z`, measured from the
//! root's drag, so it is booked with the root's motion exactly as (P5)'s
//! `S du_0^2` is (`hub_work` is the clamp's work on the beam, which the
//! hub's kinetic energy gives back; the velocity term enters neither). The
//! audit forms it from the two states with the same `s`. The balance
//! closes at the conserving scheme's level (2.6 to 2.7 times its residual
//! on the same run, 1e-10 J at most, the ratio of the prescribed hub's
//! case above) with `D_chi >= 0` every step.
//!
//! The tangent on the free rows (the root, at `phi(psi_2)` of the hub's
//! secant iterate, is prescribed: `ddq_0 = 0`, and `s` depends on the grid
//! alone) has a rank-one part:
//!
//! ```text
//!   dr/dq2 = E0 - chi/2 beta M1_ff J + u c^T,   u = -chi/2 J v / g,   v = M1 dq' (free rows),
//!   c^T ddq = d(z . dw) - beta dg
//!           = sum_j (J^T dw_j - 2 beta v_j) . ddq_j + z^T (d dw/dq2) ddq,
//!   d dw/dq2 = M2^T - M2 + h/2 M3 - h df/dq2,
//! ```
//!
//! the moving grid's kinetic part per element and field (`M2` of weights
//! `wa, wb`, `M3` of `s3`, [`assembly::ElementKinetics`]):
//! `d dw_a/dq_a = d dw_b/dq_b = mu h s3/2`, `d dw_a/dq_b = -mu (wa + wb +
//! h s3/2)`, `d dw_b/dq_a = mu (wa + wb - h s3/2)`. It is the free-flight
//! machinery with one column: the local part joins the blocks, the column
//! `u` is carried through the block Thomas elimination beside the
//! right-hand side and the solve is Sherman and Morrison's. The hub's
//! secant iteration on `psi_2` is unchanged: each of its evaluations is a
//! beam sub-step solved with this tangent, and the clamp's impulse it
//! balances is the root row's `dp - h b`, which neither the velocity term
//! nor its projection enters (the root's row is left as it is). `g > 0`
//! unless the free increments are all the root's drag (then `beta = 0`).
//! (The unit test `free_hub_tangent_matches_central_differences` checks
//! the rank-one part against central differences of the residual on a
//! moving grid; without the transport part of `c` it misses by 40 times
//! the differences' own error.) After release the free-flight projection
//! (P1)-(P4) takes over.
//!
//! # The tip body (`[tip]`)
//!
//! A rigid body of mass `m` and rotary inertia `Jz` with its centre of
//! mass on the tip node. The tip node is a material point (its transport
//! speed `c(L)` is 0, [`super::grid`]), so the body's velocity is the tip
//! node's grid velocity and its kinetic energy `1/2 (m |u_n|^2 + Jz
//! omega_n^2)` is `1/2 u^T T u` with `T = diag(m, m, Jz)` on the tip node's
//! rows: the body adds `T` to `M1` there and nothing to `M2`, `M3`. In
//! the step that is `a_n += T (q2_n - q1_n)/h`, `b_n += (m g, 0)` and the
//! tangent's diagonal block of the tip `-T/h`; the momenta `p` then carry
//! the body's momentum in the tip node's entries, so that the total linear
//! momentum and the reaction above include it unchanged, and the energy
//! argument of [`observe`] holds as it stands (`T` is constant: a part of
//! `M1` that does not move with the grid). The energies gain `1/2 u^T T
//! u` and `-m g . r_n` ([`observe`], "A tip body"); a released beam flies
//! with the body on. Without a `[tip]` table none of this is computed and
//! every number is what it was before the table existed.
//!
//! # Events and step control
//!
//! The applied speed follows the command through the drive's limits
//! ([`travel`]). A sub-step that would cross `max_length` or `min_length` is
//! shortened to end exactly there; at `max_length` the root is then released
//! (its momentum is the material momentum there) or the speed set to zero.
//! After release `V = 0`, the grid stops and the root node is free.
//!
//! A sub-step is accepted only if Newton converged *and* the result is
//! honest: every value finite, no element stretched beyond
//! [`MAX_ELEMENT_STRETCH`] times its length (a state that has run away), and
//! the energy-balance residual ([`super::EnergyBalance`]) within
//! `solver.energy_tolerance` of the run's energy scale (the largest of
//! `T + W + |G|` seen so far and `rhoA L (|g| L + V_max^2) + EI / L`). A
//! sub-step that fails any of these is halved and retried from the saved
//! state; only below `solver.min_time_step` does the typed error of the last
//! failure come back ([`SolverError`]), with the state left at the last
//! accepted step. The round-off floors of Newton's convergence test scale
//! with the size of the state (the largest node distance from the origin,
//! at least `max_length`), so that a beam falling freely for minutes keeps
//! converging.

mod assembly;
pub(crate) mod command;
pub(crate) mod hub;
pub(crate) mod observe;
mod simulation;
pub(crate) mod travel;

use nalgebra::{Matrix3, Vector2, Vector3};

use super::element::{self, ElementShape, SectionStiffness, StressWeights};
use super::grid::GridInstant;
use super::linalg::{LinearSolver, LinearSolverKind, SingularPivot};
use super::params::{AtFullLength, ParamError, Params};
use super::snapshot::{
    ElementForces, Energies, EnergyBalance, GuideReaction, NodeMomentum, NodePose, Snapshot,
    TipState,
};
use assembly::{
    max_into, Assembled, ElementKinetics, LowRank, NoTangent, Projection, StepSystem, TipLoad,
};
use command::DriveCommands;
use hub::{FreeHubSecant, Hub, HubState};
use observe::{gravitational_energy, strain_energy, Kinematics};
use travel::TravelEvent;

pub use command::{CommandOutcome, LengthGoal, LengthGoalError, MIN_GOAL_SPEED};
pub use simulation::{PlanarOnly, Simulation};

/// An element whose chord is longer than this many element lengths (a
/// strain of 100 %) marks a state that has run away: no elastic boom gets
/// there, a diverged step does.
pub const MAX_ELEMENT_STRETCH: f64 = 2.0;

/// Why a step could not be completed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SolverError {
    #[error(
        "Newton-Raphson did not converge at t = {time:.6} s: scaled residual {residual:.3e} \
         after {iterations} iterations with the sub-step cut to {sub_step:.3e} s \
         (minimum {min_step:.3e} s)"
    )]
    NewtonFailure {
        time: f64,
        residual: f64,
        iterations: u32,
        sub_step: f64,
        min_step: f64,
    },
    #[error(
        "the energy balance does not close at t = {time:.6} s: residual {residual:.3e} J \
         against {allowed:.3e} J allowed (solver.energy_tolerance times the energy scale \
         {scale:.3e} J) with the sub-step cut to {sub_step:.3e} s (minimum {min_step:.3e} s)"
    )]
    EnergyBalance {
        time: f64,
        residual: f64,
        allowed: f64,
        scale: f64,
        sub_step: f64,
        min_step: f64,
    },
    #[error(
        "the state ran away at t = {time:.6} s: element {element} is stretched to {stretch:.3} \
         times its length (at most {max_stretch} accepted) with the sub-step cut to \
         {sub_step:.3e} s (minimum {min_step:.3e} s)"
    )]
    Runaway {
        time: f64,
        element: usize,
        stretch: f64,
        max_stretch: f64,
        sub_step: f64,
        min_step: f64,
    },
    /// A step of the spatial model refused by its step control (the state
    /// is put back to where the step started).
    #[error(transparent)]
    Spatial(#[from] crate::core::spatial::SpatialDynamicsError),
}

/// A command that was refused; the previous command stays in force.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
#[error(
    "deployment speed command {value} is not a finite number; the previous command \
     ({previous} m/s) stays in force"
)]
pub struct CommandError {
    pub value: f64,
    pub previous: f64,
}

/// A hub rate command that was refused; the previous command stays in
/// force.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum BaseCommandError {
    #[error(
        "hub rate command {value} is not a finite number; the previous command \
         ({previous} rad/s) stays in force"
    )]
    NotFinite { value: f64, previous: f64 },
    #[error(
        "hub rate command {value} rad/s refused: the base is fixed (base.mode = \"fixed\"); \
         set base.mode = \"prescribed\" to turn the hub"
    )]
    FixedBase { value: f64 },
    #[error(
        "hub rate command {value} rad/s refused: the hub is free (base.mode = \"free\") and \
         turns as the beam lets it"
    )]
    FreeHub { value: f64 },
}

/// What one call of [`Simulation::step`] did.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct StepInfo {
    /// Newton iterations, summed over sub-steps.
    pub newton_iterations: u32,
    /// Scaled residual of the last converged Newton solve.
    pub residual: f64,
    /// Sub-steps taken (1 unless cut or split at an event).
    pub sub_steps: u32,
    /// Times a sub-step was halved (Newton failure, energy balance or
    /// runaway).
    pub cuts: u32,
    /// The root was released during this step.
    pub released: bool,
    /// The length goal in force was reached during this step (the boom is
    /// at rest on its target; the commanded speed is 0 from here on).
    pub reached_target: bool,
}

/// Why one sub-step was not accepted.
#[derive(Debug, Clone, Copy)]
enum Refusal {
    Newton {
        residual: f64,
        iterations: u32,
    },
    Energy {
        residual: f64,
        allowed: f64,
        scale: f64,
    },
    Runaway {
        element: usize,
        stretch: f64,
    },
}

impl Refusal {
    fn into_error(self, time: f64, sub_step: f64, min_step: f64) -> SolverError {
        match self {
            Refusal::Newton {
                residual,
                iterations,
            } => SolverError::NewtonFailure {
                time,
                residual,
                iterations,
                sub_step,
                min_step,
            },
            Refusal::Energy {
                residual,
                allowed,
                scale,
            } => SolverError::EnergyBalance {
                time,
                residual,
                allowed,
                scale,
                sub_step,
                min_step,
            },
            Refusal::Runaway { element, stretch } => SolverError::Runaway {
                time,
                element,
                stretch,
                max_stretch: MAX_ELEMENT_STRETCH,
                sub_step,
                min_step,
            },
        }
    }
}

/// Where Newton starts a sub-step.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Predictor {
    /// `q2 = q1 + (h / h_prev) (q1 - q_prev)`.
    Extrapolate,
    /// `q2 = q1`.
    Hold,
    /// `q2` as left by the last solve (a free hub's next guess of its
    /// angle, see [`PlanarSimulation::solve_free_hub_substep`]).
    Current,
}

/// The most solves a free hub's sub-step may take to balance the hub's
/// angular momentum before the sub-step is cut.
pub(crate) const MAX_HUB_ITERATIONS: u32 = 12;

/// The energies of the current state on the current grid.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
struct StateEnergy {
    kinetic: f64,
    strain: f64,
    gravitational: f64,
}

impl StateEnergy {
    fn total(&self) -> f64 {
        self.kinetic + self.strain + self.gravitational
    }

    fn magnitude(&self) -> f64 {
        self.kinetic.abs() + self.strain.abs() + self.gravitational.abs()
    }
}

/// The audit of a converged sub-step: the end state's energies, the step's
/// balance and the root's kinematic momentum and impulse.
struct Audit {
    end: StateEnergy,
    /// The hub at the end of the sub-step.
    hub: HubState,
    balance: EnergyBalance,
    root_momentum: [f64; 3],
    root_impulse: [f64; 3],
}

/// The planar model's deploying beam integrated in time: the state and
/// the step of the module docs. [`Simulation`] carries it as the planar
/// variant.
#[derive(Debug, Clone)]
pub struct PlanarSimulation {
    params: Params,
    stiffness: SectionStiffness,
    /// Density of each nodal field: (rhoA, rhoA, rhoI).
    density: [f64; 3],
    gravity: Vector2<f64>,
    /// The tip body's inertia `(m, m, Jz)` on the tip node's fields.
    tip: Option<[f64; 3]>,
    elements: usize,

    time: f64,
    steps: u64,
    length: f64,
    speed: f64,
    released: bool,
    /// The commands in force (speed, goal, hub rate) and their counts.
    commands: DriveCommands,
    last: StepInfo,

    /// The hub carrying the guide and its state.
    hub: Hub,
    hub_state: HubState,
    /// The hub at the end of the sub-step being solved.
    hub_end: HubState,
    /// A free hub's last secant slope `dR/dpsi_2` of its momentum balance
    /// (0 before the first).
    hub_slope: f64,

    q: Vec<f64>,
    /// Nodal momenta; the clamped root's is the kinematic one (see the
    /// module docs on the reaction).
    p: Vec<f64>,
    q_prev: Vec<f64>,
    prev_h: f64,

    /// Element shapes of `q`.
    shapes: Vec<ElementShape>,
    /// Energies of `q`, `p` on the current grid.
    energy: StateEnergy,
    /// The largest energy magnitude seen, at least the run's characteristic
    /// energy (module docs).
    energy_scale: f64,
    /// Velocities of the current state.
    kinematics: Kinematics,
    /// Velocities of the candidate end state of a sub-step.
    kinematics2: Kinematics,
    balance: EnergyBalance,
    reaction: GuideReaction,

    // Workspace, allocated once.
    q2: Vec<f64>,
    /// Momenta at the end of the step of the current iterate,
    /// `p2 = a + h/2 b` (Eq. 44).
    p2: Vec<f64>,
    /// The residual of Eq. (43), or after an assembly with the tangent the
    /// right-hand side `-r` of the Newton system as the linear solver wants
    /// it (forward-eliminated by the block Thomas solver), and after the
    /// solve the Newton increment.
    r: Vec<f64>,
    /// Residual of the root row at the last assembly.
    root_residual: [f64; 3],
    /// Kinetic coefficients of each element for the current sub-step.
    kinetics: Vec<ElementKinetics>,
    /// Element shapes of the candidate end state `q2` (audit).
    shapes2: Vec<ElementShape>,
    linear: LinearSolver,
    /// The projection of the high-frequency dissipation in free flight.
    projection: ProjectionWork,
}

/// The workspace of the projection off the rigid motions (module docs,
/// (P1)-(P4), and on a free hub (P6)), 3 entries per node (the rank-3
/// part 3 columns of them, 1 of them on a free hub),
/// allocated once (empty at `chi = 0`).
#[derive(Debug, Clone)]
struct ProjectionWork {
    /// `M1 dq` of the iterate's translations (tip body included).
    m1dq: Vec<f64>,
    /// The lumped masses `m_i`, 1 per node (tip body included).
    mass: Vec<f64>,
    /// The rank-3 part of the tangent, `U C^T`: the columns of `U` (after
    /// the solve `E0'^-1 U`) and of `C`, the rotation's first.
    u: Vec<f64>,
    c: Vec<f64>,
    /// The last assembly's tangent has the rank-3 part.
    active: bool,
    /// How many of the columns are in use: 3 in free flight, 1 (the
    /// rotation about the hub axis) on a free hub (module docs, (P6)).
    rank: usize,
    /// On a free hub: the free grid velocities' response to a unit root
    /// velocity, `s = -M1_ff^-1 M1_f0` of the translations (`s_0 = 1`),
    /// 1 per node, and the Thomas elimination's scratch (module docs,
    /// (P6)).
    drag: Vec<f64>,
    scratch: Vec<f64>,
}

impl ProjectionWork {
    fn new(dofs: usize, chi: f64) -> Self {
        let len = if chi > 0.0 { dofs } else { 0 };
        Self {
            m1dq: vec![0.0; len],
            mass: vec![0.0; len / 3],
            u: vec![0.0; 3 * len],
            c: vec![0.0; 3 * len],
            active: false,
            rank: 3,
            drag: vec![0.0; len / 3],
            scratch: vec![0.0; len / 3],
        }
    }
}

/// The rigid motions of the iterate's increments (module docs, (P2)):
/// the mass `M`, the centre of mass's step `dc` and `g' = dq'^T M1 dq'`
/// of the increments relative to it.
#[derive(Debug, Clone, Copy)]
struct RigidMotions {
    total_mass: f64,
    centre: Vector2<f64>,
    rotation_norm: f64,
    /// On a free hub: the rotation about the hub axis alone, of the free
    /// nodes' increments relative to what the root drags along (module
    /// docs, (P6)): no centre, no translations.
    about_axis: bool,
    /// The root's step `dq_0` (free hub; zero otherwise).
    root_step: Vector2<f64>,
}

/// (P4): the columns `U = -chi/2 [M1 y' / g', m e_x / M, m e_y / M]` into
/// `u` (3 columns of `m1dq.len()`), `M1 y' = J v'`, `v' = M1 dq - m dc`,
/// `rotation_scale = -chi/(2 g')`.
fn projection_columns(
    u: &mut [f64],
    m1dq: &[f64],
    mass: &[f64],
    rigid: RigidMotions,
    rotation_scale: f64,
    chi: f64,
) {
    let dofs = m1dq.len();
    let (dc, half_chi) = (rigid.centre, 0.5 * chi);
    for (i, (m1dq, m)) in m1dq.chunks_exact(3).zip(mass.iter()).enumerate() {
        let v = [m1dq[0] - m * dc.x, m1dq[1] - m * dc.y];
        // (P6): the rotation's column alone, on the free nodes (the root,
        // node 0, is prescribed).
        let (share, scale) = match (rigid.about_axis, i) {
            (true, 0) => (0.0, 0.0),
            (true, _) => (0.0, rotation_scale),
            (false, _) => (-half_chi * m / rigid.total_mass, rotation_scale),
        };
        u[3 * i..3 * i + 3].copy_from_slice(&[-v[1] * scale, v[0] * scale, 0.0]);
        u[dofs + 3 * i..dofs + 3 * i + 3].copy_from_slice(&[share, 0.0, 0.0]);
        u[2 * dofs + 3 * i..2 * dofs + 3 * i + 3].copy_from_slice(&[0.0, share, 0.0]);
    }
}

/// (P2) from the residual pass's `y . dw` and `W`: `beta = y' . dw / g'`
/// with `y' . dw = y . dw - (J dc) . W` and `g' = dq'^T M1 dq'` (`beta = 0`
/// for increments all equal, `g' = 0`), `t = W / M`, and the scale
/// `-chi/(2 g')` of the rotation's column of `U` (0 with `beta`).
fn projection_rates(pass: &Assembled, rigid: RigidMotions, chi: f64) -> (f64, Vector2<f64>, f64) {
    let (dc, w) = (rigid.centre, pass.momentum_change);
    let norm = rigid.rotation_norm;
    // (P6): about the hub axis, `z . dw = y . dw - (J dq_0) . sum_j s_j
    // dw_j` over the free nodes (the pass summed `s_j dw_j`) and no
    // translations (the hub's bearing takes the linear momentum).
    let (rate, translation) = if rigid.about_axis {
        let (d0, w) = (rigid.root_step, pass.momentum_change);
        (
            pass.rotation_rate - (-d0.y * w.x + d0.x * w.y),
            Vector2::zeros(),
        )
    } else {
        (
            pass.rotation_rate - (-dc.y * w.x + dc.x * w.y),
            w / rigid.total_mass,
        )
    };
    if norm > 0.0 && norm.is_finite() {
        (rate / norm, translation, -0.5 * chi / norm)
    } else {
        (0.0, translation, 0.0)
    }
}

impl PlanarSimulation {
    /// A beam of length `deployment.initial_length`, straight along x and
    /// moving with the phantom beam at the initial applied speed.
    pub fn new(params: Params) -> Result<Self, ParamError> {
        params.validate()?;
        let n = params.solver.elements;
        let dofs = 3 * (n + 1);
        let b = &params.beam;
        let d = &params.deployment;
        let speed = d.speed.clamp(-d.max_speed, d.max_speed);
        let gravity = Vector2::new(params.environment.gravity[0], params.environment.gravity[1]);
        let (hub, hub_state) = Hub::new(&params.base);
        let tip = params.tip.map(|t| t.planar_inertia());
        let characteristic = characteristic_energy(&params, &hub, hub_state, gravity.norm());
        let mut sim = Self {
            stiffness: SectionStiffness::from(b),
            density: [
                b.mass_per_length,
                b.mass_per_length,
                b.rotary_inertia_per_length,
            ],
            gravity,
            tip,
            elements: n,
            time: 0.0,
            steps: 0,
            length: d.initial_length,
            speed,
            released: false,
            commands: DriveCommands::new(d.speed, hub.initial_command(hub_state)),
            last: StepInfo::default(),
            hub,
            hub_state,
            hub_end: hub_state,
            hub_slope: 0.0,
            q: vec![0.0; dofs],
            p: vec![0.0; dofs],
            q_prev: vec![0.0; dofs],
            prev_h: 0.0,
            shapes: vec![ElementShape::default(); n],
            energy: StateEnergy::default(),
            energy_scale: characteristic,
            kinematics: Kinematics::new(n + 1, tip),
            kinematics2: Kinematics::new(n + 1, tip),
            balance: EnergyBalance::default(),
            reaction: GuideReaction::default(),
            q2: vec![0.0; dofs],
            p2: vec![0.0; dofs],
            r: vec![0.0; dofs],
            root_residual: [0.0; 3],
            kinetics: vec![ElementKinetics::default(); n],
            shapes2: vec![ElementShape::default(); n],
            linear: LinearSolver::new(LinearSolverKind::BlockThomas, n + 1),
            projection: ProjectionWork::new(dofs, params.solver.high_frequency_dissipation),
            params,
        };
        sim.move_with_the_phantom(speed);
        sim.q_prev.copy_from_slice(&sim.q);
        sim.observe_state();
        Ok(sim)
    }

    /// The initial state of [`Self::new`]: the beam straight along the
    /// guide, moving with the phantom beam at `speed` and turning rigidly
    /// with the hub, the tip body with the tip node.
    fn move_with_the_phantom(&mut self, speed: f64) {
        let n = self.elements;
        let grid = self.grid();
        let l = grid.element_length();
        let radius = self.hub.radius;
        let rate = self.hub_state.rate;
        for i in 0..=n {
            self.q[3 * i] = radius + grid.node_position(i);
            // p = int N_i rhoA v dX with v = V e1 (Eq. 34 for the straight beam).
            let weight = if i == 0 || i == n { 0.5 * l } else { l };
            self.p[3 * i] = self.density[0] * speed * weight;
        }
        if rate != 0.0 {
            // Turning rigidly with the hub: v = V e1 + Omega x e2 along the
            // straight beam, omega = Omega. The x momenta above are
            // unchanged (M2 annihilates the constant r); p_y = rhoA M1 x
            // (the x velocity profile is linear, so the consistent M1 gives
            // it exactly), p_theta = rhoI Omega int N_i dX.
            for i in 0..=n {
                let weight = if i == 0 || i == n { 0.5 * l } else { l };
                let m1x = hub::consistent_first_moment(i, n, l, |j| self.q[3 * j]);
                self.p[3 * i + 1] = self.density[1] * rate * m1x;
                self.p[3 * i + 2] = self.density[2] * rate * weight;
            }
        }
        if let Some(inertia) = self.tip {
            // The body moves with the tip node: `V e1 + Omega x_n e2`,
            // `omega = Omega` (the tip's grid velocity is its material one).
            let x = self.q[3 * n];
            let velocity = [speed, rate * x, rate];
            for k in 0..3 {
                self.p[3 * n + k] += inertia[k] * velocity[k];
            }
        }
    }

    /// Replaces the nodal configuration and momenta (e.g. to start from a
    /// static shape). Slices hold `(x, y, theta)` / `(px, py, ptheta)` per
    /// node, root first; a clamped root's momentum is replaced by the
    /// kinematic one.
    pub fn set_state(&mut self, q: &[f64], p: &[f64]) {
        assert_eq!(q.len(), self.q.len(), "state length");
        assert_eq!(p.len(), self.p.len(), "momentum length");
        self.q.copy_from_slice(q);
        self.p.copy_from_slice(p);
        self.q_prev.copy_from_slice(q);
        self.prev_h = 0.0;
        self.observe_state();
    }

    /// Recomputes everything derived from `q`, `p` on the current grid:
    /// shapes, velocities, energies and the clamped root's momentum.
    fn observe_state(&mut self) {
        exact_shapes(&self.q, &mut self.shapes);
        let grid = self.grid();
        self.energy = self.energy_on(&grid);
        if !self.released {
            // (`kinematics` has the root's velocity from `energy_on`.)
            let root = self.kinematics.root_momentum(&self.q, &grid, &self.density);
            self.p[..3].copy_from_slice(&root);
        }
        self.energy_scale = self.energy_scale.max(self.energy.magnitude());
    }

    /// The energies of the current `q`, `p` (with `shapes`) on `grid`;
    /// observes the state's velocities in `kinematics`.
    fn energy_on(&mut self, grid: &GridInstant) -> StateEnergy {
        let first = self.first_free_node();
        let root_velocity = self.hub.root_velocity(self.hub_state);
        self.kinematics
            .observe(&self.q, &self.p, grid, &self.density, first, root_velocity);
        let l = grid.element_length();
        StateEnergy {
            kinetic: self.kinematics.energy(grid).kinetic,
            strain: strain_energy(&self.stiffness, &self.shapes, l),
            gravitational: self.gravitational(&self.q, l),
        }
    }

    /// The gravitational energy of the state `q` at element length `l`,
    /// the tip body's `-m g . r_n` included.
    fn gravitational(&self, q: &[f64], l: f64) -> f64 {
        let beam = gravitational_energy(q, l, self.density[0], self.gravity);
        match self.tip {
            None => beam,
            Some([mass, ..]) => {
                let n = self.elements;
                beam - mass * self.gravity.dot(&Vector2::new(q[3 * n], q[3 * n + 1]))
            }
        }
    }

    /// Chooses the linear solver of the Newton step (the block-tridiagonal
    /// solve by default; the alternative exists to be measured against it,
    /// see [`super::linalg`]). Both solve the same system; results agree to
    /// round-off.
    pub fn set_linear_solver(&mut self, kind: LinearSolverKind) {
        if self.linear.kind() != kind {
            self.linear = LinearSolver::new(kind, self.elements + 1);
        }
    }

    pub fn linear_solver(&self) -> LinearSolverKind {
        self.linear.kind()
    }

    /// Returns the beam, the drive and the hub to the initial state of
    /// [`Simulation::new`] while the clock goes on: time and step count
    /// are kept, as are the counts of refused and clamped commands (they
    /// count since the start) and the linear solver. The commanded speed
    /// is the configured initial one again. A prescribed spin-up, being a
    /// function of the clock, continues where it is.
    pub fn restart_keeping_clock(&mut self) {
        let mut fresh = PlanarSimulation::new(self.params.clone())
            .expect("the parameters were validated when this simulation was made");
        fresh.time = self.time;
        fresh.steps = self.steps;
        fresh.commands.rejected = self.commands.rejected;
        fresh.commands.clamped = self.commands.clamped;
        fresh.set_linear_solver(self.linear.kind());
        *self = fresh;
    }

    pub fn params(&self) -> &Params {
        &self.params
    }

    /// Simulated time \[s\].
    pub fn time(&self) -> f64 {
        self.time
    }

    pub fn steps(&self) -> u64 {
        self.steps
    }

    /// Nodal configuration `(x, y, theta)` per node, root first.
    pub fn configuration(&self) -> &[f64] {
        &self.q
    }

    /// Nodal momenta per node, root first.
    pub fn momenta(&self) -> &[f64] {
        &self.p
    }

    /// Whether a deployment speed command is accepted (applied, or clamped
    /// to `deployment.max_speed`) rather than refused: any finite value.
    /// The one statement of the rule; the node's held clock
    /// (`--start-paused`) starts only on a command that passes it.
    pub fn accepts_speed_command(speed: f64) -> bool {
        DriveCommands::accepts_speed(speed)
    }

    /// Changes the drive's limits `deployment.max_speed` [m/s] and
    /// `deployment.max_acceleration` [m/s^2] from the next step on (a
    /// limit not given stays). Refused, with nothing changed, if the
    /// parameters would not validate. A command in force beyond the new
    /// speed limit is followed up to the limit only (the drive clamps its
    /// target every step).
    pub fn set_drive_limits(
        &mut self,
        max_speed: Option<f64>,
        max_acceleration: Option<f64>,
    ) -> Result<(), ParamError> {
        self.params =
            self.params
                .with_valid_drive_limits(max_speed, max_acceleration, Params::validate)?;
        Ok(())
    }

    command::drive_methods!(deployment: params.deployment);

    fn grid_at(&self, length: f64, speed: f64) -> GridInstant {
        GridInstant {
            length,
            speed: if self.released { 0.0 } else { speed },
            elements: self.elements,
            transport: self.params.solver.transport,
        }
    }

    fn first_free_node(&self) -> usize {
        usize::from(!self.released)
    }

    /// Advances the simulation by `solver.time_step`.
    pub fn step(&mut self) -> Result<StepInfo, SolverError> {
        let h_total = self.params.solver.time_step;
        let min_step = self.params.solver.min_time_step();
        let t_end = self.time + h_total;
        let mut info = StepInfo::default();
        let mut balance = EnergyBalance::default();
        let mut impulse = [0.0; 3];
        let mut remaining = h_total;
        let mut sub = h_total;
        let mut elapsed = 0.0;
        while remaining > 1e-12 * h_total {
            let h_try = sub.min(remaining);
            let plan = self.plan_substep(h_try);
            // (A free hub released from the beam turns on unperturbed; a
            // prescribed one keeps following its drive.)
            self.hub_end = if self.released && self.hub.free_inertia.is_some() {
                Hub::coast(self.hub_state, plan.h)
            } else {
                self.hub.advance(
                    self.hub_state,
                    self.time + elapsed,
                    plan.h,
                    self.commands.hub_rate,
                )
            };
            if plan.h <= travel::NEGLIGIBLE_SUB_STEP * h_total {
                // Already at the end of travel: apply the event, integrate nothing.
                self.apply_event(plan.event, &mut info, &mut balance);
                if plan.event == TravelEvent::None {
                    break;
                }
                continue;
            }
            // Newton starts from the extrapolated last step; should that
            // start lie outside the basin of the solution (a violent
            // oscillation reverses within the step), it is tried once more
            // from the start state itself before the sub-step is cut.
            let outcome = self
                .solve_coupled_substep(plan.h, plan.end_speed, Predictor::Extrapolate)
                .or_else(|refusal| match refusal {
                    Refusal::Newton { iterations, .. } if self.prev_h > 0.0 => {
                        info.newton_iterations += iterations;
                        self.solve_coupled_substep(plan.h, plan.end_speed, Predictor::Hold)
                    }
                    other => Err(other),
                })
                .and_then(|newton| Ok((newton, self.audit_substep(plan.h, plan.end_speed)?)));
            match outcome {
                Ok(((iterations, residual), audit)) => {
                    self.commit_substep(plan.h, plan.end_speed, &audit);
                    balance.add(&audit.balance);
                    for (total, part) in impulse.iter_mut().zip(audit.root_impulse) {
                        *total += part;
                    }
                    info.newton_iterations += iterations;
                    info.residual = residual;
                    info.sub_steps += 1;
                    remaining -= plan.h;
                    elapsed += plan.h;
                    self.track_length_goal();
                    self.apply_event(plan.event, &mut info, &mut balance);
                    sub = (2.0 * sub).min(h_total);
                }
                Err(refusal) => {
                    info.cuts += 1;
                    sub = 0.5 * h_try;
                    if sub < min_step {
                        self.last = info;
                        return Err(refusal.into_error(self.time + elapsed, h_try, min_step));
                    }
                }
            }
        }
        self.time = t_end;
        self.steps += 1;
        self.last = info;
        self.balance = balance;
        // (A turning hub's sub-step impulses are already in the guide frame.)
        self.reaction = GuideReaction {
            axial_force: impulse[0] / h_total,
            transverse_force: impulse[1] / h_total,
            moment: impulse[2] / h_total,
        };
        Ok(info)
    }

    /// Applies an end-of-travel event; the energy jump of the grid change at
    /// the fixed state goes into the grid terms of `balance`.
    fn apply_event(
        &mut self,
        event: TravelEvent,
        info: &mut StepInfo,
        balance: &mut EnergyBalance,
    ) {
        let (min_length, max_length, at_full) = {
            let d = &self.params.deployment;
            (d.min_length, d.max_length, d.at_full_length)
        };
        match event {
            TravelEvent::None => return,
            TravelEvent::ReachMax => {
                self.length = max_length;
                if at_full == AtFullLength::Release {
                    // The root node becomes free with the momentum of the
                    // material there (the kinematic root momentum it carries).
                    self.released = true;
                    info.released = true;
                }
                self.speed = 0.0;
            }
            TravelEvent::ReachMin => {
                self.length = min_length;
                self.speed = 0.0;
            }
            TravelEvent::ReachTarget => {
                if let Some(target) = self.commands.reach_target() {
                    self.length = target;
                }
                self.speed = 0.0;
                info.reached_target = true;
            }
        }
        let before = self.energy;
        self.observe_state();
        balance.grid_kinetic += self.energy.kinetic - before.kinetic;
        balance.grid_strain += self.energy.strain - before.strain;
        balance.grid_gravity += self.energy.gravitational - before.gravitational;
        balance.change += self.energy.total() - before.total();
    }

    /// Checks a converged sub-step from `self` to `q2`, `p2` (module docs):
    /// finite and not run away, and its energy balance closed.
    fn audit_substep(&mut self, h: f64, v2: f64) -> Result<Audit, Refusal> {
        let (l1, v1) = (self.length, if self.released { 0.0 } else { self.speed });
        let v2 = if self.released { 0.0 } else { v2 };
        let l2 = l1 + 0.5 * h * (v1 + v2);
        // The midpoint and end grids (the start state's energies on the
        // start grid are `self.energy`).
        let (gh, g2) = (
            self.grid_at(0.5 * (l1 + l2), 0.5 * (v1 + v2)),
            self.grid_at(l2, v2),
        );
        let (lh, l2e) = (gh.element_length(), g2.element_length());
        let g1_length = l1 / self.elements as f64;
        // The end shapes afresh from the library's sine and cosine (the
        // iterations advanced them from the start shapes), so that the
        // round-off of the advance does not accumulate from step to step.
        exact_shapes(&self.q2, &mut self.shapes2);
        refuse_runaway(&self.shapes2, l2e)?;
        let (end, balance) = self.substep_balance(h, [g1_length, lh, l2e], &gh, &g2);
        self.refuse_open_balance(&end, &balance)?;
        // The clamp's impulse (module docs): kinematic root momentum at the
        // end minus the root row's `p2` and residual.
        let (root_momentum, root_impulse) = if self.released {
            ([0.0; 3], [0.0; 3])
        } else {
            let root = self.kinematics2.root_momentum(&self.q2, &g2, &self.density);
            let impulse = self.clamp_impulse(&root);
            (root, impulse)
        };
        let root_impulse = if self.hub.moving && !self.released {
            // In the guide frame at the sub-step's mid angle.
            let mid = 0.5 * (self.hub_state.angle + self.hub_end.angle);
            let (sin, cos) = mid.sin_cos();
            [
                cos * root_impulse[0] + sin * root_impulse[1],
                -sin * root_impulse[0] + cos * root_impulse[1],
                root_impulse[2],
            ]
        } else {
            root_impulse
        };
        Ok(Audit {
            end,
            hub: self.hub_end,
            balance,
            root_momentum,
            root_impulse,
        })
    }

    /// The energies of the candidate end state and the energy balance of
    /// the sub-step of length `h` to it (module docs, and those of
    /// [`observe`]), on the grids of element lengths `lengths` (start,
    /// midpoint `mid`, end `end`); observes the end state's velocities in
    /// `kinematics2`.
    fn substep_balance(
        &mut self,
        h: f64,
        lengths: [f64; 3],
        mid: &GridInstant,
        end_grid: &GridInstant,
    ) -> (StateEnergy, EnergyBalance) {
        let [_, lh, l2e] = lengths;
        let k = &self.stiffness;
        let start = self.energy;
        let strain = (
            strain_energy(k, &self.shapes, lh),
            strain_energy(k, &self.shapes2, lh),
            strain_energy(k, &self.shapes2, l2e),
        );
        let gravity = (
            self.gravitational(&self.q, lh),
            self.gravitational(&self.q2, lh),
            self.gravitational(&self.q2, l2e),
        );
        // The velocities of the candidate end state, once; the start
        // state's are those of `kinematics`.
        let first = self.first_free_node();
        self.kinematics2.observe(
            &self.q2,
            &self.p2,
            end_grid,
            &self.density,
            first,
            self.hub.root_velocity(self.hub_end),
        );
        let (kin1h, kin2h, kin2) = (
            self.kinematics.energy(mid),
            self.kinematics2.energy(mid),
            self.kinematics2.energy(end_grid),
        );
        let end = StateEnergy {
            kinetic: kin2.kinetic,
            strain: strain.2,
            gravitational: gravity.2,
        };
        // Kelvin-Voigt: what it dissipates, and its work on the grid's
        // stretch (a strain-energy term of the moving grid).
        let damping = self.damping_work(self.params.beam.damping_time, h, lengths);
        // The scheme's own dissipation (module docs): its stress term, a
        // Kelvin-Voigt stress of damping time chi h / 2, and its kinematic
        // term.
        let chi = self.params.solver.high_frequency_dissipation;
        let (numerical, kinematic) = if chi > 0.0 {
            (
                self.damping_work(0.5 * chi * h, h, lengths),
                self.kinematic_dissipation(chi, mid),
            )
        } else {
            (element::DampingWork::default(), 0.0)
        };
        let hub_work = if self.hub.moving && !self.released {
            self.hub_work(h, mid)
        } else {
            0.0
        };
        let mut balance = EnergyBalance {
            change: end.total() - start.total(),
            gravity_work: -(gravity.1 - gravity.0),
            grid_kinetic: (kin2.kinetic - kin2h.kinetic)
                + (kin1h.kinetic - start.kinetic)
                + (kin2h.transport - kin1h.transport),
            grid_strain: (strain.2 - strain.1) + (strain.0 - start.strain)
                - (damping.work - damping.dissipation)
                - (numerical.work - numerical.dissipation),
            grid_gravity: (gravity.2 - gravity.1) + (gravity.0 - start.gravitational),
            dissipation: damping.dissipation,
            hub_work,
            numerical_dissipation: numerical.dissipation + kinematic,
            residual: 0.0,
        };
        balance.residual =
            balance.change - balance.grid_kinetic - balance.grid_strain - balance.grid_gravity
                + balance.dissipation;
        if chi > 0.0 {
            balance.residual += balance.numerical_dissipation;
        }
        if self.hub.moving {
            balance.residual -= balance.hub_work;
        }
        (end, balance)
    }

    /// Refuses a sub-step whose balance residual is beyond
    /// `solver.energy_tolerance` of the energy scale (module docs).
    fn refuse_open_balance(
        &self,
        end: &StateEnergy,
        balance: &EnergyBalance,
    ) -> Result<(), Refusal> {
        let scale = self.energy_scale.max(end.magnitude()).max(
            balance.grid_kinetic.abs() + balance.grid_strain.abs() + balance.grid_gravity.abs(),
        );
        let allowed = self.params.solver.energy_tolerance * scale;
        if balance.residual.is_nan() || balance.residual.abs() > allowed {
            return Err(Refusal::Energy {
                residual: balance.residual,
                allowed,
                scale,
            });
        }
        Ok(())
    }

    /// The Kelvin-Voigt work, summed over the elements, of a stress of
    /// damping time `eta` between the start and candidate end shapes over
    /// a sub-step of length `h` on grids of element lengths `lengths`.
    fn damping_work(&self, eta: f64, h: f64, lengths: [f64; 3]) -> element::DampingWork {
        if eta <= 0.0 {
            return element::DampingWork::default();
        }
        let k = &self.stiffness;
        self.shapes
            .iter()
            .zip(&self.shapes2)
            .map(|(s1, s2)| element::damping_work(k, s1, s2, eta, h, lengths))
            .fold(element::DampingWork::default(), |a, b| {
                element::DampingWork {
                    work: a.work + b.work,
                    dissipation: a.dissipation + b.dissipation,
                }
            })
    }

    /// The kinematic term of the high-frequency dissipation over the
    /// sub-step (module docs), `chi/2 x^T M1 x >= 0` with `x = du` the
    /// change of the grid velocities between the start and the candidate
    /// end state, both taken on the midpoint grid `mid` of the step's
    /// frozen matrices (`du = M1^-1 (dp - M2 dq)` there), and in free
    /// flight `x = du - beta y' - t` projected off the rigid motions: the
    /// rotation `y' = J (dq - dc)` of the step's increments about the
    /// centre of mass's step `dc`, `beta = y'^T M1 du / y'^T M1 y'`, and
    /// the translations `t = sum_i (M1 du)_i / M` (module docs, (P3)); on
    /// a prescribed turning hub less `chi/2 S du_0^2`, the inertia of the
    /// Schur complement `S` the moving root drives (module docs, (P5)); on
    /// a free hub projected besides off the rotation about the hub axis
    /// relative to the root's drag, `x = du - beta z`, `z_j = J (dq_j - s_j
    /// dq_0)` (module docs, (P6')). `kinematics` and `kinematics2` must
    /// hold the start and end states, and the projection's `drag` the
    /// sub-step's (its last assembly's).
    fn kinematic_dissipation(&self, chi: f64, mid: &GridInstant) -> f64 {
        let l = mid.element_length();
        let change =
            |dof: usize| self.kinematics2.velocity(dof, mid) - self.kinematics.velocity(dof, mid);
        let step = |dof: usize| self.q2[dof] - self.q[dof];
        let product = |x: &dyn Fn(usize) -> f64, z: &dyn Fn(usize) -> f64| {
            let (beam, tip) = self.mass_product(x, z);
            l / 3.0 * beam + tip
        };
        // `M1` applied to a rigid translation along x, y: `sum_i m_i z_i`.
        let unit = |k: usize| move |dof: usize| f64::from(u8::from(dof % 3 == k));
        let (centre, translation) = if self.released {
            let total = product(&unit(0), &unit(0));
            let along = |k: usize, z: &dyn Fn(usize) -> f64| product(&unit(k), z) / total;
            (
                [along(0, &step), along(1, &step)],
                [along(0, &change), along(1, &change)],
            )
        } else {
            ([0.0; 2], [0.0; 2])
        };
        // y' = J (dq - dc) per translation dof (zero on the rotations).
        // (P6): on a free hub, the rotation about the hub axis of the free
        // nodes' increments relative to the root's drag, `z = J (dq_j - s_j
        // dq_0)` (zero on the root: `s_0 = 1`).
        let about_axis = !self.released && self.hub.free_inertia.is_some();
        let rotation = |dof: usize| {
            let base = dof - dof % 3;
            let offset = if about_axis {
                let s = self.projection.drag[base / 3];
                [s * step(0), s * step(1)]
            } else {
                centre
            };
            match dof % 3 {
                0 => -(step(base + 1) - offset[1]),
                1 => step(base) - offset[0],
                _ => 0.0,
            }
        };
        let beta = if self.released || about_axis {
            let (num, den) = (product(&rotation, &change), product(&rotation, &rotation));
            if den > 0.0 && den.is_finite() {
                num / den
            } else {
                0.0
            }
        } else {
            0.0
        };
        let projected = |dof: usize| {
            let rigid = translation.get(dof % 3).copied().unwrap_or(0.0);
            change(dof) - beta * rotation(dof) - rigid
        };
        let (beam, tip) = self.mass_product(&projected, &projected);
        let beam = 0.5 * chi * l / 3.0 * beam;
        let squares = match self.tip {
            None => beam,
            Some(_) => beam + 0.5 * chi * tip,
        };
        // (P5): a root moving with a turning hub drives the inertia of its
        // Schur complement; that part of `du^T M1 du` is no dissipation.
        if self.hub.moving && !self.released {
            let root: f64 = (0..3)
                .map(|k| {
                    let schur = self.kinematics.root_schur(k, mid) * self.density[k] * l;
                    schur * change(k) * change(k)
                })
                .sum();
            squares - 0.5 * chi * root
        } else {
            squares
        }
    }

    /// `x^T M1 z` of two grid velocity fields given per dof: the beam's
    /// part over `l/3` and the tip body's part (`x^T M1 x >= 0`: each
    /// element's `x_a^2 + x_a x_b + x_b^2` is a positive form).
    fn mass_product(&self, x: &dyn Fn(usize) -> f64, z: &dyn Fn(usize) -> f64) -> (f64, f64) {
        let mut sum = 0.0;
        for e in 0..self.elements {
            for (k, mu) in self.density.iter().enumerate() {
                let (xa, xb) = (x(3 * e + k), x(3 * e + 3 + k));
                let (za, zb) = (z(3 * e + k), z(3 * e + 3 + k));
                sum += mu * (xa * za + 0.5 * (xa * zb + xb * za) + xb * zb);
            }
        }
        let tip = self.tip.map_or(0.0, |inertia| {
            let n = self.elements;
            (0..3)
                .map(|k| inertia[k] * (x(3 * n + k) * z(3 * n + k)))
                .sum::<f64>()
        });
        (sum, tip)
    }

    /// The work of the turning guide on the beam over a sub-step (module
    /// docs): the clamp's impulse `J` on the root's step velocity,
    /// `J . (q0_2 - q0_1) / h`, less `kappa rho l_h eps . du_0`, the
    /// inertia the root's consistent mass drives through the difference
    /// `eps = (q0_2 - q0_1)/h - (u0_1 + u0_2)/2` between the root's step
    /// velocity and the mean of its end velocities (zero for the
    /// trapezoidal hub angle at r = 0, of order h^2 otherwise). Both are
    /// taken on the midpoint grid `mid` of the step's frozen matrices: `J`
    /// with the two states' kinematic root momenta on that grid (their
    /// difference to the impulse of the reaction, which takes each state's
    /// own grid, is of the order of `dV` times the root's velocity).
    /// `kinematics` and `kinematics2` must hold the start and end states.
    fn hub_work(&self, h: f64, mid: &GridInstant) -> f64 {
        let lh = mid.element_length();
        let (p_start, p_end) = (
            self.kinematics.root_momentum(&self.q, mid, &self.density),
            self.kinematics2.root_momentum(&self.q2, mid, &self.density),
        );
        // h b_0 = p2_0 + r_0 - p1_0 of the root row (assembly).
        let impulse: [f64; 3] = std::array::from_fn(|k| {
            (p_end[k] - p_start[k]) - (self.p2[k] + self.root_residual[k] - self.p[k])
        });
        let (start, end) = (self.hub_state, self.hub_end);
        let (u1, u2) = (
            self.hub.root_velocity(start).unwrap_or([0.0; 3]),
            self.hub.root_velocity(end).unwrap_or([0.0; 3]),
        );
        (0..3)
            .map(|k| {
                let kappa = self.kinematics.root_schur(k, mid);
                let step_velocity = (self.q2[k] - self.q[k]) / h;
                let eps = step_velocity - 0.5 * (u1[k] + u2[k]);
                impulse[k] * step_velocity - kappa * self.density[k] * lh * eps * (u2[k] - u1[k])
            })
            .sum()
    }

    fn commit_substep(&mut self, h: f64, v2: f64, audit: &Audit) {
        if !self.released {
            self.length += 0.5 * h * (self.speed + v2);
            self.speed = v2;
        }
        // Eq. (44): p2 = a + h/2 b for every free dof; a clamped root
        // carries its kinematic momentum.
        self.p.copy_from_slice(&self.p2);
        if !self.released {
            self.p[..3].copy_from_slice(&audit.root_momentum);
        }
        std::mem::swap(&mut self.q_prev, &mut self.q);
        self.q.copy_from_slice(&self.q2);
        std::mem::swap(&mut self.kinematics, &mut self.kinematics2);
        std::mem::swap(&mut self.shapes, &mut self.shapes2);
        self.energy = audit.end;
        self.energy_scale = self.energy_scale.max(audit.end.magnitude());
        self.prev_h = h;
        self.hub_state = audit.hub;
    }

    /// Solves a sub-step: Eq. (43) alone, or with a free hub's balance.
    fn solve_coupled_substep(
        &mut self,
        h: f64,
        v2: f64,
        predictor: Predictor,
    ) -> Result<(u32, f64), Refusal> {
        match self.hub.free_inertia {
            Some(inertia) if !self.released => {
                self.solve_free_hub_substep(h, v2, predictor, inertia)
            }
            _ => self.solve_substep(h, v2, predictor),
        }
    }

    /// A free hub's sub-step (module docs): the end angle `psi_2` is the
    /// root of the hub's angular momentum balance
    /// `R(psi_2) = J (Omega_2 - Omega_1) + tau(psi_2) = 0`, with
    /// `Omega_2 = 2 (psi_2 - psi_1)/h - Omega_1` and `tau` the torque
    /// impulse of the clamp on the beam about the axis, each evaluation of
    /// `R` a beam sub-step solved with the root at `phi(psi_2)`. The root is
    /// found by the secant method, started from the last step's slope
    /// (or `2 J / h`, the hub's own inertia); `R` is accepted below
    /// `solver.newton_tolerance` times the angular momentum scale of the
    /// hub and the beam.
    fn solve_free_hub_substep(
        &mut self,
        h: f64,
        v2: f64,
        predictor: Predictor,
        inertia: f64,
    ) -> Result<(u32, f64), Refusal> {
        let start = self.hub_state;
        let scale = inertia * start.rate.abs()
            + self
                .q
                .chunks_exact(3)
                .zip(self.p.chunks_exact(3))
                .map(|(q, p)| (q[0] * p[1]).abs() + (q[1] * p[0]).abs() + p[2].abs())
                .sum::<f64>();
        let tolerance = self.params.solver.newton_tolerance * scale.max(f64::MIN_POSITIVE);
        let mut secant = FreeHubSecant::start(start, h, inertia, self.hub_slope);
        let mut predictor = predictor;
        let mut iterations = 0;
        let mut last_residual = f64::NAN;
        for _ in 0..MAX_HUB_ITERATIONS {
            self.hub_end = Hub::free_end(start, h, secant.angle);
            let (inner, newton_residual) =
                self.solve_substep(h, v2, predictor)
                    .map_err(|refusal| match refusal {
                        Refusal::Newton {
                            residual,
                            iterations: more,
                        } => Refusal::Newton {
                            residual,
                            iterations: iterations + more,
                        },
                        other => other,
                    })?;
            iterations += inner;
            last_residual = newton_residual;
            predictor = Predictor::Current;
            let (torque, torque_scale) = self.hub_torque_impulse(v2, h);
            let balance = inertia * (self.hub_end.rate - start.rate) + torque;
            if !balance.is_finite() {
                break;
            }
            // The torque is known to the accuracy of the beam's solve: the
            // Newton tolerance of the terms it is made of.
            let allowed = tolerance.max(self.params.solver.newton_tolerance * torque_scale);
            if let Some(slope) = secant.converged(balance, allowed) {
                self.hub_slope = slope;
                return Ok((iterations, newton_residual));
            }
        }
        Err(Refusal::Newton {
            residual: last_residual,
            iterations,
        })
    }

    /// The torque impulse about the hub axis of the clamp on the beam over
    /// the sub-step just solved, `J_theta + q0_bar x J_xy` with `J` the
    /// clamp's impulse (module docs) and `q0_bar` the midpoint of the
    /// root's positions (the lever arm that makes the hub's and the beam's
    /// angular momenta change by opposite amounts).
    /// The clamp's impulse over the sub-step just solved (module docs): the
    /// end state's kinematic root momentum `root` minus the root row's
    /// `p2` and residual.
    fn clamp_impulse(&self, root: &[f64; 3]) -> [f64; 3] {
        std::array::from_fn(|k| root[k] - self.p2[k] - self.root_residual[k])
    }

    /// Returns the torque impulse and the scale of the terms it is made of.
    fn hub_torque_impulse(&mut self, v2: f64, h: f64) -> (f64, f64) {
        let l2 = self.length + 0.5 * h * (self.speed + v2);
        let g2 = self.grid_at(l2, v2);
        self.kinematics2.observe(
            &self.q2,
            &self.p2,
            &g2,
            &self.density,
            1,
            self.hub.root_velocity(self.hub_end),
        );
        let root = self.kinematics2.root_momentum(&self.q2, &g2, &self.density);
        let impulse = self.clamp_impulse(&root);
        let (x, y) = (
            0.5 * (self.q[0] + self.q2[0]),
            0.5 * (self.q[1] + self.q2[1]),
        );
        let term = |k: usize| root[k].abs() + self.p2[k].abs() + self.root_residual[k].abs();
        (
            impulse[2] + x * impulse[1] - y * impulse[0],
            term(2) + x.abs() * term(1) + y.abs() * term(0),
        )
    }

    /// Solves Eq. (43) for `q2` over a sub-step of length `h` ending at speed
    /// `v2`; on success `q2`, `p2` hold the converged step.
    fn solve_substep(
        &mut self,
        h: f64,
        v2: f64,
        predictor: Predictor,
    ) -> Result<(u32, f64), Refusal> {
        let first = self.first_free_node();
        let (l1, v1) = (self.length, if self.released { 0.0 } else { self.speed });
        let v2 = if self.released { 0.0 } else { v2 };
        let l2 = l1 + 0.5 * h * (v1 + v2);
        let mid = self.grid_at(0.5 * (l1 + l2), 0.5 * (v1 + v2));

        // Predictor: linear extrapolation of the last step, or the start.
        let ratio = match predictor {
            Predictor::Extrapolate if self.prev_h > 0.0 => h / self.prev_h,
            _ => 0.0,
        };
        if predictor != Predictor::Current {
            for i in 0..self.q.len() {
                self.q2[i] = self.q[i] + ratio * (self.q[i] - self.q_prev[i]);
            }
        }
        if first == 1 {
            // The clamped root sits where the hub puts it.
            let root = self.hub.root_pose(self.hub_end);
            self.q2[..3].copy_from_slice(&root);
        }

        // The grid of the sub-step, hence its kinetic coefficients, the
        // root's drag and the stress weights, stays the same through the
        // Newton iterations.
        let chi = self.params.solver.high_frequency_dissipation;
        ElementKinetics::of_grid(&mut self.kinetics, h, &mid, 0.5 * (1.0 + chi));
        self.prepare_root_drag(mid.element_length());
        let n = self.elements as f64;
        let weights = StressWeights::new(
            self.stress_damping_time(h),
            h,
            [l1 / n, mid.element_length(), l2 / n],
        );

        let tol = self.params.solver.newton_tolerance;
        let max_iter = self.params.solver.max_newton_iterations;
        // The size of the state: positions far from the origin (a beam that
        // has fallen for minutes) carry a round-off of their own size.
        let reach = self.q.chunks_exact(3).fold(0.0f64, |acc, node| {
            max_into(acc, node[0].abs().max(node[1].abs()))
        });
        let length_scale = self.params.deployment.max_length.max(reach);
        let newton_failed = |residual, iterations| Refusal::Newton {
            residual,
            iterations,
        };
        let mut residual = self.assemble(h, &mid, weights, first, length_scale, true);
        let mut iterations = 0;
        loop {
            if !residual.is_finite() || iterations >= max_iter {
                return Err(newton_failed(residual, iterations));
            }
            // Solve E delta = -r (the assembly has left -r in `r`, for the
            // block Thomas solve already forward-eliminated).
            if self.solve_assembled(first).is_err() {
                return Err(newton_failed(f64::NAN, iterations));
            }
            let increment = self.apply_newton_increment(first, length_scale);
            iterations += 1;
            // The tangent is needed only if there is a next iteration. An
            // increment above the tolerance guarantees one; otherwise the
            // residual alone decides, and in the rare case that it is not
            // yet small enough the tangent is assembled afterwards (the
            // force is computed by the same expressions either way, so the
            // iterates are unchanged).
            let needs_tangent = (increment > tol || increment.is_nan()) && iterations < max_iter;
            residual = self.assemble(h, &mid, weights, first, length_scale, needs_tangent);
            if residual <= tol && increment <= tol {
                return Ok((iterations, residual));
            }
            if !increment.is_finite() {
                return Err(newton_failed(f64::NAN, iterations));
            }
            if !needs_tangent && iterations < max_iter && residual.is_finite() {
                self.assemble(h, &mid, weights, first, length_scale, true);
            }
        }
    }

    /// Adds the Newton increment left in `r` to the free nodes of `q2`;
    /// returns its scaled size (positions over `length_scale`, angles as
    /// they are), NaN if any component is not finite.
    fn apply_newton_increment(&mut self, first: usize, length_scale: f64) -> f64 {
        let mut inc_pos: f64 = 0.0;
        let mut inc_rot: f64 = 0.0;
        let mut inc_sum: f64 = 0.0;
        let nodes = self.q2[3 * first..]
            .chunks_exact_mut(3)
            .zip(self.r[3 * first..].chunks_exact(3));
        for (q2, d) in nodes {
            for k in 0..3 {
                q2[k] += d[k];
            }
            inc_pos = max_into(max_into(inc_pos, d[0].abs()), d[1].abs());
            inc_rot = max_into(inc_rot, d[2].abs());
            inc_sum += d[0] + d[1] + d[2];
        }
        if inc_sum.is_finite() {
            max_into(inc_pos / length_scale, inc_rot)
        } else {
            f64::NAN
        }
    }

    /// The damping time of the step's stresses: `beam.damping_time`, plus
    /// `chi h / 2` of the high-frequency dissipation (module docs).
    fn stress_damping_time(&self, h: f64) -> f64 {
        let chi = self.params.solver.high_frequency_dissipation;
        if chi > 0.0 {
            self.params.beam.damping_time + 0.5 * chi * h
        } else {
            self.params.beam.damping_time
        }
    }

    /// Assembles the residual `r` of Eq. (43) and `p2` (Eq. 44) at the
    /// current iterate `q2` and, with `with_jacobian`, hands the tangent `E`
    /// to the linear solver (with `chi > 0` in free flight with the
    /// projection of (P1)-(P4), on a free hub with (P6), module docs).
    /// Returns the scaled residual norm over the free dofs: translational
    /// and rotational rows are scaled separately by the largest of the
    /// terms that make them up.
    #[allow(clippy::too_many_arguments)]
    fn assemble(
        &mut self,
        h: f64,
        mid: &GridInstant,
        weights: StressWeights,
        first: usize,
        length_scale: f64,
        with_jacobian: bool,
    ) -> f64 {
        let l = mid.element_length();
        let chi = self.params.solver.high_frequency_dissipation;
        self.projection.active = false;
        let rigid = if chi > 0.0 && (self.released || self.hub.free_inertia.is_some()) {
            Some(self.rigid_motions(l))
        } else {
            None
        };
        let ProjectionWork {
            m1dq,
            mass,
            u,
            c,
            active,
            rank,
            drag,
            ..
        } = &mut self.projection;
        let drag = if rigid.is_some_and(|r| r.about_axis) {
            &drag[..]
        } else {
            &[]
        };
        let mut system = StepSystem {
            q1: &self.q,
            q2: &self.q2,
            p1: &self.p,
            kinetics: &self.kinetics,
            shapes1: &self.shapes,
            stiffness: &self.stiffness,
            weights,
            density: &self.density,
            gravity_node: self.gravity * (self.density[0] * 0.5 * l),
            tip: self.tip.map(|inertia| TipLoad {
                inertia,
                weight: self.gravity * inertia[0],
            }),
            element_length: l,
            h,
            theta_h: 0.5 * (1.0 + chi) * h,
            half_chi: 0.5 * chi,
            first,
            drag,
            projection: None,
        };
        let (r, p2) = (&mut self.r[..], &mut self.p2[..]);
        let assembled = if let Some(rigid) = rigid {
            // (P2), (P6): beta and t from a residual pass (b does not
            // depend on them), then the projected pass.
            let first_pass = system.assemble(r, p2, &mut NoTangent);
            *rank = if rigid.about_axis { 1 } else { 3 };
            let (beta, translation, rotation_scale) = projection_rates(&first_pass, rigid, chi);
            system.projection = Some(Projection {
                m1dq: &m1dq[..],
                mass: &mass[..],
                centre: rigid.centre,
                translation,
                beta,
                about_axis: rigid.about_axis,
                root_step: rigid.root_step,
            });
            let dofs = m1dq.len();
            projection_columns(u, m1dq, mass, rigid, rotation_scale, chi);
            c.fill(0.0);
            let low_rank = &mut LowRank { u, c, dofs };
            *active = with_jacobian;
            match (with_jacobian, &mut self.linear) {
                (false, _) => system.assemble_projected(r, p2, &mut NoTangent, low_rank),
                (true, LinearSolver::BlockThomas(thomas)) => {
                    thomas.begin(first);
                    system.assemble_projected(r, p2, thomas, low_rank)
                }
                #[cfg(feature = "faer-lu")]
                (true, LinearSolver::FaerSparseLu(_, blocks)) => {
                    system.assemble_projected(r, p2, blocks, low_rank)
                }
            }
        } else {
            match (with_jacobian, &mut self.linear) {
                (false, _) => system.assemble(r, p2, &mut NoTangent),
                (true, LinearSolver::BlockThomas(thomas)) => {
                    thomas.begin(first);
                    system.assemble(r, p2, thomas)
                }
                #[cfg(feature = "faer-lu")]
                (true, LinearSolver::FaerSparseLu(_, blocks)) => system.assemble(r, p2, blocks),
            }
        };
        self.root_residual = assembled.root_residual;
        self.scaled_norm(&assembled, h, l, first, length_scale)
    }

    /// `M1 dq` of the iterate's translations and the lumped masses into the
    /// projection's workspace (elements of length `l`, the tip body's mass
    /// on the tip), and the mass and the centre of mass's step (module
    /// docs, (P2)).
    fn rigid_motions(&mut self, l: f64) -> RigidMotions {
        // On a free hub (not released) the projection is about the hub
        // axis, of the free nodes' increments relative to the root's drag,
        // `dq'_j = dq_j - s_j dq_0` (`dq'_0 = 0`; module docs, (P6)).
        let about_axis = !self.released;
        let ProjectionWork {
            m1dq, mass, drag, ..
        } = &mut self.projection;
        m1dq.fill(0.0);
        mass.fill(0.0);
        let mu = self.density[0];
        let (l3, l6) = (mu * l / 3.0, mu * l / 6.0);
        let (q, q2) = (&self.q, &self.q2);
        let root_step = Vector2::new(q2[0] - q[0], q2[1] - q[1]);
        let dq = |i: usize| {
            let step = q2[i] - q[i];
            if about_axis && i % 3 < 2 {
                step - drag[i / 3] * root_step[i % 3]
            } else {
                step
            }
        };
        for e in 0..self.elements {
            for k in 0..2 {
                let (a, b) = (dq(3 * e + k), dq(3 * e + 3 + k));
                m1dq[3 * e + k] += l3 * a + l6 * b;
                m1dq[3 * e + 3 + k] += l6 * a + l3 * b;
            }
            mass[e] += 0.5 * mu * l;
            mass[e + 1] += 0.5 * mu * l;
        }
        if let Some(inertia) = self.tip {
            let n = self.elements;
            for k in 0..2 {
                m1dq[3 * n + k] += inertia[0] * dq(3 * n + k);
            }
            mass[n] += inertia[0];
        }
        let total_mass: f64 = mass.iter().sum();
        let mut centre = Vector2::zeros();
        if !about_axis {
            for (i, m) in mass.iter().enumerate() {
                centre += Vector2::new(dq(3 * i), dq(3 * i + 1)) * *m;
            }
            centre /= total_mass;
        }
        let relative = |i: usize| Vector2::new(dq(3 * i), dq(3 * i + 1)) - centre;
        let rotation_norm = (0..=self.elements)
            .map(|i| {
                let v = Vector2::new(m1dq[3 * i], m1dq[3 * i + 1]) - centre * mass[i];
                relative(i).dot(&v)
            })
            .sum();
        RigidMotions {
            total_mass,
            centre,
            rotation_norm,
            about_axis,
            root_step: if about_axis {
                root_step
            } else {
                Vector2::zeros()
            },
        }
    }

    /// The root's drag of the sub-step on elements of length `l`, where
    /// (P6) projects about the hub axis (a free hub, not released, with
    /// `chi > 0`); the projection's assemblies and the audit read it.
    fn prepare_root_drag(&mut self, l: f64) {
        let chi = self.params.solver.high_frequency_dissipation;
        if chi > 0.0 && !self.released && self.hub.free_inertia.is_some() {
            self.root_drag(l);
        }
    }

    /// The free grid velocities' response to a unit root velocity on the
    /// midpoint grid of elements of length `l`, `s = -M1_ff^-1 M1_f0` of
    /// the translations (the tip body's mass on the tip's diagonal), into
    /// the projection's `drag` with `s_0 = 1` (module docs, (P6)); the
    /// Thomas algorithm on the tridiagonal `M1_ff`.
    fn root_drag(&mut self, l: f64) {
        let ProjectionWork { drag, scratch, .. } = &mut self.projection;
        let n = self.elements;
        let mu = self.density[0];
        let (same, off) = (mu * l / 3.0, mu * l / 6.0);
        let tip = self.tip.map_or(0.0, |inertia| inertia[0]);
        let diagonal = |i: usize| if i == n { same + tip } else { 2.0 * same };
        // Forward: scratch holds the eliminated superdiagonal, drag the
        // eliminated right-hand side (-M1_f0 = -off e_1).
        let mut previous = (0.0, 0.0);
        for i in 1..=n {
            let rhs = if i == 1 { -off } else { 0.0 };
            let pivot = diagonal(i) - off * previous.0;
            let upper = if i < n { off / pivot } else { 0.0 };
            let value = (rhs - off * previous.1) / pivot;
            (scratch[i], drag[i]) = (upper, value);
            previous = (upper, value);
        }
        for i in (1..n).rev() {
            drag[i] -= scratch[i] * drag[i + 1];
        }
        drag[0] = 1.0;
    }

    /// The residual norm of an assembly, scaled (see [`Self::assemble`]).
    fn scaled_norm(
        &self,
        assembled: &Assembled,
        h: f64,
        l: f64,
        first: usize,
        length_scale: f64,
    ) -> f64 {
        let (norm, mut scale) = (assembled.norm, assembled.scale);
        let inv_h = 1.0 / h;
        let beam = &self.params.beam;
        let roundoff = 64.0 * f64::EPSILON / self.params.solver.newton_tolerance;
        let stiffness_time = h + 2.0 * self.stress_damping_time(h);
        let force_floor =
            stiffness_time * beam.axial_stiffness.max(beam.shear_stiffness) * length_scale / l;
        let inertia_floor = self.density[0] * l * length_scale * inv_h;
        let floor = [
            roundoff * inertia_floor.max(force_floor),
            // Moments carry the force round-off times the element length.
            roundoff
                * (self.density[2] * l * inv_h)
                    .max(stiffness_time * beam.bending_stiffness / l)
                    .max(force_floor * l),
        ];
        if 3 * first < self.r.len() {
            scale[0] = scale[0].max(floor[0]);
            scale[1] = scale[1].max(floor[1]);
        }
        if norm.iter().any(|v| !v.is_finite()) {
            return f64::NAN;
        }
        (norm[0] / scale[0].max(f64::MIN_POSITIVE)).max(norm[1] / scale[1].max(f64::MIN_POSITIVE))
    }

    /// Solves the Newton system of the last assembly with the tangent; on
    /// return `r` holds the increment on the free nodes.
    fn solve_assembled(
        &mut self,
        #[cfg_attr(not(feature = "faer-lu"), allow(unused_variables))] first: usize,
    ) -> Result<(), SingularPivot> {
        let work = &mut self.projection;
        let dofs = self.r.len();
        match &mut self.linear {
            LinearSolver::BlockThomas(thomas) => {
                thomas.back_substitute(&mut self.r)?;
                if work.active {
                    for column in work.u.chunks_exact_mut(dofs).take(work.rank) {
                        thomas.back_substitute(column)?;
                    }
                }
            }
            #[cfg(feature = "faer-lu")]
            LinearSolver::FaerSparseLu(lu, blocks) => {
                lu.solve_in_place(blocks, first, &mut self.r)?;
                if work.active {
                    for column in work.u.chunks_exact_mut(dofs).take(work.rank) {
                        lu.solve_in_place(blocks, first, column)?;
                    }
                }
            }
        }
        if work.active {
            // (P4): Sherman-Morrison-Woodbury, x = x0 - Z (I + C^T Z)^-1
            // C^T x0 with x0 = E0'^-1 (-r), Z = E0'^-1 U (free flight: all
            // nodes).
            let dot = |x: &[f64], k: usize| {
                let c = &work.c[k * dofs..(k + 1) * dofs];
                x.iter().zip(c).map(|(x, c)| x * c).sum::<f64>()
            };
            let column = |l: usize| &work.u[l * dofs..(l + 1) * dofs];
            let capacitance =
                Matrix3::from_fn(|k, l| f64::from(u8::from(k == l)) + dot(column(l), k));
            let projected = Vector3::from_fn(|k, _| dot(&self.r, k));
            let factor = capacitance
                .try_inverse()
                .map(|inverse| inverse * projected)
                .filter(|t| t.iter().all(|x| x.is_finite()))
                .ok_or(SingularPivot { node: 0 })?;
            for (j, x) in self.r.iter_mut().enumerate() {
                *x -= (0..3)
                    .map(|l| work.u[l * dofs + j] * factor[l])
                    .sum::<f64>();
            }
        }
        Ok(())
    }

    /// The state after the last step.
    pub fn snapshot(&self) -> Snapshot {
        let mut s = Snapshot::default();
        self.write_snapshot(&mut s);
        s
    }

    /// Writes the state after the last step into `out`, reusing its buffers.
    pub fn write_snapshot(&self, out: &mut Snapshot) {
        let n = self.elements;
        let grid = self.grid();
        let l = grid.element_length();
        out.time = self.time;
        out.step = self.steps;
        self.write_drive(out);
        out.newton_iterations = self.last.newton_iterations;
        out.newton_residual = self.last.residual;
        out.nodes.clear();
        out.momenta.clear();
        for i in 0..=n {
            out.nodes.push(NodePose {
                x: self.q[3 * i],
                y: self.q[3 * i + 1],
                theta: self.q[3 * i + 2],
            });
            out.momenta.push(NodeMomentum {
                px: self.p[3 * i],
                py: self.p[3 * i + 1],
                ptheta: self.p[3 * i + 2],
            });
        }
        out.elements.clear();
        for shape in &self.shapes {
            let (axial_force, shear_force, bending_moment) =
                shape.strains(l).resultants(&self.stiffness);
            out.elements.push(ElementForces {
                axial_force,
                shear_force,
                bending_moment,
            });
        }
        out.energy = Energies {
            kinetic: self.energy.kinetic,
            strain: self.energy.strain,
            gravitational: self.energy.gravitational,
        };
        out.energy_balance = self.balance;
        out.reaction = self.reaction;
        let tip = out.nodes[n];
        let [vx, vy, omega] = self.kinematics.tip_velocity(&self.q, &grid);
        out.tip = TipState {
            x: tip.x,
            y: tip.y,
            theta: tip.theta,
            vx,
            vy,
            omega,
        };
    }
}

/// The run's characteristic energy, the floor of its energy scale (module
/// docs): `rhoA L (|g| L + V_max^2) + EI / L` at full length, plus the
/// kinetic energy of the beam turning rigidly at the hub's design rate,
/// plus the tip body's weight's work over the length and its kinetic
/// energy at the largest speeds of the run.
fn characteristic_energy(params: &Params, hub: &Hub, hub_state: HubState, g: f64) -> f64 {
    let (b, d) = (&params.beam, &params.deployment);
    let mut characteristic =
        b.mass_per_length * d.max_length * (g * d.max_length + d.max_speed * d.max_speed)
            + b.bending_stiffness / d.max_length;
    if hub.moving {
        let reach = hub.radius + d.max_length;
        let rate = hub.design_rate(hub_state);
        characteristic += b.mass_per_length * d.max_length * (reach * rate).powi(2);
    }
    if let Some([mass, _, inertia]) = params.tip.map(|t| t.planar_inertia()) {
        let reach = hub.radius + d.max_length;
        let rate = hub.design_rate(hub_state);
        characteristic += mass * (g * d.max_length + d.max_speed.powi(2) + (reach * rate).powi(2))
            + inertia * rate * rate;
    }
    characteristic
}

/// Refuses a state with an element stretched beyond any elastic state
/// ([`MAX_ELEMENT_STRETCH`] times the element length `l`; a NaN stretch is
/// the worst of all).
fn refuse_runaway(shapes: &[ElementShape], l: f64) -> Result<(), Refusal> {
    let mut worst = (0, 0.0f64);
    for (e, s) in shapes.iter().enumerate() {
        let stretch = s.chord.norm() / l;
        if stretch.is_nan() || stretch > worst.1 {
            worst = (e, stretch);
        }
    }
    if worst.1.is_nan() || worst.1 > MAX_ELEMENT_STRETCH {
        return Err(Refusal::Runaway {
            element: worst.0,
            stretch: worst.1,
        });
    }
    Ok(())
}

/// The shape of every element of `q`, directly.
fn exact_shapes(q: &[f64], shapes: &mut [ElementShape]) {
    for (e, shape) in shapes.iter_mut().enumerate() {
        let qe: &[f64; 6] = q[3 * e..3 * e + 6].try_into().unwrap();
        *shape = ElementShape::of(qe);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A released `paper-ex1-nu100` beam with the dissipation at `chi`, set
    /// bent (an arc of 1 rad), tumbling and drifting under gravity.
    fn tumbling(chi: f64) -> PlanarSimulation {
        let path =
            std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("config/paper-ex1-nu100.toml");
        let sets = [format!("solver.high_frequency_dissipation={chi}")];
        let params = crate::config::load(Some(&path), &sets).unwrap().params;
        let (m, rho_i) = (
            params.beam.mass_per_length,
            params.beam.rotary_inertia_per_length,
        );
        let mut sim = PlanarSimulation::new(params).unwrap();
        while !sim.released {
            sim.step().unwrap();
        }
        let (n, length) = (sim.elements, sim.length);
        let (mut q, mut p) = (vec![0.0; 3 * (n + 1)], vec![0.0; 3 * (n + 1)]);
        for i in 0..=n {
            let s = i as f64 / n as f64;
            let share = if i == 0 || i == n { 0.5 } else { 1.0 } * length / n as f64;
            let r = [length * s.sin(), length * (1.0 - s.cos())];
            q[3 * i..3 * i + 3].copy_from_slice(&[r[0], r[1], s]);
            p[3 * i..3 * i + 3].copy_from_slice(&[
                m * share * (0.3 - 2.0 * r[1]),
                m * share * (0.5 + 2.0 * r[0] + 0.05 * (3.0 * s).sin()),
                rho_i * share * 2.0,
            ]);
        }
        sim.set_state(&q, &p);
        sim
    }

    /// The largest miss, over `|r|`, of the Newton increment `x` (the
    /// solve of the assembled tangent, with or without its rank-3 part)
    /// against central differences of the residual along it, which must
    /// give `-r` back; at an unconverged iterate of a free-flight step.
    fn tangent_miss(sim: &mut PlanarSimulation, low_rank: bool) -> f64 {
        let h = sim.params.solver.time_step;
        // Free flight: all nodes free; on a free hub (P6) the root is
        // prescribed (moved by the perturbation below, held along `x`)
        // and the grid moves.
        let first = sim.first_free_node();
        let mid = sim.grid_at(sim.length, sim.speed);
        let chi = sim.params.solver.high_frequency_dissipation;
        ElementKinetics::of_grid(&mut sim.kinetics, h, &mid, 0.5 * (1.0 + chi));
        let l = mid.element_length();
        sim.prepare_root_drag(l);
        let weights = StressWeights::new(sim.stress_damping_time(h), h, [l, l, l]);
        let dofs = sim.q.len();
        for k in 0..dofs {
            sim.q2[k] = sim.q[k] + 1e-3 * ((k as f64) * 0.7).sin();
        }
        let base = sim.q2.clone();
        let residual = |sim: &mut PlanarSimulation, q2: &[f64]| {
            sim.q2.copy_from_slice(q2);
            sim.assemble(h, &mid, weights, first, 1.0, false);
            sim.r.clone()
        };
        let r0 = residual(sim, &base);
        sim.q2.copy_from_slice(&base);
        sim.assemble(h, &mid, weights, first, 1.0, true);
        sim.projection.active &= low_rank;
        sim.solve_assembled(first).unwrap();
        let mut x = sim.r.clone();
        x[..3 * first].fill(0.0);
        let size = x.iter().fold(0.0f64, |a, x| a.max(x.abs()));
        let eps = 1e-6 / size;
        let shifted = |sign: f64| -> Vec<f64> {
            base.iter()
                .zip(&x)
                .map(|(b, x)| b + sign * eps * x)
                .collect()
        };
        let (plus, minus) = (shifted(1.0), shifted(-1.0));
        let (rp, rm) = (residual(sim, &plus), residual(sim, &minus));
        let scale = r0[3 * first..].iter().fold(0.0f64, |a, r| a.max(r.abs()));
        (3 * first..dofs)
            .map(|k| ((rp[k] - rm[k]) / (2.0 * eps) + r0[k]).abs() / scale)
            .fold(0.0f64, f64::max)
    }

    /// `config/spinning-deploy.toml` (a free hub) with the dissipation at
    /// `chi`, deploying at `speed`, after 50 steps; `soft`: its axial and
    /// shear stiffness 1000 times lower (so that the central differences
    /// of the elastic force do not hide the kinetic terms' part).
    fn deploying_on_a_free_hub(chi: f64, speed: f64, soft: bool) -> PlanarSimulation {
        let path =
            std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("config/spinning-deploy.toml");
        let mut sets = vec![
            format!("solver.high_frequency_dissipation={chi}"),
            format!("deployment.speed={speed}"),
            format!("deployment.max_speed={speed}"),
        ];
        if soft {
            sets.push("beam.axial_stiffness=5.107e2".into());
            sets.push("beam.shear_stiffness=9.576e1".into());
        }
        let params = crate::config::load(Some(&path), &sets).unwrap().params;
        let mut sim = PlanarSimulation::new(params).unwrap();
        for _ in 0..50 {
            sim.step().unwrap();
        }
        assert!(!sim.released && sim.first_free_node() == 1);
        sim
    }

    /// The free hub's tangent (P6) against central differences of the
    /// residual, on the moving grid (its transport terms in the rank-one
    /// part's column): with the rank-one part the Newton increment
    /// reproduces the residual to the differences' own error (bounded by
    /// the conserving scheme's, chi = 0), without it it misses by orders
    /// of magnitude more.
    #[test]
    fn free_hub_tangent_matches_central_differences() {
        for (speed, soft) in [(0.1, false), (2.0, false), (2.0, true)] {
            let run = |chi| deploying_on_a_free_hub(chi, speed, soft);
            let conserving = tangent_miss(&mut run(0.0), false);
            for chi in [0.5, 1.0] {
                let with = tangent_miss(&mut run(chi), true);
                let without = tangent_miss(&mut run(chi), false);
                println!(
                    "V {speed}, soft {soft}, chi {chi}: tangent miss {with:.2e} with the \
                     rank-one part, {without:.2e} without, {conserving:.2e} at chi = 0"
                );
                assert!(
                    with <= 10.0 * conserving.max(1e-9),
                    "V {speed}, chi {chi}: {with:e} against {conserving:e}"
                );
                assert!(
                    without > 100.0 * with,
                    "V {speed}, chi {chi}: {without:e} against {with:e}"
                );
            }
        }
    }

    /// The projected free-flight tangent (P4) against central differences
    /// of the residual (an oracle independent of the hand-derived rank-3
    /// part): with the rank-3 part the Newton increment reproduces the
    /// residual to the differences' own error (the conserving scheme's
    /// check, chi = 0, bounds it), without it (the local terms only) it
    /// misses by orders of magnitude more.
    #[test]
    fn projected_free_flight_tangent_matches_central_differences() {
        let conserving = tangent_miss(&mut tumbling(0.0), false);
        for chi in [0.5, 1.0] {
            let with = tangent_miss(&mut tumbling(chi), true);
            let without = tangent_miss(&mut tumbling(chi), false);
            println!(
                "chi {chi}: tangent miss {with:.2e} with the rank-3 part, {without:.2e} \
                 without, {conserving:.2e} at chi = 0"
            );
            assert!(
                with <= 10.0 * conserving.max(1e-9),
                "chi {chi}: {with:e} against {conserving:e}"
            );
            assert!(
                without > 100.0 * with,
                "chi {chi}: {without:e} against {with:e}"
            );
        }
    }
}
