//! Step-size control, typed Newton failures and refused commands.

mod common;

use boomsim::core::{Simulation, SolverError};

#[test]
fn newton_failure_comes_back_typed_with_the_state_kept() {
    // One Newton iteration can never meet a 1e-14 tolerance under gravity:
    // the step is cut down to the minimum, then a typed error comes back.
    let p = common::config(
        "paper-ex1-nu100",
        &[
            "solver.max_newton_iterations=1",
            "solver.newton_tolerance=1e-14",
            "solver.min_time_step=1e-6",
        ],
    );
    let mut sim = Simulation::new(p).unwrap();
    let before = sim.snapshot();
    match sim.step() {
        Err(SolverError::NewtonFailure {
            time,
            residual,
            iterations,
            sub_step,
            min_step,
        }) => {
            assert_eq!(time, 0.0);
            assert_eq!(iterations, 1);
            assert!(residual.is_finite());
            assert!(sub_step < 2.0 * min_step && sub_step >= min_step);
            let msg = SolverError::NewtonFailure {
                time,
                residual,
                iterations,
                sub_step,
                min_step,
            }
            .to_string();
            assert!(
                msg.contains("t = 0.000000 s") && msg.contains("1 iterations"),
                "{msg}"
            );
        }
        other => panic!("expected a Newton failure, got {other:?}"),
    }
    // Nothing moved: the last good state is kept.
    assert_eq!(sim.snapshot(), before);
}

#[test]
fn a_step_too_large_for_newton_is_cut_and_succeeds() {
    // A 4 ms step with 3 iterations allowed fails at full size on the
    // strongly nonlinear ejection; halving rescues it and the run matches a
    // run with small steps to the accuracy of the coarse step.
    let p = common::config(
        "paper-ex1-nu20",
        &["solver.time_step=4e-3", "solver.max_newton_iterations=3"],
    );
    let mut sim = Simulation::new(p).unwrap();
    let mut cuts = 0;
    for _ in 0..80 {
        cuts += sim.step().unwrap().cuts;
    }
    println!("cuts: {cuts}");
    assert!(cuts > 0, "the test no longer exercises cutting");
    let coarse = sim.snapshot();
    let mut fine =
        Simulation::new(common::config("paper-ex1-nu20", &["solver.time_step=1e-4"])).unwrap();
    for _ in 0..3200 {
        fine.step().unwrap();
    }
    let fine = fine.snapshot();
    assert!((coarse.time - fine.time).abs() < 1e-12);
    let err = (coarse.tip.x - fine.tip.x).hypot(coarse.tip.y - fine.tip.y);
    println!("tip difference {err:.3e} m");
    assert!(err < 0.002 * coarse.deployed_length);
}

#[test]
fn non_finite_commands_are_refused_and_counted() {
    let mut sim = Simulation::new(common::config("paper-ex1-nu100", &[])).unwrap();
    sim.set_commanded_speed(1.5).unwrap();
    for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
        let e = sim.set_commanded_speed(bad).unwrap_err();
        assert_eq!(e.previous, 1.5);
        assert!(e.to_string().contains("1.5"), "{e}");
    }
    assert_eq!(sim.commanded_speed(), 1.5);
    sim.step().unwrap();
    let s = sim.snapshot();
    assert_eq!(s.rejected_commands, 3);
    assert_eq!(s.commanded_speed, 1.5);
    assert!(s.nodes.iter().all(|n| n.x.is_finite()));
}

#[test]
fn speed_beyond_the_limit_is_clamped_and_acceleration_limited() {
    let p = common::config(
        "paper-ex2-v40",
        &[
            "deployment.speed=0.0",
            "deployment.max_speed=0.5",
            "deployment.max_acceleration=10.0",
        ],
    );
    let h = p.solver.time_step;
    let mut sim = Simulation::new(p).unwrap();
    sim.set_commanded_speed(3.0).unwrap();
    let mut prev = 0.0;
    for _ in 0..1000 {
        sim.step().unwrap();
        let v = sim.applied_speed();
        assert!(v <= 0.5 + 1e-12);
        assert!((v - prev) <= 10.0 * h + 1e-12);
        prev = v;
    }
    assert!((prev - 0.5).abs() < 1e-12);
    let s = sim.snapshot();
    assert_eq!((s.commanded_speed, s.clamped_commands), (0.5, 1));
}

/// A NaN anywhere in the state cannot pass for a converged step: whichever
/// node carries it, `step` fails with a typed error and reports no NaN
/// state as a solution. (Oracle: IEEE 754, NaN compares false with
/// everything, so a maximum norm that skips it would see only the other,
/// converged nodes; the straight gravity-free beam is otherwise an exact
/// equilibrium.)
#[test]
fn a_nan_in_the_state_is_a_failure_not_a_converged_step() {
    let p = common::config(
        "paper-ex1-nu100",
        &[
            "environment.gravity=[0.0, 0.0]",
            "solver.min_time_step=1e-6",
        ],
    );
    let n = p.solver.elements;
    for (node, dof, in_momentum) in [(n, 1, false), (n / 2, 2, true), (1, 0, true)] {
        let mut sim = Simulation::new(p.clone()).unwrap();
        sim.step().unwrap();
        let snap = sim.snapshot();
        let mut q: Vec<f64> = snap
            .nodes
            .iter()
            .flat_map(|s| [s.x, s.y, s.theta])
            .collect();
        let mut mom: Vec<f64> = snap
            .momenta
            .iter()
            .flat_map(|m| [m.px, m.py, m.ptheta])
            .collect();
        if in_momentum {
            mom[3 * node + dof] = f64::NAN;
        } else {
            q[3 * node + dof] = f64::NAN;
        }
        sim.set_state(&q, &mom).unwrap();
        match sim.step() {
            Err(SolverError::NewtonFailure { .. }) => {}
            Ok(_) => panic!(
                "NaN at node {node}, dof {dof} ({}) accepted as converged; tip now {:?}",
                if in_momentum { "momentum" } else { "position" },
                sim.snapshot().tip
            ),
            Err(other) => panic!("NaN at node {node}, dof {dof}: {other}, not a Newton failure"),
        }
    }
}

/// A step whose energy balance does not close is never accepted: with a
/// tolerance below round-off every sub-step is refused, down to the
/// minimum, and the typed error names the residual and what was allowed;
/// the state stays at the last accepted step.
#[test]
fn an_energy_balance_violation_is_a_typed_error_with_the_state_kept() {
    let p = common::config(
        "paper-ex2-v40",
        &[
            "solver.energy_tolerance=1e-300",
            "solver.min_time_step=1e-6",
        ],
    );
    let mut sim = Simulation::new(p).unwrap();
    let before = sim.snapshot();
    match sim.step() {
        Err(e @ SolverError::EnergyBalance { .. }) => {
            let SolverError::EnergyBalance {
                residual, allowed, ..
            } = e
            else {
                unreachable!()
            };
            assert!(residual.abs() > allowed);
            let msg = e.to_string();
            assert!(msg.contains("energy balance") && msg.contains("solver.energy_tolerance"));
        }
        other => panic!("expected an energy-balance error, got {other:?}"),
    }
    assert_eq!(sim.snapshot(), before);
}

/// A state far outside the reach of the beam (here every element
/// stretched to three times its length, as a diverged step leaves it) is a
/// typed error, never a converged step. The axial stiffness is made so soft
/// that the stretched beam cannot snap back within a step: the converged
/// step really ends in that state, and only the audit refuses it.
#[test]
fn a_runaway_state_is_a_typed_error() {
    let p = common::config(
        "paper-ex2-v40",
        &[
            "environment.gravity=[0.0, 0.0]",
            "beam.axial_stiffness=1e-6",
            "solver.min_time_step=1e-6",
        ],
    );
    let mut sim = Simulation::new(p).unwrap();
    let mut q = sim.configuration().unwrap().to_vec();
    let n = q.len() / 3 - 1;
    let l = sim.deployed_length() / n as f64;
    for i in 0..=n {
        q[3 * i] = 3.0 * l * i as f64;
    }
    let mom = vec![0.0; q.len()];
    sim.set_state(&q, &mom).unwrap();
    match sim.step() {
        Err(e @ SolverError::Runaway { .. }) => {
            assert!(e.to_string().contains("ran away"), "{e}");
        }
        other => panic!("expected a runaway error, got {other:?}"),
    }
}

/// A length goal on the flexible beam under gravity (the default boom,
/// deploying then retracting): the boom arrives at rest exactly on the
/// target, never past it, with every step accepted by the energy audit; a
/// goal it cannot stop at, one outside the travel and a NaN are refused
/// with nothing changed; an accepted speed command replaces a goal.
/// (Oracle: the kinematic bound `v^2 <= 2 a_max d` of the drive, checked
/// here against the state the solver reports each step.)
#[test]
fn a_length_goal_stops_the_beam_on_its_target_and_never_past_it() {
    use boomsim::core::LengthGoalError;
    let p = common::config("default", &["deployment.speed=0.0"]);
    let a = p.deployment.max_acceleration;
    let (min, max) = (p.deployment.min_length, p.deployment.max_length);
    let mut sim = Simulation::new(p).unwrap();
    let start = sim.deployed_length();
    for (target, speed) in [
        (start + 0.3 * (max - start), Some(0.05)),
        (min + 0.01, None),
    ] {
        let goal = sim.set_length_goal(target, speed).unwrap();
        let toward = (target - sim.deployed_length()).signum();
        let mut steps = 0;
        loop {
            let info = sim.step().unwrap();
            steps += 1;
            let (l, v) = (sim.deployed_length(), sim.applied_speed());
            assert!((l - target) * toward <= 1e-12, "passed {target} at {l}");
            assert!(v.abs() <= goal.speed + 1e-12);
            // Still able to stop short of the target.
            assert!(v * v <= 2.0 * a * (target - l).abs() * (1.0 + 1e-6) + 1e-12);
            if info.reached_target {
                break;
            }
            assert!(steps < 200_000, "never arrived at {target}");
        }
        assert_eq!(sim.deployed_length(), target);
        assert_eq!((sim.applied_speed(), sim.commanded_speed()), (0.0, 0.0));
        assert!(sim.length_goal().is_none());
        // Resting there afterwards.
        for _ in 0..50 {
            sim.step().unwrap();
        }
        assert_eq!(sim.deployed_length(), target);
    }
    // Refusals change nothing.
    let here = sim.deployed_length();
    assert!(matches!(
        sim.set_length_goal(max + 0.1, None),
        Err(LengthGoalError::OutsideTravel { .. })
    ));
    assert!(matches!(
        sim.set_length_goal(f64::NAN, None),
        Err(LengthGoalError::NotFinite { .. })
    ));
    assert!(matches!(
        sim.set_length_goal(here + 0.1, Some(-1.0)),
        Err(LengthGoalError::BadSpeed { .. })
    ));
    // Moving fast toward a target just ahead: it cannot stop there.
    sim.set_commanded_speed(0.2).unwrap();
    while sim.applied_speed() < 0.2 {
        sim.step().unwrap();
    }
    let l = sim.deployed_length();
    let refused = sim.set_length_goal(l + 1e-4, None).unwrap_err();
    assert!(
        matches!(refused, LengthGoalError::CannotStop { .. }),
        "{refused}"
    );
    assert!(
        refused.to_string().contains("deployment.max_acceleration"),
        "{refused}"
    );
    assert_eq!(sim.commanded_speed(), 0.2);
    // A goal far enough ahead is taken; a speed command then replaces it.
    sim.set_length_goal((l + 0.3).min(max), None).unwrap();
    sim.step().unwrap();
    sim.set_commanded_speed(-0.1).unwrap();
    assert!(sim.length_goal().is_none());
    assert_eq!(sim.commanded_speed(), -0.1);
}

/// Issue 22: a goal with `max_speed = 5e-324` was accepted and the boom
/// crept for ever (with the node's watchdog held off by the goal). A speed
/// below `MIN_GOAL_SPEED` is refused with nothing changed; a goal at that
/// speed finishes. Oracle: the drive's kinematics, `d / v` at cruise plus
/// `v / a` to speed up and brake, bounds its arrival time.
#[test]
fn a_goal_too_slow_to_finish_is_refused_and_one_at_the_minimum_finishes() {
    use boomsim::core::{LengthGoalError, MIN_GOAL_SPEED};
    let p = common::config("default", &["deployment.speed=0.0"]);
    let (a, h) = (p.deployment.max_acceleration, p.solver.time_step);
    let mut sim = Simulation::new(p).unwrap();
    let here = sim.deployed_length();
    let target = here + 1e-4;
    for slow in [5e-324, f64::MIN_POSITIVE, MIN_GOAL_SPEED * 0.999] {
        let refused = sim.set_length_goal(target, Some(slow)).unwrap_err();
        assert!(
            matches!(refused, LengthGoalError::TooSlow { .. }),
            "{refused}"
        );
        assert!(refused.to_string().contains("MIN_GOAL_SPEED"), "{refused}");
        assert!(sim.length_goal().is_none());
    }
    let goal = sim.set_length_goal(target, Some(MIN_GOAL_SPEED)).unwrap();
    assert_eq!(goal.speed, MIN_GOAL_SPEED);
    let bound = ((target - here) / MIN_GOAL_SPEED + MIN_GOAL_SPEED / a) / h;
    let mut steps = 0u64;
    while !sim.step().unwrap().reached_target {
        steps += 1;
        assert!(
            (steps as f64) < 1.1 * bound + 10.0,
            "not arrived after {steps} steps (bound {bound})"
        );
    }
    assert_eq!(sim.deployed_length(), target);
}
