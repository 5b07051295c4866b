//! Free flight after release (the paper's example 1, Fig. 7), for a minute.
//!
//! Once the root clamp is removed the only external force is uniform
//! gravity, so the total linear momentum must change at exactly
//! `-(total mass) g` per second and the angular momentum about the centre
//! of mass must stay constant.
//!
//! * Linear momentum: the discrete internal force of every element sums to
//!   zero and the nodal gravity loads sum to the total weight, so the
//!   balance holds to the Newton tolerance at every step (1e-12 here),
//!   however far the beam has fallen (the convergence test's round-off
//!   floor scales with the size of the state; it used to scale with the
//!   beam length, and Newton failed after 7-10 s of fall).
//! * Angular momentum: the energy-conserving force is not orthogonal to
//!   the midpoint's infinitesimal rotation (`core::element`, "Angular
//!   momentum": no force on these unknowns can be both), so
//!   `J = sum (r_i - R) x p_i + p_theta,i` is conserved only to second order
//!   in the step. The test measures its drift at `h` and `h/2` and asserts
//!   the ratio of a second-order error (4, within 15 %) and a bound on the
//!   drift at the shipped step.
//! * The release: the momentum carried into free flight is the material
//!   momentum at the exit, so the momentum balance holds across the
//!   release step too, and the kinetic energy of the translating beam does
//!   not jump (the grid stops, the material keeps its velocity: the two
//!   projections differ only at the level of the mesh's resolution).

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

struct Flight {
    worst_p: f64,
    drift_j: f64,
    release_p: f64,
    /// The bound of `release_p`: one deployed mass per step is split
    /// between the clamped and the free sub-step of the release step.
    release_p_bound: f64,
    release_kinetic: f64,
    fall: f64,
}

fn fly(name: &str, h: f64, seconds: f64) -> Flight {
    let p = common::config(
        name,
        &[
            "solver.newton_tolerance=1e-12",
            &format!("solver.time_step={h}"),
        ],
    );
    let (m, g) = (p.beam.mass_per_length, p.environment.gravity);
    let mut sim = Simulation::new(p).unwrap();
    let mut before = sim.snapshot();
    while sim.phase() != Phase::Released {
        before = sim.snapshot();
        sim.step().unwrap();
    }
    let s0 = sim.snapshot();
    // Across the release step: the momentum balance with the clamp's
    // impulse of the step, and the kinetic energy.
    let (pb, _, _) = totals(&before, m);
    let (p0, j0, mass) = totals(&s0, m);
    // The release step's midpoint mass: the length grew during its clamped part.
    let release_mass = 0.5 * m * (before.deployed_length + s0.deployed_length);
    let release_p = (0..2)
        .map(|i| {
            let r = [s0.reaction.axial_force, s0.reaction.transverse_force][i];
            (p0[i] - pb[i] - h * (release_mass * g[i] + r)).abs() / pb[0].abs()
        })
        .fold(0.0, f64::max);
    let release_p_bound =
        m * (s0.deployed_length - before.deployed_length) * 9.80665 * h / pb[0].abs();
    // The step's energy balance closes across the release too.
    let b = s0.energy_balance;
    assert!(b.residual.abs() < 1e-9 * before.energy.kinetic, "{b:?}");
    let release_kinetic = (s0.energy.kinetic - before.energy.kinetic).abs() / before.energy.kinetic;
    let scale_p = mass * 9.80665 * 0.1 + p0[0].abs();
    let scale_j = j0.abs().max(mass * s0.deployed_length * s0.deployed_length);
    let (mut worst_p, mut drift_j) = (0.0f64, 0.0f64);
    let steps = (seconds / h).round() as usize;
    for k in 1..=steps {
        let info = sim.step().unwrap();
        assert_eq!(info.cuts, 0, "{name}: a cut at step {k}");
        let s = sim.snapshot();
        let (pk, jk, _) = totals(&s, m);
        let dt = k as f64 * h;
        let ep = ((pk[0] - p0[0] - mass * g[0] * dt).abs())
            .max((pk[1] - p0[1] - mass * g[1] * dt).abs());
        worst_p = worst_p.max(ep / (scale_p + mass * 9.80665 * dt));
        drift_j = drift_j.max((jk - j0).abs() / scale_j);
    }
    let s = sim.snapshot();
    Flight {
        worst_p,
        drift_j,
        release_p,
        release_p_bound,
        release_kinetic,
        fall: s0.tip.y - s.tip.y,
    }
}

#[test]
fn a_minute_of_free_flight_keeps_both_momenta() {
    for name in ["paper-ex1-nu100", "paper-ex1-nu20"] {
        let f = fly(name, 1e-3, 60.0);
        let half = fly(name, 5e-4, 2.0);
        let coarse = fly(name, 1e-3, 2.0);
        println!(
            "{name}: 60 s: linear momentum error {:.2e}, angular momentum drift {:.2e} \
             (2 s: {:.2e} at h, {:.2e} at h/2), release: momentum {:.2e}, kinetic energy {:.2e}, \
             fell {:.0} m",
            f.worst_p,
            f.drift_j,
            coarse.drift_j,
            half.drift_j,
            f.release_p,
            f.release_kinetic,
            f.fall
        );
        // It really falls for a minute: 1/2 g t^2 = 17.7 km.
        assert!(f.fall > 17_000.0, "{name}: {}", f.fall);
        // 60000 steps, each solved to the Newton tolerance (1e-12) or its
        // round-off floor: measured 0.7e-10..1.2e-10.
        assert!(f.worst_p < 1e-9, "{name}: {}", f.worst_p);
        assert!(
            f.release_p < f.release_p_bound,
            "{name}: {} (bound {})",
            f.release_p,
            f.release_p_bound
        );
        // One step of gravity's work, and the projection of the material
        // velocity `u + c q'` of the moving grid (it jumps at the nodes, q'
        // does) onto the free nodes: of the order of the mesh's resolution
        // of the slope jumps, below 1 % with the paper's six elements.
        assert!(f.release_kinetic < 1e-2, "{name}: {}", f.release_kinetic);
        let order = (coarse.drift_j / half.drift_j).log2();
        assert!((order - 2.0).abs() < 0.2, "{name}: order {order}");
        assert!(f.drift_j < 1e-4, "{name}: {}", f.drift_j);
    }
}
