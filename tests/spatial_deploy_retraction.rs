//! The retraction to the stub: the spatial rod on the moving grid
//! (`core::spatial::deploy`) against the planar `Simulation` (the
//! independent, separately validated code), in the plane.
//!
//! What `tests/spatial_deploy.rs` measured and left unexplained: the two
//! models' shapes converge toward each other in the deployment and the
//! hold, but in the retraction to the stub the difference did not fall
//! from h = 4 to 1 ms. Measured since (module docs of
//! `core::spatial::deploy`, "The retraction to the stub"): the difference
//! does not depend on the rotary inertia (the same to 1 % for `rhoI`
//! 1e-10 and 1e-8, so neither the lumped rotary inertia nor its
//! transport term, left out when this was measured, is the cause at the
//! tests' `rhoI`); it grows as the rod
//! gets shorter and with more elements; it is there without the stub
//! event (it grows before the stub, and with the drive braking gently).
//! Its cause is the energy the retraction puts into the vibration: after
//! the deployment, the abrupt stop and the hold of that test the rod
//! carries 0.08 J at full length and on the stub 0.9-1.5 J braking at
//! 20 m/s^2, 2.5-6.4 J stopping abruptly, varying with `h` in each model
//! alone, so not converged at those steps (the vibration
//! energy grows as the length shrinks, the frequencies rise as `1/L^2` in
//! bending and `1/L` axially), and on the 17 mm elements of the stub the
//! strain energy alternates from step to step (0.2 to 1.0 J at h = 1 ms):
//! modes with `omega h > 2` the step does not resolve, in which two
//! energy-conserving schemes with different discrete gradients and
//! rotation updates differ at O(1) in phase, not at O(h^2). There the
//! energies of the two runs do converge (12 % apart at 1 ms, 4 % at
//! 0.5 ms), the shapes not yet; the planar core cannot be run finer on
//! that schedule (its step fails its own energy audit on a 3e-13 s
//! sub-step at the arrival at full length, t = 1.225 s, at h = 0.25 ms).
//!
//! Here the retraction starts from rest, so the modes carry little
//! energy, and the steps reach the asymptotic range. The oracle is the
//! planar model and the convergence order: the shapes on the stub and the
//! energies at the end must approach each other at second order
//! (measured ratios per halving: shapes 3.2 and 3.8, energies 3.0 and
//! 3.7; asserted above 2.8 and 2.5, first order would give 2). The
//! in-plane run is also checked to stay in the plane exactly and the
//! drives to agree bit for bit.

#[path = "common/spatial_rod.rs"]
mod spatial_rod;

use boomsim::core::spatial::SpatialDeployment;
use boomsim::core::{AtFullLength, Params, Simulation};
use spatial_rod::{spatial, Rod};

fn params(h: f64, rotary: f64) -> Params {
    spatial_rod::params(&Rod {
        elements: 12,
        time_step: h,
        rotary_inertia: rotary,
        max_acceleration: 20.0,
        at_full_length: AtFullLength::Hold,
    })
}

const END: f64 = 0.9;

/// The retraction from rest at 0.5 m to the 0.2 m stub at 0.5 m/s (the
/// stub reached at about 0.64 s, braking at 20 m/s^2), held there to
/// 0.9 s: the largest node distance between the two models on the stub,
/// and their total energies at the end.
fn retraction(h: f64, rotary: f64) -> (f64, [f64; 2]) {
    let n = 12;
    let p = params(h, rotary);
    let mut planar = Simulation::new(p.clone()).unwrap();
    let mut rod = SpatialDeployment::new(spatial(&p, 0.0)).unwrap();
    let mut on_stub = 0.0f64;
    let mut held = 0;
    for k in 0..(END / h).round() as usize {
        planar.set_commanded_speed(-0.5).unwrap();
        rod.set_commanded_speed(-0.5).unwrap();
        planar.step().unwrap();
        rod.step().unwrap();
        assert_eq!(rod.deployed_length(), planar.deployed_length(), "step {k}");
        let q = planar.configuration().unwrap();
        for i in 0..=n {
            let s = rod.node(i);
            assert_eq!(s.position[2], 0.0, "step {k}: node {i} left the plane");
            if rod.deployed_length() == 0.2 {
                let d = (s.position[0] - q[3 * i]).hypot(s.position[1] - q[3 * i + 1]);
                on_stub = on_stub.max(d);
            }
        }
        held += usize::from(rod.deployed_length() == 0.2);
    }
    assert!(
        held as f64 * h > 0.2,
        "held on the stub for {} s",
        held as f64 * h
    );
    let e = planar.snapshot().energy;
    (on_stub, [e.total(), rod.energies().total()])
}

#[test]
fn retraction_to_the_stub_converges_to_the_planar_model_once_the_step_resolves_it() {
    let runs: Vec<_> = [1e-3, 5e-4, 2.5e-4]
        .iter()
        .map(|&h| retraction(h, 1e-8))
        .collect();
    let energy_gap: Vec<f64> = runs.iter().map(|r| (r.1[0] - r.1[1]).abs()).collect();
    println!(
        "retraction to the stub at h = 1, 0.5, 0.25 ms: shapes apart on the stub by {:?} m, \
         energies apart at the end by {energy_gap:?} J (of {:.3e} J)",
        runs.iter().map(|r| r.0).collect::<Vec<_>>(),
        runs[2].1[0]
    );
    for pair in energy_gap.windows(2) {
        assert!(pair[0] > 2.5 * pair[1], "energy gaps {energy_gap:?}");
    }
    for pair in runs.windows(2) {
        assert!(
            pair[0].0 > 2.8 * pair[1].0,
            "shapes on the stub: {:e}, then {:e} at half the step",
            pair[0].0,
            pair[1].0
        );
    }
}

/// Not the rotary inertia: the discrepancy on the stub at h = 0.5 ms is
/// the same within 5 % for `rhoI` 1e-10 and 1e-8 (measured 1.775e-6 and
/// 1.780e-6 m, with the rotary transport left out, as it was then),
/// while every rotary term, the transport one included, scales with
/// `rhoI` (100 apart). At `rhoI = 1e-6` the rotary terms began to show
/// (3.6e-6 m measured then: the lumped rotary inertia without its
/// transport term against the planar consistent one; the heavy sections
/// with it: `tests/spatial_rotary_transport.rs`).
#[test]
fn retraction_discrepancy_does_not_come_from_the_rotary_inertia() {
    let (small, _) = retraction(5e-4, 1e-10);
    let (tests, _) = retraction(5e-4, 1e-8);
    let (large, _) = retraction(5e-4, 1e-6);
    println!(
        "on the stub at 0.5 ms: rhoI 1e-10: {small:.3e} m, 1e-8: {tests:.3e} m, 1e-6: {large:.3e} m"
    );
    assert!((small - tests).abs() < 0.05 * tests, "{small:e} {tests:e}");
}
