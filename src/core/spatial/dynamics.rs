//! The spatial rod's dynamics at a fixed length: an implicit time step that
//! conserves energy exactly and linear and angular momentum exactly (in
//! free flight; with the root clamped, energy), for the Simo-Reissner rod
//! of [`super::element`], the root either clamped (the guide exit) or free,
//! with optional Kelvin-Voigt damping whose dissipation the energy balance
//! books exactly.
//!
//! # Inertia (Eq. D1)
//!
//! Translations carry the consistent mass of the linear element, `M =
//! rhoA l [1/3 1/6; 1/6 1/3]` per element (the planar core's `M1` at a held
//! length), with the velocities `v_i` of the nodes; rotations carry a
//! lumped rigid body per node, body inertia `J_i = diag(rho J, rho I_y, rho
//! I_z) l_i` (`l_i` half the length of the node's elements), body angular
//! velocity `W_i`, spatial angular momentum `pi_i = R_i J_i W_i`:
//!
//! ```text
//!   T = 1/2 v^T M v + 1/2 sum_i W_i . J_i W_i,
//!   P = sum_i (M v)_i,        L = sum_i r_i x (M v)_i + pi_i.          (D1)
//! ```
//!
//! A consistent rotary inertia in 3-D would couple the angular velocities
//! of neighbouring nodes through their relative rotation; the lumped one
//! makes each node a rigid body, for which an exactly conserving update is
//! known (Simo & Wong 1991). It differs from the planar core's consistent
//! rotary inertia by `O(l^2)` in the rotary terms
//! (`tests/spatial_dynamics.rs` measures the difference).
//!
//! # The step (Eqs. D2-D4)
//!
//! The unknowns of a step of length `h` are, per node, the displacement
//! `dx_i = r_i2 - r_i1` and a Cayley rotation vector `tau_i` of the
//! spatial increment, `R_i2 = cay(tau_i) R_i1` (`cay(tau)` the rotation by
//! `2 atan(|tau|/2)` about `tau`; [`Quat::cayley`]). The velocity relations
//! are the midpoint rule, for rotations in the body frame,
//!
//! ```text
//!   dx_i = h (v_i1 + v_i2)/2,     R_i1^T tau_i = h (W_i1 + W_i2)/2,                 (D2)
//! ```
//!
//! and the balances, with the discrete internal force `g = (f_i, m_i)`
//! below and the nodal weights `F_i` (`rhoA g l_i`, consistent for the
//! linear element),
//!
//! ```text
//!   M (v_2 - v_1) = h (F - f),       pi_i2 - pi_i1 = -h m_i.                         (D3)
//! ```
//!
//! With `I_i1 = R_i1 J_i R_i1^T`, (D2) gives `pi_i2 = cay(tau_i) (2 I_i1
//! tau_i / h - pi_i1)`, so Newton solves for `(dx, tau)`
//!
//! ```text
//!   r_x = M (2 dx/h - 2 v_1)/h + f - F = 0,
//!   r_tau,i = (cay(tau_i) (2 I_i1 tau_i/h - pi_i1) - pi_i1)/h + m_i = 0,             (D4)
//! ```
//!
//! with the exact tangent: `d r_tau / d tau = (2 cay(tau) I_i1 / h -
//! [pi_i2]x A(tau)) / h`, `A(tau)` the Cayley differential
//! ([`super::rotation::cayley_spatial_differential`]), plus `dg/d(dx,
//! tau)` ([`super::discrete`]). The system is block tridiagonal in 6x6
//! blocks ([`super::linalg`]): the cost is linear in the elements, and all
//! storage is allocated in [`SpatialRod::new`].
//!
//! **Kinetic energy.** From (D2), `T_2 - T_1 = dx . M (v_2 - v_1)/h +
//! sum_i tau_i . (pi_i2 - pi_i1)/h` exactly: the translational part is the
//! midpoint rule's identity; for the rotations `T_i2 - T_i1 = (W_i2 -
//! W_i1) . J_i (W_i1 + W_i2)/2 = Theta_i . (J_i W_i2 - J_i W_i1)/h` with
//! `Theta_i = R_i1^T tau_i`, and `R_i2 Theta_i = R_i1 Theta_i = tau_i`
//! (the rotation `cay(tau_i)` leaves its axis fixed), so `Theta_i . J_i W_i2
//! = tau_i . pi_i2` (Simo & Wong 1991, with the Cayley map in place of the
//! exponential). Hence with (D3)
//!
//! ```text
//!   (T + V)_2 - (T + V)_1 = -sum_e g_e . v_e,       V = -sum_i F_i . r_i,             (D5)
//! ```
//!
//! `v_e = (dx_a, tau_a, dx_b, tau_b)` the element's unknowns.
//!
//! **Momenta.** `P_2 - P_1 = h (sum F - sum f)`, and, writing `rbar =
//! (r_1 + r_2)/2`, `L_2 - L_1 = sum_i rbar_i x (p_i2 - p_i1) + dx_i x (p_i1 +
//! p_i2)/2 + (pi_i2 - pi_i1)`; the middle sum is `sum_ij M_ij dx_i x dx_j /
//! h = 0` (`M` symmetric, scalar blocks), so `L_2 - L_1 = h sum_i rbar_i x
//! F_i - h sum_e (sum_nodes rbar x f + m)_e`.
//!
//! # The discrete internal force (Eqs. D6-D7)
//!
//! Energy is exact if `g_e . v_e = W_e2 - W_e1`, linear momentum if the
//! forces of `g_e` sum to zero, angular momentum if `sum rbar x f + m = 0`:
//! `g_e` must annihilate the six rigid increments at the midpoint
//! positions, the translations `(c, 0, c, 0)` and the rotations `(w x
//! rbar_a, w, w x rbar_b, w)`. These are exactly the increments of a rigid
//! motion in these unknowns: for `r_2 = Q r_1 + c'`, `R_2 = Q R_1`, `Q =
//! cay(tau)`, Cayley's identity `Q r - r = tau x (Q r + r)/2` gives `dx_i =
//! tau x rbar_i + c` with the same `c` at both nodes. (With the
//! exponential map instead, positions and rotations of a rigid increment
//! would turn by different parametrized amounts, `2 atan(|eps|/2)` against
//! `|eps|`, the planar core's obstruction, `core::element`; the Cayley
//! increment removes it.)
//!
//! The force is a discrete gradient in the sense of Gonzalez (J. Nonlinear
//! Sci. 6, 1996), made to respect the rigid increments. Let `R` be the
//! 12x6 matrix of the rigid increments at `rbar` (rotations about the
//! element's midpoint centre), `G = diag(I/l^2, I, I/l^2, I)` a metric that
//! makes translations and rotations commensurate, and `P = I - R (R^T G
//! R)^-1 R^T G` the `G`-orthogonal projection off them. With `g0 =
//! (g(s_1) + g(s_2))/2`, the mean of the continuous forces of
//! [`super::element`] at the two states,
//!
//! ```text
//!   g = P^T g0 + beta G P v,    beta = (W_2 - W_1 - g0 . P v) / (P v . G P v).       (D6)
//! ```
//!
//! Then `g . v = g0 . P v + beta (P v . G P v) = W_2 - W_1` exactly, and
//! `R^T g = R^T P^T g0 + beta (P R)^T G v = 0` (`P R = 0`, `R^T P^T = 0`):
//! all three conservation laws hold to round-off, for any size of step.
//! **Consistency.** Along the path `r = r_1 + s dx`, `R = cay(s tau) R_1`
//! the spatial angular velocity is `tau / (1 + s^2 |tau|^2/4)`, so `W_2 -
//! W_1 = g0 . v + O(|v|^3)` (the trapezoidal rule), and since both `W_2 -
//! W_1` and `g0 . v` vanish on the rigid increments, the numerator of
//! `beta` is `O(|P v| |v|^2)`: the correction is `O(|v|^2)`, `g` is the
//! continuous force at the midpoint to second order, and the scheme,
//! symmetric in the two states (swapping them flips `tau`, `v`, `W_2 -
//! W_1` and keeps `g`), is of second order (the frequency tests measure
//! it). Where `|P v|_G^2` is below `1e-28` (a rigid increment to
//! round-off) the ratio is not formed (`g = P^T g0`); its numerator is
//! then of the order of the round-off of `W_2 - W_1`.
//!
//! **Round-off (D6').** The ratio divides the rounding of `W_2 - W_1` by
//! `|P v|`, the step's deformation increment (of order `h`), so that
//! rounding, not Newton, set the floor of the residual (a damped rod's at
//! a few 1e-12 of its scale). Its source was the end state's chord: the
//! end positions `r + dx` are rounded to `eps |r|`, `|r|` the element's
//! distance from the origin, and their difference carried that rounding,
//! jumping with the iterate, into the strains. The element's force sees
//! the positions only through the chord, so the end state is taken with
//! the chord `d_1 + (dx_b - dx_a)` formed from the increments
//! ([`super::discrete::relative_end_state`]), and the energy change from
//! the strain increments, exactly in exact arithmetic (the energy is
//! quadratic in the strains),
//!
//! ```text
//!   W_2 - W_1 = l/2 ((Gamma_2 - Gamma_1) . C (Gamma_1 + Gamma_2)
//!                    + (K_2 - K_1) . D (K_1 + K_2)),                       (D6')
//! ```
//!
//! with no cancellation of two totals. What rounding is left is the
//! strains' own (absolute, `eps`: `R_m^T d / l - e1` and the quaternions),
//! times the stress: `eps l |S|` whatever the distance from the origin,
//! measured against a double-double evaluation in
//! [`super::discrete`]'s tests. (Rounding relative to `W_2 - W_1` itself
//! would need the increments of the midpoint frame and of the relative
//! rotation's logarithm formed from `tau_a`, `tau_b` too; not done.)
//!
//! (Simo, Tarnow & Doblare 1995 and Romero & Armero 2002 reach exact
//! energy with a strain operator that is linear in the increments; for the
//! relative-rotation interpolation of [`super::element`], whose curvature
//! is `log(R_a^T R_b)/l`, no such linear form is at hand, and (D6) gives
//! the same three properties for any objective element energy.)
//!
//! **The Jacobian (D7)** of `g` in `v` is exact: the element's closed-form
//! force and tangent at the end state give `dg(s_2)` along the exponential-map variation (the
//! consistent tangent of [`super`]) and `dW_2 = g(s_2) . A`, composed with
//! the Cayley differentials `A(tau_a)`, `A(tau_b)`; the projection and the
//! ratio are differentiated in closed form ([`super::discrete`], its Eqs.
//! J1-J6; the first-order dual numbers of the tests are its oracle).
//! Newton's quadratic convergence is measured by a test.
//!
//! # Kelvin-Voigt damping (Eq. D8)
//!
//! With `eta = damping_time > 0` the section stresses gain `eta diag(C, D)`
//! times the strain rate. Over a step, with the strains `E = (Gamma, K)`
//! of the two states, `dE = E_2 - E_1`, their derivatives `B_1`, `B_2` in
//! the unknowns (first-order duals of the strain functions of
//! [`super::element`]) and `B_m = (B_1 + B_2)/2`, the damping force is
//!
//! ```text
//!   g_d = l eta/h Bbar^T diag(C, D) dE,
//!   Bbar = B_m P + (dE - B_m P v) (G P v)^T / (P v . G P v),                         (D8)
//! ```
//!
//! a discrete strain operator with `Bbar v = dE` exactly and `Bbar R = 0`,
//! so that `g_d . v = D = l eta/h dE . diag(C, D) dE >= 0` exactly and the
//! damping force, too, sums to zero and has no moment about the midpoint:
//! the momenta stay conserved, and the energy balance is `E_2 - E_1 + D =
//! 0` (the audit books `D`, [`SpatialStepInfo::dissipated`]). For a linear
//! mode `B v` is `dE` and the force is `eta K (v_1 + v_2)/2`: the
//! trapezoidal rule of `x'' + eta omega^2 x' + omega^2 x = 0`, damping
//! ratio `eta omega / 2` as in the planar core (`tests/spatial_dynamics.rs`
//! measures the decay per step against that rule's). The Jacobian of `g_d`
//! carries every derivative except that of `B_2` (the second derivative of
//! the strains), a relative error of the order of the strain increment:
//! Newton then converges linearly at that rate (measured: residuals 1e-3,
//! 3e-8, 2e-12). The damped residual had a round-off floor of a few
//! 1e-12 of its scale, so damped runs asked `newton_tolerance` of 1e-10:
//! the rounding of the end positions in the strains, divided by the
//! deformation increment in the ratios of (D6) and (D8) (see (D6')). With
//! the chord formed from the increments a damped rod converges at 1e-12
//! (`tests/spatial_dynamics.rs`: the tumbling rod flying 200 m out,
//! residuals 1e-4, 3e-10, 2e-12, 4e-13 in a late step).
//!
//! # The energy audit, step control and errors
//!
//! After Newton has converged, the step computes `T + W + V` of the new
//! state from scratch and books `energy_residual = E_2 - E_1 + D`; a
//! sub-step whose residual exceeds `energy_tolerance` times the run's
//! energy scale (the largest `T + W + |V|` seen, at least `rhoA L |g| L +
//! max(D)/L`), whose Newton iteration does not converge (a non-finite
//! residual included), or whose tangent is singular, fails.
//!
//! A step that fails is retried from its start as 2, then 4, 8, ... equal
//! sub-steps of `time_step / 2^k`, at most [`MAX_STEP_CUTS`] = 10 times
//! (the smallest sub-step `time_step / 1024`, [`SpatialRod::min_time_step`],
//! the planar core's default `solver.min_time_step`); every sub-step is the
//! step above with `h` the sub-step, so each conserves energy and both
//! momenta exactly in free flight and is audited on its own.
//! [`SpatialStepInfo`] reports `cuts` (`k`) and `sub_steps` (`2^k`),
//! [`SpatialRod::cuts`] their sum over the run. Only when the sub-steps of
//! `time_step / 1024` fail too is the step refused, with the typed
//! [`SpatialDynamicsError`] of that last failure (its sub-step and the
//! minimum named), and the state, time and energy books are put back bit
//! for bit to where they were before the call.
//!
//! Unlike the planar core, which halves only the sub-step that failed and
//! doubles again after a success, a cut step here is always `2^k` equal
//! sub-steps from its start: the same computation, bit for bit, as `2^k`
//! steps of a rod whose `time_step` is the sub-step (the predictor, the
//! Newton floors and the audit depend only on the state and `h`, and
//! `time_step / 2^k` is exact); `tests/spatial_dynamics.rs` checks this.
//! The failed attempts' work is thrown away: at most `2^k - 1` longer
//! sub-steps for the `2^k` accepted, each failing attempt stopping at its
//! first failed sub-step.
//!
//! # Cost
//!
//! Each Newton iteration evaluates the closed-form force and tangent per
//! element at the end state ([`super::element`]), each step the force at
//! the start state, and the projections of (D6) and of the damping (D8)
//! with their Jacobians in closed form (Eqs. J1-J6 and K1-K3 of
//! [`super::discrete`]; the dual numbers are the tests' oracle) per
//! element: measured in `benches/spatial_step.rs` (the paper's example-1
//! beam held at full length, 24 elements, callgrind) at 16,376
//! instructions per element per Newton iteration against the planar
//! core's 1,952, 8.4 times (22,446 and 11.5 times damped), still above
//! issue 21's bound of 3. Of the 16,376, the discrete force is 9,910
//! (3,654 of it the element's force and tangent, 3,732 the projection's
//! Jacobian) and the block solve 3,074; the rest is the assembly, the
//! nodal bodies and the audit. The start strains of (D6') are formed once
//! per step (`prepare`), and the element matrices are added into the
//! block storage with their masses, without a 12x12 copy.
//!
//! # Not here
//!
//! The moving grid (deployment, retraction, the ends of travel, release,
//! a tip body) is [`super::deploy`], which reuses this step's nodal rigid
//! bodies ([`nodal_rigid_body`]) and discrete force. A turning hub and the
//! high-frequency dissipation are in neither. `core::Simulation` runs the
//! deploying rod as its spatial model; this fixed-length step is run by
//! the tests and benches.

use nalgebra::{Matrix3, SVector, Vector3};

use super::discrete::{discrete_force_from_strains, KelvinVoigt, N};
use super::element::{force_energy_and_strains, ElementState, SpatialSection};
use super::linalg::SpatialTridiagonal;
use super::rotation::{cayley_spatial_differential, Quat};

/// The root of the rod.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SpatialRoot {
    /// Position and rotation held where the rod starts (the guide exit).
    Clamped,
    /// Both ends free (free flight).
    Free,
}

/// A uniform spatial rod of fixed length and the settings of its time step.
#[derive(Debug, Clone, PartialEq)]
pub struct SpatialDynamicsProblem {
    pub section: SpatialSection,
    /// rhoA [kg/m].
    pub mass_per_length: f64,
    /// `[rho J, rho I_y, rho I_z]` about the section axes [kg m].
    pub rotary_inertia_per_length: [f64; 3],
    /// \[m\]
    pub length: f64,
    pub elements: usize,
    pub root: SpatialRoot,
    /// [m/s^2]
    pub gravity: [f64; 3],
    /// Kelvin-Voigt damping time `eta` \[s\] (`beam.damping_time`; 0: none):
    /// the section stresses gain `eta diag(C, D)` times the strain rate.
    pub damping_time: f64,
    /// \[s\]
    pub time_step: f64,
    /// Relative Newton tolerance on residual and increment.
    pub newton_tolerance: f64,
    pub max_newton_iterations: u32,
    /// The largest energy-balance residual of a step accepted, relative to
    /// the energy scale.
    pub energy_tolerance: f64,
}

/// Position, orientation and velocities of one node.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SpatialNodeState {
    /// \[m\]
    pub position: [f64; 3],
    /// Unit quaternion `[w, x, y, z]` of the section's rotation.
    pub rotation: [f64; 4],
    /// [m/s]
    pub velocity: [f64; 3],
    /// Spatial angular velocity `R W` [rad/s].
    pub angular_velocity: [f64; 3],
}

/// The energies of a state \[J\].
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct SpatialEnergies {
    pub kinetic: f64,
    pub strain: f64,
    /// `-sum F_i . r_i`.
    pub gravity: f64,
}

impl SpatialEnergies {
    pub fn total(&self) -> f64 {
        self.kinetic + self.strain + self.gravity
    }
}

/// What one step did.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct SpatialStepInfo {
    /// Newton iterations, summed over the sub-steps accepted.
    pub newton_iterations: u32,
    /// The scaled residual of the last Newton iteration.
    pub residual: f64,
    /// `E_2 - E_1 + D` of the step \[J\], summed over its sub-steps (zero
    /// in exact arithmetic).
    pub energy_residual: f64,
    /// `D`, the energy the Kelvin-Voigt damping dissipated in the step \[J\].
    pub dissipated: f64,
    /// The scaled residual before each of the first
    /// [`RESIDUAL_HISTORY`] Newton updates of the last sub-step (0 beyond
    /// its last).
    pub residual_history: [f64; RESIDUAL_HISTORY],
    /// Equal sub-steps the step was taken in, `2^cuts`.
    pub sub_steps: u32,
    /// Times the step was halved before its sub-steps all passed.
    pub cuts: u32,
}

/// The most times a step is halved: its smallest sub-step is `time_step /
/// 1024`, as the planar core's default `solver.min_time_step`.
pub const MAX_STEP_CUTS: u32 = 10;

/// How many of a step's Newton residuals [`SpatialStepInfo`] keeps.
pub const RESIDUAL_HISTORY: usize = 8;

/// A problem that cannot be set up, or a step that was refused.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SpatialDynamicsError {
    #[error("spatial rod: {what} = {value} refused; accepted: {accepted}")]
    Invalid {
        what: &'static str,
        value: String,
        accepted: &'static str,
    },
    /// A value the planar model's validation refuses too (the `[base]`),
    /// with its message naming the key.
    #[error("spatial rod: {0}")]
    Parameter(#[from] crate::core::params::ParamError),
    #[error(
        "spatial rod: Newton-Raphson did not converge at t = {time:.6} s: scaled residual \
         {residual:.3e} after {iterations} iterations with the sub-step cut to {sub_step:.3e} s \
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
        "spatial rod: the energy balance does not close at t = {time:.6} s: residual \
         {residual:.3e} J against {allowed:.3e} J allowed (energy_tolerance times the energy \
         scale) with the sub-step cut to {sub_step:.3e} s (minimum {min_step:.3e} s)"
    )]
    EnergyBalance {
        time: f64,
        residual: f64,
        allowed: f64,
        sub_step: f64,
        min_step: f64,
    },
    #[error(
        "spatial rod: singular tangent at node {node}, t = {time:.6} s, with the sub-step cut \
         to {sub_step:.3e} s (minimum {min_step:.3e} s)"
    )]
    SingularTangent {
        time: f64,
        node: usize,
        sub_step: f64,
        min_step: f64,
    },
}

/// The rod and its time step; all storage is allocated in [`Self::new`].
#[derive(Debug, Clone)]
pub struct SpatialRod {
    problem: SpatialDynamicsProblem,
    l: f64,
    /// Body inertia of each node (diagonal).
    node_inertia: Vec<[f64; 3]>,
    r: Vec<[f64; 3]>,
    q: Vec<Quat<f64>>,
    v: Vec<[f64; 3]>,
    /// Body angular velocities.
    w: Vec<[f64; 3]>,
    time: f64,
    steps: u64,
    /// Cuts summed over the steps accepted.
    cuts: u64,
    energy_scale: f64,
    // Step workspace.
    /// The unknowns `(dx, tau)` per node.
    z: Vec<f64>,
    res: Vec<f64>,
    jac: SpatialTridiagonal,
    start_force: Vec<SVector<f64, N>>,
    /// The start state's strains `(Gamma, K)` per element (D6').
    start_strains: Vec<[f64; 6]>,
    /// The damping of each element over the step (empty without damping).
    damping: Vec<KelvinVoigt>,
    /// The energy dissipated by damping since the start [J].
    dissipated: f64,
    /// `I_i1` and `pi_i1`.
    spatial_inertia: Vec<Matrix3<f64>>,
    spin: Vec<Vector3<f64>>,
    /// The state at the start of a step, put back if it is refused.
    saved: SavedState,
}

impl SpatialRod {
    /// The rod straight along x at rest, root at the origin, section axes
    /// those of `boom_base`.
    pub fn new(problem: SpatialDynamicsProblem) -> Result<Self, SpatialDynamicsError> {
        validate(&problem)?;
        let n = problem.elements;
        let l = problem.length / n as f64;
        let mut node_inertia = vec![[0.0; 3]; n + 1];
        for e in 0..n {
            for node in [e, e + 1] {
                for (j, rho) in node_inertia[node]
                    .iter_mut()
                    .zip(problem.rotary_inertia_per_length)
                {
                    *j += 0.5 * l * rho;
                }
            }
        }
        let s = &problem.section;
        let stiffest = s.torsion.max(s.bending_y).max(s.bending_z);
        let energy_scale = problem.mass_per_length
            * problem.length
            * problem.length
            * problem.gravity.iter().fold(0.0f64, |a, g| a.max(g.abs()))
            + stiffest / problem.length;
        Ok(Self {
            l,
            node_inertia,
            r: (0..=n).map(|i| [i as f64 * l, 0.0, 0.0]).collect(),
            q: vec![Quat::identity(); n + 1],
            v: vec![[0.0; 3]; n + 1],
            w: vec![[0.0; 3]; n + 1],
            time: 0.0,
            steps: 0,
            cuts: 0,
            energy_scale,
            z: vec![0.0; 6 * (n + 1)],
            res: vec![0.0; 6 * (n + 1)],
            jac: SpatialTridiagonal::new(n + 1),
            start_force: vec![SVector::zeros(); n],
            start_strains: vec![[0.0; 6]; n],
            damping: KelvinVoigt::buffers(n, problem.damping_time),
            dissipated: 0.0,
            spatial_inertia: vec![Matrix3::zeros(); n + 1],
            spin: vec![Vector3::zeros(); n + 1],
            saved: SavedState {
                r: vec![[0.0; 3]; n + 1],
                q: vec![Quat::identity(); n + 1],
                v: vec![[0.0; 3]; n + 1],
                w: vec![[0.0; 3]; n + 1],
            },
            problem,
        })
    }

    pub fn problem(&self) -> &SpatialDynamicsProblem {
        &self.problem
    }

    pub fn time(&self) -> f64 {
        self.time
    }

    pub fn steps(&self) -> u64 {
        self.steps
    }

    /// Sets every node's state (root first). With a clamped root the
    /// root's velocities must be zero.
    pub fn set_state(&mut self, nodes: &[SpatialNodeState]) -> Result<(), SpatialDynamicsError> {
        if nodes.len() != self.r.len() {
            return Err(SpatialDynamicsError::Invalid {
                what: "the number of node states",
                value: nodes.len().to_string(),
                accepted: "elements + 1",
            });
        }
        if self.problem.root == SpatialRoot::Clamped {
            let root = &nodes[0];
            if root
                .velocity
                .iter()
                .chain(&root.angular_velocity)
                .any(|x| *x != 0.0)
            {
                return Err(SpatialDynamicsError::Invalid {
                    what: "the clamped root's velocity",
                    value: format!("{:?} {:?}", root.velocity, root.angular_velocity),
                    accepted: "zero",
                });
            }
        }
        for (i, s) in nodes.iter().enumerate() {
            let all = s.position.iter().chain(&s.rotation).chain(&s.velocity);
            if !all.chain(&s.angular_velocity).all(|x| x.is_finite()) {
                return Err(SpatialDynamicsError::Invalid {
                    what: "a node state",
                    value: format!("node {i}: {s:?}"),
                    accepted: "finite numbers",
                });
            }
            let [qw, qx, qy, qz] = s.rotation;
            let q = Quat {
                w: qw,
                v: [qx, qy, qz],
            };
            if (qw * qw + qx * qx + qy * qy + qz * qz).sqrt() < 0.5 {
                return Err(SpatialDynamicsError::Invalid {
                    what: "a node rotation",
                    value: format!("node {i}: {:?}", s.rotation),
                    accepted: "a unit quaternion [w, x, y, z]",
                });
            }
            self.r[i] = s.position;
            self.q[i] = q.normalized();
            self.v[i] = s.velocity;
            self.w[i] = self.q[i].rotate_back(&s.angular_velocity);
        }
        Ok(())
    }

    /// The state of node `i`.
    pub fn node(&self, i: usize) -> SpatialNodeState {
        SpatialNodeState {
            position: self.r[i],
            rotation: self.q[i].with_positive_scalar().to_array(),
            velocity: self.v[i],
            angular_velocity: self.q[i].rotate(&self.w[i]),
        }
    }

    pub fn nodes(&self) -> usize {
        self.r.len()
    }

    fn element(&self, e: usize) -> ElementState {
        ElementState {
            ra: self.r[e],
            qa: self.q[e],
            rb: self.r[e + 1],
            qb: self.q[e + 1],
        }
    }

    /// The lumped weight of node `i` per unit density, `l_i`.
    fn node_length(&self, i: usize) -> f64 {
        let n = self.problem.elements;
        if i == 0 || i == n {
            0.5 * self.l
        } else {
            self.l
        }
    }

    /// `(M v)_i` per unit density.
    fn consistent(&self, x: &[[f64; 3]], i: usize) -> [f64; 3] {
        let n = self.problem.elements;
        let (l3, l6) = (self.l / 3.0, self.l / 6.0);
        let mut out = [0.0; 3];
        for k in 0..3 {
            let mut s = if i == 0 || i == n { l3 } else { 2.0 * l3 } * x[i][k];
            if i > 0 {
                s += l6 * x[i - 1][k];
            }
            if i < n {
                s += l6 * x[i + 1][k];
            }
            out[k] = s;
        }
        out
    }

    /// Kinetic, strain and gravitational energy of the state (Eq. D1).
    pub fn energies(&self) -> SpatialEnergies {
        let m = self.problem.mass_per_length;
        let mut kinetic = 0.0;
        let mut gravity = 0.0;
        for i in 0..self.r.len() {
            let p = self.consistent(&self.v, i);
            let (w, j) = (&self.w[i], &self.node_inertia[i]);
            kinetic += 0.5 * m * (0..3).map(|k| p[k] * self.v[i][k]).sum::<f64>();
            kinetic += 0.5 * (0..3).map(|k| j[k] * w[k] * w[k]).sum::<f64>();
            let weight = m * self.node_length(i);
            gravity -= weight
                * (0..3)
                    .map(|k| self.problem.gravity[k] * self.r[i][k])
                    .sum::<f64>();
        }
        let strain = (0..self.problem.elements)
            .map(|e| self.element(e).energy(&self.problem.section, self.l))
            .sum();
        SpatialEnergies {
            kinetic,
            strain,
            gravity,
        }
    }

    /// `P = sum (M v)_i` [kg m/s].
    pub fn linear_momentum(&self) -> [f64; 3] {
        let m = self.problem.mass_per_length;
        let mut p = [0.0; 3];
        for i in 0..self.r.len() {
            let pi = self.consistent(&self.v, i);
            for k in 0..3 {
                p[k] += m * pi[k];
            }
        }
        p
    }

    /// `L = sum r_i x (M v)_i + R_i J_i W_i` about the origin [kg m^2/s].
    pub fn angular_momentum(&self) -> [f64; 3] {
        let m = self.problem.mass_per_length;
        let mut out = Vector3::zeros();
        for i in 0..self.r.len() {
            let p = Vector3::from(self.consistent(&self.v, i)) * m;
            out += Vector3::from(self.r[i]).cross(&p);
            let (w, j) = (&self.w[i], &self.node_inertia[i]);
            out += Vector3::from(self.q[i].rotate(&[0, 1, 2].map(|k| j[k] * w[k])));
        }
        out.into()
    }

    fn first_free(&self) -> usize {
        match self.problem.root {
            SpatialRoot::Clamped => 1,
            SpatialRoot::Free => 0,
        }
    }

    /// The smallest sub-step the step control cuts down to, `time_step /
    /// 2^MAX_STEP_CUTS` \[s\].
    pub fn min_time_step(&self) -> f64 {
        self.problem.time_step / f64::from(1u32 << MAX_STEP_CUTS)
    }

    /// The times a step was cut (halved) since the start, summed over the
    /// steps accepted.
    pub fn cuts(&self) -> u64 {
        self.cuts
    }

    /// One time step of `time_step` (Eqs. D2-D4), cut into 2, 4, ...
    /// equal sub-steps while a sub-step fails (Newton, a singular tangent
    /// or the energy audit), at most [`MAX_STEP_CUTS`] times; refused with
    /// the last sub-step's error and the state, time and energy books as
    /// they were before the call.
    pub fn step(&mut self) -> Result<SpatialStepInfo, SpatialDynamicsError> {
        self.save();
        let (time, energy_scale, dissipated) = (self.time, self.energy_scale, self.dissipated);
        let mut cuts = 0;
        loop {
            let sub_steps = 1u32 << cuts;
            let h = self.problem.time_step / f64::from(sub_steps);
            match self.sub_steps(h, sub_steps) {
                Ok(mut info) => {
                    info.cuts = cuts;
                    self.time = time + self.problem.time_step;
                    self.steps += 1;
                    self.cuts += u64::from(cuts);
                    return Ok(info);
                }
                Err(error) => {
                    self.restore();
                    self.time = time;
                    self.energy_scale = energy_scale;
                    self.dissipated = dissipated;
                    if cuts == MAX_STEP_CUTS {
                        return Err(error);
                    }
                    cuts += 1;
                }
            }
        }
    }

    /// `count` sub-steps of `h`, each audited; stops at the first failure
    /// (the state is then part-way, for [`Self::restore`]).
    fn sub_steps(&mut self, h: f64, count: u32) -> Result<SpatialStepInfo, SpatialDynamicsError> {
        let mut info = SpatialStepInfo {
            sub_steps: count,
            ..Default::default()
        };
        for _ in 0..count {
            let (iterations, residual, energy_residual, dissipated) =
                self.sub_step(h, &mut info.residual_history)?;
            info.newton_iterations += iterations;
            info.residual = residual;
            info.energy_residual += energy_residual;
            info.dissipated += dissipated;
        }
        Ok(info)
    }

    /// One audited sub-step of `h`: Newton iterations, last scaled
    /// residual, energy residual and dissipation.
    fn sub_step(
        &mut self,
        h: f64,
        residual_history: &mut [f64; RESIDUAL_HISTORY],
    ) -> Result<(u32, f64, f64, f64), SpatialDynamicsError> {
        let before = self.energies();
        self.prepare(h);
        *residual_history = [0.0; RESIDUAL_HISTORY];
        let (iterations, residual) = self.newton(h, residual_history)?;
        let dissipated = self.dissipation();
        self.accept(h);
        let after = self.energies();
        let energy_residual = after.total() - before.total() + dissipated;
        let magnitude = after.kinetic + after.strain + after.gravity.abs();
        let scale = self.energy_scale.max(magnitude);
        let allowed = self.problem.energy_tolerance * scale;
        if energy_residual.is_nan() || energy_residual.abs() > allowed {
            return Err(SpatialDynamicsError::EnergyBalance {
                time: self.time,
                residual: energy_residual,
                allowed,
                sub_step: h,
                min_step: self.min_time_step(),
            });
        }
        self.energy_scale = scale;
        self.dissipated += dissipated;
        self.time += h;
        Ok((iterations, residual, energy_residual, dissipated))
    }

    /// The start state's element forces and energies, nodal inertias and
    /// spins, and the predictor `z = h (v, omega)`.
    fn prepare(&mut self, h: f64) {
        for e in 0..self.problem.elements {
            let (force, _, strains) =
                force_energy_and_strains(&self.problem.section, &self.element(e), self.l);
            self.start_force[e] = force;
            self.start_strains[e] = strains;
        }
        let weight = self.l * self.problem.damping_time / h;
        for e in 0..self.damping.len() {
            let start = self.element(e);
            self.damping[e] = KelvinVoigt::at_start(&self.problem.section, self.l, &start, weight);
        }
        let first = self.first_free();
        for i in 0..self.r.len() {
            let rot = self.q[i].matrix();
            let j = Matrix3::from_diagonal(&Vector3::from(self.node_inertia[i]));
            self.spatial_inertia[i] = rot * j * rot.transpose();
            let jw = [0, 1, 2].map(|k| self.node_inertia[i][k] * self.w[i][k]);
            self.spin[i] = Vector3::from(self.q[i].rotate(&jw));
            let omega = self.q[i].rotate(&self.w[i]);
            let free = if i >= first { h } else { 0.0 };
            for (k, (v, w)) in self.v[i].iter().zip(omega).enumerate() {
                self.z[6 * i + k] = free * v;
                self.z[6 * i + 3 + k] = free * w;
            }
        }
    }

    /// Newton on (D4); returns iterations and the last scaled residual.
    fn newton(
        &mut self,
        h: f64,
        history: &mut [f64; RESIDUAL_HISTORY],
    ) -> Result<(u32, f64), SpatialDynamicsError> {
        let tol = self.problem.newton_tolerance;
        let first = self.first_free();
        let length_scale = self.r.iter().fold(self.problem.length, |a, r| {
            a.max(r.iter().fold(0.0f64, |b, x| b.max(x.abs())))
        });
        let mut residual = f64::INFINITY;
        for iteration in 1..=self.problem.max_newton_iterations {
            residual = self.assemble(h);
            if let Some(slot) = history.get_mut(iteration as usize - 1) {
                *slot = residual;
            }
            if !residual.is_finite() {
                break;
            }
            for x in self.res.iter_mut() {
                *x = -*x;
            }
            if let Err(e) = self.jac.solve_in_place(first, &mut self.res) {
                return Err(SpatialDynamicsError::SingularTangent {
                    time: self.time,
                    node: e.node,
                    sub_step: h,
                    min_step: self.min_time_step(),
                });
            }
            let mut inc = 0.0f64;
            let mut sum = 0.0;
            for i in 6 * first..self.z.len() {
                let scale = if i % 6 < 3 { length_scale } else { 1.0 };
                inc = inc.max(self.res[i].abs() / scale);
                sum += self.res[i];
                self.z[i] += self.res[i];
            }
            if !sum.is_finite() {
                break;
            }
            if residual <= tol && inc <= tol {
                return Ok((iteration, residual));
            }
        }
        Err(SpatialDynamicsError::NewtonFailure {
            time: self.time,
            residual,
            iterations: self.problem.max_newton_iterations,
            sub_step: h,
            min_step: self.min_time_step(),
        })
    }

    /// The energy dissipated by damping since the start \[J\].
    pub fn dissipated_energy(&self) -> f64 {
        self.dissipated
    }

    /// `D = sum_e l eta/h dE . diag(C, D) dE` of the converged increments
    /// (Eq. D8), before they are accepted.
    fn dissipation(&self) -> f64 {
        self.damping
            .iter()
            .enumerate()
            .map(|(e, kv)| kv.dissipation(&self.element(e), &self.element_unknowns(e), self.l))
            .sum()
    }

    /// The increments of element `e`.
    fn element_unknowns(&self, e: usize) -> [f64; N] {
        std::array::from_fn(|k| self.z[6 * e + k])
    }

    /// Assembles the residual (D4) into `res` and its tangent into `jac`;
    /// returns the largest residual of the free nodes, translations and
    /// rotations each scaled by the largest of their terms.
    fn assemble(&mut self, h: f64) -> f64 {
        let (m, l) = (self.problem.mass_per_length, self.l);
        let first = self.first_free();
        self.jac.clear();
        self.res.fill(0.0);
        let mut scale = [0.0f64; 2];
        for e in 0..self.problem.elements {
            let inc = self.element_unknowns(e);
            let start = self.element(e);
            let d = discrete_force_from_strains(
                &self.problem.section,
                l,
                &start,
                &self.start_force[e],
                &self.start_strains[e],
                self.damping.get(e),
                &inc,
            );
            let (c3, c6) = (2.0 * m * l / (3.0 * h * h), m * l / (3.0 * h * h));
            self.jac.add_element_with_mass(e, &d.jacobian, c3, c6);
            for (node, other, off) in [(e, e + 1, 0usize), (e + 1, e, 6usize)] {
                for c in 0..3 {
                    let own = 2.0 * self.z[6 * node + c] / h - 2.0 * self.v[node][c];
                    let nb = 2.0 * self.z[6 * other + c] / h - 2.0 * self.v[other][c];
                    let inertia = m * l * (own / 3.0 + nb / 6.0) / h;
                    let weight = 0.5 * m * l * self.problem.gravity[c];
                    self.res[6 * node + c] += inertia + d.force[off + c] - weight;
                    if node >= first {
                        let terms = [
                            2.0 * m * l * self.z[6 * node + c] / (h * h),
                            2.0 * m * l * self.v[node][c] / h,
                            d.force[off + c],
                            weight,
                        ];
                        for t in terms {
                            scale[0] = scale[0].max(t.abs());
                        }
                    }
                    self.res[6 * node + 3 + c] += d.force[off + 3 + c];
                    if node >= first {
                        scale[1] = scale[1].max(d.force[off + 3 + c].abs());
                    }
                }
            }
        }
        self.assemble_rotations(h, first, &mut scale[1]);
        let newton = NewtonScale {
            section: &self.problem.section,
            element_length: l,
            elements: self.problem.length / l,
            tolerance: self.problem.newton_tolerance,
            damping_time: self.problem.damping_time,
            h,
        };
        newton.scaled_residual(&self.res, first, scale)
    }

    /// The nodal rigid bodies' part of (D4): `(pi_2 - pi_1)/h` into the
    /// rotation rows of `res` and its exact derivative into `jac`; `scale`
    /// grows to the largest of those terms.
    fn assemble_rotations(&mut self, h: f64, first: usize, scale: &mut f64) {
        for i in first..self.r.len() {
            let tau = [self.z[6 * i + 3], self.z[6 * i + 4], self.z[6 * i + 5]];
            let (spin2, jr) = nodal_rigid_body(&tau, &self.spatial_inertia[i], &self.spin[i], h);
            self.jac.add_rotation_block(i, &jr);
            for c in 0..3 {
                self.res[6 * i + 3 + c] += (spin2[c] - self.spin[i][c]) / h;
                *scale = scale.max(spin2[c].abs() / h).max(self.spin[i][c].abs() / h);
            }
        }
    }

    /// Keeps the state at the start of a step for [`Self::restore`].
    fn save(&mut self) {
        self.saved.r.copy_from_slice(&self.r);
        self.saved.q.copy_from_slice(&self.q);
        self.saved.v.copy_from_slice(&self.v);
        self.saved.w.copy_from_slice(&self.w);
    }

    /// Moves the converged increments into the state (D2).
    fn accept(&mut self, h: f64) {
        for i in self.first_free()..self.r.len() {
            let dx = [self.z[6 * i], self.z[6 * i + 1], self.z[6 * i + 2]];
            let tau = [self.z[6 * i + 3], self.z[6 * i + 4], self.z[6 * i + 5]];
            // Body: W2 = 2 R1^T tau / h - W1.
            let body = self.q[i].rotate_back(&tau);
            for k in 0..3 {
                self.r[i][k] += dx[k];
                self.v[i][k] = 2.0 * dx[k] / h - self.v[i][k];
                self.w[i][k] = 2.0 * body[k] / h - self.w[i][k];
            }
            self.q[i] = (Quat::cayley(&tau) * self.q[i]).normalized();
        }
    }

    /// Puts back the state [`Self::save`] kept, bit for bit.
    fn restore(&mut self) {
        self.r.copy_from_slice(&self.saved.r);
        self.q.copy_from_slice(&self.saved.q);
        self.v.copy_from_slice(&self.saved.v);
        self.w.copy_from_slice(&self.saved.w);
    }
}

/// A nodal rigid body's step (D4): with the Cayley increment `tau`, the
/// spatial inertia `I_1` and the angular momentum `pi_1` at the start,
/// the end momentum `pi_2 = cay(tau) (2 I_1 tau / h - pi_1)` and the exact
/// derivative of `(pi_2 - pi_1)/h` in `tau`.
pub(super) fn nodal_rigid_body(
    tau: &[f64; 3],
    inertia: &Matrix3<f64>,
    spin: &Vector3<f64>,
    h: f64,
) -> (Vector3<f64>, Matrix3<f64>) {
    let rot = Quat::cayley(tau).matrix();
    let a = 2.0 / h * (inertia * Vector3::from(*tau)) - spin;
    let spin2 = rot * a;
    let jr =
        (2.0 / h * rot * inertia - spin2.cross_matrix() * cayley_spatial_differential(tau)) / h;
    (spin2, jr)
}

/// What the scaled Newton residual of a step depends on.
pub(super) struct NewtonScale<'a> {
    pub section: &'a SpatialSection,
    pub element_length: f64,
    /// `L / l`.
    pub elements: f64,
    pub tolerance: f64,
    pub damping_time: f64,
    pub h: f64,
}

impl NewtonScale<'_> {
    /// The largest residual of the free nodes (`first..`) over its scale:
    /// `scale` holds the largest terms of the translation and rotation
    /// rows. Forces and moments are commensurate through the element
    /// length: each row's round-off is that of the larger of the two
    /// scales. The internal force carries a round-off of about `eps` times
    /// the stiffest section constant (the strains' absolute round-off is
    /// `eps`), the damping stress `eta/h` times that; as in the static
    /// solve, the scale is at least the level at which that round-off is
    /// `tol / 64` of it. NaN if any residual is not finite.
    pub fn scaled_residual(&self, res: &[f64], first: usize, scale: [f64; 2]) -> f64 {
        let (sec, l) = (self.section, self.element_length);
        let stiffest = sec
            .axial
            .max(sec.shear_y)
            .max(sec.shear_z)
            .max(sec.torsion.max(sec.bending_y).max(sec.bending_z) / l);
        let floor = 64.0 * f64::EPSILON / self.tolerance
            * self.elements
            * stiffest
            * (1.0 + self.damping_time / self.h);
        let scale = [
            scale[0].max(scale[1] / l).max(floor),
            scale[1].max(scale[0] * l).max(floor * l),
        ];
        let mut worst = 0.0f64;
        let mut sum = 0.0;
        for (i, r) in res.iter().enumerate().skip(6 * first) {
            worst = worst.max(r.abs() / scale[usize::from(i % 6 >= 3)]);
            sum += r;
        }
        if sum.is_finite() {
            worst
        } else {
            f64::NAN
        }
    }
}

/// A copy of the nodal state, allocated once.
#[derive(Debug, Clone)]
struct SavedState {
    r: Vec<[f64; 3]>,
    q: Vec<Quat<f64>>,
    v: Vec<[f64; 3]>,
    w: Vec<[f64; 3]>,
}

fn validate(p: &SpatialDynamicsProblem) -> Result<(), SpatialDynamicsError> {
    let positive = |what: &'static str, v: f64| {
        if v.is_finite() && v > 0.0 {
            Ok(())
        } else {
            Err(SpatialDynamicsError::Invalid {
                what,
                value: format!("{v:?}"),
                accepted: "a finite number > 0",
            })
        }
    };
    let s = &p.section;
    positive("section.axial", s.axial)?;
    positive("section.shear_y", s.shear_y)?;
    positive("section.shear_z", s.shear_z)?;
    positive("section.torsion", s.torsion)?;
    positive("section.bending_y", s.bending_y)?;
    positive("section.bending_z", s.bending_z)?;
    positive("mass_per_length", p.mass_per_length)?;
    for v in p.rotary_inertia_per_length {
        positive("rotary_inertia_per_length", v)?;
    }
    positive("length", p.length)?;
    positive("time_step", p.time_step)?;
    positive("newton_tolerance", p.newton_tolerance)?;
    positive("energy_tolerance", p.energy_tolerance)?;
    if !(p.damping_time.is_finite() && p.damping_time >= 0.0) {
        return Err(SpatialDynamicsError::Invalid {
            what: "damping_time",
            value: format!("{:?}", p.damping_time),
            accepted: "a finite number >= 0 [s]",
        });
    }
    if p.elements == 0 {
        return Err(SpatialDynamicsError::Invalid {
            what: "elements",
            value: "0".into(),
            accepted: "at least 1",
        });
    }
    if p.max_newton_iterations == 0 {
        return Err(SpatialDynamicsError::Invalid {
            what: "max_newton_iterations",
            value: "0".into(),
            accepted: "at least 1",
        });
    }
    if !p.gravity.iter().all(|g| g.is_finite()) {
        return Err(SpatialDynamicsError::Invalid {
            what: "gravity",
            value: format!("{:?}", p.gravity),
            accepted: "three finite numbers [m/s^2]",
        });
    }
    Ok(())
}
