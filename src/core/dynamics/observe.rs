//! What the state is worth: grid velocities, the kinetic, strain and
//! gravitational energies on a given grid, and the root momentum.
//!
//! # Velocities and kinetic energy
//!
//! The grid velocities follow from the momenta, `M1 u = p - M2 q`
//! (Eq. 34), on the free nodes; a clamped root has `u = 0`. The material
//! velocity `v = u + c q'` is linear over each element (both `u` and the
//! transport speed `c` are, `q'` is constant), so the kinetic energy
//! `T = 1/2 int rho v^2 dX` is integrated exactly.
//!
//! # The energy balance of a step
//!
//! With the grid frozen at the step's midpoint `t_h` (all kinetic matrices
//! and the element length of the step are evaluated there), the scheme
//! conserves, for the discrete internal force of [`crate::core::element`],
//! the Jacobi integral `H = 1/2 u M1 u - 1/2 q M3 q + W + G` exactly:
//! writing `w = p - M2 q`, the step gives `w_bar = M1 u_step` and
//! `dw = h (M2^T u_step + M3 q_bar - f + F_G) - M2 dq`, so that
//! `dH = u_step . dw - q_bar M3 dq + dW + dG = -D` (the two gyroscopic terms
//! cancel, `f . dq = dW + D`, `F_G . dq = -dG`). The physical energy
//! `E = T + W + G` differs from `H` by the transport part
//! `Phi = u M2 q + q M3 q = int rho (u c q' + c^2 q'^2) dX`. Hence, for the
//! states `z_1`, `z_2` and the grids `g_1`, `g_h`, `g_2` at the start,
//! midpoint and end of the step, exactly,
//!
//! ```text
//!   E(z_2, g_2) - E(z_1, g_1) = [E(z_2, g_2) - E(z_2, g_h)] + [E(z_1, g_h) - E(z_1, g_1)]
//!                              + Phi(z_2, g_h) - Phi(z_1, g_h) - D + residual
//! ```
//!
//! The bracketed terms are the explicit time change of `T`, `W` and `G` at a
//! fixed nodal state as the grid moves (reported as `grid_kinetic`, with
//! the `Phi` terms, `grid_strain` and `grid_gravity`); `residual` is zero
//! for an exactly solved step and is of the order of the Newton tolerance
//! in practice. With the length held every grid term vanishes and the
//! energy is conserved. Events between sub-steps (the stop at an end of
//! travel, the release) change the grid at a fixed state: their jump
//! `E(z, g_after) - E(z, g_before)` is added to the grid terms.

use nalgebra::Vector2;

use crate::core::element::{ElementShape, SectionStiffness};
use crate::core::grid::GridInstant;
use crate::core::linalg::solve_consistent_mass;

/// The grid velocities of a state and the workspace of their solve,
/// allocated once.
#[derive(Debug, Clone)]
pub(super) struct Kinematics {
    /// Grid velocities `u`, 3 per node.
    pub u: Vec<f64>,
    rhs: Vec<f64>,
    scratch: Vec<f64>,
}

/// Kinetic energy `T` and transport part `Phi` of a state on a grid.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub(super) struct KineticEnergy {
    pub kinetic: f64,
    pub transport: f64,
}

impl Kinematics {
    pub fn new(nodes: usize) -> Self {
        Self {
            u: vec![0.0; 3 * nodes],
            rhs: vec![0.0; nodes],
            scratch: vec![0.0; nodes],
        }
    }

    /// Solves `M1 u = p - M2 q` on `grid` for the nodes `first..`.
    pub fn solve(
        &mut self,
        q: &[f64],
        p: &[f64],
        grid: &GridInstant,
        density: &[f64; 3],
        first: usize,
    ) {
        let n = grid.elements;
        let l = grid.element_length();
        for k in 0..3 {
            let mu = density[k];
            for (i, r) in self.rhs.iter_mut().enumerate() {
                *r = p[3 * i + k];
            }
            for e in 0..n {
                let km = grid.element_kinetic(e);
                let (qa, qb) = (q[3 * e + k], q[3 * e + 3 + k]);
                self.rhs[e] -= mu * (km.m2[(0, 0)] * qa + km.m2[(0, 1)] * qb);
                self.rhs[e + 1] -= mu * (km.m2[(1, 0)] * qa + km.m2[(1, 1)] * qb);
            }
            solve_consistent_mass(l, mu, first, &mut self.rhs, &mut self.scratch);
            if first == 1 {
                self.rhs[0] = 0.0;
            }
            for i in 0..=n {
                self.u[3 * i + k] = self.rhs[i];
            }
        }
    }

    /// `T` and `Phi` (module docs) of the state `q` with the velocities of
    /// the last [`Self::solve`], on `grid`.
    pub fn energy(&self, q: &[f64], grid: &GridInstant, density: &[f64; 3]) -> KineticEnergy {
        let n = grid.elements;
        let l = grid.element_length();
        let inv_l = 1.0 / l;
        let (mut kinetic, mut transport) = (0.0, 0.0);
        let mut cb = grid.transport_speed(0);
        for e in 0..n {
            let ca = cb;
            cb = grid.transport_speed(e + 1);
            let c2 = (ca * ca + ca * cb + cb * cb) / 3.0;
            for (k, mu) in density.iter().enumerate() {
                let slope = (q[3 * e + 3 + k] - q[3 * e + k]) * inv_l;
                let (ua, ub) = (self.u[3 * e + k], self.u[3 * e + 3 + k]);
                let (va, vb) = (ua + ca * slope, ub + cb * slope);
                kinetic += 0.5 * mu * l * (va * va + va * vb + vb * vb) / 3.0;
                let uc = ua * ca / 3.0 + (ua * cb + ub * ca) / 6.0 + ub * cb / 3.0;
                transport += mu * l * (uc * slope + c2 * slope * slope);
            }
        }
        KineticEnergy { kinetic, transport }
    }

    /// The momentum of the root node, `[M1 u + M2 q]_root` (Eq. 34), with
    /// the velocities of the last [`Self::solve`] on `grid`: the projection
    /// of the material momentum, so that the nodal momenta sum to
    /// `int rhoA v dX`.
    pub fn root_momentum(&self, q: &[f64], grid: &GridInstant, density: &[f64; 3]) -> [f64; 3] {
        let km = grid.element_kinetic(0);
        let mut out = [0.0; 3];
        for (k, o) in out.iter_mut().enumerate() {
            *o = density[k]
                * (km.m1[(0, 0)] * self.u[k]
                    + km.m1[(0, 1)] * self.u[3 + k]
                    + km.m2[(0, 0)] * q[k]
                    + km.m2[(0, 1)] * q[3 + k]);
        }
        out
    }

    /// The material velocity of the tip `(vx, vy, omega)`.
    pub fn tip_velocity(&self, q: &[f64], grid: &GridInstant) -> [f64; 3] {
        let n = grid.elements;
        let l = grid.element_length();
        let c = grid.transport_speed(n);
        let mut v = [0.0; 3];
        for (k, v) in v.iter_mut().enumerate() {
            let slope = (q[3 * n + k] - q[3 * n - 3 + k]) / l;
            *v = self.u[3 * n + k] + c * slope;
        }
        v
    }
}

/// Strain energy of the elements with `shapes` at element length `l`.
pub(super) fn strain_energy(k: &SectionStiffness, shapes: &[ElementShape], l: f64) -> f64 {
    shapes
        .iter()
        .map(|s| l * s.strains(l).energy_density(k))
        .sum()
}

/// Gravitational energy `-int rhoA g . r dX` of the state `q` at element
/// length `l` (the trapezoidal rule of the lumped nodal gravity loads).
pub(super) fn gravitational_energy(
    q: &[f64],
    l: f64,
    mass_per_length: f64,
    g: Vector2<f64>,
) -> f64 {
    let nodes = q.len() / 3;
    let mut sum = Vector2::zeros();
    for i in 0..nodes {
        let w = if i == 0 || i == nodes - 1 { 0.5 } else { 1.0 };
        sum += w * Vector2::new(q[3 * i], q[3 * i + 1]);
    }
    -mass_per_length * l * g.dot(&sum)
}
