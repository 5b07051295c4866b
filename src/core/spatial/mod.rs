//! The spatial boom's core, first layer: the geometrically exact
//! (Simo-Reissner) rod in three dimensions, its two-node element, the
//! static solve of the clamped rod, and its time step at a fixed length,
//! root clamped or free, conserving energy and linear and angular momentum
//! exactly ([`dynamics`], with its discrete force in [`discrete`]), and on
//! the Downer & Park moving grid: deployment, retraction, the ends of
//! travel, release, a tip body and a turning hub (prescribed or free),
//! with the planar core's grid, drive and hub ([`deploy`]). The planar core ([`super::element`],
//! [`super::statics`], [`super::dynamics`]) is untouched by it; the planar
//! element is this one's special case (below).
//!
//! # Kinematics (Simo 1985; Simo & Vu-Quoc 1986)
//!
//! A section at the arc length `s` of the reference rod has the centroid
//! `r(s)` and the orientation `R(s)` in SO(3), whose columns are the
//! section's axes (1 along the rod, 2 and 3 across it). At the root they are
//! the axes x, y, z of `boom_base` (x along the guide, y up, z out of the
//! plane). The material strains are
//!
//! ```text
//!   Gamma = R^T r' - e1        (stretch, shear along 2, shear along 3)
//!   K     = axial(R^T R')      (twist, curvature about 2, curvature about 3)
//! ```
//!
//! and both are invariant under a superposed rigid motion `r -> Q r + c`,
//! `R -> Q R` (Simo 1985, Eq. 2.11). For a linear elastic section
//! `n = R C Gamma`, `m = R D K` with `C = diag(EA, GA_y, GA_z)` and `D =
//! diag(GJ, EI_y, EI_z)`, and the strain energy per length is `(Gamma^T C
//! Gamma + K^T D K) / 2`.
//!
//! Rotations are unit quaternions ([`rotation`]); a Newton increment
//! `dtheta` (a spatial rotation vector) updates `R -> exp(dtheta) R` through
//! the exponential map, never through Euler angles.
//!
//! # The element: objective interpolation, one-point integration
//!
//! Interpolating rotation vectors between the nodes makes the strains change
//! under a rigid rotation and depend on the path of the iteration (Crisfield
//! & Jelenic 1999, Proc. R. Soc. A 455, 1125-1147). Following them, the
//! rotation field of an element of reference length `l` between nodes a and
//! b interpolates the *relative* rotation:
//!
//! ```text
//!   R(s) = R_a exp((s/l) psi),    psi = log(R_a^T R_b)   (|psi| <= pi)
//! ```
//!
//! and the centroid linearly. Then `R^T R' = [psi]x / l` exactly, so `K =
//! psi / l` is constant over the element, and at the single integration
//! point `s = l/2`, with `R_m = R_a exp(psi / 2)` and the chord `d = r_b -
//! r_a`,
//!
//! ```text
//!   Gamma = R_m^T d / l - e1,     K = psi / l,
//!   W     = l/2 (Gamma^T C Gamma + K^T D K).
//! ```
//!
//! One-point integration keeps the element free of shear locking, as in the
//! planar element. Under `R_a, R_b -> Q R_a, Q R_b`, `d -> Q d` the relative
//! rotation `R_a^T R_b` is unchanged, hence `psi` and `K`, and `R_m -> Q
//! R_m`, hence `Gamma`: the strains are objective for rotations of any size
//! (also beyond pi, where a rotation vector would wrap), and they depend on
//! the nodal values only, not on the iteration's path. In quaternions
//! (`q_ab = q_a* q_b` with its scalar made `>= 0`), `exp(psi/2)` is the
//! square root `(1 + w, v) / sqrt(2 (1 + w))` and `psi = 2 F(|v|^2/w^2) v /
//! w` with `F(u) = atan(sqrt u)/sqrt u`, smooth at the straight element
//! ([`rotation::Quat::log`]).
//!
//! **The planar case.** With all rotations about z by angles `theta_a`,
//! `theta_b` (`|theta_b - theta_a| < pi`), `psi = (theta_b - theta_a) e3`
//! and `R_m` is the rotation by `(theta_a + theta_b)/2`: exactly the strains
//! of the planar element ([`super::element`]), so the spatial element under
//! in-plane loads is the planar one, up to round-off
//! (`tests/spatial_statics.rs` measures it).
//!
//! # Internal force and consistent tangent
//!
//! With the variations `r -> r + du`, `R -> exp(dtheta) R` at both nodes,
//! the internal force is the gradient `g` of `W` in these 12 variables
//! (`dW = g . (du_a, dtheta_a, du_b, dtheta_b)`), the nodal moments being
//! spatial (conjugate to spatial rotation vectors), so a dead tip moment
//! enters the residual `g - f` as it is. Newton needs the derivative of `g`
//! along the update, `D g [dx] = d/deps g(exp(eps dtheta) R, r + eps du)`.
//! This is not the Hessian `H` of `W(exp(theta) R, r + u)` at zero:
//! `exp(theta + eps dtheta) = exp(theta + eps/2 dtheta x theta + O(eps^2))
//! exp(eps dtheta)` to first order in `theta` (Baker-Campbell-Hausdorff), so
//! `H dx = D g [dx] - 1/2 dtheta x g_theta` and
//!
//! ```text
//!   K_T = H + diag(0, -1/2 [g_theta_a]x, 0, -1/2 [g_theta_b]x)
//! ```
//!
//! (`[a]x b = a x b`). `H` is symmetric; the correction is skew and
//! vanishes with the nodal moments: at an equilibrium the symmetric part of
//! the assembled tangent is `H`, whose inertia ([`linalg`]) decides
//! stability (the dead moment does no work of second order in these
//! variables).
//!
//! **How `g` and `H` are computed.** In closed form ([`element`], its
//! Eqs. E1-E10: the inverse tangent operator of the relative rotation
//! composed with the half rotation is the symmetric `S = rho I + kappa psi
//! psi^T`, and the midpoint frame turns by `(I + \[tau\]x) dtheta_a / 2 + (I
//! - \[tau\]x) dtheta_b / 2` with `tau = tan(phi/4) n`), assembled from 3x3
//! blocks. The energy is also written once generic over the scalar and
//! evaluated in second-order jets in the nine variables that matter
//! (`jet`, test builds only): the tests hold the closed form to it to
//! round-off at random states, and near `pi`, where the jet loses digits,
//! to Richardson-extrapolated central differences. Measured
//! (`benches/spatial_step.rs`, callgrind): the element alone went from
//! 68,700 to 3,700 instructions; the whole time step ([`dynamics`]) costs
//! 16,376 instructions per element and Newton iteration (24 elements,
//! undamped; 16,470 before its energy change was formed from the strain
//! increments, (D6') of [`dynamics`], and its element matrices added
//! without copies) against the planar core's 1,952: 8.4 times (9.3 before
//! the projection's kernel and the block solve were rewritten, 16 with the
//! projection of the discrete gradient in dual numbers, 53 with the jet's
//! element), 22,446 (11.5 times) damped, with the damping's projection in
//! closed form too ([`discrete`], K1-K3). Issue 21's bound of 3 is not
//! reached: the block solve (3,074) and the element's force and tangent
//! (3,654) alone exceed it (the measured break-down is in [`discrete`]).
//! One deploying step of the STEM boom at 1,000 elements, h = 1 ms, is
//! about 11.6 times too long for real time (figures in [`discrete`]). The
//! unit tests check `g` against central differences of `W` and `K_T`
//! against central differences of `g` along `exp(eps dtheta) R`.
//!
//! # Static solve
//!
//! [`solve_spatial_static`]: the root node clamped (position 0, rotation the
//! identity), gravity lumped at the nodes (`m g l/2` per element end, as in
//! the planar solve), a dead tip force and a dead tip moment; Newton with
//! the planar solve's adaptive load stepping on the block-tridiagonal system
//! of 6x6 blocks ([`linalg`]); the number of negative eigenvalues of the
//! symmetric tangent reported with the solution. An unstable solution is
//! left along its direction of negative curvature to a stable equilibrium,
//! as the planar solve does ([`statics`]: lateral-torsional buckling and
//! Greenhill's self-weight buckling in its tests).
//!
//! # What the rod does not cover
//!
//! Open thin-walled sections (STEM booms, tape springs) warp under torsion
//! and flatten; the rod with an equivalent `GJ` and `EI` is the usual first
//! model, Vlasov warping and shell models are beyond it.

pub mod deploy;
pub(crate) mod discrete;
pub mod dynamics;
pub(crate) mod element;
pub(crate) mod jet;
pub(crate) mod linalg;
pub mod model;
pub mod params;
pub(crate) mod rotation;
pub mod statics;

pub use deploy::{
    SpatialDeployStepInfo, SpatialDeployment, SpatialDeploymentProblem, SpatialGuideReaction,
};
pub use dynamics::{
    SpatialDynamicsError, SpatialDynamicsProblem, SpatialEnergies, SpatialNodeState, SpatialRod,
    SpatialRoot, SpatialStepInfo, MAX_STEP_CUTS, RESIDUAL_HISTORY,
};
pub use element::{SectionStrains, SpatialSection};
pub use model::{check_spatial_support, check_spatial_tip, Model, SpatialSimulation};
pub use params::{SpatialBeamParams, SpatialParams, SPATIAL_BEAM_KEYS};
pub use statics::{
    solve_spatial_static, SpatialElementForces, SpatialLoad, SpatialNodePose, SpatialStaticError,
    SpatialStaticProblem, SpatialStaticSolution, SpatialUnstableEquilibrium,
};
