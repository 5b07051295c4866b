//! The rotary transport of the spatial rod on the moving grid (module docs
//! of `core::spatial::deploy`, "The rotary transport", (R1)-(R9)): the
//! material passing a grid node spins at `W + c K`, so the nodal rigid
//! bodies carry the material momentum `pi_i = R_i J_i (W_i + c_i K_i)`, the
//! elements a gyroscopic and a centrifugal term on their curvature, and the
//! clamped root the spin of the material leaving the guide.
//!
//! Oracles: the planar `Simulation` (independent code whose rotary inertia
//! is a field of density `rhoI` on the grid, its transport carried by the
//! kinetic matrices `M1`, `M2`, `M3`) and the convergence order of the
//! difference; the energy balance of every step (a conservation law: the
//! Jacobi integral of the frozen grid plus the grid's work).

#[path = "common/spatial_rod.rs"]
mod spatial_rod;

use boomsim::core::spatial::SpatialDeployment;
use boomsim::core::{AtFullLength, Params, Simulation, TipParams};
use spatial_rod::{spatial, Rod};

/// The shared compared strip (`EI = 1`, `rhoA = 1`, gravity -1 m/s^2
/// along y) with a heavy section `rhoI` (`rho J = 2 rhoI` in the spatial
/// problem), `elements` from the 0.5 m start, deployed at up to 1 m/s.
fn heavy(elements: usize, h: f64, rotary: f64, max_acceleration: f64) -> Params {
    let mut p = spatial_rod::params(&Rod {
        elements,
        time_step: h,
        rotary_inertia: rotary,
        max_acceleration,
        at_full_length: AtFullLength::Hold,
    });
    p.deployment.max_speed = 1.0;
    p
}

/// The deployment at 1 m/s (from rest, 20 m/s^2) from 0.5 m for 0.45 s
/// in both models: the largest tip distance between them and the mean of
/// each model's guide reaction moment over the run [N m].
fn deployment_against_planar(elements: usize, h: f64, rotary: f64) -> (f64, [f64; 2]) {
    let p = heavy(elements, h, rotary, 20.0);
    let mut planar = Simulation::new(p.clone()).unwrap();
    let mut rod = SpatialDeployment::new(spatial(&p, 0.0)).unwrap();
    let mut worst = 0.0f64;
    let steps = (0.45 / h).round() as usize;
    let mut moments = [0.0; 2];
    let n = elements;
    for k in 0..steps {
        planar.set_commanded_speed(1.0).unwrap();
        rod.set_commanded_speed(1.0).unwrap();
        planar.step().unwrap();
        let info = rod.step().unwrap();
        assert_eq!(rod.deployed_length(), planar.deployed_length(), "step {k}");
        moments[0] += planar.snapshot().reaction.moment / steps as f64;
        moments[1] += info.reaction.moment[2] / steps as f64;
        let q = planar.configuration().unwrap();
        let s = rod.node(n);
        assert_eq!(s.position[2], 0.0, "step {k}: the tip left the plane");
        worst = worst.max((s.position[0] - q[3 * n]).hypot(s.position[1] - q[3 * n + 1]));
    }
    (worst, moments)
}

/// (a) In the plane, a heavy section (`rhoI / (rhoA l^2)` from 0.06 at 12
/// elements of the 0.5 m start to 0.26 at 48 of the 0.95 m end, `rhoI` 1e-4;
/// ten times that at 1e-3), the step and the mesh halved together
/// (`(n, h)` = (6, 4 ms) to (48, 0.5 ms)): the two models are different
/// second-order discretizations of the same equations, so their difference
/// must fall at second order. Measured without the transport (the nodal
/// bodies carrying `W_grid` only): at 1e-4 1.14e-5, 7.9e-6, 5.9e-6,
/// 4.4e-6 m, at 1e-3 6.4e-5, 1.3e-4, 6.2e-5, 4.2e-5 m (the model
/// difference: the ratios 1.3 and 1.5 at the finest halving); with it, at
/// 1e-4 8.0e-6, 5.6e-6, 2.6e-6, 7.1e-7 m, at 1e-3 3.1e-5, 9.0e-5, 2.8e-5,
/// 7.1e-6 m (3.7 and 3.9 at the finest halving; first order would give
/// 2). Asserted: above 3 at the finest halving for both, and above 2.8 at
/// both last halvings at 1e-3. The mean guide reaction moments must agree
/// likewise (the spin flux `rhoI c^2 K` that the guide supplies is part of
/// them).
#[test]
fn heavy_section_deployment_converges_to_the_planar_model_at_second_order() {
    for rotary in [1e-4, 1e-3] {
        let runs: Vec<(f64, [f64; 2])> = [(6, 4e-3), (12, 2e-3), (24, 1e-3), (48, 5e-4)]
            .iter()
            .map(|&(n, h)| deployment_against_planar(n, h, rotary))
            .collect();
        let tip: Vec<f64> = runs.iter().map(|r| r.0).collect();
        let moment: Vec<f64> = runs.iter().map(|r| (r.1[0] - r.1[1]).abs()).collect();
        println!(
            "rhoI {rotary:e}: tip apart {tip:?} m; mean reaction moments {:?}, apart {moment:?}",
            runs.iter().map(|r| r.1).collect::<Vec<_>>()
        );
        assert!(tip[2] > 3.0 * tip[3], "rhoI {rotary:e}: {tip:?}");
        assert!(moment[2] > 3.0 * moment[3], "rhoI {rotary:e}: {moment:?}");
        if rotary == 1e-3 {
            assert!(tip[1] > 2.8 * tip[2], "rhoI {rotary:e}: {tip:?}");
        }
    }
}

/// The commanded speed at `t`: deploy at 1 m/s, stop, deploy, retract.
fn schedule(t: f64) -> f64 {
    if t < 0.3 {
        1.0
    } else if t < 0.45 {
        0.0
    } else if t < 0.7 {
        1.0
    } else {
        -1.0
    }
}

/// The schedule with abrupt stops (1e4 m/s^2: within a step) down to the
/// stub, gravity `gz` across the plane, a tip body, the high-frequency
/// dissipation `chi`: the largest step residual over the balance's scale
/// and the largest |z|.
fn balance(rotary: f64, gz: f64, chi: f64) -> (f64, f64) {
    let (n, h) = (12, 1e-3);
    let mut p = heavy(n, h, rotary, 1e4);
    p.solver.high_frequency_dissipation = chi;
    p.tip = Some(TipParams {
        mass: 0.1,
        inertia: [1e-4, 2e-4, 1e-4],
    });
    let mut rod = SpatialDeployment::new(spatial(&p, gz)).unwrap();
    let (mut worst, mut z) = (0.0f64, 0.0f64);
    let mut reached = [false; 2];
    for k in 0..(1.6 / h).round() as usize {
        rod.set_commanded_speed(schedule(k as f64 * h)).unwrap();
        let before = rod.energies();
        let info = rod.step().unwrap();
        let after = rod.energies();
        let b = info.balance;
        assert_eq!(b.change, after.total() - before.total());
        let scale = spatial_rod::balance_scale(&b, &after).max(b.numerical_dissipation.abs());
        worst = worst.max(b.residual.abs() / scale);
        reached[0] |= rod.deployed_length() == 1.0;
        reached[1] |= rod.deployed_length() == 0.2;
        for i in 0..rod.nodes() {
            z = z.max(rod.node(i).position[2].abs());
        }
    }
    assert_eq!(reached, [true, true], "full length and the stub reached");
    (worst, z)
}

/// (b) The energy balance of every step with the transport's terms (their
/// power booked as the flux `Phi_rot` and the spin of the material at the
/// root, (R7)-(R8)) closes to Newton's tolerance, as without them
/// (`tests/spatial_deploy.rs`, 1e-10 of the scale asserted there), at
/// `rhoI = 1e-3` (`rhoI / (rhoA l^2)` 0.6 on the 0.5 m start), in the
/// plane and out of it, deploying, stopping abruptly, retracting to the
/// stub; and with the high-frequency dissipation (its nodal bodies' (X6)
/// carry the transport's offset as the conserving ones do).
#[test]
fn energy_balance_closes_with_the_rotary_transport_through_abrupt_stops_and_retraction() {
    for (gz, chi) in [(0.0, 0.0), (0.5, 0.0), (0.5, 0.5)] {
        let (worst, z) = balance(1e-3, gz, chi);
        println!(
            "gz {gz}, chi {chi}: largest step residual {worst:.2e} of its scale, |z| {z:.3} m"
        );
        assert!(worst < 1e-10, "gz {gz}, chi {chi}: {worst:e}");
        assert_eq!(z > 0.01, gz != 0.0, "gz {gz}: |z| {z}");
    }
}

/// The transport's terms in Newton's tangent (module docs of
/// `core::spatial::deploy`, (R9)): the heavy section deploying at 1 m/s out
/// of the plane (24 elements, h = 1 ms, 0.45 s) takes the iterations it
/// takes without the transport, 3.00 a step measured; 3.98 (`rhoI` 1e-4)
/// and 4.94 (1e-3) with the rotary transport left out of the tangent (the
/// linear convergence of an inexact tangent). Asserted: at most 3.2 a
/// step, no cut.
#[test]
fn newton_keeps_its_iterations_with_the_transport_in_the_tangent() {
    for rotary in [1e-4, 1e-3] {
        let h = 1e-3;
        let p = heavy(24, h, rotary, 20.0);
        let mut rod = SpatialDeployment::new(spatial(&p, 0.5)).unwrap();
        let steps = (0.45 / h).round() as usize;
        let (mut iterations, mut cuts) = (0, 0);
        for _ in 0..steps {
            rod.set_commanded_speed(1.0).unwrap();
            let info = rod.step().unwrap();
            iterations += info.newton_iterations;
            cuts += info.cuts;
        }
        let per_step = f64::from(iterations) / steps as f64;
        println!("rhoI {rotary:e}: {per_step:.3} Newton iterations a step, {cuts} cuts");
        assert!(per_step <= 3.2, "rhoI {rotary:e}: {per_step}");
        assert_eq!(cuts, 0);
    }
}
