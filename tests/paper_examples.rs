//! The paper's examples run end to end (Sec. V), with the numbers printed.
//!
//! Example 1 (paper-like beam, mu = 50) at six elements, for the three
//! speeds nu^2 = 100, 50, 20: runs to full ejection and beyond release
//! without a Newton failure; the nine-element static shape is produced.
//! Example 2 (E x 10) is held cantilevered and keeps vibrating.
//!
//! There is no digitized figure to compare with (the figures are lost), so
//! the checks are those the paper's text supports: a slower deployment
//! droops more at ejection and every ejection shape lies above the static
//! shape of the full length (the moving beam has not had time to sag),
//! which Figs. 5 and 8 show.

mod common;

use boomsim::core::{solve_static, Phase, Simulation, StaticProblem};

#[test]
fn example_1_three_speeds_eject_release_and_fall() {
    let statics = {
        let p = common::config("paper-ex1-nu100", &["solver.elements=9"]);
        solve_static(&StaticProblem::full_length(&p)).unwrap()
    };
    let length = statics.length;
    let st = statics.tip();
    println!(
        "static shape, 9 elements: tip x/L = {:.4}, y/L = {:.4}",
        st.x / length,
        st.y / length
    );
    println!("| nu^2 | V [in/s] | tip x/L at full ejection | tip y/L | tip angle [deg] |");
    let mut droops = Vec::new();
    for (name, nu2) in [
        ("paper-ex1-nu100", 100),
        ("paper-ex1-nu50", 50),
        ("paper-ex1-nu20", 20),
    ] {
        let p = common::config(name, &[]);
        let steps = (p.solver.duration / p.solver.time_step).round() as usize;
        let v = p.deployment.speed;
        let mut sim = Simulation::new(p).unwrap();
        let mut at_release = None;
        for _ in 0..steps {
            let info = sim.step().unwrap_or_else(|e| panic!("{name}: {e}"));
            if info.released {
                at_release = Some(sim.snapshot());
            }
        }
        let r = at_release.unwrap_or_else(|| panic!("{name}: never released"));
        println!(
            "| {nu2} | {:.0} | {:.4} | {:.4} | {:.1} |",
            v / 0.0254,
            r.tip.x / length,
            r.tip.y / length,
            r.tip.theta.to_degrees()
        );
        assert!(
            r.tip.y > st.y,
            "{name}: ejection tip below the static shape"
        );
        let end = sim.snapshot();
        assert_eq!(end.phase, Phase::Released);
        assert!(end.tip.y < r.tip.y, "{name}: does not fall after release");
        droops.push(-r.tip.y);
    }
    assert!(droops[0] < droops[1] && droops[1] < droops[2], "{droops:?}");
}

#[test]
fn example_2_stays_cantilevered_and_vibrates() {
    let p = common::config("paper-ex2-v40", &[]);
    let steps = (p.solver.duration / p.solver.time_step).round() as usize;
    let full = p.deployment.max_length;
    let statics = solve_static(&StaticProblem::full_length(&p)).unwrap();
    let mut sim = Simulation::new(p).unwrap();
    let (mut lowest, mut highest) = (f64::INFINITY, f64::NEG_INFINITY);
    for _ in 0..steps {
        sim.step().unwrap();
        if sim.phase() == Phase::Holding {
            let y = sim.snapshot().tip.y;
            lowest = lowest.min(y);
            highest = highest.max(y);
        }
    }
    let s = sim.snapshot();
    assert_eq!(s.phase, Phase::Holding);
    assert!((s.deployed_length - full).abs() < 1e-12);
    let ys = statics.tip().y;
    println!(
        "example 2: tip y/L oscillates in [{:.4}, {:.4}] around static {:.4}",
        lowest / full,
        highest / full,
        ys / full
    );
    // It swings through the static position.
    assert!(lowest < ys && ys < highest);
}

#[test]
fn retraction_stays_stable_down_to_min_length() {
    // The classic spaghetti problem: energy is pumped in while retracting.
    let p = common::config(
        "paper-ex2-v40",
        &[
            "deployment.initial_length=0.27",
            "deployment.speed=-1.016",
            "deployment.min_length=0.03",
        ],
    );
    let mut sim = Simulation::new(p).unwrap();
    let mut reached = false;
    for _ in 0..4000 {
        sim.step().unwrap();
        let s = sim.snapshot();
        assert!(s.nodes.iter().all(|n| n.x.is_finite() && n.y.is_finite()));
        if s.deployed_length <= 0.03 + 1e-12 {
            reached = true;
        }
    }
    let s = sim.snapshot();
    assert!(reached);
    assert_eq!(s.phase, Phase::Holding);
    assert!((s.deployed_length - 0.03).abs() < 1e-12);
    assert!(s.tip.x > 0.0 && s.tip.x <= 0.03 + 1e-6);
}
