//! The reaction of the guide on the beam (`Snapshot::reaction`).
//!
//! Oracles from outside the solver:
//!
//! * **Momentum balance.** Newton's second law for the deployed part as a
//!   whole: the total momentum `P = sum p_i` changes over a step by exactly
//!   `h (M_h g + R)`, `M_h = rhoA (L1 + L2)/2` the deployed mass at the
//!   step's midpoint, whatever the speed history (the element forces are
//!   internal; the material pushed through the exit is accounted for in `R`).
//!   Checked step by step while the speed is jogged (out, back, stop); the
//!   tolerance is the Newton residual summed over the nodes.
//! * **Statics.** A beam deployed slowly from a guide tilted 30 degrees up,
//!   with damping so that it stays quasi-static: the guide carries the
//!   weight, `R = -M g` (axial drive force `rhoA L g sin 30`), and its
//!   moment balances the moment of the weight about the exit,
//!   `R_theta = -int rhoA (r x g) ds`, evaluated on the static solution of
//!   the same beam at the same length (`solve_static`, an independent
//!   Newton solve of the equilibrium equations). The deviation allowed is
//!   the quasi-static error of a speed of 1 mm/s (the inertia of the
//!   slowly changing shape and the momentum flux `rhoA V^2`).

mod common;

use boomsim::core::{solve_static, Phase, Simulation, Snapshot, StaticProblem};

fn total_momentum(s: &Snapshot) -> [f64; 2] {
    s.momenta
        .iter()
        .fold([0.0, 0.0], |acc, m| [acc[0] + m.px, acc[1] + m.py])
}

#[test]
fn momentum_changes_by_weight_plus_reaction_step_by_step() {
    let mut p = common::config(
        "paper-ex2-v40",
        &["solver.elements=16", "solver.newton_tolerance=1e-12"],
    );
    p.deployment.max_acceleration = 50.0;
    let (m, g, h) = (
        p.beam.mass_per_length,
        p.environment.gravity,
        p.solver.time_step,
    );
    let max_speed = p.deployment.max_speed;
    let mut sim = Simulation::new(p).unwrap();
    let mut prev = sim.snapshot();
    let mut worst: f64 = 0.0;
    let mut checked = 0;
    for k in 0..3000 {
        // Jog: full speed out, half speed back, a stop.
        let command = match (k / 400) % 3 {
            0 => max_speed,
            1 => -0.5 * max_speed,
            _ => 0.0,
        };
        sim.set_commanded_speed(command).unwrap();
        sim.step().unwrap();
        let s = sim.snapshot();
        if s.phase == Phase::Released {
            break;
        }
        let (p1, p2) = (total_momentum(&prev), total_momentum(&s));
        let mass = m * 0.5 * (prev.deployed_length + s.deployed_length);
        let r = [s.reaction.axial_force, s.reaction.transverse_force];
        let scale = p1[0].abs().max(p1[1].abs()) + h * (mass * 9.81 + r[0].abs() + r[1].abs());
        for i in 0..2 {
            let error = p2[i] - p1[i] - h * (mass * g[i] + r[i]);
            worst = worst.max(error.abs() / scale);
        }
        checked += 1;
        prev = s;
    }
    println!("momentum balance over {checked} steps: worst relative error {worst:.2e}");
    assert!(checked > 2000);
    // The free rows are solved to 1e-12 of their largest terms (or to the
    // round-off floor of 64 machine epsilons of the inertia and stiffness
    // terms), 17 nodes add up, and at a stop the total momentum is a small
    // remainder of nodal terms up to a few hundred times larger: measured
    // 1.4e-10 relative to the momentum terms of the step.
    assert!(worst < 1e-9, "{worst:e}");
}

#[test]
fn a_slow_deployment_hangs_on_the_guide_with_the_static_reaction() {
    let angle = 30f64.to_radians();
    let g = 9.80665;
    let gravity = [-g * angle.sin(), -g * angle.cos()];
    let mut p = common::config(
        "default",
        &[
            "deployment.initial_length=0.3",
            "deployment.speed=0.001",
            "solver.elements=16",
            "solver.time_step=2e-3",
            "beam.damping_time=0.02",
        ],
    );
    p.environment.gravity = gravity;
    let (m, length) = (p.beam.mass_per_length, 0.5);
    let problem = |p: &boomsim::core::Params, length: f64| StaticProblem {
        length,
        ..StaticProblem::full_length(p)
    };
    let mut sim = Simulation::new(p.clone()).unwrap();
    while sim.deployed_length() < length {
        sim.step().unwrap();
    }
    let s = sim.snapshot();
    let statics = solve_static(&problem(&p, s.deployed_length)).unwrap();
    // Moment of the weight about the exit on the static shape: lumped as
    // the trapezoidal rule of int rhoA (r x g) ds.
    let n = statics.nodes.len() - 1;
    let ds = s.deployed_length / n as f64;
    let weight_moment: f64 = statics
        .nodes
        .iter()
        .enumerate()
        .map(|(i, r)| {
            let w = if i == 0 || i == n { 0.5 } else { 1.0 };
            w * m * ds * (r.x * gravity[1] - r.y * gravity[0])
        })
        .sum();
    let weight = m * s.deployed_length * g;
    let axial = -m * s.deployed_length * gravity[0];
    let transverse = -m * s.deployed_length * gravity[1];
    println!(
        "L = {:.4} m: axial {:.6} N (static {axial:.6}), transverse {:.6} N (static {transverse:.6}), \
         moment {:.6} N m (static {:.6})",
        s.deployed_length,
        s.reaction.axial_force,
        s.reaction.transverse_force,
        s.reaction.moment,
        -weight_moment
    );
    // Quasi-static to about 1e-3 of the weight: a deployment at 1 mm/s
    // moves the shape on a time scale of minutes while its first mode
    // (about 20 rad/s at 0.5 m) is damped in a fraction of a second.
    assert!((s.reaction.axial_force - axial).abs() < 1e-3 * weight);
    assert!((s.reaction.transverse_force - transverse).abs() < 1e-3 * weight);
    assert!(
        (s.reaction.moment + weight_moment).abs() < 2e-3 * weight_moment.abs(),
        "moment {} vs {}",
        s.reaction.moment,
        -weight_moment
    );
}
