//! The discrete internal force of one element over a time step: a discrete
//! gradient of the element's strain energy that conserves energy, linear
//! and angular momentum exactly (the construction is in the module docs of
//! [`super::dynamics`]), with its exact Jacobian in the step's unknowns.
//!
//! # The Jacobian in closed form (Eqs. J1-J6)
//!
//! The unknowns are `v = (dx_a, tau_a, dx_b, tau_b)`; (D6) is `g = P^T g0 +
//! beta G P v`, `beta = (W_2 - W_1 - g0 . P v) / n`, `n = P v . G P v`.
//!
//! **The end state (J1).** Only `s_2` depends on `v`. Along `tau -> tau +
//! dtau` the end rotation moves by `exp(A(tau) dtau) R_2` to first order,
//! `A` the Cayley differential ([`cayley_spatial_differential`]); the
//! positions move by `dx`. With `map = diag(I, A(tau_a), I, A(tau_b))`,
//! the consistent tangent `K_2` and the force `g(s_2)` of
//! [`super::element`],
//!
//! ```text
//!   dg0/dv = K_2 map / 2,     dW_2/dv = g(s_2)^T map,                          (J1)
//! ```
//!
//! evaluated blockwise: only the columns (rows) 3-5 and 9-11 change, by a
//! 12x3 times 3x3 product each.
//!
//! **The projection (J2).** With `u = (rbar_b - rbar_a)/2` half the
//! midpoint chord, the rigid increments are `R = [[I, [u]x], [0, I], [I,
//! -[u]x], [0, I]]` (translation, rotation about the midpoint centre), and
//! `R^T G R = diag(2 I / l^2, M_r)`, `M_r = 2 ((1 + |u|^2/l^2) I - u
//! u^T/l^2)`, block diagonal. So `P v = v - R alpha`, `alpha_t = (dx_a +
//! dx_b)/2`, `alpha_r = M_r^-1 ((dx_a - dx_b) x u / l^2 + tau_a + tau_b)`,
//! and `P^T x = x - G R gamma`, `gamma_t = l^2 (f_a + f_b)/2`, `gamma_r =
//! M_r^-1 ((f_a - f_b) x u + m_a + m_b)`:
//!
//! ```text
//!   P v   = (dx_a - alpha_t - u x alpha_r, tau_a - alpha_r,
//!            dx_b - alpha_t + u x alpha_r, tau_b - alpha_r),
//!   P^T x = (f_a - (gamma_t + u x gamma_r)/l^2, m_a - gamma_r,
//!            f_b - (gamma_t - u x gamma_r)/l^2, m_b - gamma_r).                (J2)
//! ```
//!
//! `P` depends on `v` only through `u`, `du/dv = U = (-I, 0, I, 0)/4`.
//!
//! **The derivatives in `u` (J3).** Along `u -> u + e_k` (at fixed `v`,
//! `x`), `dM_r y = (4 u_k y - 2 u y_k - 2 e_k (u . y))/l^2`, `dalpha_t =
//! dgamma_t = 0` and
//!
//! ```text
//!   dalpha_r = M_r^-1 ((dx_a - dx_b) x e_k / l^2 - dM_r alpha_r),
//!   d(P v)   = -(e_k x alpha_r + u x dalpha_r, dalpha_r,
//!                -(e_k x alpha_r + u x dalpha_r), dalpha_r),
//!   dgamma_r = M_r^-1 ((f_a - f_b) x e_k - dM_r gamma_r),
//!   d(P^T x) = -((e_k x gamma_r + u x dgamma_r)/l^2, dgamma_r,
//!                -(e_k x gamma_r + u x dgamma_r)/l^2, dgamma_r),             (J3)
//! ```
//!
//! the columns of the 12x3 matrices `D_v = d(P v)/du`, `D_g = d(P^T
//! g0)/du`.
//!
//! **The product rule (J4-J6).** `P` is a `G`-orthogonal projection: `G P
//! = P^T G` and `(G P v)^T P = (G P v)^T`. Differentiating (D6),
//!
//! ```text
//!   dg/dv = P^T (dg0/dv + beta G)                                              (J4)
//!         + (D_g + beta G D_v) U                                               (J5)
//!         + G P v (dbeta/dv),
//!   n dbeta/dv = dW_2/dv - (P v)^T dg0/dv - (P^T g0)^T - 2 beta (G P v)^T
//!                - (g0^T D_v + 2 beta (G P v)^T D_v) U,                        (J6)
//! ```
//!
//! using `d(g0 . P v) = (P v)^T dg0 + g0^T (P + D_v U)` and `dn = 2 (G P
//! v)^T (P + D_v U)`. (J4) is (J2)'s `P^T` applied to the twelve columns
//! (`M_r^-1` by the adjugate, formed once), (J5) three columns
//! each of (J3) spread by `U` onto the columns of `dx_a` and `dx_b`, (J6)
//! a rank-one update. Where `n <= 1e-28` (a rigid increment to round-off)
//! the ratio is not formed: `beta = 0` and (J6) is dropped, the dual
//! evaluation's branch exactly.
//!
//! The tests hold (J1)-(J6) to the former evaluation, first-order dual
//! numbers ([`Dual`]) in the twelve unknowns carried through the
//! projection and the ratio (kept as their oracle), at random states and
//! increments on both sides of the guard, and to central differences of
//! the discrete force. Kelvin-Voigt damping ((D8) of [`super::dynamics`])
//! is still differentiated by the dual numbers.

use std::ops::{Add, Div, Mul, Neg, Sub};

use nalgebra::{Matrix3, SMatrix, SVector, Vector3};

use super::element::{force_and_tangent, strains_generic, ElementState, SpatialSection};
use super::jet::{atan_sqrt_ratio_derivatives, Real};
use super::rotation::{cayley_spatial_differential, Quat};

/// The unknowns of one element in a step: `(dx_a, tau_a, dx_b, tau_b)`.
pub(crate) const N: usize = 12;

/// A value and its gradient in the element's twelve unknowns.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Dual {
    pub v: f64,
    pub g: [f64; N],
}

impl Dual {
    fn constant(v: f64) -> Self {
        Self { v, g: [0.0; N] }
    }
    fn variable(i: usize, v: f64) -> Self {
        let mut d = Self::constant(v);
        d.g[i] = 1.0;
        d
    }
    fn recip(self) -> Self {
        let r = 1.0 / self.v;
        let mut out = Self::constant(r);
        for i in 0..N {
            out.g[i] = -r * r * self.g[i];
        }
        out
    }
}

impl Add for Dual {
    type Output = Self;
    #[inline(always)]
    fn add(mut self, b: Self) -> Self {
        self.v += b.v;
        for i in 0..N {
            self.g[i] += b.g[i];
        }
        self
    }
}

impl Sub for Dual {
    type Output = Self;
    #[inline(always)]
    fn sub(mut self, b: Self) -> Self {
        self.v -= b.v;
        for i in 0..N {
            self.g[i] -= b.g[i];
        }
        self
    }
}

impl Neg for Dual {
    type Output = Self;
    #[inline(always)]
    fn neg(self) -> Self {
        self * -1.0
    }
}

impl Mul for Dual {
    type Output = Self;
    #[inline(always)]
    fn mul(self, b: Self) -> Self {
        let mut out = Self::constant(self.v * b.v);
        for i in 0..N {
            out.g[i] = self.v * b.g[i] + b.v * self.g[i];
        }
        out
    }
}

impl Add<f64> for Dual {
    type Output = Self;
    #[inline(always)]
    fn add(mut self, b: f64) -> Self {
        self.v += b;
        self
    }
}

impl Div for Dual {
    type Output = Self;
    #[inline(always)]
    fn div(self, b: Self) -> Self {
        b.recip().mul(self)
    }
}

impl Mul<f64> for Dual {
    type Output = Self;
    #[inline(always)]
    fn mul(mut self, b: f64) -> Self {
        self.v *= b;
        for i in 0..N {
            self.g[i] *= b;
        }
        self
    }
}

type V3 = [Dual; 3];

fn cross(a: &V3, b: &V3) -> V3 {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

fn dot(a: &V3, b: &V3) -> Dual {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

fn add(a: &V3, b: &V3) -> V3 {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}

fn sub(a: &V3, b: &V3) -> V3 {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

fn scale(a: &V3, s: f64) -> V3 {
    [a[0] * s, a[1] * s, a[2] * s]
}

/// `m^-1 b` for the symmetric positive definite `m = 2 ((1 + |u|^2/l^2) I
/// - u u^T / l^2)` (the Gram block of the rotations), by the adjugate.
fn solve_gram(u: &V3, inv_l2: f64, b: &V3) -> V3 {
    let uu = dot(u, u) * inv_l2;
    let one = Dual::constant(1.0);
    let m = |i: usize, j: usize| {
        let d = if i == j {
            one + uu
        } else {
            Dual::constant(0.0)
        };
        (d - u[i] * u[j] * inv_l2) * 2.0
    };
    let a = [0, 1, 2].map(|i| [0, 1, 2].map(|j| m(i, j)));
    let cof = |i: usize, j: usize| {
        let (i1, i2) = ((i + 1) % 3, (i + 2) % 3);
        let (j1, j2) = ((j + 1) % 3, (j + 2) % 3);
        a[i1][j1] * a[i2][j2] - a[i1][j2] * a[i2][j1]
    };
    let det = a[0][0] * cof(0, 0) + a[0][1] * cof(0, 1) + a[0][2] * cof(0, 2);
    let inv_det = det.recip();
    // The inverse is adj / det, adj[i][j] = cof(j, i) (symmetric here).
    [0, 1, 2].map(|i| (cof(0, i) * b[0] + cof(1, i) * b[1] + cof(2, i) * b[2]) * inv_det)
}

/// The discrete force of one element and what the step needs from it.
#[derive(Debug, Clone, Copy)]
pub(crate) struct DiscreteForce {
    /// The discrete gradient `g` (force and moment on a, then on b).
    pub force: SVector<f64, N>,
    /// `dg / d(dx_a, tau_a, dx_b, tau_b)`: exact without damping (with
    /// damping see [`KelvinVoigt`]).
    pub jacobian: SMatrix<f64, N, N>,
}

/// The end state of an element: `r2 = r1 + dx`, `R2 = cay(tau) R1` at both
/// nodes.
pub(crate) fn end_state(start: &ElementState, inc: &[f64; N]) -> ElementState {
    let t = |k: usize| [inc[k], inc[k + 1], inc[k + 2]];
    ElementState {
        ra: [0, 1, 2].map(|k| start.ra[k] + inc[k]),
        qa: (Quat::cayley(&t(3)) * start.qa).normalized(),
        rb: [0, 1, 2].map(|k| start.rb[k] + inc[6 + k]),
        qb: (Quat::cayley(&t(9)) * start.qb).normalized(),
    }
}

/// Below this value of `|P v|_G^2` (dimensionless: translations in element
/// lengths) the increment is rigid to round-off and the ratio of the
/// construction is not formed: its numerator is then of the order of the
/// round-off of the energy difference (module docs of [`super::dynamics`]).
const RIGID_INCREMENT: f64 = 1e-28;

/// The discrete gradient of the element between the start state (whose
/// force `start_force` and energy `start_energy` are given) and the end
/// state reached by the increments `inc`, with its Jacobian (Eqs. J1-J6 of
/// the module docs).
pub(crate) fn discrete_force(
    section: &SpatialSection,
    l: f64,
    start: &ElementState,
    start_force: &SVector<f64, N>,
    start_energy: f64,
    damping: Option<&KelvinVoigt>,
    inc: &[f64; N],
) -> DiscreteForce {
    let end = end_state(start, inc);
    let t2 = force_and_tangent(section, &end, l);
    // (J1): half the end tangent and dW_2 along the unknowns, blockwise.
    let mut half_tangent = t2.consistent() * 0.5;
    let mut dw_row = t2.force;
    for k in [3usize, 9] {
        let a = cayley_spatial_differential(&[inc[k], inc[k + 1], inc[k + 2]]);
        let columns = half_tangent.fixed_view::<N, 3>(0, k) * a;
        half_tangent
            .fixed_view_mut::<N, 3>(0, k)
            .copy_from(&columns);
        let row = a.transpose() * dw_row.fixed_rows::<3>(k);
        dw_row.fixed_rows_mut::<3>(k).copy_from(&row);
    }
    let g0 = (start_force + t2.force) * 0.5;
    let ends = EndTerms {
        g0,
        half_tangent,
        dw: t2.energy - start_energy,
        dw_row,
    };
    let mut out = projected_force(&Projector::new(l, start, inc), &ends, inc);
    if let Some(kv) = damping {
        let v: [Dual; N] = std::array::from_fn(|i| Dual::variable(i, inc[i]));
        let (gd, _) = damping_force(&Projection::new(l, start, &v), kv, start, l, inc);
        for (i, di) in gd.iter().enumerate() {
            out.force[i] += di.v;
            for j in 0..N {
                out.jacobian[(i, j)] += di.g[j];
            }
        }
    }
    out
}

/// What (D6) takes from the two states: `g0`, `dg0/dv` (half the end
/// tangent along the unknowns), `W_2 - W_1` and `dW_2/dv`.
struct EndTerms {
    g0: SVector<f64, N>,
    half_tangent: SMatrix<f64, N, N>,
    dw: f64,
    dw_row: SVector<f64, N>,
}

type V12 = SVector<f64, N>;

fn block(x: &V12, k: usize) -> Vector3<f64> {
    Vector3::new(x[k], x[k + 1], x[k + 2])
}

fn blocks(a: Vector3<f64>, ra: Vector3<f64>, b: Vector3<f64>, rb: Vector3<f64>) -> V12 {
    V12::from_fn(|i, _| [a, ra, b, rb][i / 3][i % 3])
}

/// The projection `P` of (D6) at the midpoint chord of one increment, in
/// plain numbers: `u` half the midpoint chord and the inverse of the
/// rotations' Gram block `M_r = 2 ((1 + |u|^2/l^2) I - u u^T/l^2)`.
struct Projector {
    inv_l2: f64,
    u: Vector3<f64>,
    /// The adjugate of `M_r` and the inverse of its determinant.
    adjugate: Matrix3<f64>,
    inv_det: f64,
}

impl Projector {
    fn new(l: f64, start: &ElementState, inc: &[f64; N]) -> Self {
        let inv_l2 = 1.0 / (l * l);
        let u = Vector3::from_fn(|k, _| {
            0.5 * (start.rb[k] - start.ra[k]) + (inc[6 + k] - inc[k]) * 0.25
        });
        let uu = u.dot(&u) * inv_l2;
        let m = Matrix3::from_fn(|i, j| {
            let d = if i == j { 1.0 + uu } else { 0.0 };
            (d - u[i] * u[j] * inv_l2) * 2.0
        });
        // By the adjugate, as the dual path (positive definite: det >= 8).
        let cof = |i: usize, j: usize| {
            let (i1, i2) = ((i + 1) % 3, (i + 2) % 3);
            let (j1, j2) = ((j + 1) % 3, (j + 2) % 3);
            m[(i1, j1)] * m[(i2, j2)] - m[(i1, j2)] * m[(i2, j1)]
        };
        let det = m[(0, 0)] * cof(0, 0) + m[(0, 1)] * cof(0, 1) + m[(0, 2)] * cof(0, 2);
        Self {
            inv_l2,
            u,
            adjugate: Matrix3::from_fn(|i, j| cof(j, i)),
            inv_det: 1.0 / det,
        }
    }

    /// `M_r^-1 b`, rounded as [`solve_gram`] rounds it (so that the force
    /// is the dual evaluation's to the last bit: the ratio of (D6)
    /// amplifies its round-off for a nearly rigid increment).
    fn solve_gram(&self, b: &Vector3<f64>) -> Vector3<f64> {
        let a = &self.adjugate;
        Vector3::from_fn(|i, _| {
            (a[(i, 0)] * b[0] + a[(i, 1)] * b[1] + a[(i, 2)] * b[2]) * self.inv_det
        })
    }

    fn metric(&self, i: usize) -> f64 {
        Projection::metric_of(self.inv_l2, i)
    }

    /// `dM_r y` along `u -> u + e_k` (Eq. J3).
    fn gram_change(&self, k: usize, y: &Vector3<f64>) -> Vector3<f64> {
        let mut out = y * (4.0 * self.u[k]) - self.u * (2.0 * y[k]);
        out[k] -= 2.0 * self.u.dot(y);
        out * self.inv_l2
    }

    /// `P v` and the rigid rotation `alpha_r` taken off (Eq. J2).
    fn apply(&self, v: &V12) -> (V12, Vector3<f64>) {
        let (dxa, ta, dxb, tb) = (block(v, 0), block(v, 3), block(v, 6), block(v, 9));
        let alpha_t = (dxa + dxb) * 0.5;
        let rhs = (dxa - dxb).cross(&self.u) * self.inv_l2 + (ta + tb);
        let alpha_r = self.solve_gram(&rhs);
        let ua = self.u.cross(&alpha_r);
        let pv = blocks(
            dxa - alpha_t - ua,
            ta - alpha_r,
            dxb - alpha_t + ua,
            tb - alpha_r,
        );
        (pv, alpha_r)
    }

    /// `d(P v)/du_k` at fixed `v` (Eq. J3).
    fn apply_du(&self, v: &V12, alpha_r: &Vector3<f64>, k: usize) -> V12 {
        let e = Vector3::ith(k, 1.0);
        let d = block(v, 0) - block(v, 6);
        let dar = self.solve_gram(&(d.cross(&e) * self.inv_l2 - self.gram_change(k, alpha_r)));
        let da = e.cross(alpha_r) + self.u.cross(&dar);
        blocks(-da, -dar, da, -dar)
    }

    /// `P^T x` and the rigid rotation `gamma_r` of `x` (Eq. J2).
    fn transpose_apply(&self, x: &V12) -> (V12, Vector3<f64>) {
        let (fa, ma, fb, mb) = (block(x, 0), block(x, 3), block(x, 6), block(x, 9));
        let gamma_t = (fa + fb) * (0.5 / self.inv_l2);
        let gamma_r = self.solve_gram(&((fa - fb).cross(&self.u) + (ma + mb)));
        let ug = self.u.cross(&gamma_r);
        let ptx = blocks(
            fa - (gamma_t + ug) * self.inv_l2,
            ma - gamma_r,
            fb - (gamma_t - ug) * self.inv_l2,
            mb - gamma_r,
        );
        (ptx, gamma_r)
    }

    /// `d(P^T x)/du_k` at fixed `x` (Eq. J3).
    fn transpose_apply_du(&self, x: &V12, gamma_r: &Vector3<f64>, k: usize) -> V12 {
        let e = Vector3::ith(k, 1.0);
        let d = block(x, 0) - block(x, 6);
        let dgr = self.solve_gram(&(d.cross(&e) - self.gram_change(k, gamma_r)));
        let da = (e.cross(gamma_r) + self.u.cross(&dgr)) * self.inv_l2;
        blocks(-da, -dgr, da, -dgr)
    }
}

/// (D6) and its Jacobian (J4-J6) from the end terms at the increment `inc`.
fn projected_force(p: &Projector, ends: &EndTerms, inc: &[f64; N]) -> DiscreteForce {
    let v = V12::from_column_slice(inc);
    let (pv, alpha_r) = p.apply(&v);
    let (ptg, gamma_r) = p.transpose_apply(&ends.g0);
    let gpv = V12::from_fn(|i, _| pv[i] * p.metric(i));
    let norm: f64 = (0..N).map(|i| pv[i] * pv[i] * p.metric(i)).sum();
    let rigid = norm <= RIGID_INCREMENT;
    let inv_norm = 1.0 / norm;
    let beta = if rigid {
        0.0
    } else {
        let g0_pv = (0..N).fold(0.0, |acc, i| acc + ends.g0[i] * pv[i]);
        (ends.dw - g0_pv) * inv_norm
    };
    let force = if rigid {
        ptg
    } else {
        V12::from_fn(|i, _| ptg[i] + beta * pv[i] * p.metric(i))
    };
    // (J4): P^T (dg0/dv + beta G), column by column.
    let mut jacobian = ends.half_tangent;
    for i in 0..N {
        jacobian[(i, i)] += beta * p.metric(i);
    }
    for j in 0..N {
        let (column, _) = p.transpose_apply(&jacobian.column(j).into_owned());
        jacobian.set_column(j, &column);
    }
    // (J5): the motion of the midpoint chord, du/dv = (-I, 0, I, 0)/4.
    let mut chord_row = [0.0; 3];
    for k in 0..3 {
        let dpv = p.apply_du(&v, &alpha_r, k);
        let dptg = p.transpose_apply_du(&ends.g0, &gamma_r, k);
        let column = dptg + gdv(p, &dpv) * beta;
        chord_row[k] = ends.g0.dot(&dpv) + 2.0 * beta * gpv.dot(&dpv);
        for i in 0..N {
            jacobian[(i, k)] -= 0.25 * column[i];
            jacobian[(i, 6 + k)] += 0.25 * column[i];
        }
    }
    if !rigid {
        // (J6): G P v times the gradient of beta.
        let mut dbeta =
            (ends.dw_row - ends.half_tangent.tr_mul(&pv) - ptg - gpv * (2.0 * beta)) * inv_norm;
        for k in 0..3 {
            dbeta[k] += 0.25 * chord_row[k] * inv_norm;
            dbeta[6 + k] -= 0.25 * chord_row[k] * inv_norm;
        }
        jacobian += gpv * dbeta.transpose();
    }
    DiscreteForce { force, jacobian }
}

/// `G x`.
fn gdv(p: &Projector, x: &V12) -> V12 {
    V12::from_fn(|i, _| x[i] * p.metric(i))
}

/// The former evaluation of [`discrete_force`]: the projection and the
/// ratio of (D6) carried by first-order dual numbers, the tests' oracle for
/// the closed-form Jacobian.
#[cfg(test)]
fn discrete_force_by_duals(
    section: &SpatialSection,
    l: f64,
    start: &ElementState,
    start_force: &SVector<f64, N>,
    start_energy: f64,
    inc: &[f64; N],
) -> DiscreteForce {
    let end = end_state(start, inc);
    let t2 = force_and_tangent(section, &end, l);
    let mut map = SMatrix::<f64, N, N>::identity();
    for k in [3usize, 9] {
        let a = cayley_spatial_differential(&[inc[k], inc[k + 1], inc[k + 2]]);
        map.fixed_view_mut::<3, 3>(k, k).copy_from(&a);
    }
    let k2 = t2.consistent() * map;
    let dw_row = t2.force.transpose() * map;
    let v: [Dual; N] = std::array::from_fn(|i| Dual::variable(i, inc[i]));
    let g0: [Dual; N] = std::array::from_fn(|i| Dual {
        v: 0.5 * (start_force[i] + t2.force[i]),
        g: std::array::from_fn(|j| 0.5 * k2[(i, j)]),
    });
    let dw = Dual {
        v: t2.energy - start_energy,
        g: std::array::from_fn(|j| dw_row[j]),
    };
    let g = project(&Projection::new(l, start, &v), &g0, dw);
    DiscreteForce {
        force: SVector::from_fn(|i, _| g[i].v),
        jacobian: SMatrix::from_fn(|i, j| g[i].g[j]),
    }
}

/// The `G`-orthogonal projection `P` off the rigid increments at the
/// midpoint positions (module docs of [`super::dynamics`]), applied to the
/// unknowns: `P v` and `|P v|_G^2`.
struct Projection {
    inv_l2: f64,
    /// Half the midpoint chord, `u = (r_b + dx_b/2 - r_a - dx_a/2) / 2`.
    u: V3,
    pv: [Dual; N],
    norm: Dual,
}

fn part(x: &[Dual; N], k: usize) -> V3 {
    [x[k], x[k + 1], x[k + 2]]
}

fn join(a: V3, ra: V3, b: V3, rb: V3) -> [Dual; N] {
    std::array::from_fn(|i| [a, ra, b, rb][i / 3][i % 3])
}

impl Projection {
    fn new(l: f64, start: &ElementState, v: &[Dual; N]) -> Self {
        let inv_l2 = 1.0 / (l * l);
        let (dxa, ta, dxb, tb) = (part(v, 0), part(v, 3), part(v, 6), part(v, 9));
        let u: V3 = std::array::from_fn(|k| {
            Dual::constant(0.5 * (start.rb[k] - start.ra[k])) + (dxb[k] - dxa[k]) * 0.25
        });
        // Coefficients of v on the rigid increments: translation and rotation.
        let alpha_t = scale(&add(&dxa, &dxb), 0.5);
        let rhs = add(&scale(&cross(&sub(&dxa, &dxb), &u), inv_l2), &add(&ta, &tb));
        let alpha_r = solve_gram(&u, inv_l2, &rhs);
        let ua = cross(&u, &alpha_r);
        let pv = join(
            sub(&sub(&dxa, &alpha_t), &ua),
            sub(&ta, &alpha_r),
            add(&sub(&dxb, &alpha_t), &ua),
            sub(&tb, &alpha_r),
        );
        let mut norm = Dual::constant(0.0);
        for (i, x) in pv.iter().enumerate() {
            norm = norm + *x * *x * Self::metric_of(inv_l2, i);
        }
        Self {
            inv_l2,
            u,
            pv,
            norm,
        }
    }

    fn metric_of(inv_l2: f64, i: usize) -> f64 {
        if i % 6 < 3 {
            inv_l2
        } else {
            1.0
        }
    }

    fn metric(&self, i: usize) -> f64 {
        Self::metric_of(self.inv_l2, i)
    }

    /// Whether `P v` is a rigid increment to round-off (the ratios of the
    /// construction are then not formed).
    fn is_rigid(&self) -> bool {
        self.norm.v <= RIGID_INCREMENT
    }

    /// `P^T x = x - G R (R^T G R)^-1 R^T x`.
    fn transpose_apply(&self, x: &[Dual; N]) -> [Dual; N] {
        let (inv_l2, u) = (self.inv_l2, &self.u);
        let (fa, ma, fb, mb) = (part(x, 0), part(x, 3), part(x, 6), part(x, 9));
        let gamma_t = scale(&add(&fa, &fb), 0.5 / inv_l2);
        let gamma_r = solve_gram(u, inv_l2, &add(&cross(&sub(&fa, &fb), u), &add(&ma, &mb)));
        let ug = cross(u, &gamma_r);
        join(
            sub(&fa, &scale(&add(&gamma_t, &ug), inv_l2)),
            sub(&ma, &gamma_r),
            sub(&fb, &scale(&sub(&gamma_t, &ug), inv_l2)),
            sub(&mb, &gamma_r),
        )
    }
}

/// `g = P^T g0 + beta G P v`, `beta = (dW - g0 . P v) / (P v . G P v)`
/// (Eq. D6 of [`super::dynamics`]), in duals.
#[cfg(test)]
fn project(p: &Projection, g0: &[Dual; N], dw: Dual) -> [Dual; N] {
    let ptg = p.transpose_apply(g0);
    if p.is_rigid() {
        return ptg;
    }
    let g0_pv = g0
        .iter()
        .zip(&p.pv)
        .fold(Dual::constant(0.0), |acc, (g, v)| acc + *g * *v);
    let beta = (dw - g0_pv) * p.norm.recip();
    std::array::from_fn(|i| ptg[i] + beta * p.pv[i] * p.metric(i))
}

/// Kelvin-Voigt damping of one element over a step (Eq. D8 of
/// [`super::dynamics`]): the weight `l eta / h`, the section stiffnesses
/// `diag(C, D)`, and the strains `E_1 = (Gamma_1, K_1)` of the start state
/// with their derivative `B_1` in the unknowns at zero.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct KelvinVoigt {
    pub weight: f64,
    pub stiffness: [f64; 6],
    pub start_strains: [f64; 6],
    pub start_operator: [[f64; N]; 6],
    /// `[l / l_1, l / l_2]`: on a moving grid ([`super::deploy`]) the
    /// strains above and the operator are taken at the step's element
    /// length `l`, but the material's strain rate is that of each state on
    /// its own grid, `E(l_i) = (l / l_i) E(l) + (l / l_i - 1) e_1` (in the
    /// stretch; the strains scale as `1/l`). `[1, 1]` at a fixed length.
    pub length_ratios: [f64; 2],
}

impl KelvinVoigt {
    /// One unset entry per element of `elements` when the rod is damped
    /// (`damping_time > 0`), none otherwise: the step fills them at its
    /// start ([`KelvinVoigt::at_start`]), so it allocates nothing.
    pub fn buffers(elements: usize, damping_time: f64) -> Vec<KelvinVoigt> {
        let unset = KelvinVoigt {
            weight: 0.0,
            stiffness: [0.0; 6],
            start_strains: [0.0; 6],
            start_operator: [[0.0; N]; 6],
            length_ratios: [1.0, 1.0],
        };
        if damping_time > 0.0 {
            vec![unset; elements]
        } else {
            Vec::new()
        }
    }

    /// The start state's strains and their derivative.
    pub fn at_start(section: &SpatialSection, l: f64, start: &ElementState, weight: f64) -> Self {
        let e = strains_of_increment(start, l, &[0.0; N]);
        let (c, d) = (section.force_stiffness(), section.moment_stiffness());
        Self {
            weight,
            stiffness: [c[0], c[1], c[2], d[0], d[1], d[2]],
            start_strains: e.map(|x| x.v),
            start_operator: e.map(|x| x.g),
            length_ratios: [1.0, 1.0],
        }
    }

    /// The same on a moving grid: the states' element lengths are `l /
    /// ratios[0]` and `l / ratios[1]` (see [`Self::length_ratios`]).
    pub fn on_moving_grid(self, ratios: [f64; 2]) -> Self {
        Self {
            length_ratios: ratios,
            ..self
        }
    }

    /// The material strain change `E_2(l_2) - E_1(l_1)` of component `r`
    /// from the end strain `end` and the start strain `start`, both at the
    /// step's element length.
    fn material_change<T: Real>(&self, r: usize, end: T, start: f64) -> T {
        let [s1, s2] = self.length_ratios;
        let stretch = if r == 0 { s2 - s1 } else { 0.0 };
        end * s2 + (stretch - s1 * start)
    }
}

impl KelvinVoigt {
    /// `D = l eta/h dE . diag(C, D) dE` of the increments `inc` from
    /// `start`, strains at the element length `l` (Eq. D8).
    pub fn dissipation(&self, start: &ElementState, inc: &[f64; N], l: f64) -> f64 {
        self.work_and_dissipation(start, inc, l).1
    }

    /// The damping force's work on the increments, `l eta/h dE_l .
    /// diag(C, D) dE` (`dE_l` the strain change at the step's length `l`),
    /// and the dissipation `D = l eta/h dE . diag(C, D) dE` of the material
    /// strain change `dE` (equal at a fixed length; on a moving grid their
    /// difference is the damping's work on the grid's stretch).
    pub fn work_and_dissipation(&self, start: &ElementState, inc: &[f64; N], l: f64) -> (f64, f64) {
        let end = end_state(start, inc).strains(l);
        let e1 = start.strains(l);
        let six = |g: [f64; 3], k: [f64; 3]| [g[0], g[1], g[2], k[0], k[1], k[2]];
        let (e1, e2) = (six(e1.gamma, e1.kappa), six(end.gamma, end.kappa));
        let (mut work, mut dissipation) = (0.0, 0.0);
        for r in 0..6 {
            let material = self.material_change(r, e2[r], e1[r]);
            work += self.weight * self.stiffness[r] * (e2[r] - e1[r]) * material;
            dissipation += self.weight * self.stiffness[r] * material * material;
        }
        (work, dissipation)
    }
}

impl Real for Dual {
    fn constant(v: f64) -> Self {
        Dual::constant(v)
    }
    fn value(&self) -> f64 {
        self.v
    }
    fn sqrt(self) -> Self {
        let s = self.v.sqrt();
        let mut out = Dual::constant(s);
        for i in 0..N {
            out.g[i] = 0.5 / s * self.g[i];
        }
        out
    }
    fn atan_sqrt_ratio(self) -> Self {
        let (f0, f1, _) = atan_sqrt_ratio_derivatives(self.v);
        let mut out = Dual::constant(f0);
        for i in 0..N {
            out.g[i] = f1 * self.g[i];
        }
        out
    }
}

/// The chord and the nodal rotations of the end state reached by the
/// increments `v` (`r + dx`, `cay(tau) R` at both nodes), in duals.
fn state_of_increment(start: &ElementState, v: &[Dual; N]) -> (V3, Quat<Dual>, Quat<Dual>) {
    let cayley = |k: usize| {
        let t = part(v, k);
        let s = (dot(&t, &t) * 0.25 + 1.0).sqrt().recip();
        Quat {
            w: s,
            v: [t[0] * s * 0.5, t[1] * s * 0.5, t[2] * s * 0.5],
        }
    };
    let lift = |q: &Quat<f64>| Quat {
        w: Dual::constant(q.w),
        v: q.v.map(Dual::constant),
    };
    let qa = cayley(3) * lift(&start.qa);
    let qb = cayley(9) * lift(&start.qb);
    let d: V3 =
        std::array::from_fn(|k| Dual::constant(start.rb[k] - start.ra[k]) + v[6 + k] - v[k]);
    (d, qa, qb)
}

/// The strains `(Gamma, K)` of the end state reached by the increments
/// `inc`, with their derivatives in the increments.
fn strains_of_increment(start: &ElementState, l: f64, inc: &[f64; N]) -> [Dual; 6] {
    let v: [Dual; N] = std::array::from_fn(|i| Dual::variable(i, inc[i]));
    let (d, qa, qb) = state_of_increment(start, &v);
    let (gamma, kappa) = strains_generic(&d, &qa, &qb, l);
    [gamma[0], gamma[1], gamma[2], kappa[0], kappa[1], kappa[2]]
}

/// The continuous force and the energy of an element state, in the closed
/// form of [`super::element`]: the same evaluation as the end state's in
/// [`force_and_tangent`], so that `W_2 - W_1` in (D6) carries no round-off
/// from two different formulas (its ratio would amplify it as the step
/// shrinks).
pub(crate) fn force_and_energy(
    section: &SpatialSection,
    l: f64,
    state: &ElementState,
) -> (SVector<f64, N>, f64) {
    super::element::force_and_energy(section, state, l)
}

/// The damping force `l eta/h Bbar^T diag(C, D) (E_2 - E_1)` with `Bbar =
/// B_m P + (E_2 - E_1 - B_m P v) (G P v)^T / |P v|_G^2`, `B_m = (B_1 +
/// B_2)/2`, and the energy it dissipates, `l eta/h dE . diag(C, D) dE`.
/// The Jacobian carries every derivative except that of `B_2` (the second
/// derivative of the strains), a term of the order of `eta dE / h` times
/// the curvature of the strains.
fn damping_force(
    p: &Projection,
    kv: &KelvinVoigt,
    start: &ElementState,
    l: f64,
    inc: &[f64; N],
) -> ([Dual; N], f64) {
    let e2 = strains_of_increment(start, l, inc);
    let de: [Dual; 6] = std::array::from_fn(|r| e2[r] + (-kv.start_strains[r]));
    let material: [Dual; 6] =
        std::array::from_fn(|r| kv.material_change(r, e2[r], kv.start_strains[r]));
    let y: [Dual; 6] = std::array::from_fn(|r| material[r] * kv.stiffness[r]);
    let bm = |r: usize, j: usize| 0.5 * (kv.start_operator[r][j] + e2[r].g[j]);
    let bty: [Dual; N] =
        std::array::from_fn(|j| (0..6).fold(Dual::constant(0.0), |acc, r| acc + y[r] * bm(r, j)));
    let mut g = p.transpose_apply(&bty);
    let dissipation = kv.weight * (0..6).map(|r| material[r].v * y[r].v).sum::<f64>();
    if !p.is_rigid() {
        let mut c = Dual::constant(0.0);
        for r in 0..6 {
            let bm_pv = (0..N).fold(Dual::constant(0.0), |acc, j| acc + p.pv[j] * bm(r, j));
            c = c + (de[r] - bm_pv) * y[r];
        }
        let ratio = c * p.norm.recip();
        for (i, gi) in g.iter_mut().enumerate() {
            *gi = *gi + ratio * p.pv[i] * p.metric(i);
        }
    }
    (g.map(|x| x * kv.weight), dissipation)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn section() -> SpatialSection {
        SpatialSection {
            axial: 50.0,
            shear_y: 20.0,
            shear_z: 30.0,
            torsion: 0.7,
            bending_y: 1.3,
            bending_z: 0.9,
        }
    }

    fn start() -> ElementState {
        ElementState {
            ra: [0.1, -0.2, 0.05],
            qa: Quat::exp(&[0.3, -0.5, 0.8]),
            rb: [0.35, 0.02, -0.11],
            qb: Quat::exp(&[-0.2, 0.4, 1.6]),
        }
    }

    fn force_of(inc: &[f64; N]) -> DiscreteForce {
        let (sec, s, l) = (section(), start(), 0.3);
        let t1 = force_and_tangent(&sec, &s, l);
        discrete_force(&sec, l, &s, &t1.force, t1.energy, None, inc)
    }

    const INC: [f64; N] = [
        0.02, -0.01, 0.03, 0.2, -0.1, 0.15, -0.01, 0.04, 0.02, -0.3, 0.25, 0.1,
    ];

    /// The forces of `force` sum to zero and have no moment about the
    /// midpoint positions of the increment `INC` from `s`, to round-off.
    fn assert_balanced(force: &SVector<f64, N>, s: &ElementState, scale: f64) {
        let f = |k: usize| nalgebra::Vector3::new(force[k], force[k + 1], force[k + 2]);
        assert!((f(0) + f(6)).amax() < 1e-14 * scale);
        let mid = |r: &[f64; 3], k: usize| {
            nalgebra::Vector3::new(
                r[0] + 0.5 * INC[k],
                r[1] + 0.5 * INC[k + 1],
                r[2] + 0.5 * INC[k + 2],
            )
        };
        let torque = mid(&s.ra, 0).cross(&f(0)) + mid(&s.rb, 6).cross(&f(6)) + f(3) + f(9);
        assert!(torque.amax() < 1e-14 * scale, "{torque:?}");
    }

    /// The three conservation properties, for a large increment (rotations
    /// of 0.3-0.4 rad): `g . v = W2 - W1`, `sum f = 0`, `sum rbar x f + m =
    /// 0`, each to round-off of its terms.
    #[test]
    fn discrete_force_does_the_energy_change_and_balances() {
        let (sec, s, l) = (section(), start(), 0.3);
        let d = force_of(&INC);
        let w2 = end_state(&s, &INC).energy(&sec, l);
        let w1 = s.energy(&sec, l);
        let work: f64 = (0..N).map(|i| d.force[i] * INC[i]).sum();
        let scale = d.force.amax() * 0.5;
        assert!(
            (work - (w2 - w1)).abs() < 1e-14 * scale,
            "{work} {}",
            w2 - w1
        );
        assert_balanced(&d.force, &s, d.force.amax());
    }

    /// With Kelvin-Voigt damping the force does the energy change plus the
    /// dissipation `l eta/h dE . diag(C, D) dE >= 0`, and still balances.
    #[test]
    fn damped_discrete_force_does_the_energy_change_plus_the_dissipation() {
        let (sec, s, l) = (section(), start(), 0.3);
        let t1 = force_and_tangent(&sec, &s, l);
        let kv = KelvinVoigt::at_start(&sec, l, &s, l * 0.05 / 0.01);
        let d = discrete_force(&sec, l, &s, &t1.force, t1.energy, Some(&kv), &INC);
        let v: [Dual; N] = std::array::from_fn(|i| Dual::variable(i, INC[i]));
        let (_, dissipation) = damping_force(&Projection::new(l, &s, &v), &kv, &s, l, &INC);
        let w2 = end_state(&s, &INC).energy(&sec, l);
        let w1 = s.energy(&sec, l);
        let work: f64 = (0..N).map(|i| d.force[i] * INC[i]).sum();
        let scale = d.force.amax();
        assert!(dissipation > 0.1 * (w2 - w1).abs(), "{dissipation}");
        assert!(
            (work - (w2 - w1) - dissipation).abs() < 1e-14 * scale,
            "{work} {} {dissipation}",
            w2 - w1
        );
        assert_balanced(&d.force, &s, d.force.amax());
    }

    /// The closed-form force and energy of the discrete step are the jet's
    /// to round-off.
    #[test]
    fn first_order_force_agrees_with_the_jet() {
        let (sec, s, l) = (section(), start(), 0.3);
        // The jet of the generic energy: independent of the closed form
        // that `force_and_energy` evaluates.
        let t = crate::core::spatial::element::force_and_tangent_by_jet(&sec, &s, l);
        let (f, w) = force_and_energy(&sec, l, &s);
        assert!(
            (f - t.force).amax() < 1e-14 * t.force.amax(),
            "{f} {}",
            t.force
        );
        assert!((w - t.energy).abs() < 1e-15 * t.energy.abs());
    }

    /// The Jacobian is the derivative of the force: central differences in
    /// each unknown, O(eps^2).
    #[test]
    fn jacobian_matches_central_differences_of_the_discrete_force() {
        assert_central_differences(force_of, &INC, "INC");
    }

    /// Each column of the Jacobian of `at` at `inc` against the central
    /// difference of its force with step 1e-6, O(eps^2).
    fn assert_central_differences(
        at: impl Fn(&[f64; N]) -> DiscreteForce,
        inc: &[f64; N],
        what: &str,
    ) {
        let d = at(inc);
        let eps = 1e-6;
        for j in 0..N {
            let (mut p, mut m) = (*inc, *inc);
            p[j] += eps;
            m[j] -= eps;
            let fd = (at(&p).force - at(&m).force) / (2.0 * eps);
            let err = (fd - d.jacobian.column(j)).amax();
            assert!(
                err < 1e-6 * d.jacobian.amax(),
                "{what}, column {j}: {err:e}"
            );
        }
    }

    /// Uniform numbers in `[-1, 1)` from a fixed seed (xorshift64).
    struct Numbers(u64);

    impl Numbers {
        fn next(&mut self) -> f64 {
            self.0 ^= self.0 << 13;
            self.0 ^= self.0 >> 7;
            self.0 ^= self.0 << 17;
            (self.0 >> 11) as f64 / (1u64 << 52) as f64 - 1.0
        }
        fn three(&mut self, s: f64) -> [f64; 3] {
            [self.next() * s, self.next() * s, self.next() * s]
        }
        /// An element state of length near `l`: any nodal rotations, the
        /// chord turned and stretched by up to a fifth.
        fn state(&mut self, l: f64) -> ElementState {
            let ra = self.three(1.0);
            let d = self.three(0.2 * l);
            let axis = Quat::exp(&self.three(3.0)).rotate(&[l, 0.0, 0.0]);
            ElementState {
                ra,
                qa: Quat::exp(&self.three(3.0)),
                rb: [0, 1, 2].map(|k| ra[k] + axis[k] + d[k]),
                qb: Quat::exp(&self.three(3.0)),
            }
        }
    }

    fn both_ways(s: &ElementState, inc: &[f64; N]) -> (DiscreteForce, DiscreteForce) {
        let (sec, l) = (section(), 0.3);
        let t1 = force_and_tangent(&sec, s, l);
        (
            discrete_force(&sec, l, s, &t1.force, t1.energy, None, inc),
            discrete_force_by_duals(&sec, l, s, &t1.force, t1.energy, inc),
        )
    }

    /// The round-off of (D6)'s Jacobian: that of its terms, and that of
    /// the gradient of `beta`, whose terms are divided by `|P v|_G^2` and
    /// multiplied by `G P v` (large for a small but not rigid increment).
    fn round_off(s: &ElementState, inc: &[f64; N], d: &DiscreteForce) -> f64 {
        let p = Projector::new(0.3, s, inc);
        let (pv, _) = p.apply(&V12::from_column_slice(inc));
        let norm: f64 = (0..N).map(|i| pv[i] * pv[i] * p.metric(i)).sum();
        let t2 = force_and_tangent(&section(), &end_state(s, inc), 0.3);
        let ratio = if norm <= RIGID_INCREMENT {
            0.0
        } else {
            gdv(&p, &pv).amax() * t2.consistent().amax() * (1.0 + pv.amax()) / norm
        };
        1e-15 * (d.jacobian.amax() + ratio)
    }

    /// The closed-form Jacobian (J1-J6) equals the dual numbers'
    /// evaluation of (D6) to round-off and the force equals it bit for bit,
    /// at random states and increments from large (rotations near a
    /// radian) to small.
    #[test]
    fn closed_form_jacobian_equals_the_dual_numbers_at_random_states() {
        let mut rng = Numbers(0x9e37_79b9_7f4a_7c15);
        for trial in 0..40 {
            let s = rng.state(0.3);
            let size = [1.0, 1e-2, 1e-5, 1e-9][trial % 4];
            let inc: [f64; N] =
                std::array::from_fn(|i| rng.next() * size * if i % 6 < 3 { 0.1 } else { 1.0 });
            let (closed, duals) = both_ways(&s, &inc);
            let tol = round_off(&s, &inc, &duals);
            // Bit for bit: the damped free flight's Newton floor
            // (`tests/spatial_dynamics.rs`) rose fiftyfold with a force
            // that differed from this one by round-off only.
            assert_eq!(closed.force, duals.force, "trial {trial}");
            let err = (closed.jacobian - duals.jacobian).amax();
            assert!(
                err < tol,
                "trial {trial}, size {size:e}: {err:e} against {tol:e}"
            );
        }
    }

    /// Either side of the guard `|P v|_G^2 <= 1e-28`: a rigid increment
    /// (`P v` round-off, the ratio not formed), and deformations so small
    /// that `|P v|_G^2` is just above and just below the guard: the closed
    /// form takes the same branch as the dual numbers and agrees with them
    /// (the force bit for bit).
    #[test]
    fn closed_form_jacobian_keeps_the_rigid_increment_guard() {
        let s = start();
        let (c, w) = ([0.01, -0.02, 0.005], [0.1, 0.2, -0.15]);
        let mid = |r: &[f64; 3]| {
            let (u, rb, ra) = (nalgebra::Vector3::from(w), s.rb, s.ra);
            let centre = nalgebra::Vector3::from_fn(|k, _| 0.5 * (ra[k] + rb[k]));
            let arm = nalgebra::Vector3::from(*r) - centre;
            u.cross(&arm) + nalgebra::Vector3::from(c)
        };
        // Rigid increment about the start chord's centre: the midpoint
        // chord is then rotated, so P v is of the second order in w; scale
        // it down until that is below the guard.
        let rigid = |k: f64| -> [f64; N] {
            let (a, b) = (mid(&s.ra) * k, mid(&s.rb) * k);
            let t = [w[0] * k, w[1] * k, w[2] * k];
            [
                a[0], a[1], a[2], t[0], t[1], t[2], b[0], b[1], b[2], t[0], t[1], t[2],
            ]
        };
        let mut branches = Vec::new();
        for inc in [rigid(1e-9), INC.map(|x| x * 1e-13), INC.map(|x| x * 1e-15)] {
            let p = Projector::new(0.3, &s, &inc);
            let (pv, _) = p.apply(&V12::from_column_slice(&inc));
            let norm: f64 = (0..N).map(|i| pv[i] * pv[i] * p.metric(i)).sum();
            branches.push(norm <= RIGID_INCREMENT);
            let (closed, duals) = both_ways(&s, &inc);
            let tol = round_off(&s, &inc, &duals);
            assert_eq!(closed.force, duals.force, "{norm:e}");
            let err = (closed.jacobian - duals.jacobian).amax();
            assert!(err < tol, "{norm:e}: {err:e} against {tol:e}");
        }
        assert_eq!(branches, [true, false, true]);
    }

    /// The closed-form Jacobian is the derivative of the discrete force at
    /// random states: central differences, O(eps^2).
    #[test]
    fn closed_form_jacobian_matches_central_differences_at_random_states() {
        let (sec, l) = (section(), 0.3);
        let mut rng = Numbers(0x2545_f491_4f6c_dd1d);
        for trial in 0..6 {
            let s = rng.state(l);
            let t1 = force_and_tangent(&sec, &s, l);
            let inc: [f64; N] =
                std::array::from_fn(|i| rng.next() * if i % 6 < 3 { 0.03 } else { 0.3 });
            let at = |x: &[f64; N]| discrete_force(&sec, l, &s, &t1.force, t1.energy, None, x);
            assert_central_differences(at, &inc, &format!("trial {trial}"));
        }
    }

    /// As the increment goes to zero the discrete force tends to the
    /// continuous one at the start, linearly (it is the force at the
    /// midpoint to second order).
    #[test]
    fn discrete_force_tends_to_the_continuous_force() {
        let (sec, s, l) = (section(), start(), 0.3);
        let t1 = force_and_tangent(&sec, &s, l);
        let mut errs = Vec::new();
        for k in [1e-2, 5e-3] {
            let inc = INC.map(|x| x * k);
            errs.push((force_of(&inc).force - t1.force).amax());
        }
        let ratio = errs[0] / errs[1];
        assert!((ratio - 2.0).abs() < 0.05, "{errs:?}");
    }
}
