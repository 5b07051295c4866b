//! Static equilibrium of the clamped beam at a fixed length (the paper's
//! "static deformation of a fully extruded cantilevered beam").
//!
//! Solves `S_u(q) = lambda (F_G + f_tip)` for the free nodes with the same
//! element ([`super::element`]) as the dynamics, by Newton-Raphson with
//! adaptive load stepping: `lambda` goes from 0 to 1 in increments that grow
//! after an easy step and are halved after a failed one, each load step
//! starting from the previous equilibrium.
//!
//! # Stability
//!
//! Newton finds stationary points of the potential `Pi(q) = sum W_e(q) -
//! f . q` (dead loads: gravity, a tip force, a tip moment), not minima: a
//! column under its own weight beyond Greenhill's length (`q L^3 / EI =
//! 7.837`) has a straight equilibrium that load stepping follows happily,
//! and with a small lateral imperfection it lands on the unstable branch
//! bent against the imperfection. Every solution is therefore checked: the
//! tangent stiffness `K = d^2 Pi / dq^2` is symmetric, and the number of
//! its negative eigenvalues on the free nodes (its inertia) is counted from
//! the pivot blocks of its block `LDL^T` factorization (Sylvester's law;
//! [`BlockTridiagonal::inertia`]), one more O(n) factorization. Zero
//! negative eigenvalues: a strict local minimum, stable.
//!
//! Otherwise the factorization also gives a direction `x` of negative
//! curvature (`x^T K x < 0`: the pivot block's eigenvector carried back
//! through the factor) and the solve leaves the saddle along it, once on
//! each side: a doubling line search on `Pi` along `+x` (or `-x`), then a
//! descent on `Pi` by proximal steps, the backward Euler steps of the
//! gradient flow `D x' = -grad Pi(x)` in a pseudo-time (implicit dynamic
//! relaxation; the proximal point method, Rockafellar 1976, "Monotone
//! operators and the proximal point algorithm", SIAM J. Control Optim.
//! 14, 877-898; pseudo-transient continuation, Kelley & Keyes 1998,
//! "Convergence analysis of pseudo-transient continuation", SIAM J.
//! Numer. Anal. 35, 508-523, whose one Newton iteration per pseudo-time
//! step is the Levenberg-Marquardt step this descent used before). A step
//! from `x_k` solves `grad Pi(x) + mu D (x - x_k) = 0`, `D = |diag K(x_k)|`,
//! by Newton with the matrix `K(x) + mu |diag K(x)|` (definite at every
//! iteration, else the step fails), to an increment of 1e-8 of the length
//! (or radian) within 10 iterations, and is taken if the potential did not
//! rise; `mu` is raised fourfold after a failed step and lowered by 0.3
//! after one that took at most 3 iterations. Its fixed point minimizes
//! `Pi + mu/2 |x - x_k|_D^2` near `x_k`, so the step lowers `Pi` by a finite
//! amount however curved the path is: the Newton iterations within it let
//! the stiff axial unknowns (`EA L^2 / EI` of order 10^7 in the default
//! strip) follow the large rotations, where the one linear step of
//! Levenberg-Marquardt, straight in the unknowns, is good only over the
//! short distance the path stays straight. Measured on the upright default
//! strip (module docs of `core::spatial::statics`): 541 and 631 descent
//! steps before, 49 and 49 now at 2.5 m (4 m: 1,387 and 1,342 before, 82
//! and 82 now); each step costs 4 to 5 Newton iterations, the two sides
//! together 659 at 2.5 m, 3,174 before. Every eighth step, and whenever
//! `K` itself is definite, plain Newton is tried from the current point:
//! once in the basin of a stable equilibrium it gets there in a few
//! iterations. Of the stable equilibria found on the two sides the one of
//! lower potential is kept (with an imperfection, the shape that bends
//! with it), and the solution says which unstable one it left
//! ([`StaticSolution::left_unstable`]).
//! (Continuation with a perturbing load along `x`, put on and taken off
//! again, was tried first: a small perturbation brings the column back to
//! the same unstable branch, a large one meets a limit point that load
//! control cannot pass.) If neither side ends on a stable equilibrium, the
//! unstable solution is returned as it is, with its count of negative
//! eigenvalues, never called stable.

use nalgebra::{Matrix6, Vector6};

use super::element::{self, SectionStiffness};
use super::linalg::{BlockTridiagonal, Inertia};
use super::params::{BeamParams, Params};
use super::snapshot::{ElementForces, NodePose};

/// Loads of a static solve, multiplied together by the load factor.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StaticLoad {
    /// Gravitational acceleration [m/s^2].
    pub gravity: [f64; 2],
    /// Force applied at the tip node \[N\].
    pub tip_force: [f64; 2],
    /// Moment applied at the tip node, counter-clockwise [N m].
    pub tip_moment: f64,
}

/// A static problem: a clamped beam of given length and mesh.
#[derive(Debug, Clone, PartialEq)]
pub struct StaticProblem {
    pub beam: BeamParams,
    pub length: f64,
    pub elements: usize,
    pub load: StaticLoad,
    /// Relative Newton tolerance on residual and increment.
    pub tolerance: f64,
    pub max_iterations: u32,
}

impl StaticProblem {
    /// The fully deployed cantilever of a configuration under its gravity,
    /// the weight of its tip body (`[tip]`) a dead tip force.
    pub fn full_length(params: &Params) -> Self {
        let g = params.environment.gravity;
        let tip_force = params
            .tip
            .map_or([0.0; 2], |tip| [tip.mass * g[0], tip.mass * g[1]]);
        Self {
            beam: params.beam.clone(),
            length: params.deployment.max_length,
            elements: params.solver.elements,
            load: StaticLoad {
                gravity: g,
                tip_force,
                tip_moment: 0.0,
            },
            tolerance: params.solver.newton_tolerance,
            max_iterations: params.solver.max_newton_iterations,
        }
    }
}

/// Equilibrium shape and stress resultants.
#[derive(Debug, Clone, PartialEq)]
pub struct StaticSolution {
    pub length: f64,
    /// Root first.
    pub nodes: Vec<NodePose>,
    pub elements: Vec<ElementForces>,
    pub load_steps: u32,
    /// Newton iterations in all, those leaving an unstable equilibrium
    /// included.
    pub newton_iterations: u32,
    /// The number of negative eigenvalues of the tangent stiffness at this
    /// shape (its free nodes): 0 for a stable equilibrium. A singular pivot
    /// block (an eigenvalue exactly zero) counts as one.
    pub negative_eigenvalues: usize,
    /// The unstable equilibrium the load stepping reached first, when this
    /// stable one was found by leaving it along its unstable mode.
    pub left_unstable: Option<UnstableEquilibrium>,
}

/// An unstable equilibrium the static solve left for a stable one.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct UnstableEquilibrium {
    /// Its number of negative eigenvalues of the tangent stiffness.
    pub negative_eigenvalues: usize,
    pub tip: NodePose,
}

impl StaticSolution {
    pub fn tip(&self) -> NodePose {
        *self.nodes.last().expect("at least two nodes")
    }

    /// A strict local minimum of the potential energy.
    pub fn is_stable(&self) -> bool {
        self.negative_eigenvalues == 0
    }
}

/// The load stepping could not reach the full load.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error(
    "static solve failed at load factor {load_factor:.4}: scaled residual {residual:.3e} \
     after {iterations} Newton iterations (load increment cut to {increment:.2e})"
)]
pub struct StaticError {
    pub load_factor: f64,
    pub residual: f64,
    pub iterations: u32,
    pub increment: f64,
}

/// Where load stepping gave up: the load factor reached, the last
/// attempt's scaled residual and iterations, the increment cut to.
pub(crate) struct LoadSteppingFailure {
    pub load_factor: f64,
    pub residual: f64,
    pub iterations: u32,
    pub increment: f64,
}

/// The load stepping of both models' static solves: the load factor goes
/// from 0 to 1 in increments that grow by half after an easy step (at most
/// 6 iterations) and are halved after a failed one; `newton_at(target)`
/// solves at the load factor `target` from the last equilibrium and keeps
/// the result only on success, returning its iterations or (residual,
/// iterations). Returns the load steps and Newton iterations.
pub(crate) fn follow_load(
    mut newton_at: impl FnMut(f64) -> Result<u32, (f64, u32)>,
) -> Result<(u32, u32), LoadSteppingFailure> {
    let min_increment = 1e-7;
    let mut lambda = 0.0;
    let mut increment: f64 = 0.125;
    let (mut load_steps, mut total_iterations) = (0, 0);
    while lambda < 1.0 {
        let target = (lambda + increment).min(1.0);
        match newton_at(target) {
            Ok(iterations) => {
                lambda = target;
                load_steps += 1;
                total_iterations += iterations;
                if iterations <= 6 {
                    increment *= 1.5;
                }
            }
            Err((residual, iterations)) => {
                increment *= 0.5;
                if increment < min_increment {
                    return Err(LoadSteppingFailure {
                        load_factor: lambda,
                        residual,
                        iterations,
                        increment,
                    });
                }
            }
        }
    }
    Ok((load_steps, total_iterations))
}

/// The nodal loads of a static solve: the full load, lumped at the nodes,
/// and the load of the current step (a factor of it).
pub(crate) struct LoadFactor {
    pub full: Vec<f64>,
    pub current: Vec<f64>,
}

impl LoadFactor {
    /// `full` on, no load yet.
    pub fn new(full: Vec<f64>) -> Self {
        Self {
            current: vec![0.0; full.len()],
            full,
        }
    }
}

/// A discretized static problem as both models' solves see it: its
/// unknowns (`State`), Newton's steps on them, the inertia of the tangent
/// and the potential. The load stepping ([`follow`]), Newton ([`newton`])
/// and the way from an unstable equilibrium to a stable one
/// ([`leave_for_a_stable_equilibrium`], module docs) are written once over
/// it; the planar solve's unknowns are `(x, y, theta)` per node, the
/// spatial one's positions and rotations updated through the exponential
/// map.
pub(crate) trait StaticSystem {
    type State: Clone;

    /// Newton's relative tolerance on residual and increment, and its
    /// iteration limit.
    fn newton_limits(&self) -> (f64, u32);

    /// The full load and the load of the current step.
    fn loads(&mut self) -> &mut LoadFactor;

    /// Puts the load at `factor` times the full load.
    fn set_load_factor(&mut self, factor: f64) {
        let loads = self.loads();
        for (f, full) in loads.current.iter_mut().zip(&loads.full) {
            *f = factor * full;
        }
    }

    /// Puts the full load on.
    fn set_full_load(&mut self) {
        let loads = self.loads();
        loads.current.copy_from_slice(&loads.full);
    }

    /// Assembles the tangent and the residual `S(state) - load`; returns
    /// the residual scaled by the load or the internal force.
    fn assemble(&mut self, state: &Self::State) -> f64;

    /// After [`Self::assemble`]: solves for Newton's increment, applies it
    /// to `state` and returns its largest entry (positions relative to
    /// the length, angles in radians); `None` for a singular tangent.
    fn newton_update(&mut self, state: &mut Self::State) -> Option<f64>;

    /// The inertia of the tangent at `state` under the full load: its
    /// number of negative eigenvalues on the free nodes and the scaled
    /// residual, a direction of negative curvature kept for
    /// [`Self::displace`]; `None` where the residual is not finite or no
    /// inertia can be had.
    fn descent_inertia(&mut self, state: &Self::State) -> Option<(usize, f64)>;

    /// The number of negative eigenvalues of the tangent at `state` (a
    /// singular pivot counts as one).
    fn negative_eigenvalues(&mut self, state: &Self::State) -> usize;

    /// The potential energy under the full load.
    fn potential(&self, state: &Self::State) -> f64;

    /// The round-off level of [`Self::potential`] at `state`.
    fn potential_round_off(&self, state: &Self::State) -> f64;

    /// Starts a proximal step from `state`: keeps `|diag K(state)|` as
    /// the step's metric `D` and sets the step's accumulated increment
    /// `dx` to zero.
    fn begin_proximal(&mut self, state: &Self::State);

    /// One Newton iteration on the proximal problem `grad Pi(state) +
    /// shift D dx = 0` (full load) with the matrix `K + shift |diag K|`:
    /// applies the increment to `state` and `dx` and returns its largest
    /// entry (as [`Self::newton_update`]); `Some(None)` where that matrix
    /// is not definite, `None` to give up.
    fn proximal_update(&mut self, state: &mut Self::State, shift: f64) -> Option<Option<f64>>;

    /// The largest entry of the direction of negative curvature
    /// (positions relative to the length, angles in radians).
    fn direction_size(&self) -> f64;

    /// `trial` = `state` moved by `t` times the direction of negative
    /// curvature.
    fn displace(&mut self, state: &Self::State, t: f64, trial: &mut Self::State);
}

/// The largest entry of the free nodes' unknowns in `v`, `per_node` to a
/// node (the root's first), those from `first_angle` on in a node angles
/// in radians, the others positions taken relative to `length`: the size
/// of a Newton increment or of a direction of negative curvature for
/// [`StaticSystem::newton_update`] and [`StaticSystem::direction_size`].
pub(crate) fn largest_relative_entry(
    v: &[f64],
    per_node: usize,
    first_angle: usize,
    length: f64,
) -> f64 {
    v.iter()
        .enumerate()
        .skip(per_node)
        .map(|(i, d)| {
            d.abs()
                / if i % per_node >= first_angle {
                    1.0
                } else {
                    length
                }
        })
        .fold(0.0, f64::max)
}

/// The largest Newton increment (relative to the length, or in radians)
/// before Newton is taken to have left the basin of the solution.
const MAX_NEWTON_INCREMENT: f64 = 10.0;

/// Newton on `S(state) - load = 0` from `state`; returns its iterations or
/// (scaled residual, iterations). `state` is left where Newton stopped.
pub(crate) fn newton<S: StaticSystem>(
    system: &mut S,
    state: &mut S::State,
) -> Result<u32, (f64, u32)> {
    let (tol, max_iterations) = system.newton_limits();
    let mut residual = f64::INFINITY;
    for iteration in 1..=max_iterations {
        residual = system.assemble(state);
        if !residual.is_finite() {
            return Err((residual, iteration));
        }
        let Some(increment) = system.newton_update(state) else {
            return Err((f64::NAN, iteration));
        };
        if !increment.is_finite() || increment > MAX_NEWTON_INCREMENT {
            return Err((residual, iteration));
        }
        if residual <= tol && increment <= tol {
            return Ok(iteration);
        }
    }
    Err((residual, max_iterations))
}

/// Follows the equilibrium `state` of no load to the full load
/// ([`follow_load`]), each load step by [`newton`] from the last
/// equilibrium. Returns the load steps and Newton iterations.
pub(crate) fn follow<S: StaticSystem>(
    system: &mut S,
    state: &mut S::State,
) -> Result<(u32, u32), LoadSteppingFailure> {
    let mut trial = state.clone();
    follow_load(|target| {
        system.set_load_factor(target);
        trial.clone_from(state);
        let outcome = newton(system, &mut trial);
        if outcome.is_ok() {
            state.clone_from(&trial);
        }
        outcome
    })
}

/// An unstable equilibrium left for a stable one ([`leave_if_unstable`]).
pub(crate) struct LeftUnstable<S> {
    pub negative_eigenvalues: usize,
    pub saddle: S,
    /// The Newton iterations the way to the stable one took.
    pub iterations: u32,
}

/// Where the equilibrium `state` is unstable (`negative` eigenvalues) and
/// a stable one is found from it ([`leave_for_a_stable_equilibrium`]),
/// `state` becomes the stable one and the unstable one is returned.
pub(crate) fn leave_if_unstable<S: StaticSystem>(
    system: &mut S,
    state: &mut S::State,
    negative: usize,
) -> Option<LeftUnstable<S::State>> {
    if negative == 0 {
        return None;
    }
    let (stable, iterations) = leave_for_a_stable_equilibrium(system, state)?;
    Some(LeftUnstable {
        negative_eigenvalues: negative,
        saddle: std::mem::replace(state, stable),
        iterations,
    })
}

/// Leaves the unstable equilibrium `saddle` of the full load along its
/// direction of negative curvature, once on each side, and descends on
/// the potential to a stable equilibrium (module docs); of the two, the
/// one of lower potential. Returns it with the Newton iterations it took,
/// or `None`.
pub(crate) fn leave_for_a_stable_equilibrium<S: StaticSystem>(
    system: &mut S,
    saddle: &S::State,
) -> Option<(S::State, u32)> {
    let mut best: Option<(S::State, f64)> = None;
    let mut iterations = 0;
    for side in [1.0, -1.0] {
        if let Some((state, n)) = descend(system, saddle, side) {
            iterations += n;
            let potential = system.potential(&state);
            if best.as_ref().is_none_or(|(_, p)| potential < *p) {
                best = Some((state, potential));
            }
        }
    }
    best.map(|(state, _)| (state, iterations))
}

/// Descent steps before [`leave_for_a_stable_equilibrium`] gives up on a
/// side. The most any test or the measured cases of the module docs take
/// is 452 (the spatial upright strip at 4 m with the imperfection out of
/// the plane: module docs of `core::spatial::statics`); about twice that.
/// It was 8,000 for the Levenberg-Marquardt descent (4,188).
const MAX_DESCENT_STEPS: u32 = 1000;

/// Newton iterations on one proximal step before it counts as failed
/// (its shift then raised tenfold), and the largest increment (relative
/// to the length, or in radians) at which they have converged.
const PROXIMAL_ITERATIONS: u32 = 10;
const PROXIMAL_TOLERANCE: f64 = 1e-8;

/// A proximal step that converged within this many Newton iterations was
/// easy: the next one is tried with the shift times `SHIFT_DOWN`; a failed
/// one is tried again with it times `SHIFT_UP`. (Tenfold both ways, with
/// four iterations easy, the shift went back and forth between two values
/// with a failed try every other step: the strip on edge of
/// `tests/spatial_statics.rs` at 1.3 times Prandtl's load took 967 steps
/// on a side, 429 now.)
const EASY_PROXIMAL_STEP: u32 = 3;
const SHIFT_DOWN: f64 = 0.3;
const SHIFT_UP: f64 = 4.0;

/// Leaves the saddle on the `side` (+1 or -1) of its direction of
/// negative curvature and descends on the potential by proximal steps,
/// plain Newton tried every eighth step and whenever `K` is definite
/// (module docs). Returns the stable equilibrium with the Newton
/// iterations it took.
fn descend<S: StaticSystem>(
    system: &mut S,
    saddle: &S::State,
    side: f64,
) -> Option<(S::State, u32)> {
    system.set_full_load();
    let mut state = saddle.clone();
    let mut trial = saddle.clone();
    // The shift, relative to each unknown's own diagonal entry.
    let mut shift: f64 = 1e-4;
    let mut iterations = 0;
    for descent in 1..=MAX_DESCENT_STEPS {
        let (negative, residual) = system.descent_inertia(&state)?;
        if negative > 0 && residual <= system.newton_limits().0 {
            // A saddle: no gradient to follow.
            leave_along_the_direction(system, &mut state, &mut trial, side)?;
            continue;
        }
        // Every few steps, and as soon as K is definite, try Newton from
        // here: in the stable equilibrium's basin it gets there at once.
        if negative == 0 || descent % 8 == 0 {
            trial.clone_from(&state);
            if let Ok(n) = newton(system, &mut trial) {
                iterations += n;
                if system.negative_eigenvalues(&trial) == 0 {
                    return Some((trial, iterations));
                }
            }
        }
        shift = proximal_step(system, &mut state, &mut trial, shift, &mut iterations)?;
    }
    None
}

/// One proximal step of the descent from `state` (module docs): Newton on
/// `grad Pi(x) + shift D (x - state) = 0`, the shift raised tenfold until
/// it converges with `K + shift |diag K|` definite at every iteration and
/// lowers the potential. Moves `state` there, adds the Newton iterations
/// to `iterations` and returns the shift for the next step (a tenth of
/// this one after an easy step); `None` where no shift up to 1e8 does.
fn proximal_step<S: StaticSystem>(
    system: &mut S,
    state: &mut S::State,
    trial: &mut S::State,
    mut shift: f64,
    iterations: &mut u32,
) -> Option<f64> {
    let start = system.potential(state);
    let round_off = system.potential_round_off(state);
    loop {
        system.begin_proximal(state);
        trial.clone_from(state);
        let mut converged = None;
        for inner in 1..=PROXIMAL_ITERATIONS {
            *iterations += 1;
            match system.proximal_update(trial, shift)? {
                Some(size) if size <= PROXIMAL_TOLERANCE => {
                    converged = Some(inner);
                    break;
                }
                Some(size) if size <= MAX_NEWTON_INCREMENT => {}
                _ => break,
            }
        }
        if let Some(inner) = converged {
            if system.potential(trial) <= start + round_off {
                state.clone_from(trial);
                return Some(if inner <= EASY_PROXIMAL_STEP {
                    shift * SHIFT_DOWN
                } else {
                    shift
                });
            }
        }
        shift *= SHIFT_UP;
        if shift > 1e8 {
            return None;
        }
    }
}

/// Moves `state` along `side` times the direction of negative curvature
/// to where the potential is lowest on a doubling search from a millionth
/// of the length (or of a radian) for the largest unknown.
fn leave_along_the_direction<S: StaticSystem>(
    system: &mut S,
    state: &mut S::State,
    trial: &mut S::State,
    side: f64,
) -> Option<()> {
    let unit = 1e-6 / system.direction_size();
    if !unit.is_finite() {
        return None;
    }
    let mut best = (system.potential(state), 0.0);
    let mut t = unit;
    for _ in 0..40 {
        system.displace(state, side * t, trial);
        let p = system.potential(trial);
        if p >= best.0 {
            break;
        }
        best = (p, side * t);
        t *= 2.0;
    }
    if best.1 == 0.0 {
        return None;
    }
    system.displace(state, best.1, trial);
    state.clone_from(trial);
    Some(())
}

/// Solves the static problem.
pub fn solve_static(problem: &StaticProblem) -> Result<StaticSolution, StaticError> {
    let n = problem.elements;
    let mut system = System::new(problem);
    let l = system.l;
    let mut q: Vec<f64> = (0..3 * (n + 1))
        .map(|i| if i % 3 == 0 { (i / 3) as f64 * l } else { 0.0 })
        .collect();
    let (load_steps, mut newton_iterations) =
        follow(&mut system, &mut q).map_err(|f| StaticError {
            load_factor: f.load_factor,
            residual: f.residual,
            iterations: f.iterations,
            increment: f.increment,
        })?;

    let mut negative_eigenvalues = system.inertia(&q).negative;
    let left = leave_if_unstable(&mut system, &mut q, negative_eigenvalues);
    let left_unstable = left.map(|left| {
        newton_iterations += left.iterations;
        negative_eigenvalues = 0;
        UnstableEquilibrium {
            negative_eigenvalues: left.negative_eigenvalues,
            tip: node_pose(&left.saddle, n),
        }
    });

    let nodes = (0..=n).map(|i| node_pose(&q, i)).collect();
    let elements = (0..n)
        .map(|e| {
            let qe = Vector6::from_column_slice(&q[3 * e..3 * e + 6]);
            let (axial_force, shear_force, bending_moment) =
                element::section_strains(&qe, l).resultants(&system.k);
            ElementForces {
                axial_force,
                shear_force,
                bending_moment,
            }
        })
        .collect();
    Ok(StaticSolution {
        length: problem.length,
        nodes,
        elements,
        load_steps,
        newton_iterations,
        negative_eigenvalues,
        left_unstable,
    })
}

fn node_pose(q: &[f64], i: usize) -> NodePose {
    NodePose {
        x: q[3 * i],
        y: q[3 * i + 1],
        theta: q[3 * i + 2],
    }
}

/// The discrete static problem: element, loads, and the storage of its
/// Newton iterations.
struct System<'a> {
    problem: &'a StaticProblem,
    k: SectionStiffness,
    /// Element length.
    l: f64,
    /// The full load, lumped at the nodes, and the current step's.
    loads: LoadFactor,
    jac: BlockTridiagonal,
    /// `S(q) - f` after [`Self::assemble`], then Newton's increment.
    r: Vec<f64>,
    /// A direction of negative curvature after [`Self::inertia`].
    direction: Vec<f64>,
    /// The step of the descent.
    step: Vec<f64>,
    /// The proximal step's metric `|diag K|` and accumulated increment.
    metric: Vec<f64>,
    offset: Vec<f64>,
}

impl<'a> System<'a> {
    fn new(problem: &'a StaticProblem) -> Self {
        let n = problem.elements;
        let l = problem.length / n as f64;
        let m = problem.beam.mass_per_length;
        let dofs = 3 * (n + 1);
        let mut f_ext = vec![0.0; dofs];
        for e in 0..n {
            for node in [e, e + 1] {
                f_ext[3 * node] += m * problem.load.gravity[0] * 0.5 * l;
                f_ext[3 * node + 1] += m * problem.load.gravity[1] * 0.5 * l;
            }
        }
        f_ext[3 * n] += problem.load.tip_force[0];
        f_ext[3 * n + 1] += problem.load.tip_force[1];
        f_ext[3 * n + 2] += problem.load.tip_moment;
        Self {
            problem,
            k: SectionStiffness::from(&problem.beam),
            l,
            loads: LoadFactor::new(f_ext),
            jac: BlockTridiagonal::new(n + 1),
            r: vec![0.0; dofs],
            direction: vec![0.0; dofs],
            step: vec![0.0; dofs],
            metric: vec![0.0; dofs],
            offset: vec![0.0; dofs],
        }
    }

    /// Assembles the tangent `K` into `jac` and `r = S(q) - load`; returns
    /// the residual scaled by the larger of the applied load and the
    /// internal force (or its round-off level).
    fn assemble(&mut self, q: &[f64]) -> f64 {
        // Force scale: the larger of the applied load and the round-off level
        // of the internal force: positions of size L carry an error of eps L,
        // hence strains eps L / l; the floor asks for no more than 64 machine
        // epsilons of EA L / l.
        let (b, l) = (&self.problem.beam, self.l);
        let roundoff = 64.0 * f64::EPSILON / self.problem.tolerance;
        let load_scale = self
            .loads
            .current
            .iter()
            .fold(0.0f64, |acc, v| acc.max(v.abs()))
            .max(
                roundoff
                    * (self.problem.length / l)
                    * b.axial_stiffness
                        .max(b.shear_stiffness)
                        .max(b.bending_stiffness / l),
            );
        self.jac.clear();
        self.r.fill(0.0);
        let mut internal_scale: f64 = 0.0;
        for e in 0..self.problem.elements {
            let qe = Vector6::from_column_slice(&q[3 * e..3 * e + 6]);
            let (f, kt): (Vector6<f64>, Matrix6<f64>) =
                element::internal_force_and_tangent(&self.k, &qe, l);
            for i in 0..6 {
                self.r[3 * e + i] += f[i];
                internal_scale = internal_scale.max(f[i].abs());
            }
            self.jac.add_element(e, &kt);
        }
        for (r, f) in self.r.iter_mut().zip(&self.loads.current) {
            *r -= f;
        }
        self.r[3..].iter().fold(0.0f64, |acc, v| acc.max(v.abs())) / load_scale.max(internal_scale)
    }

    /// The inertia of `K(q)` on the free nodes, with a direction of negative
    /// curvature in `self.direction`. A singular pivot block counts as one
    /// negative eigenvalue (with no direction).
    fn inertia(&mut self, q: &[f64]) -> Inertia {
        self.assemble(q);
        self.jac.inertia(1, &mut self.direction).unwrap_or(Inertia {
            negative: 1,
            curvature: 0.0,
        })
    }

    /// The potential energy `sum W_e(q) - f . q` under the full load.
    fn potential(&self, q: &[f64]) -> f64 {
        let strain: f64 = (0..self.problem.elements)
            .map(|e| {
                let qe = Vector6::from_column_slice(&q[3 * e..3 * e + 6]);
                self.l * element::section_strains(&qe, self.l).energy_density(&self.k)
            })
            .sum();
        strain
            - self
                .loads
                .full
                .iter()
                .zip(q)
                .map(|(f, x)| f * x)
                .sum::<f64>()
    }

    /// The size of the potential's terms at `q` (the strain energy plus the
    /// load's work term by term, in absolute value): the scale of its
    /// round-off.
    fn potential_scale(&self, q: &[f64]) -> f64 {
        let work = self.loads.full.iter().zip(q);
        let signed: f64 = work.clone().map(|(f, x)| f * x).sum();
        let absolute: f64 = work.map(|(f, x)| (f * x).abs()).sum();
        self.potential(q) + signed + absolute
    }
}

impl StaticSystem for System<'_> {
    type State = Vec<f64>;

    fn newton_limits(&self) -> (f64, u32) {
        (self.problem.tolerance, self.problem.max_iterations)
    }

    fn loads(&mut self) -> &mut LoadFactor {
        &mut self.loads
    }

    fn assemble(&mut self, q: &Vec<f64>) -> f64 {
        System::assemble(self, q)
    }

    fn newton_update(&mut self, q: &mut Vec<f64>) -> Option<f64> {
        for v in self.r.iter_mut() {
            *v = -*v;
        }
        self.jac.solve_in_place(1, &mut self.r).ok()?;
        for (x, dx) in q.iter_mut().zip(&self.r).skip(3) {
            *x += dx;
        }
        Some(largest_relative_entry(&self.r, 3, 2, self.problem.length))
    }

    fn descent_inertia(&mut self, q: &Vec<f64>) -> Option<(usize, f64)> {
        let residual = System::assemble(self, q);
        if !residual.is_finite() {
            return None;
        }
        let inertia = self.jac.inertia(1, &mut self.direction).ok()?;
        Some((inertia.negative, residual))
    }

    fn negative_eigenvalues(&mut self, q: &Vec<f64>) -> usize {
        self.inertia(q).negative
    }

    fn potential(&self, q: &Vec<f64>) -> f64 {
        System::potential(self, q)
    }

    fn potential_round_off(&self, q: &Vec<f64>) -> f64 {
        64.0 * f64::EPSILON * self.potential_scale(q)
    }

    fn begin_proximal(&mut self, q: &Vec<f64>) {
        self.metric.fill(0.0);
        for e in 0..self.problem.elements {
            let qe = Vector6::from_column_slice(&q[3 * e..3 * e + 6]);
            let (_, kt) = element::internal_force_and_tangent(&self.k, &qe, self.l);
            for i in 0..6 {
                self.metric[3 * e + i] += kt[(i, i)];
            }
        }
        for d in &mut self.metric {
            *d = d.abs();
        }
        self.offset.fill(0.0);
    }

    fn proximal_update(&mut self, q: &mut Vec<f64>, shift: f64) -> Option<Option<f64>> {
        if !System::assemble(self, q).is_finite() {
            return None;
        }
        self.jac.shift_diagonal(1, shift);
        let definite = self
            .jac
            .inertia(1, &mut self.direction)
            .is_ok_and(|i| i.negative == 0);
        if !definite {
            return Some(None);
        }
        for ((s, r), (d, x)) in self
            .step
            .iter_mut()
            .zip(&self.r)
            .zip(self.metric.iter().zip(&self.offset))
        {
            *s = -(r + shift * d * x);
        }
        self.jac.solve_in_place(1, &mut self.step).ok()?;
        for ((x, o), dq) in q.iter_mut().zip(&mut self.offset).zip(&self.step).skip(3) {
            *x += dq;
            *o += dq;
        }
        Some(Some(largest_relative_entry(
            &self.step,
            3,
            2,
            self.problem.length,
        )))
    }

    fn direction_size(&self) -> f64 {
        largest_relative_entry(&self.direction, 3, 2, self.problem.length)
    }

    fn displace(&mut self, q: &Vec<f64>, t: f64, trial: &mut Vec<f64>) {
        for ((x, d), q0) in trial.iter_mut().zip(&self.direction).zip(q) {
            *x = q0 + t * d;
        }
    }
}
