//! Static equilibrium of the clamped beam at a fixed length (the paper's
//! "static deformation of a fully extruded cantilevered beam").
//!
//! Solves `S_u(q) = lambda (F_G + f_tip)` for the free nodes with the same
//! element ([`super::element`]) as the dynamics, by Newton-Raphson with
//! adaptive load stepping: `lambda` goes from 0 to 1 in increments that grow
//! after an easy step and are halved after a failed one, each load step
//! starting from the previous equilibrium.

use nalgebra::{Matrix6, Vector6};

use super::element::{self, SectionStiffness};
use super::linalg::BlockTridiagonal;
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
    /// The fully deployed cantilever of a configuration under its gravity.
    pub fn full_length(params: &Params) -> Self {
        Self {
            beam: params.beam.clone(),
            length: params.deployment.max_length,
            elements: params.solver.elements,
            load: StaticLoad {
                gravity: params.environment.gravity,
                tip_force: [0.0; 2],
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
    pub newton_iterations: u32,
}

impl StaticSolution {
    pub fn tip(&self) -> NodePose {
        *self.nodes.last().expect("at least two nodes")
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

/// Solves the static problem.
pub fn solve_static(problem: &StaticProblem) -> Result<StaticSolution, StaticError> {
    let n = problem.elements;
    let l = problem.length / n as f64;
    let k = SectionStiffness::from(&problem.beam);
    let m = problem.beam.mass_per_length;
    let dofs = 3 * (n + 1);
    let mut q = vec![0.0; dofs];
    for i in 0..=n {
        q[3 * i] = i as f64 * l;
    }
    // Full-load external force vector.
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

    let mut jac = BlockTridiagonal::new(n + 1);
    let mut r = vec![0.0; dofs];
    let mut trial = q.clone();
    let mut lambda = 0.0;
    let mut increment: f64 = 0.125;
    let mut load_steps = 0;
    let mut total_iterations = 0;
    let min_increment = 1e-7;

    while lambda < 1.0 {
        let target = (lambda + increment).min(1.0);
        trial.copy_from_slice(&q);
        match newton(problem, &k, l, &f_ext, target, &mut trial, &mut jac, &mut r) {
            Ok(iterations) => {
                q.copy_from_slice(&trial);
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
                    return Err(StaticError {
                        load_factor: lambda,
                        residual,
                        iterations,
                        increment,
                    });
                }
            }
        }
    }

    let nodes = (0..=n)
        .map(|i| NodePose {
            x: q[3 * i],
            y: q[3 * i + 1],
            theta: q[3 * i + 2],
        })
        .collect();
    let elements = (0..n)
        .map(|e| {
            let qe = Vector6::from_column_slice(&q[3 * e..3 * e + 6]);
            let (axial_force, shear_force, bending_moment) =
                element::section_strains(&qe, l).resultants(&k);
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
        newton_iterations: total_iterations,
    })
}

/// Newton on `S(q) - lambda f = 0`; returns iterations or (residual, iterations).
#[allow(clippy::too_many_arguments)]
fn newton(
    problem: &StaticProblem,
    k: &SectionStiffness,
    l: f64,
    f_ext: &[f64],
    lambda: f64,
    q: &mut [f64],
    jac: &mut BlockTridiagonal,
    r: &mut [f64],
) -> Result<u32, (f64, u32)> {
    let n = problem.elements;
    let tol = problem.tolerance;
    // Force scale: the larger of the applied load and the round-off level of
    // the internal force: positions of size L carry an error of eps L, hence
    // strains eps L / l; the floor asks for no more than 64 machine epsilons
    // of EA L / l.
    let b = &problem.beam;
    let roundoff = 64.0 * f64::EPSILON / tol;
    let load_scale = f_ext.iter().fold(0.0f64, |acc, v| acc.max(v.abs())).max(
        roundoff
            * (problem.length / l)
            * b.axial_stiffness
                .max(b.shear_stiffness)
                .max(b.bending_stiffness / l),
    );
    let mut residual = f64::INFINITY;
    for iteration in 1..=problem.max_iterations {
        jac.clear();
        r.fill(0.0);
        let mut internal_scale: f64 = 0.0;
        for e in 0..n {
            let qe = Vector6::from_column_slice(&q[3 * e..3 * e + 6]);
            let (f, kt): (Vector6<f64>, Matrix6<f64>) =
                element::internal_force_and_tangent(k, &qe, l);
            for i in 0..6 {
                r[3 * e + i] += f[i];
                internal_scale = internal_scale.max(f[i].abs());
            }
            jac.add_element(e, &kt);
        }
        for i in 0..r.len() {
            r[i] -= lambda * f_ext[i];
        }
        residual =
            r[3..].iter().fold(0.0f64, |acc, v| acc.max(v.abs())) / load_scale.max(internal_scale);
        if !residual.is_finite() {
            return Err((residual, iteration));
        }
        for v in r.iter_mut() {
            *v = -*v;
        }
        if jac.solve_in_place(1, r).is_err() {
            return Err((f64::NAN, iteration));
        }
        let mut inc: f64 = 0.0;
        for i in 3..q.len() {
            q[i] += r[i];
            let scale = if i % 3 == 2 { 1.0 } else { problem.length };
            inc = inc.max(r[i].abs() / scale);
        }
        if !inc.is_finite() || inc > 10.0 {
            return Err((residual, iteration));
        }
        if residual <= tol && inc <= tol {
            return Ok(iteration);
        }
        // A converged residual with a tiny increment is only possible in the
        // first iteration of an already-converged start: accept it next pass.
    }
    Err((residual, problem.max_iterations))
}
