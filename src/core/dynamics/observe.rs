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

/// The grid velocities of a state and the workspace of their solve,
/// allocated once.
#[derive(Debug, Clone)]
pub(super) struct Kinematics {
    /// Grid velocities `u`, 3 per node.
    pub u: Vec<f64>,
    /// The Thomas factors of the unit-density consistent mass matrix for
    /// the element length and first free node in `factored`: per node the
    /// reciprocal pivot and the elimination coefficient.
    inv_pivot: Vec<f64>,
    coefficient: Vec<f64>,
    factored: Option<(u64, usize)>,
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
            inv_pivot: vec![0.0; nodes],
            coefficient: vec![0.0; nodes],
            factored: None,
        }
    }

    /// Factors the consistent mass matrix `l/6 [2 1; 1 2]` per element
    /// (unit density) on the nodes `first..` (Thomas algorithm), unless it
    /// already is for this `l` and `first`.
    fn factor(&mut self, l: f64, first: usize) {
        if self.factored == Some((l.to_bits(), first)) {
            return;
        }
        let nodes = self.inv_pivot.len();
        let off = l / 6.0;
        let mut previous = 0.0;
        for i in first..nodes {
            let ends = usize::from(i == 0) + usize::from(i == nodes - 1);
            let diag = l * (2.0 - ends as f64) / 3.0;
            let pivot = if i > first {
                diag - off * previous
            } else {
                diag
            };
            self.inv_pivot[i] = 1.0 / pivot;
            previous = off * self.inv_pivot[i];
            self.coefficient[i] = previous;
        }
        self.factored = Some((l.to_bits(), first));
    }

    /// Solves `M1 u = p - M2 q` on `grid` for the nodes `first..` (the
    /// three fields in one pass over the nodes; a clamped root has `u = 0`).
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
        self.factor(l, first);
        let inv_density = density.map(|mu| 1.0 / mu);
        self.u.copy_from_slice(p);
        if grid.speed != 0.0 {
            // M2 = [[-wa, wa], [-wb, wb]] with the transport speeds.
            let (c0, dc) = grid.transport_line();
            for e in 0..n {
                let (ca, cb) = (c0 - e as f64 * dc, c0 - (e + 1) as f64 * dc);
                let (wa, wb) = (ca / 3.0 + cb / 6.0, ca / 6.0 + cb / 3.0);
                for (k, mu) in density.iter().enumerate() {
                    let slope = q[3 * e + 3 + k] - q[3 * e + k];
                    self.u[3 * e + k] -= mu * wa * slope;
                    self.u[3 * e + 3 + k] -= mu * wb * slope;
                }
            }
        }
        let off = l / 6.0;
        for i in first..=n {
            for (k, inv_mu) in inv_density.iter().enumerate() {
                let previous = if i > first {
                    self.u[3 * i - 3 + k]
                } else {
                    0.0
                };
                self.u[3 * i + k] =
                    (self.u[3 * i + k] * inv_mu - off * previous) * self.inv_pivot[i];
            }
        }
        for i in (first..n).rev() {
            for k in 0..3 {
                self.u[3 * i + k] -= self.coefficient[i] * self.u[3 * i + 3 + k];
            }
        }
        if first == 1 {
            self.u[..3].fill(0.0);
        }
    }

    /// `T` and `Phi` (module docs) of the state `q` with the velocities of
    /// the last [`Self::solve`], on `grid`.
    pub fn energy(&self, q: &[f64], grid: &GridInstant, density: &[f64; 3]) -> KineticEnergy {
        let l = grid.element_length();
        let inv_l = 1.0 / l;
        let (mut kinetic, mut transport) = (0.0, 0.0);
        let (c0, dc) = grid.transport_line();
        let nodes = q.chunks_exact(3).zip(self.u.chunks_exact(3));
        let mut previous: Option<(&[f64], &[f64])> = None;
        let mut cb = c0;
        for (qb, ub) in nodes {
            if let Some((qa, ua)) = previous {
                let ca = cb;
                cb = ca - dc;
                let c2 = (ca * ca + ca * cb + cb * cb) / 3.0;
                for k in 0..3 {
                    let mu = density[k];
                    let slope = (qb[k] - qa[k]) * inv_l;
                    let (va, vb) = (ua[k] + ca * slope, ub[k] + cb * slope);
                    kinetic += mu * (va * va + va * vb + vb * vb);
                    let uc = (ua[k] * (2.0 * ca + cb) + ub[k] * (ca + 2.0 * cb)) / 6.0;
                    transport += mu * (uc * slope + c2 * slope * slope);
                }
            }
            previous = Some((qb, ub));
        }
        KineticEnergy {
            kinetic: kinetic * l / 6.0,
            transport: transport * l,
        }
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::core::grid::TransportModel;

    /// `solve` inverts `p = M1 u + M2 q` (Eq. 34), assembled here element by
    /// element from the matrices of `GridInstant::element_kinetic`, on a
    /// moving grid, with the root free and clamped.
    #[test]
    fn solve_inverts_the_momentum_map() {
        let n = 7;
        let grid = GridInstant {
            length: 0.9,
            speed: -0.4,
            elements: n,
            transport: TransportModel::RelativeToGrid,
        };
        let density = [2.0, 2.0, 3e-3];
        let f = |i: usize, k: usize| ((i * 3 + k) as f64 * 0.37).sin();
        let q: Vec<f64> = (0..3 * (n + 1)).map(|j| f(j, 1) + 0.1 * j as f64).collect();
        for first in [0, 1] {
            let u: Vec<f64> = (0..3 * (n + 1))
                .map(|j| if j < 3 * first { 0.0 } else { f(j, 2) })
                .collect();
            let mut p = vec![0.0; u.len()];
            for e in 0..n {
                let km = grid.element_kinetic(e);
                for (k, mu) in density.iter().enumerate() {
                    let (a, b) = (3 * e + k, 3 * e + 3 + k);
                    for (row, node) in [(0, a), (1, b)] {
                        p[node] += mu
                            * (km.m1[(row, 0)] * u[a]
                                + km.m1[(row, 1)] * u[b]
                                + km.m2[(row, 0)] * q[a]
                                + km.m2[(row, 1)] * q[b]);
                    }
                }
            }
            let mut kin = Kinematics::new(n + 1);
            kin.solve(&q, &p, &grid, &density, first);
            for (j, (got, want)) in kin.u.iter().zip(&u).enumerate() {
                assert!((got - want).abs() < 1e-12, "first {first}, dof {j}");
            }
        }
    }
}
