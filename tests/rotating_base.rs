//! A beam clamped to a hub that turns (`base.mode = "prescribed"`), against
//! solutions written here in the hub's rotating frame, independent of the
//! solver (which works in the inertial frame and knows no centrifugal or
//! Coriolis force).
//!
//! # The rotating-beam oracle
//!
//! In the frame turning with the hub at rate `Omega(t)`, the in-plane
//! transverse displacement `w(x, t)` of a slender, inextensible cantilever
//! clamped at radius `r` obeys, to first order in `w`,
//!
//! ```text
//!   rhoA (w_tt - Omega^2 w + (r + x) Omega_t) + EI w'''' - (T w')' = 0,
//!   T(x) = rhoA Omega^2 int_x^L (r + s) ds = rhoA Omega^2 (r (L - x) + (L^2 - x^2)/2),
//! ```
//!
//! the centrifugal tension `T` stiffening the beam, the `-Omega^2 w` term
//! (the transverse part of the centrifugal force, present only for bending
//! in the plane of rotation) softening it, and `(r + x) Omega_t` the
//! Euler force of a spin-up. (The Coriolis force couples `w_t` to the
//! axial motion only, which is of second order for an inextensible beam.)
//! Galerkin's method on the first eight clamped-free Euler-Bernoulli modes
//! turns this into `M a'' + (K_EI + Omega^2 (K_T - M)) a = -Omega_t f`.
//! At constant rate the eigenvalues give the frequencies; since `M` is the
//! same matrix in both, the in-plane `omega^2` is exactly the out-of-plane
//! one minus `Omega^2`, so the Southwell form `omega^2 = omega_0^2 + K
//! Omega^2` has an in-plane `K` lower by exactly 1 than the familiar
//! out-of-plane coefficient (1.193 for the first mode at r = 0: Wright,
//! Smith, Thompson & Green, J. Appl. Mech. 1982; checked below as a test of
//! the oracle itself).

mod common;

use boomsim::core::{BaseMode, BaseParams, Params, Simulation, TransportModel};
use nalgebra::{DMatrix, DVector};

/// Euler-Bernoulli clamped-free modes `phi_n` of a beam of length `len`,
/// evaluated stably (the growing exponential's coefficient `1 - sigma` is
/// formed without cancellation).
struct CantileverModes {
    beta: Vec<f64>,
    sigma: Vec<f64>,
    one_minus_sigma: Vec<f64>,
}

impl CantileverModes {
    fn new(len: f64, count: usize) -> Self {
        let mut beta = Vec::new();
        for n in 0..count {
            // cos(z) cosh(z) = -1, from (2n + 1) pi / 2 by Newton.
            let mut z = if n == 0 {
                1.875
            } else {
                (2.0 * n as f64 + 1.0) * std::f64::consts::FRAC_PI_2
            };
            for _ in 0..50 {
                let f = z.cos() * z.cosh() + 1.0;
                let df = -z.sin() * z.cosh() + z.cos() * z.sinh();
                z -= f / df;
            }
            beta.push(z / len);
        }
        let (mut sigma, mut one_minus_sigma) = (Vec::new(), Vec::new());
        for &b in &beta {
            let z = b * len;
            let den = z.sinh() + z.sin();
            sigma.push((z.cosh() + z.cos()) / den);
            one_minus_sigma.push((z.sin() - z.cos() - (-z).exp()) / den);
        }
        Self {
            beta,
            sigma,
            one_minus_sigma,
        }
    }

    /// `(phi, phi', phi'')` of mode `n` at `x`.
    fn eval(&self, n: usize, x: f64) -> (f64, f64, f64) {
        let (b, s, oms) = (self.beta[n], self.sigma[n], self.one_minus_sigma[n]);
        let (ep, em) = ((b * x).exp(), (-b * x).exp());
        // cosh - sigma sinh and sinh - sigma cosh, stably.
        let ch = 0.5 * ep * oms + 0.5 * em * (1.0 + s);
        let sh = 0.5 * ep * oms - 0.5 * em * (1.0 + s);
        let (sin, cos) = (b * x).sin_cos();
        (
            ch - cos + s * sin,
            b * (sh + sin + s * cos),
            b * b * (ch + cos - s * sin),
        )
    }
}

/// The Galerkin matrices of the rotating-beam equation (module docs).
struct RotatingBeamGalerkin {
    modes: CantileverModes,
    /// `rhoA int phi_i phi_j`.
    mass: DMatrix<f64>,
    /// `EI int phi_i'' phi_j''`.
    bending: DMatrix<f64>,
    /// `int T phi_i' phi_j'` per unit `Omega^2`.
    tension: DMatrix<f64>,
    /// `rhoA int (r + x) phi_i` (the Euler-force load per unit `Omega_t`).
    euler: DVector<f64>,
}

impl RotatingBeamGalerkin {
    fn new(len: f64, radius: f64, rho: f64, ei: f64, count: usize) -> Self {
        let modes = CantileverModes::new(len, count);
        let (mut mass, mut bending, mut tension) = (
            DMatrix::zeros(count, count),
            DMatrix::zeros(count, count),
            DMatrix::zeros(count, count),
        );
        let mut euler = DVector::zeros(count);
        // Composite Simpson's rule, fine enough for the eighth mode.
        let intervals = 4000;
        let dx = len / intervals as f64;
        for k in 0..=intervals {
            let x = k as f64 * dx;
            let w = dx / 3.0
                * if k == 0 || k == intervals {
                    1.0
                } else if k % 2 == 1 {
                    4.0
                } else {
                    2.0
                };
            let t = rho * (radius * (len - x) + 0.5 * (len * len - x * x));
            let values: Vec<_> = (0..count).map(|n| modes.eval(n, x)).collect();
            for i in 0..count {
                euler[i] += w * rho * (radius + x) * values[i].0;
                for j in 0..count {
                    mass[(i, j)] += w * rho * values[i].0 * values[j].0;
                    bending[(i, j)] += w * ei * values[i].2 * values[j].2;
                    tension[(i, j)] += w * t * values[i].1 * values[j].1;
                }
            }
        }
        Self {
            modes,
            mass,
            bending,
            tension,
            euler,
        }
    }

    /// The stiffness at rate `omega`: in the plane of rotation with the
    /// centrifugal softening, or out of it without.
    fn stiffness(&self, omega: f64, in_plane: bool) -> DMatrix<f64> {
        let mut k = &self.bending + &self.tension * (omega * omega);
        if in_plane {
            k -= &self.mass * (omega * omega);
        }
        k
    }

    /// Angular frequencies (ascending) and mass-normalised mode vectors of
    /// `K a = omega^2 M a`.
    fn modes_at(&self, omega: f64, in_plane: bool) -> (Vec<f64>, Vec<DVector<f64>>) {
        let chol = self.mass.clone().cholesky().expect("mass matrix SPD");
        let l_inv = chol.l().try_inverse().unwrap();
        let a = &l_inv * self.stiffness(omega, in_plane) * l_inv.transpose();
        let a = (&a + a.transpose()) * 0.5;
        let eig = a.symmetric_eigen();
        let mut order: Vec<usize> = (0..eig.eigenvalues.len()).collect();
        order.sort_by(|&i, &j| eig.eigenvalues[i].total_cmp(&eig.eigenvalues[j]));
        let freqs = order.iter().map(|&i| eig.eigenvalues[i].sqrt()).collect();
        let vectors = order
            .iter()
            .map(|&i| l_inv.transpose() * eig.eigenvectors.column(i))
            .collect();
        (freqs, vectors)
    }

    /// `w(x)` of the coefficient vector `a`.
    fn shape(&self, a: &DVector<f64>, x: f64) -> (f64, f64) {
        (0..a.len()).fold((0.0, 0.0), |(w, dw), n| {
            let (phi, dphi, _) = self.modes.eval(n, x);
            (w + a[n] * phi, dw + a[n] * dphi)
        })
    }
}

/// A unit slender beam (EI = rhoA = L = 1) clamped to a hub of radius
/// `radius`, held at full length, without gravity, the hub turning at the
/// constant commanded rate `rate` from the start.
fn spinning_beam(elements: usize, h: f64, radius: f64, rate: f64) -> Params {
    let mut solver = common::tight_solver(elements, h, TransportModel::RelativeToGrid);
    solver.newton_tolerance = 1e-11;
    let mut params = common::held_unit_beam(common::unit_slender_beam(), solver);
    params.base = BaseParams {
        mode: BaseMode::Prescribed,
        hub_radius: radius,
        initial_rate: rate,
        max_rate: 100.0,
        ..BaseParams::default()
    };
    params
}

/// The transverse displacement of every node in the hub's frame, relative
/// to the radial line.
fn rotating_frame_deflection(sim: &Simulation) -> Vec<f64> {
    let (sin, cos) = sim.hub_angle().sin_cos();
    sim.configuration()
        .unwrap()
        .chunks_exact(3)
        .map(|q| -sin * q[0] + cos * q[1])
        .collect()
}

/// The mean period of `samples` (uniformly spaced by `h`) from its
/// upward zero crossings, linearly interpolated.
fn period_from_crossings(samples: &[f64], h: f64) -> f64 {
    let mut crossings = Vec::new();
    for (k, pair) in samples.windows(2).enumerate() {
        if pair[0] < 0.0 && pair[1] >= 0.0 {
            crossings.push((k as f64 + pair[0] / (pair[0] - pair[1])) * h);
        }
    }
    assert!(crossings.len() >= 3, "too few oscillations to time");
    (crossings[crossings.len() - 1] - crossings[0]) / (crossings.len() - 1) as f64
}

/// Small free vibration in the rotating frame, started in the Galerkin
/// solution's mode `mode` (an extra transverse velocity of that shape on
/// top of the rigid rotation), timed from the zero crossings of its modal
/// coordinate (the lumped-mass projection of the rotating-frame deflection
/// on that mode, which filters the others out).
fn measured_frequency(
    galerkin: &RotatingBeamGalerkin,
    elements: usize,
    radius: f64,
    rate: f64,
    mode: usize,
) -> f64 {
    let (freqs, vectors) = galerkin.modes_at(rate, true);
    let period = std::f64::consts::TAU / freqs[mode];
    let h = period / 200.0;
    let mut sim = Simulation::new(spinning_beam(elements, h, radius, rate)).unwrap();
    let l = 1.0 / elements as f64;
    let amplitude = 1e-5 * freqs[mode];
    let shape: Vec<(f64, f64)> = (0..=elements)
        .map(|i| galerkin.shape(&vectors[mode], i as f64 * l))
        .collect();
    let norm = shape.iter().fold(0.0f64, |m, s| m.max(s.0.abs()));
    // The extra velocity amplitude * w(x) along y (the hub is at angle 0),
    // as consistent nodal momenta p = int N_i rho v dX (rhoA = 1), and the
    // section rate amplitude * w'(x) (rhoI = 1e-6).
    let q = sim.configuration().unwrap().to_vec();
    let mut p = sim.momenta().unwrap().to_vec();
    let rho_i = 1e-6;
    for i in 0..=elements {
        let (w, dw) = (shape[i].0 / norm, shape[i].1 / norm);
        let (wl, wr) = (
            if i > 0 { shape[i - 1].0 / norm } else { 0.0 },
            if i < elements {
                shape[i + 1].0 / norm
            } else {
                0.0
            },
        );
        let m1w = match i {
            0 => l / 6.0 * (2.0 * w + wr),
            i if i == elements => l / 6.0 * (wl + 2.0 * w),
            _ => l / 6.0 * (wl + 4.0 * w + wr),
        };
        let weight = if i == 0 || i == elements { 0.5 * l } else { l };
        p[3 * i + 1] += amplitude * m1w;
        p[3 * i + 2] += rho_i * amplitude * dw * weight;
    }
    sim.set_state(&q, &p).unwrap();
    let periods = 6.0;
    let steps = (periods * period / h).ceil() as usize;
    let mut modal = Vec::with_capacity(steps);
    for _ in 0..steps {
        sim.step().expect("step");
        let w = rotating_frame_deflection(&sim);
        let eta: f64 = (0..=elements)
            .map(|i| {
                let weight = if i == 0 || i == elements { 0.5 * l } else { l };
                weight * shape[i].0 * w[i]
            })
            .sum();
        modal.push(eta);
    }
    std::f64::consts::TAU / period_from_crossings(&modal, h)
}

/// The oracle reproduces the literature's out-of-plane Southwell
/// coefficient of the first mode at r = 0 (1.193), and the in-plane one is
/// lower by exactly 1.
#[test]
fn galerkin_oracle_gives_the_southwell_coefficients() {
    let g = RotatingBeamGalerkin::new(1.0, 0.0, 1.0, 1.0, 8);
    let (f0, _) = g.modes_at(0.0, false);
    assert!((f0[0] - 1.875104f64.powi(2)).abs() < 1e-5, "{}", f0[0]);
    assert!((f0[1] - 4.694091f64.powi(2)).abs() < 1e-4, "{}", f0[1]);
    let small = 0.05;
    let (out, _) = g.modes_at(small, false);
    let (inp, _) = g.modes_at(small, true);
    let k_out = (out[0].powi(2) - f0[0].powi(2)) / (small * small);
    let k_in = (inp[0].powi(2) - f0[0].powi(2)) / (small * small);
    assert!((k_out - 1.193).abs() < 2e-3, "out-of-plane K1 = {k_out}");
    assert!(
        (k_out - k_in - 1.0).abs() < 1e-6,
        "K_out - K_in = {}",
        k_out - k_in
    );
}

/// Centrifugal stiffening: the first two in-plane bending frequencies of a
/// cantilever on a hub turning at up to three times its first non-rotating
/// frequency, at hub radius 0 and 0.5 L, within 0.5 % of the rotating-beam
/// eigenvalues at 48 elements; and the rise itself is the oracle's, not an
/// accident (the non-rotating frequency is more than 0.5 % away).
#[test]
fn centrifugal_stiffening_matches_the_rotating_beam_eigenvalues() {
    let omega1 = 1.875104f64.powi(2);
    for radius in [0.0, 0.5] {
        let galerkin = RotatingBeamGalerkin::new(1.0, radius, 1.0, 1.0, 8);
        let (still, _) = galerkin.modes_at(0.0, true);
        for rate in [0.0, omega1, 3.0 * omega1] {
            let (want, _) = galerkin.modes_at(rate, true);
            for mode in [0, 1] {
                let got = measured_frequency(&galerkin, 48, radius, rate, mode);
                let error = (got - want[mode]) / want[mode];
                eprintln!(
                    "r = {radius}, Omega = {rate:.3}, mode {}: {got:.5} vs {:.5} rad/s ({error:+.2e})",
                    mode + 1,
                    want[mode]
                );
                assert!(
                    error.abs() < 5e-3,
                    "r = {radius}, Omega = {rate}, mode {mode}"
                );
                if rate > 0.0 {
                    assert!((want[mode] - still[mode]) / still[mode] > 1e-2);
                }
            }
        }
    }
}

/// The spin-up manoeuvre of Kane, Ryan & Banerjee (JGCD 1987) with their
/// beam (`config/spin-up.toml`: L = 10 m, rhoA = 1.2 kg/m, EI = 1.4e4 N m^2,
/// EA = 2.8e7 N, 24 elements, h = 5 ms, 15 s of spin-up and 5 s after):
/// the tip's deflection in the rotating frame against the linear
/// solution with the stiffening term (the same Galerkin basis, integrated
/// with RK4 at a step far below the solver's).
fn spin_up_deflection(rate: f64) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
    let spin = format!("base.spin_up={{ rate = {rate:?}, time = 15.0 }}");
    let params = common::config("spin-up", &[&spin]);
    let (len, rho, ei) = (
        params.deployment.initial_length,
        params.beam.mass_per_length,
        params.beam.bending_stiffness,
    );
    let spin_time = 15.0;
    let (h, duration) = (params.solver.time_step, params.solver.duration);
    let mut sim = Simulation::new(params).unwrap();
    let steps = (duration / h).round() as usize;
    let mut fe = Vec::with_capacity(steps);
    for _ in 0..steps {
        sim.step().expect("step");
        fe.push(*rotating_frame_deflection(&sim).last().unwrap());
    }

    // The linear solution, first order form y = (a, a').
    let g = RotatingBeamGalerkin::new(len, 0.0, rho, ei, 8);
    let m_inv = g.mass.clone().try_inverse().unwrap();
    let profile = |t: f64| -> (f64, f64) {
        // (Omega, Omega_t) of the manoeuvre.
        let k = std::f64::consts::TAU / spin_time;
        if t < spin_time {
            (
                rate / spin_time * (t - (k * t).sin() / k),
                rate / spin_time * (1.0 - (k * t).cos()),
            )
        } else {
            (rate, 0.0)
        }
    };
    let count = g.mass.nrows();
    // With the centrifugal tension, or without it: the conventional linear
    // model that keeps only the softening `-Omega^2 M`.
    let linear_tip = |stiffened: bool| -> Vec<f64> {
        let rhs = |t: f64, a: &DVector<f64>, _: &DVector<f64>| -> DVector<f64> {
            let (omega, omega_t) = profile(t);
            let k = if stiffened {
                g.stiffness(omega, true)
            } else {
                &g.bending - &g.mass * (omega * omega)
            };
            -&m_inv * (k * a + &g.euler * omega_t)
        };
        let (mut a, mut v) = (DVector::zeros(count), DVector::zeros(count));
        let sub = 20;
        let dt = h / sub as f64;
        let mut linear = Vec::with_capacity(steps);
        let mut t = 0.0;
        for _ in 0..steps {
            for _ in 0..sub {
                let k1a = v.clone();
                let k1v = rhs(t, &a, &v);
                let k2a = &v + &k1v * (0.5 * dt);
                let k2v = rhs(t + 0.5 * dt, &(&a + &k1a * (0.5 * dt)), &k2a);
                let k3a = &v + &k2v * (0.5 * dt);
                let k3v = rhs(t + 0.5 * dt, &(&a + &k2a * (0.5 * dt)), &k3a);
                let k4a = &v + &k3v * dt;
                let k4v = rhs(t + dt, &(&a + &k3a * dt), &k4a);
                a += (&k1a + &k2a * 2.0 + &k3a * 2.0 + &k4a) * (dt / 6.0);
                v += (&k1v + &k2v * 2.0 + &k3v * 2.0 + &k4v) * (dt / 6.0);
                t += dt;
            }
            linear.push(g.shape(&a, len).0);
        }
        linear
    };
    (fe, linear_tip(true), linear_tip(false))
}

fn compare_spin_up(rate: f64, tolerance: f64) -> (f64, f64) {
    let (fe, linear, unstiffened) = spin_up_deflection(rate);
    let peak = linear.iter().fold(0.0f64, |m, w| m.max(w.abs()));
    let worst = fe
        .iter()
        .zip(&linear)
        .fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
    let fe_peak = fe.iter().fold(0.0f64, |m, w| m.max(w.abs()));
    eprintln!(
        "spin-up to {rate} rad/s: peak tip deflection {fe_peak:.4e} m (linear {peak:.4e}), \
         largest difference {worst:.3e} m = {:.2} % of the peak",
        100.0 * worst / peak
    );
    // Bounded and small: under a tenth of the 10 m length.
    assert!(fe_peak < 1.0, "tip deflection {fe_peak} m");
    assert!(worst < tolerance * peak, "{worst} against {peak}");
    let unstiffened_peak = unstiffened.iter().fold(0.0f64, |m, w| m.max(w.abs()));
    (fe_peak, unstiffened_peak)
}

/// The slow manoeuvre (W = 4 rad/s, about the first non-rotating frequency
/// of 3.8 rad/s): within 2 % of the peak of the linear solution (measured
/// 0.06 % of the 0.40 m peak).
#[test]
fn slow_spin_up_follows_the_linear_solution() {
    compare_spin_up(4.0, 0.02);
}

/// The fast one (W = 10 rad/s, 2.6 times the first frequency), where
/// linear models without the stiffening term diverge: bounded and within
/// 1 % of the linear solution that has it (measured 0.19 %: the deflection
/// is twice the slow case's, so the nonlinear terms the linear solution
/// lacks weigh more).
#[test]
fn fast_spin_up_stays_bounded_and_follows_the_stiffened_solution() {
    let (fe_peak, unstiffened_peak) = compare_spin_up(10.0, 0.01);
    eprintln!("the conventional linear model (no stiffening) peaks at {unstiffened_peak:.3e} m");
    // Above the first frequency, K_EI - Omega^2 M has a negative
    // eigenvalue: the model without stiffening runs away.
    assert!(unstiffened_peak > 100.0 * fe_peak);
}

/// The angular momentum about the hub axis of the beam's state: with the
/// nodal momenta the projections `p_i = int N_i rho v dX` (Eq. 34),
/// `sum_i (x_i p_y,i - y_i p_x,i + p_theta,i) = int (rhoA r_h x v + rhoI omega) dX`
/// with the interpolated positions `r_h`, exactly.
fn beam_angular_momentum(sim: &Simulation) -> f64 {
    sim.configuration()
        .unwrap()
        .chunks_exact(3)
        .zip(sim.momenta().unwrap().chunks_exact(3))
        .map(|(q, p)| q[0] * p[1] - q[1] * p[0] + p[2])
        .sum()
}

/// [`common::stiff_beam_on_a_free_hub`] (a very stiff unit beam deployed at
/// 0.2 m/s from 0.2 m to 1 m, without gravity, from a free hub of inertia
/// `inertia` and radius `radius` turning at 1 rad/s at the start). Returns
/// (time, hub rate, deployed length, total angular momentum) per step.
fn free_hub_deployment(radius: f64, inertia: f64, h: f64) -> Vec<[f64; 4]> {
    let params = common::stiff_beam_on_a_free_hub(radius, inertia, h);
    let mut sim = Simulation::new(params).unwrap();
    let mut out = Vec::new();
    let record = |sim: &Simulation| {
        [
            sim.time(),
            sim.hub_rate(),
            sim.deployed_length(),
            inertia * sim.hub_rate() + beam_angular_momentum(sim),
        ]
    };
    out.push(record(&sim));
    while sim.deployed_length() < 1.0 - 1e-9 {
        sim.step().expect("step");
        out.push(record(&sim));
    }
    out
}

/// Deployment spins a free hub down: in the rigid limit the rate follows
/// conservation of angular momentum, `Omega(t) = H / (J + J_beam(L(t)))`
/// with `J_beam = rhoA ((r + L)^3 - r^3) / 3 + rhoI L` (the beam turning
/// rigidly about the axis; the stowed boom, on the axis, has none), at
/// r = 0 and r > 0, and hub plus beam keep their angular momentum.
///
/// Measured (h = 2 ms, 1 ms): the largest deviation of the rate from the
/// closed form is 1.3e-6, 3.5e-7 of it, falling at second order (the
/// trapezoidal hub rate; the beam, at EA = 1e8, stretches by 5e-9 under
/// its centrifugal tension), and the total angular momentum drifts by
/// 1.1e-7, 2.2e-8 (r = 0) and 3.2e-8, 9.5e-9 (r = 0.3) over the
/// deployment: second order too, not round-off, because the
/// energy-conserving internal force conserves angular momentum only to
/// second order (see `core::element`), a stretched beam turning at 1 rad/s
/// being exactly where that shows.
#[test]
fn free_hub_spins_down_as_angular_momentum_conservation_says() {
    for radius in [0.0, 0.3] {
        let inertia = 0.5;
        let measure = |h: f64| {
            let run = free_hub_deployment(radius, inertia, h);
            let h0 = run[0][3];
            let inertia_of =
                |len: f64| inertia + ((radius + len).powi(3) - radius.powi(3)) / 3.0 + 1e-6 * len;
            let (mut worst_rate, mut worst_momentum) = (0.0f64, 0.0f64);
            for &[_, rate, len, momentum] in &run {
                let want = h0 / inertia_of(len);
                worst_rate = worst_rate.max((rate - want).abs() / want);
                worst_momentum = worst_momentum.max((momentum - h0).abs() / h0);
            }
            let last = run.last().unwrap();
            eprintln!(
                "r = {radius}, h = {h}: rate {:.6} -> {:.6} rad/s over {} steps; largest relative \
                 deviation from the closed form {worst_rate:.2e}, angular momentum drift {worst_momentum:.2e}",
                run[0][1],
                last[1],
                run.len() - 1
            );
            (worst_rate, worst_momentum, last[1] / run[0][1])
        };
        let (rate_coarse, momentum_coarse, spin_down) = measure(2e-3);
        let (rate_fine, momentum_fine, _) = measure(1e-3);
        // The spin-down is real: the beam's inertia about the axis grows
        // from 0.003 (0.06) to 0.33 (0.73) against the hub's 0.5.
        assert!(spin_down < 0.7, "r = {radius}: {spin_down}");
        assert!(rate_coarse / rate_fine > 3.0, "r = {radius}: rate order");
        assert!(rate_fine < 1e-6, "r = {radius}: {rate_fine}");
        assert!(
            momentum_coarse / momentum_fine > 3.0,
            "r = {radius}: momentum order"
        );
        assert!(momentum_fine < 5e-8, "r = {radius}: {momentum_fine}");
    }
}

/// At a constant hub rate the rotating frame is a steady one, so with the
/// length held the Jacobi integral `E - Omega H` of the beam is conserved
/// (the hub's work on the beam, `Omega` times the torque, is what changes
/// `E`). The scheme conserves `E` against the hub's work exactly and `H`
/// to second order in h, so the integral's drift over a large, nonlinear
/// vibration on a hub of radius 0.5 turning at twice the first frequency
/// must fall at second order as h halves, and be small.
#[test]
fn jacobi_integral_is_conserved_at_constant_rate() {
    let rate = 2.0 * 1.875104f64.powi(2);
    let drift = |h: f64| -> (f64, f64) {
        let mut sim = Simulation::new(spinning_beam(24, h, 0.5, rate)).unwrap();
        // A large transverse kick: tip velocity of 30 % of its rotation speed.
        let q = sim.configuration().unwrap().to_vec();
        let mut p = sim.momenta().unwrap().to_vec();
        let n = 24;
        for i in 0..=n {
            let x = i as f64 / n as f64;
            let weight = if i == 0 || i == n { 0.5 } else { 1.0 } / n as f64;
            p[3 * i + 1] += 0.3 * rate * 1.5 * x * x * weight;
        }
        sim.set_state(&q, &p).unwrap();
        let jacobi = |sim: &Simulation| {
            let s = sim.snapshot();
            s.energy.total() - rate * beam_angular_momentum(sim)
        };
        let start = jacobi(&sim);
        let vibration = sim.snapshot().energy.kinetic;
        let mut worst = 0.0f64;
        let steps = (2.0 / h).round() as usize;
        for _ in 0..steps {
            sim.step().expect("step");
            worst = worst.max((jacobi(&sim) - start).abs());
        }
        (worst, vibration)
    };
    let (coarse, scale) = drift(2e-3);
    let (fine, _) = drift(1e-3);
    eprintln!(
        "Jacobi integral drift over 2 s: {coarse:.3e} J at h = 2e-3, {fine:.3e} J at h = 1e-3 \
         (ratio {:.2}; kinetic energy {scale:.3e} J)",
        coarse / fine
    );
    assert!(
        coarse / fine > 3.0,
        "order below 2: ratio {}",
        coarse / fine
    );
    assert!(coarse < 1e-4 * scale, "{coarse} against {scale}");
}

/// Bad input: named errors, nothing panics.
#[test]
fn bad_hub_input_is_refused_by_name() {
    let key_of = |base: BaseParams| {
        let mut params = spinning_beam(8, 1e-3, 0.0, 0.0);
        params.base = base;
        Simulation::new(params).err().map(|e| e.key)
    };
    let prescribed = BaseParams {
        mode: BaseMode::Prescribed,
        ..BaseParams::default()
    };
    assert_eq!(
        key_of(BaseParams {
            hub_radius: -0.1,
            ..prescribed.clone()
        }),
        Some("base.hub_radius")
    );
    assert_eq!(
        key_of(BaseParams {
            initial_rate: f64::NAN,
            ..prescribed.clone()
        }),
        Some("base.initial_rate")
    );
    assert_eq!(
        key_of(BaseParams {
            mode: BaseMode::Free,
            ..BaseParams::default()
        }),
        Some("base.hub_inertia")
    );
    assert_eq!(
        key_of(BaseParams {
            mode: BaseMode::Free,
            hub_inertia: -1.0,
            ..BaseParams::default()
        }),
        Some("base.hub_inertia")
    );
    assert_eq!(
        key_of(BaseParams {
            hub_radius: 0.5,
            ..BaseParams::default()
        }),
        Some("base.hub_radius")
    );

    use boomsim::core::BaseCommandError;
    let mut sim = Simulation::new(spinning_beam(8, 1e-3, 0.2, 1.0)).unwrap();
    assert!(matches!(
        sim.set_commanded_hub_rate(f64::INFINITY),
        Err(BaseCommandError::NotFinite { .. })
    ));
    assert_eq!(sim.commanded_hub_rate(), 1.0);
    sim.set_commanded_hub_rate(1e9).unwrap();
    assert_eq!(sim.commanded_hub_rate(), 100.0);
    assert_eq!((sim.rejected_commands(), sim.clamped_commands()), (1, 1));
    let mut fixed = Simulation::new(common::held_unit_beam(
        common::unit_slender_beam(),
        common::tight_solver(8, 1e-3, TransportModel::RelativeToGrid),
    ))
    .unwrap();
    assert!(matches!(
        fixed.set_commanded_hub_rate(1.0),
        Err(BaseCommandError::FixedBase { .. })
    ));
}

/// A hub of radius 0.3 m whose rate is commanded 0 -> 3 -> -2 rad/s
/// (limited to 5 rad/s^2), under gravity, with the beam deploying at
/// 0.25 m/s or held: every step's energy balance closes (no step cut,
/// residual at round-off against the energy scale), and the hub's work on
/// the beam converges as h halves.
///
/// With the length held, `hub_work` is also the power of the reported
/// guide reaction, `Omega (M + r F_transverse)` (the root moves at
/// `r Omega` across the guide and turns at `Omega`), summed over the run:
/// two quadratures of the same work, agreeing to second order in h. (While
/// deploying they differ by the change of the root's kinematic momentum
/// with the grid, which the reaction counts and the energy balance puts in
/// its grid terms: 8.8e-4 of the work here, independent of h.)
#[test]
fn turning_hub_closes_every_steps_energy_balance() {
    let radius = 0.3;
    let run = |h: f64, speed: f64| -> (f64, f64) {
        let mut params = spinning_beam(24, h, radius, 0.0);
        params.beam = boomsim::core::BeamParams {
            axial_stiffness: 1e4,
            shear_stiffness: 1e4,
            ..common::unit_slender_beam()
        };
        params.environment.gravity = [0.0, -9.81];
        if speed > 0.0 {
            params.deployment.initial_length = 0.3;
            params.deployment.min_length = 0.2;
            params.deployment.speed = speed;
        }
        params.base.max_angular_acceleration = 5.0;
        let mut sim = Simulation::new(params).unwrap();
        let (mut work, mut power_work, mut worst_residual, mut scale) = (0.0, 0.0, 0.0f64, 0.0f64);
        let mut rate_before = sim.hub_rate();
        let steps = (2.8 / h).round() as usize;
        for k in 0..steps {
            let t = k as f64 * h;
            if (t - 0.2).abs() < 0.5 * h {
                sim.set_commanded_hub_rate(3.0).unwrap();
            } else if (t - 1.5).abs() < 0.5 * h {
                sim.set_commanded_hub_rate(-2.0).unwrap();
            }
            let info = sim.step().expect("step");
            assert_eq!(info.cuts, 0, "h = {h}, V = {speed}: step {k} was cut");
            let s = sim.snapshot();
            let b = s.energy_balance;
            work += b.hub_work;
            let mid_rate = 0.5 * (rate_before + s.hub.rate);
            power_work += h * mid_rate * (s.reaction.moment + radius * s.reaction.transverse_force);
            rate_before = s.hub.rate;
            scale = scale.max(s.energy.kinetic + s.energy.strain + s.energy.gravitational.abs());
            worst_residual = worst_residual.max(b.residual.abs());
        }
        eprintln!(
            "h = {h}, V = {speed}: hub work {work:.6e} J, reaction power {power_work:.6e} J; \
             worst step residual {worst_residual:.2e} J against {scale:.3e} J"
        );
        if speed > 0.0 {
            assert!(sim.deployed_length() > 0.9);
        }
        assert!(worst_residual < 1e-9 * scale, "h = {h}, V = {speed}");
        (work, power_work)
    };
    for speed in [0.25, 0.0] {
        let (coarse, coarse_power) = run(1e-3, speed);
        let (fine, fine_power) = run(5e-4, speed);
        assert!((coarse - fine).abs() < 2e-3 * fine.abs(), "V = {speed}");
        if speed == 0.0 {
            let (gap_coarse, gap_fine) = ((coarse - coarse_power).abs(), (fine - fine_power).abs());
            assert!(
                gap_coarse < 1e-3 * coarse.abs(),
                "{coarse} vs {coarse_power}"
            );
            assert!(
                gap_coarse / gap_fine > 3.0,
                "order: {gap_coarse} / {gap_fine}"
            );
        }
    }
}

/// The frames of a turning base: positions are in `boom_hub`, and `/tf`'s
/// `boom_hub` -> `boom_base` puts the guide frame exactly where the
/// clamped root node is (translation = root position, yaw = root angle;
/// the oracle is the solver's own root node, not the conversion), so that
/// the guide turns in RViz and Foxglove with the hub.
#[test]
fn the_guide_frame_turns_with_the_hub_on_tf() {
    use boomsim::wire::step::StepMessages;
    let mut sim = Simulation::new(spinning_beam(8, 1e-3, 0.4, 2.0)).unwrap();
    for _ in 0..700 {
        sim.step().unwrap();
    }
    let snap = sim.snapshot();
    let m = StepMessages::of(&snap);
    assert_eq!(m.state.header.frame_id, "boom_hub");
    assert!(m
        .shape
        .poses
        .iter()
        .all(|p| p.header.frame_id == "boom_hub"));
    let guide =
        m.tf.transforms
            .iter()
            .find(|t| t.child_frame_id == "boom_base")
            .expect("boom_hub -> boom_base on /tf");
    assert_eq!(guide.header.frame_id, "boom_hub");
    let root = snap.nodes[0];
    assert!((guide.transform.translation.x - root.x).abs() < 1e-12);
    assert!((guide.transform.translation.y - root.y).abs() < 1e-12);
    let q = guide.transform.rotation;
    let yaw = 2.0 * q.z.atan2(q.w);
    let wrapped = (yaw - root.theta).rem_euclid(std::f64::consts::TAU);
    assert!(
        wrapped.min(std::f64::consts::TAU - wrapped) < 1e-12,
        "{yaw} vs {}",
        root.theta
    );
    // 1.4 rad turned: the guide is far from its start.
    assert!(root.theta > 1.3);
}
