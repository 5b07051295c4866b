//! The high-frequency dissipation of the deploying spatial rod (the module
//! docs of [`super`], "The high-frequency dissipation"): the velocity term
//! of the translations' relation, `w = dw` on a clamped rod and `w = dw -
//! M1 Y beta` (projected off the six rigid motions) in free flight, its
//! tangent (the projection's rank-6 part solved by
//! [`SpatialTridiagonal::solve_with_low_rank_update`]), the nodal rigid
//! bodies' velocity term (X6), and their dissipation for the energy
//! audit. A child module of [`super`], so that it reads the
//! rod's fields without widening them.

use nalgebra::{Matrix2, Matrix3, SMatrix, Vector3};

use crate::core::grid::{GridInstant, KineticMatrices};
use crate::core::params::BaseMode;

use super::super::discrete::N;
use super::super::dynamics::{nodal_rigid_body, SpatialDynamicsError};
#[cfg(doc)]
use super::super::linalg::SpatialTridiagonal;
use super::super::linalg::LOW_RANK;
use super::{add_kinetic_tangent, SpatialDeployment, SpatialDeploymentProblem};

/// Refuses `chi` outside [0, 1], and `chi > 0` on a free hub (unlike the
/// planar model's (P6), the velocity term is not projected off the
/// rotation about the hub axis here yet, module docs of [`super`], "A free
/// hub"), naming `high_frequency_dissipation`.
pub(super) fn validate(p: &SpatialDeploymentProblem) -> Result<(), SpatialDynamicsError> {
    let chi = p.high_frequency_dissipation;
    if !(0.0..=1.0).contains(&chi) {
        return Err(SpatialDynamicsError::Invalid {
            what: "high_frequency_dissipation",
            value: format!("{chi:?}"),
            accepted: "a number in [0, 1] (0: the conserving scheme)",
        });
    }
    if chi > 0.0 && p.base.mode == BaseMode::Free {
        return Err(SpatialDynamicsError::Invalid {
            what: "high_frequency_dissipation",
            value: format!("{chi:?} with base.mode {:?}", p.base.mode),
            accepted: "0 on a free hub in the spatial model (its velocity term does not keep \
                       the angular momentum of rod and hub yet; the planar model's does); any \
                       value in [0, 1] on base.mode = \"fixed\" or \"prescribed\"",
        });
    }
    Ok(())
}

/// The regularization of the rotations' 3x3 matrix `G' = Y'^T M1 Y'`:
/// `G' + 2 eps tr(S') I` (module docs of [`super`], (X4)), so that the
/// collinear increments of a straight rod (a singular `G'`) still give a
/// bounded `beta`.
const REGULARIZATION: f64 = 2.0 * f64::EPSILON;

/// The workspace of the dissipation's velocity term, allocated once.
#[derive(Debug, Clone)]
pub(super) struct Workspace {
    /// `M1 dq` and `M2 dq` of the iterate, 3 per node (the tip body's mass
    /// in `M1`).
    pub m1dq: Vec<f64>,
    pub m2dq: Vec<f64>,
    /// The audit's grid velocity change, 3 per node.
    du: Vec<f64>,
    /// The rank-6 part of the tangent, `U` and `C` (module docs of
    /// [`super`], (X5)), [`LOW_RANK`] columns of `6 (n + 1)` each: the
    /// rotations' three (`-chi/h [v']x G'^-1`, `C_r`), then the
    /// translations' three (`chi/h m_i / M`, `C_t`).
    pub u: Vec<f64>,
    pub c: Vec<f64>,
    /// The lumped masses `m_i` (the rows of `rhoA M1` summed, the tip
    /// body's on the tip node), 1 per node.
    mass: Vec<f64>,
    /// The rotations' `beta`, the translations' `t` and the centre of
    /// mass's step `dc` of the iterate.
    beta: Vector3<f64>,
    translation: Vector3<f64>,
    centre: Vector3<f64>,
    /// The last assembly has the rank-6 part in its tangent.
    pub low_rank: bool,
}

impl Workspace {
    /// Empty at `chi = 0` (the conserving scheme uses none of it).
    pub fn new(elements: usize, chi: f64) -> Self {
        let nodes = if chi > 0.0 { elements + 1 } else { 0 };
        Self {
            m1dq: vec![0.0; 3 * nodes],
            m2dq: vec![0.0; 3 * nodes],
            du: vec![0.0; 3 * nodes],
            u: vec![0.0; 6 * LOW_RANK * nodes],
            c: vec![0.0; 6 * LOW_RANK * nodes],
            mass: vec![0.0; nodes],
            beta: Vector3::zeros(),
            translation: Vector3::zeros(),
            centre: Vector3::zeros(),
            low_rank: false,
        }
    }

    /// Zeroes the iterate's terms (nothing to do at `chi = 0`).
    pub fn clear(&mut self) {
        self.m1dq.fill(0.0);
        self.m2dq.fill(0.0);
        self.c.fill(0.0);
        self.beta = Vector3::zeros();
        self.translation = Vector3::zeros();
        self.centre = Vector3::zeros();
        self.low_rank = false;
    }

    /// Adds an element side's row of `rhoA M1 dq` and `rhoA M2 dq` to the
    /// translation `dof` (`dq` the element's two increments of it).
    #[inline]
    pub fn add_products(
        &mut self,
        dof: usize,
        mu: f64,
        [m1, m2]: [&Matrix2<f64>; 2],
        side: usize,
        dq: [f64; 2],
    ) {
        self.m1dq[dof] += mu * (m1[(side, 0)] * dq[0] + m1[(side, 1)] * dq[1]);
        self.m2dq[dof] += mu * (m2[(side, 0)] * dq[0] + m2[(side, 1)] * dq[1]);
    }
}

fn node_vector(x: &[f64], i: usize) -> Vector3<f64> {
    Vector3::new(x[3 * i], x[3 * i + 1], x[3 * i + 2])
}

/// The rotations' `beta` from `S' = sum_i dq'_i (M1 dq')_i^T` and `s' =
/// sum_i dq'_i x dw_i` (`dq'` the increments relative to the centre of
/// mass's): `G' beta = s'` with the regularized `G' = (1 + 2 eps) tr(S') I
/// - S'` (= `Y'^T M1 Y' + 2 eps tr(S') I`), and `G'^-1`; `None` for
///   increments all equal (no rotation to project off).
fn projection_rate(s_mat: &Matrix3<f64>, s: &Vector3<f64>) -> Option<(Vector3<f64>, Matrix3<f64>)> {
    let trace = s_mat.trace();
    if !(trace > 0.0 && trace.is_finite()) {
        return None;
    }
    let sym = (s_mat + s_mat.transpose()) * 0.5;
    let g = Matrix3::identity() * ((1.0 + REGULARIZATION) * trace) - sym;
    let inverse = g.try_inverse()?;
    Some((inverse * s, inverse))
}

/// `y = rhoA M1 x` (plus the tip body's `m x_n`) on the elements'
/// kinetic matrices, 3 per node.
fn mass_times(kinetic: &[KineticMatrices], mu: f64, tip_mass: f64, x: &[f64], y: &mut [f64]) {
    y.fill(0.0);
    for (e, km) in kinetic.iter().enumerate() {
        for side in 0..2 {
            for c in 0..3 {
                let (xa, xb) = (x[3 * e + c], x[3 * e + 3 + c]);
                y[3 * (e + side) + c] += mu * (km.m1[(side, 0)] * xa + km.m1[(side, 1)] * xb);
            }
        }
    }
    let n = kinetic.len();
    for c in 0..3 {
        y[3 * n + c] += tip_mass * x[3 * n + c];
    }
}

/// The lumped masses `m_i = sum_j (rhoA M1)_ij` (plus the tip body's `m`
/// on the tip node): `M1` applied to a rigid translation, so that `sum_i
/// m_i dq_i / M` is the step of the centre of mass.
fn lumped_masses(kinetic: &[KineticMatrices], mu: f64, tip_mass: f64, mass: &mut [f64]) {
    mass.fill(0.0);
    for (e, km) in kinetic.iter().enumerate() {
        for side in 0..2 {
            mass[e + side] += mu * (km.m1[(side, 0)] + km.m1[(side, 1)]);
        }
    }
    mass[kinetic.len()] += tip_mass;
}

/// The nodal rigid body's relation with the velocity term (module docs of
/// [`super`], (X6)): in the body frame `J Tau / h = Pi_1 + theta dPi`,
/// `theta = (1 + chi)/2`, i.e. `pi_2 = cay(tau) (I tau / (theta h) - (1 -
/// theta)/theta pi_1)`: the conserving relation's `cay(tau) (2 I' tau / h -
/// pi'_1)` with `I' = I / (2 theta)`, `pi'_1 = (1 - theta)/theta pi_1`, so
/// the conserving function gives it with its tangent.
fn dissipative_rigid_body(
    tau: &[f64; 3],
    inertia: &Matrix3<f64>,
    spin: &Vector3<f64>,
    h: f64,
    chi: f64,
) -> (Vector3<f64>, Matrix3<f64>) {
    let theta = 0.5 * (1.0 + chi);
    nodal_rigid_body(
        tau,
        &(inertia / (2.0 * theta)),
        &(spin * ((1.0 - theta) / theta)),
        h,
    )
}

/// The kinetic part of the dissipative tangent of the translation rows,
/// `rhoA (2/h (M1/h + M2/2) - (1 + chi)(M2^T/h + M3/2) + chi/h M2)` per
/// component, added to an element's 12x12 tangent whose translation rows
/// of the discrete force's Jacobian are scaled by `1 + chi` here (the rows
/// `-(1 + chi) b`).
pub(super) fn add_dissipative_kinetic_tangent(
    k: &mut SMatrix<f64, N, N>,
    km: &KineticMatrices,
    mu: f64,
    h: f64,
    chi: f64,
) {
    for row in [0, 1, 2, 6, 7, 8] {
        for col in 0..N {
            k[(row, col)] *= 1.0 + chi;
        }
    }
    for i in 0..2 {
        for j in 0..2 {
            let c = mu
                * (2.0 / h * (km.m1[(i, j)] / h + 0.5 * km.m2[(i, j)])
                    - (1.0 + chi) * (km.m2[(j, i)] / h + 0.5 * km.m3[(i, j)])
                    + chi / h * km.m2[(i, j)]);
            for comp in 0..3 {
                k[(6 * i + comp, 6 * j + comp)] += c;
            }
        }
    }
}

impl SpatialDeployment {
    /// Node `i`'s rigid body at the Cayley increment `tau`: its end angular
    /// momentum `pi_2` and the tangent of its rows, by the conserving
    /// relation (D4 of [`super::super::dynamics`]) at `chi = 0` and by (X6)
    /// otherwise.
    pub(super) fn rigid_body(
        &self,
        i: usize,
        tau: &[f64; 3],
        h: f64,
    ) -> (Vector3<f64>, Matrix3<f64>) {
        let (inertia, spin) = (&self.spatial_inertia[i], &self.pi[i]);
        let chi = self.problem.high_frequency_dissipation;
        if chi > 0.0 {
            dissipative_rigid_body(tau, inertia, spin, h, chi)
        } else {
            nodal_rigid_body(tau, inertia, spin, h)
        }
    }

    /// An element's 12x12 tangent from the discrete force's Jacobian `jac`:
    /// plus the kinetic part of (G1), with `chi > 0` its dissipative form
    /// (and, in free flight, the element's part of the projection's `C`).
    pub(super) fn element_tangent(
        &mut self,
        e: usize,
        jac: &SMatrix<f64, N, N>,
        h: f64,
    ) -> SMatrix<f64, N, N> {
        let (km, mu) = (self.kinetic[e], self.density[0]);
        let chi = self.problem.high_frequency_dissipation;
        let mut k = *jac;
        if chi > 0.0 {
            if self.released {
                self.add_projection_columns(e, &km, jac, h);
            }
            add_dissipative_kinetic_tangent(&mut k, &km, mu, h, chi);
        } else {
            add_kinetic_tangent(&mut k, &km, mu, h);
        }
        k
    }

    /// The Kelvin-Voigt `dissipation` of a sub-step split into the physical
    /// damping's and the numerical dissipation (the stress term's share
    /// `chi h / (2 eta)` of it, linear in the damping time, plus the
    /// velocity term's [`Self::kinematic_dissipation`]); `(dissipation, 0)`
    /// at `chi = 0`.
    pub(super) fn split_dissipation(
        &mut self,
        h: f64,
        mid: &GridInstant,
        dissipation: f64,
    ) -> (f64, f64) {
        let chi = self.problem.high_frequency_dissipation;
        if chi > 0.0 {
            let share = 0.5 * chi * h / self.stress_damping_time(h);
            let stress = share * dissipation;
            (
                dissipation - stress,
                stress + self.kinematic_dissipation(mid),
            )
        } else {
            (dissipation, 0.0)
        }
    }

    /// The Kelvin-Voigt damping time of the sub-step `h`: `beam.damping_time`
    /// plus the dissipation's stress term `chi h / 2` (exactly the former
    /// at `chi = 0`).
    pub(super) fn stress_damping_time(&self, h: f64) -> f64 {
        self.problem.damping_time + 0.5 * self.problem.high_frequency_dissipation * h
    }

    /// Adds the element `e`'s part of `d(sum_i dq_i x dw_i)` and of `dW =
    /// d(sum_i dw_i)` to the rank-6 part's `C` (module docs, (X5)): `sum_side
    /// [dq]x ddw` to the rotations' columns and `sum_side ddw` to the
    /// translations', with `ddw = (M2^T + h/2 M3 - M2) ddq - h df` of its
    /// translation rows, `jac` the discrete force's Jacobian (unscaled).
    /// [`Self::projection`] turns the former into `d(sum_i dq'_i x dw_i)`.
    pub(super) fn add_projection_columns(
        &mut self,
        e: usize,
        km: &KineticMatrices,
        jac: &SMatrix<f64, N, N>,
        h: f64,
    ) {
        let mu = self.density[0];
        let dofs = 6 * (self.problem.elements + 1);
        for side in 0..2 {
            let node = e + side;
            let dq = Vector3::new(self.z[6 * node], self.z[6 * node + 1], self.z[6 * node + 2]);
            for col in 0..N {
                let (j, comp) = (col / 6, col % 6);
                let mut ddw = Vector3::new(
                    -h * jac[(6 * side, col)],
                    -h * jac[(6 * side + 1, col)],
                    -h * jac[(6 * side + 2, col)],
                );
                if comp < 3 {
                    ddw[comp] +=
                        mu * (km.m2[(j, side)] + 0.5 * h * km.m3[(side, j)] - km.m2[(side, j)]);
                }
                let t = dq.cross(&ddw);
                for k in 0..3 {
                    self.hfd.c[k * dofs + 6 * e + col] += t[k];
                    self.hfd.c[(3 + k) * dofs + 6 * e + col] += ddw[k];
                }
            }
        }
    }

    /// Adds the velocity term `-chi/h w` to the translation rows of the
    /// free nodes (module docs, (X3)), `b`, `M1 dq` and `M2 dq` of the
    /// iterate assembled (the tip body's mass added here); in free flight
    /// with the projection `w_i = dw_i - beta x v'_i - m_i t` and, with
    /// `tangent`, its tangent's local and rank-6 parts.
    pub(super) fn add_velocity_term(&mut self, h: f64, first: usize, tangent: bool) {
        let chi = self.problem.high_frequency_dissipation;
        let n = self.problem.elements;
        // The tip body's part of `M1 dq`.
        let tip_mass = self.problem.tip.map_or(0.0, |t| t.mass);
        for c in 0..3 {
            self.hfd.m1dq[3 * n + c] += tip_mass * self.z[6 * n + c];
        }
        if self.released {
            self.projection(h, tangent);
        }
        let (beta, translation, centre) = (self.hfd.beta, self.hfd.translation, self.hfd.centre);
        for i in first..=self.problem.elements {
            // `M1 Y beta + m_i t` (zero on a clamped rod).
            let rigid = if self.released {
                let v = node_vector(&self.hfd.m1dq, i) - centre * self.hfd.mass[i];
                beta.cross(&v) + translation * self.hfd.mass[i]
            } else {
                Vector3::zeros()
            };
            for c in 0..3 {
                let dof = 3 * i + c;
                self.res[6 * i + c] +=
                    chi * (self.hfd.m2dq[dof] / h - self.b[dof]) + chi / h * rigid[c];
            }
        }
    }

    /// The projection of the iterate (module docs, (X3)-(X5)): the lumped
    /// masses, the centre of mass's step `dc`, `beta` and `t`, `U`, the
    /// node parts of `C` (the rotations' columns made relative to the
    /// centre of mass), and the local tangent `chi/h M1 [beta]x` (the last
    /// three only with `tangent`).
    fn projection(&mut self, h: f64, tangent: bool) {
        let chi = self.problem.high_frequency_dissipation;
        let n = self.problem.elements;
        let dofs = 6 * (n + 1);
        let mu = self.density[0];
        let tip_mass = self.problem.tip.map_or(0.0, |t| t.mass);
        let hfd = &mut self.hfd;
        lumped_masses(&self.kinetic, mu, tip_mass, &mut hfd.mass);
        let total: f64 = hfd.mass.iter().sum();
        let increment =
            |i: usize| Vector3::new(self.z[6 * i], self.z[6 * i + 1], self.z[6 * i + 2]);
        let dw = |i: usize| node_vector(&self.b, i) * h - node_vector(&hfd.m2dq, i);
        let (mut centre, mut dw_sum) = (Vector3::zeros(), Vector3::zeros());
        for i in 0..=n {
            centre += increment(i) * hfd.mass[i];
            dw_sum += dw(i);
        }
        centre /= total;
        hfd.centre = centre;
        // `v'_i = (M1 dq')_i`, `S'`, `s'` relative to the centre of mass.
        let relative = |i: usize| node_vector(&hfd.m1dq, i) - centre * hfd.mass[i];
        let (mut s_mat, mut s) = (Matrix3::zeros(), Vector3::zeros());
        for i in 0..=n {
            let dq = increment(i) - centre;
            s_mat += dq * relative(i).transpose();
            s += dq.cross(&dw(i));
        }
        let translation = dw_sum / total;
        let rotation = projection_rate(&s_mat, &s);
        let (beta, inverse) = rotation.unwrap_or((Vector3::zeros(), Matrix3::zeros()));
        hfd.beta = beta;
        hfd.translation = translation;
        if !tangent {
            return;
        }
        hfd.low_rank = true;
        // The rotations' columns of `C` from the elements hold `d(sum dq_i x
        // dw_i)`; relative to the centre of mass less `dc x dW`, `dW` the
        // translations' columns as the elements left them.
        for j in 0..dofs {
            let dw_column = Vector3::new(
                hfd.c[3 * dofs + j],
                hfd.c[4 * dofs + j],
                hfd.c[5 * dofs + j],
            );
            let correction = centre.cross(&dw_column);
            for k in 0..3 {
                hfd.c[k * dofs + j] -= correction[k];
            }
        }
        hfd.u.fill(0.0);
        for i in 0..=n {
            let v = relative(i);
            let m = hfd.mass[i];
            let u = v.cross_matrix() * inverse * (-chi / h);
            let a = -(dw(i) - dw_sum * (m / total)).cross_matrix()
                - beta * v.transpose() * (2.0 * (1.0 + REGULARIZATION))
                + Matrix3::identity() * v.dot(&beta)
                + v * beta.transpose();
            let translation_rows = -beta.cross_matrix() * m;
            for k in 0..3 {
                hfd.u[(3 + k) * dofs + 6 * i + k] = chi / h * m / total;
                for c in 0..3 {
                    hfd.u[k * dofs + 6 * i + c] = u[(c, k)];
                    if rotation.is_some() {
                        hfd.c[k * dofs + 6 * i + c] += a[(k, c)];
                    }
                    hfd.c[(3 + k) * dofs + 6 * i + c] += translation_rows[(k, c)];
                }
            }
        }
        let cross = beta.cross_matrix() * (chi / h);
        let zero = Matrix3::zeros();
        for e in 0..n {
            let m1 = self.kinetic[e].m1;
            let mut k = SMatrix::<f64, N, N>::zeros();
            for a in 0..2 {
                for b in 0..2 {
                    let mut block = k.fixed_view_mut::<3, 3>(6 * a, 6 * b);
                    block += cross * (mu * m1[(a, b)]);
                }
            }
            if e + 1 == n {
                let mut block = k.fixed_view_mut::<3, 3>(6, 6);
                block += cross * tip_mass;
            }
            self.jac.add_element(e, &k, [&zero, &zero]);
        }
    }

    /// The velocity term's dissipation over the converged sub-step (module
    /// docs, (X3)), from the two states: `chi/2 du . M1 du` with `du` the
    /// change of the grid velocities on the midpoint grid (zero at a root
    /// clamped to a fixed base), in free flight `chi/2 x . M1 x` with
    /// `x_i = du_i - beta x dq'_i - t` projected off the six rigid motions
    /// (`G' beta = sum_i dq'_i x (M1 du)_i`, `t = sum_i (M1 du)_i / M`,
    /// `dq'` the step's increments relative to the centre of mass's); on a
    /// prescribed turning hub less `chi/2 S du_0^2`, the inertia of the
    /// root's Schur complement `S` (module docs, (X7)).
    /// `kinematics`, `kinematics2` hold the start and end states.
    pub(super) fn kinematic_dissipation(&mut self, mid: &GridInstant) -> f64 {
        let chi = self.problem.high_frequency_dissipation;
        let n = self.problem.elements;
        let mu = self.density[0];
        let tip_mass = self.problem.tip.map_or(0.0, |t| t.mass);
        for dof in 0..3 * (n + 1) {
            self.hfd.du[dof] =
                self.kinematics2.velocity(dof, mid) - self.kinematics.velocity(dof, mid);
        }
        let hfd = &mut self.hfd;
        if self.released {
            lumped_masses(&self.kinetic, mu, tip_mass, &mut hfd.mass);
            let total: f64 = hfd.mass.iter().sum();
            let mut centre = Vector3::zeros();
            for (i, (r2, r1)) in self.r2.chunks(3).zip(self.r.chunks(3)).enumerate() {
                let dq = Vector3::new(r2[0] - r1[0], r2[1] - r1[1], r2[2] - r1[2]);
                centre += dq * hfd.mass[i];
                hfd.m2dq[3 * i..3 * i + 3].copy_from_slice(dq.as_slice());
            }
            centre /= total;
            for i in 0..=n {
                for c in 0..3 {
                    hfd.m2dq[3 * i + c] -= centre[c];
                }
            }
            // `m2dq` holds `dq'`, `m1dq` first `M1 dq'`, then `M1 du`.
            mass_times(&self.kinetic, mu, tip_mass, &hfd.m2dq, &mut hfd.m1dq);
            let (mut s_mat, mut s, mut momentum) =
                (Matrix3::zeros(), Vector3::zeros(), Vector3::zeros());
            for i in 0..=n {
                let dq = node_vector(&hfd.m2dq, i);
                s_mat += dq * node_vector(&hfd.m1dq, i).transpose();
            }
            mass_times(&self.kinetic, mu, tip_mass, &hfd.du, &mut hfd.m1dq);
            for i in 0..=n {
                s += node_vector(&hfd.m2dq, i).cross(&node_vector(&hfd.m1dq, i));
                momentum += node_vector(&hfd.m1dq, i);
            }
            let translation = momentum / total;
            let beta = projection_rate(&s_mat, &s).map_or(Vector3::zeros(), |(beta, _)| beta);
            for i in 0..=n {
                let rigid = beta.cross(&node_vector(&hfd.m2dq, i)) + translation;
                for c in 0..3 {
                    hfd.du[3 * i + c] -= rigid[c];
                }
            }
        }
        mass_times(&self.kinetic, mu, tip_mass, &hfd.du, &mut hfd.m1dq);
        let mut square: f64 = hfd.du.iter().zip(&hfd.m1dq).map(|(x, y)| x * y).sum();
        if self.hub.moving && !self.released {
            // (X7): the inertia `S du_0^2` the root moving with the hub
            // drives is no dissipation.
            let lh = mid.element_length();
            square -= (0..3)
                .map(|k| {
                    let schur = self.kinematics.root_schur(k, mid) * self.density[k] * lh;
                    schur * hfd.du[k] * hfd.du[k]
                })
                .sum::<f64>();
        }
        0.5 * chi * square + self.rotational_dissipation(mid)
    }

    /// The rotations' velocity term's dissipation over the converged
    /// sub-step (module docs, (X6)): `chi/2 sum_i dPi_i . J_i^-1 dPi_i` over
    /// the free nodes, `dPi_i = R_i2^T pi_i2 - R_i1^T pi_i1` the change of
    /// the body angular momentum and `J_i` the body inertia on the midpoint
    /// grid.
    fn rotational_dissipation(&self, mid: &GridInstant) -> f64 {
        let chi = self.problem.high_frequency_dissipation;
        let l = mid.element_length();
        (self.first_free()..=self.problem.elements)
            .map(|i| {
                let end = self.q2[i].rotate_back(&self.pi2[i].into());
                let start = self.q[i].rotate_back(&self.pi[i].into());
                let j = self.body_inertia(i, l);
                (0..3)
                    .map(|k| (end[k] - start[k]).powi(2) / j[k])
                    .sum::<f64>()
            })
            .sum::<f64>()
            * (0.5 * chi)
    }
}

#[cfg(test)]
mod tests {
    use super::super::super::element::SpatialSection;
    use super::*;
    use crate::core::params::{AtFullLength, BaseParams, DeploymentParams};
    use crate::core::spatial::dynamics::SpatialNodeState;

    /// A released rod of 6 elements, set bent, twisted and tumbling, with
    /// `chi` = 1.
    fn tumbling(chi: f64, damping_time: f64) -> SpatialDeployment {
        let mut rod = SpatialDeployment::new(SpatialDeploymentProblem {
            section: SpatialSection {
                axial: 1e4,
                shear_y: 5e3,
                shear_z: 4e3,
                torsion: 0.3,
                bending_y: 0.5,
                bending_z: 1.0,
            },
            mass_per_length: 1.0,
            rotary_inertia_per_length: [2e-4, 1e-4, 1e-4],
            elements: 6,
            deployment: DeploymentParams {
                initial_length: 0.99,
                min_length: 0.2,
                max_length: 1.0,
                speed: 0.5,
                max_speed: 0.5,
                max_acceleration: 1.0,
                at_full_length: AtFullLength::Release,
            },
            base: BaseParams::default(),
            gravity: [0.0, -1.0, 0.3],
            damping_time,
            high_frequency_dissipation: chi,
            tip: Some(crate::core::params::TipParams {
                mass: 0.2,
                inertia: [1e-4, 2e-4, 3e-4],
            }),
            time_step: 1e-3,
            min_time_step: 1e-6,
            newton_tolerance: 1e-12,
            max_newton_iterations: 25,
            energy_tolerance: 1e-9,
        })
        .unwrap();
        while !rod.released {
            rod.step().unwrap();
        }
        let n = rod.problem.elements;
        let state: Vec<SpatialNodeState> = (0..=n)
            .map(|i| {
                let s = i as f64 / n as f64;
                let (sz, cz) = (0.5 * s).sin_cos();
                let (sx, cx) = (0.2 * s).sin_cos();
                let r = [s.sin(), 1.0 - s.cos(), 0.0];
                SpatialNodeState {
                    position: r,
                    rotation: [cz * cx, cz * sx, sz * sx, sz * cx],
                    velocity: [-1.2 * r[1] + 0.1 * s, 1.2 * r[0], 0.5 * r[0] - 0.3 * s],
                    angular_velocity: [0.4, -0.3, 1.2 + s],
                }
            })
            .collect();
        rod.set_state(&state).unwrap();
        rod
    }

    /// The free-flight tangent with the projection's rank-6 part (chi = 1):
    /// the solve `x = J^-1 v` of the assembled tangent against central
    /// differences of the residual along `x` (which must give `v` back), at
    /// an unconverged iterate. It misses by what the stress term's closed-
    /// form Kelvin-Voigt tangent alone misses (measured at chi = 0 with the
    /// same damping time `h / 2`: 1.40e-2 of `|v|`), weighted by the rows:
    /// the translation rows carry the force's Jacobian `1 + chi` times, and
    /// the rotation rows (X6) carry it against a kinetic part `1/(2 theta)`
    /// as large, so that their `x`, and the miss, are up to `2 theta` times
    /// larger: at most `(1 + chi) 2 theta = 4` times the chi = 0 miss
    /// (measured 5.08e-2 here; 2.81e-2 before (X6), translations only),
    /// while without the rank-6 part (the local terms only) the same check
    /// misses by 5.10: so the velocity term's tangent, projection
    /// included, adds no miss of its own. That bound is loose by nature
    /// (the stress term's tangent is approximate), so the same check is run
    /// with the stress term taken out as well: there the velocity terms'
    /// tangent, rank-6 part included, is exact, and the miss is the central
    /// differences' own (measured 2.5e-5 against the conserving check's
    /// 7.6e-6; 4.7 without the rank-6 part).
    #[test]
    fn free_flight_tangent_with_the_rank6_part_matches_central_differences() {
        let conserving = tangent_miss(&mut tumbling(0.0, 0.0), false);
        let damped = tangent_miss(&mut tumbling(0.0, 0.5e-3), false);
        let mut rod = tumbling(1.0, 0.0);
        let with = tangent_miss(&mut rod, true);
        let without = tangent_miss(&mut rod, false);
        println!(
            "tangent check: {with:.2e} with the rank-6 part, {without:.2e} without, \
             {conserving:.2e} at chi = 0, {damped:.2e} at chi = 0 with the stress term's damping"
        );
        // What is left is the stress term's: the closed-form Kelvin-Voigt
        // tangent drops the strains' second derivative
        // (`core::spatial::discrete`), carried `(1 + chi) 2 theta` times
        // (above); the central differences' own error is the conserving
        // check's.
        let (chi, theta) = (1.0, 1.0);
        assert!(
            with <= (1.0 + chi) * 2.0 * theta * damped + 10.0 * conserving,
            "{with:e} against {damped:e}, {conserving:e}"
        );
        assert!(without > 50.0 * with, "{without:e} against {with:e}");
        // The velocity terms' tangent alone, exact: the same rod with the
        // stress term taken out (residual and tangent alike), so that the
        // approximate Kelvin-Voigt tangent plays no part: the translations'
        // projected term with its rank-6 part and the rotations' (X6) must
        // miss by no more than the central differences' own error (the
        // conserving check's), and by far more without the rank-6 part.
        let mut rod = tumbling(1.0, 0.0);
        rod.damping.clear();
        let exact = tangent_miss(&mut rod, true);
        let local_only = tangent_miss(&mut rod, false);
        println!(
            "velocity terms alone: {exact:.2e} with the rank-6 part, {local_only:.2e} without"
        );
        assert!(
            exact <= 10.0 * conserving,
            "{exact:e} against the conserving check's {conserving:e}"
        );
        assert!(local_only > 1e3 * exact, "{local_only:e} against {exact:e}");
    }

    /// The largest miss of the tangent's solve against central differences
    /// of the residual (the test above), with or without the rank-6 part.
    fn tangent_miss(rod: &mut SpatialDeployment, low_rank: bool) -> f64 {
        let h = rod.problem.time_step;
        let grid = rod.grid();
        let l = grid.element_length();
        rod.prepare(h, &grid, [l, l]);
        rod.predict(h, &grid, true);
        for (k, z) in rod.z.iter_mut().enumerate() {
            *z *= 1.0 + 0.05 * ((k as f64) * 0.7).sin();
        }
        let base = rod.z.clone();
        let dofs = base.len();
        let v: Vec<f64> = (0..dofs).map(|k| ((k as f64) * 1.3).cos()).collect();
        {
            rod.z.copy_from_slice(&base);
            rod.assemble(h, &grid);
            let mut x = v.clone();
            if low_rank {
                let hfd = &mut rod.hfd;
                rod.jac
                    .solve_with_low_rank_update(0, &mut x, &mut hfd.u, &hfd.c)
                    .unwrap();
            } else {
                rod.jac.solve_in_place(0, &mut x).unwrap();
            }
            let size = x.iter().fold(0.0f64, |a, x| a.max(x.abs()));
            let eps = 1e-5 / size;
            let mut residual = |sign: f64| {
                for (z, (b, x)) in rod.z.iter_mut().zip(base.iter().zip(&x)) {
                    *z = b + sign * eps * x;
                }
                rod.assemble(h, &grid);
                rod.res.clone()
            };
            let (plus, minus) = (residual(1.0), residual(-1.0));
            let scale = v.iter().fold(0.0f64, |a, x| a.max(x.abs()));
            (0..dofs)
                .map(|k| ((plus[k] - minus[k]) / (2.0 * eps) - v[k]).abs() / scale)
                .fold(0.0f64, f64::max)
        }
    }
}
