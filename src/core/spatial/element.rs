//! The two-node spatial Simo-Reissner element with one-point integration:
//! strains, energy, internal force and consistent tangent (the derivation is
//! in the docs of [`super`]).

use nalgebra::{Matrix3, SMatrix, SVector};

use super::jet::{Jet, Real, VARS};
use super::rotation::{exp_at_zero, Quat, Vec3};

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
    fn chord(&self) -> [f64; 3] {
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
    pub force: SVector<f64, 12>,
    pub hessian: SMatrix<f64, 12, 12>,
    pub skew_a: Matrix3<f64>,
    pub skew_b: Matrix3<f64>,
}

impl ElementTangent {
    /// The consistent tangent `H + diag(0, skew_a, 0, skew_b)`.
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
fn half_negative_cross(m: &[f64; 3]) -> Matrix3<f64> {
    Matrix3::new(0.0, m[2], -m[1], -m[2], 0.0, m[0], m[1], -m[0], 0.0) * 0.5
}

/// Internal force, Hessian and consistent tangent of one element, by
/// evaluating its energy in [`Jet`] seeded with the nine increments
/// `(dd, dtheta_a, dtheta_b)`, `dd = dr_b - dr_a`.
pub(crate) fn force_and_tangent(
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
    ElementTangent {
        energy: w.v,
        force,
        hessian,
        skew_a: half_negative_cross(&[w.g[3], w.g[4], w.g[5]]),
        skew_b: half_negative_cross(&[w.g[6], w.g[7], w.g[8]]),
    }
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

    /// A generally deformed element: stretched, sheared, twisted and bent.
    fn deformed() -> ElementState {
        ElementState {
            ra: [0.1, -0.2, 0.05],
            qa: Quat::exp(&[0.3, -0.5, 0.8]),
            rb: [0.35, 0.02, -0.11],
            qb: Quat::exp(&[-0.2, 0.4, 1.6]),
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
            let q = Quat::exp(&psi);
            let rotated = ElementState {
                ra: q.rotate(&s.ra),
                qa: q * s.qa,
                rb: q.rotate(&s.rb),
                qb: q * s.qb,
            };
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
