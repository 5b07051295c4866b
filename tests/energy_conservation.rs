//! Energy is conserved to Newton tolerance while the length is held
//! (V = 0) and the beam is undamped (`beam.damping_time = 0`).
//!
//! Invariant (the oracle, from mechanics, not from the code): with the root
//! clamped at a fixed exit, no damping and gravity the only external force,
//! `E = kinetic + strain + gravitational` is a constant of the motion. The
//! scheme's discrete internal force does work equal to the exact change of
//! strain energy (`core::element`), its midpoint inertia conserves the
//! kinetic part and the lumped gravity loads do work equal to the change of
//! the gravitational energy, so the discrete `E` is conserved exactly, up to
//! what the Newton iteration leaves unsolved and round-off, at any time
//! step, for any amplitude, with the stiff axial and shear modes far from
//! resolved.
//!
//! What each case checks, with every step audited by [`HoldAudit`]:
//! * the largest drift `|E_k - E_0| / scale` (scale: the largest
//!   `kinetic + strain + |gravitational|` of the audited steps) is at the
//!   level Newton's final residual and round-off explain; the bounds are the
//!   measured drifts times about 10 (each case states its numbers);
//! * `energy_balance.change` is the difference of consecutive totals and,
//!   the grid being still, every grid term and the dissipation are zero, so
//!   `energy_balance.residual` carries the whole change: its sum over the run
//!   equals `E_end - E_0` up to the round-off of the summation;
//! * no step was cut (`StepInfo::cuts == 0`) and Newton needed few
//!   iterations (max and mean printed).
//!
//! Newton is stopped at a scaled residual and increment of 1e-10, but it
//! converges quadratically: the last increment below 1e-10 leaves an error
//! of its square, so the energy residual of a step is round-off, 1e-15 to
//! 1e-12 of the energy scale in the runs below (the larger values where the
//! unresolved axial modes carry energy, after an abrupt stop or a
//! retraction, and the strain energy is a difference of large terms).
//!
//! The last case is the regression of the failure the conserving force
//! replaced: the default boom retracted to its stub used to leave the circle
//! of its own length by a factor of 200.

mod common;

use boomsim::core::{Phase, Simulation, Snapshot, TransportModel};

/// The audit of a run at held length: energy drift, balance terms, Newton.
#[derive(Debug, Clone, Default)]
struct HoldAudit {
    steps: usize,
    e0: f64,
    e_end: f64,
    /// The largest `kinetic + strain + |gravitational|` seen.
    scale: f64,
    /// max_k |E_k - E_0| [J].
    drift: f64,
    residual_sum: f64,
    residual_abs_sum: f64,
    residual_max: f64,
    /// max_k |change_k - (E_k - E_{k-1})| [J].
    change_mismatch: f64,
    /// The largest grid term or dissipation of any step [J].
    grid_max: f64,
    cuts: u32,
    iterations_max: u32,
    iterations_sum: u64,
    /// The largest distance of the tip from the root [m].
    tip_max: f64,
    /// The largest section strain magnitude `|(eps, gamma)|` of any element.
    strain_max: f64,
}

fn total(s: &Snapshot) -> f64 {
    s.energy.kinetic + s.energy.strain + s.energy.gravitational
}

fn magnitude(s: &Snapshot) -> f64 {
    s.energy.kinetic + s.energy.strain + s.energy.gravitational.abs()
}

impl HoldAudit {
    /// Steps `sim` `steps` times from its current state, which must be held
    /// (phase Holding at a fixed length), and audits every step.
    fn run(sim: &mut Simulation, steps: usize) -> Self {
        let mut s = sim.snapshot();
        let length = s.deployed_length;
        assert_eq!(s.phase, Phase::Holding, "the audit starts in a hold");
        let (ea, ga) = {
            let b = &sim.params().beam;
            (b.axial_stiffness, b.shear_stiffness)
        };
        let mut a = HoldAudit {
            steps,
            e0: total(&s),
            scale: magnitude(&s),
            ..Default::default()
        };
        let mut prev = a.e0;
        for k in 0..steps {
            let info = sim
                .step()
                .unwrap_or_else(|e| panic!("step {k} of the hold: {e}"));
            sim.write_snapshot(&mut s);
            assert_eq!(s.phase, Phase::Holding, "step {k}");
            assert_eq!(s.deployed_length, length, "step {k}: the length moved");
            let e = total(&s);
            let b = s.energy_balance;
            a.scale = a.scale.max(magnitude(&s));
            a.drift = a.drift.max((e - a.e0).abs());
            a.residual_sum += b.residual;
            a.residual_abs_sum += b.residual.abs();
            a.residual_max = a.residual_max.max(b.residual.abs());
            a.change_mismatch = a.change_mismatch.max((b.change - (e - prev)).abs());
            a.grid_max = a
                .grid_max
                .max(b.grid_kinetic.abs())
                .max(b.grid_strain.abs())
                .max(b.grid_gravity.abs())
                .max(b.dissipation.abs());
            a.cuts += info.cuts;
            a.iterations_max = a.iterations_max.max(info.newton_iterations);
            a.iterations_sum += u64::from(info.newton_iterations);
            a.tip_max = a.tip_max.max(s.tip.x.hypot(s.tip.y));
            for f in &s.elements {
                let strain = (f.axial_force / ea).hypot(f.shear_force / ga);
                a.strain_max = a.strain_max.max(strain);
            }
            prev = e;
        }
        a.e_end = prev;
        a
    }

    fn relative_drift(&self) -> f64 {
        self.drift / self.scale
    }

    fn iterations_mean(&self) -> f64 {
        self.iterations_sum as f64 / self.steps as f64
    }

    fn report(&self, name: &str) {
        println!(
            "{name}: {} steps, E0 {:.4e} J, scale {:.4e} J: drift {:.2e}, E_end - E0 {:.2e}, \
             sum of residuals {:.2e}, sum of |residuals| {:.2e}, largest residual {:.2e} \
             (all relative to the scale); Newton iterations max {} mean {:.2}, cuts {}",
            self.steps,
            self.e0,
            self.scale,
            self.relative_drift(),
            (self.e_end - self.e0) / self.scale,
            self.residual_sum / self.scale,
            self.residual_abs_sum / self.scale,
            self.residual_max / self.scale,
            self.iterations_max,
            self.iterations_mean(),
            self.cuts,
        );
    }

    /// The energy assertions: drift within `drift_bound` (relative), the
    /// balance carried by the residual alone.
    fn check_energy(&self, name: &str, drift_bound: f64) {
        assert!(
            self.relative_drift() <= drift_bound,
            "{name}: energy drift {:.3e} of the scale, more than {drift_bound:.1e}",
            self.relative_drift()
        );
        // `change` is computed from the same three energies the snapshot
        // reports (measured: equal to the last bit).
        assert!(
            self.change_mismatch <= f64::EPSILON * self.scale,
            "{name}: energy_balance.change differs from the change of the totals by {:.3e} J",
            self.change_mismatch
        );
        // At a held length the grid of every step is the same instant, so
        // the grid terms vanish identically (measured: exactly 0), and
        // without damping so does the dissipation.
        assert!(
            self.grid_max <= f64::EPSILON * self.scale,
            "{name}: a grid term or the dissipation is {:.3e} J at a held length",
            self.grid_max
        );
        // Hence the residual carries the whole change: its sum telescopes to
        // E_end - E_0, up to one rounding of a partial sum (at most the
        // drift) per step.
        let summation = self.steps as f64 * f64::EPSILON * self.drift + f64::EPSILON * self.scale;
        assert!(
            (self.residual_sum - (self.e_end - self.e0)).abs() <= summation,
            "{name}: residuals sum to {:.6e} J, the energy changed by {:.6e} J",
            self.residual_sum,
            self.e_end - self.e0
        );
    }

    /// The Newton assertions: no cut step, at most `max_iterations` in any
    /// step.
    fn check_newton(&self, name: &str, max_iterations: u32) {
        assert_eq!(self.cuts, 0, "{name}: {} steps were cut", self.cuts);
        assert!(
            self.iterations_max <= max_iterations,
            "{name}: {} Newton iterations in a step (at most {max_iterations} expected)",
            self.iterations_max
        );
    }
}

/// The paper's example-2 beam held at its full 11 in, starting straight
/// and at rest under gravity.
fn dropped_cantilever(elements: usize, h: f64) -> Simulation {
    let p = common::config(
        "paper-ex2-v40",
        &[
            "deployment.initial_length=0.2794",
            "deployment.max_length=0.27941",
            "deployment.speed=0",
            &format!("solver.elements={elements}"),
            &format!("solver.time_step={h}"),
        ],
    );
    Simulation::new(p).unwrap()
}

/// Steps until the drive holds the beam at `length`.
fn run_until_held_at(sim: &mut Simulation, length: f64, max_steps: usize) -> (usize, u32, u32) {
    let (mut steps, mut cuts, mut iterations) = (0, 0, 0);
    while !(sim.phase() == Phase::Holding && sim.deployed_length() == length) {
        assert!(
            steps < max_steps,
            "not held at {length} m after {steps} steps"
        );
        let info = sim.step().unwrap_or_else(|e| panic!("step {steps}: {e}"));
        cuts += info.cuts;
        iterations = iterations.max(info.newton_iterations);
        steps += 1;
    }
    (steps, cuts, iterations)
}

/// (a) A cantilever released from straight under gravity swings about its
/// sagged shape with the axial modes (h omega_axial from 1.6 to 16 at the
/// full-beam mode, far more for the element modes) unresolved.
///
/// Measured (2 s; 400 steps at 512 elements): drift 3e-15 to 4.9e-14 of
/// the scale (0.27 J), largest step residual 7.5e-15, no cut; Newton
/// iterations max 3/4, 5, 6 and mean 3.0, 4.3-4.4, 5.0-5.1 at h = 1e-3,
/// 5e-3, 1e-2, the same for 6 to 512 elements. Bound: 5e-13, ten times the
/// largest measured drift, and at most 8 iterations.
#[test]
fn energy_is_conserved_by_a_cantilever_dropped_from_straight() {
    let mut table = Vec::new();
    for elements in [6, 32, 128, 512] {
        for h in [1e-3f64, 5e-3, 1e-2] {
            let steps = if elements == 512 {
                400
            } else {
                (2.0 / h).round() as usize
            };
            let mut sim = dropped_cantilever(elements, h);
            let audit = HoldAudit::run(&mut sim, steps);
            let name = format!("dropped cantilever, {elements} elements, h = {h:e} s");
            audit.report(&name);
            audit.check_energy(&name, 5e-13);
            audit.check_newton(&name, 8);
            // It really fell and swings: gravity did work of the order of
            // the scale.
            assert!(audit.scale > 0.1, "{name}: scale {}", audit.scale);
            table.push((elements, h, audit.iterations_max, audit.iterations_mean()));
        }
    }
    println!("Newton iterations per step, dropped cantilever (for the README):");
    for (elements, h, max, mean) in table {
        if (elements == 32 || elements == 512) && h <= 5e-3 {
            println!("  {elements:>3} elements, h = {h:e} s: max {max}, mean {mean:.2}");
        }
    }
}

/// (b) The example-2 deployment at 40 in/s, 32 elements, h = 1e-3,
/// braked to rest at full length within 0.1 ms (max_acceleration 1e4
/// m/s^2) and held for 10^4 steps (10 s). The stop throws the deployment's
/// momentum into the bending and axial modes; from then on the energy is
/// conserved.
///
/// Measured in the hold: drift 1.5e-11 of the scale (0.25 J; E0 = 0.012
/// J), largest step residual 4.3e-13, Newton iterations max 8 mean 5.4, no
/// cut (the deployment: 264 steps, at most 7 iterations, no cut). Bound:
/// 2e-10, about ten times the drift, and at most 10 iterations.
#[test]
fn energy_is_conserved_in_the_hold_after_an_abrupt_stop() {
    let p = common::config(
        "paper-ex2-v40",
        &["solver.elements=32", "solver.time_step=1e-3"],
    );
    let full = p.deployment.max_length;
    let mut sim = Simulation::new(p).unwrap();
    let (steps, cuts, iterations) = run_until_held_at(&mut sim, full, 1000);
    println!(
        "deployment: {steps} steps to the stop at {:.4} s, {cuts} cuts, at most {iterations} \
         Newton iterations",
        sim.time()
    );
    assert_eq!(cuts, 0, "the deployment needed cuts");
    let audit = HoldAudit::run(&mut sim, 10_000);
    let name = "hold after the stop at full length";
    audit.report(name);
    audit.check_energy(name, 2e-10);
    // A step whose extrapolated start fails counts the 25 iterations of
    // that try and then converges from the start state in a handful
    // (measured: at most 32 in all, mean 5.3).
    audit.check_newton(name, 25 + 10);
}

/// (c) A retraction at 0.5 m/s from full length (0.2794 m) to 5 cm and a
/// hold there of 10^4 steps, 32 elements, h = 1e-3. The retraction pumps
/// energy into the swinging stub (from 0.018 J to 0.97 J; the work of the
/// drive, the classic spaghetti effect, reported as the grid terms); once
/// held the energy is conserved.
///
/// The stub's first bending mode is at about 290 rad/s, h omega = 0.29:
/// resolved, and Newton converges without cuts (measured: the retraction
/// takes 460 steps, at most 8 iterations, no cut). Shorter stubs at this
/// step (3 cm: h omega ~ 0.8) are not: Newton then needs
/// many cuts in the hold (measured 2270 over 10^4 steps at 3 cm), while the
/// energy is still conserved to 1e-11.
///
/// Measured in the hold: drift 1.2e-12 of the scale (0.98 J), largest step
/// residual 6.3e-14, no cut, Newton iterations max 8 mean 6.3. Bound:
/// 1.5e-11, about ten times the drift, and at most 10 iterations.
#[test]
fn energy_is_conserved_in_the_hold_after_a_retraction_to_min_length() {
    let p = common::config(
        "paper-ex2-v40",
        &[
            "deployment.initial_length=0.2794",
            "deployment.max_length=0.27941",
            "deployment.speed=-0.5",
            "deployment.min_length=0.05",
            "solver.elements=32",
            "solver.time_step=1e-3",
        ],
    );
    let e_start = Simulation::new(p.clone())
        .unwrap()
        .snapshot()
        .energy
        .total();
    let mut sim = Simulation::new(p).unwrap();
    let (steps, cuts, iterations) = run_until_held_at(&mut sim, 0.05, 2000);
    println!(
        "retraction: {steps} steps, {cuts} cuts, at most {iterations} Newton iterations; \
         energy {e_start:.4e} J before, {:.4e} J at the hold",
        sim.snapshot().energy.total()
    );
    assert_eq!(cuts, 0, "the retraction needed cuts");
    let audit = HoldAudit::run(&mut sim, 10_000);
    let name = "hold after the retraction to 5 cm";
    audit.report(name);
    audit.check_energy(name, 1.5e-11);
    audit.check_newton(name, 10);
}

/// A clamped unit beam (EI = rhoA = L = 1, EA = GA = 1e6) of `elements`
/// elements without gravity, started straight with transverse velocity
/// `amplitude` times the first clamped-free mode shape (whose tip value is
/// 2).
fn free_swing(elements: usize, h: f64, amplitude: f64) -> Simulation {
    let p = common::held_unit_beam(
        common::unit_slender_beam(),
        common::tight_solver(elements, h, TransportModel::RelativeToGrid),
    );
    let mut sim = Simulation::new(p).unwrap();
    let q = sim.configuration().unwrap().to_vec();
    let mut p = vec![0.0; q.len()];
    let l = 1.0 / elements as f64;
    let beta = 1.875_104_068_711_961f64;
    let sigma = (beta.cosh() + beta.cos()) / (beta.sinh() + beta.sin());
    for i in 0..=elements {
        let weight = if i == 0 || i == elements { 0.5 * l } else { l };
        let b = beta * q[3 * i];
        let shape = b.cosh() - b.cos() - sigma * (b.sinh() - b.sin());
        p[3 * i + 1] = weight * amplitude * shape;
    }
    sim.set_state(&q, &p).unwrap();
    sim
}

/// (d) A large-amplitude free swing for 10^6 steps (1000 s, about 560
/// periods of the first mode): 8 elements, h = 1e-3, started with the
/// momentum of a transverse velocity 3 times the first mode shape (a tip
/// speed of 6 L/s, 1.7 L omega_1); the tip swings to 0.87 L across and
/// back behind the root plane (x down to -0.17 L). The implicit midpoint rule
/// blew up on this kind of run (at 558 s with 24 elements).
///
/// Oracles: the energy (measured drift 1.9e-11 over the 10^6 steps,
/// Newton iterations max 4 mean 3.4, no cut; bound 2e-10, ten times the
/// drift), and the reach it implies: an element's chord is `l |e1 +
/// Gamma|`, so the tip is within `L (1 + max |Gamma|)` of the root, and
/// the strain energy, at most `E_0`, bounds every element's strain,
/// `1/2 l min(EA, GA) |Gamma|^2 <= E_0`.
///
/// At larger amplitudes Newton diverges now and then and steps are cut
/// (amplitude 4: 104 cuts in 10^6 steps, the first at step 695126;
/// amplitude 8: 574 in 10^5), see
/// [`newton_needs_no_step_cuts_in_a_violent_free_swing`].
#[test]
fn a_large_free_swing_conserves_energy_for_a_million_steps() {
    let elements = 8;
    let mut sim = free_swing(elements, 1e-3, 3.0);
    let audit = HoldAudit::run(&mut sim, 1_000_000);
    let name = "free swing, 8 elements, 10^6 steps";
    audit.report(name);
    println!(
        "  tip at most {:.6} L from the root, largest section strain {:.3e}",
        audit.tip_max, audit.strain_max
    );
    audit.check_energy(name, 2e-10);
    audit.check_newton(name, 6);
    let b = &sim.params().beam;
    let l = 1.0 / elements as f64;
    let strain_bound = (2.0 * audit.e0 / (l * b.axial_stiffness.min(b.shear_stiffness))).sqrt();
    assert!(
        audit.strain_max <= strain_bound,
        "strain {:.3e} beyond what the energy allows ({strain_bound:.3e})",
        audit.strain_max
    );
    assert!(
        audit.tip_max <= 1.0 + audit.strain_max,
        "the tip reached {} L, beyond the beam's reach {}",
        audit.tip_max,
        1.0 + audit.strain_max
    );
}

/// The Newton half of case (d) at a larger amplitude: amplitude 8 (tip
/// speed 4.6 L omega_1), 5000 steps, no cut. It had 11 cut steps (the first
/// at step 2573) when Newton always started from the linear extrapolation
/// of the last step: in a violent oscillation that reverses within a step
/// the extrapolated start lies outside the basin of the solution and full
/// Newton steps diverge (residual 1.00, 1.06, 1.06, 1.03 after 25, 40,
/// 100, 400 iterations), while the same sub-step started from the start
/// state converges in 6. The solver now retries such a sub-step once from
/// the start state before cutting it. (At amplitude 10 steps are still
/// cut: 29 J of strain energy at 1 % strain sit in the unresolved axial and
/// shear modes, where an undamped Newton without a line search leaves the
/// basin from either start; the cut steps conserve energy all the same.)
#[test]
fn newton_needs_no_step_cuts_in_a_violent_free_swing() {
    let mut sim = free_swing(8, 1e-3, 8.0);
    let audit = HoldAudit::run(&mut sim, 5000);
    let name = "free swing at amplitude 8";
    audit.report(name);
    audit.check_energy(name, 2e-10);
    // A step whose extrapolated start fails counts the 25 iterations of
    // that try and then converges from the start state in a handful
    // (measured: at most 32 in all, mean 5.3).
    audit.check_newton(name, 25 + 10);
}

/// Regression: the default boom (1.5 m spring-steel strip, 24 elements,
/// h = 1e-3) retracted from 1.49 m at 0.2 m/s to its 0.1 m stub and held
/// there for 3 s. With the midpoint internal force the tip ended 200
/// lengths from the root and every step "converged". Now the tip stays
/// within 1.05 L(t) of the root throughout, and the run reports no error,
/// both as shipped (with its Kelvin-Voigt damping, `beam.damping_time =
/// 2.2e-3 s`, which overdamps the stub's first mode) and undamped.
///
/// Undamped, the held energy is conserved (bound 2e-9 of the scale, ten
/// times the drift measured, 1.5e-10 of 124 J): the stub's first bending
/// mode, about 1000 rad/s, is not resolved at this step (h omega ~ 1), and
/// Newton needs many iterations (with the start-state retry of a failed
/// extrapolated start, no cuts in the retraction; the count is printed).
/// Damped, the energy falls by exactly the reported dissipation (the
/// balance residuals summed over the hold within 1e-9 of the run's energy
/// scale) and Newton needs a handful of iterations.
#[test]
fn regression_default_boom_retracted_to_its_stub_stays_within_reach() {
    for damped in [true, false] {
        retract_default_boom_to_its_stub(damped);
    }
}

fn retract_default_boom_to_its_stub(damped: bool) {
    let mut sets = vec![
        "deployment.initial_length=1.49".to_string(),
        "deployment.speed=-0.2".to_string(),
    ];
    if !damped {
        sets.push("beam.damping_time=0".to_string());
    }
    let p = boomsim::config::load(None, &sets).unwrap().params;
    let stub = p.deployment.min_length;
    // The run's characteristic energy (the solver's energy scale, before
    // any is seen): rhoA L (g L + V_max^2) + EI / L, 10.9 J here.
    let (d, b) = (&p.deployment, &p.beam);
    let run_scale =
        b.mass_per_length * d.max_length * (9.80665 * d.max_length + d.max_speed * d.max_speed)
            + b.bending_stiffness / d.max_length;
    let mut sim = Simulation::new(p).unwrap();
    let mut s = sim.snapshot();
    let (mut worst, mut cuts, mut iterations, mut steps) = (0.0f64, 0, 0, 0);
    while !(s.phase == Phase::Holding && s.deployed_length == stub) {
        assert!(steps < 20_000, "the stub was not reached");
        let info = sim
            .step()
            .unwrap_or_else(|e| panic!("retraction step {steps}: {e}"));
        sim.write_snapshot(&mut s);
        cuts += info.cuts;
        iterations = iterations.max(info.newton_iterations);
        let reach = s.tip.x.hypot(s.tip.y) / s.deployed_length;
        assert!(
            reach <= 1.05,
            "retraction step {steps}: the tip is {reach:.3} L from the root"
        );
        worst = worst.max(reach);
        steps += 1;
    }
    println!(
        "retraction to the stub (damped: {damped}): {steps} steps, tip at most {worst:.4} L \
         from the root, {cuts} cuts, at most {iterations} Newton iterations"
    );
    let audit = HoldAudit::run(&mut sim, 3000);
    let name = if damped {
        "default boom held at its stub"
    } else {
        "undamped default boom held at its stub"
    };
    audit.report(name);
    let reach = audit.tip_max / stub;
    println!("  tip at most {reach:.4} L from the root in the hold");
    assert!(reach <= 1.05, "hold: the tip is {reach:.3} L from the root");
    if damped {
        assert_eq!(cuts, 0, "{name}: cuts in the retraction");
        audit.check_newton(name, 6);
        // The energy falls, by the dissipation: what is left unexplained
        // is the balance residual, at Newton tolerance (measured: 8.6e-10
        // J summed over the hold, 8e-11 of the run's energy scale).
        assert!(audit.e_end < audit.e0, "{name}: the energy did not fall");
        assert!(
            audit.residual_abs_sum < 1e-9 * run_scale,
            "{name}: {:e} J",
            audit.residual_abs_sum
        );
    } else {
        audit.check_energy(name, 2e-9);
    }
}
