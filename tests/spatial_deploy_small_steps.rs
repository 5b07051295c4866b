//! Two failures at small steps found while measuring the retraction
//! (`tests/spatial_deploy_retraction.rs`).
//!
//! * Fixed: the spatial deploying step refused every step at `h =
//!   1.25e-4` s and below on a straight rod accelerating from rest: Newton
//!   stalled at a scaled residual of 1e-12 to 1e-10 (tolerance 1e-12) in
//!   translation rows, a floor that rose as `1/h`. The residual carried
//!   the rounding of the discrete force's `beta` term of (D6), `W_2 -
//!   W_1` (strains formed from a chord of positions rounded to `eps |r|`)
//!   over the step's non-rigid increment, which falls with `h`; the
//!   convergence test's fixed floor did not see it. Newton now measures
//!   the residual against that round-off once its increments are small
//!   (module docs of `core::spatial::deploy`, "The round-off floor of
//!   Newton").
//! * Fixed: the planar `Simulation` refused a step at `h = 2.5e-4` s when
//!   it arrived at full length (t = 1.225 s). The braking law's last
//!   sub-step, `2 d / v`, ended 3.2e-13 s (1.3e-9 of the step) short of
//!   the step's end by the rounding of the distance left, and the loop
//!   integrated that remainder as a sub-step of its own: its rate
//!   `(q2 - q1) / h` was the rounding of the positions over 3e-13 s, its
//!   energy audit failed by 2.3e-6 J (2.25e-7 J allowed), and as it was
//!   below `min_time_step` it could not be cut. Sub-steps below
//!   `1e-6` of the step are no longer integrated (`core::dynamics::travel`,
//!   `NEGLIGIBLE_SUB_STEP`, with the unit test of the mechanism).
//!
//! The oracle is that a conserving implicit step must succeed at every
//! step smaller than one it succeeds at (1e-3 and 5e-4 s do here), and
//! arrive where the drive puts it (at rest at full length).

#[path = "common/spatial_rod.rs"]
mod spatial_rod;

use boomsim::core::spatial::SpatialDeployment;
use boomsim::core::{AtFullLength, Params, Simulation};
use spatial_rod::{spatial, Rod};

fn params(h: f64) -> Params {
    spatial_rod::params(&Rod {
        elements: 12,
        time_step: h,
        rotary_inertia: 1e-8,
        max_acceleration: 20.0,
        at_full_length: AtFullLength::Hold,
    })
}

/// 20 ms of deployment from rest at each step: the coarse ones succeed,
/// the fine ones must too, uncut, with the energy audit closed at
/// round-off.
#[test]
fn spatial_deploying_step_succeeds_at_sub_steps_below_1e_4_s() {
    for h in [1e-3, 5e-4, 2.5e-4, 1.25e-4, 6.25e-5] {
        let mut rod = SpatialDeployment::new(spatial(&params(h), 0.0)).unwrap();
        let (mut worst, mut cuts, mut iterations, mut scale) = (0.0f64, 0, 0, 0.0f64);
        let steps = (0.02 / h).round() as usize;
        for k in 0..steps {
            rod.set_commanded_speed(0.5).unwrap();
            match rod.step() {
                Ok(info) => {
                    worst = worst.max(info.balance.residual.abs());
                    cuts += info.cuts;
                    iterations += info.newton_iterations;
                }
                Err(e) => panic!("h = {h:e}, step {k}: {e:?}"),
            }
            let e = rod.energies();
            scale = scale.max(e.kinetic + e.strain + e.gravity.abs());
        }
        // Converged, not waved through: every step's energy balance closes
        // at round-off (measured: at most 2.5e-14 of the energy scale at
        // each h, against the step control's 1e-7), and no sub-step is cut
        // (the stalled Newton cut every one at 1.25e-4 s and below).
        assert!(
            worst <= 1e-12 * scale,
            "h = {h:e}: energy residual {worst:e} J against the scale {scale:e} J"
        );
        assert_eq!(cuts, 0, "h = {h:e}: {cuts} cut sub-steps");
        assert!(
            iterations as usize <= 4 * steps,
            "h = {h:e}: {iterations} solves"
        );
    }
}

/// Deploy, stop, deploy to full length and hold (the schedule of
/// `tests/spatial_deploy.rs` to 1.3 s) at 2.5e-4 s with the planar core.
#[test]
fn planar_step_arrives_at_full_length_at_a_quarter_millisecond() {
    let h = 2.5e-4;
    let mut planar = Simulation::new(params(h)).unwrap();
    for k in 0..(1.3 / h).round() as usize {
        let t = k as f64 * h;
        let v = if (0.5..0.7).contains(&t) { 0.0 } else { 0.5 };
        planar.set_commanded_speed(v).unwrap();
        if let Err(e) = planar.step() {
            panic!("step {k}, t = {t}: {e:?}");
        }
    }
    assert_eq!(planar.deployed_length(), 1.0);
}
