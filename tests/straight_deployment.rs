//! No gravity, no disturbance: the beam deploys perfectly straight.
//!
//! With the midpoint grid and the trapezoidal length update (see
//! `core::dynamics`), an undeformed straight beam moving with the phantom is
//! an exact solution of the discrete equations, so the tip must sit at
//! `(L(t), 0)` to round-off for constant speed. A varying speed compresses
//! or stretches the beam axially (the guide must push to accelerate it,
//! `N = -m dV/dt (L - x)`): the beam stays straight to round-off and its
//! tip lags `L(t)` by the quasi-static shortening `m |dV/dt| L^2 / (2 EA)`
//! plus the axial waves that every change of acceleration starts. By linear
//! superposition of step responses (each oscillates about its static value
//! with at most that amplitude), the lag is bounded by
//! `m L^2 / (2 EA) (|dV/dt| + sum |jumps of dV/dt|)`.

mod common;

use boomsim::core::{Phase, Simulation};

/// Also with Kelvin-Voigt damping: the material of a straight beam
/// deploying at constant speed is not strained, so nothing may be damped
/// (the damping once saw the grid's stretch as a strain rate and
/// compressed a deploying beam by `eta V / L`, dissipating
/// `eta EA V^2 / L`: about 160 W half way out here).
#[test]
fn constant_speed_tip_is_at_deployed_length_to_round_off() {
    for (elements, damping) in [
        ("solver.elements=6", "beam.damping_time=0"),
        ("solver.elements=24", "beam.damping_time=0"),
        ("solver.elements=24", "beam.damping_time=1e-3"),
    ] {
        let p = common::config(
            "paper-ex1-nu100",
            &["environment.gravity=[0.0, 0.0]", elements, damping],
        );
        let mut sim = Simulation::new(p).unwrap();
        let mut worst: f64 = 0.0;
        while sim.phase() == Phase::Deploying {
            sim.step().unwrap();
            let s = sim.snapshot();
            if s.phase != Phase::Deploying {
                break;
            }
            let n = s.nodes.len() - 1;
            for (i, node) in s.nodes.iter().enumerate() {
                let x_ref = s.deployed_length * i as f64 / n as f64;
                worst = worst
                    .max((node.x - x_ref).abs())
                    .max(node.y.abs())
                    .max(node.theta.abs());
            }
            if s.phase == Phase::Deploying {
                assert!((s.tip.vx - s.applied_speed).abs() < 1e-9 * s.applied_speed);
            }
            assert!(s.tip.vy.abs() < 1e-12);
            // Nothing strained, nothing dissipated (round-off of strains
            // of 1e-16 in the quadratic form).
            assert!(
                s.energy_balance.dissipation < 1e-20,
                "{damping}: {:e}",
                s.energy_balance.dissipation
            );
        }
        println!(
            "{elements}, {damping}: largest deviation from the straight phantom {worst:.3e} m"
        );
        assert!(worst < 1e-13, "{worst}");
    }
}

#[test]
fn released_straight_beam_flies_on_at_the_ejection_speed() {
    let p = common::config("paper-ex1-nu100", &["environment.gravity=[0.0, 0.0]"]);
    let v = p.deployment.speed;
    let full = p.deployment.max_length;
    let mut sim = Simulation::new(p).unwrap();
    let mut released = false;
    for _ in 0..2000 {
        released |= sim.step().unwrap().released;
    }
    assert!(released);
    let s = sim.snapshot();
    assert_eq!(s.phase, Phase::Released);
    // Released when L = full: t_rel = (full - L0) / V; afterwards x = full + V (t - t_rel).
    let l0 = sim.params().deployment.initial_length;
    let t_rel = (full - l0) / v;
    let x_expected = full + v * (s.time - t_rel);
    println!("tip x {:.12} expected {:.12}", s.tip.x, x_expected);
    assert!(
        (s.tip.x - x_expected).abs() < 1e-9 * full,
        "{} vs {}",
        s.tip.x,
        x_expected
    );
    for node in &s.nodes {
        assert!(node.y.abs() < 1e-13 && node.theta.abs() < 1e-13);
    }
    // Every node moves at V.
    let m_total = sim.params().beam.mass_per_length * full;
    let px: f64 = s.momenta.iter().map(|m| m.px).sum();
    assert!((px - m_total * v).abs() < 1e-9 * m_total * v);
}

#[test]
fn varying_speed_keeps_the_beam_straight_with_axial_strain_only() {
    let p = common::config(
        "paper-ex1-nu100",
        &[
            "environment.gravity=[0.0, 0.0]",
            "deployment.speed=0.0",
            "deployment.max_acceleration=40.0",
            "solver.elements=12",
            // Resolve the axial waves (period 4 L / sqrt(EA / m) >= 0.6 ms).
            "solver.time_step=1e-5",
        ],
    );
    let (m, ea, a) = (
        p.beam.mass_per_length,
        p.beam.axial_stiffness,
        p.deployment.max_acceleration,
    );
    let mut sim = Simulation::new(p).unwrap();
    let mut worst_lag: f64 = 0.0;
    let h = sim.params().solver.time_step;
    let (mut v_prev, mut acc_prev, mut jumps) = (sim.applied_speed(), 0.0f64, 0.0f64);
    for i in 0..15000 {
        // Accelerate, then slow down, then speed up again.
        let cmd = if (i / 3000) % 2 == 0 { 2.0 } else { 0.5 };
        sim.set_commanded_speed(cmd).unwrap();
        sim.step().unwrap();
        let s = sim.snapshot();
        for node in &s.nodes {
            assert!(node.y.abs() < 1e-14 && node.theta.abs() < 1e-14, "{node:?}");
        }
        let acc = (s.applied_speed - v_prev) / h;
        jumps += (acc - acc_prev).abs();
        (v_prev, acc_prev) = (s.applied_speed, acc);
        assert!(acc.abs() <= a * (1.0 + 1e-9));
        let bound = m * s.deployed_length.powi(2) / (2.0 * ea) * (acc.abs() + jumps) * 1.001;
        let lag = (s.tip.x - s.deployed_length).abs();
        if bound > 0.0 {
            worst_lag = worst_lag.max(lag / bound);
        }
        assert!(
            lag <= bound + 1e-15,
            "t = {}: lag {lag:.3e} > {bound:.3e}",
            s.time
        );
    }
    println!("largest tip lag / superposition bound = {worst_lag:.3}");
    // The lag is really there (the axial inertia force acts).
    assert!(worst_lag > 0.05);
}
