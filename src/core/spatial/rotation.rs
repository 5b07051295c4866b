//! Unit quaternions for section rotations, generic over the scalar so that
//! the element's energy can be differentiated through them ([`super::jet`]).
//!
//! `q = (w, v)` with `w = cos(phi/2)`, `v = sin(phi/2) n` is the rotation by
//! `phi` about the unit axis `n`; `q` and `-q` are the same rotation. The
//! product `p q` is the rotation `R_p R_q`; `q v q*` rotates the vector `v`.

use std::ops::Mul;

use super::jet::Real;

/// A 3-vector of any [`Real`] scalar.
pub(crate) type Vec3<T> = [T; 3];

#[inline(always)]
pub(crate) fn cross<T: Real>(a: &Vec3<T>, b: &Vec3<T>) -> Vec3<T> {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

#[inline(always)]
pub(crate) fn dot<T: Real>(a: &Vec3<T>, b: &Vec3<T>) -> T {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

/// A quaternion `w + x i + y j + z k`, unit when it stands for a rotation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Quat<T> {
    pub w: T,
    pub v: Vec3<T>,
}

impl<T: Real> Quat<T> {
    pub fn identity() -> Self {
        Self {
            w: T::constant(1.0),
            v: [T::constant(0.0); 3],
        }
    }

    pub fn conj(&self) -> Self {
        Self {
            w: self.w,
            v: [-self.v[0], -self.v[1], -self.v[2]],
        }
    }

    pub fn neg(&self) -> Self {
        Self {
            w: -self.w,
            v: [-self.v[0], -self.v[1], -self.v[2]],
        }
    }

    /// `R a`: `a + 2 w (v x a) + 2 v x (v x a)`.
    pub fn rotate(&self, a: &Vec3<T>) -> Vec3<T> {
        let t = cross(&self.v, a);
        let t = [t[0] * 2.0, t[1] * 2.0, t[2] * 2.0];
        let u = cross(&self.v, &t);
        [
            a[0] + self.w * t[0] + u[0],
            a[1] + self.w * t[1] + u[1],
            a[2] + self.w * t[2] + u[2],
        ]
    }

    /// `R^T a`.
    pub fn rotate_back(&self, a: &Vec3<T>) -> Vec3<T> {
        self.conj().rotate(a)
    }

    /// The same rotation with `w >= 0` (the representative whose angle is at
    /// most pi).
    pub fn with_positive_scalar(&self) -> Self {
        if self.w.value() < 0.0 {
            self.neg()
        } else {
            *self
        }
    }

    /// The rotation halfway from the identity to this one, `exp(log(R)/2)`,
    /// for `w >= 0`: `(1 + w, v) / sqrt(2 (1 + w))` (no trigonometry).
    pub fn half(&self) -> Self {
        let s = ((self.w + 1.0) * 2.0).sqrt();
        Self {
            w: (self.w + 1.0) / s,
            v: [self.v[0] / s, self.v[1] / s, self.v[2] / s],
        }
    }

    /// The rotation vector `psi = log(R)` (angle times axis, angle at most
    /// pi) for `w > 0`: with the half angle `phi`, `tan(phi) = |v| / w` and
    /// `psi = 2 phi v / |v| = 2 F(|v|^2 / w^2) v / w`, `F(u) =
    /// atan(sqrt u)/sqrt u` smooth at `u = 0`, so the straight element
    /// (`v = 0`) needs no special case.
    pub fn log(&self) -> Vec3<T> {
        let u = dot(&self.v, &self.v) / (self.w * self.w);
        let h = u.atan_sqrt_ratio() * 2.0 / self.w;
        [self.v[0] * h, self.v[1] * h, self.v[2] * h]
    }
}

impl<T: Real> Mul for Quat<T> {
    type Output = Self;
    /// The Hamilton product, `R_self R_b`.
    fn mul(self, b: Self) -> Self {
        let c = cross(&self.v, &b.v);
        Self {
            w: self.w * b.w - dot(&self.v, &b.v),
            v: [
                self.w * b.v[0] + b.w * self.v[0] + c[0],
                self.w * b.v[1] + b.w * self.v[1] + c[1],
                self.w * b.v[2] + b.w * self.v[2] + c[2],
            ],
        }
    }
}

impl Quat<f64> {
    /// `exp(psi)`, the rotation by `|psi|` about `psi / |psi|`.
    pub fn exp(psi: &[f64; 3]) -> Self {
        let angle = dot(psi, psi).sqrt();
        let half = 0.5 * angle;
        // sin(half)/angle, by its series where the division would lose digits.
        let s = if angle < 1e-4 {
            0.5 * (1.0 - half * half / 6.0)
        } else {
            half.sin() / angle
        };
        Self {
            w: half.cos(),
            v: [psi[0] * s, psi[1] * s, psi[2] * s],
        }
    }

    /// The Cayley rotation `cay(tau) = (I - [tau]x/2)^-1 (I + [tau]x/2)`, the
    /// rotation by `2 atan(|tau|/2)` about `tau / |tau|`: the quaternion
    /// `(1, tau/2) / sqrt(1 + |tau|^2/4)` (no trigonometry). It is the
    /// rotation increment of the time step ([`super::dynamics`]): for a
    /// rigid rotation `x2 = cay(tau) x1`, exactly `x2 - x1 = tau x (x1 +
    /// x2)/2`.
    pub fn cayley(tau: &[f64; 3]) -> Self {
        let s = 1.0 / (1.0 + 0.25 * dot(tau, tau)).sqrt();
        Self {
            w: s,
            v: [0.5 * s * tau[0], 0.5 * s * tau[1], 0.5 * s * tau[2]],
        }
    }

    /// The rotation as a matrix (columns: the rotated axes), `I + 2 w [v]x
    /// + 2 [v]x^2` of a unit quaternion, written out.
    pub fn matrix(&self) -> nalgebra::Matrix3<f64> {
        let (w, [x, y, z]) = (self.w, self.v);
        let (x2, y2, z2) = (2.0 * x, 2.0 * y, 2.0 * z);
        let (xx, yy, zz) = (x * x2, y * y2, z * z2);
        let (xy, xz, yz) = (x * y2, x * z2, y * z2);
        let (wx, wy, wz) = (w * x2, w * y2, w * z2);
        nalgebra::Matrix3::new(
            1.0 - yy - zz,
            xy - wz,
            xz + wy,
            xy + wz,
            1.0 - xx - zz,
            yz - wx,
            xz - wy,
            yz + wx,
            1.0 - xx - yy,
        )
    }

    pub fn normalized(&self) -> Self {
        let n = (self.w * self.w + dot(&self.v, &self.v)).sqrt();
        Self {
            w: self.w / n,
            v: [self.v[0] / n, self.v[1] / n, self.v[2] / n],
        }
    }

    /// As `[w, x, y, z]`.
    pub fn to_array(self) -> [f64; 4] {
        [self.w, self.v[0], self.v[1], self.v[2]]
    }
}

/// The spatial angular variation of `cay(tau)` per variation of `tau`:
/// `dcay(tau) cay(tau)^T = [A dtau]x` with `A = (I + [tau]x/2) / (1 +
/// |tau|^2/4)` (from the quaternion `(1, tau/2)/sqrt(1 + |tau|^2/4)`:
/// `omega = 2 vec(dq q*)`).
pub(crate) fn cayley_spatial_differential(tau: &[f64; 3]) -> nalgebra::Matrix3<f64> {
    let s = 1.0 / (1.0 + 0.25 * dot(tau, tau));
    let h = 0.5 * s;
    nalgebra::Matrix3::new(
        s,
        -h * tau[2],
        h * tau[1],
        h * tau[2],
        s,
        -h * tau[0],
        -h * tau[1],
        h * tau[0],
        s,
    )
}

/// `exp(theta)` to second order in a rotation vector `theta` whose value is
/// zero: `(1 - |theta|^2 / 8, theta / 2)`. Exact for a `super::jet::Jet`
/// seeded at zero, which keeps no term beyond the second (the tests' oracle).
#[cfg(test)]
pub(crate) fn exp_at_zero<T: Real>(theta: &Vec3<T>) -> Quat<T> {
    Quat {
        w: T::constant(1.0) - dot(theta, theta) * 0.125,
        v: [theta[0] * 0.5, theta[1] * 0.5, theta[2] * 0.5],
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn log_inverts_exp_for_angles_up_to_nearly_pi() {
        for psi in [
            [0.0, 0.0, 0.0],
            [1e-9, -2e-9, 3e-9],
            [0.3, -0.2, 0.1],
            [1.0, 2.0, -0.5],
            [0.0, 0.0, 3.1],
        ] {
            let back = Quat::exp(&psi).with_positive_scalar().log();
            for k in 0..3 {
                assert!(
                    (back[k] - psi[k]).abs() < 4e-15 * (1.0 + psi[k].abs()),
                    "{psi:?} {back:?}"
                );
            }
        }
    }

    /// `cay(tau)` rotates by `2 atan(|tau|/2)`, satisfies the midpoint
    /// identity `x2 - x1 = tau x (x1 + x2)/2`, and its differential matches
    /// central differences of the quaternion (O(eps^2)).
    #[test]
    fn cayley_rotation_its_midpoint_identity_and_its_differential() {
        let tau = [0.8, -1.7, 0.4];
        let q = Quat::cayley(&tau);
        let angle = 2.0 * (0.5 * dot(&tau, &tau).sqrt()).atan();
        let e = Quat::exp(&[0, 1, 2].map(|k| tau[k] * angle / dot(&tau, &tau).sqrt()));
        assert!((q.w - e.w).abs() < 1e-15);
        let x1 = [0.3, 2.0, -1.1];
        let x2 = q.rotate(&x1);
        let c = cross(&tau, &[0, 1, 2].map(|k| 0.5 * (x1[k] + x2[k])));
        for k in 0..3 {
            assert!((x2[k] - x1[k] - c[k]).abs() < 1e-15, "{k}");
        }
        let a = cayley_spatial_differential(&tau);
        let eps = 1e-6;
        for j in 0..3 {
            let mut tp = tau;
            let mut tm = tau;
            tp[j] += eps;
            tm[j] -= eps;
            let (qp, qm) = (Quat::cayley(&tp), Quat::cayley(&tm));
            // omega = 2 vec(dq q*), dq by central differences.
            let dq = Quat {
                w: (qp.w - qm.w) / (2.0 * eps),
                v: [0, 1, 2].map(|k| (qp.v[k] - qm.v[k]) / (2.0 * eps)),
            };
            let omega = (dq * q.conj()).v.map(|x| 2.0 * x);
            for i in 0..3 {
                assert!((omega[i] - a[(i, j)]).abs() < 1e-9, "{i} {j}");
            }
        }
    }

    /// The written-out matrix rotates as the quaternion does, and is
    /// orthogonal with determinant 1, to round-off.
    #[test]
    fn matrix_agrees_with_the_quaternion_rotation() {
        for psi in [
            [0.0, 0.0, 0.0],
            [0.7, -1.1, 0.4],
            [0.0, 3.1, 0.0],
            [-2.0, 1.0, 2.5],
        ] {
            let q = Quat::exp(&psi);
            let m = q.matrix();
            let a = [0.3, -1.2, 2.0];
            let b = m * nalgebra::Vector3::from(a);
            let c = q.rotate(&a);
            for k in 0..3 {
                assert!((b[k] - c[k]).abs() < 1e-15 * 4.0, "{psi:?}");
            }
            assert!((m.transpose() * m - nalgebra::Matrix3::identity()).amax() < 1e-15);
            assert!((m.determinant() - 1.0).abs() < 1e-15);
        }
    }

    #[test]
    fn half_rotation_squared_is_the_rotation() {
        let q = Quat::exp(&[0.7, -1.1, 0.4]);
        let h = q.half();
        let hh = h * h;
        assert!((hh.w - q.w).abs() < 1e-15);
        for k in 0..3 {
            assert!((hh.v[k] - q.v[k]).abs() < 1e-15);
        }
    }
}
