//! Linear deploying cantilever under a tiny gravity, against an independent
//! Galerkin solution of the small-deflection equation (formulation notes,
//! Sec. 4):
//!
//! ```text
//!   m (w_tt + 2 V w_xt + V^2 w_xx + V' w_x) - (N w_x)_x + EI w_xxxx = -m g,
//!   N = -m V' (L - x),   0 <= x <= L(t),   clamped at 0, free at L.
//! ```
//!
//! The reference expands `w = sum a_k(t) phi_k(x / L(t))` in clamped-free
//! Euler-Bernoulli modes, takes the material derivative in the stretching
//! coordinate `eta = x / L` (`D eta / Dt = (1 - eta) V / L`), applies Galerkin
//! with the same modes and integrates the resulting linear ODEs with RK4. It
//! shares nothing with the finite elements (no grid, no space-time
//! elements, no Newton), and its own truncation is checked by comparing 8
//! against 10 modes.
//!
//! Units: m = EI = 1, full length 1; EA = GA = 1e6 make the Timoshenko beam
//! behave as Euler-Bernoulli to 1e-6; gravity 1e-3 keeps deflections at
//! 1e-4 L so that the geometrically exact model is linear to 1e-8.
//!
//! The same runs decide the transport velocity of the kinetic terms
//! (formulation notes, Sec. 1): the relative speed `c = V (1 - X/L)` used by
//! the solver converges to the reference; the literal reading (`c = V` with
//! the grid-following time derivative) does not.
//!
//! Energy rate (notes, Sec. 5): for constant V,
//! `dE/dt = -(1/2) V M_root^2 / EI` with
//! `E = int (1/2 m (Dw/Dt)^2 + 1/2 EI w_xx^2 + m g w) dx`.

// Index loops read like the equations they implement.
#![allow(clippy::needless_range_loop)]

mod common;

use boomsim::core::{
    AtFullLength, DeploymentParams, EnvironmentParams, Params, Simulation, TransportModel,
};

const GRAVITY: f64 = 1e-3;

/// Speed history V(t), its derivative and L(t).
#[derive(Clone, Copy)]
enum Speed {
    Constant(f64),
    /// V0 + A cos(2 pi t / P): decelerating over the first half period.
    Cosine {
        v0: f64,
        amp: f64,
        period: f64,
    },
}

impl Speed {
    fn v(self, t: f64) -> f64 {
        match self {
            Speed::Constant(v) => v,
            Speed::Cosine { v0, amp, period } => {
                v0 + amp * (2.0 * std::f64::consts::PI * t / period).cos()
            }
        }
    }
    fn dv(self, t: f64) -> f64 {
        match self {
            Speed::Constant(_) => 0.0,
            Speed::Cosine { amp, period, .. } => {
                let w = 2.0 * std::f64::consts::PI / period;
                -amp * w * (w * t).sin()
            }
        }
    }
    fn length(self, l0: f64, t: f64) -> f64 {
        match self {
            Speed::Constant(v) => l0 + v * t,
            Speed::Cosine { v0, amp, period } => {
                let w = 2.0 * std::f64::consts::PI / period;
                l0 + v0 * t + amp / w * (w * t).sin()
            }
        }
    }
}

// ---------------------------------------------------------------- reference

/// Gauss-Legendre nodes and weights on [0, 1].
fn gauss_legendre(n: usize) -> Vec<(f64, f64)> {
    let mut out = Vec::with_capacity(n);
    for i in 0..n {
        let mut x = (std::f64::consts::PI * (i as f64 + 0.75) / (n as f64 + 0.5)).cos();
        let mut dp = 0.0;
        for _ in 0..100 {
            let (mut p0, mut p1) = (1.0, x);
            for k in 2..=n {
                let p2 = ((2 * k - 1) as f64 * x * p1 - (k - 1) as f64 * p0) / k as f64;
                p0 = p1;
                p1 = p2;
            }
            dp = n as f64 * (x * p1 - p0) / (x * x - 1.0);
            let dx = p1 / dp;
            x -= dx;
            if dx.abs() < 1e-15 {
                break;
            }
        }
        let w = 2.0 / ((1.0 - x * x) * dp * dp);
        out.push((0.5 * (x + 1.0), 0.5 * w));
    }
    out
}

/// Clamped-free mode k (1-based): beta, and phi, phi', phi'' at eta, in a
/// form that stays accurate for large beta (no cosh - sinh cancellation).
struct Mode {
    beta: f64,
    sigma: f64,
    one_minus_sigma: f64,
}

impl Mode {
    fn new(k: usize) -> Self {
        // Root of cos(b) + 1/cosh(b) = 0 near (2k - 1) pi / 2.
        let mut b = (2 * k - 1) as f64 * std::f64::consts::FRAC_PI_2;
        if k == 1 {
            b = 1.875;
        }
        for _ in 0..50 {
            let f = b.cos() + 1.0 / b.cosh();
            let df = -b.sin() - b.tanh() / b.cosh();
            b -= f / df;
        }
        let sigma = (b.cosh() + b.cos()) / (b.sinh() + b.sin());
        let one_minus_sigma = (-(-b).exp() + b.sin() - b.cos()) / (b.sinh() + b.sin());
        Mode {
            beta: b,
            sigma,
            one_minus_sigma,
        }
    }

    /// (phi, phi', phi'') at eta.
    fn eval(&self, eta: f64) -> [f64; 3] {
        let x = self.beta * eta;
        let (ep, em) = (x.exp(), (-x).exp());
        let (s, c) = x.sin_cos();
        let (a, b) = (self.one_minus_sigma, 1.0 + self.sigma);
        // cosh x - sigma sinh x and sinh x - sigma cosh x, cancellation-free.
        let ch_s = 0.5 * (ep * a + em * b);
        let sh_s = 0.5 * (ep * a - em * b);
        let bt = self.beta;
        [
            ch_s - c + self.sigma * s,
            bt * (sh_s + s + self.sigma * c),
            bt * bt * (ch_s + c - self.sigma * s),
        ]
    }
}

type Mat = Vec<Vec<f64>>;

struct Galerkin {
    k: usize,
    a: Mat,
    b: Mat,
    e: Mat,
    f: Mat,
    h: Mat,
    g: Vec<f64>,
    tip: Vec<f64>,
}

impl Galerkin {
    fn new(k: usize) -> Self {
        let modes: Vec<Mode> = (1..=k).map(Mode::new).collect();
        let quad = gauss_legendre(80);
        let z = || vec![vec![0.0; k]; k];
        let (mut a, mut b, mut e, mut f, mut h) = (z(), z(), z(), z(), z());
        let mut g = vec![0.0; k];
        for &(eta, w) in &quad {
            let v: Vec<[f64; 3]> = modes.iter().map(|m| m.eval(eta)).collect();
            for j in 0..k {
                g[j] += w * v[j][0];
                for i in 0..k {
                    a[j][i] += w * v[j][0] * v[i][0];
                    b[j][i] += w * v[j][0] * (1.0 - eta) * v[i][1];
                    e[j][i] += w * v[j][0] * (1.0 - eta).powi(2) * v[i][2];
                    f[j][i] += w * v[j][1] * (1.0 - eta) * v[i][1];
                    h[j][i] += w * v[j][2] * v[i][2];
                }
            }
        }
        let tip = modes.iter().map(|m| m.eval(1.0)[0]).collect();
        Galerkin {
            k,
            a,
            b,
            e,
            f,
            h,
            g,
            tip,
        }
    }

    /// d/dt (a, a_dot) with m = EI = 1.
    fn rhs(&self, t: f64, speed: Speed, l0: f64, y: &[f64]) -> Vec<f64> {
        let k = self.k;
        let (v, dv, l) = (speed.v(t), speed.dv(t), speed.length(l0, t));
        let (q, qd) = (&y[..k], &y[k..]);
        // M qdd = f - G qd - K q, M = L A, G = 2 V B,
        // K = (V' - 2 V^2 / L) B + (V^2 / L) E - V' F + H / L^3.
        let mut r = vec![0.0; k];
        for j in 0..k {
            let mut s = -GRAVITY * l * self.g[j];
            for i in 0..k {
                let kk = (dv - 2.0 * v * v / l) * self.b[j][i] + v * v / l * self.e[j][i]
                    - dv * self.f[j][i]
                    + self.h[j][i] / l.powi(3);
                s -= 2.0 * v * self.b[j][i] * qd[i] + kk * q[i];
            }
            r[j] = s;
        }
        // Solve (L A) qdd = r by Gaussian elimination (A is near identity).
        let mut m: Mat = self
            .a
            .iter()
            .map(|row| row.iter().map(|x| x * l).collect())
            .collect();
        for c in 0..k {
            for rr in c + 1..k {
                let fct = m[rr][c] / m[c][c];
                for cc in c..k {
                    m[rr][cc] -= fct * m[c][cc];
                }
                r[rr] -= fct * r[c];
            }
        }
        let mut qdd = vec![0.0; k];
        for c in (0..k).rev() {
            let mut s = r[c];
            for cc in c + 1..k {
                s -= m[c][cc] * qdd[cc];
            }
            qdd[c] = s / m[c][c];
        }
        let mut out = qd.to_vec();
        out.extend(qdd);
        out
    }

    /// Tip deflection at times `i * dt_out`, i = 0..=n_out.
    fn tip_history(
        &self,
        speed: Speed,
        l0: f64,
        dt_out: f64,
        n_out: usize,
        sub: usize,
    ) -> Vec<f64> {
        let k = self.k;
        let mut y = vec![0.0; 2 * k];
        let dt = dt_out / sub as f64;
        let mut out = vec![0.0];
        let mut t = 0.0;
        for _ in 0..n_out {
            for _ in 0..sub {
                let k1 = self.rhs(t, speed, l0, &y);
                let y2: Vec<f64> = y.iter().zip(&k1).map(|(a, b)| a + 0.5 * dt * b).collect();
                let k2 = self.rhs(t + 0.5 * dt, speed, l0, &y2);
                let y3: Vec<f64> = y.iter().zip(&k2).map(|(a, b)| a + 0.5 * dt * b).collect();
                let k3 = self.rhs(t + 0.5 * dt, speed, l0, &y3);
                let y4: Vec<f64> = y.iter().zip(&k3).map(|(a, b)| a + dt * b).collect();
                let k4 = self.rhs(t + dt, speed, l0, &y4);
                for i in 0..2 * k {
                    y[i] += dt / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
                }
                t += dt;
            }
            out.push((0..k).map(|i| y[i] * self.tip[i]).sum());
        }
        out
    }
}

// ---------------------------------------------------------- finite elements

fn params(elements: usize, h: f64, l0: f64, v0: f64, transport: TransportModel) -> Params {
    Params {
        beam: common::unit_slender_beam(),
        deployment: DeploymentParams {
            initial_length: l0,
            min_length: 0.05,
            max_length: 2.0,
            speed: v0,
            max_speed: 100.0,
            max_acceleration: 1e9,
            at_full_length: AtFullLength::Release,
        },
        environment: EnvironmentParams {
            gravity: [0.0, -GRAVITY],
        },
        solver: common::tight_solver(elements, h, transport),
        base: Default::default(),
        tip: None,
    }
}

fn fe_tip_history(
    elements: usize,
    steps: usize,
    duration: f64,
    l0: f64,
    speed: Speed,
    transport: TransportModel,
) -> Vec<f64> {
    let h = duration / steps as f64;
    let mut sim = Simulation::new(params(elements, h, l0, speed.v(0.0), transport)).unwrap();
    let mut out = vec![0.0];
    for i in 1..=steps {
        sim.set_commanded_speed(speed.v(i as f64 * h)).unwrap();
        sim.step().unwrap();
        out.push(sim.snapshot().tip.y);
    }
    out
}

fn max_abs(v: &[f64]) -> f64 {
    v.iter().fold(0.0, |a, x| a.max(x.abs()))
}

fn max_diff(a: &[f64], b: &[f64], stride: usize) -> f64 {
    a.iter()
        .step_by(stride)
        .zip(b)
        .fold(0.0, |m, (x, y)| m.max((x - y).abs()))
}

/// Compares FE tip histories with the reference at 12 and 24 elements;
/// returns (error at 24 elements / peak, literal-transport error / peak).
fn compare(name: &str, speed: Speed, duration: f64) -> (f64, f64) {
    let l0 = 0.1;
    let n_out = 200;
    let reference = Galerkin::new(10).tip_history(speed, l0, duration / n_out as f64, n_out, 40);
    let coarse = Galerkin::new(8).tip_history(speed, l0, duration / n_out as f64, n_out, 40);
    let peak = max_abs(&reference);
    let truncation = max_diff(&coarse, &reference, 1) / peak;
    assert!(
        truncation < 2e-3,
        "{name}: reference not converged in modes: {truncation:.2e}"
    );

    let mut errors = Vec::new();
    for (elements, steps) in [(12, 2000), (24, 4000), (48, 8000)] {
        let fe = fe_tip_history(
            elements,
            steps,
            duration,
            l0,
            speed,
            TransportModel::RelativeToGrid,
        );
        let err = max_diff(&fe, &reference, steps / n_out) / peak;
        println!(
            "{name}: {elements} elements, {steps} steps: max error {err:.3e} of peak {peak:.3e}"
        );
        errors.push(err);
    }
    let literal = fe_tip_history(24, 4000, duration, l0, speed, TransportModel::PaperLiteral);
    let literal_err = max_diff(&literal, &reference, 4000 / n_out) / peak;
    println!("{name}: literal transport (c = V), 24 elements: max error {literal_err:.3e} of peak");
    // Measured: 1.7e-4..3.0e-4 of the peak at 24 elements and 4.8e-5..7.3e-5
    // at 48, falling by 3.5..4.1 per halving (second order in space and
    // time together, l and h halved at once). The bounds are the measured
    // errors with a margin of about a third.
    assert!(
        errors[1] < 4e-4,
        "{name}: 24 elements off by {:.3e} of the peak",
        errors[1]
    );
    assert!(
        errors[2] < 1e-4,
        "{name}: 48 elements off by {:.3e} of the peak",
        errors[2]
    );
    assert!(
        errors[0] > 3.0 * errors[1] && errors[1] > 3.0 * errors[2],
        "{name}: not second order {errors:?}"
    );
    (errors[1], literal_err)
}

#[test]
fn constant_speed_nu2_100_matches_galerkin() {
    let v = 10.0; // nu = V L sqrt(m / EI) = 10
    let (err, literal) = compare("nu^2 = 100", Speed::Constant(v), 0.9 / v);
    assert!(
        literal > 10.0 * err,
        "the literal transport should not converge: {literal:.3e}"
    );
}

#[test]
fn constant_speed_nu2_20_matches_galerkin() {
    let v = 20f64.sqrt();
    let (err, literal) = compare("nu^2 = 20", Speed::Constant(v), 0.9 / v);
    assert!(
        literal > 10.0 * err,
        "the literal transport should not converge: {literal:.3e}"
    );
}

#[test]
fn sinusoidal_speed_matches_galerkin_with_axial_inertia_force() {
    // V from 6.5 down to 2.5 over the deployment (half a period), which
    // reaches L = 1 exactly at t = 0.2; dV/dt down to -31 m/s^2 makes the
    // axial force term comparable with the V^2 term.
    let speed = Speed::Cosine {
        v0: 4.5,
        amp: 2.0,
        period: 0.4,
    };
    compare("cosine speed", speed, 0.2);
}

/// E = T_rel + U + G of the linear theory from the FE snapshot: kinetic
/// energy relative to the frame moving with the deployment speed.
fn linear_energy(s: &boomsim::core::Snapshot, m: f64) -> f64 {
    let v = s.applied_speed;
    let px: f64 = s.momenta.iter().map(|p| p.px).sum();
    let t_rel = s.energy.kinetic - v * px + 0.5 * m * v * v * s.deployed_length;
    t_rel + s.energy.strain + s.energy.gravitational
}

fn energy_balance(l0: f64, v: f64, duration: f64) -> (f64, f64) {
    let steps = 4000;
    let h = duration / steps as f64;
    let mut p = params(24, h, l0, v, TransportModel::RelativeToGrid);
    p.deployment.max_length = 1.0 + 1e-9;
    let mut sim = Simulation::new(p).unwrap();
    let mut prev = sim.snapshot();
    let e0 = linear_energy(&prev, 1.0);
    let mut integral = 0.0;
    let mut scale = 0.0;
    for _ in 0..steps {
        sim.step().unwrap();
        let s = sim.snapshot();
        // dE/dt = -(1/2) V M_root^2 / EI, trapezoidal in time.
        let rate = |s: &boomsim::core::Snapshot| -0.5 * v * s.reaction.moment.powi(2);
        integral += 0.5 * h * (rate(&prev) + rate(&s));
        scale += 0.5 * h * (rate(&prev).abs() + rate(&s).abs());
        prev = s;
    }
    let de = linear_energy(&prev, 1.0) - e0;
    ((de - integral).abs() / scale, de)
}

#[test]
fn energy_falls_during_extrusion_at_the_exact_rate() {
    let (rel_err, de) = energy_balance(0.1, 10.0, 0.09);
    println!("extrusion: dE = {de:.4e}, relative deviation from -1/2 V M^2/EI: {rel_err:.3e}");
    assert!(de < 0.0);
    // The guide's reaction moment (the clamp's impulse of the root row) at
    // 24 elements: measured 4.1e-3 (extrusion) and 2.9e-3 (retraction).
    assert!(rel_err < 6e-3, "{rel_err}");
}

#[test]
fn energy_grows_during_retraction_at_the_exact_rate() {
    let (rel_err, de) = energy_balance(1.0, -10.0, 0.09);
    println!("retraction: dE = {de:.4e}, relative deviation from -1/2 V M^2/EI: {rel_err:.3e}");
    assert!(de > 0.0);
    assert!(rel_err < 6e-3, "{rel_err}");
}
