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
//! through 2 pi). The arctangent is [`chord_angle`], fdlibm's `atan`
//! polynomial with a one-division argument reduction, inlined; it agrees
//! with the platform's `atan2` to one ulp (unit test) and costs a fraction
//! of the call. The tangent is returned as the few numbers it is made of
//! ([`ElementTangent`]: `K_dd`, `K_d,theta`, `K_theta theta`), so that the
//! Newton assembly writes its 3x3 blocks directly; the 6x6 matrix is
//! [`ElementTangent::to_matrix`]. Divisions by `l` and `l_c` are
//! multiplications by their reciprocals.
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

/// The part of the strains that needs the long-latency operations (a
/// square root, a division and an arctangent): chord length `l_c` and
/// shear angle `gamma`. Independent across elements, so the Newton assembly
/// computes it for all elements in a pass of its own, where the processor
/// overlaps the elements, before the pass that assembles (see
/// [`super::dynamics`]).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Chord {
    pub length: f64,
    pub shear: f64,
}

/// Chord length and shear angle of the element with nodal values `q`.
#[inline(always)]
pub fn chord(q: &ElementDofs) -> Chord {
    let d = Vector2::new(q[3] - q[0], q[4] - q[1]);
    let theta_m = 0.5 * (q[2] + q[5]);
    // Shear angle from the section normal b1 = (cos, sin) of theta_m to the
    // chord, reduced to (-pi, pi]: the chord angle minus theta_m, wrapped.
    // This equals atan2(b1 x d, b1 . d) up to the round-off of theta_m
    // itself, without its sine and cosine.
    Chord {
        length: d.norm(),
        shear: wrap_angle(chord_angle(d.y, d.x) - theta_m),
    }
}

/// Strains of the element with nodal values `q` and reference length `l`.
#[inline(always)]
pub fn convected_strains(q: &ElementDofs, l: f64) -> ConvectedStrains {
    strains_with_chord(q, l, chord(q))
}

/// Strains of the element with nodal values `q`, reference length `l` and
/// `chord = chord(q)`.
#[inline(always)]
pub fn strains_with_chord(q: &ElementDofs, l: f64, chord: Chord) -> ConvectedStrains {
    let d = Vector2::new(q[3] - q[0], q[4] - q[1]);
    let inv_l = 1.0 / l;
    ConvectedStrains {
        membrane: chord.length * inv_l - 1.0,
        shear: chord.shear,
        curvature: (q[5] - q[2]) * inv_l,
        chord_length: chord.length,
        chord_direction: d * (1.0 / chord.length),
    }
}

/// `atan2(y, x)` for finite `x`, `y`, not both zero, within about one unit
/// in the last place of the correctly rounded value (the unit tests compare
/// it with `f64::atan2`).
///
/// The argument is reduced to `t = num / den` in `[0, 1]` (swapping the
/// legs, `atan2 = pi/2 - atan(x/y)` when `|y| > |x|`) and then as in
/// fdlibm's `atan` (FreeBSD msun s_atan.c, also in Rust's `libm`): above
/// `t = 7/16` to `atan(t) = atan(1/2) + atan((2t - 1) / (2 + t))`, above
/// `11/16` to `atan(t) = pi/4 + atan((t - 1) / (t + 1))`, each reduced
/// argument formed from `num` and `den` with a single division. On the
/// remaining `|u| <= 7/16` fdlibm's polynomial is accurate to below one
/// ulp; the constants are split into high and low parts as there. Unlike
/// the platform's `atan2` it needs no call and no branch on the bit
/// pattern, and is inlined into the element loop.
#[inline(always)]
pub fn chord_angle(y: f64, x: f64) -> f64 {
    use std::f64::consts::{FRAC_PI_2, FRAC_PI_4, PI};
    // fdlibm's constants by their bit patterns (s_atan.c, e_atan2.c):
    // atan(1/2) and the low parts of pi/4, pi/2, pi.
    const ATAN_HALF_HI: f64 = f64::from_bits(0x3FDD_AC67_0561_BB4F);
    const ATAN_HALF_LO: f64 = f64::from_bits(0x3C7A_2B7F_222F_65E2);
    const PI_4_LO: f64 = f64::from_bits(0x3C81_A626_3314_5C07);
    const PI_2_LO: f64 = f64::from_bits(0x3C91_A626_3314_5C07);
    const PI_LO: f64 = f64::from_bits(0x3CA1_A626_3314_5C07);
    // aT[0..10]: atan(u) = u - u (aT0 u^2 + aT1 u^4 + ...).
    const AT: [f64; 11] = [
        f64::from_bits(0x3FD5_5555_5555_550D),
        f64::from_bits(0xBFC9_9999_9998_EBC4),
        f64::from_bits(0x3FC2_4924_9200_83FF),
        f64::from_bits(0xBFBC_71C6_FE23_1671),
        f64::from_bits(0x3FB7_45CD_C54C_206E),
        f64::from_bits(0xBFB3_B0F2_AF74_9A6D),
        f64::from_bits(0x3FB1_0D66_A0D0_3D51),
        f64::from_bits(0xBFAD_DE2D_52DE_FD9A),
        f64::from_bits(0x3FA9_7B4B_2476_0DEB),
        f64::from_bits(0xBFA2_B444_2C6A_6C2F),
        f64::from_bits(0x3F90_AD3A_E322_DA11),
    ];
    let (ax, ay) = (x.abs(), y.abs());
    let swap = ay > ax;
    let (num, den) = if swap { (ax, ay) } else { (ay, ax) };
    // Three ranges of t as fdlibm's first three: [0, 7/16] directly,
    // [7/16, 11/16] about t = 1/2, [11/16, 1] about t = 1.
    let (u, hi, lo) = if 16.0 * num <= 7.0 * den {
        (num / den, 0.0, 0.0)
    } else if 16.0 * num <= 11.0 * den {
        (
            (2.0 * num - den) / (2.0 * den + num),
            ATAN_HALF_HI,
            ATAN_HALF_LO,
        )
    } else {
        ((num - den) / (num + den), FRAC_PI_4, PI_4_LO)
    };
    let z = u * u;
    let w = z * z;
    // Odd and even halves of the polynomial, as in fdlibm.
    let s1 = z * (AT[0] + w * (AT[2] + w * (AT[4] + w * (AT[6] + w * (AT[8] + w * AT[10])))));
    let s2 = w * (AT[1] + w * (AT[3] + w * (AT[5] + w * (AT[7] + w * AT[9]))));
    // atan(num / den), in [0, pi/4].
    let mut angle = hi - ((u * (s1 + s2) - lo) - u);
    if swap {
        angle = FRAC_PI_2 - (angle - PI_2_LO);
    }
    if x < 0.0 {
        angle = PI - (angle - PI_LO);
    }
    angle.copysign(y)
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
    strain_energy_of_strains(k, &convected_strains(q, l), l)
}

/// Strain energy of an element of reference length `l` with strains `e`.
#[inline]
pub fn strain_energy_of_strains(k: &SectionStiffness, e: &ConvectedStrains, l: f64) -> f64 {
    0.5 * l
        * (k.axial * e.membrane * e.membrane
            + k.shear * e.shear * e.shear
            + k.bending * e.curvature * e.curvature)
}

/// Internal force `S_u` of the element (gradient of its strain energy).
#[inline(always)]
pub fn internal_force(k: &SectionStiffness, q: &ElementDofs, l: f64) -> ElementDofs {
    internal_force_with_chord(k, q, l, chord(q))
}

/// [`internal_force`] with `chord = chord(q)` already known.
#[inline(always)]
pub fn internal_force_with_chord(
    k: &SectionStiffness,
    q: &ElementDofs,
    l: f64,
    chord: Chord,
) -> ElementDofs {
    internal_force_from_strains(k, &strains_with_chord(q, l, chord), l)
}

#[inline(always)]
fn internal_force_from_strains(k: &SectionStiffness, e: &ConvectedStrains, l: f64) -> ElementDofs {
    let (n, qs, m) = resultants(k, e);
    let a1 = e.chord_direction;
    let a2 = Vector2::new(-a1.y, a1.x);
    let f = a1 * n + a2 * (l * qs * (1.0 / e.chord_length));
    Vector6::new(-f.x, -f.y, -0.5 * l * qs - m, f.x, f.y, -0.5 * l * qs + m)
}

/// The consistent tangent `K_S` of one element in the few numbers that make
/// it up (module docs): with `K_dd`, `K_dt = K_d,theta_a = K_d,theta_b`,
/// `K_tt,same`, `K_tt,cross`, the 3x3 blocks of `K_S` (rows and columns
/// `x, y, theta` of nodes a, b) are
///
/// ```text
///   K_aa = [ K_dd    -K_dt ]   K_ab = [ -K_dd    -K_dt      ]
///          [ -K_dt^T  K_tt,same ]     [  K_dt^T  K_tt,cross ]
///   K_ba = K_ab^T,             K_bb = [ K_dd    K_dt      ]
///                                     [ K_dt^T  K_tt,same ]
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ElementTangent {
    /// `K_dd` (symmetric): `[xx, xy, yy]`.
    pub kdd: [f64; 3],
    /// `K_dt`, the derivative of the force on node b by either rotation.
    pub kdt: Vector2<f64>,
    pub ktt_same: f64,
    pub ktt_cross: f64,
}

impl ElementTangent {
    /// The full 6x6 matrix, dofs `[x_a, y_a, theta_a, x_b, y_b, theta_b]`.
    pub fn to_matrix(&self) -> Matrix6<f64> {
        let [xx, xy, yy] = self.kdd;
        let kdd = Matrix2::new(xx, xy, xy, yy);
        let kdt = self.kdt;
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
        t[(2, 2)] = self.ktt_same;
        t[(5, 5)] = self.ktt_same;
        t[(2, 5)] = self.ktt_cross;
        t[(5, 2)] = self.ktt_cross;
        t
    }
}

/// Internal force and consistent tangent stiffness `K_S`, the tangent as
/// its parts (see [`ElementTangent`]).
#[inline(always)]
pub fn internal_force_and_tangent_parts(
    k: &SectionStiffness,
    q: &ElementDofs,
    l: f64,
) -> (ElementDofs, ElementTangent) {
    internal_force_and_tangent_with_chord(k, q, l, chord(q))
}

/// [`internal_force_and_tangent_parts`] with `chord = chord(q)` already
/// known.
#[inline(always)]
pub fn internal_force_and_tangent_with_chord(
    k: &SectionStiffness,
    q: &ElementDofs,
    l: f64,
    chord: Chord,
) -> (ElementDofs, ElementTangent) {
    let e = strains_with_chord(q, l, chord);
    let force = internal_force_from_strains(k, &e, l);
    let (n, qs, _) = resultants(k, &e);
    let inv_lc = 1.0 / e.chord_length;
    let inv_l = 1.0 / l;
    let a1 = e.chord_direction;
    let a2 = Vector2::new(-a1.y, a1.x);
    // K_dd = EA/l a1 a1^T + c22 a2 a2^T - c12 (a1 a2^T + a2 a1^T).
    let c11 = k.axial * inv_l;
    let c22 = n * inv_lc + l * k.shear * inv_lc * inv_lc;
    let c12 = l * qs * inv_lc * inv_lc;
    let kdd = [
        c11 * a1.x * a1.x + c22 * a2.x * a2.x - c12 * (2.0 * a1.x * a2.x),
        c11 * a1.x * a1.y + c22 * a2.x * a2.y - c12 * (a1.x * a2.y + a2.x * a1.y),
        c11 * a1.y * a1.y + c22 * a2.y * a2.y - c12 * (2.0 * a1.y * a2.y),
    ];
    let tangent = ElementTangent {
        kdd,
        // dF/dtheta_a = dF/dtheta_b (F = f on node b).
        kdt: a2 * (-0.5 * l * k.shear * inv_lc),
        ktt_same: 0.25 * l * k.shear + k.bending * inv_l,
        ktt_cross: 0.25 * l * k.shear - k.bending * inv_l,
    };
    (force, tangent)
}

/// Internal force and consistent tangent stiffness `K_S`.
#[inline]
pub fn internal_force_and_tangent(
    k: &SectionStiffness,
    q: &ElementDofs,
    l: f64,
) -> (ElementDofs, Matrix6<f64>) {
    let (force, tangent) = internal_force_and_tangent_parts(k, q, l);
    (force, tangent.to_matrix())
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

    /// `chord_angle` against the platform's `atan2` (glibc's is correctly
    /// rounded): within 1 ulp of the result over all octants, arguments
    /// over 40 decades, and the axes and diagonals.
    #[test]
    fn chord_angle_is_atan2_to_round_off() {
        let ulp = |v: f64| {
            let a = v.abs();
            f64::from_bits(a.to_bits() + 1) - a
        };
        let mut seed: u64 = 0x9e37_79b9_7f4a_7c15;
        let mut uniform = || {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            (seed >> 11) as f64 / (1u64 << 53) as f64
        };
        let mut cases = Vec::new();
        for _ in 0..200_000 {
            let angle = (2.0 * uniform() - 1.0) * std::f64::consts::PI;
            let radius = 10f64.powf(40.0 * uniform() - 20.0);
            cases.push((radius * angle.sin(), radius * angle.cos()));
        }
        for _ in 0..50_000 {
            let y = (2.0 * uniform() - 1.0) * 10f64.powf(6.0 * uniform() - 3.0);
            let x = (2.0 * uniform() - 1.0) * 10f64.powf(6.0 * uniform() - 3.0);
            cases.push((y, x));
        }
        for (y, x) in [
            (0.0, 1.0),
            (-0.0, 1.0),
            (0.0, -1.0),
            (-0.0, -1.0),
            (1.0, 0.0),
            (-1.0, 0.0),
            (1.0, 1.0),
            (-1.0, -1.0),
            (1.0, -1.0),
            (1e-300, 1.0),
            (1.0, 1e-300),
            (7.0, 16.0),
            (11.0, 16.0),
            (16.0, 11.0),
        ] {
            cases.push((y, x));
        }
        let mut worst: f64 = 0.0;
        for (y, x) in cases {
            let (ours, reference) = (chord_angle(y, x), y.atan2(x));
            let error = (ours - reference).abs() / ulp(reference).max(f64::MIN_POSITIVE);
            assert!(
                error <= 1.0,
                "atan2({y:e}, {x:e}): {ours:e} vs {reference:e}"
            );
            assert_eq!(ours.is_sign_negative(), reference.is_sign_negative());
            worst = worst.max(error);
        }
        println!("largest deviation from atan2: {worst} ulp");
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
