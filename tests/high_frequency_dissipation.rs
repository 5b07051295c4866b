//! `solver.high_frequency_dissipation`: the dissipative scheme's spectral
//! radius, momentum and energy balance, and the two runs it exists for.
//!
//! Oracles, from outside the solver:
//! * one linear mode: a single clamped element held at its length, the tip
//!   moving along the axis only, is exactly the linear oscillator
//!   `m u'' + k u = 0` with `m = rhoA l/3` (the consistent mass of the free
//!   node), `k = EA/l` (Reissner's axial strain is linear in the tip's axial
//!   position). The scheme is then the theta method with `theta = (1 +
//!   chi)/2`, whose amplification factor `lambda = (1 - i (1 - theta) W) /
//!   (1 + i theta W)`, `W = omega h`, is written here from the closed form:
//!   the energy of every step must be `|lambda|^2` times that of the step
//!   before (to the Newton tolerance, 1e-12 here: agreement 1e-9), and the
//!   energy balance must report exactly that loss as the numerical
//!   dissipation;
//! * free flight: the internal forces sum to zero and the dissipative terms
//!   change no momentum sum, so the total linear momentum changes by
//!   exactly `h M g` per step (to the Newton tolerance); the velocity
//!   term, projected off the rigid rotation in free flight, changes no
//!   angular momentum either: about the centre of mass (the lumped weights
//!   of the gravity load, so that gravity exerts no torque about it) it
//!   stays at its start value to the Newton tolerance times the step
//!   count, as the conserving scheme's does, at `chi` = 0.5 and 1; every
//!   step's balance closes and its numerical dissipation is `>= 0`;
//! * a prescribed turning hub: the energy balance with the hub's work and
//!   the scheme's dissipation (the conservation law) closes at round-off
//!   every step of a spinning deployment and of the spin-up manoeuvre, at
//!   `chi` = 0.5 and 1, the dissipation `>= 0` every step; and the
//!   unresolved axial mode on a slowly turning hub has the non-rotating
//!   closed form's energy ratio per step in the limit, approached at
//!   second order in the rate (the mirror symmetry makes it even);
//! * a free hub (module docs of `core::dynamics`, (P6)): hub and beam
//!   keep their total angular momentum about the axis, computed here from
//!   the state (`J Omega + sum_i q_i x p_i + p_theta_i`), as the
//!   conserving scheme does on the same free-hub deployment of
//!   `tests/rotating_base.rs` (the projection taken out, the drift is four
//!   orders larger); the balance closes at the conserving scheme's level
//!   with the dissipation `>= 0` every step; and the held stub on a free
//!   hub meets the same Newton and cut targets as on the fixed base;
//! * the assembled tangent with the dissipation against central
//!   differences of the residual (unit test in `core::dynamics::assembly`);
//! * `chi = 0` is the conserving scheme bit for bit: the golden recordings
//!   of `tests/replay.rs` replay unchanged, and here the undamped stub is
//!   run with the key absent and with it set to 0, compared to the last bit;
//! * the stub and the commanded soak against the measured targets of
//!   issue 21 (at most 6 Newton iterations a step and 1 % cut on the held
//!   stub, the tip within 1.0005 L), with every step's energy balance
//!   closing at round-off (the conservation law with the new term), on a
//!   moving grid with Kelvin-Voigt damping too. The conserving scheme is
//!   run on the same commands, and must show the pumping (over 1 J on the
//!   stub) for the comparison to mean anything. The soak costs two 600 s
//!   runs, about 20 s in the test profile, as `tests/commanded_soak.rs`.

mod common;

use boomsim::core::{Params, Phase, Simulation, Snapshot};
use common::xorshift::Xorshift64;

fn default_boom(sets: &[&str]) -> Params {
    let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
    boomsim::config::load(None, &sets).unwrap().params
}

/// What 600 s of random speed commands did to the undamped default boom.
struct Soak {
    reach: f64,
    /// The state `(q, p)` on the stub when its energy was largest.
    stub_state: (Vec<f64>, Vec<f64>),
    stub_energy: f64,
    stub_iterations: f64,
    stub_cuts: f64,
    stub_steps: u64,
    worst_residual: f64,
    max_iterations: u32,
    shortest: f64,
    longest: f64,
}

/// The command statistics: a speed uniformly within the drive's
/// limits, held for a time uniform in [0.05, 0.5] s; `seconds` of it.
fn random_commands(chi: Option<f64>, seconds: f64, seed: u64) -> Soak {
    let mut sets = vec!["beam.damping_time=0".to_string()];
    if let Some(chi) = chi {
        sets.push(format!("solver.high_frequency_dissipation={chi}"));
    }
    let sets: Vec<&str> = sets.iter().map(|s| s.as_str()).collect();
    let p = default_boom(&sets);
    let (v_max, min_length) = (p.deployment.max_speed, p.deployment.min_length);
    let mut sim = Simulation::new(p).unwrap();
    // A fixed, reproducible command sequence.
    let mut random = Xorshift64::new(seed);
    let mut uniform = || random.uniform();
    let mut snap = sim.snapshot();
    let mut out = Soak {
        reach: 0.0,
        stub_state: (Vec::new(), Vec::new()),
        stub_energy: 0.0,
        stub_iterations: 0.0,
        stub_cuts: 0.0,
        stub_steps: 0,
        worst_residual: 0.0,
        max_iterations: 0,
        shortest: f64::INFINITY,
        longest: 0.0,
    };
    let steps = (seconds / 1e-3).round() as u64;
    let mut next_command = 0u64;
    for step in 0..steps {
        if step == next_command {
            sim.set_commanded_speed(v_max * (2.0 * uniform() - 1.0))
                .unwrap();
            next_command += (50.0 + 450.0 * uniform()).round() as u64;
        }
        let info = sim
            .step()
            .unwrap_or_else(|e| panic!("chi {chi:?}, step {step}: {e}"));
        sim.write_snapshot(&mut snap);
        if snap.deployed_length == min_length {
            out.stub_steps += 1;
            out.stub_iterations += f64::from(info.newton_iterations);
            out.stub_cuts += f64::from(info.cuts);
            let e = &snap.energy;
            if e.kinetic + e.strain > out.stub_energy {
                out.stub_energy = e.kinetic + e.strain;
                out.stub_state = (
                    sim.configuration().unwrap().to_vec(),
                    sim.momenta().unwrap().to_vec(),
                );
            }
        }
        out.max_iterations = out.max_iterations.max(info.newton_iterations);
        out.reach = out
            .reach
            .max(snap.tip.x.hypot(snap.tip.y) / snap.deployed_length);
        out.worst_residual = out.worst_residual.max(snap.energy_balance.residual.abs());
        out.shortest = out.shortest.min(snap.deployed_length);
        out.longest = out.longest.max(snap.deployed_length);
    }
    out
}

/// `|lambda|^2` of the theta method, `theta = (1 + chi)/2`, for the linear
/// oscillator at `W = omega h`: `|1 - i (1-theta) W|^2 / |1 + i theta W|^2`.
fn energy_ratio_per_step(chi: f64, w: f64) -> f64 {
    let theta = 0.5 * (1.0 + chi);
    (1.0 + (1.0 - theta).powi(2) * w * w) / (1.0 + theta * theta * w * w)
}

/// One clamped element of the default strip held at 0.1 m, no gravity, the
/// tip set moving along the axis at 1 m/s: the axial mode alone
/// (`omega = sqrt(3 EA / (rhoA l^2))`, 87,400 rad/s), from `omega h = 0.3`
/// to the stub's 87. Every step's energy is `|lambda|^2` times the last
/// one's, and the balance books the loss as the numerical dissipation.
#[test]
fn one_axial_mode_loses_energy_per_step_as_the_theta_method_analysis_says() {
    let (rho_a, l, omega) = stub_axial_mode();
    for chi in [0.0, 0.1, 0.5, 1.0] {
        for w in [0.3, 2.0, 10.0, omega * 1e-3] {
            let h = w / omega;
            let sets = [
                "solver.elements=1".to_string(),
                "deployment.speed=0".to_string(),
                "beam.damping_time=0".to_string(),
                "environment.gravity=[0.0, 0.0]".to_string(),
                "solver.newton_tolerance=1e-12".to_string(),
                format!("solver.time_step={h:e}"),
                format!("solver.high_frequency_dissipation={chi}"),
            ];
            let sets: Vec<&str> = sets.iter().map(|s| s.as_str()).collect();
            let mut sim = Simulation::new(default_boom(&sets)).unwrap();
            let q = sim.configuration().unwrap().to_vec();
            let mut p = vec![0.0; 6];
            // The free node's momentum of a tip velocity u: rhoA l/3 u.
            p[3] = rho_a * l / 3.0 * 1.0;
            sim.set_state(&q, &p).unwrap();
            let energy = |s: &Snapshot| s.energy.kinetic + s.energy.strain;
            let mut before = energy(&sim.snapshot());
            let start = before;
            let expected = energy_ratio_per_step(chi, w);
            let mut checked = 0;
            for step in 0..12 {
                sim.step().unwrap();
                let s = sim.snapshot();
                let after = energy(&s);
                if before < 1e-5 * start {
                    break;
                }
                // Newton's tolerance (1e-12) of the largest term of the
                // residual, the stiffness term, which is omega h times the
                // momentum: each energy is known to about 1e-12 omega h of
                // the start's.
                let allowed = 1e-11 * (1.0 + w) * start;
                let ratio = after / before;
                assert!(
                    (after - expected * before).abs() < 1e-9 * before + allowed,
                    "chi {chi}, omega h {w}, step {step}: energy ratio {ratio} against \
                     |lambda|^2 = {expected}"
                );
                let b = s.energy_balance;
                assert!(
                    (b.numerical_dissipation - (before - after)).abs() < allowed,
                    "chi {chi}, omega h {w}: {b:?}"
                );
                assert!(b.residual.abs() < allowed, "{b:?}");
                before = after;
                checked += 1;
            }
            assert!(
                checked >= 2,
                "chi {chi}, omega h {w}: {checked} steps checked"
            );
        }
    }
}

/// The axial mode of [`one_axial_mode_loses_energy_per_step_as_the_theta_method_analysis_says`]
/// on a prescribed hub turning at `rate` (radius 0): the energy of the
/// vibration per step, as the difference of the energies of the kicked
/// element and of the same element turning without the kick (the rigid
/// rotation and its centrifugal stretch cancel), over the last step's.
fn rotating_axial_mode_ratios(chi: f64, w: f64, rate: f64) -> Vec<f64> {
    let (rho_a, l, omega) = stub_axial_mode();
    let h = w / omega;
    let sets = [
        "solver.elements=1".to_string(),
        "deployment.speed=0".to_string(),
        "beam.damping_time=0".to_string(),
        "environment.gravity=[0.0, 0.0]".to_string(),
        "solver.newton_tolerance=1e-12".to_string(),
        "base.mode=\"prescribed\"".to_string(),
        format!("base.initial_rate={rate:e}"),
        format!("solver.time_step={h:e}"),
        format!("solver.high_frequency_dissipation={chi}"),
    ];
    let sets: Vec<&str> = sets.iter().map(|s| s.as_str()).collect();
    let mut kicked = Simulation::new(default_boom(&sets)).unwrap();
    let mut rigid = Simulation::new(default_boom(&sets)).unwrap();
    let q = kicked.configuration().unwrap().to_vec();
    let mut p = kicked.momenta().unwrap().to_vec();
    p[3] += rho_a * l / 3.0 * 1.0;
    kicked.set_state(&q, &p).unwrap();
    let energy = |s: &Snapshot| s.energy.kinetic + s.energy.strain;
    let vibration = |a: &Simulation, b: &Simulation| energy(&a.snapshot()) - energy(&b.snapshot());
    let mut before = vibration(&kicked, &rigid);
    let start = before;
    let mut ratios = Vec::new();
    for _ in 0..12 {
        kicked.step().unwrap();
        rigid.step().unwrap();
        let after = vibration(&kicked, &rigid);
        if before < 1e-5 * start {
            break;
        }
        ratios.push(after / before);
        before = after;
    }
    ratios
}

/// The key absent and set to 0 give the same run to the last bit (the
/// conserving scheme's code path; the golden recordings of
/// `tests/replay.rs` check it against the recorded runs).
#[test]
fn zero_dissipation_is_the_conserving_scheme_bit_for_bit() {
    let run = |sets: &[&str]| {
        let mut sim = Simulation::new(default_boom(sets)).unwrap();
        for _ in 0..3000 {
            sim.step().unwrap();
        }
        let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        (
            bits(sim.configuration().unwrap()),
            bits(sim.momenta().unwrap()),
        )
    };
    let undamped = ["beam.damping_time=0", "deployment.speed=-0.2"];
    let a = run(&undamped);
    let b = run(&[
        undamped[0],
        undamped[1],
        "solver.high_frequency_dissipation=0",
    ]);
    assert!(a == b, "high_frequency_dissipation = 0 changed the run");
}

/// The message refusing `solver.high_frequency_dissipation = chi` with the
/// configuration file `config` (None: the embedded default), from loading
/// or from making the simulation.
fn refusal(config: Option<&str>, chi: &str) -> String {
    let path = config.map(|name| {
        std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("config")
            .join(format!("{name}.toml"))
    });
    let sets = vec![format!("solver.high_frequency_dissipation={chi}")];
    match boomsim::config::load(path.as_deref(), &sets) {
        Err(e) => e.to_string(),
        Ok(c) => Simulation::new(c.params).unwrap_err().to_string(),
    }
}

/// Bad values are refused by name, with what is accepted.
#[test]
fn out_of_range_values_are_refused_by_name() {
    for bad in ["-0.1", "1.5", "nan"] {
        let e = refusal(None, bad);
        assert!(
            e.contains("solver.high_frequency_dissipation") && e.contains("[0, 1]"),
            "{bad}: {e}"
        );
    }
}

/// The unresolved axial mode on a turning hub: as the hub's rate `Omega`
/// goes to 0 against `omega`, the vibration's energy ratio per step tends
/// to the non-rotating closed form `|lambda|^2` of the theta method. Its
/// departure is even in `Omega` (turning the other way is the mirror image
/// of the same motion, with the same energies) and smooth, hence of second
/// order: it falls by 100 from 0.01 to 0.001 rad/s (90 to 110 asserted),
/// is the same for `-Omega`, and at 0.001 rad/s is below 1e-4 of
/// `|lambda|^2` (measured: 1e-7 to 3e-5 of it; at 1 rad/s the Coriolis and
/// centrifugal coupling of the one element already moves it by 1e-2 to
/// 1e-1), from `omega h = 2` to the stub's 87.4 at `chi` = 0.5 and 1.
#[test]
fn an_axial_mode_on_a_slowly_turning_hub_tends_to_the_non_rotating_radius() {
    for chi in [0.5, 1.0] {
        for w in [2.0, 10.0, 87.4] {
            let expected = energy_ratio_per_step(chi, w);
            let off = |rate: f64| {
                let ratios = rotating_axial_mode_ratios(chi, w, rate);
                assert!(ratios.len() >= 2, "chi {chi}, omega h {w}: {ratios:?}");
                ratios
                    .iter()
                    .map(|r| (r - expected).abs())
                    .fold(0.0f64, f64::max)
            };
            let (coarse, fine, mirrored) = (off(1e-2), off(1e-3), off(-1e-2));
            let order = coarse / fine;
            assert!(
                (90.0..110.0).contains(&order),
                "chi {chi}, omega h {w}: {coarse:e} at 0.01 rad/s, {fine:e} at 0.001"
            );
            assert!(
                (mirrored - coarse).abs() < 1e-6 * coarse,
                "chi {chi}, omega h {w}: {mirrored:e} turning back, {coarse:e}"
            );
            assert!(
                fine < 1e-4 * expected,
                "chi {chi}, omega h {w}: {fine:e} off |lambda|^2 = {expected:e}"
            );
        }
    }
}

/// A free hub with the dissipation on is accepted (the velocity term is
/// projected off the rotation about the hub axis, module docs of
/// `core::dynamics`, (P6)): `config/spinning-deploy.toml` (a free hub)
/// runs at `chi = 0.2`; out-of-range values on it are still refused by
/// name, with the range.
#[test]
fn a_free_hub_with_the_dissipation_on_is_accepted() {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("config/spinning-deploy.toml");
    let sets = vec!["solver.high_frequency_dissipation=0.2".to_string()];
    let p = boomsim::config::load(Some(&path), &sets).unwrap().params;
    assert_eq!(p.base.mode, boomsim::core::BaseMode::Free);
    let mut sim = Simulation::new(p).unwrap();
    for _ in 0..100 {
        sim.step().unwrap();
    }
    assert!(sim.snapshot().energy_balance.numerical_dissipation >= 0.0);
    for bad in ["-0.1", "1.5"] {
        let e = refusal(Some("spinning-deploy"), bad);
        assert!(
            e.contains("solver.high_frequency_dissipation") && e.contains("[0, 1]"),
            "{bad}: {e}"
        );
    }
}

/// The angular momentum about the hub axis (the origin) of the hub and
/// the beam, from the state: `J Omega + sum_i (x_i p_y,i - y_i p_x,i +
/// p_theta,i)`.
fn hub_and_beam_angular_momentum(sim: &Simulation, inertia: f64) -> f64 {
    let beam: f64 = sim
        .configuration()
        .unwrap()
        .chunks_exact(3)
        .zip(sim.momenta().unwrap().chunks_exact(3))
        .map(|(q, p)| q[0] * p[1] - q[1] * p[0] + p[2])
        .sum();
    inertia * sim.hub_rate() + beam
}

/// What the free-hub deployment of `tests/rotating_base.rs` measured.
struct FreeHubRun {
    steps: usize,
    /// The largest change of the total angular momentum from its start.
    momentum_drift: f64,
    /// The largest energy residual of a step over the run's energy scale.
    residual: f64,
    /// The smallest numerical dissipation of a step, and their sum.
    least: f64,
    dissipated: f64,
}

/// [`common::stiff_beam_on_a_free_hub`] at `r = 0.3`, `J = 0.5`, deployed
/// from 0.2 m to 1 m at step `h` with the dissipation at `chi`, with a tip
/// body `tip` if given.
fn free_hub_deployment(chi: f64, h: f64, tip: Option<boomsim::core::TipParams>) -> FreeHubRun {
    let inertia = 0.5;
    let mut params = common::stiff_beam_on_a_free_hub(0.3, inertia, h);
    params.solver.high_frequency_dissipation = chi;
    params.tip = tip;
    let mut sim = Simulation::new(params).unwrap();
    let start = hub_and_beam_angular_momentum(&sim, inertia);
    let mut run = FreeHubRun {
        steps: 0,
        momentum_drift: 0.0,
        residual: 0.0,
        least: f64::INFINITY,
        dissipated: 0.0,
    };
    let mut scale = 0.0f64;
    while sim.deployed_length() < 1.0 - 1e-9 {
        sim.step().unwrap();
        run.steps += 1;
        let drift = (hub_and_beam_angular_momentum(&sim, inertia) - start).abs();
        run.momentum_drift = run.momentum_drift.max(drift);
        let s = sim.snapshot();
        let b = &s.energy_balance;
        scale = scale.max(s.energy.kinetic).max(s.energy.strain);
        run.residual = run.residual.max(b.residual.abs());
        run.least = run.least.min(b.numerical_dissipation);
        run.dissipated += b.numerical_dissipation;
    }
    run.momentum_drift /= start.abs();
    run.residual /= scale;
    run
}

/// issue 21, (P6): the free hub with the dissipation on keeps the angular
/// momentum of hub and beam about the axis. On the free-hub deployment of
/// `tests/rotating_base.rs` (r = 0.3, J = 0.5, 0.2 m to 1 m at 0.2 m/s,
/// 2000 and 4000 steps) at `chi` = 0.5 and 1, h = 2 ms and 1 ms, the
/// total angular momentum computed here from the state drifts no more
/// than the conserving scheme's on the same run (whose drift, 3.2e-8 and
/// 9.5e-9 of it, is the energy-conserving internal force's own
/// second-order defect, `tests/rotating_base.rs`; the velocity term
/// projected adds only round-off: asserted within twice the conserving
/// drift plus 1e-13 per step). Without the projection the velocity term
/// drifts by 3.5e-4, 1.8e-4 of it (measured with the projection taken
/// out): four orders above the bound. Every step's energy balance, with
/// the hub's kinetic energy through the clamp's work and the scheme's
/// dissipation, closes at the conserving scheme's level (measured 2.6 to
/// 2.7 times its residual on the same run, 1e-10 J at most, the ratio of
/// the prescribed hub's case below; asserted within 4 times it or 4e-9 of
/// the scale, the prescribed hub's test's 1e-9 being the floor), and the
/// dissipation is `>= 0` every step and positive over the run. (A
/// projection of the free nodes' rotation `J dq_j` alone, without the
/// root's drag `s_j dq_0`, left a first-order drift of 4.2e-7, 2.0e-7:
/// also outside the bound.)
///
/// The same with a tip body of 0.2 kg and 1e-3 kg m^2 (its mass in the
/// root's drag `s` and in the projection's metric), at h = 2 ms: drift
/// 3.4e-8, 2.7e-8 at `chi` = 0.5, 1 (conserving 3.3e-8); the balance's
/// worst step, 3.2e-9 of the scale at `chi = 1`, is the last one, shortened
/// to end at the end of travel, where a prescribed hub's conserving scheme
/// with the same body leaves 2.2e-9 of its scale.
#[test]
fn free_hub_keeps_the_angular_momentum_with_the_dissipation_on() {
    let body = boomsim::core::TipParams {
        mass: 0.2,
        inertia: [0.0, 0.0, 1e-3],
    };
    for (h, tip) in [(2e-3, None), (1e-3, None), (2e-3, Some(body))] {
        let conserving = free_hub_deployment(0.0, h, tip);
        for chi in [0.5, 1.0] {
            let run = free_hub_deployment(chi, h, tip);
            let tip = tip.is_some();
            println!(
                "h = {h}, tip body {tip}, chi = {chi}: {} steps, angular momentum drift {:.2e} (conserving \
                 {:.2e}), energy residual {:.2e} of the scale, dissipation at least {:.2e} J \
                 a step, {:.3e} J in all",
                run.steps,
                run.momentum_drift,
                conserving.momentum_drift,
                run.residual,
                run.least,
                run.dissipated
            );
            let bound = 2.0 * conserving.momentum_drift + 1e-13 * run.steps as f64;
            assert!(
                run.momentum_drift <= bound,
                "h = {h}, chi = {chi}: drift {:e} against {bound:e}",
                run.momentum_drift
            );
            assert!(
                run.residual <= 4.0 * conserving.residual.max(1e-9),
                "h = {h}, chi = {chi}: residual {:e} against the conserving {:e}",
                run.residual,
                conserving.residual
            );
            assert!(run.least >= 0.0, "h = {h}, chi = {chi}: {:e}", run.least);
            assert!(run.dissipated > 0.0, "h = {h}, chi = {chi}");
        }
    }
}

/// Runs `seconds` of `config` with `sets` and returns the worst energy
/// residual of a step relative to the energy scale (the largest kinetic
/// or strain energy of the run), the smallest numerical dissipation
/// of a step, their sum over the run and the hub work's.
fn turning_hub_balance(config: &str, sets: &[&str], seconds: f64) -> (f64, f64, f64, f64) {
    let p = common::config(config, sets);
    let mut sim = Simulation::new(p).unwrap();
    let (mut worst, mut least, mut dissipated, mut work, mut scale) =
        (0.0f64, f64::INFINITY, 0.0, 0.0, 0.0f64);
    while sim.time() < seconds {
        sim.step().unwrap();
        let s = sim.snapshot();
        let b = &s.energy_balance;
        scale = scale.max(s.energy.kinetic).max(s.energy.strain);
        worst = worst.max(b.residual.abs());
        least = least.min(b.numerical_dissipation);
        dissipated += b.numerical_dissipation;
        work += b.hub_work;
    }
    (worst / scale, least, dissipated, work)
}

/// issue 21: a prescribed turning hub with the dissipation on. The root
/// clamped to the moving hub drives the inertia of its Schur complement;
/// the audit's kinematic term counted it as dissipation, so the balance
/// stayed open by `chi/2 kappa rho l_h du_0^2` a step. The spinning
/// deployment of `config/spinning-deploy.toml` driven by a prescribed hub
/// (at its rate, then spun up and down by commands) and the spin-up
/// manoeuvre of `config/spin-up.toml`: every step's balance closes at
/// round-off (the conservation law with the hub's work and the scheme's
/// dissipation), the dissipation is `>= 0` every step and the hub does
/// work.
#[test]
fn prescribed_hub_balance_closes_with_the_dissipation_on() {
    for chi in ["0.5", "1"] {
        let chi_set = format!("solver.high_frequency_dissipation={chi}");
        let deploy = [
            "base.mode=\"prescribed\"",
            "base.hub_inertia=0",
            "beam.damping_time=0",
            &chi_set,
        ];
        let spin = ["beam.damping_time=0", &chi_set];
        for (config, sets, seconds) in [
            ("spinning-deploy", &deploy[..], 6.0),
            ("spin-up", &spin[..], 6.0),
        ] {
            let (worst, least, dissipated, work) = turning_hub_balance(config, sets, seconds);
            assert!(worst < 1e-9, "{config}, chi {chi}: residual {worst:e}");
            assert!(least >= 0.0, "{config}, chi {chi}: dissipation {least:e}");
            assert!(dissipated > 0.0 && work != 0.0, "{config}, chi {chi}");
        }
    }
}

/// The linear momentum of the free `paper-ex1-nu100` beam after release
/// changes by exactly `h M g` per step with the dissipation on.
#[test]
fn free_flight_keeps_linear_momentum_exactly_with_the_dissipation_on() {
    let drift = |chi: f64, h: f64| {
        let (worst, drift, dissipated) = free_flight(chi, h);
        // Every step solved to the Newton tolerance (1e-12): the conserving
        // scheme measured 1e-10 over 60,000 steps (`tests/free_flight.rs`).
        assert!(worst < 1e-10, "chi {chi}, h {h}: {worst:e}");
        (drift, dissipated)
    };
    // The angular momentum to the Newton tolerance times the step count,
    // the conserving scheme's and, with the projected velocity term, the
    // dissipative one's, which still dissipates.
    let h = 1e-4;
    let bound = angular_bound(h);
    let (conserving, _) = drift(0.0, h);
    assert!(conserving < bound, "{conserving:e} against {bound:e}");
    for chi in [0.5, 1.0] {
        let (angular, dissipated) = drift(chi, h);
        assert!(
            angular < bound,
            "chi {chi}: angular momentum drift {angular:e} against {bound:e}"
        );
        assert!(dissipated > 0.0, "chi {chi}: dissipated {dissipated:e} J");
    }
}

/// issue 21: the velocity term of the dissipation changed the angular
/// momentum of a free beam by `-chi/2 sum dq x dw` per step, a defect of
/// first order in the step (before the projection). The beam of the test
/// above at chi = 1 and a coarser step, where that defect is largest.
#[test]
fn angular_momentum_drift_of_the_velocity_term_in_free_flight() {
    let h = 4e-4;
    let (worst, angular, _) = free_flight(1.0, h);
    assert!(worst < 1e-10, "{worst:e}");
    let bound = angular_bound(h);
    assert!(
        angular < bound,
        "angular momentum drift {angular:e} against {bound:e}"
    );
}

/// The relative angular momentum error allowed over the 2 s of
/// [`free_flight`] at step `h`: ten times the Newton tolerance (1e-12) per
/// step, accumulated over the steps, for the conserving and the
/// dissipative scheme alike. Measured over 20,000 steps: 2.0e-8
/// (conserving), 1.1e-7 (chi = 0.5), 2.3e-8 (chi = 1); at a Newton
/// tolerance of 1e-14 (the round-off floors) 5.1e-8, 6.4e-8, 3.3e-8: the
/// same round-off. Without the projection the velocity term's defect was
/// 4.8e-4 at chi = 0.5.
fn angular_bound(h: f64) -> f64 {
    10.0 * 1e-12 * (2.0 / h)
}

/// The worst relative linear momentum error, the largest relative drift
/// of the angular momentum about the origin from its start value plus
/// gravity's angular impulse, and the numerical
/// dissipation over 2 s of free flight of `paper-ex1-nu100` at `chi`, step
/// `h`; every step's balance closed and its dissipation `>= 0`.
fn free_flight(chi: f64, h: f64) -> (f64, f64, f64) {
    let p = common::config(
        "paper-ex1-nu100",
        &[
            "solver.newton_tolerance=1e-12",
            &format!("solver.time_step={h}"),
            &format!("solver.high_frequency_dissipation={chi}"),
        ],
    );
    let (m, g) = (p.beam.mass_per_length, p.environment.gravity);
    let mut sim = Simulation::new(p).unwrap();
    while sim.phase() != Phase::Released {
        sim.step().unwrap();
    }
    let total = |s: &Snapshot| {
        s.momenta
            .iter()
            .fold([0.0, 0.0], |acc, q| [acc[0] + q.px, acc[1] + q.py])
    };
    let mass = m * sim.deployed_length();
    // The centre of mass of the lumped weights (those of the gravity load).
    let centre = |s: &Snapshot| {
        let n = s.nodes.len() - 1;
        let w = |i: usize| {
            if i == 0 || i == n {
                0.5 / n as f64
            } else {
                1.0 / n as f64
            }
        };
        (0..=n).fold([0.0, 0.0], |acc, i| {
            [acc[0] + w(i) * s.nodes[i].x, acc[1] + w(i) * s.nodes[i].y]
        })
    };
    // The angular momentum about the origin; gravity's torque about it is
    // that of the weight at the centre of mass, over a step the midpoint
    // one: `h M c_bar x g`.
    let angular = |s: &Snapshot| {
        s.nodes
            .iter()
            .zip(&s.momenta)
            .map(|(r, q)| r.x * q.py - r.y * q.px + q.ptheta)
            .sum::<f64>()
    };
    let s0 = sim.snapshot();
    let p0 = total(&s0);
    let j0 = angular(&s0);
    let mut drift_j = 0.0f64;
    let scale = p0[0].abs() + p0[1].abs();
    let (mut worst, mut dissipated) = (0.0f64, 0.0);
    let (mut torque_impulse, mut c_prev) = (0.0, centre(&s0));
    let steps = (2.0 / h).round() as usize;
    for k in 1..=steps {
        sim.step().unwrap();
        let s = sim.snapshot();
        let pk = total(&s);
        let c = centre(&s);
        let mid = [0.5 * (c[0] + c_prev[0]), 0.5 * (c[1] + c_prev[1])];
        torque_impulse += h * mass * (mid[0] * g[1] - mid[1] * g[0]);
        c_prev = c;
        drift_j = drift_j.max((angular(&s) - j0 - torque_impulse).abs() / j0.abs());
        let t = k as f64 * h;
        for i in 0..2 {
            let err = (pk[i] - p0[i] - mass * g[i] * t).abs() / (scale + mass * 9.80665 * t);
            worst = worst.max(err);
        }
        assert!(s.energy_balance.numerical_dissipation >= 0.0);
        assert!(s.energy_balance.residual.abs() < 1e-9 * s0.energy.kinetic);
        dissipated += s.energy_balance.numerical_dissipation;
    }
    println!(
        "2 s of free flight at chi = {chi}, h = {h:e}: linear momentum error {worst:.2e}, \
         relative angular momentum drift {drift_j:.3e}, dissipated {dissipated:.3e} J"
    );
    (worst, drift_j, dissipated)
}

/// The centre of mass of a snapshot, `sum_i m_i r_i / M` with `m_i = rhoA
/// l_i` (the node's share of the element lengths; the config has no tip
/// body): the exact centre of mass of the beam whose positions are linear
/// in each element.
fn centre_of_mass(s: &Snapshot) -> [f64; 2] {
    let n = s.nodes.len() - 1;
    let w = |i: usize| if i == 0 || i == n { 0.5 } else { 1.0 } / n as f64;
    (0..=n).fold([0.0, 0.0], |acc, i| {
        [acc[0] + w(i) * s.nodes[i].x, acc[1] + w(i) * s.nodes[i].y]
    })
}

/// The worst errors over 2 s of free flight of `paper-ex1-nu100` after
/// release, set bent (an arc of 1 rad), tumbling, drifting and vibrating,
/// at `chi`, step `h`, under `gravity`,
/// against the closed forms of a free body in a uniform field: the centre
/// of mass's distance from `c0 + v0 t + g t^2/2` (`v0 = P0 / M`) over the
/// beam's length, and the angular momentum about the centre of mass, `L -
/// c x P` (gravity exerts no torque about it), from its start value over
/// `|L_c0| + L |P0|`.
fn centre_of_mass_flight(chi: f64, h: f64, gravity: [f64; 2]) -> (f64, f64) {
    let p = common::config(
        "paper-ex1-nu100",
        &[
            "solver.newton_tolerance=1e-12",
            &format!("solver.time_step={h}"),
            &format!("solver.high_frequency_dissipation={chi}"),
            &format!("environment.gravity=[{:?}, {:?}]", gravity[0], gravity[1]),
        ],
    );
    let (m, rho_i) = (p.beam.mass_per_length, p.beam.rotary_inertia_per_length);
    assert!(p.tip.is_none());
    let mut sim = Simulation::new(p).unwrap();
    while sim.phase() != Phase::Released {
        sim.step().unwrap();
    }
    let length = sim.deployed_length();
    let mass = m * length;
    let n = sim.snapshot().nodes.len() - 1;
    let (spin, drift) = (2.0, [0.3, 0.5]);
    let (mut q, mut p) = (vec![0.0; 3 * (n + 1)], vec![0.0; 3 * (n + 1)]);
    for i in 0..=n {
        let s = i as f64 / n as f64;
        let share = if i == 0 || i == n { 0.5 } else { 1.0 } * length / n as f64;
        let r = [length * s.sin(), length * (1.0 - s.cos())];
        let wobble = 0.05 * (3.0 * s).sin();
        q[3 * i..3 * i + 3].copy_from_slice(&[r[0], r[1], s]);
        p[3 * i..3 * i + 3].copy_from_slice(&[
            m * share * (drift[0] - spin * r[1]),
            m * share * (drift[1] + spin * r[0] + wobble),
            rho_i * share * spin,
        ]);
    }
    sim.set_state(&q, &p).unwrap();
    let momentum = |s: &Snapshot| {
        s.momenta
            .iter()
            .fold([0.0, 0.0], |acc, q| [acc[0] + q.px, acc[1] + q.py])
    };
    let about_centre = |s: &Snapshot| {
        let (c, p) = (centre_of_mass(s), momentum(s));
        let origin: f64 = s
            .nodes
            .iter()
            .zip(&s.momenta)
            .map(|(r, q)| r.x * q.py - r.y * q.px + q.ptheta)
            .sum();
        origin - (c[0] * p[1] - c[1] * p[0])
    };
    let s0 = sim.snapshot();
    let (c0, p0, lc0) = (centre_of_mass(&s0), momentum(&s0), about_centre(&s0));
    let v0 = [p0[0] / mass, p0[1] / mass];
    let l_scale = lc0.abs() + length * (p0[0].abs() + p0[1].abs());
    let (mut worst_c, mut worst_l) = (0.0f64, 0.0f64);
    let steps = (2.0 / h).round() as usize;
    for k in 1..=steps {
        sim.step().unwrap();
        let s = sim.snapshot();
        let t = k as f64 * h;
        let c = centre_of_mass(&s);
        for i in 0..2 {
            let expected = c0[i] + v0[i] * t + 0.5 * gravity[i] * t * t;
            worst_c = worst_c.max((c[i] - expected).abs() / length);
        }
        worst_l = worst_l.max((about_centre(&s) - lc0).abs() / l_scale);
        assert!(s.energy_balance.numerical_dissipation >= 0.0);
        assert!(s.energy_balance.residual.abs() < 1e-9 * s0.energy.kinetic);
    }
    println!(
        "2 s of free flight at chi = {chi}, h = {h:e}, g = {gravity:?}: centre of mass off \
         its closed form by {worst_c:.2e} L, angular momentum about it by {worst_l:.2e}"
    );
    (worst_c, worst_l)
}

/// issue 21: with the velocity term projected off the rigid rotation only,
/// `sum_i w_i` was not zero, so the centre of mass did not move with `P /
/// M` and the angular momentum about it drifted at first order (4.8e-4 in
/// 2 s at chi = 0.5, h = 1e-4; on this test's beam 1.4e-4 L of the centre
/// of mass and 1.1e-4 of `L_c` at chi = 0.5 without gravity). Projected off the two translations too,
/// the centre of mass follows the closed form of a free body and the
/// angular momentum about it stays, at chi = 0.5 and 1, with and without
/// gravity, to the Newton tolerance (1e-12) per step times ten, over the
/// step count (the bound of [`angular_bound`]; the positions' round-off,
/// 1e-16 of `L` per step, is below it).
#[test]
fn centre_of_mass_drift_of_the_rotation_only_projection() {
    let h = 4e-4;
    let bound = angular_bound(h);
    for gravity in [[0.0, 0.0], [0.0, -9.80665], [3.0, -9.80665]] {
        for chi in [0.5, 1.0] {
            let (centre, angular) = centre_of_mass_flight(chi, h, gravity);
            assert!(
                centre < bound,
                "chi {chi}, g {gravity:?}: centre of mass {centre:e} against {bound:e}"
            );
            assert!(
                angular < bound,
                "chi {chi}, g {gravity:?}: angular momentum about it {angular:e} against {bound:e}"
            );
        }
    }
}

/// Issue 21's two runs. The undamped default boom under 600 s of random
/// speed commands (today: its energy on the 0.1 m stub climbs to tens of
/// joules and the strip ends stretched), then held on the stub from the
/// most energetic state that run left there (today: many Newton iterations
/// and cut steps), both with the dissipation off and on, on the fixed base
/// and on a free hub (module docs of `core::dynamics`, (P6)): the same
/// targets on both.
#[test]
fn random_commands_and_the_held_stub_with_and_without_dissipation() {
    let chi = 0.2;
    let seed = 0x1234_5678_9abc_def1;
    let today = random_commands(None, 600.0, seed);
    let on = random_commands(Some(chi), 600.0, seed);
    for (name, s) in [("conserving", &today), ("dissipative", &on)] {
        println!(
            "{name}: length {:.3}..{:.3} m, tip within {:.5} L; on the stub ({} steps): energy \
             at most {:.3e} J, {:.2} Newton iterations per step, {:.2} % cut; |energy residual| \
             at most {:.2e} J, at most {} iterations in a step",
            s.shortest,
            s.longest,
            s.reach,
            s.stub_steps,
            s.stub_energy,
            s.stub_iterations / s.stub_steps as f64,
            100.0 * s.stub_cuts / s.stub_steps as f64,
            s.worst_residual,
            s.max_iterations
        );
    }
    // The run really pumps the conserving scheme's stub (the phenomenon
    // the dissipation is for) and goes through the whole travel.
    assert!(today.stub_energy > 1.0, "{}", today.stub_energy);
    assert!(on.shortest < 0.11 && on.longest > 1.49);
    assert!(on.reach <= 1.0005, "{}", on.reach);
    assert!(on.worst_residual < 1e-8, "{:e}", on.worst_residual);

    // Held on the stub from the conserving run's most energetic state, on
    // the fixed base and on a free hub at rest (its root at the axis,
    // where the fixed base's is) of `tests/rotating_base.rs`'s 0.5 kg m^2.
    // (Of 1e-3 kg m^2, 100 times the stub's inertia about the axis, the
    // dissipative hold took 8.2 Newton iterations a step, summed over the
    // hub's secant evaluations, and cut 0.25 %; the conserving 31.7 and
    // 7.4 %.)
    let hold = |chi: Option<f64>, free: bool| {
        let mut sets = vec![
            "beam.damping_time=0".to_string(),
            "deployment.speed=0".to_string(),
        ];
        if let Some(chi) = chi {
            sets.push(format!("solver.high_frequency_dissipation={chi}"));
        }
        if free {
            sets.push("base.mode=\"free\"".to_string());
            sets.push("base.hub_inertia=0.5".to_string());
        }
        let sets: Vec<&str> = sets.iter().map(|s| s.as_str()).collect();
        let mut sim = Simulation::new(default_boom(&sets)).unwrap();
        sim.set_state(&today.stub_state.0, &today.stub_state.1)
            .unwrap();
        let (mut iterations, mut cuts, mut worst) = (0u64, 0u64, 0.0f64);
        let steps = 2000;
        for _ in 0..steps {
            let info = sim.step().unwrap();
            iterations += u64::from(info.newton_iterations);
            cuts += u64::from(info.cuts);
            worst = worst.max(sim.snapshot().energy_balance.residual.abs());
        }
        let s = sim.snapshot();
        (
            iterations as f64 / steps as f64,
            cuts as f64 / steps as f64,
            worst,
            s.energy.kinetic + s.energy.strain,
        )
    };
    for (name, chi, free) in [
        ("conserving", None, false),
        ("dissipative", Some(chi), false),
        ("conserving, free hub", None, true),
        ("dissipative, free hub", Some(chi), true),
    ] {
        let (iterations, cuts, worst, energy) = hold(chi, free);
        println!(
            "held on the stub for 2 s from {:.3e} J, {name}: {iterations:.2} Newton iterations \
             per step, {:.2} % cut, |energy residual| at most {worst:.2e} J, {energy:.3e} J left",
            today.stub_energy,
            100.0 * cuts
        );
        if chi.is_some() {
            assert!(iterations <= 6.0, "{iterations}");
            assert!(cuts <= 0.01, "{cuts}");
            assert!(worst < 1e-8, "{worst:e}");
        }
    }
}

/// On a moving grid with Kelvin-Voigt damping as well (the shipped boom,
/// deploying, reversed into a retraction to the stub and stopped there by
/// the end of travel), every step's balance closes with both dissipations
/// booked, each never negative.
#[test]
fn the_balance_closes_on_a_moving_damped_grid_with_the_dissipation_on() {
    let mut sim =
        Simulation::new(default_boom(&["solver.high_frequency_dissipation=0.5"])).unwrap();
    let (mut worst, mut numerical, mut damping) = (0.0f64, 0.0, 0.0);
    for step in 0..8000 {
        if step == 3000 {
            sim.set_commanded_speed(-0.2).unwrap();
        }
        sim.step().unwrap();
        let b = sim.snapshot().energy_balance;
        assert!(
            b.numerical_dissipation >= 0.0 && b.dissipation >= 0.0,
            "{b:?}"
        );
        worst = worst.max(b.residual.abs());
        numerical += b.numerical_dissipation;
        damping += b.dissipation;
    }
    assert_eq!(sim.deployed_length(), 0.1);
    println!(
        "|residual| at most {worst:.2e} J; dissipated: scheme {numerical:.3e} J, \
         Kelvin-Voigt {damping:.3e} J"
    );
    // The Newton tolerance of the run's energy scale (10.9 J, as in
    // `tests/commanded_soak.rs`): far below what either term books.
    assert!(worst < 1e-8, "{worst:e}");
    assert!(numerical > 1e4 * worst && damping > 1e4 * worst);
}

/// With the dissipation on, a step whose balance does not close is still
/// refused: with a tolerance below round-off every sub-step is, down to
/// the minimum, with the typed error, and the state stays where it was.
#[test]
fn a_broken_balance_is_refused_with_the_dissipation_on() {
    let p = common::config(
        "paper-ex2-v40",
        &[
            "solver.energy_tolerance=1e-300",
            "solver.min_time_step=1e-6",
            "solver.high_frequency_dissipation=0.5",
        ],
    );
    let mut sim = Simulation::new(p).unwrap();
    let before = sim.snapshot();
    match sim.step() {
        Err(e @ boomsim::core::SolverError::EnergyBalance { .. }) => {
            assert!(e.to_string().contains("solver.energy_tolerance"), "{e}");
        }
        other => panic!("expected an energy-balance error, got {other:?}"),
    }
    assert_eq!(sim.snapshot(), before);
}

/// The default boom's one element at its stub: `(rhoA, l, omega)` with the
/// axial mode of the clamped element, `omega = sqrt(3 EA / (rhoA l^2))`
/// (the lumped free node `m = rhoA l / 3` on the spring `k = EA / l`).
fn stub_axial_mode() -> (f64, f64, f64) {
    let base = default_boom(&[]);
    let (ea, rho_a, l) = (
        base.beam.axial_stiffness,
        base.beam.mass_per_length,
        base.deployment.min_length,
    );
    (rho_a, l, (3.0 * ea / (rho_a * l * l)).sqrt())
}
