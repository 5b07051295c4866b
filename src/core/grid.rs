//! The moving reference grid (paper Sec. II and Eq. 40, generalised to a
//! varying speed) and the kinetic element matrices of Eqs. (31a)-(31c).
//!
//! The phantom beam has length `L(t) = L0 + int V dt`; its `n` elements have
//! equal length `l = L / n` and grid node `I` (0-based, root = 0) sits at
//! `X_I = I l` on the x axis. Nodes move with `dX_I/dt = (I / n) V`: the root
//! is fixed at the guide exit and the tip moves with the material.
//!
//! **Transport velocity (formulation notes, Sec. 1 and 3).** Our nodal
//! unknowns are the *inertial* positions `r_I` and section angles `theta_I`
//! of the material point that sits at grid node `I` at that instant. Their
//! time derivative along the grid, `r_dot`, is not the material velocity:
//! the material moves relative to the grid at `c(X) = V (1 - X / L)` (V at
//! the root, zero at the tip) along the material coordinate, so
//!
//! ```text
//!   v = r_dot + c(X) dr/dX,      omega = theta_dot + c(X) dtheta/dX.
//! ```
//!
//! This replaces the paper's `V^a = T_1j V_j` with the grid-following time
//! derivative of Eq. (28), which would count the grid motion twice (Eq. 26
//! with `V` instead of `c`) and project the flow onto the inertial axis
//! instead of along the beam. The linear deploying-cantilever test
//! (`tests/deploying_cantilever.rs`) against an independent Galerkin solution
//! decides: the `c(X)` form converges to it, the literal reading does not.
//!
//! Because `r` is inertial, the apparent force `-rhoA dV/dt e1` of a varying
//! speed (notes, Sec. 4) needs no separate term: it is the inertia of
//! `v = r_dot + c r'` with a time-dependent `c`.
//!
//! **Kinetic matrices.** With linear shape functions `N_a = 1 - eta`,
//! `N_b = eta` on an element of length `l`, and `c` linear between its node
//! values `c_a`, `c_b`, the element versions of Eqs. (31a)-(31c) (per unit
//! density, for each of the three fields) are
//!
//! ```text
//!   M1 = l/6 [2 1; 1 2]                                  (int N^T N dX)
//!   M2 = [[-(c_a/3 + c_b/6), c_a/3 + c_b/6],             (int N^T c N' dX)
//!         [-(c_a/6 + c_b/3), c_a/6 + c_b/3]]
//!   M3 = (c_a^2 + c_a c_b + c_b^2) / (3 l) [1 -1; -1 1]  (int c^2 N'^T N' dX)
//! ```

use nalgebra::Matrix2;

/// The phantom grid at one instant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GridInstant {
    /// Deployed (phantom) length L [m].
    pub length: f64,
    /// Deployment speed V [m/s] (zero after release).
    pub speed: f64,
    /// Number of elements.
    pub elements: usize,
    /// Which transport velocity the kinetic terms use.
    pub transport: TransportModel,
}

/// The transport velocity of the kinetic terms.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum TransportModel {
    /// `c(X) = V (1 - X / L)`: material speed relative to the moving grid
    /// (the formulation implemented).
    #[default]
    RelativeToGrid,
    /// `c = V` everywhere with the grid-following time derivative: the
    /// literal reading of Eqs. (1) and (28). Kept only so that the tests can
    /// show that it does not converge to the independent solution.
    PaperLiteral,
}

impl GridInstant {
    #[inline]
    pub fn element_length(&self) -> f64 {
        self.length / self.elements as f64
    }

    /// Reference position of node `i` on the x axis.
    #[inline]
    pub fn node_position(&self, i: usize) -> f64 {
        self.length * i as f64 / self.elements as f64
    }

    /// Speed of the material relative to the grid at node `i`,
    /// `c = V (1 - X_i / L)`.
    #[inline]
    pub fn transport_speed(&self, i: usize) -> f64 {
        match self.transport {
            TransportModel::RelativeToGrid => self.speed * (1.0 - i as f64 / self.elements as f64),
            TransportModel::PaperLiteral => self.speed,
        }
    }

    /// `(c_0, dc)` with `transport_speed(i) = c_0 - i dc`, for loops over
    /// the nodes without a division per node.
    #[inline]
    pub fn transport_line(&self) -> (f64, f64) {
        match self.transport {
            TransportModel::RelativeToGrid => (self.speed, self.speed / self.elements as f64),
            TransportModel::PaperLiteral => (self.speed, 0.0),
        }
    }

    /// The kinetic matrices of element `e` (per unit density).
    #[inline]
    pub fn element_kinetic(&self, e: usize) -> KineticMatrices {
        let l = self.element_length();
        let ca = self.transport_speed(e);
        let cb = self.transport_speed(e + 1);
        let m1 = Matrix2::new(l / 3.0, l / 6.0, l / 6.0, l / 3.0);
        let wa = ca / 3.0 + cb / 6.0;
        let wb = ca / 6.0 + cb / 3.0;
        let m2 = Matrix2::new(-wa, wa, -wb, wb);
        let s = (ca * ca + ca * cb + cb * cb) / (3.0 * l);
        let m3 = Matrix2::new(s, -s, -s, s);
        KineticMatrices { m1, m2, m3 }
    }
}

/// Element matrices of Eqs. (31a)-(31c).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct KineticMatrices {
    pub m1: Matrix2<f64>,
    pub m2: Matrix2<f64>,
    pub m3: Matrix2<f64>,
}
