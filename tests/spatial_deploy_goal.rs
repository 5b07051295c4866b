//! Length goals on the spatial rod (`SpatialDeployment::set_length_goal`)
//! against the planar `Simulation`, the separately tested owner of the
//! goal semantics (the drive's unit tests in `core::dynamics::travel`):
//!
//! * the drive is shared (the planar `travel::plan` with its `StopAt`
//!   command), so under the same goals and commands the spatial rod's
//!   deployed length, applied speed and commanded speed are the planar
//!   model's to the last bit, step by step, and the target is reached in
//!   the same step, exactly (`==`);
//! * the refusals are the planar ones for the same requests (compared by
//!   their full `Debug` text, the numbers in them included) and change
//!   nothing; both models call the one `LengthGoal::accept`, so this holds
//!   that the spatial rod hands it its own length, applied speed and
//!   release as the planar one does; an accepted speed command ends a
//!   goal in both;
//! * a step the spatial rod refuses puts its drive back (length, speeds,
//!   the goal in force) bit for bit.
//!
//! No tolerance appears: every comparison is exact, because the drive's
//! arithmetic is the same code on the same numbers.

#[path = "common/spatial_rod.rs"]
mod spatial_rod;

use boomsim::core::spatial::{SpatialDeployment, SpatialDeploymentProblem};
use boomsim::core::{AtFullLength, Params, Simulation};
use spatial_rod::Rod;

fn params(at_full_length: AtFullLength) -> Params {
    spatial_rod::params(&Rod {
        elements: 8,
        time_step: 2e-3,
        rotary_inertia: 1e-8,
        max_acceleration: 2.0,
        at_full_length,
    })
}

/// Gravity out of the plane too: the drive does not care.
fn spatial(p: &Params) -> SpatialDeploymentProblem {
    spatial_rod::spatial(p, 0.3)
}

/// What a run asks of the drive at a step.
#[derive(Clone, Copy)]
enum Ask {
    Goal(f64, Option<f64>),
    Speed(f64),
}

/// Steps both models `steps` times, applying `asks` at their steps, and
/// compares the drives' state after every step; returns the steps at
/// which each reached its target.
fn run_both(asks: &[(usize, Ask)], steps: usize) -> Vec<usize> {
    let p = params(AtFullLength::Hold);
    let mut planar = Simulation::new(p.clone()).unwrap();
    let mut rod = SpatialDeployment::new(spatial(&p)).unwrap();
    let mut reached = vec![];
    for k in 0..steps {
        for &(at, ask) in asks.iter().filter(|(at, _)| *at == k) {
            match ask {
                Ask::Goal(target, speed) => {
                    let a = planar
                        .set_length_goal(target, speed)
                        .map(|g| (g.target, g.speed));
                    let b = rod
                        .set_length_goal(target, speed)
                        .map(|g| (g.target, g.speed));
                    assert_eq!(a, b, "step {at}: goal {target} {speed:?}");
                }
                Ask::Speed(v) => {
                    assert_eq!(planar.set_commanded_speed(v), rod.set_commanded_speed(v));
                    assert!(rod.length_goal().is_none() && planar.length_goal().is_none());
                }
            }
        }
        let a = planar.step().unwrap();
        let b = rod.step().unwrap();
        assert_eq!(a.reached_target, b.reached_target, "step {k}");
        assert_eq!(
            (
                rod.deployed_length(),
                rod.applied_speed(),
                rod.commanded_speed()
            ),
            (
                planar.deployed_length(),
                planar.applied_speed(),
                planar.commanded_speed()
            ),
            "step {k}: the drives differ"
        );
        assert_eq!(
            rod.length_goal().map(|g| (g.target, g.speed, g.passed_by)),
            planar
                .length_goal()
                .map(|g| (g.target, g.speed, g.passed_by)),
            "step {k}"
        );
        assert!(
            b.balance.residual.abs() <= 1e-10 * (1.0 + rod.energies().kinetic),
            "step {k}: {:?}",
            b.balance
        );
        if b.reached_target {
            reached.push(k);
        }
    }
    reached
}

/// Out to 0.8 m at 0.3 m/s, back to the 0.2 m stub at full speed, a goal
/// replaced by a speed command half way, then a goal from that motion:
/// the drives agree bit for bit and every target is reached exactly.
#[test]
fn the_spatial_length_history_under_goals_is_the_planar_one_bit_for_bit() {
    let asks = [
        (0, Ask::Goal(0.8, Some(0.3))),
        (1400, Ask::Goal(0.2, None)),
        (2400, Ask::Goal(0.6, Some(0.0))),
        (2600, Ask::Speed(-0.2)),
        (2700, Ask::Goal(0.45, Some(0.4))),
    ];
    let reached = run_both(&asks, 3400);
    println!("targets reached at steps {reached:?}");
    // 0.8 m (by 1400), 0.2 m (by 2400), 0.45 m; the goal of 0.6 m was
    // replaced by the speed command before it arrived.
    assert_eq!(reached.len(), 3, "{reached:?}");
    assert!(reached[0] < 1400 && reached[1] < 2400 && reached[2] > 2700);
}

/// The arrival is exact: the length is the target (`==`), at rest, the
/// goal ended and the commanded speed 0; the rod then holds there.
#[test]
fn a_goal_is_reached_exactly_and_held() {
    let p = params(AtFullLength::Hold);
    let mut rod = SpatialDeployment::new(spatial(&p)).unwrap();
    let target = 0.7321;
    let goal = rod.set_length_goal(target, Some(0.25)).unwrap();
    assert_eq!(
        (goal.target, goal.speed, goal.from_below),
        (target, 0.25, true)
    );
    assert_eq!(rod.commanded_speed(), 0.25);
    let mut arrived = None;
    for k in 0..2000 {
        let info = rod.step().unwrap();
        assert!(
            rod.deployed_length() <= target,
            "step {k}: passed the target"
        );
        if info.reached_target {
            arrived = Some(k);
            break;
        }
    }
    assert!(arrived.is_some(), "the goal arrives");
    assert_eq!(rod.deployed_length(), target);
    assert_eq!((rod.applied_speed(), rod.commanded_speed()), (0.0, 0.0));
    assert!(rod.length_goal().is_none());
    for _ in 0..50 {
        assert!(!rod.step().unwrap().reached_target);
        assert_eq!(rod.deployed_length(), target);
    }
}

/// The planar refusals for the same requests, with the same numbers, and
/// nothing changed by a refusal: not finite, outside the travel (both
/// ends), a bad or too slow speed, a target the moving drive cannot stop
/// at, a released root.
#[test]
fn goals_are_refused_as_the_planar_model_refuses_them() {
    let p = params(AtFullLength::Release);
    let mut planar = Simulation::new(p.clone()).unwrap();
    let mut rod = SpatialDeployment::new(spatial(&p)).unwrap();
    let requests = |near: f64| {
        [
            (f64::NAN, None),
            (f64::INFINITY, Some(0.1)),
            (1.0 + 1e-9, None),
            (0.1, None),
            (0.6, Some(-0.1)),
            (0.6, Some(f64::NAN)),
            (0.6, Some(f64::INFINITY)),
            (0.6, Some(1e-4)),
            (near, None),
        ]
    };
    let mut refusals = 0;
    for phase in 0..2 {
        // Moving outward at 0.5 m/s (stopping distance 6.25 cm): a target
        // 1 cm ahead cannot be reached without passing it.
        for _ in 0..200 {
            planar.set_commanded_speed(0.5).unwrap();
            rod.set_commanded_speed(0.5).unwrap();
            planar.step().unwrap();
            rod.step().unwrap();
        }
        if phase == 1 {
            while !rod.released() {
                planar.step().unwrap();
                rod.step().unwrap();
            }
        }
        assert_eq!(rod.applied_speed(), planar.applied_speed());
        let near = (rod.deployed_length() + 0.01).min(1.0);
        for (target, speed) in requests(near) {
            let a = planar.set_length_goal(target, speed);
            let b = rod.set_length_goal(target, speed);
            let (a, b) = (format!("{a:?}"), format!("{b:?}"));
            let a_err = a.starts_with("Err");
            assert!(
                a_err,
                "phase {phase}: the planar model refuses {target} {speed:?}"
            );
            assert_eq!(a, b, "phase {phase}: goal {target} {speed:?}");
            assert!(rod.length_goal().is_none());
            assert_eq!(rod.commanded_speed(), 0.5);
            refusals += 1;
        }
        if phase == 1 {
            let b = format!("{:?}", rod.set_length_goal(0.5, None));
            assert_eq!(b, "Err(Released)");
        }
    }
    assert_eq!(refusals, 18);
    assert_eq!(rod.rejected_commands(), planar.rejected_commands());
}

/// A refused step puts the goal back with the state: a rod that cannot
/// converge (one Newton iteration allowed) keeps its goal, its length,
/// speeds and commanded speed bit for bit after the refusal, and the goal
/// still arrives once the rod can step again.
#[test]
fn a_refused_step_keeps_the_goal_in_force() {
    let p = params(AtFullLength::Hold);
    let mut problem = spatial(&p);
    let good = problem.clone();
    problem.max_newton_iterations = 1;
    problem.min_time_step = problem.time_step / 4.0;
    let mut stiff = SpatialDeployment::new(problem).unwrap();
    let goal = stiff.set_length_goal(0.55, None).unwrap();
    let before = (
        stiff.deployed_length(),
        stiff.applied_speed(),
        stiff.commanded_speed(),
        stiff.length_goal(),
    );
    assert!(stiff.step().is_err());
    let after = (
        stiff.deployed_length(),
        stiff.applied_speed(),
        stiff.commanded_speed(),
        stiff.length_goal(),
    );
    assert_eq!(before, after);
    assert_eq!(after.3, Some(goal));
    let mut rod = SpatialDeployment::new(good).unwrap();
    rod.set_length_goal(0.55, None).unwrap();
    let arrived = (0..1000).any(|_| rod.step().unwrap().reached_target);
    assert!(arrived && rod.deployed_length() == 0.55);
}
