//! Ten minutes of a commanded boom: the regime a node lives in.
//!
//! The embedded default boom (1.5 m steel strip, 24 elements, 1 ms steps)
//! fed a new speed command every 100 ms, uniformly in [-0.1, 0.15] m/s,
//! for 600 s of simulated time (600,000 steps): it deploys, reverses,
//! retracts to its stub, runs into full length and holds, over and over.
//! With the midpoint internal force a node fed exactly this froze at 279 s
//! and 344 s (2 of 2 soaks) and 6 of 6 offline variants failed between 185
//! and 353 s, after thousands of "converged" steps with up to 3e11 J.
//!
//! Oracles, from outside the solver: the tip never leaves the reach of the
//! beam (`|tip| <= 1.05 L`, stretch aside); the kinetic energy stays
//! bounded: damped, at the scale of the drive's own (`rhoA L V_max^2 / 2 =
//! 0.012 J`; measured at most 0.059 J with the vibration, bound 1 J);
//! undamped, the beam keeps what every retraction pumps in (the spaghetti
//! effect; measured at most 0.59 J, bound 10 J, ten orders of magnitude
//! below the midpoint scheme's 3e11 J); every step's energy balance closes
//! (`|residual|` at Newton tolerance of the run's 10.9 J energy scale:
//! bound 1e-8 J, measured 1e-12 and 6e-12 J); no step is cut and Newton
//! needs a handful of iterations (measured at most 6 and 7). As shipped
//! (damped) and undamped.

mod common;

use boomsim::core::Simulation;
use common::xorshift::Xorshift64;

fn soak(damped: bool) {
    let mut sets = vec!["solver.time_step=1e-3".to_string()];
    if !damped {
        sets.push("beam.damping_time=0".to_string());
    }
    let p = boomsim::config::load(None, &sets).unwrap().params;
    let mut sim = Simulation::new(p).unwrap();
    // A fixed, reproducible command sequence (tests/common/xorshift.rs).
    let mut random = Xorshift64::new(0x2545_f491_4f6c_dd1d);
    let mut snap = sim.snapshot();
    let (mut reach, mut kinetic, mut residual, mut iterations) = (0.0f64, 0.0f64, 0.0f64, 0);
    let (mut shortest, mut longest) = (f64::INFINITY, 0.0f64);
    for step in 0..600_000u32 {
        if step % 100 == 0 {
            sim.set_commanded_speed(-0.1 + 0.25 * random.uniform())
                .unwrap();
        }
        let info = sim
            .step()
            .unwrap_or_else(|e| panic!("damped {damped}, step {step}: {e}"));
        assert_eq!(info.cuts, 0, "damped {damped}: a cut at step {step}");
        iterations = iterations.max(info.newton_iterations);
        sim.write_snapshot(&mut snap);
        reach = reach.max(snap.tip.x.hypot(snap.tip.y) / snap.deployed_length);
        kinetic = kinetic.max(snap.energy.kinetic);
        residual = residual.max(snap.energy_balance.residual.abs());
        shortest = shortest.min(snap.deployed_length);
        longest = longest.max(snap.deployed_length);
    }
    println!(
        "damped {damped}: length {shortest:.3}..{longest:.3} m, tip within {reach:.4} L, \
         kinetic energy at most {kinetic:.3e} J, |energy residual| at most {residual:.2e} J, \
         at most {iterations} Newton iterations"
    );
    // It really went through the whole travel, stub to full length.
    assert!(shortest < 0.11 && longest > 1.49);
    assert!(reach <= 1.05, "{reach}");
    assert!(kinetic < if damped { 1.0 } else { 10.0 }, "{kinetic}");
    assert!(residual < 1e-8, "{residual:e}");
    assert!(iterations <= 10, "{iterations}");
}

#[test]
fn ten_minutes_of_random_speed_commands_as_shipped() {
    soak(true);
}

#[test]
fn ten_minutes_of_random_speed_commands_undamped() {
    soak(false);
}
