//! The space-time finite-element integrator of Hamilton's law (paper Sec. IV).
//!
//! # Discrete equations
//!
//! Nodal values `q = (x_I, y_I, theta_I)` are inertial positions and section
//! angles at the moving grid nodes (see [`super::grid`]). Over a step
//! `[t1, t2]`, `h = t2 - t1`, they are interpolated bilinearly in space and
//! time (Eq. 28), so `q_dot = (q2 - q1) / h` along the grid and the midpoint
//! configuration is `q_bar = (q1 + q2) / 2`. Hamilton's law (Eq. 14) with the
//! kinetic energy `T = 1/2 q_dot^T M1 q_dot + q_dot^T M2 q + 1/2 q^T M3 q`
//! (Eqs. 23, 29, 31), the boundary terms with discrete momenta (Eqs. 33-35),
//! and one-point (midpoint) integration in time of the internal force, the
//! external force and the `M3` term (Eqs. 36, 41) gives, with
//!
//! ```text
//!   a = M1 q_dot + M2 q_bar                      (momentum of the step)
//!   b = M2^T q_dot + M3 q_bar - S_u(q_bar) + F_G (force of the step)
//! ```
//!
//! the pair
//!
//! ```text
//!   r(q2) = p1 - a + h/2 b = 0      (Eq. 43: solved for q2 by Newton)
//!   p2    = a + h/2 b = p1 + h b    (Eq. 44: explicit momentum update)
//! ```
//!
//! Written out, the coefficient matrices are
//! `A11 = M1/h - (M2 + M2^T)/2 + h/4 M3`, `A12 = -M1/h - M2/2 + M2^T/2 + h/4 M3`,
//! `A21 = -M1/h + M2/2 - M2^T/2 + h/4 M3`, `A22 = M1/h + (M2 + M2^T)/2 + h/4 M3`:
//! the structure of Eqs. (30a)-(30d). Our `M2` is defined by
//! `int N^T rhoA c N' dX` and the factors 1/2 on it are what exact time
//! integration of the bilinear interpolation gives; the paper's printed
//! `M2 + M2^T` corresponds to a differently normalised `M2`. The Newton
//! tangent is `E = dr/dq2 = A12 - h/4 K_S` (Eq. 46). Newton stops when both
//! the scaled residual and the scaled increment are below
//! `solver.newton_tolerance` (Eq. 47).
//!
//! # Assembly and solve in one pass
//!
//! The grid of a sub-step is fixed during its Newton iterations, so the
//! kinetic coefficients of every element (`M2`, `M3` and the kinetic part
//! of `E`) are computed once per sub-step (`Simulation::set_kinetics`).
//! Each Newton assembly then makes two passes over the elements: the first
//! computes every chord length and shear angle (square root and arctangent,
//! independent across elements, see [`element::Chord`]); the second
//! accumulates `a`, `b` and the blocks of `E` of a node while its two
//! elements are visited and, as soon as a node is complete, writes its
//! residual and `p2 = a + h/2 b` and hands its block row to the linear
//! solver. The block Thomas elimination ([`super::linalg::BlockThomas`])
//! consumes the rows in that order, so `E` is never stored; only the back
//! substitution is left for after the pass. faer's LU, which needs the
//! whole matrix, gets the rows stored instead.
//!
//! All matrices are evaluated at the midpoint of the grid motion,
//! `L_h = (L1 + L2) / 2`, `V_h = (V1 + V2) / 2`, and the length advances by
//! the trapezoidal rule `L2 = L1 + h (V1 + V2) / 2`; with this pairing a
//! straight beam deploying without load is an exact discrete solution at any
//! speed history (`tests/straight_deployment.rs`).
//!
//! # Deviations from the paper, each argued by a test
//!
//! * Transport velocity `c(X) = V (1 - X/L)` along the material coordinate
//!   instead of `V^a = T_1j V_j` (Eqs. 25-26): see [`super::grid`] and the
//!   deploying-cantilever test against an independent Galerkin solution.
//! * No extrapolation (Eq. 39): the internal force is computed in total form
//!   from the current midpoint configuration and the current element length
//!   ([`super::element`]); for an elastic material this is what the paper's
//!   incremental update integrates to, and the unknowns are defined on the
//!   moving grid by construction, so there is nothing to map. The static
//!   elastica tests and the energy-rate test check the stresses.
//! * Variable speed (notes, Sec. 4): exact through the time-dependent `c`
//!   in the inertial kinetic energy; checked against the Galerkin solution
//!   of the full linear equation with a sinusoidal speed.
//!
//! # Events and step control
//!
//! The applied speed follows the command through the speed and acceleration
//! limits (and, when the beam is to be held at full length or is retracting,
//! brakes so as to stop at the end of travel). A sub-step that would cross
//! `max_length` or `min_length` is shortened to end exactly there; at
//! `max_length` the root is then released (its momentum is the one of
//! Eq. 44, which includes the last clamp impulse) or the speed set to zero.
//! After release `V = 0`, the grid stops and the root node is free. If
//! Newton fails (too many iterations or a non-finite value) the sub-step is
//! halved and retried from the saved state; only below
//! `solver.min_time_step` does [`SolverError::NewtonFailure`] come back, with
//! the state left at the last converged step.

use std::cell::RefCell;

use nalgebra::{Matrix3, Vector2, Vector3, Vector6};

use super::element::{self, Chord, SectionStiffness};
use super::grid::GridInstant;
use super::linalg::{
    solve_consistent_mass, BlockThomas, BlockTridiagonal, LinearSolver, LinearSolverKind,
    SingularPivot,
};
use super::params::{AtFullLength, ParamError, Params};
use super::snapshot::{ElementForces, Energies, NodeMomentum, NodePose, Phase, Snapshot, TipState};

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

/// What one call of [`Simulation::step`] did.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct StepInfo {
    /// Newton iterations, summed over sub-steps.
    pub newton_iterations: u32,
    /// Scaled residual of the last converged Newton solve.
    pub residual: f64,
    /// Sub-steps taken (1 unless cut or split at an event).
    pub sub_steps: u32,
    /// Times the step was halved after a Newton failure.
    pub cuts: u32,
    /// The root was released during this step.
    pub released: bool,
}

/// Why a single Newton solve failed.
#[derive(Debug, Clone, Copy)]
struct NewtonFailed {
    residual: f64,
    iterations: u32,
}

/// Per-element kinetic coefficients of a sub-step (see
/// `Simulation::set_kinetics`): `M2 = [[-wa, wa], [-wb, wb]]`,
/// `M3 = s3 [1 -1; -1 1]` per unit density, and the kinetic part of the
/// tangent, `[[g_same, g_ab], [g_ba, g_same]]`.
#[derive(Debug, Clone, Copy, Default)]
struct ElementKinetics {
    wa: f64,
    wb: f64,
    s3: f64,
    g_same: f64,
    g_ab: f64,
    g_ba: f64,
}

/// Where the assembly puts each node's block row of the tangent `E` and
/// the right-hand side `-r` of the Newton system, as soon as the node's two
/// elements are done: returns what to keep in `r` for that node.
trait TangentSink {
    /// Whether the tangent is wanted at all.
    const WANTS_TANGENT: bool;
    fn row(
        &mut self,
        node: usize,
        diag: &Matrix3<f64>,
        lower: &Matrix3<f64>,
        upper: &Matrix3<f64>,
        residual: Vector3<f64>,
    ) -> Vector3<f64>;
}

/// A residual-only assembly: `r` keeps the residual.
struct NoTangent;

impl TangentSink for NoTangent {
    const WANTS_TANGENT: bool = false;
    #[inline]
    fn row(
        &mut self,
        _: usize,
        _: &Matrix3<f64>,
        _: &Matrix3<f64>,
        _: &Matrix3<f64>,
        residual: Vector3<f64>,
    ) -> Vector3<f64> {
        residual
    }
}

/// The block Thomas solve eliminates each row as it comes.
impl TangentSink for BlockThomas {
    const WANTS_TANGENT: bool = true;
    #[inline]
    fn row(
        &mut self,
        node: usize,
        diag: &Matrix3<f64>,
        lower: &Matrix3<f64>,
        upper: &Matrix3<f64>,
        residual: Vector3<f64>,
    ) -> Vector3<f64> {
        self.eliminate(node, diag, lower, upper, -residual)
    }
}

/// faer's LU needs the whole matrix: the rows are stored.
impl TangentSink for BlockTridiagonal {
    const WANTS_TANGENT: bool = true;
    #[inline]
    fn row(
        &mut self,
        node: usize,
        diag: &Matrix3<f64>,
        lower: &Matrix3<f64>,
        upper: &Matrix3<f64>,
        residual: Vector3<f64>,
    ) -> Vector3<f64> {
        self.set_row(node, diag, lower, upper);
        -residual
    }
}

/// The data of one sub-step's Newton system (Eqs. 43-46).
struct StepSystem<'a> {
    q1: &'a [f64],
    q2: &'a [f64],
    p1: &'a [f64],
    kinetics: &'a [ElementKinetics],
    stiffness: &'a SectionStiffness,
    density: &'a [f64; 3],
    /// Gravity load of half an element, lumped on each of its nodes.
    gravity_node: Vector2<f64>,
    element_length: f64,
    h: f64,
    first: usize,
}

/// `acc.max(x)` for an accumulator that is never NaN (a NaN `x` is ignored,
/// as `f64::max` does), in one instruction. A NaN must therefore be caught
/// by a sum beside the maximum (the residual's `[2]` slot, the increment's
/// `inc_sum`): a NaN confined to a few nodes would otherwise leave the norm
/// of the converged others, and a broken state could pass the convergence
/// test (`tests/step_control.rs` checks that it cannot).
#[inline(always)]
fn max_into(acc: f64, x: f64) -> f64 {
    if x > acc {
        x
    } else {
        acc
    }
}

impl StepSystem<'_> {
    /// The chord length and shear angle of every element at the midpoint
    /// configuration `(q1 + q2) / 2`.
    #[inline]
    fn chords(&self, chords: &mut [Chord]) {
        assert!(self.q1.len() == 3 * (chords.len() + 1) && self.q2.len() == self.q1.len());
        for (e, chord) in chords.iter_mut().enumerate() {
            let base = 3 * e;
            let q1: &[f64; 6] = self.q1[base..base + 6].try_into().unwrap();
            let q2: &[f64; 6] = self.q2[base..base + 6].try_into().unwrap();
            let q_mid = Vector6::from_fn(|k, _| 0.5 * (q1[k] + q2[k]));
            *chord = element::chord(&q_mid);
        }
    }

    /// One pass over the elements, with their `chords` at the current
    /// iterate: `a`, `b` (see the module docs) of each
    /// node are accumulated as its two elements are visited, then the node's
    /// residual `r = p1 - a + h/2 b` and `p2 = a + h/2 b` are written and its
    /// block row of `E` goes to `sink`. Returns, over the free nodes, the
    /// largest residual and the largest of the terms `p1`, `a`, `h/2 b`, for
    /// translations `[0]` and rotations `[1]`; the norm's `[2]` is the sum of
    /// all residual components, finite exactly when they all are.
    #[inline]
    fn assemble<S: TangentSink>(
        &self,
        chords: &[Chord],
        r: &mut [f64],
        p2: &mut [f64],
        sink: &mut S,
    ) -> ([f64; 3], [f64; 2]) {
        let nodes = self.kinetics.len() + 1;
        assert!(
            chords.len() == nodes - 1
                && self.q1.len() == 3 * nodes
                && self.q2.len() == 3 * nodes
                && self.p1.len() == 3 * nodes
                && r.len() == 3 * nodes
                && p2.len() == 3 * nodes
        );
        let l = self.element_length;
        let h = self.h;
        let inv_h = 1.0 / h;
        let quarter_h = 0.25 * h;
        let half_h = 0.5 * h;
        let (l3, l6) = (l / 3.0, l / 6.0);
        let density = *self.density;
        let mut residual_norm = [0.0f64; 3];
        let mut residual_scale = [0.0f64; 2];
        // Accumulators of the node shared with the previous element.
        let mut carry_a = [0.0f64; 3];
        let mut carry_b = [0.0f64; 3];
        let mut carry_diag = Matrix3::zeros();
        let mut carry_lower = Matrix3::zeros();
        for (e, (kin, &chord)) in self.kinetics.iter().zip(chords).enumerate() {
            let base = 3 * e;
            let q1: &[f64; 6] = self.q1[base..base + 6].try_into().unwrap();
            let q2: &[f64; 6] = self.q2[base..base + 6].try_into().unwrap();
            let (mut a_a, mut b_a) = (carry_a, carry_b);
            let (mut a_b, mut b_b) = ([0.0f64; 3], [0.0f64; 3]);
            let mut q_mid = Vector6::<f64>::zeros();
            for k in 0..3 {
                let mu = density[k];
                let (q1a, q1b) = (q1[k], q1[3 + k]);
                let (q2a, q2b) = (q2[k], q2[3 + k]);
                let (qda, qdb) = ((q2a - q1a) * inv_h, (q2b - q1b) * inv_h);
                let (qma, qmb) = (0.5 * (q1a + q2a), 0.5 * (q1b + q2b));
                q_mid[k] = qma;
                q_mid[3 + k] = qmb;
                let slope = qmb - qma;
                let transport = kin.wa * qda + kin.wb * qdb;
                a_a[k] += mu * (l3 * qda + l6 * qdb + kin.wa * slope);
                a_b[k] += mu * (l6 * qda + l3 * qdb + kin.wb * slope);
                b_a[k] += mu * (-transport - kin.s3 * slope);
                b_b[k] += mu * (transport + kin.s3 * slope);
            }
            let mut diag_a = carry_diag;
            let mut upper = Matrix3::zeros();
            let mut lower = Matrix3::zeros();
            let mut diag_b = Matrix3::zeros();
            let f = if S::WANTS_TANGENT {
                let (f, kt) = element::internal_force_and_tangent_with_chord(
                    self.stiffness,
                    &q_mid,
                    l,
                    chord,
                );
                // E = A12 - h/4 K_S (Eq. 46): the element's stiffness scaled
                // by -h/4 (its blocks from `ElementTangent`) and its kinetic
                // part, which couples each field with itself only.
                let s = -quarter_h;
                let [xx, xy, yy] = kt.kdd;
                let (kxx, kxy, kyy) = (s * xx, s * xy, s * yy);
                let (tx, ty) = (s * kt.kdt.x, s * kt.kdt.y);
                let (same, cross) = (s * kt.ktt_same, s * kt.ktt_cross);
                let g = |mu: f64| (mu * kin.g_same, mu * kin.g_ab, mu * kin.g_ba);
                let ((gx, gx_ab, gx_ba), (gy, gy_ab, gy_ba), (gt, gt_ab, gt_ba)) =
                    (g(density[0]), g(density[1]), g(density[2]));
                // Column-major.
                diag_a += Matrix3::new(kxx + gx, kxy, -tx, kxy, kyy + gy, -ty, -tx, -ty, same + gt);
                upper = Matrix3::new(
                    -kxx + gx_ab,
                    -kxy,
                    -tx,
                    -kxy,
                    -kyy + gy_ab,
                    -ty,
                    tx,
                    ty,
                    cross + gt_ab,
                );
                lower = Matrix3::new(
                    -kxx + gx_ba,
                    -kxy,
                    tx,
                    -kxy,
                    -kyy + gy_ba,
                    ty,
                    -tx,
                    -ty,
                    cross + gt_ba,
                );
                diag_b = Matrix3::new(kxx + gx, kxy, tx, kxy, kyy + gy, ty, tx, ty, same + gt);
                f
            } else {
                element::internal_force_with_chord(self.stiffness, &q_mid, l, chord)
            };
            for i in 0..3 {
                b_a[i] -= f[i];
                b_b[i] -= f[3 + i];
            }
            b_a[0] += self.gravity_node.x;
            b_a[1] += self.gravity_node.y;
            b_b[0] += self.gravity_node.x;
            b_b[1] += self.gravity_node.y;
            // Node e has seen both its elements.
            let row = NodeRow {
                node: e,
                a: a_a,
                b: b_a,
            };
            row.finish(
                self,
                half_h,
                r,
                p2,
                &mut residual_norm,
                &mut residual_scale,
                sink,
                &diag_a,
                &carry_lower,
                &upper,
            );
            (carry_a, carry_b) = (a_b, b_b);
            (carry_diag, carry_lower) = (diag_b, lower);
        }
        let row = NodeRow {
            node: nodes - 1,
            a: carry_a,
            b: carry_b,
        };
        row.finish(
            self,
            half_h,
            r,
            p2,
            &mut residual_norm,
            &mut residual_scale,
            sink,
            &carry_diag,
            &carry_lower,
            &Matrix3::zeros(),
        );
        (residual_norm, residual_scale)
    }
}

/// The sums `a`, `b` of one node, complete.
struct NodeRow {
    node: usize,
    a: [f64; 3],
    b: [f64; 3],
}

impl NodeRow {
    /// Writes the node's residual and `p2`, updates the residual norm and
    /// scale, and hands the block row to `sink`.
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    fn finish<S: TangentSink>(
        &self,
        system: &StepSystem,
        half_h: f64,
        r: &mut [f64],
        p2: &mut [f64],
        norm: &mut [f64; 3],
        scale: &mut [f64; 2],
        sink: &mut S,
        diag: &Matrix3<f64>,
        lower: &Matrix3<f64>,
        upper: &Matrix3<f64>,
    ) {
        let base = 3 * self.node;
        let p1: &[f64; 3] = system.p1[base..base + 3].try_into().unwrap();
        let p2: &mut [f64; 3] = (&mut p2[base..base + 3]).try_into().unwrap();
        let mut residual = Vector3::zeros();
        for k in 0..3 {
            let half_b = half_h * self.b[k];
            residual[k] = p1[k] - self.a[k] + half_b;
            p2[k] = self.a[k] + half_b;
        }
        if self.node >= system.first {
            for k in 0..3 {
                let kind = usize::from(k == 2);
                norm[kind] = max_into(norm[kind], residual[k].abs());
                norm[2] += residual[k];
                let term = max_into(
                    max_into(p1[k].abs(), self.a[k].abs()),
                    (half_h * self.b[k]).abs(),
                );
                scale[kind] = max_into(scale[kind], term);
            }
        }
        let kept = sink.row(self.node, diag, lower, upper, residual);
        r[base..base + 3].copy_from_slice(kept.as_slice());
    }
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum TravelEvent {
    None,
    ReachMax,
    ReachMin,
}

/// A deploying beam integrated in time.
#[derive(Debug, Clone)]
pub struct Simulation {
    params: Params,
    stiffness: SectionStiffness,
    /// Density of each nodal field: (rhoA, rhoA, rhoI).
    density: [f64; 3],
    gravity: Vector2<f64>,
    elements: usize,

    time: f64,
    steps: u64,
    length: f64,
    speed: f64,
    commanded_speed: f64,
    released: bool,
    rejected_commands: u64,
    clamped_commands: u64,
    last: StepInfo,

    q: Vec<f64>,
    p: Vec<f64>,
    q_prev: Vec<f64>,
    prev_h: f64,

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
    /// Kinetic coefficients of each element for the current sub-step.
    kinetics: Vec<ElementKinetics>,
    /// Chord length and shear angle of each element at the current iterate.
    chords: Vec<Chord>,
    linear: LinearSolver,
    /// The consistent-mass solve for the grid velocities, at the release
    /// event and in [`Simulation::write_snapshot`] (which takes `&self`,
    /// hence the cell).
    velocity: RefCell<VelocityWorkspace>,
}

/// Grid velocities (3 per node) and the right-hand side and Thomas scratch
/// of the consistent-mass solve (one per node), allocated once.
#[derive(Debug, Clone)]
struct VelocityWorkspace {
    qdot: Vec<f64>,
    rhs: Vec<f64>,
    scratch: Vec<f64>,
}

impl Simulation {
    /// A beam of length `deployment.initial_length`, straight along x and
    /// moving with the phantom beam at the initial applied speed.
    pub fn new(params: Params) -> Result<Self, ParamError> {
        params.validate()?;
        let n = params.solver.elements;
        let dofs = 3 * (n + 1);
        let b = &params.beam;
        let d = &params.deployment;
        let speed = d.speed.clamp(-d.max_speed, d.max_speed);
        let mut sim = Self {
            stiffness: SectionStiffness::from(b),
            density: [
                b.mass_per_length,
                b.mass_per_length,
                b.rotary_inertia_per_length,
            ],
            gravity: Vector2::new(params.environment.gravity[0], params.environment.gravity[1]),
            elements: n,
            time: 0.0,
            steps: 0,
            length: d.initial_length,
            speed,
            commanded_speed: d.speed,
            released: false,
            rejected_commands: 0,
            clamped_commands: 0,
            last: StepInfo::default(),
            q: vec![0.0; dofs],
            p: vec![0.0; dofs],
            q_prev: vec![0.0; dofs],
            prev_h: 0.0,
            q2: vec![0.0; dofs],
            p2: vec![0.0; dofs],
            r: vec![0.0; dofs],
            kinetics: vec![ElementKinetics::default(); n],
            chords: vec![Chord::default(); n],
            linear: LinearSolver::new(LinearSolverKind::BlockThomas, n + 1),
            velocity: RefCell::new(VelocityWorkspace {
                qdot: vec![0.0; dofs],
                rhs: vec![0.0; n + 1],
                scratch: vec![0.0; n + 1],
            }),
            params,
        };
        let grid = sim.grid();
        let l = grid.element_length();
        for i in 0..=n {
            sim.q[3 * i] = grid.node_position(i);
            // p = int N_i rhoA v dX with v = V e1 (Eq. 34 for the straight beam).
            let weight = if i == 0 || i == n { 0.5 * l } else { l };
            sim.p[3 * i] = sim.density[0] * speed * weight;
        }
        sim.q_prev.copy_from_slice(&sim.q);
        Ok(sim)
    }

    /// Replaces the nodal configuration and momenta (e.g. to start from a
    /// static shape). Slices hold `(x, y, theta)` / `(px, py, ptheta)` per
    /// node, root first.
    pub fn set_state(&mut self, q: &[f64], p: &[f64]) {
        assert_eq!(q.len(), self.q.len(), "state length");
        assert_eq!(p.len(), self.p.len(), "momentum length");
        self.q.copy_from_slice(q);
        self.p.copy_from_slice(p);
        self.q_prev.copy_from_slice(q);
        self.prev_h = 0.0;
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

    pub fn params(&self) -> &Params {
        &self.params
    }

    /// Simulated time [s].
    pub fn time(&self) -> f64 {
        self.time
    }

    pub fn steps(&self) -> u64 {
        self.steps
    }

    pub fn deployed_length(&self) -> f64 {
        self.length
    }

    pub fn applied_speed(&self) -> f64 {
        self.speed
    }

    pub fn commanded_speed(&self) -> f64 {
        self.commanded_speed
    }

    pub fn is_released(&self) -> bool {
        self.released
    }

    pub fn rejected_commands(&self) -> u64 {
        self.rejected_commands
    }

    pub fn clamped_commands(&self) -> u64 {
        self.clamped_commands
    }

    /// Nodal configuration `(x, y, theta)` per node, root first.
    pub fn configuration(&self) -> &[f64] {
        &self.q
    }

    /// Nodal momenta per node, root first.
    pub fn momenta(&self) -> &[f64] {
        &self.p
    }

    pub fn phase(&self) -> Phase {
        if self.released {
            Phase::Released
        } else if self.speed > 0.0 {
            Phase::Deploying
        } else if self.speed < 0.0 {
            Phase::Retracting
        } else {
            Phase::Holding
        }
    }

    /// Sets the commanded deployment speed [m/s]. Values beyond
    /// `deployment.max_speed` are clamped to it and counted; non-finite
    /// values are refused and counted, and the previous command stays.
    pub fn set_commanded_speed(&mut self, speed: f64) -> Result<(), CommandError> {
        if speed.is_finite() {
            let limit = self.params.deployment.max_speed;
            if speed.abs() > limit {
                self.clamped_commands += 1;
            }
            self.commanded_speed = speed.clamp(-limit, limit);
            Ok(())
        } else {
            self.rejected_commands += 1;
            Err(CommandError {
                value: speed,
                previous: self.commanded_speed,
            })
        }
    }

    fn grid(&self) -> GridInstant {
        GridInstant {
            length: self.length,
            speed: if self.released { 0.0 } else { self.speed },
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
        let mut remaining = h_total;
        let mut sub = h_total;
        while remaining > 1e-12 * h_total {
            let h_try = sub.min(remaining);
            let (h, v2, event) = self.plan_substep(h_try);
            if h <= 1e-9 * h_total {
                // Already at the end of travel: apply the event, integrate nothing.
                self.apply_event(event, &mut info);
                if event == TravelEvent::None {
                    break;
                }
                continue;
            }
            match self.solve_substep(h, v2) {
                Ok((iterations, residual)) => {
                    self.commit_substep(h, v2);
                    info.newton_iterations += iterations;
                    info.residual = residual;
                    info.sub_steps += 1;
                    remaining -= h;
                    self.apply_event(event, &mut info);
                    sub = (2.0 * sub).min(h_total);
                }
                Err(fail) => {
                    info.cuts += 1;
                    sub = 0.5 * h_try;
                    if sub < min_step {
                        self.last = info;
                        return Err(SolverError::NewtonFailure {
                            time: self.time,
                            residual: fail.residual,
                            iterations: fail.iterations,
                            sub_step: h_try,
                            min_step,
                        });
                    }
                }
            }
        }
        self.time = t_end;
        self.steps += 1;
        self.last = info;
        Ok(info)
    }

    /// The applied speed law over a sub-step of length `h`: returns the
    /// sub-step actually to take (shortened at the end of travel), the speed
    /// at its end, and the event at its end.
    fn plan_substep(&self, h: f64) -> (f64, f64, TravelEvent) {
        if self.released {
            return (h, 0.0, TravelEvent::None);
        }
        let d = &self.params.deployment;
        let (v1, l1) = (self.speed, self.length);
        let a_max = d.max_acceleration;
        let mut target = self.commanded_speed.clamp(-d.max_speed, d.max_speed);
        if target > 0.0 && d.at_full_length == AtFullLength::Hold {
            target = target.min((2.0 * a_max * (d.max_length - l1).max(0.0)).sqrt());
        }
        if target < 0.0 {
            target = target.max(-(2.0 * a_max * (l1 - d.min_length).max(0.0)).sqrt());
        }
        let v2 = v1 + (target - v1).clamp(-a_max * h, a_max * h);
        let l2 = l1 + 0.5 * h * (v1 + v2);
        let acc = (v2 - v1) / h;
        let (bound, event) = if l2 > d.max_length {
            (d.max_length, TravelEvent::ReachMax)
        } else if l2 < d.min_length {
            (d.min_length, TravelEvent::ReachMin)
        } else {
            return (h, v2, TravelEvent::None);
        };
        // Time at which L(t) = l1 + v1 t + acc t^2 / 2 reaches the bound:
        // bisection on the bracket [0, h] (sign change guaranteed).
        let f = |t: f64| l1 + v1 * t + 0.5 * acc * t * t - bound;
        let (mut lo, mut hi) = (0.0, h);
        let f_lo = f(lo);
        for _ in 0..80 {
            let mid = 0.5 * (lo + hi);
            if (f(mid) > 0.0) == (f_lo > 0.0) {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        (hi, v1 + acc * hi, event)
    }

    fn apply_event(&mut self, event: TravelEvent, info: &mut StepInfo) {
        let (min_length, max_length, at_full) = {
            let d = &self.params.deployment;
            (d.min_length, d.max_length, d.at_full_length)
        };
        match event {
            TravelEvent::None => {}
            TravelEvent::ReachMax => {
                self.length = max_length;
                if at_full == AtFullLength::Release {
                    // The root node becomes free with the momentum of the
                    // material there (see `root_momentum`), taken on the grid
                    // still moving at the speed of the end of the sub-step.
                    let grid = self.grid();
                    let mut ws = self.velocity.borrow_mut();
                    let VelocityWorkspace { qdot, rhs, scratch } = &mut *ws;
                    self.grid_velocities(&grid, qdot, rhs, scratch);
                    if let Some(rm) = self.root_momentum(&grid, qdot) {
                        self.p[..3].copy_from_slice(&rm);
                    }
                    self.released = true;
                    info.released = true;
                }
                self.speed = 0.0;
            }
            TravelEvent::ReachMin => {
                self.length = min_length;
                self.speed = 0.0;
            }
        }
    }

    fn commit_substep(&mut self, h: f64, v2: f64) {
        if !self.released {
            self.length += 0.5 * h * (self.speed + v2);
            self.speed = v2;
        }
        // Eq. (44): p2 = a + h/2 b for every dof, the clamped root included.
        self.p.copy_from_slice(&self.p2);
        std::mem::swap(&mut self.q_prev, &mut self.q);
        self.q.copy_from_slice(&self.q2);
        self.prev_h = h;
    }

    /// Solves Eq. (43) for `q2` over a sub-step of length `h` ending at speed
    /// `v2`; on success `q2`, `p2` hold the converged step.
    fn solve_substep(&mut self, h: f64, v2: f64) -> Result<(u32, f64), NewtonFailed> {
        let first = self.first_free_node();
        let (l1, v1) = (self.length, if self.released { 0.0 } else { self.speed });
        let v2 = if self.released { 0.0 } else { v2 };
        let l2 = l1 + 0.5 * h * (v1 + v2);
        let mid = GridInstant {
            length: 0.5 * (l1 + l2),
            speed: 0.5 * (v1 + v2),
            elements: self.elements,
            transport: self.params.solver.transport,
        };

        // Predictor: linear extrapolation of the last step.
        let ratio = if self.prev_h > 0.0 {
            h / self.prev_h
        } else {
            0.0
        };
        for i in 0..self.q.len() {
            self.q2[i] = self.q[i] + ratio * (self.q[i] - self.q_prev[i]);
        }
        if first == 1 {
            self.q2[..3].fill(0.0);
        }

        // The grid of the sub-step, hence its kinetic coefficients, stays the
        // same through the Newton iterations.
        self.set_kinetics(h, &mid);

        let tol = self.params.solver.newton_tolerance;
        let max_iter = self.params.solver.max_newton_iterations;
        let length_scale = self.params.deployment.max_length;
        let mut residual = self.assemble(h, &mid, first, true);
        let mut iterations = 0;
        loop {
            if !residual.is_finite() || iterations >= max_iter {
                return Err(NewtonFailed {
                    residual,
                    iterations,
                });
            }
            // Solve E delta = -r (the assembly has left -r in `r`, for the
            // block Thomas solve already forward-eliminated).
            if self.solve_assembled(first).is_err() {
                return Err(NewtonFailed {
                    residual: f64::NAN,
                    iterations,
                });
            }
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
            iterations += 1;
            let increment = if inc_sum.is_finite() {
                max_into(inc_pos / length_scale, inc_rot)
            } else {
                f64::NAN
            };
            // The tangent is needed only if there is a next iteration. An
            // increment above the tolerance guarantees one; otherwise the
            // residual alone decides, and in the rare case that it is not
            // yet small enough the tangent is assembled afterwards (the
            // force is computed by the same expressions either way, so the
            // iterates are unchanged).
            let needs_tangent = (increment > tol || increment.is_nan()) && iterations < max_iter;
            residual = self.assemble(h, &mid, first, needs_tangent);
            if residual <= tol && increment <= tol {
                return Ok((iterations, residual));
            }
            if !increment.is_finite() {
                return Err(NewtonFailed {
                    residual: f64::NAN,
                    iterations,
                });
            }
            if !needs_tangent && iterations < max_iter && residual.is_finite() {
                self.assemble(h, &mid, first, true);
            }
        }
    }

    /// The kinetic coefficients of every element over a sub-step of length
    /// `h` on the midpoint grid `mid`.
    fn set_kinetics(&mut self, h: f64, mid: &GridInstant) {
        // The kinetic matrices of Eq. (31) (see `GridInstant::element_kinetic`),
        // written out: per unit density, `M1 = [l3 l6; l6 l3]`,
        // `M2 = [[-wa, wa], [-wb, wb]]`, `M3 = s [1 -1; -1 1]`, the same for
        // the three fields. Their part of the tangent, `G = -M1/h - M2/2 +
        // M2^T/2 + h/4 M3`, is then `[[g_same, g_ab], [g_ba, g_same]]`.
        let l = mid.element_length();
        let inv_h = 1.0 / h;
        let quarter_h = 0.25 * h;
        let (l3, l6) = (l / 3.0, l / 6.0);
        let inv_3l = 1.0 / (3.0 * l);
        let mut cb = mid.transport_speed(0);
        for (e, kinetics) in self.kinetics.iter_mut().enumerate() {
            let ca = cb;
            cb = mid.transport_speed(e + 1);
            let wa = ca / 3.0 + cb / 6.0;
            let wb = ca / 6.0 + cb / 3.0;
            let s3 = (ca * ca + ca * cb + cb * cb) * inv_3l;
            *kinetics = ElementKinetics {
                wa,
                wb,
                s3,
                g_same: -l3 * inv_h + quarter_h * s3,
                g_ab: -l6 * inv_h - 0.5 * (wa + wb) - quarter_h * s3,
                g_ba: -l6 * inv_h + 0.5 * (wa + wb) - quarter_h * s3,
            };
        }
    }

    /// Assembles the residual `r` of Eq. (43) and `p2` (Eq. 44) at the
    /// current iterate `q2` and, with `with_jacobian`, hands the tangent `E`
    /// to the linear solver (see [`TangentSink`]). Returns the scaled
    /// residual norm over the free dofs: translational and rotational rows
    /// are scaled separately by the largest of the terms that make them up.
    fn assemble(&mut self, h: f64, mid: &GridInstant, first: usize, with_jacobian: bool) -> f64 {
        let l = mid.element_length();
        let system = StepSystem {
            q1: &self.q,
            q2: &self.q2,
            p1: &self.p,
            kinetics: &self.kinetics,
            stiffness: &self.stiffness,
            density: &self.density,
            gravity_node: self.gravity * (self.density[0] * 0.5 * l),
            element_length: l,
            h,
            first,
        };
        let (r, p2) = (&mut self.r[..], &mut self.p2[..]);
        system.chords(&mut self.chords);
        let chords = &self.chords[..];
        let (norm, mut scale) = match (with_jacobian, &mut self.linear) {
            (false, _) => system.assemble(chords, r, p2, &mut NoTangent),
            (true, LinearSolver::BlockThomas(thomas)) => {
                thomas.begin(first);
                system.assemble(chords, r, p2, thomas)
            }
            (true, LinearSolver::FaerSparseLu(_, blocks)) => system.assemble(chords, r, p2, blocks),
        };
        // Round-off floors of the scales, so that no tolerance asks for more
        // than double precision can give: an inertia term of a whole-length
        // displacement per step, and a stiffness term of strain L / l (the
        // relative round-off of positions of size L over elements of size
        // l), each known to about 64 machine epsilons.
        let inv_h = 1.0 / h;
        let beam = &self.params.beam;
        let roundoff = 64.0 * f64::EPSILON / self.params.solver.newton_tolerance;
        let force_floor = h * beam.axial_stiffness.max(beam.shear_stiffness) * self.elements as f64;
        let inertia_floor = self.density[0] * l * self.params.deployment.max_length * inv_h;
        let floor = [
            roundoff * inertia_floor.max(force_floor),
            roundoff * inertia_floor.max(force_floor),
            // Moments carry the force round-off times the element length.
            roundoff
                * (self.density[2] * l * inv_h)
                    .max(h * beam.bending_stiffness / l)
                    .max(force_floor * l),
        ];
        // The floors are constants, so they enter the scales once here.
        if 3 * first < self.r.len() {
            scale[0] = scale[0].max(floor[0]).max(floor[1]);
            scale[1] = scale[1].max(floor[2]);
        }
        if norm.iter().any(|v| !v.is_finite()) {
            return f64::NAN;
        }
        (norm[0] / scale[0].max(f64::MIN_POSITIVE)).max(norm[1] / scale[1].max(f64::MIN_POSITIVE))
    }

    /// Solves the Newton system of the last assembly with the tangent; on
    /// return `r` holds the increment on the free nodes.
    fn solve_assembled(&mut self, first: usize) -> Result<(), SingularPivot> {
        match &mut self.linear {
            LinearSolver::BlockThomas(thomas) => thomas.back_substitute(&mut self.r),
            LinearSolver::FaerSparseLu(lu, blocks) => lu.solve_in_place(blocks, first, &mut self.r),
        }
    }

    /// Grid velocities from the momenta, `M1 q_dot = p - M2 q` (Eq. 34), on
    /// the free nodes; a clamped root has `q_dot = 0`. `rhs` and `scratch`
    /// hold one entry per node.
    fn grid_velocities(
        &self,
        grid: &GridInstant,
        qdot: &mut [f64],
        rhs: &mut [f64],
        scratch: &mut [f64],
    ) {
        let n = self.elements;
        let l = grid.element_length();
        let first = self.first_free_node();
        for k in 0..3 {
            let mu = self.density[k];
            for (i, r) in rhs.iter_mut().enumerate() {
                *r = self.p[3 * i + k];
            }
            for e in 0..n {
                let km = grid.element_kinetic(e);
                let qa = self.q[3 * e + k];
                let qb = self.q[3 * e + 3 + k];
                rhs[e] -= mu * (km.m2[(0, 0)] * qa + km.m2[(0, 1)] * qb);
                rhs[e + 1] -= mu * (km.m2[(1, 0)] * qa + km.m2[(1, 1)] * qb);
            }
            solve_consistent_mass(l, mu, first, rhs, scratch);
            if first == 1 {
                rhs[0] = 0.0;
            }
            for i in 0..=n {
                qdot[3 * i + k] = rhs[i];
            }
        }
    }

    /// Momentum of a clamped root node as the projection of the material
    /// velocity, `[M1 q_dot + M2 q]_root` (Eq. 34). Eq. (44) gives the root
    /// row without the clamp's reaction impulse; the dynamics never reads the
    /// root momentum while clamped, but the reported momenta and the release
    /// use this value, so that the nodal momenta sum to `int rhoA v dX`.
    fn root_momentum(&self, grid: &GridInstant, qdot: &[f64]) -> Option<[f64; 3]> {
        if self.released {
            return None;
        }
        let km = grid.element_kinetic(0);
        let mut out = [0.0; 3];
        for (k, o) in out.iter_mut().enumerate() {
            let (qa, qb) = (self.q[k], self.q[3 + k]);
            let (va, vb) = (qdot[k], qdot[3 + k]);
            *o = self.density[k]
                * (km.m1[(0, 0)] * va
                    + km.m1[(0, 1)] * vb
                    + km.m2[(0, 0)] * qa
                    + km.m2[(0, 1)] * qb);
        }
        Some(out)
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
        out.deployed_length = self.length;
        out.applied_speed = self.speed;
        out.commanded_speed = self.commanded_speed;
        out.phase = self.phase();
        out.newton_iterations = self.last.newton_iterations;
        out.newton_residual = self.last.residual;
        out.rejected_commands = self.rejected_commands;
        out.clamped_commands = self.clamped_commands;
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
        let mut strain = 0.0;
        let mut gravitational = 0.0;
        for e in 0..n {
            let qe = Vector6::from_column_slice(&self.q[3 * e..3 * e + 6]);
            let st = element::convected_strains(&qe, l);
            let (axial_force, shear_force, bending_moment) =
                element::resultants(&self.stiffness, &st);
            out.elements.push(ElementForces {
                axial_force,
                shear_force,
                bending_moment,
            });
            strain += element::strain_energy_of_strains(&self.stiffness, &st, l);
            let mid_x = 0.5 * (qe[0] + qe[3]);
            let mid_y = 0.5 * (qe[1] + qe[4]);
            gravitational -=
                self.density[0] * l * (self.gravity.x * mid_x + self.gravity.y * mid_y);
        }

        let mut ws = self.velocity.borrow_mut();
        let VelocityWorkspace { qdot, rhs, scratch } = &mut *ws;
        self.grid_velocities(&grid, qdot, rhs, scratch);
        let root_momentum = self.root_momentum(&grid, qdot);
        if let Some(rm) = root_momentum {
            out.momenta[0] = NodeMomentum {
                px: rm[0],
                py: rm[1],
                ptheta: rm[2],
            };
        }
        let mut kinetic = 0.0;
        let mut tip_velocity = [0.0; 3];
        for k in 0..3 {
            let mu = self.density[k];
            // The material velocity is linear over each element: exact integral.
            for e in 0..n {
                let slope = (self.q[3 * e + 3 + k] - self.q[3 * e + k]) / l;
                let va = qdot[3 * e + k] + grid.transport_speed(e) * slope;
                let vb = qdot[3 * e + 3 + k] + grid.transport_speed(e + 1) * slope;
                kinetic += 0.5 * mu * l * (va * va + va * vb + vb * vb) / 3.0;
                if e == n - 1 {
                    tip_velocity[k] = vb;
                }
            }
        }
        out.energy = Energies {
            kinetic,
            strain,
            gravitational,
        };
        let tip = out.nodes[n];
        out.tip = TipState {
            x: tip.x,
            y: tip.y,
            theta: tip.theta,
            vx: tip_velocity[0],
            vy: tip_velocity[1],
            omega: tip_velocity[2],
        };
    }
}
