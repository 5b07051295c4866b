//! The hub that carries the guide (`base`): its prescribed rotation and the
//! pose and velocity it gives the clamped root node.
//!
//! The hub turns about the z axis through the origin. At hub angle `psi`
//! the guide exit is at `r e(psi)`, `e = (cos psi, sin psi)`, and points
//! along `e(psi)`, so the clamped root node has
//!
//! ```text
//!   q_0 = phi(psi) = (r cos psi, r sin psi, psi),
//!   u_0 = phi'(psi) Omega = (-r Omega sin psi, r Omega cos psi, Omega),
//! ```
//!
//! `u_0` being the root's velocity along the grid (the guide's velocity;
//! the material leaving the guide moves at `u_0 + V q'(0)`, the guide's
//! velocity plus the deployment speed along the beam, see
//! [`crate::core::grid`]). Nothing else of the beam model changes: the
//! unknowns are inertial, the internal force is objective, and the kinetic
//! matrices depend on the grid only. The centrifugal and Coriolis forces of
//! the spinning beam are the inertia of the inertial motion; they appear
//! as such only in the rotating frame, where the tests' independent
//! solutions are written.
//!
//! The applied rate follows the commanded rate through
//! `base.max_angular_acceleration` (the drive of [`super::travel`] for the
//! hub), and the angle advances by the trapezoidal rule,
//! `psi_2 = psi_1 + h (Omega_1 + Omega_2) / 2`, the rule of the grid. A
//! `base.spin_up` manoeuvre prescribes both exactly instead.

use std::f64::consts::TAU;

use super::BaseCommandError;
use crate::core::params::{BaseMode, BaseParams, SpinUp};
use crate::core::snapshot::HubSnapshot;

/// The hub's angle [rad] and rate [rad/s].
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub(crate) struct HubState {
    pub angle: f64,
    pub rate: f64,
}

/// The hub's drive.
#[derive(Debug, Clone)]
pub(crate) struct Hub {
    /// Whether the hub moves at all (`base.mode` other than fixed).
    pub moving: bool,
    /// A free hub's moment of inertia [kg m^2]; `None` for a fixed or
    /// prescribed one.
    pub free_inertia: Option<f64>,
    pub radius: f64,
    pub max_rate: f64,
    max_acceleration: f64,
    spin_up: Option<SpinUp>,
}

impl Hub {
    /// The hub of `base` and its state at t = 0.
    pub fn new(base: &BaseParams) -> (Self, HubState) {
        let hub = Self {
            moving: base.mode != BaseMode::Fixed,
            free_inertia: (base.mode == BaseMode::Free).then_some(base.hub_inertia),
            radius: base.hub_radius,
            max_rate: base.max_rate,
            max_acceleration: base.max_angular_acceleration,
            spin_up: base.spin_up,
        };
        let start = HubState {
            angle: 0.0,
            rate: base.initial_rate,
        };
        (hub, start)
    }

    /// The rate commanded at t = 0: the spin-up's final rate, which holds
    /// after the manoeuvre, or the initial rate.
    pub fn initial_command(&self, start: HubState) -> f64 {
        if self.free_inertia.is_some() {
            return 0.0;
        }
        self.spin_up.map_or(start.rate, |s| s.rate)
    }

    /// The hub of a snapshot: in `state`, under `commanded_rate` [rad/s].
    pub fn snapshot(&self, state: HubState, commanded_rate: f64) -> HubSnapshot {
        HubSnapshot {
            turning: self.moving,
            radius: self.radius,
            angle: state.angle,
            rate: state.rate,
            commanded_rate,
        }
    }

    /// Why a hub rate command `rate` is refused, if it is (both models'
    /// rule): the base fixed, the hub free, or `rate` not finite
    /// (`previous`, the command in force, stays).
    pub fn refusal(&self, rate: f64, previous: f64) -> Option<BaseCommandError> {
        if !self.moving {
            Some(BaseCommandError::FixedBase { value: rate })
        } else if self.free_inertia.is_some() {
            Some(BaseCommandError::FreeHub { value: rate })
        } else if !rate.is_finite() {
            Some(BaseCommandError::NotFinite {
                value: rate,
                previous,
            })
        } else {
            None
        }
    }

    /// The largest rate the run is set up for (for its energy scale).
    pub fn design_rate(&self, start: HubState) -> f64 {
        self.initial_command(start).abs().max(start.rate.abs())
    }

    /// A hub turning freely with its rate unchanged (a free hub after the
    /// beam's release: nothing acts on it).
    pub fn coast(start: HubState, h: f64) -> HubState {
        HubState {
            angle: start.angle + h * start.rate,
            rate: start.rate,
        }
    }

    /// The free hub's state at the end of a sub-step whose end angle is
    /// `angle`: the trapezoidal rule gives the rate.
    pub fn free_end(start: HubState, h: f64, angle: f64) -> HubState {
        HubState {
            angle,
            rate: 2.0 * (angle - start.angle) / h - start.rate,
        }
    }

    /// The hub at `t1 + h`, from `start` at `t1` under the command
    /// `commanded` (already within `max_rate`).
    pub fn advance(&self, start: HubState, t1: f64, h: f64, commanded: f64) -> HubState {
        if !self.moving {
            return start;
        }
        if self.free_inertia.is_some() {
            // The guess of a free hub's sub-step (solved in `super`).
            return Self::coast(start, h);
        }
        if let Some(spin) = self.spin_up {
            if t1 < spin.time {
                return spin_up_state(spin, t1 + h);
            }
        }
        let a = self.max_acceleration * h;
        let rate = start.rate + (commanded - start.rate).clamp(-a, a);
        HubState {
            angle: start.angle + 0.5 * h * (start.rate + rate),
            rate,
        }
    }

    /// `phi(psi)`: the pose of the clamped root node.
    pub fn root_pose(&self, s: HubState) -> [f64; 3] {
        if !self.moving {
            return [0.0; 3];
        }
        let (sin, cos) = s.angle.sin_cos();
        [self.radius * cos, self.radius * sin, s.angle]
    }

    /// `u_0 = phi'(psi) Omega`: the velocity of the clamped root node, or
    /// `None` for a fixed base.
    pub fn root_velocity(&self, s: HubState) -> Option<[f64; 3]> {
        if !self.moving {
            return None;
        }
        let (sin, cos) = s.angle.sin_cos();
        Some([
            -self.radius * s.rate * sin,
            self.radius * s.rate * cos,
            s.rate,
        ])
    }
}

/// The spin-up manoeuvre at time `t` (exact).
fn spin_up_state(spin: SpinUp, t: f64) -> HubState {
    let (w, big_t) = (spin.rate, spin.time);
    let k = big_t / TAU;
    if t < big_t {
        let phase = TAU * t / big_t;
        HubState {
            angle: (w / big_t) * (0.5 * t * t + k * k * (phase.cos() - 1.0)),
            rate: (w / big_t) * (t - k * phase.sin()),
        }
    } else {
        // psi(T) = W T / 2 (the cosine term vanishes at t = T).
        HubState {
            angle: 0.5 * w * big_t + w * (t - big_t),
            rate: w,
        }
    }
}

/// `int N_i x dX`, the consistent first moment `M1 x` of node `i` of a
/// straight beam of `n` elements of length `l` whose node `j` stands at
/// `x(j)` (linear along it): `l x_i` inside, `l/6 (2 x_0 + x_1)` and
/// `l/6 (x_{n-1} + 2 x_n)` at the ends. A beam turning rigidly with the
/// hub at the rate `Omega` has the y momenta `p_y = rhoA Omega M1 x`
/// exactly (both models' start).
pub(crate) fn consistent_first_moment(i: usize, n: usize, l: f64, x: impl Fn(usize) -> f64) -> f64 {
    if i == 0 {
        l / 6.0 * (2.0 * x(0) + x(1))
    } else if i == n {
        l / 6.0 * (x(n - 1) + 2.0 * x(n))
    } else {
        l * x(i)
    }
}

/// The secant search for a free hub's end angle `psi_2` over a sub-step,
/// the root of the hub's angular momentum balance `B(psi_2) = J (Omega_2 -
/// Omega_1) + tau(psi_2)` (both models; each evaluation of `B` a solve of
/// the beam with its root at `psi_2`).
#[derive(Debug, Clone, Copy)]
pub(crate) struct FreeHubSecant {
    /// The angle to evaluate the balance at next [rad].
    pub angle: f64,
    slope: f64,
    previous: Option<(f64, f64)>,
    /// `h |Omega_1|` [rad]: with the angle, the scale of the smallest
    /// correction the angle resolves.
    turn: f64,
}

impl FreeHubSecant {
    /// Starts at `psi_1 + h Omega_1` from `start` over a sub-step of `h`
    /// [s], with `last_slope`, the slope the last sub-step ended with, or
    /// (0: none yet) `2 J / h`, the hub's own inertia `inertia` [kg m^2].
    pub fn start(start: HubState, h: f64, inertia: f64, last_slope: f64) -> Self {
        let slope = if last_slope > 0.0 {
            last_slope
        } else {
            2.0 * inertia / h
        };
        Self {
            angle: start.angle + h * start.rate,
            slope,
            previous: None,
            turn: h * start.rate.abs(),
        }
    }

    /// Takes the balance `balance` at [`Self::angle`], accepted below
    /// `allowed`: the slope to keep for the next sub-step if the search
    /// has converged (the balance accepted, or the correction below what
    /// the angle can resolve: the balance is then at the noise of the
    /// solve); else `None`, with the angle moved by the secant step.
    pub fn converged(&mut self, balance: f64, allowed: f64) -> Option<f64> {
        if let Some((angle0, balance0)) = self.previous {
            let secant = (balance - balance0) / (self.angle - angle0);
            if secant.is_finite() && secant != 0.0 {
                self.slope = secant;
            }
        }
        let correction = balance / self.slope;
        if balance.abs() <= allowed
            || correction.abs() <= 64.0 * f64::EPSILON * self.angle.abs().max(self.turn)
        {
            return Some(self.slope);
        }
        self.previous = Some((self.angle, balance));
        self.angle -= correction;
        None
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The spin-up's rate is the derivative of its angle (central
    /// differences), it starts at rest with zero acceleration and joins the
    /// constant rate smoothly.
    #[test]
    fn spin_up_rate_is_the_derivative_of_its_angle() {
        let spin = SpinUp {
            rate: 4.0,
            time: 15.0,
        };
        let d = 1e-5;
        for t in [0.5, 3.0, 7.5, 12.0, 14.9, 15.5, 20.0] {
            let (a, b) = (spin_up_state(spin, t - d), spin_up_state(spin, t + d));
            let rate = (b.angle - a.angle) / (2.0 * d);
            let s = spin_up_state(spin, t);
            assert!(
                (rate - s.rate).abs() < 1e-8,
                "t = {t}: {rate} vs {}",
                s.rate
            );
        }
        let start = spin_up_state(spin, 0.0);
        assert_eq!((start.angle, start.rate), (0.0, 0.0));
        let end = spin_up_state(spin, 15.0 - 1e-9);
        assert!((end.rate - 4.0).abs() < 1e-8 && (end.angle - 30.0).abs() < 1e-7);
    }

    /// The consistent first moment of each node against the integral of
    /// its hat function times x, by two-point Gauss quadrature on each
    /// element (exact for the quadratic integrand), written here from the
    /// hat functions: a straight beam off the origin, and at the ends any
    /// x linear on the end element.
    #[test]
    fn consistent_first_moment_is_the_integral_of_the_hat_function_times_x() {
        let (n, l) = (5, 0.3);
        let gauss = [0.5 - 0.5 / 3f64.sqrt(), 0.5 + 0.5 / 3f64.sqrt()];
        let integral = |i: usize, x: &dyn Fn(usize) -> f64| {
            let mut sum = 0.0;
            for e in i.saturating_sub(1)..(i + 1).min(n) {
                for s in gauss {
                    let hat = if e == i { 1.0 - s } else { s };
                    sum += 0.5 * l * hat * (x(e) * (1.0 - s) + x(e + 1) * s);
                }
            }
            sum
        };
        let straight = |j: usize| 0.2 + l * j as f64;
        for i in 0..=n {
            let exact = integral(i, &straight);
            let m1x = consistent_first_moment(i, n, l, straight);
            assert!(
                (m1x - exact).abs() <= 4.0 * f64::EPSILON * exact,
                "node {i}: {m1x} vs {exact}"
            );
        }
        let uneven = |j: usize| 0.7 + 0.3 * j as f64 + 0.01 * (j * j) as f64;
        for i in [0, n] {
            let exact = integral(i, &uneven);
            let m1x = consistent_first_moment(i, n, l, uneven);
            assert!(
                (m1x - exact).abs() <= 4.0 * f64::EPSILON * exact,
                "end {i}: {m1x} vs {exact}"
            );
        }
    }

    /// The secant search finds the root of a smooth monotone balance (a
    /// cubic with its root known, `B(psi) = k (psi - psi*) + c (psi -
    /// psi*)^3`) to the accepted balance, and keeps the slope it ended
    /// with: started from that slope, the next search of the same balance
    /// converges at once.
    #[test]
    fn free_hub_secant_finds_the_root_of_the_balance_and_keeps_its_slope() {
        let (k, c, root) = (3.0, 40.0, 0.0123);
        let balance = |psi: f64| k * (psi - root) + c * (psi - root).powi(3);
        let start = HubState {
            angle: 0.0,
            rate: 2.0,
        };
        let (h, inertia) = (0.01, 0.05);
        let mut search = FreeHubSecant::start(start, h, inertia, 0.0);
        assert_eq!(search.angle, 0.02);
        let allowed = 1e-12;
        let mut slope = None;
        for _ in 0..30 {
            slope = search.converged(balance(search.angle), allowed);
            if slope.is_some() {
                break;
            }
        }
        let slope = slope.expect("the secant search converges");
        assert!(balance(search.angle).abs() <= allowed);
        assert!((search.angle - root).abs() <= allowed / k);
        // The secant slope near the root is the derivative there, k.
        assert!((slope - k).abs() < 1e-3 * k, "slope {slope}");
        let mut again = FreeHubSecant::start(
            HubState {
                angle: search.angle - h * start.rate,
                ..start
            },
            h,
            inertia,
            slope,
        );
        assert_eq!(again.converged(balance(again.angle), allowed), Some(slope));
    }
}
