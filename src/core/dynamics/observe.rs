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
//!
//! # A tip body
//!
//! A tip body of inertia `t = (m, m, Jz)` on the nodal fields adds `t` to
//! the tip node's diagonal of `M1` (the tip node is a material point: its
//! transport speed is 0, so `M2`, `M3` gain nothing), and `1/2 t u_n^2` to
//! `T`. `M1` is then no longer `l M1^`: per field, with `tau = t / rho`
//! (a length), `M1 = rho (l M1^ + tau e_n e_n^T)`, and by Sherman-Morrison
//! the grid velocities are those without the body corrected along one
//! vector, `u = u^ - sigma u^_n z` with `z = M1^^-1 e_n` (on the free
//! nodes) and `sigma = tau / (l + tau z_n)`: one more right-hand side of
//! the factorization, solved once per factorization, and `sigma` per
//! grid. The energy sums above do not carry that correction, so with a tip
//! body `T` and `Phi` are integrated on each grid asked for directly from
//! the nodal velocities, element by element (exact for the linear
//! velocities), `O(n)` per grid. The balance of a step is the same
//! identity: the body is part of `M1`, constant in time.

use nalgebra::Vector2;

use crate::core::element::{ElementShape, SectionStiffness};
use crate::core::grid::GridInstant;

/// The velocities of one state `(q, p)` on every grid at once, and the
/// sums its kinetic energy on any grid is made of.
///
/// On a uniform grid of element length `l` moving at `V`, `M1 = l M1^`
/// and `M2 = V M2^` with `M1^`, `M2^` independent of both (the transport
/// speeds are `c_i = V c^_i`, `c^_i = 1 - i/n`). Hence the grid velocities
/// are `u = (a - V b) / l` with `a = M1^^-1 p` and `b = M1^^-1 M2^ q`,
/// solved once per state (one pass of the Thomas algorithm for the six
/// right-hand sides), and the material velocity at an element end is
/// `v = (a + V B) / l` with `B = c^ dq - b`. Then
///
/// ```text
///   T   = (S_aa + V S_ab + V^2 S_bb) / (6 l)
///   Phi = (V P_a + V^2 (P_c - P_b)) / l
/// ```
///
/// with six sums over the elements ([`KineticSums`]), so that the energy
/// balance of a step evaluates `T` and `Phi` of both its states on the
/// start, midpoint and end grids without another solve.
#[derive(Debug, Clone)]
pub(crate) struct Kinematics {
    /// `a`, 3 per node.
    a: Vec<f64>,
    /// `b`, 3 per node.
    b: Vec<f64>,
    /// The Thomas factors of `M1^` (unit density, unit length) on the nodes
    /// `factored..`: per node the reciprocal pivot and the elimination
    /// coefficient.
    inv_pivot: Vec<f64>,
    coefficient: Vec<f64>,
    factored: Option<usize>,
    /// The grid velocities of a unit velocity of a clamped root with zero
    /// momenta and a straight grid, `d = -M1^_ff^-1 M1^_f0` (`d_0 = 1`), on
    /// the nodes of the last factorization with the root clamped.
    root_response: Vec<f64>,
    /// The velocity `u_0` of a moving clamped root (a turning hub), or
    /// `None` for a root at rest.
    root_velocity: Option<[f64; 3]>,
    sums: KineticSums,
    root_sums: RootSums,
    /// The tip body's part, if there is one.
    tip: Option<TipKinematics>,
}

/// What a tip body adds to [`Kinematics`] (module docs, "A tip body").
#[derive(Debug, Clone)]
struct TipKinematics {
    /// `(m, m, Jz)` on the nodal fields.
    inertia: [f64; 3],
    /// `tau = inertia / density` per field, of the last observed state.
    tau: [f64; 3],
    /// The densities of the last observed state.
    density: [f64; 3],
    /// `z = M1^_ff^-1 e_n` on the nodes of the last factorization (0 on a
    /// clamped root).
    response: Vec<f64>,
    /// The nodal differences `q_{i+1} - q_i`, 3 per element, of the last
    /// observed state.
    differences: Vec<f64>,
}

impl TipKinematics {
    /// Keeps what the energies of the state `q` need on any grid.
    fn observe(&mut self, q: &[f64], density: &[f64; 3]) {
        self.density = *density;
        self.tau = std::array::from_fn(|k| self.inertia[k] / density[k]);
        for (j, difference) in self.differences.iter_mut().enumerate() {
            *difference = q[j + 3] - q[j];
        }
    }

    /// `sigma` of field `k` on elements of length `l`.
    #[inline]
    fn sigma(&self, k: usize, l: f64) -> f64 {
        let n = self.response.len() - 1;
        self.tau[k] / (l + self.tau[k] * self.response[n])
    }
}

/// The sums of the moving root's part of the material velocity,
/// `beta = u_0 d` ([`Kinematics`]).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
struct RootSums {
    ra: f64,
    rb: f64,
    rc: f64,
    pbeta: f64,
}

/// The state sums of [`Kinematics`].
#[derive(Debug, Clone, Copy, PartialEq, Default)]
struct KineticSums {
    aa: f64,
    ab: f64,
    bb: f64,
    pa: f64,
    pb: f64,
    pc: f64,
}

/// Kinetic energy `T` and transport part `Phi` of a state on a grid.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub(crate) struct KineticEnergy {
    pub kinetic: f64,
    pub transport: f64,
}

/// `(c^_0, c^_i - c^_{i+1})` of the unit transport speeds.
fn unit_transport(grid: &GridInstant) -> (f64, f64) {
    GridInstant {
        speed: 1.0,
        ..*grid
    }
    .transport_line()
}

impl Kinematics {
    /// The kinematics of `nodes` nodes, with a tip body of inertia
    /// `(m, m, Jz)` on the last one if `tip` is given.
    pub fn new(nodes: usize, tip: Option<[f64; 3]>) -> Self {
        Self {
            a: vec![0.0; 3 * nodes],
            b: vec![0.0; 3 * nodes],
            inv_pivot: vec![0.0; nodes],
            coefficient: vec![0.0; nodes],
            factored: None,
            root_response: vec![0.0; nodes],
            root_velocity: None,
            sums: KineticSums::default(),
            root_sums: RootSums::default(),
            tip: tip.map(|inertia| TipKinematics {
                inertia,
                tau: [0.0; 3],
                density: [0.0; 3],
                response: vec![0.0; nodes],
                differences: vec![0.0; 3 * (nodes - 1)],
            }),
        }
    }

    /// Factors `M1^` (`[1/3 1/6; 1/6 1/3]` per element) on the nodes
    /// `first..` (Thomas algorithm), unless it already is.
    fn factor(&mut self, first: usize) {
        if self.factored == Some(first) {
            return;
        }
        let nodes = self.inv_pivot.len();
        let off = 1.0 / 6.0;
        let mut previous = 0.0;
        for i in first..nodes {
            let ends = usize::from(i == 0) + usize::from(i == nodes - 1);
            let diag = (2.0 - ends as f64) / 3.0;
            let pivot = if i > first {
                diag - off * previous
            } else {
                diag
            };
            self.inv_pivot[i] = 1.0 / pivot;
            previous = off * self.inv_pivot[i];
            self.coefficient[i] = previous;
        }
        self.factored = Some(first);
        if first == 1 {
            // M1^_ff d_f = -M1^_f0: the only coupling is 1/6 to node 1.
            let d = &mut self.root_response;
            d[0] = 1.0;
            let mut y = 0.0;
            for (i, (d, inv_pivot)) in d.iter_mut().zip(&self.inv_pivot).enumerate().skip(1) {
                let rhs = if i == 1 { -off } else { 0.0 };
                y = (rhs - off * y) * inv_pivot;
                *d = y;
            }
            for i in (1..nodes - 1).rev() {
                d[i] -= self.coefficient[i] * d[i + 1];
            }
        }
        if let Some(tip) = self.tip.as_mut() {
            // M1^_ff z = e_n.
            let z = &mut tip.response;
            z[..first].fill(0.0);
            let mut y = 0.0;
            for (i, (z, inv_pivot)) in z.iter_mut().zip(&self.inv_pivot).enumerate().skip(first) {
                let rhs = if i == nodes - 1 { 1.0 } else { 0.0 };
                y = (rhs - off * y) * inv_pivot;
                *z = y;
            }
            for i in (first..nodes - 1).rev() {
                z[i] -= self.coefficient[i] * z[i + 1];
            }
        }
    }

    /// The Schur complement of the unit `M1^` at a clamped root,
    /// `kappa = M1^_00 - M1^_0f M1^_ff^-1 M1^_f0 = 1/3 + d_1 / 6`: the unit
    /// inertia a moving root drives (see the balance of a step), of field
    /// `k` on `grid`. With a tip body the response `d` is the corrected
    /// one, `d - sigma d_n z` (module docs), which depends on the field and
    /// the element length.
    pub fn root_schur(&self, k: usize, grid: &GridInstant) -> f64 {
        let d1 = self.root_response.get(1).copied().unwrap_or(0.0);
        match &self.tip {
            None => 1.0 / 3.0 + d1 / 6.0,
            Some(tip) => {
                let n = grid.elements;
                let sigma = tip.sigma(k, grid.element_length());
                let corrected = d1 - sigma * self.root_response[n] * tip.response[1];
                1.0 / 3.0 + corrected / 6.0
            }
        }
    }

    /// Solves for `a` and `b` of the state `(q, p)` with the nodes `first..`
    /// free and forms its sums; `grid` gives the element count and the
    /// transport model. A clamped root (`first == 1`) has the velocity
    /// `root_velocity`, zero if `None`.
    pub fn observe(
        &mut self,
        q: &[f64],
        p: &[f64],
        grid: &GridInstant,
        density: &[f64; 3],
        first: usize,
        root_velocity: Option<[f64; 3]>,
    ) {
        let n = grid.elements;
        self.factor(first);
        self.root_velocity = if first == 1 { root_velocity } else { None };
        let inv_density = density.map(|mu| 1.0 / mu);
        let (c0, dc) = unit_transport(grid);
        let off = 1.0 / 6.0;
        // Forward elimination, the right-hand sides `p / rho` and `M2^ q`
        // formed on the way: node i gets `wb dq` of element i - 1 and
        // `wa dq` of element i.
        for i in 0..=n {
            let c = c0 - i as f64 * dc;
            for k in 0..3 {
                if i < first {
                    self.a[3 * i + k] = 0.0;
                    self.b[3 * i + k] = 0.0;
                    continue;
                }
                let mut m2q = 0.0;
                if i > 0 {
                    m2q += ((c + dc) / 6.0 + c / 3.0) * (q[3 * i + k] - q[3 * i - 3 + k]);
                }
                if i < n {
                    m2q += (c / 3.0 + (c - dc) / 6.0) * (q[3 * i + 3 + k] - q[3 * i + k]);
                }
                let (pa, pb) = if i > first {
                    (self.a[3 * i - 3 + k], self.b[3 * i - 3 + k])
                } else {
                    (0.0, 0.0)
                };
                let inv_pivot = self.inv_pivot[i];
                self.a[3 * i + k] = (p[3 * i + k] * inv_density[k] - off * pa) * inv_pivot;
                self.b[3 * i + k] = (m2q - off * pb) * inv_pivot;
            }
        }
        for i in (first..n).rev() {
            let coefficient = self.coefficient[i];
            for k in 0..3 {
                self.a[3 * i + k] -= coefficient * self.a[3 * i + 3 + k];
                self.b[3 * i + k] -= coefficient * self.b[3 * i + 3 + k];
            }
        }
        let mut sums = KineticSums::default();
        for e in 0..n {
            let (ca, cb) = (c0 - e as f64 * dc, c0 - (e + 1) as f64 * dc);
            let (wa, wb) = ((2.0 * ca + cb) / 6.0, (ca + 2.0 * cb) / 6.0);
            let c2 = (ca * ca + ca * cb + cb * cb) / 3.0;
            for (k, mu) in density.iter().enumerate() {
                let dq = q[3 * e + 3 + k] - q[3 * e + k];
                let (a_a, a_b) = (self.a[3 * e + k], self.a[3 * e + 3 + k]);
                let (b_a, b_b) = (self.b[3 * e + k], self.b[3 * e + 3 + k]);
                let (big_a, big_b) = (ca * dq - b_a, cb * dq - b_b);
                sums.aa += mu * (a_a * a_a + a_a * a_b + a_b * a_b);
                sums.ab += mu * (2.0 * a_a * big_a + a_a * big_b + a_b * big_a + 2.0 * a_b * big_b);
                sums.bb += mu * (big_a * big_a + big_a * big_b + big_b * big_b);
                sums.pa += mu * dq * (a_a * wa + a_b * wb);
                sums.pb += mu * dq * (b_a * wa + b_b * wb);
                sums.pc += mu * dq * dq * c2;
            }
        }
        self.sums = sums;
        if let Some(tip) = self.tip.as_mut() {
            tip.observe(q, density);
        }
        self.root_sums = match self.root_velocity {
            Some(u0) => self.root_sums_of(u0, q, density, n, (c0, dc)),
            None => RootSums::default(),
        };
    }

    /// The sums of the moving root's part of the material velocity,
    /// `beta = u_0 d`, in `v = (a + V B) / l + beta`, of the state `q`
    /// whose `a`, `b` are solved, with the unit transport speeds
    /// `c^_i = c0 - i dc`.
    fn root_sums_of(
        &self,
        u0: [f64; 3],
        q: &[f64],
        density: &[f64; 3],
        n: usize,
        (c0, dc): (f64, f64),
    ) -> RootSums {
        let d = &self.root_response;
        let mut r = RootSums::default();
        for e in 0..n {
            let (ca, cb) = (c0 - e as f64 * dc, c0 - (e + 1) as f64 * dc);
            let (wa, wb) = ((2.0 * ca + cb) / 6.0, (ca + 2.0 * cb) / 6.0);
            for (k, mu) in density.iter().enumerate() {
                let dq = q[3 * e + 3 + k] - q[3 * e + k];
                let (beta_a, beta_b) = (u0[k] * d[e], u0[k] * d[e + 1]);
                let (a_a, a_b) = (self.a[3 * e + k], self.a[3 * e + 3 + k]);
                let (big_a, big_b) = (ca * dq - self.b[3 * e + k], cb * dq - self.b[3 * e + 3 + k]);
                r.ra +=
                    mu * (2.0 * a_a * beta_a + a_a * beta_b + a_b * beta_a + 2.0 * a_b * beta_b);
                r.rb += mu
                    * (2.0 * big_a * beta_a
                        + big_a * beta_b
                        + big_b * beta_a
                        + 2.0 * big_b * beta_b);
                r.rc += mu * (beta_a * beta_a + beta_a * beta_b + beta_b * beta_b);
                r.pbeta += mu * dq * (beta_a * wa + beta_b * wb);
            }
        }
        r
    }

    /// `T` and `Phi` (module docs) of the observed state on `grid`.
    pub fn energy(&self, grid: &GridInstant) -> KineticEnergy {
        if let Some(tip) = &self.tip {
            return self.energy_with_tip(tip, grid);
        }
        let (l, v) = (grid.element_length(), grid.speed);
        let s = &self.sums;
        let mut energy = KineticEnergy {
            kinetic: (s.aa + v * (s.ab + v * s.bb)) / (6.0 * l),
            transport: v * (s.pa + v * (s.pc - s.pb)) / l,
        };
        if self.root_velocity.is_some() {
            // With `v = x + beta`, `x = (a + V B) / l`, per element
            // `l/6 (v_a^2 + v_a v_b + v_b^2)` gains the cross terms and the
            // `beta` terms; `Phi` gains `int rho beta c q'`.
            let r = &self.root_sums;
            energy.kinetic += (r.ra + v * r.rb) / 6.0 + l * r.rc / 6.0;
            energy.transport += v * r.pbeta;
        }
        energy
    }

    /// `T` and `Phi` with a tip body (module docs, "A tip body"): the
    /// integrals of `1/2 rho v^2` and `rho (u c q' + c^2 q'^2)` with the
    /// material velocity `v = u + c q'` linear over each element, written
    /// out, and the body's `1/2 t u_n^2`.
    fn energy_with_tip(&self, tip: &TipKinematics, grid: &GridInstant) -> KineticEnergy {
        let n = grid.elements;
        let l = grid.element_length();
        let mut energy = KineticEnergy::default();
        let mut u_a: [f64; 3] = std::array::from_fn(|k| self.velocity(k, grid));
        for e in 0..n {
            let (ca, cb) = (grid.transport_speed(e), grid.transport_speed(e + 1));
            let u_b: [f64; 3] = std::array::from_fn(|k| self.velocity(3 * e + 3 + k, grid));
            for k in 0..3 {
                let mu = tip.density[k];
                let slope = tip.differences[3 * e + k] / l;
                let (va, vb) = (u_a[k] + ca * slope, u_b[k] + cb * slope);
                energy.kinetic += mu * l * (va * va + va * vb + vb * vb) / 6.0;
                let uc = (2.0 * u_a[k] * ca + u_a[k] * cb + u_b[k] * ca + 2.0 * u_b[k] * cb) / 6.0;
                let cc = (ca * ca + ca * cb + cb * cb) / 3.0;
                energy.transport += mu * l * slope * (uc + cc * slope);
            }
            u_a = u_b;
        }
        for (inertia, u) in tip.inertia.iter().zip(u_a) {
            energy.kinetic += 0.5 * inertia * u * u;
        }
        energy
    }

    /// The grid velocity of `dof` on `grid`.
    #[inline]
    pub fn velocity(&self, dof: usize, grid: &GridInstant) -> f64 {
        let u = self.velocity_without_tip(dof, grid);
        match &self.tip {
            None => u,
            Some(tip) => {
                let k = dof % 3;
                let tip_dof = 3 * grid.elements + k;
                let u_n = self.velocity_without_tip(tip_dof, grid);
                u - tip.sigma(k, grid.element_length()) * u_n * tip.response[dof / 3]
            }
        }
    }

    /// The grid velocity of `dof` on `grid` were there no tip body, `u^`
    /// of the module docs.
    #[inline]
    fn velocity_without_tip(&self, dof: usize, grid: &GridInstant) -> f64 {
        let u = (self.a[dof] - grid.speed * self.b[dof]) / grid.element_length();
        match self.root_velocity {
            Some(u0) => u + u0[dof % 3] * self.root_response[dof / 3],
            None => u,
        }
    }

    /// The momentum of the root node on `grid`, `[M1 u + M2 q]_root`
    /// (Eq. 34): the projection of the material momentum, so that the nodal
    /// momenta sum to `int rhoA v dX`.
    pub fn root_momentum(&self, q: &[f64], grid: &GridInstant, density: &[f64; 3]) -> [f64; 3] {
        let km = grid.element_kinetic(0);
        std::array::from_fn(|k| {
            density[k]
                * (km.m1[(0, 0)] * self.velocity(k, grid)
                    + km.m1[(0, 1)] * self.velocity(3 + k, grid)
                    + km.m2[(0, 0)] * q[k]
                    + km.m2[(0, 1)] * q[3 + k])
        })
    }

    /// The material velocity of the tip `(vx, vy, omega)` on `grid`.
    pub fn tip_velocity(&self, q: &[f64], grid: &GridInstant) -> [f64; 3] {
        let n = grid.elements;
        let l = grid.element_length();
        let c = grid.transport_speed(n);
        std::array::from_fn(|k| {
            let slope = (q[3 * n + k] - q[3 * n - 3 + k]) / l;
            self.velocity(3 * n + k, grid) + c * slope
        })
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
        // The root free, clamped at rest, and clamped on a moving hub,
        // without and with a tip body (a lumped `(m, m, Jz)` on the tip
        // node's diagonal of `M1`).
        let root_motion = [0.3, -0.7, 1.9];
        let cases = [(0, false), (1, false), (1, true)];
        let tips = [None, Some([0.7, 0.7, 4e-3])];
        for ((first, moving), tip) in tips
            .iter()
            .flat_map(|tip| cases.iter().map(move |case| (*case, *tip)))
        {
            let u: Vec<f64> = (0..3 * (n + 1))
                .map(|j| match (j < 3 * first, moving) {
                    (true, false) => 0.0,
                    (true, true) => root_motion[j],
                    (false, _) => f(j, 2),
                })
                .collect();
            let root_velocity = moving.then_some(root_motion);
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
            if let Some(t) = tip {
                for (k, inertia) in t.iter().enumerate() {
                    p[3 * n + k] += inertia * u[3 * n + k];
                }
            }
            let mut kin = Kinematics::new(n + 1, tip);
            kin.observe(&q, &p, &grid, &density, first, root_velocity);
            for (j, want) in u.iter().enumerate() {
                let got = kin.velocity(j, &grid);
                assert!(
                    (got - want).abs() < 1e-12,
                    "first {first}, moving {moving}, tip {tip:?}, dof {j}"
                );
            }
            // The kinetic energy and the transport part from the sums
            // against the integrals of the material velocity u + c q',
            // linear over each element, written out.
            let l = grid.element_length();
            let (mut kinetic, mut transport) = (0.0, 0.0);
            for e in 0..n {
                let (ca, cb) = (grid.transport_speed(e), grid.transport_speed(e + 1));
                for (k, mu) in density.iter().enumerate() {
                    let (a, b) = (3 * e + k, 3 * e + 3 + k);
                    let s = (q[b] - q[a]) / l;
                    let (va, vb) = (u[a] + ca * s, u[b] + cb * s);
                    kinetic += 0.5 * mu * l * (va * va + va * vb + vb * vb) / 3.0;
                    // int u c s + c^2 s^2 by Simpson's rule (exact for these
                    // quadratics).
                    let f = |t: f64| {
                        let (uu, cc) = (u[a] + t * (u[b] - u[a]), ca + t * (cb - ca));
                        uu * cc * s + cc * cc * s * s
                    };
                    transport += mu * l * (f(0.0) + 4.0 * f(0.5) + f(1.0)) / 6.0;
                }
            }
            if let Some(t) = tip {
                for (k, inertia) in t.iter().enumerate() {
                    kinetic += 0.5 * inertia * u[3 * n + k] * u[3 * n + k];
                }
            }
            let e = kin.energy(&grid);
            assert!(
                (e.kinetic - kinetic).abs() < 1e-12 * kinetic,
                "{} vs {kinetic}",
                e.kinetic
            );
            assert!(
                (e.transport - transport).abs() < 1e-12 * transport.abs(),
                "{} vs {transport}",
                e.transport
            );
        }
    }
}
