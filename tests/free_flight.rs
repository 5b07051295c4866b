//! Free flight after release (the paper's example 1, Fig. 7).
//!
//! Once the root clamp is removed the only external force is uniform
//! gravity, so the total linear momentum must change at exactly
//! `-(total mass) g` per second and the angular momentum about the centre of
//! mass must stay constant. The discrete scheme has both properties exactly
//! (its nodal gravity forces sum to the total weight; its discrete
//! Lagrangian is invariant under rotations, so the discrete Noether momentum
//! `sum (r_i - R) x p_i + p_theta,i` is conserved), hence the tolerance is
//! the Newton tolerance, not a discretization error.

mod common;

use boomsim::core::{Phase, Simulation, Snapshot};

fn totals(s: &Snapshot, m: f64) -> ([f64; 2], f64, f64) {
    let n = s.nodes.len() - 1;
    let l = s.deployed_length / n as f64;
    let lumped = |i: usize| if i == 0 || i == n { 0.5 * m * l } else { m * l };
    let mass: f64 = (0..=n).map(lumped).sum();
    let cm = (0..=n).fold([0.0, 0.0], |acc, i| {
        [
            acc[0] + lumped(i) * s.nodes[i].x / mass,
            acc[1] + lumped(i) * s.nodes[i].y / mass,
        ]
    });
    let p = s
        .momenta
        .iter()
        .fold([0.0, 0.0], |acc, q| [acc[0] + q.px, acc[1] + q.py]);
    let j: f64 = s
        .nodes
        .iter()
        .zip(&s.momenta)
        .map(|(r, q)| (r.x - cm[0]) * q.py - (r.y - cm[1]) * q.px + q.ptheta)
        .sum();
    (p, j, mass)
}

#[test]
fn momentum_changes_by_weight_and_angular_momentum_is_conserved() {
    for name in ["paper-ex1-nu100", "paper-ex1-nu20"] {
        let p = common::config(name, &["solver.newton_tolerance=1e-12"]);
        let (m, g) = (p.beam.mass_per_length, p.environment.gravity);
        let h = p.solver.time_step;
        let mut sim = Simulation::new(p).unwrap();
        while sim.phase() != Phase::Released {
            sim.step().unwrap();
        }
        let s0 = sim.snapshot();
        let (p0, j0, mass) = totals(&s0, m);
        let scale_p = mass * 9.80665 * 0.1 + p0[0].abs();
        let scale_j = mass * s0.deployed_length * s0.applied_speed.abs().max(1.0);
        let (mut worst_p, mut worst_j) = (0.0f64, 0.0f64);
        for k in 1..=1000 {
            sim.step().unwrap();
            let s = sim.snapshot();
            let (pk, jk, _) = totals(&s, m);
            let dt = k as f64 * h;
            let ep = ((pk[0] - p0[0] - mass * g[0] * dt).abs())
                .max((pk[1] - p0[1] - mass * g[1] * dt).abs());
            worst_p = worst_p.max(ep / scale_p);
            worst_j = worst_j.max((jk - j0).abs() / scale_j);
        }
        println!("{name}: linear momentum error {worst_p:.2e}, angular momentum drift {worst_j:.2e} (relative)");
        assert!(worst_p < 1e-9, "{name}: {worst_p}");
        assert!(worst_j < 1e-9, "{name}: {worst_j}");
        // It really falls and tumbles.
        let s = sim.snapshot();
        assert!(s.tip.y < s0.tip.y);
    }
}
