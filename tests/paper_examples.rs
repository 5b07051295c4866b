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
//! which Figs. 5 and 8 show; and the paper's six elements are measured
//! against the converged solution (24 elements, a quarter of the step), so
//! that those comparisons are about the beam and not the mesh.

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
        // The paper's six elements against the converged shape (24
        // elements at a quarter of the step): the ejection tip.
        let refined = {
            let p = common::config(name, &[]);
            let h = p.solver.time_step / 4.0;
            let p = common::config(
                name,
                &["solver.elements=24", &format!("solver.time_step={h}")],
            );
            let mut sim = Simulation::new(p).unwrap();
            loop {
                if sim.step().unwrap().released {
                    break sim.snapshot();
                }
            }
        };
        let off = (r.tip.x - refined.tip.x).hypot(r.tip.y - refined.tip.y) / length;
        println!("{name}: six-element ejection tip off the converged one by {off:.2e} L");
        // Measured 0.7e-3..1.5e-3 L: the droops compared below differ by
        // 0.13 L and more, so the ordering is the physics, not the mesh.
        assert!(off < 2e-3, "{name}: {off:e}");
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

/// Retraction from full length to the minimum length at 1 m/s, then a hold.
///
/// The classic spaghetti problem: energy is pumped into the beam while it
/// retracts (dE/dt = -V M_root^2 / (2 EI) > 0), from 0.05 J to about 7 J
/// at the 12.7 mm stub. That growth is physics, not the integrator: it is
/// the same at half the step (measured: 7.14 J at h = 1e-4 s, 7.3 J at
/// 2.5e-5 s). In the hold that follows, with no damping and the length
/// fixed, the energy is conserved to Newton tolerance however violent the
/// stub's vibration (the midpoint rule blew this case up to 5e6 J).
fn retract_and_hold(h: f64) -> (f64, f64, f64) {
    let p = common::config(
        "paper-ex2-v40",
        &[
            "deployment.initial_length=0.27",
            "deployment.speed=-1.016",
            &format!("solver.time_step={h}"),
        ],
    );
    let min_length = p.deployment.min_length;
    let mut sim = Simulation::new(p).unwrap();
    let mut hold_energy: Option<(f64, f64)> = None;
    let mut drift: f64 = 0.0;
    let mut held = 0;
    while held < 3000 {
        sim.step().unwrap_or_else(|e| panic!("h = {h}: {e}"));
        let s = sim.snapshot();
        assert!(s.nodes.iter().all(|n| n.x.is_finite() && n.y.is_finite()));
        if s.phase == Phase::Holding && (s.deployed_length - min_length).abs() < 1e-12 {
            let e = s.energy.total();
            let (e0, scale) = *hold_energy.get_or_insert((
                e,
                s.energy.kinetic + s.energy.strain + s.energy.gravitational.abs(),
            ));
            drift = drift.max((e - e0).abs() / scale);
            held += 1;
        }
    }
    let (e0, _) = hold_energy.unwrap();
    (e0, drift, sim.snapshot().tip.x)
}

#[test]
fn retraction_to_the_minimum_length_and_a_hold() {
    let (coarse, drift, tip_x) = retract_and_hold(1e-4);
    let (fine, fine_drift, _) = retract_and_hold(5e-5);
    println!(
        "retraction to the stub: energy {coarse:.4} J (h = 1e-4), {fine:.4} J (h = 5e-5); \
         hold drift {drift:.2e}, {fine_drift:.2e}"
    );
    // Energy pumped in: two orders of magnitude, the same at half the step
    // within the first-order sensitivity of a growth this steep (measured
    // 2.4 % between h and h/4).
    assert!(coarse > 5.0, "{coarse}");
    assert!((coarse - fine).abs() < 0.03 * fine, "{coarse} vs {fine}");
    // Newton tolerance 1e-10 relative to the momentum terms over 3000 steps.
    assert!(
        drift < 1e-9 && fine_drift < 1e-9,
        "{drift:e} {fine_drift:e}"
    );
    assert!(tip_x.is_finite());
}
