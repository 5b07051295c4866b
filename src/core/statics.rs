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
//! descent on `Pi` by Newton on `K + mu |diag K|`, `mu` raised tenfold until
//! the shifted matrix has no negative pivot and the step lowers `Pi`, and
//! lowered tenfold after each step taken (Levenberg-Marquardt on the
//! potential). Every eighth step, and whenever `K` itself is definite,
//! plain Newton is tried from the current point: once in the basin of a
//! stable equilibrium it gets there in a few iterations, where the descent
//! alone, held back by the stiff axial coupling (`EA L^2 / EI` of order
//! 10^7 in the default strip), would take thousands. Of the stable
//! equilibria found on the two sides the one of lower potential is kept
//! (with an imperfection, the shape that bends with it), and the solution
//! says which unstable one it left ([`StaticSolution::left_unstable`]).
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
    /// Force applied at the tip node [N].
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

/// Solves the static problem.
pub fn solve_static(problem: &StaticProblem) -> Result<StaticSolution, StaticError> {
    let n = problem.elements;
    let mut system = System::new(problem);
    let l = system.l;
    let mut q: Vec<f64> = (0..3 * (n + 1))
        .map(|i| if i % 3 == 0 { (i / 3) as f64 * l } else { 0.0 })
        .collect();
    let no_load = vec![0.0; q.len()];
    let full_load = system.f_ext.clone();
    let (load_steps, mut newton_iterations) = system.follow(&mut q, &no_load, &full_load)?;

    let mut negative_eigenvalues = system.inertia(&q).negative;
    let mut left_unstable = None;
    if negative_eigenvalues > 0 {
        if let Some((stable, iterations)) = system.leave_for_a_stable_equilibrium(&q) {
            left_unstable = Some(UnstableEquilibrium {
                negative_eigenvalues,
                tip: node_pose(&q, n),
            });
            newton_iterations += iterations;
            negative_eigenvalues = 0;
            q = stable;
        }
    }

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
    /// The full load, lumped at the nodes.
    f_ext: Vec<f64>,
    jac: BlockTridiagonal,
    /// `S(q) - f` after [`Self::assemble`], then Newton's increment.
    r: Vec<f64>,
    /// The load of the current step.
    load: Vec<f64>,
    trial: Vec<f64>,
    /// A direction of negative curvature after [`Self::inertia`].
    direction: Vec<f64>,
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
            f_ext,
            jac: BlockTridiagonal::new(n + 1),
            r: vec![0.0; dofs],
            load: vec![0.0; dofs],
            trial: vec![0.0; dofs],
            direction: vec![0.0; dofs],
        }
    }

    /// Follows the equilibrium `q` of the load `from` as the load goes
    /// linearly to `to` ([`follow_load`]). Returns the load steps and Newton
    /// iterations.
    fn follow(
        &mut self,
        q: &mut [f64],
        from: &[f64],
        to: &[f64],
    ) -> Result<(u32, u32), StaticError> {
        follow_load(|target| {
            for ((f, a), b) in self.load.iter_mut().zip(from).zip(to) {
                *f = a + target * (b - a);
            }
            let mut trial = std::mem::take(&mut self.trial);
            trial.copy_from_slice(q);
            let outcome = self.newton(&mut trial);
            self.trial = trial;
            if outcome.is_ok() {
                q.copy_from_slice(&self.trial);
            }
            outcome
        })
        .map_err(|f| StaticError {
            load_factor: f.load_factor,
            residual: f.residual,
            iterations: f.iterations,
            increment: f.increment,
        })
    }

    /// Newton on `S(q) - load = 0`; returns iterations or (residual,
    /// iterations).
    fn newton(&mut self, q: &mut [f64]) -> Result<u32, (f64, u32)> {
        let tol = self.problem.tolerance;
        let mut residual = f64::INFINITY;
        for iteration in 1..=self.problem.max_iterations {
            residual = self.assemble(q);
            if !residual.is_finite() {
                return Err((residual, iteration));
            }
            for v in self.r.iter_mut() {
                *v = -*v;
            }
            if self.jac.solve_in_place(1, &mut self.r).is_err() {
                return Err((f64::NAN, iteration));
            }
            let mut inc: f64 = 0.0;
            for (i, (x, dx)) in q.iter_mut().zip(&self.r).enumerate().skip(3) {
                *x += dx;
                let scale = if i % 3 == 2 { 1.0 } else { self.problem.length };
                inc = inc.max(dx.abs() / scale);
            }
            if !inc.is_finite() || inc > 10.0 {
                return Err((residual, iteration));
            }
            if residual <= tol && inc <= tol {
                return Ok(iteration);
            }
        }
        Err((residual, self.problem.max_iterations))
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
            .load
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
        for (r, f) in self.r.iter_mut().zip(&self.load) {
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
        strain - self.f_ext.iter().zip(q).map(|(f, x)| f * x).sum::<f64>()
    }

    /// Leaves the unstable equilibrium `saddle` of the full load along its
    /// direction of negative curvature and descends on the potential to a
    /// stable equilibrium (see the module docs). Returns it with the Newton
    /// iterations it took, or `None`.
    fn leave_for_a_stable_equilibrium(&mut self, saddle: &[f64]) -> Option<(Vec<f64>, u32)> {
        let mut best: Option<(Vec<f64>, f64)> = None;
        let mut iterations = 0;
        for side in [1.0, -1.0] {
            if let Some((q, n)) = self.descend(saddle, side) {
                iterations += n;
                let potential = self.potential(&q);
                if best.as_ref().is_none_or(|(_, p)| potential < *p) {
                    best = Some((q, potential));
                }
            }
        }
        best.map(|(q, _)| (q, iterations))
    }

    /// Leaves the saddle on the `side` (+1 or -1) of its direction of
    /// negative curvature and descends (see the module docs).
    fn descend(&mut self, saddle: &[f64], side: f64) -> Option<(Vec<f64>, u32)> {
        let tol = self.problem.tolerance;
        self.load.copy_from_slice(&self.f_ext);
        let mut q = saddle.to_vec();
        let mut trial = q.clone();
        let mut step = vec![0.0; q.len()];
        // The shift, relative to each unknown's own diagonal entry.
        let mut shift: f64 = 1e-4;
        let mut iterations = 0;
        for descent in 1..=Self::MAX_DESCENT_STEPS {
            let residual = self.assemble(&q);
            if !residual.is_finite() {
                return None;
            }
            let inertia = self.jac.inertia(1, &mut self.direction).ok()?;
            if inertia.negative > 0 && residual <= tol {
                // A saddle: no gradient to follow.
                self.leave_along_the_direction(&mut q, &mut trial, side)?;
                continue;
            }
            // Every few steps, and as soon as K is definite, try Newton from
            // here: in the stable equilibrium's basin it gets there at once.
            if inertia.negative == 0 || descent % 8 == 0 {
                trial.copy_from_slice(&q);
                let newton = self.newton(&mut trial);
                if let Ok(n) = newton {
                    iterations += n;
                    if self.inertia(&trial).negative == 0 {
                        return Some((trial, iterations));
                    }
                }
            }
            // Newton on K + shift |diag K|: the shift raised tenfold until the
            // matrix has no negative pivot and the step lowers the potential,
            // lowered tenfold after each step taken.
            let start = self.potential(&q);
            let round_off = 64.0 * f64::EPSILON * self.potential_scale(&q);
            loop {
                self.assemble(&q);
                self.jac.shift_diagonal(1, shift);
                let definite = self
                    .jac
                    .inertia(1, &mut self.direction)
                    .is_ok_and(|i| i.negative == 0);
                if definite {
                    for (s, r) in step.iter_mut().zip(&self.r) {
                        *s = -r;
                    }
                    self.jac.solve_in_place(1, &mut step).ok()?;
                    for ((x, q0), dq) in trial.iter_mut().zip(&q).zip(&step).skip(3) {
                        *x = q0 + dq;
                    }
                    if self.potential(&trial) <= start + round_off {
                        q.copy_from_slice(&trial);
                        shift *= 0.1;
                        iterations += 1;
                        break;
                    }
                }
                shift *= 10.0;
                if shift > 1e8 {
                    return None;
                }
            }
        }
        None
    }

    /// Descent steps before [`Self::leave_for_a_stable_equilibrium`] gives up.
    const MAX_DESCENT_STEPS: u32 = 2000;

    /// Moves `q` along `side * self.direction` to where the potential is
    /// lowest on a doubling search from a millionth of the length (or of a
    /// radian) for the largest unknown.
    fn leave_along_the_direction(&self, q: &mut [f64], trial: &mut [f64], side: f64) -> Option<()> {
        let length = self.problem.length;
        let largest = self
            .direction
            .iter()
            .enumerate()
            .skip(3)
            .map(|(i, d)| d.abs() / if i % 3 == 2 { 1.0 } else { length })
            .fold(0.0, f64::max);
        let unit = 1e-6 / largest;
        if !unit.is_finite() {
            return None;
        }
        let start = self.potential(q);
        let mut best = (start, 0.0);
        let mut t = unit;
        for _ in 0..40 {
            for ((x, d), q0) in trial.iter_mut().zip(&self.direction).zip(q.iter()) {
                *x = q0 + side * t * d;
            }
            let p = self.potential(trial);
            if p >= best.0 {
                break;
            }
            best = (p, side * t);
            t *= 2.0;
        }
        if best.1 == 0.0 {
            return None;
        }
        for (x, d) in q.iter_mut().zip(&self.direction) {
            *x += best.1 * d;
        }
        Some(())
    }

    /// The size of the potential's terms at `q` (the strain energy plus the
    /// load's work term by term, in absolute value): the scale of its
    /// round-off.
    fn potential_scale(&self, q: &[f64]) -> f64 {
        let work = self.f_ext.iter().zip(q);
        let signed: f64 = work.clone().map(|(f, x)| f * x).sum();
        let absolute: f64 = work.map(|(f, x)| (f * x).abs()).sum();
        self.potential(q) + signed + absolute
    }
}
