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
//! # Kelvin-Voigt damping in closed form (Eqs. K1-K3)
//!
//! (D8) of [`super::dynamics`]: `g_d = w (Bbar^T y)`, `w = l eta/h`, `y =
//! diag(C, D) dE_m` (`dE_m` the material strain change, `dE` at a fixed
//! length), `Bbar = B_m P + (dE - B_m P v) (G P v)^T / n`.
//!
//! **The strain operators (K1).** `B` of a state is the derivative of its
//! strains along the nodal variations, (E5) of [`super::element`]
//! ([`StrainOperator`]): `dGamma = R_m^T (dd + [d]x omega) / l` with
//! `omega = Omega_a dtheta_a + Omega_b dtheta_b`, `dK = R_m^T S (dtheta_b -
//! dtheta_a) / l`. At the start of the step (`v = 0`) the rotations vary
//! by `dtheta = dtau`, so `B_1` is `B(s_1)`; at the end by `dtheta = A(tau)
//! dtau` (J1), so `B_2 = B(s_2) map`. Both are formed from the 3x3 blocks
//! the element's force already computes, the end one beside the end
//! tangent from one evaluation of the kinematics. Then
//!
//! ```text
//!   g_d = w (P^T B_m^T y + (c / n) G P v),    c = (dE - B_m P v) . y.        (K1)
//! ```
//!
//! **(D8) is (D6) again (K2).** Since `c = w^-1 (w dE . y - (w B_m^T y) .
//! P v)`, the damping force is (D6) with `g0 -> w B_m^T y` and `W_2 - W_1 ->
//! w dE . y`, and (D6) is linear in its pair `(g0, W_2 - W_1)` at a fixed
//! `P`: the damped force is (D6) of the sums. Its Jacobian is therefore
//! (J4)-(J6) with the summed terms:
//!
//! ```text
//!   g0     -> g0 + w B_m^T y,              dg0/dv -> dg0/dv + w B_m^T Y,
//!   dW     -> dW + w dE . y,                dW/dv  -> dW/dv + w B_2^T (y + s_2 diag(C, D) dE),   (K2)
//! ```
//!
//! with `Y = dy/dv = s_2 diag(C, D) B_2` (`s_2 = l / l_2` on a moving
//! grid, [`KelvinVoigt::length_ratios`]). As in the dual evaluation,
//! `dB_m/dv` (the second derivative of the strains) is left out: the
//! Jacobian differs from the exact one by a term proportional to `y`,
//! first order in the increment (a test measures this).
//!
//! **The force (K3)** is evaluated as (K1), term by term in the dual
//! evaluation's order, and added to (D6)'s: only the Jacobian takes the
//! sums of (K2), so one projection of twelve columns serves both.
//!
//! # Cost (measured)
//!
//! Callgrind instruction counts of `benches/spatial_step.rs`
//! (`held_step/spatial/24`: the paper's example 1 beam held at full
//! length, 24 elements, 3 Newton iterations per step, undamped), per
//! element and Newton iteration, the inclusive count of `SpatialRod::step`
//! over its element evaluations:
//!
//! ```text
//!                                     before     now
//!   discrete_force                    10,923    9,835
//!     element force and tangent        3,647    3,625   (super::element)
//!     Jacobian (J4)-(J6)               6,146    3,754   (P^T of 12 columns: 1,508 -> ~700)
//!     copies of 12x12 matrices           692      544
//!   block solve (super::linalg)        3,437    2,935   (LU solves, not the inverse)
//!   assembly, prepare and audit        3,700    3,700   (super::dynamics)
//!   total                             18,059   16,470   planar core 1,952: 9.25x -> 8.44x
//! ```
//!
//! Re-measured after (D6') of [`super::dynamics`] (the chord of the end
//! state from the increments, `W_2 - W_1` from the strain increments) and
//! the fixed-length rod's assembly straight into the block storage:
//! 16,376 instructions per element and Newton iteration (discrete force
//! 9,910: the element's force and tangent 3,654, the Jacobian (J4)-(J6)
//! 3,732, the translation-invariant end state 182; block solve 3,074;
//! 24 elements, 3 iterations per step), 8.39x the planar core's 1,952
//! (unchanged: 8.4x); damped 22,446, 11.5x. (D6') costs about what the
//! copies saved. A hand-written 6x6 LU with partial pivoting in place of
//! nalgebra's took the solve from 2,935-3,074 to 3,349 and was dropped.
//!
//! Issue 21 asks at most 3x (5,856): the block solve and the assembly
//! alone are above it, so the bound needs work outside this module too:
//! the assembly adding the element's blocks in place of copying 12x12
//! matrices (and its mass blocks formed once per step), an unrolled 6x6
//! factorization, and here the reduced form that translation invariance
//! allows (the rows of `f_a` are minus those of `f_b` and, after the
//! projection, the columns of `dx_a` minus those of `dx_b`: 9x9 in place of
//! 12x12).
//!
//! With Kelvin-Voigt damping (`held_step/spatial_damped/24`, `damping_time`
//! = h) the step cost 53,600 instructions per element and Newton
//! iteration with (D8) in dual numbers (its discrete force 43,400), and
//! costs 22,400 with (K1)-(K3) (the discrete force 14,800): 27.5x the
//! planar core before, 11.5x now.
//!
//! Criterion (`--warm-up-time 1 --measurement-time 3`, two shared cores:
//! noisy, the ratio from one run), per element and Newton iteration:
//! spatial 2.25 us against planar 0.19 us at 24 elements (11.9x; before
//! 2.65 us, 11.3x against that run's planar), 2.60 us against 0.22 us at
//! 384 (11.9x; before 3.22 us, 13.2x): the wall-time ratio is above the
//! instruction ratio (the 12x12 and 6x6 blocks' memory traffic).
//! One deploying step of the STEM boom at 1,000 elements and h = 1 ms
//! (`deploy_step/spatial/1000`, 2.8 Newton iterations, 3.8 assemblies with
//! the converged check) takes 11.6 ms (before 11.7 ms; planar 0.60 ms):
//! 11.6 times too slow for real time. By callgrind it is 61 million
//! instructions, 16,000 per element and assembly; real time at 1,000
//! elements needs about 1,300 per element and assembly on one core at
//! this rate, planar territory: the reduced 9x9 form, the assembly and
//! solve above, no Jacobian at the converged check, and the elements
//! assembled on both cores. At today's cost about 85 elements hold real
//! time at h = 1 ms (scaling linearly).
//!
//! After (D6') the deploying step is 67.8 million instructions (2.8
//! Newton iterations, 3.8 assemblies; callgrind), 17,780 per element and
//! assembly: [`discrete_force`] forms the start strains in every assembly
//! (1,233 of them, [`start_strains`]), since the deploying step's
//! `prepare` does not keep them yet; kept per step, as the fixed-length
//! rod keeps them ([`discrete_force_from_strains`]), it would be about
//! 16,500. Real time at 1,000 elements (about 1 ms, at the measured
//! 5.3e9 instructions per second) needs about 1,400 per element and
//! assembly, twelve times less.
//!
//! Profiled again (callgrind, `held_step/spatial/24`, the same case; 3
//! Newton iterations per step), per element and Newton iteration:
//!
//! ```text
//!                                     before     now
//!   SpatialRod::step                  16,148   15,106   planar 1,952: 8.27x -> 7.74x
//!     discrete_force_from_strains      9,789    8,783
//!       end tangent (tangent_of)       2,616    2,552   (Omega products from one [tau]x product)
//!       kinematics (one per call)      1,038    1,037
//!       Jacobian (J4)-(J6)             3,650       -    (now in place, inlined)
//!     memcpy (12x12 copies), in all    1,045      468   (the Jacobian formed in place)
//!     block solve (super::linalg)      2,966    2,966
//!     the rest of the step             3,393    3,357   (super::dynamics: assembly, prepare, audit)
//! ```
//!
//! A Gaussian elimination of each node's `[D' | U | b]` (6x13, partial
//! pivoting, row-major) in place of nalgebra's LU and its seven solves
//! took the block solve from 2,966 to 4,711 and was dropped: the second
//! hand-written 6x6 factorization slower than nalgebra's. What the 3x
//! bound (5,856) still needs, in the order of the terms: the reduced 9x9
//! form (translation invariance: the rows of `f_a` are minus those of
//! `f_b`, the columns of `dx_a` after the projection minus those of
//! `dx_b`) through the end tangent, (J4)-(J6) and the assembly; the rest
//! of the step (3,357 alone is 1.7 planar elements); and, in the
//! deploying step, no Jacobian at the converged check (a residual-only
//! assembly: the check is one of its 3.8 assemblies per step).
//!
//! The converged check now takes the residual alone
//! ([`discrete_force_residual`], 2,018 instructions per element against
//! 9,054 for the force with its Jacobian; module docs of
//! [`super::deploy`], "The converged check"). Measured again (callgrind,
//! the same bench binary, per element and Newton iteration):
//!
//! ```text
//!                                          spatial   planar   ratio
//!   held_step/24 (SpatialRod)               15,427    1,975    7.8x   (unchanged: no check assembly)
//!   deploy_step/1000, tangent at the check  21,420    1,771   12.1x
//!   deploy_step/1000, residual alone        18,520    1,771   10.5x   (51.9 M a step, was 60.0 M)
//! ```
//!
//! The floor of the block solve, counted: the block Thomas step of a node
//! is a 6x6 LU (72 multiply-adds), the solve of `W = D'^-1 U` (six
//! right-hand sides, 216), `L W` (216), and the three 6-vector products
//! and solves (108): about 610 multiply-adds, measured 2,875 to 3,145
//! instructions per node (nalgebra's LU, scalar code); the planar 3x3 step
//! has about 90, measured 297 instructions. So
//! the spatial solve alone is 1.46 planar elements (1,975), half of the 3x
//! bound (5,925), leaving 3,050 for the element's force, Jacobian and
//! assembly, which cost about 12,500 now: the bound needs the element
//! four times cheaper, the reduced 9x9 form above and more. Real time at
//! 1,000 elements (1 ms, about 5.3 million instructions a step at 2.8
//! iterations: 1,890 per element and iteration) is out of reach of this
//! block solve on one core: the solve alone is 8.8 million instructions
//! a step at 1,000 elements. Criterion (`--warm-up-time 1
//! --measurement-time 3`, one run on two shared cores): the deploying
//! step at 1,000 elements 14.8 ms against the planar core's 1.05 ms
//! (14.1x; an earlier run measured 27 ms against 1.79 ms, 15.1x, with the
//! tangent at the check), so not even the planar step holds real time
//! there with room to spare; the held step at 24 elements 282.6 us against
//! 18.96 us, 3.92 against 0.395 us per element and Newton iteration (9.9x
//! in wall time, 7.8x in instructions).
//!
//! The element loop on both cores (rayon) was not taken: a parallel
//! region entered from the stepping thread (not a rayon worker) injects
//! its job into the pool's global queue (`rayon-core` 1.13
//! `Registry::in_worker_cold` and `inject`, a `crossbeam-deque` 0.8
//! `Injector`), which allocates a new block of 63 slots every 63 pushes:
//! one allocation per 63 steps on the stepping thread, so the step would
//! no longer be allocation-free (`tests/spatial_allocation_free_step.rs`
//! counts that thread's allocations). The assembly (72 % of a deploying
//! step) would also have to write each element's 12x12 Jacobian to its
//! own slot before a serial sum (the neighbours share a node block), and
//! on two cores shared with other work it could at best halve that part:
//! the step would stay about six times too slow for real time at 1,000
//! elements.
//!
//! The tests hold (J1)-(J6) and (K1)-(K3) to the former evaluation,
//! first-order dual numbers ([`Dual`], test builds only) in the twelve
//! unknowns carried through the projection and the ratio, and through the
//! strain functions of [`super::element`] for `B_1`, `B_2` (kept as their
//! oracle), at random states and increments on both sides of the guard,
//! and to central differences of the discrete force. The undamped force
//! is the dual evaluation's bit for bit; the damped one equals it to
//! round-off (its `B_2` and `E_2` come from the closed-form kinematics,
//! not from the quaternion formulas in duals).

#[cfg(test)]
use std::ops::{Add, Mul};

use nalgebra::{Matrix3, SMatrix, SVector, Vector3};

use super::element::{
    force_and_strain_operator, force_and_strains, force_and_tangent, force_tangent_and_strains,
    strain_operator, ElementState, SpatialSection, StrainOperator,
};
#[cfg(test)]
use super::element::{force_energy_and_strains, strains_generic};
use super::jet::Real;
#[cfg(test)]
use super::jet::{atan_sqrt_ratio_derivatives, derived_ops};
use super::rotation::{cayley_spatial_differential, Quat};

/// The unknowns of one element in a step: `(dx_a, tau_a, dx_b, tau_b)`.
pub(crate) const N: usize = 12;

#[cfg(test)]
/// A value and its gradient in the element's twelve unknowns.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Dual {
    pub v: f64,
    pub g: [f64; N],
}

#[cfg(test)]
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

#[cfg(test)]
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

#[cfg(test)]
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

#[cfg(test)]
derived_ops!(Dual);

#[cfg(test)]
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

#[cfg(test)]
type V3 = [Dual; 3];

#[cfg(test)]
fn cross(a: &V3, b: &V3) -> V3 {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

#[cfg(test)]
fn dot(a: &V3, b: &V3) -> Dual {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

#[cfg(test)]
fn add(a: &V3, b: &V3) -> V3 {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}

#[cfg(test)]
fn sub(a: &V3, b: &V3) -> V3 {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

#[cfg(test)]
fn scale(a: &V3, s: f64) -> V3 {
    [a[0] * s, a[1] * s, a[2] * s]
}

#[cfg(test)]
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

/// The end state of an element as its force sees it, translated so that
/// node a is at the origin: the chord `d_2 = d_1 + (dx_b - dx_a)` formed
/// from the start chord and the increments, not as the difference of the
/// end positions (each rounded to `eps |r|`, the element's distance from
/// the origin, so that the strains of `r_1 + dx` carry a rounding that
/// jumps with the increments: the Newton floor of the fixed-length and
/// deploying steps, module docs of [`super::dynamics`], (D6)). The
/// element's force, tangent and strains depend on the positions only
/// through the chord.
pub(crate) fn relative_end_state(start: &ElementState, inc: &[f64; N]) -> ElementState {
    let t = |k: usize| [inc[k], inc[k + 1], inc[k + 2]];
    let d1 = start.chord();
    ElementState {
        ra: [0.0; 3],
        qa: (Quat::cayley(&t(3)) * start.qa).normalized(),
        rb: [0, 1, 2].map(|k| d1[k] + (inc[6 + k] - inc[k])),
        qb: (Quat::cayley(&t(9)) * start.qb).normalized(),
    }
}

/// `W_2 - W_1` of an element from its strains `E = (Gamma, K)` at the two
/// states: `W = l/2 (Gamma . C Gamma + K . D K)` is quadratic in them, so
/// that exactly
///
/// ```text
///   W_2 - W_1 = l/2 ((Gamma_2 - Gamma_1) . C (Gamma_1 + Gamma_2)
///                    + (K_2 - K_1) . D (K_1 + K_2)),                       (D6')
/// ```
///
/// free of the cancellation of two totals: its rounding is that of the
/// strain increments times the mean stress, not `eps W` (the test
/// `energy_change_from_the_strain_increments_*` measures it against a
/// double-double evaluation).
pub(crate) fn strain_energy_change(
    section: &SpatialSection,
    l: f64,
    start: &[f64; 6],
    end: &[f64; 6],
) -> f64 {
    let (c, d) = (section.force_stiffness(), section.moment_stiffness());
    let stiffness = [c[0], c[1], c[2], d[0], d[1], d[2]];
    let mut sum = 0.0;
    for i in 0..6 {
        sum += (end[i] - start[i]) * stiffness[i] * (start[i] + end[i]);
    }
    0.5 * l * sum
}

#[cfg(test)]
/// The strains `(Gamma, K)` of an element state, as the element's force
/// computes them ([`super::element`], E1).
pub(crate) fn start_strains(section: &SpatialSection, l: f64, start: &ElementState) -> [f64; 6] {
    force_energy_and_strains(section, start, l).2
}

#[cfg(test)]
/// The discrete gradient of the element between the start state (whose
/// force `start_force` is given) and the end state reached by the
/// increments `inc`, with its Jacobian (Eqs. J1-J6 of the module docs).
/// `W_2 - W_1` is formed from the strain increments (D6',
/// [`strain_energy_change`]), so `_start_energy` is not read: the start
/// strains are computed here from `start`; [`discrete_force_from_strains`]
/// takes them from the caller.
pub(crate) fn discrete_force(
    section: &SpatialSection,
    l: f64,
    start: &ElementState,
    start_force: &SVector<f64, N>,
    _start_energy: f64,
    damping: Option<&KelvinVoigt>,
    inc: &[f64; N],
) -> DiscreteForce {
    let strains = start_strains(section, l, start);
    discrete_force_from_strains(section, l, start, start_force, &strains, damping, inc)
}

/// [`discrete_force`] with the start state's strains `start_strains`
/// (computed once per step by the caller, [`start_strains`]).
pub(crate) fn discrete_force_from_strains(
    section: &SpatialSection,
    l: f64,
    start: &ElementState,
    start_force: &SVector<f64, N>,
    start_strains: &[f64; 6],
    damping: Option<&KelvinVoigt>,
    inc: &[f64; N],
) -> DiscreteForce {
    let end = relative_end_state(start, inc);
    let (t2, strains) = if damping.is_some() {
        let (t2, strains) = force_tangent_and_strains(section, &end, l);
        (t2, Some(strains))
    } else {
        (force_and_tangent(section, &end, l), None)
    };
    // The Jacobian is formed in place in `out.jacobian`, from the end
    // tangent to (J4)-(J6), with no copy of a 12x12 matrix.
    let mut out = DiscreteForce {
        force: t2.force,
        jacobian: t2.hessian,
    };
    // (J1): half the end tangent and dW_2 along the unknowns, blockwise.
    let cayley =
        [3usize, 9].map(|k| cayley_spatial_differential(&[inc[k], inc[k + 1], inc[k + 2]]));
    let half_tangent = &mut out.jacobian;
    half_tangent.scale_mut(0.5);
    for (k, skew) in [(3, &t2.skew_a), (9, &t2.skew_b)] {
        let mut block = half_tangent.fixed_view_mut::<3, 3>(k, k);
        block += skew * 0.5;
    }
    let mut dw_row = t2.force;
    for (k, a) in [3usize, 9].into_iter().zip(&cayley) {
        let columns = half_tangent.fixed_view::<N, 3>(0, k) * a;
        half_tangent
            .fixed_view_mut::<N, 3>(0, k)
            .copy_from(&columns);
        let row = a.transpose() * dw_row.fixed_rows::<3>(k);
        dw_row.fixed_rows_mut::<3>(k).copy_from(&row);
    }
    let g0 = (start_force + t2.force) * 0.5;
    let mut ends = EndTerms {
        g0,
        dw: strain_energy_change(section, l, start_strains, &t2.strains),
        dw_row,
    };
    let p = Projector::new(l, start, inc);
    let v = V12::from_column_slice(inc);
    let (mut force, projected) = projected_force(&p, &ends.g0, ends.dw, &v);
    if let (Some(kv), Some(strains)) = (damping, strains) {
        let terms = DampingTerms::new(kv, &strains, &cayley);
        force += terms.force(&p, &projected);
        terms.add_to_elastic(&mut ends, &mut out.jacobian);
    }
    projected_jacobian(&p, &ends, &projected, &v, &mut out.jacobian);
    out.force = force;
    out
}

/// The force of [`discrete_force_from_strains`] alone, bit for bit (the
/// same operations in the same order), without its Jacobian: the end
/// state's force and strains without its tangent ([`force_and_strains`]),
/// no `dW_2/dv`, no (J4)-(J6). The residual of a Newton iteration that only
/// checks convergence (`SpatialDeployment::newton`): about a third of the
/// full evaluation's instructions.
pub(crate) fn discrete_force_residual(
    section: &SpatialSection,
    l: f64,
    start: &ElementState,
    start_force: &SVector<f64, N>,
    start_strains: &[f64; 6],
    damping: Option<&KelvinVoigt>,
    inc: &[f64; N],
) -> SVector<f64, N> {
    let end = relative_end_state(start, inc);
    let p = Projector::new(l, start, inc);
    let v = V12::from_column_slice(inc);
    let Some(kv) = damping else {
        let (end_force, strains) = force_and_strains(section, &end, l);
        let g0 = (start_force + end_force) * 0.5;
        let dw = strain_energy_change(section, l, start_strains, &strains);
        return projected_force(&p, &g0, dw, &v).0;
    };
    let (end_force, operator) = force_and_strain_operator(section, &end, l);
    let cayley =
        [3usize, 9].map(|k| cayley_spatial_differential(&[inc[k], inc[k + 1], inc[k + 2]]));
    let g0 = (start_force + end_force) * 0.5;
    let dw = strain_energy_change(section, l, start_strains, &operator.strains);
    let (force, projected) = projected_force(&p, &g0, dw, &v);
    force + DampingTerms::new(kv, &operator, &cayley).force(&p, &projected)
}

/// What (D6) takes from the two states besides `dg0/dv` (half the end
/// tangent along the unknowns, kept in the Jacobian's storage): `g0`, `W_2
/// - W_1` and `dW_2/dv`.
struct EndTerms {
    g0: SVector<f64, N>,
    dw: f64,
    dw_row: SVector<f64, N>,
}

type V12 = SVector<f64, N>;

fn block(x: &V12, k: usize) -> Vector3<f64> {
    Vector3::new(x[k], x[k + 1], x[k + 2])
}

fn blocks(a: Vector3<f64>, ra: Vector3<f64>, b: Vector3<f64>, rb: Vector3<f64>) -> V12 {
    V12::from_column_slice(&[
        a[0], a[1], a[2], ra[0], ra[1], ra[2], b[0], b[1], b[2], rb[0], rb[1], rb[2],
    ])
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
        metric_of(self.inv_l2, i)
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

    /// `P^T X` of every column of `x` in place (Eq. J2 blockwise): with
    /// the row blocks `F_a, M_a, F_b, M_b` of `x` and `F_d = F_a - F_b`,
    /// `Gamma_r = M_r^-1 (M_a + M_b - [u]x F_d)`, `P^T X = (F_d/2 - [u]x
    /// Gamma_r / l^2, M_a - Gamma_r, -F_d/2 + [u]x Gamma_r / l^2, M_b -
    /// Gamma_r)`: three 3x3 by 3x12 products in place of twelve
    /// applications of [`Self::transpose_apply`].
    fn transpose_apply_columns(&self, x: &mut SMatrix<f64, N, N>) {
        let (u, a) = (&self.u, &self.adjugate);
        let cross = |p: [f64; 3]| {
            [
                u[1] * p[2] - u[2] * p[1],
                u[2] * p[0] - u[0] * p[2],
                u[0] * p[1] - u[1] * p[0],
            ]
        };
        // Column-major storage: each chunk of twelve is one column.
        for c in x.as_mut_slice().chunks_exact_mut(N) {
            let fd = [c[0] - c[6], c[1] - c[7], c[2] - c[8]];
            let ufd = cross(fd);
            let m = [
                c[3] + c[9] - ufd[0],
                c[4] + c[10] - ufd[1],
                c[5] + c[11] - ufd[2],
            ];
            let solve =
                |i: usize| (a[(i, 0)] * m[0] + a[(i, 1)] * m[1] + a[(i, 2)] * m[2]) * self.inv_det;
            let gamma_r = [solve(0), solve(1), solve(2)];
            let shift = cross(gamma_r);
            for k in 0..3 {
                let (half, shift) = (0.5 * fd[k], shift[k] * self.inv_l2);
                c[k] = half - shift;
                c[6 + k] = shift - half;
                c[3 + k] -= gamma_r[k];
                c[9 + k] -= gamma_r[k];
            }
        }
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

/// The projected increment `P v` of (D6), with what its Jacobian reuses.
struct ProjectedIncrement {
    pv: V12,
    /// The rigid rotation taken off, `alpha_r` (Eq. J2).
    alpha_r: Vector3<f64>,
    /// `G P v` and `|P v|_G^2`.
    gpv: V12,
    norm: f64,
    /// `|P v|_G^2 <= RIGID_INCREMENT`: the ratio of (D6) is not formed.
    rigid: bool,
}

/// The force of (D6) from the end terms at the increment `v`, and the
/// projected increment.
fn projected_force(p: &Projector, g0: &V12, dw: f64, v: &V12) -> (V12, ProjectedIncrement) {
    let (pv, alpha_r) = p.apply(v);
    let (ptg, _) = p.transpose_apply(g0);
    let gpv = V12::from_fn(|i, _| pv[i] * p.metric(i));
    let norm: f64 = (0..N).map(|i| pv[i] * pv[i] * p.metric(i)).sum();
    let rigid = norm <= RIGID_INCREMENT;
    let force = if rigid {
        ptg
    } else {
        let g0_pv = (0..N).fold(0.0, |acc, i| acc + g0[i] * pv[i]);
        let beta = (dw - g0_pv) * (1.0 / norm);
        V12::from_fn(|i, _| ptg[i] + beta * pv[i] * p.metric(i))
    };
    let projected = ProjectedIncrement {
        pv,
        alpha_r,
        gpv,
        norm,
        rigid,
    };
    (force, projected)
}

/// The Jacobian (J4-J6) of (D6) formed in place from `dg0/dv` in
/// `jacobian` and the end terms `ends` at the projected increment `pi` of
/// `v`.
fn projected_jacobian(
    p: &Projector,
    ends: &EndTerms,
    pi: &ProjectedIncrement,
    v: &V12,
    jacobian: &mut SMatrix<f64, N, N>,
) {
    let (pv, gpv) = (&pi.pv, &pi.gpv);
    let (ptg, gamma_r) = p.transpose_apply(&ends.g0);
    let inv_norm = 1.0 / pi.norm;
    let beta = if pi.rigid {
        0.0
    } else {
        (ends.dw - ends.g0.dot(pv)) * inv_norm
    };
    // (J6) needs `(dg0/dv)^T P v` before `jacobian` is overwritten.
    let tangent_pv = if pi.rigid {
        V12::zeros()
    } else {
        jacobian.tr_mul(pv)
    };
    // (J4): P^T (dg0/dv + beta G), blockwise (`G` is `1/l^2` on the
    // translations, 1 on the rotations).
    for k in 0..3 {
        jacobian[(k, k)] += beta * p.inv_l2;
        jacobian[(3 + k, 3 + k)] += beta;
        jacobian[(6 + k, 6 + k)] += beta * p.inv_l2;
        jacobian[(9 + k, 9 + k)] += beta;
    }
    p.transpose_apply_columns(jacobian);
    // (J5): the motion of the midpoint chord, du/dv = (-I, 0, I, 0)/4.
    let mut chord_row = [0.0; 3];
    for (k, chord) in chord_row.iter_mut().enumerate() {
        let dpv = p.apply_du(v, &pi.alpha_r, k);
        let dptg = p.transpose_apply_du(&ends.g0, &gamma_r, k);
        let column = dptg + gdv(p, &dpv) * beta;
        *chord = ends.g0.dot(&dpv) + 2.0 * beta * gpv.dot(&dpv);
        let quarter = column * 0.25;
        let mut at_a = jacobian.column_mut(k);
        at_a -= &quarter;
        let mut at_b = jacobian.column_mut(6 + k);
        at_b += &quarter;
    }
    if !pi.rigid {
        // (J6): G P v times the gradient of beta, added in place.
        let mut dbeta = (ends.dw_row - tangent_pv - ptg - gpv * (2.0 * beta)) * inv_norm;
        for k in 0..3 {
            dbeta[k] += 0.25 * chord_row[k] * inv_norm;
            dbeta[6 + k] -= 0.25 * chord_row[k] * inv_norm;
        }
        for (j, column) in jacobian.column_iter_mut().enumerate() {
            let d = dbeta[j];
            for (x, g) in column.into_iter().zip(gpv.iter()) {
                *x += g * d;
            }
        }
    }
}

/// Kelvin-Voigt damping over one step (Eq. D8) in closed form (Eqs.
/// K1-K3 of the module docs): the strains of the two states, their
/// operators and the material strain change.
struct DampingTerms {
    weight: f64,
    /// `B_m = (B_1 + B_2)/2` on the unknowns.
    mean_operator: SMatrix<f64, 6, N>,
    /// `B_2`, the end operator on the unknowns.
    end_operator: SMatrix<f64, 6, N>,
    /// `dE = E_2 - E_1` at the step's length, and `y = diag(C, D) dE_m`
    /// of the material change `dE_m`.
    de: [f64; 6],
    y: [f64; 6],
    /// `diag(C, D) s_2`: `dy / dE_2`.
    stiffness: [f64; 6],
    /// `B_m^T y`.
    bty: V12,
}

impl DampingTerms {
    fn new(kv: &KelvinVoigt, end: &StrainOperator, cayley: &[Matrix3<f64>; 2]) -> Self {
        let end_operator = end.matrix(&cayley[0], &cayley[1]);
        let mean_operator = (kv.start_operator + end_operator) * 0.5;
        let e2 = end.strains;
        let de: [f64; 6] = std::array::from_fn(|r| e2[r] - kv.start_strains[r]);
        let y: [f64; 6] = std::array::from_fn(|r| {
            kv.material_change(r, e2[r], kv.start_strains[r]) * kv.stiffness[r]
        });
        let bty =
            V12::from_fn(|j, _| (0..6).fold(0.0, |acc, r| acc + y[r] * mean_operator[(r, j)]));
        Self {
            weight: kv.weight,
            mean_operator,
            end_operator,
            de,
            y,
            stiffness: std::array::from_fn(|r| kv.stiffness[r] * kv.length_ratios[1]),
            bty,
        }
    }

    /// The damping force (D8), `l eta/h (P^T B_m^T y + c G P v / |P v|_G^2)`
    /// with `c = (dE - B_m P v) . y` (K1).
    fn force(&self, p: &Projector, pi: &ProjectedIncrement) -> V12 {
        let (mut g, _) = p.transpose_apply(&self.bty);
        if !pi.rigid {
            let mut c = 0.0;
            for r in 0..6 {
                let bm_pv = (0..N).fold(0.0, |acc, j| acc + pi.pv[j] * self.mean_operator[(r, j)]);
                c += (self.de[r] - bm_pv) * self.y[r];
            }
            let ratio = c * (1.0 / pi.norm);
            for i in 0..N {
                g[i] += ratio * pi.pv[i] * p.metric(i);
            }
        }
        g * self.weight
    }

    /// Adds the damping's terms to the end terms of (D6) and to `dg0/dv`
    /// in `half_tangent` (K2, K3): (D8) has the form of (D6) with `g0 -> l
    /// eta/h B_m^T y` and `W_2 - W_1 -> l eta/h dE . y`, and (J4)-(J6) are
    /// linear in these terms.
    fn add_to_elastic(&self, ends: &mut EndTerms, half_tangent: &mut SMatrix<f64, N, N>) {
        let w = self.weight;
        let dy =
            SMatrix::<f64, 6, N>::from_fn(|r, j| self.stiffness[r] * self.end_operator[(r, j)]);
        *half_tangent += self.mean_operator.tr_mul(&dy) * w;
        let z = nalgebra::Vector6::from_fn(|r, _| self.y[r] + self.stiffness[r] * self.de[r]);
        let de_y: f64 = (0..6).map(|r| self.de[r] * self.y[r]).sum();
        ends.g0 += self.bty * w;
        ends.dw += w * de_y;
        ends.dw_row += self.end_operator.tr_mul(&z) * w;
    }
}

/// The diagonal of `G = diag(I/l^2, I, I/l^2, I)` at unknown `i`.
fn metric_of(inv_l2: f64, i: usize) -> f64 {
    if i % 6 < 3 {
        inv_l2
    } else {
        1.0
    }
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
    _start_energy: f64,
    inc: &[f64; N],
) -> DiscreteForce {
    let end = relative_end_state(start, inc);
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
        v: strain_energy_change(section, l, &start_strains(section, l, start), &t2.strains),
        g: std::array::from_fn(|j| dw_row[j]),
    };
    let g = project(&Projection::new(l, start, &v), &g0, dw);
    DiscreteForce {
        force: SVector::from_fn(|i, _| g[i].v),
        jacobian: SMatrix::from_fn(|i, j| g[i].g[j]),
    }
}

#[cfg(test)]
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

#[cfg(test)]
fn part(x: &[Dual; N], k: usize) -> V3 {
    [x[k], x[k + 1], x[k + 2]]
}

#[cfg(test)]
fn join(a: V3, ra: V3, b: V3, rb: V3) -> [Dual; N] {
    std::array::from_fn(|i| [a, ra, b, rb][i / 3][i % 3])
}

#[cfg(test)]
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
            norm = norm + *x * *x * metric_of(inv_l2, i);
        }
        Self {
            inv_l2,
            u,
            pv,
            norm,
        }
    }

    fn metric(&self, i: usize) -> f64 {
        metric_of(self.inv_l2, i)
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
    pub start_operator: SMatrix<f64, 6, N>,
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
            start_operator: SMatrix::zeros(),
            length_ratios: [1.0, 1.0],
        };
        if damping_time > 0.0 {
            vec![unset; elements]
        } else {
            Vec::new()
        }
    }

    /// The start state's strains and their derivative, in closed form
    /// ([`StrainOperator`]).
    pub fn at_start(section: &SpatialSection, l: f64, start: &ElementState, weight: f64) -> Self {
        let e = strain_operator(section, start, l);
        let identity = Matrix3::identity();
        Self {
            start_strains: e.strains,
            start_operator: e.matrix(&identity, &identity),
            ..Self::unset(section, weight)
        }
    }

    /// The start state's strains and their derivative by first-order dual
    /// numbers: the oracle of [`Self::at_start`].
    #[cfg(test)]
    fn at_start_by_duals(
        section: &SpatialSection,
        l: f64,
        start: &ElementState,
        weight: f64,
    ) -> Self {
        let e = strains_of_increment(start, l, &[0.0; N]);
        Self {
            start_strains: e.map(|x| x.v),
            start_operator: SMatrix::from_fn(|r, j| e[r].g[j]),
            ..Self::unset(section, weight)
        }
    }

    fn unset(section: &SpatialSection, weight: f64) -> Self {
        let (c, d) = (section.force_stiffness(), section.moment_stiffness());
        Self {
            weight,
            stiffness: [c[0], c[1], c[2], d[0], d[1], d[2]],
            start_strains: [0.0; 6],
            start_operator: SMatrix::zeros(),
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
        let end = relative_end_state(start, inc).strains(l);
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

#[cfg(test)]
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

#[cfg(test)]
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

#[cfg(test)]
/// The strains `(Gamma, K)` of the end state reached by the increments
/// `inc`, with their derivatives in the increments.
fn strains_of_increment(start: &ElementState, l: f64, inc: &[f64; N]) -> [Dual; 6] {
    let v: [Dual; N] = std::array::from_fn(|i| Dual::variable(i, inc[i]));
    let (d, qa, qb) = state_of_increment(start, &v);
    let (gamma, kappa) = strains_generic(&d, &qa, &qb, l);
    [gamma[0], gamma[1], gamma[2], kappa[0], kappa[1], kappa[2]]
}

#[cfg(test)]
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

#[cfg(test)]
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
    let bm = |r: usize, j: usize| 0.5 * (kv.start_operator[(r, j)] + e2[r].g[j]);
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
    use std::ops::{Div, Neg, Sub};

    use super::super::element::tests::{deformed as start, section};
    use super::*;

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

    /// The work `g . INC` of `force` and the strain energy change `W_2 -
    /// W_1` of the increment `INC` from `s`, each evaluated directly.
    fn work_and_energy_change(
        force: &SVector<f64, N>,
        sec: &SpatialSection,
        s: &ElementState,
        l: f64,
    ) -> (f64, f64) {
        let work: f64 = (0..N).map(|i| force[i] * INC[i]).sum();
        let change = end_state(s, &INC).energy(sec, l) - s.energy(sec, l);
        (work, change)
    }

    /// The three conservation properties, for a large increment (rotations
    /// of 0.3-0.4 rad): `g . v = W2 - W1`, `sum f = 0`, `sum rbar x f + m =
    /// 0`, each to round-off of its terms.
    #[test]
    fn discrete_force_does_the_energy_change_and_balances() {
        let (sec, s, l) = (section(), start(), 0.3);
        let d = force_of(&INC);
        let (work, change) = work_and_energy_change(&d.force, &sec, &s, l);
        let scale = d.force.amax() * 0.5;
        assert!((work - change).abs() < 1e-14 * scale, "{work} {change}");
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
        let (work, change) = work_and_energy_change(&d.force, &sec, &s, l);
        let scale = d.force.amax();
        assert!(dissipation > 0.1 * change.abs(), "{dissipation}");
        assert!(
            (work - change - dissipation).abs() < 1e-14 * scale,
            "{work} {change} {dissipation}"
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

    /// The damped element both ways: the closed form (K1-K3) with its
    /// closed-form start operator, and the former evaluation, dual numbers
    /// through (D6) and (D8) with the start operator of the dual numbers.
    /// `ratios` are the moving grid's `[l/l_1, l/l_2]`.
    fn damped_both_ways(
        s: &ElementState,
        inc: &[f64; N],
        ratios: [f64; 2],
    ) -> (DiscreteForce, DiscreteForce) {
        let (sec, l) = (section(), 0.3);
        let weight = l * 0.05 / 0.01;
        let t1 = force_and_tangent(&sec, s, l);
        let kv = KelvinVoigt::at_start(&sec, l, s, weight).on_moving_grid(ratios);
        let closed = discrete_force(&sec, l, s, &t1.force, t1.energy, Some(&kv), inc);
        let kv_duals = KelvinVoigt::at_start_by_duals(&sec, l, s, weight).on_moving_grid(ratios);
        let mut duals = discrete_force_by_duals(&sec, l, s, &t1.force, t1.energy, inc);
        let v: [Dual; N] = std::array::from_fn(|i| Dual::variable(i, inc[i]));
        let (gd, _) = damping_force(&Projection::new(l, s, &v), &kv_duals, s, l, inc);
        for (i, di) in gd.iter().enumerate() {
            duals.force[i] += di.v;
            for j in 0..N {
                duals.jacobian[(i, j)] += di.g[j];
            }
        }
        (closed, duals)
    }

    /// The round-off of the damped force and Jacobian, from the sizes of
    /// their terms, 16 eps of each (sums of up to 72 products): the
    /// elastic part's ([`round_off`]); the damping's Jacobian, whose size
    /// `K_d` enters the gradient of the ratio as the elastic tangent does;
    /// and the damping's ratio `c / |P v|_G^2` times `G P v`, whose
    /// numerator `c = (dE - B_m P v) . y` carries the strains' absolute
    /// round-off `eps (1 + |E|)` (the stretch is `|R^T d|/l - 1`) and that
    /// of `B_m P v`, times `y`; the ratio's round-off enters the
    /// Jacobian once more through the gradient of the ratio.
    fn damped_round_off(
        s: &ElementState,
        inc: &[f64; N],
        ratios: [f64; 2],
        duals: &DiscreteForce,
    ) -> [f64; 2] {
        let (sec, l) = (section(), 0.3);
        let eps16 = 16.0 * f64::EPSILON;
        let p = Projector::new(l, s, inc);
        let v = V12::from_column_slice(inc);
        let (pv, _) = p.apply(&v);
        let norm: f64 = (0..N).map(|i| pv[i] * pv[i] * p.metric(i)).sum();
        let weight = l * 0.05 / 0.01;
        let kv = KelvinVoigt::at_start(&sec, l, s, weight).on_moving_grid(ratios);
        let end = strain_operator(&sec, &end_state(s, inc), l);
        let cayley =
            [3usize, 9].map(|k| cayley_spatial_differential(&[inc[k], inc[k + 1], inc[k + 2]]));
        let terms = DampingTerms::new(&kv, &end, &cayley);
        let y = terms.y.iter().fold(0.0f64, |m, x| m.max(x.abs()));
        let e = end.strains.iter().fold(0.0f64, |m, x| m.max(x.abs()));
        let bm_pv = (terms.mean_operator * pv).amax();
        let terms_b = terms.mean_operator.amax();
        let t1 = force_and_tangent(&sec, s, l);
        let undamped = discrete_force_by_duals(&sec, l, s, &t1.force, t1.energy, inc);
        let damping_tangent = (duals.jacobian - undamped.jacobian).amax();
        let t2 = force_and_tangent(&sec, &end_state(s, inc), l);
        let (ratio_force, ratio_jacobian) = if norm <= RIGID_INCREMENT {
            (0.0, 0.0)
        } else {
            let gpv = gdv(&p, &pv).amax();
            let ratio_force = weight * y * (1.0 + e + bm_pv) * gpv / norm;
            // The ratio's round-off again in the gradient of the ratio,
            // through `c dn / n^2` (`|dn| ~ 2 |G P v|`): it dominates
            // where `y` does not vanish with the increment (a moving
            // grid's stretch).
            (
                ratio_force,
                gpv * (t2.consistent().amax() + damping_tangent) * (1.0 + pv.amax()) / norm
                    + ratio_force * 2.0 * gpv / norm,
            )
        };
        // The terms summed into the Jacobian: the end tangent and the
        // damping's `w B_m^T Y`, whatever the sum.
        let tangents = t2.consistent().amax() + damping_tangent;
        // `y` itself carries the strains' round-off, `max(C, D) eps (1 +
        // |E|)`, into `w B_m^T y` (at a nearly rigid increment, where `y`
        // is all round-off, that is the whole damping force).
        let y_round_off = weight * terms_b * 50.0 * (1.0 + e);
        [
            eps16 * (duals.force.amax() + ratio_force + y_round_off),
            eps16 * (duals.jacobian.amax() + tangents + ratio_jacobian),
        ]
    }

    /// The closed-form start operator `B_1` and strains `E_1` of
    /// Kelvin-Voigt damping equal the dual numbers' derivative of the
    /// strain functions, at random states, to round-off (`B ~ 1/l`).
    #[test]
    fn kelvin_voigt_start_operator_in_closed_form_equals_the_dual_numbers() {
        let (sec, l) = (section(), 0.3);
        let mut rng = Numbers(0x5851_f42d_4c95_7f2d);
        for trial in 0..20 {
            let s = rng.state(l);
            let closed = KelvinVoigt::at_start(&sec, l, &s, 1.0);
            let duals = KelvinVoigt::at_start_by_duals(&sec, l, &s, 1.0);
            let err = (closed.start_operator - duals.start_operator).amax();
            assert!(err < 1e-14 / l, "trial {trial}: operator {err:e}");
            // The strains to a few eps of `1 + |E|` (the stretch's `- 1`).
            for r in 0..6 {
                let e = duals.start_strains[r];
                let err = (closed.start_strains[r] - e).abs();
                assert!(
                    err < 8.0 * f64::EPSILON * (1.0 + e.abs()),
                    "trial {trial}: strain {r} {err:e}"
                );
            }
        }
    }

    /// The closed-form damping (K1-K3) equals the dual numbers'
    /// evaluation of (D8), force and Jacobian, to round-off, at random
    /// states and increments from large to small, at a fixed length and
    /// on a moving grid.
    #[test]
    fn damped_jacobian_in_closed_form_equals_the_dual_numbers_at_random_states() {
        let mut rng = Numbers(0x1405_7b7e_f767_814f);
        let mut worst = [0.0f64; 2];
        for trial in 0..40 {
            let s = rng.state(0.3);
            let size = [1.0, 1e-2, 1e-5, 1e-9][trial % 4];
            let ratios = if trial % 8 < 4 {
                [1.0, 1.0]
            } else {
                [1.0 + 0.02 * rng.next(), 1.0 + 0.02 * rng.next()]
            };
            let inc: [f64; N] =
                std::array::from_fn(|i| rng.next() * size * if i % 6 < 3 { 0.1 } else { 1.0 });
            let (closed, duals) = damped_both_ways(&s, &inc, ratios);
            let [force_tol, jac_tol] = damped_round_off(&s, &inc, ratios, &duals);
            let force_err = (closed.force - duals.force).amax();
            let jac_err = (closed.jacobian - duals.jacobian).amax();
            worst[0] = worst[0].max(force_err / force_tol);
            worst[1] = worst[1].max(jac_err / jac_tol);
            assert!(
                force_err < force_tol && jac_err < jac_tol,
                "trial {trial}, size {size:e}: force {force_err:e} against {force_tol:e}, \
                 Jacobian {jac_err:e} against {jac_tol:e}"
            );
        }
        println!("worst error over its round-off bound (force, Jacobian): {worst:?}");
    }

    /// Either side of the guard `|P v|_G^2 <= 1e-28` the damped closed
    /// form takes the dual numbers' branch and agrees with them.
    #[test]
    fn damped_jacobian_in_closed_form_keeps_the_rigid_increment_guard() {
        let s = start();
        for inc in [INC.map(|x| x * 1e-13), INC.map(|x| x * 1e-15), [0.0; N]] {
            let (closed, duals) = damped_both_ways(&s, &inc, [1.0, 1.0]);
            let [force_tol, jac_tol] = damped_round_off(&s, &inc, [1.0, 1.0], &duals);
            let force_err = (closed.force - duals.force).amax();
            let jac_err = (closed.jacobian - duals.jacobian).amax();
            assert!(
                force_err <= force_tol,
                "{:e}: {force_err:e} against {force_tol:e}",
                inc[0]
            );
            assert!(
                jac_err < jac_tol,
                "{:e}: {jac_err:e} against {jac_tol:e}",
                inc[0]
            );
        }
    }

    /// The residual-only evaluation ([`discrete_force_residual`], the
    /// converged check of the deploying step) is the full evaluation's
    /// force bit for bit, undamped and damped, at a fixed length and on a
    /// moving grid, at random states and increments from large to below
    /// the rigid-increment guard: Newton's iterates and counts cannot
    /// depend on which of the two formed a residual.
    #[test]
    fn residual_alone_is_the_full_evaluations_force_bit_for_bit() {
        let (sec, l) = (section(), 0.3);
        let mut rng = Numbers(0x2545_f491_4f6c_dd1d);
        for trial in 0..48 {
            let s = rng.state(l);
            let size = [1.0, 1e-3, 1e-9, 1e-15][trial % 4];
            let inc: [f64; N] =
                std::array::from_fn(|i| rng.next() * size * if i % 6 < 3 { 0.1 } else { 1.0 });
            let (start_force, _, strains) = force_energy_and_strains(&sec, &s, l);
            let ratios = [1.0 + 0.02 * rng.next(), 1.0 + 0.02 * rng.next()];
            let kv = KelvinVoigt::at_start(&sec, l, &s, l * 0.05 / 0.01).on_moving_grid(ratios);
            for damping in [None, Some(&kv)] {
                let full =
                    discrete_force_from_strains(&sec, l, &s, &start_force, &strains, damping, &inc);
                let alone =
                    discrete_force_residual(&sec, l, &s, &start_force, &strains, damping, &inc);
                for i in 0..N {
                    assert_eq!(
                        full.force[i].to_bits(),
                        alone[i].to_bits(),
                        "trial {trial}, damped {}, row {i}: {} against {}",
                        damping.is_some(),
                        full.force[i],
                        alone[i]
                    );
                }
            }
        }
    }

    /// The damped Jacobian against central differences of the damped
    /// force: it leaves out only the derivative of `B_2` (module docs of
    /// [`super::dynamics`], D8), a term proportional to `y = diag(C, D)
    /// dE`, so its distance to the differences is first order in the
    /// increment: halving the increment halves it (the differences' own
    /// error, O(eps^2), is far below).
    #[test]
    fn damped_jacobian_misses_central_differences_only_by_the_second_derivative_of_the_strains() {
        let (sec, s, l) = (section(), start(), 0.3);
        let t1 = force_and_tangent(&sec, &s, l);
        let kv = KelvinVoigt::at_start(&sec, l, &s, l * 0.05 / 0.01);
        let at = |x: &[f64; N]| discrete_force(&sec, l, &s, &t1.force, t1.energy, Some(&kv), x);
        let miss = |inc: &[f64; N]| {
            let d = at(inc);
            let eps = 1e-6;
            let mut worst = 0.0f64;
            for j in 0..N {
                let (mut p, mut m) = (*inc, *inc);
                p[j] += eps;
                m[j] -= eps;
                let fd = (at(&p).force - at(&m).force) / (2.0 * eps);
                worst = worst.max((fd - d.jacobian.column(j)).amax());
            }
            worst / d.jacobian.amax()
        };
        let misses = [1e-2, 5e-3, 2.5e-3].map(|k| miss(&INC.map(|x| x * k)));
        for pair in misses.windows(2) {
            let ratio = pair[0] / pair[1];
            assert!((ratio - 2.0).abs() < 0.1, "{misses:?}");
        }
        println!("relative distance to the differences: {misses:?}");
    }

    use crate::core::spatial::element::energy_generic;

    /// A number carried as an unevaluated sum of two `f64` (double-double,
    /// about 106 bits): the higher-precision oracle of (D6'). The error-free
    /// transformations are Knuth's two-sum and the fused multiply-add's
    /// two-product.
    #[derive(Debug, Clone, Copy)]
    struct Dd {
        hi: f64,
        lo: f64,
    }

    impl Dd {
        fn two_sum(a: f64, b: f64) -> Self {
            let s = a + b;
            let bb = s - a;
            Self {
                hi: s,
                lo: (a - (s - bb)) + (b - bb),
            }
        }
        fn renormalized(hi: f64, lo: f64) -> Self {
            let s = hi + lo;
            Self {
                hi: s,
                lo: lo - (s - hi),
            }
        }
    }

    impl Add for Dd {
        type Output = Self;
        fn add(self, b: Self) -> Self {
            let s = Self::two_sum(self.hi, b.hi);
            let t = Self::two_sum(self.lo, b.lo);
            let r = Self::renormalized(s.hi, s.lo + t.hi);
            Self::renormalized(r.hi, r.lo + t.lo)
        }
    }

    impl Neg for Dd {
        type Output = Self;
        fn neg(self) -> Self {
            Self {
                hi: -self.hi,
                lo: -self.lo,
            }
        }
    }

    impl Sub for Dd {
        type Output = Self;
        fn sub(self, b: Self) -> Self {
            self + (-b)
        }
    }

    impl Mul for Dd {
        type Output = Self;
        fn mul(self, b: Self) -> Self {
            let p = self.hi * b.hi;
            let e = self.hi.mul_add(b.hi, -p);
            Self::renormalized(p, e + (self.hi * b.lo + self.lo * b.hi))
        }
    }

    impl Div for Dd {
        type Output = Self;
        /// Long division, three quotient digits.
        fn div(self, b: Self) -> Self {
            let q1 = self.hi / b.hi;
            let r = self - b * Dd::constant(q1);
            let q2 = r.hi / b.hi;
            let r = r - b * Dd::constant(q2);
            let q3 = r.hi / b.hi;
            Dd::renormalized(q1, q2) + Dd::constant(q3)
        }
    }

    impl Add<f64> for Dd {
        type Output = Self;
        fn add(self, b: f64) -> Self {
            self + Dd::constant(b)
        }
    }

    impl Mul<f64> for Dd {
        type Output = Self;
        fn mul(self, b: f64) -> Self {
            self * Dd::constant(b)
        }
    }

    impl Real for Dd {
        fn constant(v: f64) -> Self {
            Self { hi: v, lo: 0.0 }
        }
        fn value(&self) -> f64 {
            self.hi
        }
        /// One Newton step from the `f64` root doubles its digits.
        fn sqrt(self) -> Self {
            let x = Dd::constant(self.hi.sqrt());
            x + (self - x * x) / (x * 2.0)
        }
        /// `sum (-u)^k / (2k + 1)`, 24 terms: for `u < 1e-2` the truncation
        /// is below `1e-48`.
        fn atan_sqrt_ratio(self) -> Self {
            assert!(self.hi < 1e-2, "the oracle's series needs u < 1e-2");
            let mut f = Dd::constant(0.0);
            for k in (0..24).rev() {
                let term = Dd::constant(if k % 2 == 0 { 1.0 } else { -1.0 })
                    / Dd::constant(2.0 * k as f64 + 1.0);
                f = f * self + term;
            }
            f
        }
    }

    /// `W` of the chord `d` (given exactly as double-doubles) and the
    /// nodal quaternions (their `f64` values taken as exact), in
    /// double-double arithmetic.
    fn energy_dd(sec: &SpatialSection, l: f64, d: &[Dd; 3], qa: &Quat<f64>, qb: &Quat<f64>) -> Dd {
        let lift = |q: &Quat<f64>| Quat {
            w: Dd::constant(q.w),
            v: q.v.map(Dd::constant),
        };
        energy_generic(sec, d, &lift(qa), &lift(qb), l)
    }

    /// (D6') against a double-double evaluation of `W_2 - W_1` of the
    /// exact end state (chord `r_b + dx_b - r_a - dx_a` in exact
    /// arithmetic), at random states of an element of `l = 0.01` placed
    /// from `0.01` to `100` from the origin, relative rotations below
    /// 0.002 and 0.2 (the oracle's series needs them below about 0.2),
    /// stretch and shear up to 1e-2, increments from `1e-3` to `1e-7`: its
    /// error stays within `16 eps l S` (`S` the largest stress `C |Gamma|`,
    /// `D |K| / l` of the two states: the strains' own absolute rounding `eps`
    /// times the stress), whatever the distance. The difference of the two
    /// totals with the end chord formed from the rounded end positions (the
    /// former evaluation) errs by `eps |r| |N|` (`N` the chord's force):
    /// for the nearly straight element at 100 m, where the stretch and
    /// shear carry the stress, tens of times that bound (where bending
    /// carries it, the rotations' own rounding `eps |M|` is of the same
    /// order as `eps |r| |N|`). That rounding, divided by the deformation
    /// increment in (D6), set the Newton floor of the damped rods
    /// (`tests/spatial_allocation_free_step.rs`).
    #[test]
    fn energy_change_from_the_strain_increments_is_free_of_the_positions_rounding() {
        // The allocation test's section: stiff in stretch and shear.
        let sec = SpatialSection {
            axial: 1e3,
            shear_y: 5e2,
            shear_z: 4e2,
            torsion: 1.0,
            bending_y: 2.0,
            bending_z: 1.5,
        };
        let l = 0.01;
        let mut rng = Numbers(0x6a09_e667_f3bc_c909);
        let mut worst_new = 0.0f64;
        let mut worst_former_far = 0.0f64;
        for trial in 0..72 {
            let distance = [0.01, 1.0, 100.0][trial % 3];
            let size = [1e-3, 1e-5, 1e-7][(trial / 3) % 3];
            let bend = [1e-3, 0.1][(trial / 9) % 2];
            let ra = rng.three(distance);
            let qa = Quat::exp(&rng.three(3.0));
            let qb = (Quat::exp(&rng.three(bend)) * qa).normalized();
            let chord = qa.rotate(&[l, 0.0, 0.0]);
            let shear = rng.three(0.01 * l);
            let s = ElementState {
                ra,
                qa,
                rb: [0, 1, 2].map(|k| ra[k] + chord[k] + shear[k]),
                qb,
            };
            let inc: [f64; N] =
                std::array::from_fn(|i| rng.next() * size * if i % 6 < 3 { l } else { 1.0 });
            let end = relative_end_state(&s, &inc);
            let exact_chord = |st: &ElementState, dx: [f64; 2]| -> [Dd; 3] {
                std::array::from_fn(|k| {
                    let (a, b) = (Dd::constant(st.ra[k]), Dd::constant(st.rb[k]));
                    (b + Dd::constant(dx[1] * inc[6 + k])) - (a + Dd::constant(dx[0] * inc[k]))
                })
            };
            let w1 = energy_dd(&sec, l, &exact_chord(&s, [0.0, 0.0]), &s.qa, &s.qb);
            let w2 = energy_dd(&sec, l, &exact_chord(&s, [1.0, 1.0]), &end.qa, &end.qb);
            let exact = (w2 - w1).hi;
            let (_, _, e1) = force_energy_and_strains(&sec, &s, l);
            let t2 = force_and_tangent(&sec, &end, l);
            let new = strain_energy_change(&sec, l, &e1, &t2.strains);
            let former = force_and_tangent(&sec, &end_state(&s, &inc), l).energy
                - force_energy_and_strains(&sec, &s, l).1;
            let (c, d) = (sec.force_stiffness(), sec.moment_stiffness());
            let stress = (0..6).fold(0.0f64, |m, i| {
                // The moments per length, `D K / l`, are commensurate.
                let k = if i < 3 { c[i] } else { d[i - 3] / l };
                m.max((k * e1[i]).abs()).max((k * t2.strains[i]).abs())
            });
            let bound = 16.0 * f64::EPSILON * l * stress;
            let err = (new - exact).abs();
            worst_new = worst_new.max(err / bound);
            if distance == 100.0 && bend < 0.01 {
                worst_former_far = worst_former_far.max((former - exact).abs() / bound);
            }
            assert!(
                err <= bound,
                "trial {trial}, {distance} m, size {size:e}: {err:e} against {bound:e} \
                 (W_2 - W_1 = {exact:e})"
            );
        }
        println!(
            "worst error over 16 eps l S: (D6') {worst_new:.3}, \
             the former difference at 100 m {worst_former_far:.1}"
        );
        assert!(worst_former_far > 20.0, "{worst_former_far}");
    }
}
