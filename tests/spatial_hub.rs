//! The spatial rod on a turning hub (`base.mode = "prescribed"`,
//! `core::spatial::deploy`, "A turning hub") against oracles from outside
//! its code:
//!
//! * **planar in spatial on a turning hub**: a spin-up while deploying and
//!   a hold, all loads in the plane: `z`, `qx`, `qy` stay exact zeros, the
//!   deployed length and the hub's angle and rate are the planar
//!   `Simulation`'s bit for bit (the same drive and hub, called), and the
//!   shape converges to the planar core's (the independent, separately
//!   validated code, `tests/rotating_base.rs`) at second order in the step;
//! * **the hub's work**: on a spin-up with gravity out of the plane and a
//!   tip body, every step's energy balance closes at round-off with the
//!   hub's work booked, and the booked work is the integral of the hub
//!   torque on the rod times the hub rate, computed here from the recorded
//!   guide reaction (`M_z + r F_transverse` in the guide frame), to the
//!   second-order difference of the two quadratures;
//! * **coning**: a hub spinning at a constant rate with gravity along -z:
//!   the balance closes at round-off every step, and the flapwise (out of
//!   the plane) fundamental is raised by the centrifugal stiffening as
//!   Southwell's formula says, `omega^2 = omega_0^2 + K Omega^2`, with the
//!   Southwell coefficient `K` computed here as the Rayleigh quotient of
//!   the centrifugal tension with the clamped-free mode (1.193 for a
//!   uniform cantilever with zero hub radius: Wright, Smith, Thresher &
//!   Wang 1982, J. Appl. Mech. 49, 197-202, Table 1; the formula is exact
//!   to first order in `Omega^2`).
//!
//! * **a free hub** (`base.mode = "free"`): hub and rod keep their total
//!   angular momentum about z through a deployment, a stop, a hold and a
//!   retraction to the stub (to the second-order defect of the clamped
//!   root's momentum, bounds in the test), and the hub rate converges to
//!   the planar core's at second order;
//! * **hub rate commands** through `core::Simulation` in the spatial
//!   model: the planar model's rules (clamped beyond `base.max_rate` and
//!   counted, a non-finite one refused and counted), and the hub of the
//!   snapshot (angle, rate, commanded rate) the planar model's bit for
//!   bit under the same commands.
//!
//! Round-off bounds: Newton stops at the relative tolerance `1e-12` of each
//! row's terms, so a step's balance closes to about that fraction of the
//! energies it moves; asserted: `1e-10` of the step's scale, as in
//! `tests/spatial_deploy.rs`.

#[path = "common/spatial_rod.rs"]
mod spatial_rod;

use boomsim::core::dynamics::CommandOutcome;
use boomsim::core::spatial::{Model, SpatialBeamParams, SpatialDeployment, SpatialParams};
use boomsim::core::{
    AtFullLength, BaseCommandError, BaseMode, BaseParams, Params, Simulation, SpinUp, TipParams,
};
use spatial_rod::{spatial, Rod};

/// The shared compared rod (`tests/common/spatial_rod.rs`, rho I = 1e-8,
/// 20 m/s^2) on a hub of radius 0.3 m spinning up to 2 rad/s in 1 s,
/// deploying at 0.5 m/s from 0.5 m to full length.
fn spinning(elements: usize, h: f64) -> Params {
    let mut p = spatial_rod::params(&Rod {
        elements,
        time_step: h,
        rotary_inertia: 1e-8,
        max_acceleration: 20.0,
        at_full_length: AtFullLength::Hold,
    });
    p.deployment.speed = 0.5;
    p.base = BaseParams {
        mode: BaseMode::Prescribed,
        hub_radius: 0.3,
        spin_up: Some(SpinUp {
            rate: 2.0,
            time: 1.0,
        }),
        ..BaseParams::default()
    };
    p
}

const SPIN_END: f64 = 1.5;

/// Largest node distance between the planar and the spatial runs of the
/// spinning deployment at step `h`, over the run.
fn planar_against_spatial_on_the_hub(h: f64) -> f64 {
    let n = 12;
    let p = spinning(n, h);
    let mut planar = Simulation::new(p.clone()).unwrap();
    let mut rod = SpatialDeployment::new(spatial(&p, 0.0)).unwrap();
    let steps = (SPIN_END / h).round() as usize;
    let mut worst = 0.0f64;
    for k in 0..steps {
        planar.step().unwrap();
        rod.step().unwrap();
        assert_eq!(rod.deployed_length(), planar.deployed_length(), "step {k}");
        assert_eq!(
            (rod.hub_angle(), rod.hub_rate()),
            (planar.hub_angle(), planar.hub_rate()),
            "step {k}: the hubs differ"
        );
        let q = planar.configuration().unwrap();
        for i in 0..=n {
            let s = rod.node(i);
            assert_eq!(s.position[2], 0.0, "step {k}: node {i} left the plane");
            assert_eq!(
                (s.rotation[1], s.rotation[2]),
                (0.0, 0.0),
                "step {k}: node {i} turned out of the plane"
            );
            let d = ((s.position[0] - q[3 * i]).powi(2) + (s.position[1] - q[3 * i + 1]).powi(2))
                .sqrt();
            worst = worst.max(d);
        }
    }
    assert_eq!(rod.deployed_length(), 1.0, "deployed to full length");
    assert!((rod.hub_rate() - 2.0).abs() < 1e-12, "spun up");
    worst
}

/// Both schemes turn the root with the same hub and share the drive and
/// the translational kinetic terms; they differ in their (second-order)
/// discrete gradients and rotation updates and in the lumped rotary
/// inertia (negligible at rho I = 1e-8), so the difference falls at second
/// order: by 16 from 4 ms to 1 ms; more than 6 asserted (first order would
/// give 4), and well below the hub's swing of the tip (1.3 m * 3 rad).
#[test]
fn in_plane_on_a_turning_hub_the_rod_stays_in_the_plane_and_converges_to_the_planar_core() {
    let runs: Vec<f64> = [4e-3, 2e-3, 1e-3]
        .iter()
        .map(|&h| planar_against_spatial_on_the_hub(h))
        .collect();
    println!(
        "planar vs spatial on the spinning hub, largest node distance at h = 4, 2, 1 ms: {runs:?}"
    );
    assert!(
        runs[0] > 6.0 * runs[2] && runs[0] < 1e-3,
        "{:e} at 4 ms, {:e} at 1 ms",
        runs[0],
        runs[2]
    );
}

/// The largest step residual over its scale (the largest of the state's
/// energy magnitude and the balance's terms).
fn residual_over_scale(rod: &SpatialDeployment, b: &boomsim::core::EnergyBalance) -> f64 {
    b.residual.abs() / spatial_rod::balance_scale(b, &rod.energies())
}

/// The spin-up with gravity out of the plane and a tip body at step `h`
/// on `n` elements, deploying at `speed` from 0.5 m for 0.9 s: the largest
/// residual over its scale, the booked hub work, and the integral of the
/// hub torque times the hub rate from the recorded reactions (the torque
/// of a step `M_z + r F_y` in the guide frame, times the mean of the
/// step's end rates, times `h`).
fn spin_up_work(h: f64, n: usize, speed: f64) -> (f64, f64, f64) {
    let mut p = spinning(n, h);
    p.deployment.speed = speed;
    p.tip = Some(TipParams {
        mass: 0.1,
        inertia: [1e-4, 2e-4, 1e-4],
    });
    let mut rod = SpatialDeployment::new(spatial(&p, -0.5)).unwrap();
    let steps = (0.9 / h).round() as usize;
    let (mut worst, mut booked, mut torque_work) = (0.0f64, 0.0, 0.0);
    let radius = p.base.hub_radius;
    for _ in 0..steps {
        let rate1 = rod.hub_rate();
        let info = rod.step().unwrap();
        let rate2 = rod.hub_rate();
        worst = worst.max(residual_over_scale(&rod, &info.balance));
        booked += info.balance.hub_work;
        let torque = info.reaction.moment[2] + radius * info.reaction.force[1];
        torque_work += torque * 0.5 * (rate1 + rate2) * h;
    }
    (worst, booked, torque_work)
}

/// The hub's work is booked so that the balance closes at round-off (1e-10
/// of the scale asserted), and it is the work of the hub torque measured
/// from the reaction:
///
/// * with the length held, to the difference of two quadratures of the
///   same power (the reaction is a step's mean, the rate its ends' mean):
///   O(h^2), falling by more than 3 from 2 to 1 ms, and below 1e-5 of the
///   work at 1 ms;
/// * deploying (0.5 m/s), the booked work takes the clamp's impulse with
///   both states' root momenta on the midpoint grid (the planar core's
///   definition), the reaction each on its own grid; the root's share of
///   the consistent mass (`rhoA l / 3`) changes with the element length
///   `l`, and the two differ by about `rhoA V u_0^2 / (3 n)` per second, a
///   difference of the semi-discrete model that falls with the element
///   length, not the step (measured: 1.28e-3 J of 2.35 J at 12 elements
///   at h = 2 and 1 ms alike; the planar core's books differ from its
///   reaction by the same amount): asserted to fall by more than 1.8 from
///   12 to 24 elements (first order would give 2).
#[test]
fn a_spin_up_books_the_work_of_the_hub_torque_and_the_balance_closes() {
    let held: Vec<_> = [2e-3, 1e-3]
        .iter()
        .map(|&h| spin_up_work(h, 12, 0.0))
        .collect();
    let deploying: Vec<_> = [12, 24]
        .iter()
        .map(|&n| spin_up_work(1e-3, n, 0.5))
        .collect();
    for (what, (worst, booked, torque)) in [
        "held, 2 ms",
        "held, 1 ms",
        "deploying, 12 elements",
        "deploying, 24 elements",
    ]
    .iter()
    .zip(held.iter().chain(&deploying))
    {
        println!(
            "{what}: largest residual {worst:.2e} of the scale, hub work booked {booked:.9} J, \
             torque times rate {torque:.9} J"
        );
        assert!(*worst < 1e-10, "{what}: residual {worst:e}");
        assert!(*booked > 0.5, "the hub works: {booked}");
    }
    let off = |r: &(f64, f64, f64)| (r.1 - r.2).abs();
    assert!(
        off(&held[0]) > 3.0 * off(&held[1]) && off(&held[1]) < 1e-5 * held[1].1,
        "held: booked vs torque work {:e}, {:e}",
        off(&held[0]),
        off(&held[1])
    );
    assert!(
        off(&deploying[0]) > 1.8 * off(&deploying[1]),
        "deploying: booked vs torque work {:e}, {:e}",
        off(&deploying[0]),
        off(&deploying[1])
    );
}

/// The spin-up of [`spin_up_work`] (gravity out of the plane, a tip body)
/// deploying at 0.5 m/s on 12 elements at 1 ms with the high-frequency
/// dissipation `chi`: the largest residual over its scale, the smallest
/// numerical dissipation of a step, their sum and the hub's work.
fn dissipative_spin_up(chi: f64) -> (f64, f64, f64, f64) {
    let mut p = spinning(12, 1e-3);
    p.deployment.speed = 0.5;
    p.solver.high_frequency_dissipation = chi;
    p.tip = Some(TipParams {
        mass: 0.1,
        inertia: [1e-4, 2e-4, 1e-4],
    });
    let mut rod = SpatialDeployment::new(spatial(&p, -0.5)).unwrap();
    let (mut worst, mut least, mut dissipated, mut work) = (0.0f64, f64::INFINITY, 0.0, 0.0);
    for _ in 0..900 {
        let b = rod.step().unwrap().balance;
        worst = worst.max(residual_over_scale(&rod, &b));
        least = least.min(b.numerical_dissipation);
        dissipated += b.numerical_dissipation;
        work += b.hub_work;
    }
    (worst, least, dissipated, work)
}

/// issue 21: the high-frequency dissipation on a prescribed turning hub.
/// The audit's kinematic term counted the inertia the root moving with the
/// hub drives (`chi/2 S du_0^2`, module docs of `core::spatial::deploy`,
/// (X7)) as dissipation, which left the balance open every step. Every
/// step's balance (the conservation law with the hub's work and the
/// scheme's dissipation) closes at round-off (1e-10 of the scale, as the
/// conserving scheme's above) at `chi` = 0.5 and 1, the dissipation is
/// `>= 0` every step, and the hub works.
#[test]
fn a_dissipative_spin_up_closes_its_balance_with_the_hub_work() {
    for chi in [0.5, 1.0] {
        let (worst, least, dissipated, work) = dissipative_spin_up(chi);
        println!(
            "chi {chi}: largest residual {worst:.2e} of the scale, least dissipation {least:.2e} J, \
             dissipated {dissipated:.3e} J, hub work {work:.6} J"
        );
        assert!(worst < 1e-10, "chi {chi}: residual {worst:e}");
        assert!(least >= 0.0, "chi {chi}: dissipation {least:e}");
        assert!(dissipated > 0.0 && work > 0.5, "chi {chi}");
    }
}

/// The clamped-free Euler-Bernoulli fundamental `beta_1 L`.
const BETA_L: f64 = 1.875_104_068_711_961;

/// The Southwell coefficient of the flapwise fundamental of a uniform
/// cantilever on a hub of zero radius, by Simpson's rule: the Rayleigh
/// quotient `int T phi'^2 / (Omega^2 int rhoA phi^2)` of the centrifugal
/// tension `T(x) = rhoA Omega^2 (L^2 - x^2) / 2` with the non-rotating
/// mode `phi = cosh bx - cos bx - s (sinh bx - sin bx)` (for `L = 1`).
fn southwell_coefficient() -> f64 {
    let b = BETA_L;
    let s = (b.cosh() + b.cos()) / (b.sinh() + b.sin());
    let phi = |x: f64| (b * x).cosh() - (b * x).cos() - s * ((b * x).sinh() - (b * x).sin());
    let dphi = |x: f64| b * ((b * x).sinh() + (b * x).sin() - s * ((b * x).cosh() - (b * x).cos()));
    let m = 2000;
    let (mut top, mut bottom) = (0.0, 0.0);
    for i in 0..=m {
        let x = i as f64 / m as f64;
        let w = if i == 0 || i == m {
            1.0
        } else if i % 2 == 1 {
            4.0
        } else {
            2.0
        };
        top += w * 0.5 * (1.0 - x * x) * dphi(x).powi(2);
        bottom += w * phi(x).powi(2);
    }
    top / bottom
}

/// The rod of 1 m held at full length, clamped to a hub of zero radius
/// turning at the constant `rate` from the start (rigidly with it), with
/// gravity `gz` along z: it oscillates flapwise about its coned
/// equilibrium. Returns the angular frequency of the tip's z (from its
/// upward crossings of the middle of its range) and the largest step
/// residual over its scale.
fn coning(rate: f64, gz: f64) -> (f64, f64) {
    let h = 2e-3;
    let mut p = spatial_rod::params(&Rod {
        elements: 16,
        time_step: h,
        rotary_inertia: 1e-8,
        max_acceleration: 20.0,
        at_full_length: AtFullLength::Hold,
    });
    p.deployment.initial_length = 1.0;
    p.environment.gravity = [0.0, 0.0];
    p.base = BaseParams {
        mode: BaseMode::Prescribed,
        initial_rate: rate,
        ..BaseParams::default()
    };
    let mut rod = SpatialDeployment::new(spatial(&p, gz)).unwrap();
    let n = p.solver.elements;
    let steps = (12.0 / h) as usize;
    let mut z = Vec::with_capacity(steps);
    let mut worst = 0.0f64;
    for _ in 0..steps {
        let info = rod.step().unwrap();
        worst = worst.max(residual_over_scale(&rod, &info.balance));
        z.push(rod.node(n).position[2]);
    }
    assert!(
        (rod.hub_rate() - rate).abs() == 0.0,
        "the hub keeps its rate"
    );
    let (lo, hi) = z
        .iter()
        .fold((f64::MAX, f64::MIN), |(a, b), &x| (a.min(x), b.max(x)));
    let middle = 0.5 * (lo + hi);
    let mut crossings = vec![];
    for k in 1..z.len() {
        let (a, b) = (z[k - 1] - middle, z[k] - middle);
        if a < 0.0 && b >= 0.0 {
            crossings.push(h * (k as f64 + a / (a - b)));
        }
    }
    assert!(crossings.len() >= 3, "{crossings:?}");
    let period = (crossings[crossings.len() - 1] - crossings[0]) / (crossings.len() - 1) as f64;
    (std::f64::consts::TAU / period, worst)
}

/// Coning: the spinning rod under gravity along -z. Every step's balance
/// closes at round-off with the hub turning (1e-10 of the scale). The
/// non-rotating flapwise fundamental is the Euler-Bernoulli closed form
/// `(beta_1 L)^2 sqrt(EI_y / rhoA) / L^2` (EI_y = 0.5: 2.486 rad/s) to the
/// discretization (16 elements, 2 ms: within 0.5 %), and the spinning
/// one obeys Southwell's `omega^2 = omega_0^2 + K Omega^2`: `K` measured
/// (the shift of `omega^2` over `Omega^2`, both frequencies measured with
/// the same rod and step, so that their common discretization error
/// cancels to first order) within 2 % of the Rayleigh quotient computed
/// here (1.193, the value of Wright et al. 1982 for a zero hub radius).
/// At `Omega = 1.5 rad/s` (`Omega sqrt(rhoA L^4 / EI_y) = 2.1`)
/// Southwell's formula itself is within 0.1 % of the exact frequency
/// (Wright et al.: 4.1373 against Southwell's 4.1395 at 2), and the
/// deflection (2.5 cm) keeps the motion linear.
#[test]
fn a_coning_rod_closes_its_balance_and_is_stiffened_as_southwell_says() {
    let k = southwell_coefficient();
    let rate = 1.5;
    let (omega0, worst0) = coning(0.0, -0.1);
    let (omega, worst) = coning(rate, -0.1);
    let closed = BETA_L * BETA_L * 0.5f64.sqrt();
    let measured_k = (omega * omega - omega0 * omega0) / (rate * rate);
    println!(
        "flapwise fundamental: {omega0:.5} rad/s at rest (closed form {closed:.5}), {omega:.5} \
         rad/s at {rate} rad/s; Southwell coefficient measured {measured_k:.4}, Rayleigh \
         quotient {k:.4}; largest residuals {worst0:.2e}, {worst:.2e} of the scale"
    );
    assert!((k - 1.193).abs() < 1e-3, "the Rayleigh quotient: {k}");
    assert!(worst0 < 1e-10 && worst < 1e-10, "{worst0:e}, {worst:e}");
    assert!((omega0 / closed - 1.0).abs() < 5e-3, "{omega0} vs {closed}");
    assert!((measured_k / k - 1.0).abs() < 0.02, "{measured_k} vs {k}");
}

/// The spatial model of `p` with the section of `tests/common/spatial_rod.rs`.
fn spatial_model(p: &Params) -> Model {
    let b = &p.beam;
    Model::Spatial(SpatialParams {
        beam: SpatialBeamParams {
            lateral_bending_stiffness: 0.5 * b.bending_stiffness,
            lateral_shear_stiffness: b.shear_stiffness,
            torsional_stiffness: 0.3 * b.bending_stiffness,
            lateral_rotary_inertia_per_length: b.rotary_inertia_per_length,
            polar_inertia_per_length: 2.0 * b.rotary_inertia_per_length,
        },
        gravity: [p.environment.gravity[0], p.environment.gravity[1], 0.0],
    })
}

/// Hub rate commands to the spatial `Simulation` follow the planar rules,
/// and its hub is the planar one's bit for bit under the same commands
/// (the hub is the planar core's, called).
#[test]
fn hub_rate_commands_drive_the_spatial_hub_as_the_planar_one() {
    let mut p = spinning(8, 2e-3);
    p.base.spin_up = None;
    p.base.max_rate = 3.0;
    p.base.max_angular_acceleration = 5.0;
    let mut planar = Simulation::new(p.clone()).unwrap();
    let mut sim = Simulation::of_model(p.clone(), &spatial_model(&p)).unwrap();
    assert!(sim.is_spatial());
    let commands = [(0, 2.0), (100, 4.0), (200, f64::NAN), (300, -1.0)];
    for k in 0..400 {
        for &(_, rate) in commands.iter().filter(|(at, _)| *at == k) {
            let (a, b) = (
                planar.set_commanded_hub_rate(rate),
                sim.set_commanded_hub_rate(rate),
            );
            match (a, b) {
                (Ok(a), Ok(b)) => assert_eq!(a, b, "step {k}"),
                (Err(a), Err(b)) => assert_eq!(a.to_string(), b.to_string(), "step {k}"),
                other => panic!("step {k}: {other:?}"),
            }
        }
        planar.step().unwrap();
        sim.step().unwrap();
        let (a, b) = (planar.snapshot().hub, sim.snapshot().hub);
        assert_eq!(a, b, "step {k}");
    }
    assert_eq!(sim.clamped_commands(), 1);
    assert_eq!(sim.rejected_commands(), 1);
    assert!(matches!(
        sim.set_commanded_hub_rate(4.0),
        Ok(CommandOutcome::Clamped { applied, .. }) if applied == 3.0
    ));
    assert!(matches!(
        sim.set_commanded_hub_rate(f64::INFINITY),
        Err(BaseCommandError::NotFinite { previous, .. }) if previous == 3.0
    ));
    // From 3 rad/s toward -1 at 5 rad/s^2 for 0.2 s.
    let s = sim.snapshot();
    assert!(s.hub.turning && s.hub.radius == 0.3, "{:?}", s.hub);
    assert!((s.hub.rate - 2.0).abs() < 1e-9, "{:?}", s.hub);
}

/// The shared rod without gravity on a free hub of inertia 0.5 kg m^2 and
/// radius 0.3 m turning at 1 rad/s at the start, deployed at 0.5 m/s from
/// 0.5 m to full length, held, and retracted to the 0.2 m stub.
fn free_hub(h: f64) -> Params {
    let mut p = spatial_rod::params(&Rod {
        elements: 12,
        time_step: h,
        rotary_inertia: 1e-8,
        max_acceleration: 20.0,
        at_full_length: AtFullLength::Hold,
    });
    p.environment.gravity = [0.0, 0.0];
    p.deployment.speed = 0.5;
    p.base = BaseParams {
        mode: BaseMode::Free,
        hub_radius: 0.3,
        initial_rate: 1.0,
        hub_inertia: 0.5,
        ..BaseParams::default()
    };
    p
}

/// The commanded speed of the free hub's run at time `t`.
fn deploy_hold_retract(t: f64) -> f64 {
    if t < 1.2 {
        0.5
    } else if t < 1.5 {
        0.0
    } else {
        -0.5
    }
}

/// The free hub's run at step `h`: the largest change of the total
/// angular momentum about z (hub plus rod) in a step with the length held
/// and with the grid moving, and over the run, relative to its start, and the largest distance of the spatial hub
/// rate from the planar one through the deployment, the stop and the hold
/// (before the retraction).
fn free_hub_run(h: f64) -> ([f64; 2], f64, f64) {
    let p = free_hub(h);
    let inertia = p.base.hub_inertia;
    let mut planar = Simulation::new(p.clone()).unwrap();
    let mut rod = SpatialDeployment::new(spatial(&p, 0.0)).unwrap();
    let total = |rod: &SpatialDeployment| inertia * rod.hub_rate() + rod.angular_momentum()[2];
    let h0 = total(&rod);
    let steps = (3.2 / h).round() as usize;
    let (mut held, mut moving, mut drift, mut apart) = (0.0f64, 0.0f64, 0.0f64, 0.0f64);
    for k in 0..steps {
        let t = k as f64 * h;
        let v = deploy_hold_retract(t);
        planar.set_commanded_speed(v).unwrap();
        rod.set_commanded_speed(v).unwrap();
        planar.step().unwrap();
        let (before, speed_before) = (total(&rod), rod.applied_speed());
        let info = rod.step().unwrap();
        assert!(residual_over_scale(&rod, &info.balance) < 1e-10, "step {k}");
        let change = (total(&rod) - before).abs() / h0;
        if rod.applied_speed() == 0.0 && speed_before == 0.0 {
            held = held.max(change);
        } else {
            moving = moving.max(change);
        }
        drift = drift.max((total(&rod) - h0).abs() / h0);
        if t < 1.5 {
            apart = apart.max((rod.hub_rate() - planar.hub_rate()).abs());
        }
    }
    assert_eq!(rod.deployed_length(), 0.2, "retracted to the stub");
    assert!(rod.hub_rate() > 1.1, "the retraction spins the hub up");
    ([held, moving], drift, apart)
}

/// A free hub and the rod exchange angular momentum through the clamp's
/// torque: the hub's balance `J (Omega_2 - Omega_1) = -tau` is solved to
/// `solver.newton_tolerance` (1e-12) of the angular momenta, and the free
/// nodes' angular momentum changes by the moment of their forces about
/// the midpoint positions, which the discrete gradient balances exactly.
/// Not exact is the root: its momentum is the kinematic one of each state,
/// not the midpoint relation's `M1 dq / h`, so the root's `dr_0 x (p_bar -
/// a_0)` is a second-order defect of each step (the planar core's torque
/// has the same lever arm and the same defect), and the total is
/// conserved to second order, not to round-off. Measured (2 ms, 1 ms):
/// the largest change in a step 1.0e-10, 2.2e-11 with the length held
/// and 1.6e-9, 4.6e-10 with the grid moving (asserted to fall by more
/// than 3 from 2 to 1 ms with the length held), 1.4e-9 and 6.8e-10 over
/// the run of deployment, stop, hold and retraction to the stub
/// (asserted below 1e-8; the planar core drifts by 6e-6 at 2 ms on the
/// same run). Through the deployment, the stop and the hold the hub rate
/// agrees with the planar core's (the independent oracle,
/// `tests/rotating_base.rs`) to their discretization difference, falling
/// at second order (by more than 3 from 2 to 1 ms, below 1e-5 rad/s at 1
/// ms); the retraction onto the stub is not resolved at these steps in
/// either model alone (the hub rates at the end differ by 3 % between 2
/// and 1 ms in each, as the energies of `tests/spatial_deploy.rs`'
/// retraction), so it is not compared.
#[test]
fn a_free_hub_and_the_rod_keep_their_angular_momentum() {
    let runs: Vec<_> = [2e-3, 1e-3].iter().map(|&h| free_hub_run(h)).collect();
    for (h, ([held, moving], drift, apart)) in [2e-3, 1e-3].iter().zip(&runs) {
        println!(
            "h = {h}: angular momentum change in a step {held:.2e} held, {moving:.2e} moving, \
             over the run {drift:.2e} of the total; hub rate off the planar one by {apart:.2e} \
             rad/s"
        );
        assert!(*drift < 1e-8, "h = {h}: {drift:e} over the run");
    }
    let (coarse, fine) = (runs[0].0[0], runs[1].0[0]);
    assert!(coarse > 3.0 * fine, "held: {coarse:e}, {fine:e} in a step");
    assert!(
        runs[0].2 > 3.0 * runs[1].2 && runs[1].2 < 1e-5,
        "hub rates against the planar core: {:e}, {:e}",
        runs[0].2,
        runs[1].2
    );
}
