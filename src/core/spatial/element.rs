//! The two-node spatial Simo-Reissner element with one-point integration:
//! strains, energy, internal force and consistent tangent. The kinematics,
//! the objective interpolation and the definition of the tangent are in the
//! docs of [`super`]; the force and the tangent are derived here in closed
//! form, equation by equation, and the code follows these equations
//! ([`force_and_tangent`], [`force_and_energy`]). The second-order jet of
//! the energy ([`super::jet`]), which computed them before, is kept as
//! their oracle in the tests, with central differences.
//!
//! # Notation
//!
//! Every vector is spatial unless it says otherwise; `[a]x` is the cross
//! matrix (`[a]x b = a x b`). An element has the chord `d = r_b - r_a`, the
//! reference length `l`, the relative rotation `R_a^T R_b = exp(psi)` of
//! angle `phi = |psi| <= pi` and the midpoint rotation `R_m = R_a
//! exp(psi/2)`; `psi` has the same components in the frames of `R_a`,
//! `R_m` and `R_b` (they differ by rotations about it), and `psi` below
//! is the spatial `R_m psi`. The variations are `r -> r + du`, `R ->
//! exp(dtheta) R` at both nodes, `dd = du_b - du_a`, `Dtheta = dtheta_b -
//! dtheta_a`.
//!
//! # The strains and the energy (E1, E2)
//!
//! ```text
//!   Gamma = R_m^T d / l - e1,   K = psi_s / l    (psi_s = R_m^T psi)      (E1)
//!   W = l/2 (Gamma . C Gamma + K . D K),
//!   N = R_m C Gamma,            M = R_m D K                              (E2)
//! ```
//!
//! (`N`, `M` the spatial stress resultants). From the relative quaternion
//! `(w, v) = q_a* q_b` (`w = cos(phi/2) >= 0`, `|v| = sin(phi/2)`): `psi_s
//! = 2 rho v`, `R_m` the rotation of `q_a (1 + w, v) / sqrt(2 (1 + w))`.
//!
//! # Three functions of the angle (E3)
//!
//! ```text
//!   rho = (phi/2) / sin(phi/2),   kappa = (1 - rho) / phi^2,   t = tan(phi/4) / phi,
//!   S = rho I + kappa psi psi^T,  tau = t psi                              (E3)
//! ```
//!
//! all even and smooth in `phi` on `[0, pi]`; `f_d = f'(phi)/phi` is what
//! their variations need (`delta f = f_d psi . delta psi`).
//! [`RotationScalars`] evaluates them with no trigonometry beyond one
//! `atan2`: `rho = atan2(|v|, w)/|v|`, `rho_d = (1 - rho w)/(4 rho |v|^2)`,
//! `kappa_d = -(rho_d + 2 kappa)/phi^2`, `t = 1/(2 rho (1 + w))`, `t_d =
//! (1/2 - 2 rho_d (1 + w)) / (2 rho (1 + w))^2`, by the Taylor series of
//! `rho` for `phi < 2`, towards whose small end `rho_d`, `kappa` and
//! `kappa_d` would cancel.
//!
//! # First variations (E4-E6)
//!
//! The relative rotation varies as `exp(R_a^T Dtheta)` on its left, so
//! `delta psi_s = J_l(psi)^-1 R_a^T Dtheta` with the left Jacobian of
//! SO(3); since `R_a^T = exp(psi/2) R_m^T` and the matrix functions of
//! `[psi]x` commute, `J_l^-1(psi) exp(psi/2)` is the function `(x/2) /
//! sinh(x/2)` of `[psi]x`, which is `S` (the eigenvalues of `[psi]x` are 0
//! and `+-i phi`). The midpoint rotation turns by `omega`, `delta R_m =
//! [omega]x R_m`, with `R_m^T omega = R_m^T dtheta_a + J_r(psi/2) delta
//! psi_s / 2`, and `J_r(psi/2) S / 2` is the function `1 / (1 + e^(x/2)) =
//! (1 - tanh(x/4)) / 2` of `[psi]x`, which is `(I - [tau]x) / 2`. Hence,
//! symmetric in the two nodes,
//!
//! ```text
//!   omega = Omega_a dtheta_a + Omega_b dtheta_b,   Omega_a = (I + [tau]x)/2,
//!                                                  Omega_b = (I - [tau]x)/2  (E4)
//!   delta psi = omega x psi + S Dtheta,
//!   delta Gamma = R_m^T (dd - omega x d) / l,      delta K = R_m^T S Dtheta / l   (E5)
//! ```
//!
//! (`psi . delta psi = psi . Dtheta`: `S psi = psi`). With `f = N x d`,
//! `delta W = l N . R_m delta Gamma + l M . R_m delta K = N . dd + f .
//! omega + S M . Dtheta`, and `f . [tau]x a = (f x tau) . a`:
//!
//! ```text
//!   force on b:  N,     on a: -N,
//!   moment on a: g_a = f/2 + (f x tau)/2 - S M,
//!   moment on b: g_b = f/2 - (f x tau)/2 + S M.                           (E6)
//! ```
//!
//! They balance: the forces sum to zero and `g_a + g_b + r_a x (-N) + r_b
//! x N = f + d x N = 0`. In the planar case (`psi`, `f` along z) `f x tau =
//! 0` and `S M = M`: the planar element's moments `d x N / 2 -+ M`.
//!
//! # The consistent tangent (E7-E10)
//!
//! Newton needs `K_T dx = D g [dx]`, the variation of (E6) along the same
//! update (module docs of [`super`]); varying every factor of (E6) once,
//! with `C_s = R_m C R_m^T / l`, `D_s = R_m D R_m^T / l` (spatial, per
//! length):
//!
//! ```text
//!   delta N     = C_s dd + (C_s [d]x - [N]x) omega,
//!   delta M     = omega x M + D_s S Dtheta,                                (E7)
//!   delta f     = delta N x d + N x dd,
//!   delta tau   = t delta psi + t_d (psi . Dtheta) psi,                    (E8)
//!   delta (S M) = S delta M + kappa ((psi . M) delta psi + (M . delta psi) psi)
//!                 + (rho_d M + kappa_d (psi . M) psi) (psi . Dtheta),        (E9)
//!   delta g_a   = Omega_b delta f + f x delta tau / 2 - delta (S M),
//!   delta g_b   = Omega_a delta f - f x delta tau / 2 + delta (S M).
//! ```
//!
//! Each variation is written as 3x3 blocks on `(dd, dtheta_a, dtheta_b)`
//! (`Omega_a`, `Omega_b` from (E4), `delta psi = Psi_a dtheta_a + Psi_b
//! dtheta_b` with `Psi_a = -[psi]x Omega_a - S`, `Psi_b = -[psi]x Omega_b +
//! S`, and so on: the code names them as here). The Hessian `H` of [`super`]
//! is `K_T` less the skew corrections,
//!
//! ```text
//!   H = K_T + diag(0, [g_a]x / 2, 0, [g_b]x / 2),                           (E10)
//! ```
//!
//! and symmetric, so only its blocks on and above the diagonal are formed
//! (six 3x3 blocks in `(dd, dtheta_a, dtheta_b)`: `C_s`, the chord columns
//! of `delta N`, and the three rotation blocks of `delta g_a`, `delta g_b`),
//! the rotation blocks on the diagonal symmetrized (their skew part is
//! round-off), the rest by transposition and `du_a = -dd`, `du_b = dd`.
//! The whole costs about thirty 3x3 products per element, against the
//! jet's 91 numbers carried through every one of some two hundred
//! operations: measured with callgrind in `benches/spatial_step.rs`, 3,700
//! instructions per element and Newton iteration against the jet's 68,700.

use nalgebra::{Matrix3, SMatrix, SVector, Vector3};

use super::jet::Real;
#[cfg(test)]
use super::jet::{Jet, VARS};
#[cfg(test)]
use super::rotation::exp_at_zero;
use super::rotation::{Quat, Vec3};

/// Section stiffnesses of a uniform spatial rod, in the section axes
/// (1 along the rod, 2 and 3 across it).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SpatialSection {
    /// `EA` [N].
    pub axial: f64,
    /// `GA_y`, shear along the section's y axis [N].
    pub shear_y: f64,
    /// `GA_z`, shear along the section's z axis [N].
    pub shear_z: f64,
    /// `GJ` [N m^2].
    pub torsion: f64,
    /// `EI_y`, bending about the section's y axis (out of the x-y plane)
    /// [N m^2].
    pub bending_y: f64,
    /// `EI_z`, bending about the section's z axis (in the x-y plane)
    /// [N m^2].
    pub bending_z: f64,
}

impl SpatialSection {
    /// `C = diag(EA, GA_y, GA_z)`.
    pub fn force_stiffness(&self) -> [f64; 3] {
        [self.axial, self.shear_y, self.shear_z]
    }

    /// `D = diag(GJ, EI_y, EI_z)`.
    pub fn moment_stiffness(&self) -> [f64; 3] {
        [self.torsion, self.bending_y, self.bending_z]
    }
}

/// The strains at an element's integration point, in its section frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SectionStrains {
    /// `Gamma = R^T r' - e1`: stretch, shear along y, shear along z.
    pub gamma: [f64; 3],
    /// `K = axial(R^T R')`: twist, curvature about y, curvature about z
    /// [1/m].
    pub kappa: [f64; 3],
}

impl SectionStrains {
    /// The section's stress resultants in its own frame: `C Gamma`
    /// (normal force, two shear forces) and `D K` (torque, two bending
    /// moments).
    pub fn resultants(&self, section: &SpatialSection) -> ([f64; 3], [f64; 3]) {
        let (c, d) = (section.force_stiffness(), section.moment_stiffness());
        (
            [0, 1, 2].map(|i| c[i] * self.gamma[i]),
            [0, 1, 2].map(|i| d[i] * self.kappa[i]),
        )
    }
}

/// `Gamma` and `K` of an element of reference length `l` with chord `d =
/// r_b - r_a` and nodal rotations `q_a`, `q_b`: `R_ab = R_a^T R_b`, `psi =
/// log(R_ab)`, `R_m = R_a exp(psi/2)`, `Gamma = R_m^T d / l - e1`, `K = psi
/// / l`.
pub(crate) fn strains_generic<T: Real>(
    d: &Vec3<T>,
    qa: &Quat<T>,
    qb: &Quat<T>,
    l: f64,
) -> (Vec3<T>, Vec3<T>) {
    let relative = (qa.conj() * *qb).with_positive_scalar();
    let midpoint = *qa * relative.half();
    let y = midpoint.rotate_back(d);
    let inv_l = 1.0 / l;
    let gamma = [y[0] * inv_l + (-1.0), y[1] * inv_l, y[2] * inv_l];
    let psi = relative.log();
    let kappa = [psi[0] * inv_l, psi[1] * inv_l, psi[2] * inv_l];
    (gamma, kappa)
}

/// `W = l/2 (Gamma^T C Gamma + K^T D K)`.
pub(crate) fn energy_generic<T: Real>(
    section: &SpatialSection,
    d: &Vec3<T>,
    qa: &Quat<T>,
    qb: &Quat<T>,
    l: f64,
) -> T {
    let (gamma, kappa) = strains_generic(d, qa, qb, l);
    let (c, dd) = (section.force_stiffness(), section.moment_stiffness());
    let mut w = T::constant(0.0);
    for i in 0..3 {
        w = w + gamma[i] * gamma[i] * c[i] + kappa[i] * kappa[i] * dd[i];
    }
    w * (0.5 * l)
}

/// One element's nodal state: positions and rotations of its two nodes.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct ElementState {
    pub ra: [f64; 3],
    pub qa: Quat<f64>,
    pub rb: [f64; 3],
    pub qb: Quat<f64>,
}

impl ElementState {
    pub fn chord(&self) -> [f64; 3] {
        [0, 1, 2].map(|k| self.rb[k] - self.ra[k])
    }

    pub fn strains(&self, l: f64) -> SectionStrains {
        let (gamma, kappa) = strains_generic(&self.chord(), &self.qa, &self.qb, l);
        SectionStrains { gamma, kappa }
    }

    pub fn energy(&self, section: &SpatialSection, l: f64) -> f64 {
        energy_generic(section, &self.chord(), &self.qa, &self.qb, l)
    }
}

/// The element's internal force (12: force and moment on a, then on b,
/// conjugate to `(dr_a, dtheta_a, dr_b, dtheta_b)` with the rotations
/// varied as `R -> exp(dtheta) R`), the Hessian of the energy in those
/// variables (symmetric), and the skew corrections `-[g_a]x / 2`, `-[g_b]x /
/// 2` that make `H` plus them the derivative of the force along `R ->
/// exp(dtheta) R` (the consistent tangent).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct ElementTangent {
    /// The energy `W` (the jet's value).
    pub energy: f64,
    /// The strains `(Gamma, K)` in the section frame (E1).
    pub strains: [f64; 6],
    pub force: SVector<f64, 12>,
    pub hessian: SMatrix<f64, 12, 12>,
    pub skew_a: Matrix3<f64>,
    pub skew_b: Matrix3<f64>,
}

impl ElementTangent {
    /// The consistent tangent `H + diag(0, skew_a, 0, skew_b)`.
    #[cfg(test)]
    pub fn consistent(&self) -> SMatrix<f64, 12, 12> {
        let mut k = self.hessian;
        for i in 0..3 {
            for j in 0..3 {
                k[(3 + i, 3 + j)] += self.skew_a[(i, j)];
                k[(9 + i, 9 + j)] += self.skew_b[(i, j)];
            }
        }
        k
    }
}

/// `-[m]x / 2`.
#[cfg(test)]
fn half_negative_cross(m: &[f64; 3]) -> Matrix3<f64> {
    Matrix3::new(0.0, m[2], -m[1], -m[2], 0.0, m[0], m[1], -m[0], 0.0) * 0.5
}

/// The Taylor coefficients `r_k` of `rho(phi) = (phi/2) / sin(phi/2) =
/// sum_k r_k phi^(2k)`: `r_k = (-1)^(k+1) 2 (2^(2k-1) - 1) B_2k / ((2k)!
/// 4^k)` (`B_2k` the Bernoulli numbers). Their ratio tends to `1/(4 pi^2)`:
/// for `phi^2 < 4` the 24 terms leave a truncation below `1e-21` of every
/// function in [`RotationScalars`].
const RHO_SERIES: [f64; 24] = [
    1.0,
    0.041666666666666664,
    0.0012152777777777778,
    3.2035383597883595e-05,
    8.202608300264551e-07,
    2.0835982071876168e-08,
    5.281609967721337e-10,
    1.3380902920268335e-11,
    3.389576851489321e-13,
    8.585996549822947e-15,
    2.174864550325223e-16,
    5.509000201462976e-18,
    1.3954463022310702e-19,
    3.5347069342869885e-21,
    8.953517360328644e-23,
    2.2679524481132924e-24,
    5.744790666197076e-26,
    1.4551724754454606e-27,
    3.6859949405580336e-29,
    9.33673425702711e-31,
    2.365022415696328e-32,
    5.99067176247941e-34,
    1.5174548844681177e-35,
    3.843758125454079e-37,
];

/// The scalar functions of the relative rotation's angle `phi` (Eq. E3 of the
/// module docs), each even in `phi`, with `f_d = f'(phi) / phi` (so
/// that `delta f = f_d psi . delta psi`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct RotationScalars {
    /// `rho = (phi/2) / sin(phi/2)`.
    pub rho: f64,
    pub rho_d: f64,
    /// `kappa = (1 - rho) / phi^2`.
    pub kappa: f64,
    pub kappa_d: f64,
    /// `t = tan(phi/4) / phi`.
    pub t: f64,
    pub t_d: f64,
}

impl RotationScalars {
    /// From the relative quaternion's scalar `w = cos(phi/2) >= 0` and the
    /// length `s = sin(phi/2)` of its vector: the series of [`RHO_SERIES`]
    /// for `phi < 2`, towards whose small end the closed forms `rho_d = (1 - rho w) / (4
    /// rho s^2)`, `kappa_d = -(rho_d + 2 kappa) / phi^2` cancel; the closed
    /// forms above. `t = 1 / (2 rho (1 + w))` and `t_d = (1/2 - 2 rho_d (1 +
    /// w)) / (2 rho (1 + w))^2` have no cancellation.
    pub fn new(w: f64, s: f64) -> Self {
        let half = s.atan2(w);
        let x = 4.0 * half * half;
        let (rho, rho_d, kappa, kappa_d) = if x < 4.0 {
            Self::series(x)
        } else {
            Self::closed(w, s, half)
        };
        let q = 2.0 * rho * (1.0 + w);
        Self {
            rho,
            rho_d,
            kappa,
            kappa_d,
            t: 1.0 / q,
            t_d: (0.5 - 2.0 * rho_d * (1.0 + w)) / (q * q),
        }
    }

    /// `rho`, `rho_d`, `kappa`, `kappa_d` at `x = phi^2` by [`RHO_SERIES`].
    fn series(x: f64) -> (f64, f64, f64, f64) {
        let (mut rho, mut rho_d, mut kappa, mut kappa_d) = (0.0, 0.0, 0.0, 0.0);
        for k in (0..RHO_SERIES.len()).rev() {
            let (r, kf) = (RHO_SERIES[k], k as f64);
            rho = rho * x + r;
            if k >= 1 {
                rho_d = rho_d * x + 2.0 * kf * r;
                kappa = kappa * x - r;
            }
            if k >= 2 {
                kappa_d = kappa_d * x - 2.0 * (kf - 1.0) * r;
            }
        }
        (rho, rho_d, kappa, kappa_d)
    }

    /// The same in closed form from `w`, `s` and `phi/2 = atan2(s, w)`.
    fn closed(w: f64, s: f64, half: f64) -> (f64, f64, f64, f64) {
        let x = 4.0 * half * half;
        let rho = half / s;
        let kappa = (1.0 - rho) / x;
        let rho_d = (1.0 - rho * w) / (4.0 * rho * s * s);
        (rho, rho_d, kappa, -(rho_d + 2.0 * kappa) / x)
    }
}

/// What the force and the tangent share (Eqs. E1-E5 of the module
/// docs): every
/// vector spatial, the relative rotation's logarithm and square root
/// formed once.
struct Kinematics {
    /// `R_m`, the rotation at the integration point.
    rm: Matrix3<f64>,
    /// The chord `d`.
    d: Vector3<f64>,
    /// `Gamma` and `K` in the section frame.
    gamma: Vector3<f64>,
    kappa: Vector3<f64>,
    /// `N = R_m C Gamma`, `M = R_m D K`.
    force: Vector3<f64>,
    moment: Vector3<f64>,
    /// `psi`, spatial, and its scalar functions.
    psi: Vector3<f64>,
    scalars: RotationScalars,
}

impl Kinematics {
    fn new(section: &SpatialSection, state: &ElementState, l: f64) -> Self {
        let relative = (state.qa.conj() * state.qb).with_positive_scalar();
        let rm = (state.qa * relative.half()).matrix();
        let v = Vector3::from(relative.v);
        let scalars = RotationScalars::new(relative.w, v.norm());
        let psi_section = v * (2.0 * scalars.rho);
        let d = Vector3::from(state.chord());
        let inv_l = 1.0 / l;
        let gamma = rm.tr_mul(&d) * inv_l - Vector3::x();
        let kappa = psi_section * inv_l;
        let (c, dk) = (section.force_stiffness(), section.moment_stiffness());
        let n = Vector3::from_fn(|i, _| c[i] * gamma[i]);
        let m = Vector3::from_fn(|i, _| dk[i] * kappa[i]);
        Self {
            rm,
            d,
            gamma,
            kappa,
            force: rm * n,
            moment: rm * m,
            psi: rm * psi_section,
            scalars,
        }
    }

    /// `W = l/2 (Gamma . C Gamma + K . D K)` (E2).
    fn energy(&self, l: f64) -> f64 {
        let n = self.rm.tr_mul(&self.force);
        let m = self.rm.tr_mul(&self.moment);
        0.5 * l * (self.gamma.dot(&n) + self.kappa.dot(&m))
    }

    /// `(Gamma, K)`.
    fn strains(&self) -> [f64; 6] {
        let (g, k) = (self.gamma, self.kappa);
        [g[0], g[1], g[2], k[0], k[1], k[2]]
    }

    /// `S = rho I + kappa psi psi^T`.
    fn s_matrix(&self) -> Matrix3<f64> {
        let sc = &self.scalars;
        Matrix3::from_diagonal_element(sc.rho) + self.psi * (self.psi.transpose() * sc.kappa)
    }

    /// The force and moments of (E6): `(-N, g_a, N, g_b)` with `f = N x d`,
    /// `g_a = f/2 + f x tau / 2 - S M`, `g_b = f/2 - f x tau / 2 + S M`.
    fn nodal_force(&self, s: &Matrix3<f64>) -> SVector<f64, 12> {
        let f = self.force.cross(&self.d);
        let tau = self.psi * self.scalars.t;
        let ft = f.cross(&tau);
        let sm = s * self.moment;
        let ga = (f + ft) * 0.5 - sm;
        let gb = (f - ft) * 0.5 + sm;
        let mut out = SVector::<f64, 12>::zeros();
        out.fixed_rows_mut::<3>(0).copy_from(&(-self.force));
        out.fixed_rows_mut::<3>(3).copy_from(&ga);
        out.fixed_rows_mut::<3>(6).copy_from(&self.force);
        out.fixed_rows_mut::<3>(9).copy_from(&gb);
        out
    }
}

/// `C_s = R diag(c) R^T`, a section stiffness in spatial axes.
fn spatial_stiffness(r: &Matrix3<f64>, c: [f64; 3]) -> Matrix3<f64> {
    let rc = Matrix3::from_fn(|i, j| r[(i, j)] * c[j]);
    rc * r.transpose()
}

#[cfg(test)]
/// The element's internal force and energy in closed form (Eqs. E1-E6 of the
/// module docs), without the tangent.
pub(crate) fn force_and_energy(
    section: &SpatialSection,
    state: &ElementState,
    l: f64,
) -> (SVector<f64, 12>, f64) {
    let k = Kinematics::new(section, state, l);
    (k.nodal_force(&k.s_matrix()), k.energy(l))
}

/// The element's internal force, energy and strains `(Gamma, K)` in closed
/// form (Eqs. E1-E6), from one evaluation of its kinematics.
pub(crate) fn force_energy_and_strains(
    section: &SpatialSection,
    state: &ElementState,
    l: f64,
) -> (SVector<f64, 12>, f64, [f64; 6]) {
    let k = Kinematics::new(section, state, l);
    (k.nodal_force(&k.s_matrix()), k.energy(l), k.strains())
}

/// The element's internal force and strains `(Gamma, K)` (Eqs. E1-E6), the
/// numbers [`force_and_tangent`] gives for them, bit for bit, without the
/// tangent: the residual alone of a Newton iteration that only checks
/// convergence ([`super::discrete::discrete_force_residual`]).
pub(crate) fn force_and_strains(
    section: &SpatialSection,
    state: &ElementState,
    l: f64,
) -> (SVector<f64, 12>, [f64; 6]) {
    let k = Kinematics::new(section, state, l);
    (k.nodal_force(&k.s_matrix()), k.strains())
}

/// [`force_and_strains`] and the [`StrainOperator`] of the same state (the
/// force of [`force_tangent_and_strains`] without the tangent), from one
/// evaluation of its kinematics.
pub(crate) fn force_and_strain_operator(
    section: &SpatialSection,
    state: &ElementState,
    l: f64,
) -> (SVector<f64, 12>, StrainOperator) {
    let k = Kinematics::new(section, state, l);
    let s = k.s_matrix();
    (k.nodal_force(&s), StrainOperator::new(&k, &s, l))
}

/// The strains `E = (Gamma, K)` of an element state and their derivative
/// along the nodal variations `(du_a, dtheta_a, du_b, dtheta_b)` (Eq. E5):
///
/// ```text
///   dGamma = R_m^T (du_b - du_a + [d]x (Omega_a dtheta_a + Omega_b dtheta_b)) / l,
///   dK     = R_m^T S (dtheta_b - dtheta_a) / l,
/// ```
///
/// the strain operator `B` of Kelvin-Voigt damping ([`super::discrete`],
/// Eq. D8), kept as its 3x3 blocks.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct StrainOperator {
    /// `(Gamma, K)`, in the section frame.
    pub strains: [f64; 6],
    /// `R_m^T / l`: `dGamma / du_b` (and `-dGamma / du_a`).
    pub chord: Matrix3<f64>,
    /// `R_m^T [d]x Omega_a / l` and `R_m^T [d]x Omega_b / l`: `dGamma /
    /// dtheta_a`, `dGamma / dtheta_b`.
    pub shear_a: Matrix3<f64>,
    pub shear_b: Matrix3<f64>,
    /// `R_m^T S / l`: `dK / dtheta_b` (and `-dK / dtheta_a`).
    pub bend: Matrix3<f64>,
}

impl StrainOperator {
    fn new(k: &Kinematics, s: &Matrix3<f64>, l: f64) -> Self {
        let inv_l = 1.0 / l;
        let chord = k.rm.transpose() * inv_l;
        let tau_x = (k.psi * k.scalars.t).cross_matrix();
        let d_x = chord * k.d.cross_matrix();
        Self {
            strains: k.strains(),
            chord,
            shear_a: (d_x + d_x * tau_x) * 0.5,
            shear_b: (d_x - d_x * tau_x) * 0.5,
            bend: chord * s,
        }
    }

    /// `B A`: the operator as a 6x12 matrix on `(du_a, tau_a, du_b, tau_b)`
    /// when the rotations vary as `dtheta = A_a dtau_a`, `A_b dtau_b` (the
    /// Cayley differentials of a step's end state; the identity at its
    /// start).
    pub fn matrix(&self, a_a: &Matrix3<f64>, a_b: &Matrix3<f64>) -> SMatrix<f64, 6, 12> {
        let mut b = SMatrix::<f64, 6, 12>::zeros();
        let (bend_a, bend_b) = (-(self.bend * a_a), self.bend * a_b);
        b.fixed_view_mut::<3, 3>(0, 0).copy_from(&-self.chord);
        b.fixed_view_mut::<3, 3>(0, 3)
            .copy_from(&(self.shear_a * a_a));
        b.fixed_view_mut::<3, 3>(0, 6).copy_from(&self.chord);
        b.fixed_view_mut::<3, 3>(0, 9)
            .copy_from(&(self.shear_b * a_b));
        b.fixed_view_mut::<3, 3>(3, 3).copy_from(&bend_a);
        b.fixed_view_mut::<3, 3>(3, 9).copy_from(&bend_b);
        b
    }
}

/// The strain operator of an element state (Eq. E5), without its force.
pub(crate) fn strain_operator(
    section: &SpatialSection,
    state: &ElementState,
    l: f64,
) -> StrainOperator {
    let k = Kinematics::new(section, state, l);
    StrainOperator::new(&k, &k.s_matrix(), l)
}

/// Internal force, Hessian and consistent tangent of one element in closed
/// form (Eqs. E1-E10 of the module docs).
pub(crate) fn force_and_tangent(
    section: &SpatialSection,
    state: &ElementState,
    l: f64,
) -> ElementTangent {
    let k = Kinematics::new(section, state, l);
    tangent_of(section, &k, &k.s_matrix(), l)
}

/// [`force_and_tangent`] and the [`StrainOperator`] of the same state, from
/// one evaluation of its kinematics.
pub(crate) fn force_tangent_and_strains(
    section: &SpatialSection,
    state: &ElementState,
    l: f64,
) -> (ElementTangent, StrainOperator) {
    let k = Kinematics::new(section, state, l);
    let s = k.s_matrix();
    (
        tangent_of(section, &k, &s, l),
        StrainOperator::new(&k, &s, l),
    )
}

/// Eqs. E6-E10 from the kinematics `k` and `S` of the state.
fn tangent_of(
    section: &SpatialSection,
    k: &Kinematics,
    s: &Matrix3<f64>,
    l: f64,
) -> ElementTangent {
    let s = *s;
    let force = k.nodal_force(&s);
    let sc = &k.scalars;
    let inv_l = 1.0 / l;
    let cross = |v: &Vector3<f64>| v.cross_matrix();
    let (psi, n, m) = (&k.psi, &k.force, &k.moment);
    let tau = psi * sc.t;
    let f = n.cross(&k.d);
    // (E4) omega = Omega_a dtheta_a + Omega_b dtheta_b, Omega_a = (I +
    // [tau]x)/2, Omega_b = (I - [tau]x)/2, never formed: the products with
    // them come from one product with `[tau]x`, `X Omega_a = (X + X
    // [tau]x)/2`, `X Omega_b = (X - X [tau]x)/2` (and on the left alike).
    let tau_x = cross(&tau);
    // (E5) delta psi = Psi_a dtheta_a + Psi_b dtheta_b.
    let by_omegas = |x: &Matrix3<f64>| {
        let xt = x * tau_x;
        ((x + xt) * 0.5, (x - xt) * 0.5)
    };
    let psi_x = cross(psi);
    let (psi_xa, psi_xb) = by_omegas(&psi_x);
    let psi_a = -psi_xa - s;
    let psi_b = -psi_xb + s;
    // (E7) delta N = N_d dd + N_a dtheta_a + N_b dtheta_b.
    let n_d = spatial_stiffness(&k.rm, section.force_stiffness()) * inv_l;
    let a = n_d * cross(&k.d) - cross(n);
    let (n_a, n_b) = by_omegas(&a);
    // delta M = M_a dtheta_a + M_b dtheta_b.
    let ds = spatial_stiffness(&k.rm, section.moment_stiffness()) * s * inv_l;
    let (m_xa, m_xb) = by_omegas(&cross(m));
    let (m_a, m_b) = (-m_xa - ds, -m_xb + ds);
    // (E8) delta f = f_d dd + f_a dtheta_a + f_b dtheta_b (f_d, which
    // makes the rotation rows' chord columns, is not formed: the Hessian's
    // symmetry gives those blocks).
    let d_x = cross(&k.d);
    let (f_a, f_b) = (-d_x * n_a, -d_x * n_b);
    // delta tau = T_a dtheta_a + T_b dtheta_b.
    let pp = psi * (psi.transpose() * sc.t_d);
    let (t_a, t_b) = (psi_a * sc.t - pp, psi_b * sc.t + pp);
    // (E9) delta (S M) = Q_a dtheta_a + Q_b dtheta_b.
    let psi_m = psi.dot(m);
    let sm_phi = (m * sc.rho_d + psi * (sc.kappa_d * psi_m)) * psi.transpose();
    let k_psi = Matrix3::from_diagonal_element(sc.kappa * psi_m) + psi * (m.transpose() * sc.kappa);
    let q_a = k_psi * psi_a + s * m_a - sm_phi;
    let q_b = k_psi * psi_b + s * m_b + sm_phi;
    // The consistent tangent's rotation rows; the Hessian is it less the
    // skew corrections (E10), and symmetric: its lower blocks are the
    // transposes of the upper ones.
    let half_f = cross(&f) * 0.5;
    let ga = force.fixed_rows::<3>(3).into_owned();
    let gb = force.fixed_rows::<3>(9).into_owned();
    let tf_b = tau_x * f_b;
    let h_aa = (f_a - tau_x * f_a) * 0.5 + half_f * t_a - q_a + cross(&ga) * 0.5;
    let h_ab = (f_b - tf_b) * 0.5 + half_f * t_b - q_b;
    let h_bb = (f_b + tf_b) * 0.5 - half_f * t_b + q_b + cross(&gb) * 0.5;
    let h_dd = sym(&n_d);
    let (h_da, h_db) = (n_a, n_b);
    let blocks = [
        [h_dd, -h_da, -h_dd, -h_db],
        [-h_da.transpose(), sym(&h_aa), h_da.transpose(), h_ab],
        [-h_dd, h_da, h_dd, h_db],
        [
            -h_db.transpose(),
            h_ab.transpose(),
            h_db.transpose(),
            sym(&h_bb),
        ],
    ];
    let mut hessian = SMatrix::<f64, 12, 12>::zeros();
    for (i, row) in blocks.iter().enumerate() {
        for (j, b) in row.iter().enumerate() {
            hessian.fixed_view_mut::<3, 3>(3 * i, 3 * j).copy_from(b);
        }
    }
    ElementTangent {
        energy: k.energy(l),
        strains: k.strains(),
        force,
        hessian,
        skew_a: cross(&ga) * -0.5,
        skew_b: cross(&gb) * -0.5,
    }
}

/// The symmetric part of a square block.
fn sym(m: &Matrix3<f64>) -> Matrix3<f64> {
    (m + m.transpose()) * 0.5
}

/// Internal force, Hessian and consistent tangent of one element, by
/// evaluating its energy in `Jet` seeded with the nine increments
/// `(dd, dtheta_a, dtheta_b)`, `dd = dr_b - dr_a`: the oracle of the closed
/// form [`force_and_tangent`] in the tests.
#[cfg(test)]
pub(crate) fn force_and_tangent_by_jet(
    section: &SpatialSection,
    state: &ElementState,
    l: f64,
) -> ElementTangent {
    let chord = state.chord();
    let var = |i: usize| Jet::variable(i, 0.0);
    let d: Vec3<Jet> = [0, 1, 2].map(|k| var(k) + chord[k]);
    let lift = |q: &Quat<f64>| Quat {
        w: Jet::constant(q.w),
        v: q.v.map(Jet::constant),
    };
    let qa = exp_at_zero(&[var(3), var(4), var(5)]) * lift(&state.qa);
    let qb = exp_at_zero(&[var(6), var(7), var(8)]) * lift(&state.qb);
    let w = energy_generic(section, &d, &qa, &qb, l);
    // The 12 nodal variables in terms of the 9: dd = u_b - u_a.
    let mut p = SMatrix::<f64, VARS, 12>::zeros();
    for k in 0..3 {
        p[(k, k)] = -1.0;
        p[(k, 6 + k)] = 1.0;
        p[(3 + k, 3 + k)] = 1.0;
        p[(6 + k, 9 + k)] = 1.0;
    }
    let g = SVector::<f64, VARS>::from_column_slice(&w.g);
    let h = SMatrix::<f64, VARS, VARS>::from_fn(|i, j| w.hessian(i, j));
    let force = p.transpose() * g;
    let hessian = p.transpose() * h * p;
    let strains = state.strains(l);
    ElementTangent {
        energy: w.v,
        strains: [0, 1, 2, 3, 4, 5].map(|i| {
            if i < 3 {
                strains.gamma[i]
            } else {
                strains.kappa[i - 3]
            }
        }),
        force,
        hessian,
        skew_a: half_negative_cross(&[w.g[3], w.g[4], w.g[5]]),
        skew_b: half_negative_cross(&[w.g[6], w.g[7], w.g[8]]),
    }
}

#[cfg(test)]
pub(super) mod tests {
    use super::*;

    /// A section with six different stiffnesses (also the fixture of the
    /// discrete force's tests, [`super::super::discrete`]).
    pub(crate) fn section() -> SpatialSection {
        SpatialSection {
            axial: 50.0,
            shear_y: 20.0,
            shear_z: 30.0,
            torsion: 0.7,
            bending_y: 1.3,
            bending_z: 0.9,
        }
    }

    /// A generally deformed element: stretched, sheared, twisted and bent.
    pub(crate) fn deformed() -> ElementState {
        ElementState {
            ra: [0.1, -0.2, 0.05],
            qa: Quat::exp(&[0.3, -0.5, 0.8]),
            rb: [0.35, 0.02, -0.11],
            qb: Quat::exp(&[-0.2, 0.4, 1.6]),
        }
    }

    /// The element turned rigidly by `q` about the origin.
    fn rigidly_rotated(s: &ElementState, q: &Quat<f64>) -> ElementState {
        ElementState {
            ra: q.rotate(&s.ra),
            qa: *q * s.qa,
            rb: q.rotate(&s.rb),
            qb: *q * s.qb,
        }
    }

    /// `R -> exp(eps dtheta) R`, `r -> r + eps dr` along the 12-vector `dir`.
    fn perturbed(s: &ElementState, dir: &SVector<f64, 12>, eps: f64) -> ElementState {
        let at = |k: usize| [dir[k] * eps, dir[k + 1] * eps, dir[k + 2] * eps];
        let add = |r: &[f64; 3], k: usize| [0, 1, 2].map(|i| r[i] + dir[k + i] * eps);
        ElementState {
            ra: add(&s.ra, 0),
            qa: Quat::exp(&at(3)) * s.qa,
            rb: add(&s.rb, 6),
            qb: Quat::exp(&at(9)) * s.qb,
        }
    }

    fn directions() -> Vec<SVector<f64, 12>> {
        let mut dirs: Vec<_> = (0..12)
            .map(|i| SVector::<f64, 12>::from_fn(|k, _| if k == i { 1.0 } else { 0.0 }))
            .collect();
        dirs.push(SVector::<f64, 12>::from_fn(|k, _| {
            ((k * 7 + 3) % 5) as f64 - 2.0
        }));
        dirs
    }

    /// Objectivity (Crisfield & Jelenic 1999): a rigid rotation `Q` of any
    /// size applied to the whole deformed element (positions and both
    /// rotations) leaves both strain vectors unchanged; with the
    /// interpolation of the relative rotation this holds exactly, so the
    /// tolerance is round-off: a few ulps of the strains' scale (here 1).
    #[test]
    fn strains_are_unchanged_by_a_superposed_rigid_rotation_of_any_size() {
        let l = 0.3;
        let s = deformed();
        let reference = s.strains(l);
        for psi in [
            [0.0, 0.0, 1e-3],
            [0.4, -1.0, 2.0],
            [0.0, 3.0, 0.0],
            [2.5, 2.5, -2.5],
            [0.0, 0.0, 6.0],
            [-7.0, 4.0, 11.0],
        ] {
            let rotated = rigidly_rotated(&s, &Quat::exp(&psi));
            let strains = rotated.strains(l);
            for k in 0..3 {
                assert!(
                    (strains.gamma[k] - reference.gamma[k]).abs() < 1e-14,
                    "{psi:?}: Gamma {:?} vs {:?}",
                    strains.gamma,
                    reference.gamma
                );
                assert!(
                    (strains.kappa[k] - reference.kappa[k]).abs() < 1e-14,
                    "{psi:?}: K {:?} vs {:?}",
                    strains.kappa,
                    reference.kappa
                );
            }
        }
    }

    /// A rigid placement of the straight reference element has zero strain.
    #[test]
    fn a_rigidly_moved_straight_element_is_unstrained() {
        let l = 0.25;
        let q = Quat::exp(&[1.0, -2.0, 2.5]);
        let s = ElementState {
            ra: [1.0, 2.0, 3.0],
            qa: q,
            rb: [0, 1, 2].map(|k| [1.0, 2.0, 3.0][k] + q.rotate(&[l, 0.0, 0.0])[k]),
            qb: q,
        };
        let e = s.strains(l);
        for k in 0..3 {
            assert!(
                e.gamma[k].abs() < 1e-15 && e.kappa[k].abs() < 1e-15,
                "{e:?}"
            );
        }
    }

    /// The force is the derivative of the energy: central differences of
    /// `W` along each nodal variable (rotations varied as `exp(eps e) R`),
    /// error O(eps^2) ~ 1e-9 relative with eps = 1e-5.
    #[test]
    fn force_matches_central_differences_of_the_energy() {
        let (l, sec, s) = (0.3, section(), deformed());
        let t = force_and_tangent(&sec, &s, l);
        let eps = 1e-5;
        let scale = t.force.amax();
        for dir in directions() {
            let fd = (perturbed(&s, &dir, eps).energy(&sec, l)
                - perturbed(&s, &dir, -eps).energy(&sec, l))
                / (2.0 * eps);
            let exact = t.force.dot(&dir);
            assert!(
                (fd - exact).abs() < 1e-8 * scale,
                "{dir:?}: {fd} vs {exact}"
            );
        }
    }

    /// The consistent tangent is the derivative of the force along `R ->
    /// exp(eps dtheta) R`: central differences of the force, O(eps^2).
    /// Without the skew corrections the rotation columns miss it by `|g|/2`
    /// (checked too, so that the test would catch their loss).
    #[test]
    fn tangent_matches_central_differences_of_the_force() {
        let (l, sec, s) = (0.3, section(), deformed());
        tangent_matches_force_differences(&sec, &s, l, true);
    }

    /// The same at the straight reference element, where the logarithm
    /// takes its series branch (the force is zero, so is the correction).
    #[test]
    fn tangent_matches_central_differences_of_the_force_at_the_straight_element() {
        let l = 0.3;
        let s = ElementState {
            ra: [0.0; 3],
            qa: Quat::identity(),
            rb: [l, 0.0, 0.0],
            qb: Quat::identity(),
        };
        tangent_matches_force_differences(&section(), &s, l, false);
    }

    fn tangent_matches_force_differences(
        sec: &SpatialSection,
        s: &ElementState,
        l: f64,
        loaded: bool,
    ) {
        let (sec, s) = (*sec, *s);
        let t = force_and_tangent(&sec, &s, l);
        let k = t.consistent();
        let eps = 1e-5;
        let scale = k.amax();
        let mut hessian_misses = 0.0f64;
        for dir in directions() {
            let fd = (force_and_tangent(&sec, &perturbed(&s, &dir, eps), l).force
                - force_and_tangent(&sec, &perturbed(&s, &dir, -eps), l).force)
                / (2.0 * eps);
            let err = (fd - k * dir).amax();
            assert!(err < 1e-7 * scale, "{dir:?}: {err:e}");
            hessian_misses = hessian_misses.max((fd - t.hessian * dir).amax());
        }
        if loaded {
            assert!(hessian_misses > 1e-3 * scale, "{hessian_misses}");
        }
        // The Hessian itself is symmetric; its skew part is exactly zero.
        assert_eq!(t.hessian, t.hessian.transpose());
    }

    /// A small deterministic generator of uniform numbers in `[-1/2, 1/2)`.
    fn uniform(seed: &mut u64) -> f64 {
        *seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((*seed >> 11) as f64 / (1u64 << 53) as f64) - 0.5
    }

    /// A random element whose relative rotation turns by `angle` about a
    /// random axis, nodes placed and turned at random, chord stretched and
    /// sheared by up to 20 %.
    fn random_state(seed: &mut u64, angle: f64, l: f64) -> ElementState {
        let mut vec3 = |scale: f64| [0, 1, 2].map(|_| scale * uniform(seed));
        let axis = vec3(1.0);
        let norm = super::super::rotation::dot(&axis, &axis).sqrt();
        let qa = Quat::exp(&vec3(8.0));
        let relative = Quat::exp(&axis.map(|x| x * angle / norm));
        let qb = qa * relative;
        let ra = vec3(2.0);
        let local = vec3(0.4 * l);
        let chord = qa.rotate(&[l + local[0], local[1], local[2]]);
        ElementState {
            ra,
            qa,
            rb: [0, 1, 2].map(|k| ra[k] + chord[k]),
            qb,
        }
    }

    /// The relative rotation angles the jet oracle sweeps: the straight
    /// element, tiny angles, both sides of the series' switch at `phi = 2`,
    /// large angles up to 3.1 rad.
    const ANGLES: [f64; 10] = [
        0.0,
        1e-9,
        1e-4,
        0.3,
        1.0,
        2.0 - 1e-9,
        2.0 + 1e-9,
        2.5,
        3.0,
        3.1,
    ];

    /// Angles near pi, where the jet loses digits (below).
    const NEAR_PI: [f64; 3] = [
        std::f64::consts::PI - 1e-3,
        std::f64::consts::PI - 1e-4,
        std::f64::consts::PI - 1e-7,
    ];

    /// The closed-form force, energy, Hessian and skew corrections against
    /// the second-order jet of the energy (an independent evaluation: it
    /// differentiates the energy's own formula, quaternion by quaternion),
    /// at random states over the whole range of relative rotations. The
    /// jet is exact to round-off up to 3.1 rad, so the tolerance is
    /// round-off: `1e-12` of each quantity's scale (measured: below 3e-15,
    /// and 2e-13 for the Hessian at 3.1 rad, where the jet's `u = |v|^2 /
    /// w^2 ~ 1700` and its second derivatives of `1/w^2` amplify round-off;
    /// near pi that grows as `1/w^2`, so there the next test takes finite
    /// differences as the oracle).
    #[test]
    fn closed_form_force_and_tangent_agree_with_the_jet_at_random_states() {
        let (sec, l) = (section(), 0.3);
        let mut seed = 2026u64;
        let mut worst = [0.0f64; 4];
        for angle in ANGLES {
            for _ in 0..8 {
                let s = random_state(&mut seed, angle, l);
                let fast = force_and_tangent(&sec, &s, l);
                let jet = force_and_tangent_by_jet(&sec, &s, l);
                let errors = [
                    (fast.energy - jet.energy).abs() / jet.energy.abs().max(1e-300),
                    (fast.force - jet.force).amax() / jet.force.amax(),
                    (fast.hessian - jet.hessian).amax() / jet.hessian.amax(),
                    (fast.skew_a - jet.skew_a)
                        .amax()
                        .max((fast.skew_b - jet.skew_b).amax())
                        / jet.force.amax(),
                ];
                for (w, e) in worst.iter_mut().zip(errors) {
                    *w = w.max(e);
                }
                assert!(
                    errors.iter().all(|e| *e < 1e-12),
                    "angle {angle}: energy, force, Hessian, skew errors {errors:?}"
                );
                let (f, w) = force_and_energy(&sec, &s, l);
                assert_eq!((f, w), (fast.force, fast.energy));
            }
        }
        println!("worst relative errors (energy, force, Hessian, skew): {worst:?}");
    }

    /// Near pi the oracle is Richardson-extrapolated central differences
    /// (steps `h` and `h/2`, error `O(h^4)` plus `eps/h` of round-off, about
    /// `1e-11` relative with `h = 2e-5`, small enough for the relative
    /// rotation to stay below pi): of the energy for the force, of the
    /// closed-form force for the consistent tangent, along the rotation
    /// update `R -> exp(eps dtheta) R`. The jet's Hessian is `7e-9` off
    /// already at `pi - 1e-4` (its round-off grows as `1/w^2`); the closed
    /// form holds to the differences' accuracy, `1e-9` of its scale.
    #[test]
    fn closed_form_force_and_tangent_near_pi_match_richardson_differences() {
        let (sec, l) = (section(), 0.3);
        let mut seed = 99u64;
        let h = 2e-5;
        let richardson = |f: &dyn Fn(f64) -> SVector<f64, 12>| {
            let d = |e: f64| (f(e) - f(-e)) / (2.0 * e);
            (d(h / 2.0) * 4.0 - d(h)) / 3.0
        };
        for angle in &NEAR_PI[..2] {
            for _ in 0..4 {
                let s = random_state(&mut seed, *angle, l);
                let t = force_and_tangent(&sec, &s, l);
                let k = t.consistent();
                for dir in directions() {
                    let fd_force = richardson(&|e| {
                        SVector::<f64, 12>::repeat(perturbed(&s, &dir, e).energy(&sec, l))
                    })[0];
                    let err = (fd_force - t.force.dot(&dir)).abs();
                    assert!(err < 1e-9 * t.force.amax(), "{angle}: force {err:e}");
                    let fd =
                        richardson(&|e| force_and_tangent(&sec, &perturbed(&s, &dir, e), l).force);
                    let err = (fd - k * dir).amax();
                    assert!(err < 1e-9 * k.amax(), "{angle}: tangent {err:e}");
                }
            }
        }
    }

    /// Objectivity of the closed form: a superposed rigid rotation `Q` of
    /// any size leaves `Gamma` and `K` unchanged and turns the force and
    /// the Hessian with it (`g -> Q g` per 3-block, `H -> Q H Q^T`), to
    /// round-off, also near pi.
    #[test]
    fn closed_form_strains_are_objective_and_force_and_hessian_turn_with_a_rigid_rotation() {
        let (sec, l) = (section(), 0.3);
        let mut seed = 7u64;
        for angle in ANGLES.into_iter().chain(NEAR_PI) {
            let s = random_state(&mut seed, angle, l);
            let base = Kinematics::new(&sec, &s, l);
            let t = force_and_tangent(&sec, &s, l);
            for psi in [
                [0.0, 0.0, 1e-3],
                [0.4, -1.0, 2.0],
                [2.5, 2.5, -2.5],
                [-7.0, 4.0, 11.0],
            ] {
                let q = Quat::exp(&psi);
                let rotated = rigidly_rotated(&s, &q);
                let k = Kinematics::new(&sec, &rotated, l);
                assert!((k.gamma - base.gamma).amax() < 1e-14, "{angle} {psi:?}");
                assert!((k.kappa - base.kappa).amax() < 1e-13, "{angle} {psi:?}");
                let qm = q.matrix();
                let mut big = SMatrix::<f64, 12, 12>::zeros();
                for b in 0..4 {
                    big.fixed_view_mut::<3, 3>(3 * b, 3 * b).copy_from(&qm);
                }
                let tr = force_and_tangent(&sec, &rotated, l);
                let scale = t.force.amax();
                assert!((tr.force - big * t.force).amax() < 1e-13 * scale, "{angle}");
                let h = big * t.hessian * big.transpose();
                assert!(
                    (tr.hessian - h).amax() < 1e-12 * t.hessian.amax(),
                    "{angle} {psi:?}"
                );
            }
        }
    }

    /// The scalar functions against their trigonometric closed forms and
    /// central differences of them (O(h^2), h = 1e-5), on both sides of the
    /// series' switch at `phi = 2`.
    #[test]
    fn rotation_scalars_match_their_trigonometric_forms_and_derivatives() {
        let rho = |phi: f64| (0.5 * phi) / (0.5 * phi).sin();
        let kappa = |phi: f64| (1.0 - rho(phi)) / (phi * phi);
        let t = |phi: f64| (0.25 * phi).tan() / phi;
        let at = |phi: f64| RotationScalars::new((0.5 * phi).cos(), (0.5 * phi).sin());
        for phi in [0.05, 0.4, 1.0, 1.999, 2.001, 2.4, 3.0, 3.1] {
            let sc = at(phi);
            let h = 1e-5;
            let d = |f: &dyn Fn(f64) -> f64| (f(phi + h) - f(phi - h)) / (2.0 * h * phi);
            let close = |a: f64, b: f64, tol: f64| (a - b).abs() <= tol * b.abs().max(1e-3);
            assert!(close(sc.rho, rho(phi), 1e-15), "{phi}: rho");
            assert!(close(sc.t, t(phi), 1e-15), "{phi}: t");
            // The trigonometric kappa cancels: eps / phi^2 relative, and its
            // differences eps / (phi^3 h) (so not at phi = 0.05).
            assert!(
                close(sc.kappa, kappa(phi), 1e-14 / (phi * phi)),
                "{phi}: kappa"
            );
            assert!(close(sc.rho_d, d(&rho), 1e-8), "{phi}: rho_d");
            assert!(close(sc.t_d, d(&t), 1e-8), "{phi}: t_d");
            if phi > 0.3 {
                assert!(close(sc.kappa_d, d(&kappa), 1e-6), "{phi}: kappa_d");
            }
        }
        // The series and the closed forms meet at the switch, `phi = 2`
        // (the closed forms' cancellation is a few eps there).
        let series = RotationScalars::series(4.0);
        let closed = RotationScalars::closed(1f64.cos(), 1f64.sin(), 1.0);
        for (a, b) in [
            (series.0, closed.0),
            (series.1, closed.1),
            (series.2, closed.2),
            (series.3, closed.3),
        ] {
            assert!((a - b).abs() < 1e-14 * b.abs(), "{series:?} {closed:?}");
        }
    }

    /// The internal forces of an element balance: they sum to zero and
    /// their moment about the origin vanishes (translation and rotation
    /// invariance of `W`).
    #[test]
    fn internal_forces_are_self_equilibrated() {
        let (l, sec, s) = (0.3, section(), deformed());
        let f = force_and_tangent(&sec, &s, l).force;
        let fa = [f[0], f[1], f[2]];
        let fb = [f[6], f[7], f[8]];
        let ma = super::super::rotation::cross(&s.ra, &fa);
        let mb = super::super::rotation::cross(&s.rb, &fb);
        for k in 0..3 {
            assert!((fa[k] + fb[k]).abs() < 1e-13 * f.amax());
            assert!((ma[k] + mb[k] + f[3 + k] + f[9 + k]).abs() < 1e-13 * f.amax());
        }
    }
}
