//! A cantilever of fixed length (V = 0): natural frequencies and energy.
//!
//! Oracles:
//! * the Euler-Bernoulli clamped-free frequencies
//!   `omega_k = (beta_k L)^2 sqrt(EI / (m L^4))`, `beta_1 L = 1.8751040687`,
//!   `beta_2 L = 4.6940911330`; with EA = GA = 1e6 EI / L^2 and rhoI = 1e-6
//!   m L^2 the Timoshenko corrections are below 1e-5, far inside the 0.5 %
//!   asked of 48 elements. Each mode is excited alone by an initial velocity
//!   in its analytic shape and its period is measured from the zero
//!   crossings of the modal coordinate (the implicit midpoint rule shortens
//!   nothing here: its phase error `(omega h)^2 / 12` is 4e-5 for mode 2);
//! * energy conservation in free vibration without gravity: the one-point
//!   time integration is a midpoint rule, which conserves the energy of
//!   a linear system exactly and of a nonlinear one up to a bounded
//!   oscillation. The drift over 10^4 steps of a large-amplitude vibration
//!   (tip swinging 30 % of L) is reported and bounded.

mod common;

use boomsim::core::{Params, Simulation, TransportModel};

const BETA: [f64; 2] = [1.875_104_068_711_961, 4.694_091_132_974_175];

fn params(elements: usize, h: f64) -> Params {
    common::held_unit_beam(
        common::unit_slender_beam(),
        common::tight_solver(elements, h, TransportModel::RelativeToGrid),
    )
}

/// Clamped-free mode shape (fine for beta <= 5: no cancellation issue).
fn mode(beta: f64, x: f64) -> f64 {
    let sigma = (beta.cosh() + beta.cos()) / (beta.sinh() + beta.sin());
    let b = beta * x;
    b.cosh() - b.cos() - sigma * (b.sinh() - b.sin())
}

/// A beam started with transverse velocity `amplitude * shape(x)`.
fn excited(elements: usize, h: f64, amplitude: f64, beta: f64) -> Simulation {
    let mut sim = Simulation::new(params(elements, h)).unwrap();
    let q = sim.configuration().unwrap().to_vec();
    let mut p = vec![0.0; q.len()];
    let l = 1.0 / elements as f64;
    for i in 0..=elements {
        let weight = if i == 0 || i == elements { 0.5 * l } else { l };
        p[3 * i + 1] = weight * amplitude * mode(beta, q[3 * i]);
    }
    p[1] = 0.0;
    sim.set_state(&q, &p).unwrap();
    sim
}

fn measured_period(elements: usize, h: f64, beta: f64, periods: f64) -> f64 {
    let mut sim = excited(elements, h, 1e-4, beta);
    let omega = beta * beta;
    let steps = (periods * 2.0 * std::f64::consts::PI / omega / h) as usize;
    let l = 1.0 / elements as f64;
    let modal = |sim: &Simulation| -> f64 {
        let q = sim.configuration().unwrap();
        (0..=elements)
            .map(|i| {
                let w = if i == 0 || i == elements { 0.5 * l } else { l };
                w * mode(beta, q[3 * i]) * q[3 * i + 1]
            })
            .sum()
    };
    let mut crossings = Vec::new();
    let mut prev = modal(&sim);
    for k in 1..=steps {
        sim.step().unwrap();
        let cur = modal(&sim);
        if k > 1 && (prev < 0.0) != (cur < 0.0) {
            let frac = prev / (prev - cur);
            crossings.push((k as f64 - 1.0 + frac) * h);
        }
        prev = cur;
    }
    assert!(crossings.len() >= 4, "too few crossings");
    2.0 * (crossings[crossings.len() - 1] - crossings[0]) / (crossings.len() - 1) as f64
}

#[test]
fn first_two_frequencies_match_closed_form_at_48_elements() {
    for (k, &beta) in BETA.iter().enumerate() {
        let exact = 2.0 * std::f64::consts::PI / (beta * beta);
        let mut errors = Vec::new();
        for elements in [12, 24, 48] {
            let period = measured_period(elements, 1e-3, beta, 8.0);
            let err = (period - exact).abs() / exact;
            println!("mode {}: {elements} elements: period {period:.6} s, exact {exact:.6} s, error {err:.2e}", k + 1);
            errors.push(err);
        }
        // Measured at 48 elements: 4.7e-5 (mode 1) and 9.9e-4 (mode 2),
        // falling by 4.0..4.4 per halving of the element (second order; the
        // time step's share is far smaller). Bounds: the measured error
        // with a margin of a quarter, and the order.
        let bound = [6e-5, 1.25e-3][k];
        assert!(errors[2] < bound, "mode {}: {:.3e}", k + 1, errors[2]);
        for pair in errors.windows(2) {
            let order = (pair[0] / pair[1]).log2();
            assert!(
                (order - 2.0).abs() < 0.3,
                "mode {}: order {order} {errors:?}",
                k + 1
            );
        }
    }
}

#[test]
fn free_vibration_energy_stays_bounded_over_ten_thousand_steps() {
    // Conserved up to the Newton error at any amplitude (the discrete force
    // does the exact work of the strain energy): measured 1.8e-10 at the
    // small amplitude, where the energy is 1e-8 of the large one and the
    // residual's round-off floors weigh more, and 2.5e-12 with the tip
    // swinging half a length (the midpoint rule it replaced drifted 3e-5
    // there). Bounds: the measured drift times ten.
    for (amplitude, bound) in [(1e-4, 2e-9), (1.0, 3e-11)] {
        let mut sim = excited(24, 1e-3, amplitude, BETA[0]);
        let e0 = sim.snapshot().energy.total();
        let mut worst: f64 = 0.0;
        let mut tip_max: f64 = 0.0;
        let mut cuts = 0;
        for _ in 0..10_000 {
            cuts += sim.step().unwrap().cuts;
            let s = sim.snapshot();
            worst = worst.max((s.energy.total() - e0).abs() / e0);
            tip_max = tip_max.max(s.tip.y.abs());
        }
        println!(
            "initial velocity amplitude {amplitude}: tip swings to {tip_max:.3} L, \
             largest relative energy deviation over 1e4 steps {worst:.3e}"
        );
        assert!(worst < bound, "{worst}");
        // Regression: the rotational rows' residual scale once lacked the
        // shear-force round-off, so Newton stalled just above the tolerance
        // at large amplitude and every step was cut many times.
        assert_eq!(cuts, 0, "Newton needed step cuts");
    }
}
