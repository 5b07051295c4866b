//! The scalar trait the element's energy is written in, and second-order
//! jets in nine variables: a value with its exact gradient and Hessian,
//! carried through every arithmetic operation (forward-mode automatic
//! differentiation of second order, written out by hand).
//!
//! The element's energy is written once, generic over [`Real`]; evaluated
//! in `f64` it gives strains and energy, in the first-order duals of
//! [`super::discrete`] their derivatives, and evaluated in `Jet` seeded
//! with the nine independent increments of an element (the chord and the
//! two nodal rotation vectors) the internal force and the tangent
//! stiffness exact to round-off. The step and the static solve use the
//! closed form of [`super::element`] (thirty times cheaper); the jet is
//! built for the tests only, as that closed form's oracle.

use std::ops::{Add, Div, Mul, Neg, Sub};

/// The number of independent variables of a `Jet`.
#[cfg(test)]
pub(crate) const VARS: usize = 9;

/// The scalar operations the element's energy needs.
pub(crate) trait Real:
    Copy
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + Neg<Output = Self>
    + Add<f64, Output = Self>
    + Mul<f64, Output = Self>
{
    fn constant(v: f64) -> Self;
    /// The value (the jet without its derivatives).
    fn value(&self) -> f64;
    fn sqrt(self) -> Self;
    /// `F(u) = atan(sqrt(u)) / sqrt(u)` for `u >= 0` (`F(0) = 1`), the
    /// smooth function of `u = tan^2(phi)` that the logarithm of a unit
    /// quaternion needs (`phi = F(u) tan(phi)`).
    fn atan_sqrt_ratio(self) -> Self;
}

/// `F(u) = atan(sqrt u)/sqrt u` and its first two derivatives.
pub(crate) fn atan_sqrt_ratio_derivatives(u: f64) -> (f64, f64, f64) {
    if u < 1e-2 {
        atan_sqrt_ratio_series(u)
    } else {
        atan_sqrt_ratio_closed(u)
    }
}

/// The alternating series `F = sum (-u)^k / (2k + 1)` and its derivatives,
/// for `u < 1e-2`: truncation error below `u^9 / 19 < 1e-19`.
fn atan_sqrt_ratio_series(u: f64) -> (f64, f64, f64) {
    let (mut f, mut f1, mut f2) = (0.0, 0.0, 0.0);
    for k in (0..9).rev() {
        let sign = if k % 2 == 0 { 1.0 } else { -1.0 };
        let kf = k as f64;
        f = f * u + sign / (2.0 * kf + 1.0);
        if k >= 1 {
            f1 = f1 * u + sign * kf / (2.0 * kf + 1.0);
        }
        if k >= 2 {
            f2 = f2 * u + sign * kf * (kf - 1.0) / (2.0 * kf + 1.0);
        }
    }
    (f, f1, f2)
}

/// `F`, `F' = (1/(1+u) - F) / (2u)` and `F'' = -(1/(1+u)^2 + 3 F') / (2u)`
/// in closed form (they lose digits as `u -> 0`: about `eps / u`).
fn atan_sqrt_ratio_closed(u: f64) -> (f64, f64, f64) {
    let x = u.sqrt();
    let f = x.atan() / x;
    let f1 = (1.0 / (1.0 + u) - f) / (2.0 * u);
    let f2 = -(1.0 / ((1.0 + u) * (1.0 + u)) + 3.0 * f1) / (2.0 * u);
    (f, f1, f2)
}

impl Real for f64 {
    #[inline(always)]
    fn constant(v: f64) -> Self {
        v
    }
    #[inline(always)]
    fn value(&self) -> f64 {
        *self
    }
    #[inline(always)]
    fn sqrt(self) -> Self {
        f64::sqrt(self)
    }
    #[inline(always)]
    fn atan_sqrt_ratio(self) -> Self {
        if self < 1e-2 {
            atan_sqrt_ratio_derivatives(self).0
        } else {
            let x = f64::sqrt(self);
            x.atan() / x
        }
    }
}

/// A value with its gradient and (symmetric) Hessian in [`VARS`] variables.
/// Only the upper triangle of `h` (`h[i][j]`, `j >= i`) is carried: every
/// operation is symmetric in `i, j`, so the lower one is never formed (it
/// stays zero); [`Jet::hessian`] reads the full matrix.
#[cfg(test)]
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Jet {
    pub v: f64,
    pub g: [f64; VARS],
    pub h: [[f64; VARS]; VARS],
}

#[cfg(test)]
impl Jet {
    /// The variable number `i` at the value `v`.
    pub fn variable(i: usize, v: f64) -> Self {
        let mut jet = Self::constant(v);
        jet.g[i] = 1.0;
        jet
    }

    /// The Hessian entry `(i, j)` from the upper triangle.
    pub fn hessian(&self, i: usize, j: usize) -> f64 {
        if j >= i {
            self.h[i][j]
        } else {
            self.h[j][i]
        }
    }

    /// `f(self)` given `f`, `f'`, `f''` at `self.v` (the chain rule).
    #[inline(always)]
    fn map(self, f0: f64, f1: f64, f2: f64) -> Self {
        let mut out = Self::constant(f0);
        for i in 0..VARS {
            out.g[i] = f1 * self.g[i];
            for j in i..VARS {
                out.h[i][j] = f1 * self.h[i][j] + f2 * self.g[i] * self.g[j];
            }
        }
        out
    }

    fn recip(self) -> Self {
        let r = 1.0 / self.v;
        self.map(r, -r * r, 2.0 * r * r * r)
    }
}

#[cfg(test)]
impl Real for Jet {
    #[inline(always)]
    fn constant(v: f64) -> Self {
        Self {
            v,
            g: [0.0; VARS],
            h: [[0.0; VARS]; VARS],
        }
    }
    #[inline(always)]
    fn value(&self) -> f64 {
        self.v
    }
    fn sqrt(self) -> Self {
        let s = self.v.sqrt();
        self.map(s, 0.5 / s, -0.25 / (s * self.v))
    }
    fn atan_sqrt_ratio(self) -> Self {
        let (f0, f1, f2) = atan_sqrt_ratio_derivatives(self.v);
        self.map(f0, f1, f2)
    }
}

/// The operations a forward-mode number `$t` (with a value `v`) derives
/// from its own `+`, `*`, `* f64` and `recip`: `a - b = a + (-b)`, `-a =
/// a * -1`, `a / b = recip(b) * a`, and `a + c` moving the value only
/// (each the same bits as the direct evaluation: negation is exact).
#[cfg(test)]
macro_rules! derived_ops {
    ($t:ty) => {
        impl std::ops::Sub for $t {
            type Output = Self;
            #[inline(always)]
            fn sub(self, b: Self) -> Self {
                self + (-b)
            }
        }

        impl std::ops::Neg for $t {
            type Output = Self;
            #[inline(always)]
            fn neg(self) -> Self {
                self * -1.0
            }
        }

        impl std::ops::Div for $t {
            type Output = Self;
            #[inline(always)]
            fn div(self, b: Self) -> Self {
                std::ops::Mul::mul(b.recip(), self)
            }
        }

        impl std::ops::Add<f64> for $t {
            type Output = Self;
            #[inline(always)]
            fn add(mut self, b: f64) -> Self {
                self.v += b;
                self
            }
        }
    };
}
#[cfg(test)]
pub(crate) use derived_ops;

#[cfg(test)]
derived_ops!(Jet);

#[cfg(test)]
impl Add for Jet {
    type Output = Self;
    #[inline(always)]
    fn add(mut self, b: Self) -> Self {
        self.v += b.v;
        for i in 0..VARS {
            self.g[i] += b.g[i];
            for j in i..VARS {
                self.h[i][j] += b.h[i][j];
            }
        }
        self
    }
}

#[cfg(test)]
impl Mul for Jet {
    type Output = Self;
    #[inline(always)]
    fn mul(self, b: Self) -> Self {
        let mut out = Self::constant(self.v * b.v);
        for i in 0..VARS {
            out.g[i] = self.v * b.g[i] + b.v * self.g[i];
            for j in i..VARS {
                out.h[i][j] = self.v * b.h[i][j]
                    + b.v * self.h[i][j]
                    + self.g[i] * b.g[j]
                    + b.g[i] * self.g[j];
            }
        }
        out
    }
}

#[cfg(test)]
impl Mul<f64> for Jet {
    type Output = Self;
    #[inline(always)]
    fn mul(mut self, b: f64) -> Self {
        self.v *= b;
        for i in 0..VARS {
            self.g[i] *= b;
            for j in i..VARS {
                self.h[i][j] *= b;
            }
        }
        self
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The closed forms of `F'` and `F''` agree with central differences of
    /// `F` and of `F'` (O(h^2) with h = 1e-4 u), and the series meets the
    /// closed form at its switch-over point to round-off.
    #[test]
    fn atan_sqrt_ratio_derivatives_match_finite_differences_of_the_closed_form() {
        let f = |u: f64| {
            let x = u.sqrt();
            x.atan() / x
        };
        for u in [0.02, 0.3, 1.0, 7.0, 100.0] {
            let (f0, f1, f2) = atan_sqrt_ratio_derivatives(u);
            let h = 1e-4 * u;
            assert!((f0 - f(u)).abs() < 1e-15);
            assert!((f1 - (f(u + h) - f(u - h)) / (2.0 * h)).abs() < 1e-8 * f1.abs().max(1.0));
            // F'' against central differences of the closed-form F' above.
            let f1_at = |u: f64| (1.0 / (1.0 + u) - f(u)) / (2.0 * u);
            let fd2 = (f1_at(u + h) - f1_at(u - h)) / (2.0 * h);
            assert!(
                (f2 - fd2).abs() < 1e-7 * f2.abs().max(1e-3),
                "{u}: {f2} {fd2}"
            );
        }
        let (a, b) = (atan_sqrt_ratio_series(0.01), atan_sqrt_ratio_closed(0.01));
        // The closed form's cancellation: about eps/u in F', eps/u^2 in F''.
        assert!((a.0 - b.0).abs() < 1e-15, "{a:?} {b:?}");
        assert!((a.1 - b.1).abs() < 1e-13, "{a:?} {b:?}");
        assert!((a.2 - b.2).abs() < 1e-11, "{a:?} {b:?}");
    }

    /// The jet of `x y / sqrt(x)` has the gradient and Hessian of its closed
    /// form `y sqrt(x)`.
    #[test]
    fn jet_products_and_quotients_give_the_exact_hessian() {
        let (x, y) = (Jet::variable(0, 2.0), Jet::variable(1, 3.0));
        let f = x * y / x.sqrt();
        let s = 2.0f64.sqrt();
        assert!((f.v - 3.0 * s).abs() < 1e-15);
        assert!((f.g[0] - 3.0 / (2.0 * s)).abs() < 1e-15);
        assert!((f.g[1] - s).abs() < 1e-15);
        assert!((f.h[0][0] + 3.0 / (4.0 * 2.0 * s)).abs() < 1e-15);
        assert!((f.h[0][1] - 1.0 / (2.0 * s)).abs() < 1e-15);
        assert_eq!(f.hessian(1, 0), f.h[0][1]);
        assert_eq!(f.h[1][0], 0.0, "the lower triangle is never formed");
        assert_eq!(f.h[1][1], 0.0);
    }
}
