//! A rigid tip body (`[tip] mass`, `inertia = [0, 0, Jz]`) carried by the
//! tip node of the planar model, against oracles from outside the solver.
//!
//! * **Frequency.** The first bending frequency of a clamped beam of fixed
//!   length with a tip mass `M` and a tip rotary inertia `J` against the
//!   Euler-Bernoulli frequency equation, written here as the determinant of
//!   the two tip conditions `EI w'' = J omega^2 w'`, `EI w''' = -M omega^2
//!   w` on `w = A (cosh - cos) + B (sinh - sin)` (the clamped root) and
//!   solved by bisection. The determinant itself is checked against the
//!   classic `beta L = 1.8751` (no body) and the tabulated `1.2479` of a
//!   tip mass equal to the beam's (Blevins, *Formulas for natural frequency
//!   and mode shape*, table 8-8). The beam is the slender unit beam of
//!   `tests/cantilever_vibration.rs` (EA = GA = 1e6 EI / L^2, rhoI = 1e-6
//!   m L^2: Timoshenko corrections below 1e-5); the mode is excited alone
//!   by an initial velocity in its shape and its period measured from the
//!   zero crossings of its modal coordinate (the mass-weighted projection,
//!   the body included). The error must fall at second order in the
//!   element length, as it does without a body, and be small against the
//!   shift the rotary inertia alone makes.
//! * **Momentum at release.** Newton's second law for beam and body
//!   together: the total momentum `P = sum p_i` (the body's momentum is
//!   in the tip node's entries) changes over every step by
//!   `h ((M_h + m) g + R)` while clamped, `R` the reported guide reaction,
//!   and by `h (M + m) g` in free flight, so the momentum after the
//!   release is the momentum before it plus the impulses. Without gravity a
//!   straight beam deploying at constant speed is an exact solution: beam
//!   and body fly off with `P = (rhoA L + m) V e1` and keep it.
//! * **Energy balance.** Every step's balance residual stays at round-off
//!   with the body through a deployment, an abrupt stop at full length, a
//!   hold, a retraction to the stub and a hold there; in the holds the
//!   energy (the body's kinetic and gravitational energy included) is
//!   conserved.
//! * **Angular momentum.** A beam deployed from a turning hub and
//!   released tumbles without gravity: the angular momentum about the axis,
//!   the body's included, is kept to the scheme's second order in the
//!   step, as without the body.
//! * **Statics.** The static shape under a small load against the
//!   Euler-Bernoulli superposition of the beam's weight and the body's,
//!   `q L^4 / (8 EI) + m g L^3 / (3 EI)`.
//! * **Rigid limit.** A very stiff beam deployed from a free hub: the
//!   body must act as a point mass at the tip plus its own `Jz`, so the hub
//!   rate follows angular momentum conservation with the rigid inertia
//!   `J_hub + rhoA ((r + L)^3 - r^3)/3 + rhoI L + m (r + L)^2 + Jz`.

mod common;

use boomsim::core::{
    AtFullLength, BaseMode, BaseParams, Params, Phase, Simulation, Snapshot, TipParams,
    TransportModel,
};

// ------------------------------------------------------------ frequency

/// The determinant of the tip conditions of a clamped-free beam with a tip
/// mass ratio `mu = M / (rhoA L)` and rotary inertia ratio
/// `j = J / (rhoA L^3)` at `lambda = beta L`, and the ratio `B / A` of the
/// mode `(cosh - cos) + (B/A) (sinh - sin)` (from the first condition).
fn tip_conditions(lambda: f64, mu: f64, j: f64) -> (f64, f64) {
    let (ch, sh, c, s) = (lambda.cosh(), lambda.sinh(), lambda.cos(), lambda.sin());
    let l3 = lambda.powi(3);
    // EI w'' - J omega^2 w' = 0 and EI w''' + M omega^2 w = 0 at the tip,
    // divided by EI beta^2 and EI beta^3 (omega^2 = beta^4 EI / rhoA).
    let a11 = (ch + c) - j * l3 * (sh + s);
    let a12 = (sh + s) - j * l3 * (ch - c);
    let a21 = (sh - s) + mu * lambda * (ch - c);
    let a22 = (ch + c) + mu * lambda * (sh - s);
    (a11 * a22 - a12 * a21, -a11 / a12)
}

/// The first root `beta L` of the frequency equation, by a scan for the
/// first sign change and bisection.
fn first_root(mu: f64, j: f64) -> f64 {
    let det = |lambda: f64| tip_conditions(lambda, mu, j).0;
    let mut lo = 0.01;
    while det(lo) * det(lo + 0.01) > 0.0 {
        lo += 0.01;
        assert!(lo < 5.0, "no root below 5");
    }
    let mut hi = lo + 0.01;
    for _ in 0..100 {
        let mid = 0.5 * (lo + hi);
        if det(lo) * det(mid) <= 0.0 {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    0.5 * (lo + hi)
}

/// The mode shape and its slope at `x` (unit length).
fn mode(lambda: f64, ratio: f64, x: f64) -> (f64, f64) {
    let b = lambda * x;
    (
        b.cosh() - b.cos() + ratio * (b.sinh() - b.sin()),
        lambda * (b.sinh() + b.sin() + ratio * (b.cosh() - b.cos())),
    )
}

/// The unit slender beam (EI = rhoA = L = 1) held at its length with a tip
/// body of mass `mass` and rotary inertia `jz`.
fn held_beam_with_tip(elements: usize, h: f64, mass: f64, jz: f64) -> Params {
    let mut params = common::held_unit_beam(
        common::unit_slender_beam(),
        common::tight_solver(elements, h, TransportModel::RelativeToGrid),
    );
    params.tip = Some(TipParams {
        mass,
        inertia: [0.0, 0.0, jz],
    });
    params
}

/// The period of the first mode of the beam with the body, excited alone.
fn measured_period(elements: usize, h: f64, mu: f64, j: f64, lambda: f64) -> f64 {
    let mut sim = Simulation::new(held_beam_with_tip(elements, h, mu, j)).unwrap();
    let ratio = tip_conditions(lambda, mu, j).1;
    let q = sim.configuration().unwrap().to_vec();
    let l = 1.0 / elements as f64;
    let weight = |i: usize| if i == 0 || i == elements { 0.5 * l } else { l };
    let amplitude = 1e-4;
    let mut p = vec![0.0; q.len()];
    for i in 1..=elements {
        p[3 * i + 1] = weight(i) * amplitude * mode(lambda, ratio, q[3 * i]).0;
    }
    let (tip_w, tip_slope) = mode(lambda, ratio, 1.0);
    p[3 * elements + 1] += mu * amplitude * tip_w;
    p[3 * elements + 2] += j * amplitude * tip_slope;
    sim.set_state(&q, &p).unwrap();
    // The modal coordinate: the projection in the kinetic metric, beam and
    // body.
    let modal = |sim: &Simulation| -> f64 {
        let q = sim.configuration().unwrap();
        let beam: f64 = (0..=elements)
            .map(|i| weight(i) * mode(lambda, ratio, i as f64 * l).0 * q[3 * i + 1])
            .sum();
        beam + mu * tip_w * q[3 * elements + 1] + j * tip_slope * q[3 * elements + 2]
    };
    let omega = lambda * lambda;
    let steps = (4.0 * 2.0 * std::f64::consts::PI / omega / h) as usize;
    let mut crossings = Vec::new();
    let mut prev = modal(&sim);
    for k in 1..=steps {
        let info = sim.step().unwrap();
        assert_eq!(info.cuts, 0, "step {k} was cut");
        let cur = modal(&sim);
        if k > 1 && (prev < 0.0) != (cur < 0.0) {
            crossings.push((k as f64 - 1.0 + prev / (prev - cur)) * h);
        }
        prev = cur;
    }
    assert!(crossings.len() >= 4, "too few crossings");
    2.0 * (crossings[crossings.len() - 1] - crossings[0]) / (crossings.len() - 1) as f64
}

#[test]
fn frequency_equation_oracle_gives_the_tabulated_roots() {
    let bare = first_root(0.0, 0.0);
    let equal_mass = first_root(1.0, 0.0);
    println!("beta L: no body {bare:.6}, tip mass = beam mass {equal_mass:.6}");
    assert!((bare - 1.875_104_068_711_961).abs() < 1e-9, "{bare}");
    assert!((equal_mass - 1.2479).abs() < 1e-4, "{equal_mass}");
}

/// Measured (mu = 0.5, j = 0.05): the period's error 1.2e-4 at 24
/// elements and 2.9e-5 at 48, falling at second order, against a shift
/// of several percent that the rotary inertia alone makes. Bound: 1e-4 at
/// 48 elements and the order within 0.3 of 2.
#[test]
fn first_frequency_with_tip_mass_and_rotary_inertia_matches_the_frequency_equation() {
    let (mu, j) = (0.5, 0.05);
    let lambda = first_root(mu, j);
    let point_mass = first_root(mu, 0.0);
    let exact = 2.0 * std::f64::consts::PI / (lambda * lambda);
    let shift = 1.0 - (point_mass / lambda).powi(2).recip();
    println!(
        "mu = {mu}, j = {j}: beta L = {lambda:.6} (point mass only: {point_mass:.6}, \
         a shift of {:.2} % in frequency)",
        100.0 * shift.abs()
    );
    let mut errors = Vec::new();
    for elements in [12, 24, 48] {
        let period = measured_period(elements, 1e-3, mu, j, lambda);
        let error = (period - exact).abs() / exact;
        println!(
            "{elements} elements: period {period:.6} s, closed form {exact:.6} s, \
             error {error:.2e}"
        );
        errors.push(error);
    }
    assert!(errors[2] < 1e-4, "{errors:?}");
    assert!(errors[2] < 1e-2 * shift.abs(), "{errors:?} against {shift}");
    for pair in errors.windows(2) {
        let order = (pair[0] / pair[1]).log2();
        assert!((order - 2.0).abs() < 0.3, "order {order}: {errors:?}");
    }
}

// ------------------------------------------------------------ momentum

fn total_momentum(s: &Snapshot) -> [f64; 2] {
    s.momenta
        .iter()
        .fold([0.0, 0.0], |acc, m| [acc[0] + m.px, acc[1] + m.py])
}

/// The unit slender beam deployed from 0.3 m at `speed` to 1 m and released
/// there, with a tip body of 0.4 kg and 0.01 kg m^2 (EI lowered to 2 so
/// that gravity bends it visibly).
fn deploying_beam_with_tip(gravity: [f64; 2], speed: f64) -> Params {
    let mut solver = common::tight_solver(16, 1e-3, TransportModel::RelativeToGrid);
    solver.newton_tolerance = 1e-12;
    let mut params = common::held_unit_beam(
        boomsim::core::BeamParams {
            bending_stiffness: 2.0,
            ..common::unit_slender_beam()
        },
        solver,
    );
    params.deployment.initial_length = 0.3;
    params.deployment.min_length = 0.2;
    params.deployment.max_length = 1.0;
    params.deployment.speed = speed;
    params.deployment.at_full_length = AtFullLength::Release;
    params.environment.gravity = gravity;
    params.tip = Some(TipParams {
        mass: 0.4,
        inertia: [0.0, 0.0, 0.01],
    });
    params
}

/// Without gravity the straight deployment is exact: beam and body leave
/// with `(rhoA L + m) V e1` and keep it in free flight; the body flies at
/// `V`.
#[test]
fn a_straight_release_flies_off_with_the_momentum_of_beam_and_body() {
    let speed = 0.5;
    let params = deploying_beam_with_tip([0.0, 0.0], speed);
    let expected = (params.beam.mass_per_length * 1.0 + 0.4) * speed;
    let mut sim = Simulation::new(params).unwrap();
    let mut released_at = None;
    for k in 0..2400 {
        let info = sim.step().unwrap();
        if info.released {
            released_at = Some(k);
        }
    }
    assert!(released_at.is_some(), "never released");
    let s = sim.snapshot();
    let p = total_momentum(&s);
    println!(
        "after 1 s of flight: P = ({:.15}, {:.3e}), expected ({expected:.15}, 0); tip at \
         {:.15} m/s",
        p[0], p[1], s.tip.vx
    );
    // Measured: 3.9e-12 of P (1400 steps of deployment and 1000 of flight
    // at a Newton tolerance of 1e-12), 7e-11 of V at the tip; the bounds
    // are those of tests/straight_deployment.rs.
    assert!((p[0] - expected).abs() < 1e-9 * expected, "{p:?}");
    assert!(p[1].abs() < 1e-9 * expected, "{p:?}");
    assert!((s.tip.vx - speed).abs() < 1e-9 * speed, "{}", s.tip.vx);
    // The body's share is in the tip node's momentum.
    let tip = s.momenta.last().unwrap();
    assert!(tip.px > 0.4 * speed, "{tip:?}");
}

/// Under gravity the beam bends while it deploys and tumbles after the
/// release: step by step, the total momentum changes by the weight of beam
/// and body plus the guide's impulse while clamped (the release step
/// included) and by the weight alone in flight.
#[test]
fn momentum_of_beam_and_body_balances_through_the_release() {
    let g = [0.0, -9.81];
    let params = deploying_beam_with_tip(g, 0.5);
    let (rho, h, tip_mass) = (params.beam.mass_per_length, 1e-3, 0.4);
    let mut sim = Simulation::new(params).unwrap();
    let mut prev = sim.snapshot();
    let (mut worst_clamped, mut worst_flight) = (0.0f64, 0.0f64);
    let mut release_step = None;
    for k in 0..2400 {
        let info = sim.step().unwrap();
        let s = sim.snapshot();
        let (p1, p2) = (total_momentum(&prev), total_momentum(&s));
        let mass = rho * 0.5 * (prev.deployed_length + s.deployed_length) + tip_mass;
        let r = if prev.phase == Phase::Released {
            [0.0, 0.0]
        } else {
            [s.reaction.axial_force, s.reaction.transverse_force]
        };
        let scale = p1[0].abs().max(p1[1].abs()) + h * (mass * 9.81 + r[0].abs() + r[1].abs());
        let error = (0..2)
            .map(|i| (p2[i] - p1[i] - h * (mass * g[i] + r[i])).abs() / scale)
            .fold(0.0, f64::max);
        if prev.phase == Phase::Released {
            worst_flight = worst_flight.max(error);
        } else {
            worst_clamped = worst_clamped.max(error);
        }
        if info.released {
            release_step = Some(k);
            println!(
                "released at t = {:.4} s with P = ({:.6}, {:.6}) N s, tip at ({:.4}, {:.4}) m",
                s.time, p2[0], p2[1], s.tip.x, s.tip.y
            );
        }
        prev = s;
    }
    let release_step = release_step.expect("never released");
    println!(
        "momentum balance: worst relative error {worst_clamped:.2e} clamped (release step \
         {release_step} included), {worst_flight:.2e} in flight"
    );
    // As in tests/guide_reaction.rs: the free rows are solved to 1e-12 of
    // their largest terms, 17 nodes add up.
    assert!(worst_clamped < 1e-9, "{worst_clamped:e}");
    assert!(worst_flight < 1e-9, "{worst_flight:e}");
    // It bent and fell: the body took part.
    let s = sim.snapshot();
    assert!(s.tip.vy < -5.0, "{}", s.tip.vy);
}

// ------------------------------------------------------------ energy

/// What a run through a stop and a retraction measured.
struct EnergyAudit {
    /// The largest step residual of the balance [J].
    worst_residual: f64,
    /// The largest `T + W + |G|` seen [J].
    scale: f64,
    cuts: u32,
    /// Per hold: its length, its energy at the start and the largest
    /// deviation from it [m, J, J].
    holds: Vec<(f64, f64, f64)>,
}

/// The example-2 beam (32 elements, h = 1 ms) deployed at 40 in/s from 5
/// cm, stopped at full length within 0.1 ms, held 2 s, retracted at 0.5
/// m/s to its 5 cm stub and held there 2 s, with the tip body `tip` (a
/// `--set` of its keys) or without.
fn stop_and_retraction(tip: &[&str]) -> EnergyAudit {
    let mut sets = vec!["solver.elements=32", "solver.time_step=1e-3"];
    sets.extend_from_slice(tip);
    let mut params = common::config("paper-ex2-v40", &sets);
    // The stub of 5 cm of tests/energy_conservation.rs: shorter ones are
    // not resolved at this step.
    params.deployment.initial_length = 0.05;
    params.deployment.min_length = 0.05;
    let full = params.deployment.max_length;
    let mut sim = Simulation::new(params).unwrap();
    let mut audit = EnergyAudit {
        worst_residual: 0.0,
        scale: 0.0,
        cuts: 0,
        holds: Vec::new(),
    };
    let step = |sim: &mut Simulation, audit: &mut EnergyAudit| {
        audit.cuts += sim.step().unwrap().cuts;
        let s = sim.snapshot();
        let magnitude = s.energy.kinetic + s.energy.strain + s.energy.gravitational.abs();
        audit.scale = audit.scale.max(magnitude);
        audit.worst_residual = audit.worst_residual.max(s.energy_balance.residual.abs());
        s.energy.total()
    };
    for (target, command) in [(full, 1.016), (0.05, -0.5)] {
        sim.set_commanded_speed(command).unwrap();
        let mut guard = 0;
        while !(sim.phase() == Phase::Holding && sim.deployed_length() == target) {
            step(&mut sim, &mut audit);
            guard += 1;
            assert!(guard < 5000, "not held at {target}");
        }
        let e0 = sim.snapshot().energy.total();
        let mut drift = 0.0f64;
        for _ in 0..2000 {
            drift = drift.max((step(&mut sim, &mut audit) - e0).abs());
        }
        audit.holds.push((target, e0, drift));
    }
    audit
}

/// The run above with a tip body of a third of the beam's mass (0.05 kg,
/// Jz = 1e-5 kg m^2): every step's energy residual stays at round-off
/// and no step is cut, and in each hold the energy, the body's kinetic
/// and gravitational energy included, is conserved. The same run without
/// the body is the yardstick of round-off here.
///
/// Measured: largest step residual 2.7e-12 J against the scale 0.88 J
/// (3.1e-12 of it), the holds' deviations 4.7e-13 J and 6.7e-12 J; see the
/// printed table for the run without the body. Bounds: ten times the
/// measured, relative to the scale.
#[test]
fn energy_balance_closes_with_the_tip_body_through_a_stop_and_a_retraction() {
    let bare = stop_and_retraction(&[]);
    let body = stop_and_retraction(&["tip.mass=0.05", "tip.inertia=[0.0, 0.0, 1e-5]"]);
    for (name, audit) in [("without the body", &bare), ("with the body", &body)] {
        println!(
            "{name}: largest step residual {:.2e} J against the scale {:.3e} J ({:.1e} of it), \
             {} cuts",
            audit.worst_residual,
            audit.scale,
            audit.worst_residual / audit.scale,
            audit.cuts
        );
        for (target, e0, drift) in &audit.holds {
            println!("  hold at {target} m: energy {e0:.6e} J, largest deviation {drift:.2e} J");
        }
    }
    // The body changed the run.
    assert!((body.holds[1].1 - bare.holds[1].1).abs() > 1e-3 * bare.holds[1].1.abs());
    assert_eq!(body.cuts, 0);
    assert!(
        body.worst_residual < 3e-11 * body.scale,
        "{:e}",
        body.worst_residual
    );
    for (target, _, drift) in &body.holds {
        assert!(*drift < 7e-11 * body.scale, "hold at {target}: {drift:e}");
    }
}

// ------------------------------------------------------------ rigid limit

/// A very stiff unit beam (EI = 1e6) deployed at 0.2 m/s from 0.2 m to 1 m
/// from a free hub (J = 2 kg m^2, r = 0.3 m) turning at 1 rad/s, with the
/// tip body `tip` or without. Returns the largest relative deviation of
/// the hub rate from `H / J_rigid(L)` (the body a point mass at the tip
/// plus its own `Jz`), the final rate, the largest step residual of the
/// energy balance against the largest `T + W` seen, and the cuts.
fn free_hub_deployment(tip: Option<TipParams>) -> (f64, f64, f64, f64, u32) {
    let (radius, hub_inertia) = (0.3, 2.0);
    let mut params = common::stiff_beam_on_a_free_hub(radius, hub_inertia, 1e-3);
    let beam = params.beam.clone();
    params.tip = tip;
    let (mass, jz) = tip.map_or((0.0, 0.0), |t| (t.mass, t.inertia[2]));
    let rigid = |length: f64| {
        hub_inertia
            + beam.mass_per_length * ((radius + length).powi(3) - radius.powi(3)) / 3.0
            + beam.rotary_inertia_per_length * length
            + mass * (radius + length).powi(2)
            + jz
    };
    let momentum = rigid(0.2) * 1.0;
    let mut sim = Simulation::new(params).unwrap();
    let (mut worst, mut worst_residual, mut scale, mut cuts) = (0.0f64, 0.0f64, 0.0f64, 0);
    while sim.deployed_length() < 1.0 - 1e-9 {
        cuts += sim.step().unwrap().cuts;
        let expected = momentum / rigid(sim.deployed_length());
        worst = worst.max((sim.hub_rate() - expected).abs() / expected);
        let s = sim.snapshot();
        worst_residual = worst_residual.max(s.energy_balance.residual.abs());
        scale = scale.max(s.energy.kinetic + s.energy.strain);
    }
    println!(
        "tip {tip:?}: hub rate at full length {:.8} rad/s, rigid limit {:.8}; largest relative \
         deviation {worst:.2e}, largest step residual {worst_residual:.2e} J against {scale:.3} J, \
         {cuts} cuts",
        sim.hub_rate(),
        momentum / rigid(1.0)
    );
    (worst, sim.hub_rate(), worst_residual, scale, cuts)
}

/// The body, 0.5 kg and 0.02 kg m^2 at the tip, spins the hub down as a
/// point mass at the tip with its own `Jz` would on a rigid beam.
///
/// Measured: the rate follows the rigid limit to 2.5e-7 (the beam at EI
/// = 1e6 is not quite rigid; 1.7e-7 without the body), the balance
/// residual 3.8e-11 J against 0.32 J, 1.2e-10 of it (1.3e-10 without the
/// body: the free hub's secant solve, not the body, sets it). Bounds: ten
/// times the measured (1e-9, as `tests/rotating_base.rs` asks of a
/// turning hub).
#[test]
fn a_stiff_beam_on_a_free_hub_spins_down_with_the_body_as_a_point_mass_at_the_tip() {
    let body = TipParams {
        mass: 0.5,
        inertia: [0.0, 0.0, 0.02],
    };
    let (_, bare_rate, ..) = free_hub_deployment(None);
    let (worst, rate, residual, scale, cuts) = free_hub_deployment(Some(body));
    // The body matters: far more than the deviation allowed.
    assert!((bare_rate - rate) > 0.1 * rate, "{bare_rate} vs {rate}");
    assert_eq!(cuts, 0);
    assert!(worst < 2.5e-6, "{worst:e}");
    assert!(residual < 1e-9 * scale, "{residual:e} against {scale}");
}

// ------------------------------------------------------------ angular momentum

/// The angular momentum about the axis of the state: with the nodal
/// momenta the projections `p_i = int N_i rho v dX` (Eq. 34) plus the
/// body's `m u_n`, `Jz omega_n` in the tip node's entries,
/// `sum_i (x_i p_y,i - y_i p_x,i + p_theta,i)`.
fn angular_momentum(sim: &Simulation) -> f64 {
    sim.configuration()
        .unwrap()
        .chunks_exact(3)
        .zip(sim.momenta().unwrap().chunks_exact(3))
        .map(|(q, p)| q[0] * p[1] - q[1] * p[0] + p[2])
        .sum()
}

/// A beam deployed from a hub turning at 2 rad/s and released at full
/// length, without gravity, with the tip body `tip` or without: the
/// largest relative drift of the angular momentum about the axis over 2 s
/// of tumbling flight, and that momentum.
fn tumbling_flight(tip: Option<TipParams>, h: f64) -> (f64, f64) {
    let mut params = deploying_beam_with_tip([0.0, 0.0], 0.5);
    params.solver.time_step = h;
    params.tip = tip;
    params.base = BaseParams {
        mode: BaseMode::Prescribed,
        hub_radius: 0.2,
        initial_rate: 2.0,
        ..BaseParams::default()
    };
    let mut sim = Simulation::new(params).unwrap();
    while sim.phase() != Phase::Released {
        sim.step().unwrap();
    }
    let start = angular_momentum(&sim);
    let mut worst = 0.0f64;
    for _ in 0..(2.0 / h).round() as usize {
        sim.step().unwrap();
        worst = worst.max((angular_momentum(&sim) - start).abs() / start.abs());
    }
    (worst, start)
}

/// In free flight the beam with its body keeps its angular momentum: the
/// body's `m r x u + Jz omega` is part of it. The planar energy-conserving
/// force keeps angular momentum to second order in the step only
/// (`core::element`; `tests/free_flight.rs`), so the drift must fall as
/// h^2 and stay at the level of the same flight without the body.
///
/// Measured (hub at r = 0.2 m turning at 2 rad/s, released at 1 m): the
/// body doubles the angular momentum (2.126 against 1.085 kg m^2/s); its
/// drift over 2 s of flight is 6.3e-8 at h = 1 ms and 1.2e-8 at 0.5 ms
/// (order 2.4), 1.6e-8 without the body at 1 ms. Bounds: order above 1.7,
/// within ten times the body-less drift.
#[test]
fn a_tumbling_release_keeps_the_angular_momentum_of_beam_and_body() {
    let body = Some(TipParams {
        mass: 0.4,
        inertia: [0.0, 0.0, 0.01],
    });
    let (bare, bare_momentum) = tumbling_flight(None, 1e-3);
    let (coarse, momentum) = tumbling_flight(body, 1e-3);
    let (fine, _) = tumbling_flight(body, 5e-4);
    println!(
        "angular momentum {momentum:.6} kg m^2/s with the body ({bare_momentum:.6} without); \
         drift over 2 s of flight {coarse:.2e} at h = 1 ms, {fine:.2e} at 0.5 ms (without the \
         body {bare:.2e} at 1 ms)"
    );
    assert!(
        momentum > 1.5 * bare_momentum,
        "the body must carry a share"
    );
    let order = (coarse / fine).log2();
    assert!(order > 1.7, "order {order}: {coarse:e} {fine:e}");
    assert!(
        coarse < 10.0 * bare.max(1e-12),
        "{coarse:e} against {bare:e}"
    );
}

// ------------------------------------------------------------ statics

/// `boomsim static` takes the body's weight as a dead tip force: under a
/// small load the tip deflection of the slender unit beam is the
/// superposition of the uniform load and the tip force of Euler-Bernoulli
/// beam theory, `q L^4 / (8 EI) + m g L^3 / (3 EI)` (shear adds 1e-6 of
/// it at GA = 1e6 EI / L^2).
///
/// Measured at 64 elements: 3.1e-5 relative (the body's weight is 57 %
/// of the deflection). Bound: 1e-3, the order of the element's
/// second-order error at this mesh.
#[test]
fn the_static_shape_carries_the_weight_of_the_body_at_the_tip() {
    let mut params = held_beam_with_tip(64, 1e-3, 0.5, 0.01);
    params.environment.gravity = [0.0, -1e-4];
    let problem = boomsim::core::StaticProblem::full_length(&params);
    let solution = boomsim::core::solve_static(&problem).unwrap();
    let (q, tip_force) = (1e-4, 0.5 * 1e-4);
    let length = params.deployment.max_length;
    let expected = q * length.powi(4) / 8.0 + tip_force * length.powi(3) / 3.0;
    let deflection = -solution.tip().y;
    let error = (deflection - expected).abs() / expected;
    println!(
        "tip deflection {deflection:.6e} m, Euler-Bernoulli {expected:.6e} m (the beam alone \
         {:.6e} m), error {error:.2e}",
        q * length.powi(4) / 8.0
    );
    assert!(error < 1e-3, "{error:e}");
}
