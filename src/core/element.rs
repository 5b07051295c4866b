//! The two-node constant-strain beam element in its convected frame.
//!
//! The paper computes the internal force `S_u` (Eq. 37) with incremental
//! strains in a convected frame whose axis `a1` lies along the element chord,
//! and defers the details to Refs. 29-31. We use the *total* form of the same
//! element, which for an elastic material gives the same stress resultants
//! without the stress-rate bookkeeping of Eqs. (20)-(21):
//!
//! With nodes a, b at positions `r_a`, `r_b`, rotations `theta_a`, `theta_b`
//! and reference (phantom) element length `l`, let `d = r_b - r_a`,
//! `l_c = |d|`, `a1 = d / l_c`, `a2 = e3 x a1`, `beta` the chord angle and
//! `theta_m = (theta_a + theta_b) / 2` the cross-section angle at the single
//! integration point. The convected strains are
//!
//! ```text
//!   eps   = l_c / l - 1                  (membrane, along a1)
//!   gamma = beta - theta_m               (transverse shear: a1 vs the section normal)
//!   kappa = (theta_b - theta_a) / l      (bending)
//! ```
//!
//! (the element's transverse displacement in its own chord frame is zero at
//! both nodes, so the shear strain is minus the mean section rotation relative
//! to the chord). The resultants are `N = EA eps`, `Q = GA gamma`,
//! `M = EI kappa` (Eq. 19 integrated for an elastic material) and the strain
//! energy, one-point integrated, `U = l/2 (EA eps^2 + GA gamma^2 + EI kappa^2)`.
//!
//! `S_u = dU/dq` follows from `d l_c / d d = a1`, `d beta / d d = a2 / l_c`:
//!
//! ```text
//!   f_b = -f_a = N a1 + (l / l_c) Q a2
//!   m_a = -l Q / 2 - M,   m_b = -l Q / 2 + M
//! ```
//!
//! and the consistent tangent `K_S = d S_u / d q` (needed in Eq. 46) from
//! `d a1 / d d = a2 a2^T / l_c`, `d (a2 / l_c) / d d = -(a1 a2^T + a2 a1^T) / l_c^2`:
//!
//! ```text
//!   K_dd = EA/l a1 a1^T + (N / l_c + l GA / l_c^2) a2 a2^T - l Q / l_c^2 (a1 a2^T + a2 a1^T)
//!   K_d,theta_a = K_d,theta_b = -(l GA / (2 l_c)) a2
//!   K_theta_a theta_a = K_theta_b theta_b = l GA / 4 + EI / l,  K_theta_a theta_b = l GA / 4 - EI / l
//! ```
//!
//! The shear angle is `atan2(b1 x d, b1 . d)`, computed as the chord angle
//! `atan2(d_y, d_x)` minus `theta_m` reduced to `(-pi, pi]` (one arctangent,
//! no sine and cosine), so that it stays continuous through any number of
//! full turns of the section (the static full-circle test rolls the beam
//! through 2 pi).
//!
//! One-point reduced integration makes the element free of shear locking,
//! and the strains are invariant to rigid motions by construction, which is
//! what the paper asks of its incremental scheme.

use nalgebra::{Matrix2, Matrix6, Vector2, Vector6};

use super::params::BeamParams;

/// Section stiffnesses of a uniform beam.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SectionStiffness {
    pub axial: f64,
    pub shear: f64,
    pub bending: f64,
}

impl From<&BeamParams> for SectionStiffness {
    fn from(b: &BeamParams) -> Self {
        Self {
            axial: b.axial_stiffness,
            shear: b.shear_stiffness,
            bending: b.bending_stiffness,
        }
    }
}

/// Nodal state of one element: `[x_a, y_a, theta_a, x_b, y_b, theta_b]`.
pub type ElementDofs = Vector6<f64>;

/// Convected strains of one element.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ConvectedStrains {
    pub membrane: f64,
    pub shear: f64,
    pub curvature: f64,
    /// Chord length l_c.
    pub chord_length: f64,
    /// Unit chord direction a1.
    pub chord_direction: Vector2<f64>,
}

/// Strains of the element with nodal values `q` and reference length `l`.
#[inline]
pub fn convected_strains(q: &ElementDofs, l: f64) -> ConvectedStrains {
    let d = Vector2::new(q[3] - q[0], q[4] - q[1]);
    let chord_length = d.norm();
    let theta_m = 0.5 * (q[2] + q[5]);
    // Shear angle from the section normal b1 = (cos, sin) of theta_m to the
    // chord, reduced to (-pi, pi]: the chord angle minus theta_m, wrapped.
    // This equals atan2(b1 x d, b1 . d) up to the round-off of theta_m
    // itself, without its sine and cosine.
    let shear = wrap_angle(d.y.atan2(d.x) - theta_m);
    ConvectedStrains {
        membrane: chord_length / l - 1.0,
        shear,
        curvature: (q[5] - q[2]) / l,
        chord_length,
        chord_direction: d / chord_length,
    }
}

/// `angle` reduced to `(-pi, pi]` by whole turns.
#[inline]
fn wrap_angle(angle: f64) -> f64 {
    use std::f64::consts::{PI, TAU};
    if angle > PI || angle <= -PI {
        let wrapped = angle - TAU * (angle / TAU).round();
        // `round` may leave the value one turn off at the interval ends.
        if wrapped > PI {
            wrapped - TAU
        } else if wrapped <= -PI {
            wrapped + TAU
        } else {
            wrapped
        }
    } else {
        angle
    }
}

/// Stress resultants (N, Q, M) from strains.
#[inline]
pub fn resultants(k: &SectionStiffness, e: &ConvectedStrains) -> (f64, f64, f64) {
    (
        k.axial * e.membrane,
        k.shear * e.shear,
        k.bending * e.curvature,
    )
}

/// Strain energy of the element.
#[inline]
pub fn strain_energy(k: &SectionStiffness, q: &ElementDofs, l: f64) -> f64 {
    let e = convected_strains(q, l);
    0.5 * l
        * (k.axial * e.membrane * e.membrane
            + k.shear * e.shear * e.shear
            + k.bending * e.curvature * e.curvature)
}

/// Internal force `S_u` of the element (gradient of its strain energy).
#[inline]
pub fn internal_force(k: &SectionStiffness, q: &ElementDofs, l: f64) -> ElementDofs {
    let e = convected_strains(q, l);
    let (n, qs, m) = resultants(k, &e);
    let a1 = e.chord_direction;
    let a2 = Vector2::new(-a1.y, a1.x);
    let f = a1 * n + a2 * (l * qs / e.chord_length);
    Vector6::new(-f.x, -f.y, -0.5 * l * qs - m, f.x, f.y, -0.5 * l * qs + m)
}

/// Internal force and consistent tangent stiffness `K_S`.
#[inline]
pub fn internal_force_and_tangent(
    k: &SectionStiffness,
    q: &ElementDofs,
    l: f64,
) -> (ElementDofs, Matrix6<f64>) {
    let e = convected_strains(q, l);
    let (n, qs, m) = resultants(k, &e);
    let lc = e.chord_length;
    let a1 = e.chord_direction;
    let a2 = Vector2::new(-a1.y, a1.x);
    let f = a1 * n + a2 * (l * qs / lc);
    let force = Vector6::new(-f.x, -f.y, -0.5 * l * qs - m, f.x, f.y, -0.5 * l * qs + m);

    let a1a1 = a1 * a1.transpose();
    let a2a2 = a2 * a2.transpose();
    let sym12 = a1 * a2.transpose() + a2 * a1.transpose();
    let kdd: Matrix2<f64> = a1a1 * (k.axial / l) + a2a2 * (n / lc + l * k.shear / (lc * lc))
        - sym12 * (l * qs / (lc * lc));
    let kdt = a2 * (-0.5 * l * k.shear / lc); // dF/dtheta_a = dF/dtheta_b (F = f on node b)
    let ktt_same = 0.25 * l * k.shear + k.bending / l;
    let ktt_cross = 0.25 * l * k.shear - k.bending / l;

    // d = r_b - r_a: translational blocks are [[Kdd, -Kdd], [-Kdd, Kdd]].
    let mut t = Matrix6::zeros();
    for i in 0..2 {
        for j in 0..2 {
            t[(i, j)] = kdd[(i, j)];
            t[(i + 3, j + 3)] = kdd[(i, j)];
            t[(i, j + 3)] = -kdd[(i, j)];
            t[(i + 3, j)] = -kdd[(i, j)];
        }
        // Force on node b depends on theta_a, theta_b through Q: +kdt; node a: -kdt.
        t[(i + 3, 2)] = kdt[i];
        t[(i + 3, 5)] = kdt[i];
        t[(i, 2)] = -kdt[i];
        t[(i, 5)] = -kdt[i];
        // Symmetric counterparts.
        t[(2, i + 3)] = kdt[i];
        t[(5, i + 3)] = kdt[i];
        t[(2, i)] = -kdt[i];
        t[(5, i)] = -kdt[i];
    }
    t[(2, 2)] = ktt_same;
    t[(5, 5)] = ktt_same;
    t[(2, 5)] = ktt_cross;
    t[(5, 2)] = ktt_cross;
    (force, t)
}

#[cfg(test)]
mod tests {
    //! The internal force must be the gradient of the strain energy and the
    //! tangent the gradient of the force: checked against central finite
    //! differences (an oracle independent of the hand derivation) at a
    //! strongly deformed, rotated configuration.
    use super::*;

    fn stiffness() -> SectionStiffness {
        SectionStiffness {
            axial: 900.0,
            shear: 450.0,
            bending: 0.8,
        }
    }

    fn deformed() -> ElementDofs {
        Vector6::new(0.1, -0.2, 2.9, -0.25, 0.83, 3.6)
    }

    #[test]
    fn internal_force_is_energy_gradient() {
        let k = stiffness();
        let q = deformed();
        let l = 1.1;
        let f = internal_force(&k, &q, l);
        for i in 0..6 {
            let h = 1e-6;
            let mut qp = q;
            let mut qm = q;
            qp[i] += h;
            qm[i] -= h;
            let fd = (strain_energy(&k, &qp, l) - strain_energy(&k, &qm, l)) / (2.0 * h);
            assert!(
                (fd - f[i]).abs() < 1e-6 * (1.0 + f[i].abs()),
                "dof {i}: fd {fd} vs {}",
                f[i]
            );
        }
    }

    #[test]
    fn tangent_is_force_gradient() {
        let k = stiffness();
        let q = deformed();
        let l = 1.1;
        let (_, t) = internal_force_and_tangent(&k, &q, l);
        for j in 0..6 {
            let h = 1e-6;
            let mut qp = q;
            let mut qm = q;
            qp[j] += h;
            qm[j] -= h;
            let fd = (internal_force(&k, &qp, l) - internal_force(&k, &qm, l)) / (2.0 * h);
            for i in 0..6 {
                assert!(
                    (fd[i] - t[(i, j)]).abs() < 1e-5 * (1.0 + t[(i, j)].abs()),
                    "K[{i},{j}]: fd {} vs {}",
                    fd[i],
                    t[(i, j)]
                );
            }
        }
    }

    #[test]
    fn rigid_motion_gives_no_force() {
        let k = stiffness();
        let l = 0.7;
        let phi: f64 = 2.3;
        let q = Vector6::new(
            0.4,
            -1.0,
            phi + 4.0 * std::f64::consts::PI,
            0.4 + l * phi.cos(),
            -1.0 + l * phi.sin(),
            phi + 4.0 * std::f64::consts::PI,
        );
        let f = internal_force(&k, &q, l);
        assert!(f.norm() < 1e-10, "{f}");
    }
}
