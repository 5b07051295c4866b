//! The spatial rod's energy-momentum time step (`core::spatial::dynamics`)
//! against oracles from outside its code:
//!
//! * free flight of a tumbling, deformed rod (spin about a non-principal
//!   axis, bent and twisted): energy, linear and angular momentum are
//!   conserved by the scheme exactly, so over `N` steps each may drift only
//!   by round-off. The bound used: every step's identities (D5) and the
//!   momentum balances hold to the round-off of their terms, a few `eps`
//!   times each of the `6 (n + 1)` nodal terms, and each quantity is
//!   evaluated as a sum of as many terms, so after `N` steps the drift is
//!   at most `N * 6 (n + 1) * eps * S`, `S` the sum of the magnitudes of the
//!   quantity's terms (worst case: every step's error of one sign; a
//!   random walk would give `sqrt(N)`);
//! * torsional free vibration of a clamped-free rod: the closed form
//!   `omega_k = (2k-1) pi / (2L) sqrt(GJ / rho J)`, and, for the discrete
//!   rod, the frequency of the fixed-free chain of lumped inertias, `2/l
//!   sqrt(GJ/rho J) sin((2k-1) pi / (4n))`, seen through the midpoint
//!   rule, `omega_h = 2/h atan(omega h / 2)`: the time error `-(omega
//!   h)^2/12`, of second order;
//! * out-of-plane bending: the Euler-Bernoulli cantilever, `beta L =
//!   1.8751` with `EI_y` (the in-plane `EI_z` is 4 times larger, so the
//!   wrong axis would show as a factor 2), and second order in the step
//!   (`2/h tan(omega_h h/2)` recovers the same semi-discrete frequency at
//!   every step);
//! * a long hold with the root clamped under gravity, large out-of-plane
//!   motion: energy to round-off times the step count (4,000 steps here,
//!   120,000 in the ignored long version);
//! * Kelvin-Voigt damping: a torsional mode decays per step exactly as the
//!   trapezoidal rule applied to `x'' + eta omega^2 x' + omega^2 x = 0`
//!   does (damping ratio `eta omega / 2`), and in a damped free flight the
//!   momenta stay conserved and `E + D` stays at `E_0`;
//! * planar in spatial: in-plane initial conditions and loads keep `z`,
//!   `qx`, `qy` exact zeros, and the motion matches the planar core's
//!   fixed-length `Simulation` (`core::dynamics`) to its discretization
//!   difference: both are second-order schemes on the same elements (the
//!   spatial strains are the planar ones in the plane, the translational
//!   mass and the nodal weights are the same), so the difference falls by 4
//!   when the step is halved;
//! * step control: the tumbling rod at h = 0.05 s (Newton diverges on
//!   most whole steps) is cut into 2 or 4 sub-steps and conserves to the
//!   same round-off bound, counted in sub-steps; a cut step is bit for bit
//!   the `2^k` steps of a rod whose step is the sub-step, and a cut step
//!   replayed from a state read back through the API agrees to within
//!   Newton's tolerance (bound derived at the test); a step that cannot
//!   succeed is refused after the last cut with the state unchanged;
//! * Newton's quadratic convergence with the exact tangent, and the typed
//!   refusals.

mod common;

use boomsim::core::spatial::{
    SpatialDynamicsError, SpatialDynamicsProblem, SpatialNodeState, SpatialRod, SpatialRoot,
    SpatialSection,
};
use boomsim::core::{Simulation, TransportModel};
use nalgebra::{UnitQuaternion, Vector3};

const EPS: f64 = f64::EPSILON;

fn problem(
    section: SpatialSection,
    elements: usize,
    root: SpatialRoot,
    h: f64,
) -> SpatialDynamicsProblem {
    SpatialDynamicsProblem {
        section,
        mass_per_length: 1.0,
        rotary_inertia_per_length: [2e-3, 1e-3, 1e-3],
        length: 1.0,
        elements,
        root,
        gravity: [0.0; 3],
        damping_time: 0.0,
        time_step: h,
        newton_tolerance: 1e-12,
        max_newton_iterations: 25,
        energy_tolerance: 1e-9,
    }
}

fn quat(q: &UnitQuaternion<f64>) -> [f64; 4] {
    [q.w, q.i, q.j, q.k]
}

fn node(position: Vector3<f64>, rotation: UnitQuaternion<f64>) -> SpatialNodeState {
    SpatialNodeState {
        position: position.into(),
        rotation: quat(&rotation),
        velocity: [0.0; 3],
        angular_velocity: [0.0; 3],
    }
}

fn norm(a: [f64; 3]) -> f64 {
    Vector3::from(a).norm()
}

fn diff(a: [f64; 3], b: [f64; 3]) -> f64 {
    (Vector3::from(a) - Vector3::from(b)).norm()
}

/// Sums of the magnitudes of the terms of `E`, `P`, `L` (the scales of
/// their round-off).
fn term_scales(rod: &SpatialRod, mass: f64, inertia: [f64; 3]) -> (f64, f64, f64) {
    let e = rod.energies();
    let n = rod.nodes() - 1;
    let l = rod.problem().length / n as f64;
    let (mut p, mut ang) = (0.0, 0.0);
    for i in 0..=n {
        let s = rod.node(i);
        let w = if i == 0 || i == n { 0.5 * l } else { l };
        let pi = mass * w * norm(s.velocity) * 2.0;
        p += pi;
        ang += norm(s.position) * pi
            + w * inertia.iter().fold(0.0f64, |a, b| a.max(*b)) * norm(s.angular_velocity);
    }
    (e.kinetic + e.strain + e.gravity.abs(), p, ang)
}

/// A rod bent into an arc of curvature `kappa` about z, twisted at the
/// rate `twist` about its axis, spinning rigidly at `omega` about the
/// origin (the node velocities `omega x r`).
fn tumbling_state(n: usize, kappa: f64, twist: f64, omega: Vector3<f64>) -> Vec<SpatialNodeState> {
    let l = 1.0 / n as f64;
    (0..=n)
        .map(|i| {
            let s = i as f64 * l;
            let pos = Vector3::new(
                (kappa * s).sin() / kappa,
                (1.0 - (kappa * s).cos()) / kappa,
                0.0,
            );
            let rot = UnitQuaternion::from_scaled_axis(Vector3::z() * kappa * s)
                * UnitQuaternion::from_scaled_axis(Vector3::x() * twist * s);
            let mut st = node(pos, rot);
            st.velocity = omega.cross(&pos).into();
            st.angular_velocity = omega.into();
            st
        })
        .collect()
}

fn tumbling_section() -> SpatialSection {
    SpatialSection {
        axial: 1e3,
        shear_y: 5e2,
        shear_z: 4e2,
        torsion: 1.0,
        bending_y: 2.0,
        bending_z: 1.5,
    }
}

struct Drift {
    /// The steps' cut counts, in order.
    cuts: Vec<u32>,
    energy: f64,
    momentum: f64,
    angular: f64,
    bounds: (f64, f64, f64),
    /// Sub-steps taken (steps, if none was cut).
    steps: u64,
    energy0: f64,
    angular0: f64,
    dissipated: f64,
}

/// `iterations`: the most Newton iterations a sub-step may take.
fn tumble(seconds: f64, h: f64, damping_time: f64, iterations: u32) -> Drift {
    let n = 6;
    let mut p = problem(tumbling_section(), n, SpatialRoot::Free, h);
    p.damping_time = damping_time;
    if damping_time > 0.0 {
        // The damped residual has a round-off floor of a few 1e-12 of its
        // scale (measured here); Newton stops at 1e-10.
        p.newton_tolerance = 1e-10;
    }
    let tol = p.newton_tolerance;
    let (mass, inertia) = (p.mass_per_length, p.rotary_inertia_per_length);
    let mut rod = SpatialRod::new(p).unwrap();
    rod.set_state(&tumbling_state(n, 1.2, 0.8, Vector3::new(1.5, 0.4, 2.5)))
        .unwrap();
    let (e0, p0, l0) = (
        rod.energies().total(),
        rod.linear_momentum(),
        rod.angular_momentum(),
    );
    let (mut de, mut dp, mut dl) = (0.0f64, 0.0f64, 0.0f64);
    let (mut se, mut sp, mut sl) = (0.0f64, 0.0f64, 0.0f64);
    let steps = (seconds / h).round() as u64;
    let mut cuts = Vec::new();
    let mut sub_steps = 0u64;
    for _ in 0..steps {
        let info = rod.step().unwrap();
        assert!(
            info.newton_iterations <= iterations * info.sub_steps,
            "{info:?}"
        );
        assert_eq!(info.sub_steps, 1 << info.cuts);
        cuts.push(info.cuts);
        sub_steps += u64::from(info.sub_steps);
        de = de.max((rod.energies().total() + rod.dissipated_energy() - e0).abs());
        dp = dp.max(diff(rod.linear_momentum(), p0));
        dl = dl.max(diff(rod.angular_momentum(), l0));
        let (a, b, c) = term_scales(&rod, mass, inertia);
        (se, sp, sl) = (se.max(a), sp.max(b), sl.max(c));
    }
    // Every sub-step is a conserving step of its own: `N` counts them.
    let k = sub_steps as f64 * 6.0 * (n + 1) as f64 * EPS;
    // The momenta change per step by h times the residual Newton leaves,
    // at most tol times its scale (the largest inertial term, `2 p / h` for
    // a node of momentum p, bounded by twice the momentum scale S over h):
    // over N steps `N tol 2 S` (for the angular momentum with the lever arms
    // of its scale's terms).
    // Without damping Newton's last update leaves far less (quadratic
    // convergence), so only the round-off term is used.
    let newton = if damping_time > 0.0 {
        sub_steps as f64 * tol * 2.0
    } else {
        0.0
    };
    Drift {
        cuts,
        energy: de,
        momentum: dp,
        angular: dl,
        bounds: (k * se, (k + newton) * sp, (k + newton) * sl),
        steps: sub_steps,
        energy0: e0,
        angular0: norm(l0),
        dissipated: rod.dissipated_energy(),
    }
}

/// 60 s of free flight, 12,000 steps: the rod turns about 25 times and
/// vibrates in bending, torsion and stretch (centrifugal stiffening).
#[test]
fn a_tumbling_deformed_rod_in_free_flight_conserves_energy_and_both_momenta_to_round_off() {
    let d = tumble(60.0, 5e-3, 0.0, 8);
    println!(
        "free flight, {} steps: |dE| = {:.2e} J of E = {:.3} J (bound {:.2e}); |dP| = {:.2e} \
         (bound {:.2e}); |dL| = {:.2e} of |L| = {:.3} (bound {:.2e})",
        d.steps,
        d.energy,
        d.energy0,
        d.bounds.0,
        d.momentum,
        d.bounds.1,
        d.angular,
        d.angular0,
        d.bounds.2
    );
    assert!(
        d.energy <= d.bounds.0,
        "energy drift {:e} > {:e}",
        d.energy,
        d.bounds.0
    );
    assert!(
        d.momentum <= d.bounds.1,
        "momentum drift {:e} > {:e}",
        d.momentum,
        d.bounds.1
    );
    assert!(
        d.angular <= d.bounds.2,
        "angular momentum drift {:e} > {:e}",
        d.angular,
        d.bounds.2
    );
}

/// With Kelvin-Voigt damping (`eta = 0.01 s`, which takes most of the
/// elastic energy in 10 s) the momenta stay conserved to round-off (the
/// damping force annihilates the rigid increments too), and the energy
/// balance `E_0 = E + D` closes to round-off times the step count.
#[test]
fn damped_free_flight_keeps_both_momenta_and_closes_its_energy_balance() {
    let d = tumble(10.0, 5e-3, 0.01, 8);
    println!(
        "damped free flight, {} steps: dissipated {:.4} J of {:.4} J; |E + D - E0| = {:.2e} \
         (bound {:.2e}); |dP| = {:.2e} (bound {:.2e}); |dL| = {:.2e} (bound {:.2e})",
        d.steps,
        d.dissipated,
        d.energy0,
        d.energy,
        d.bounds.0,
        d.momentum,
        d.bounds.1,
        d.angular,
        d.bounds.2
    );
    assert!(d.dissipated > 0.01 * d.energy0, "{}", d.dissipated);
    assert!(
        d.energy <= d.bounds.0,
        "energy balance {:e} > {:e}",
        d.energy,
        d.bounds.0
    );
    assert!(d.momentum <= d.bounds.1, "momentum drift {:e}", d.momentum);
    assert!(
        d.angular <= d.bounds.2,
        "angular momentum drift {:e}",
        d.angular
    );
}

/// Regression, the Newton floor of the damped rod: the end state's strains
/// were formed from the chord of the end positions `r + dx`, each rounded
/// to `eps |r|`, and the ratio of (D6) (and of the damping's D8) divides
/// that rounding by the step's deformation increment, so a damped rod's
/// residual stalled at a few 1e-12 of its scale (Newton at 1e-12 took up
/// to 24 iterations, `tests/spatial_allocation_free_step.rs`, and ran at
/// 1e-10), the higher the farther the rod from the origin. With the chord
/// formed from the increments and `W_2 - W_1` from the strain increments
/// (D6', `core::spatial::discrete`) the tumbling, damped rod flying away
/// at 20 m/s (200 m out after 10 s, 1,200 element lengths) converges at
/// 1e-12 in every step, uncut, within the 25 iterations of the
/// allocation test (a cut would show a sub-step that failed to; the
/// damped Jacobian leaves out the second derivative of the strains, so
/// Newton converges linearly here and needs more than the undamped rod).
#[test]
fn damped_free_flight_far_from_the_origin_converges_at_newton_tolerance_1e_12() {
    let (n, h) = (6, 5e-3);
    let mut p = problem(tumbling_section(), n, SpatialRoot::Free, h);
    p.damping_time = 0.01;
    assert_eq!((p.newton_tolerance, p.max_newton_iterations), (1e-12, 25));
    let mut rod = SpatialRod::new(p).unwrap();
    let mut state = tumbling_state(n, 1.2, 0.8, Vector3::new(1.5, 0.4, 2.5));
    for node in &mut state {
        node.velocity[0] += 20.0;
        node.velocity[2] += 2.0;
    }
    rod.set_state(&state).unwrap();
    let mut worst = 0;
    let mut total = 0u64;
    let steps = 2000;
    for step in 0..steps {
        let info = rod.step().unwrap_or_else(|e| panic!("step {step}: {e}"));
        assert_eq!(info.cuts, 0, "step {step}: {info:?}");
        worst = worst.max(info.newton_iterations);
        total += u64::from(info.newton_iterations);
    }
    println!(
        "damped, 200 m out: {:.2} Newton iterations per step, at most {worst}",
        total as f64 / steps as f64
    );
}

/// Newton with the exact tangent converges quadratically: from the
/// predictor of a large, fast step (the tumbling rod at h = 0.02 s, four
/// times the step of the flight above), each residual above round-off is
/// at most 100 times the square of the one before once below 1e-2 (a
/// linearly converging iteration would keep `r_{k+1} / r_k` constant; here
/// it falls by orders of magnitude).
#[test]
fn newton_converges_quadratically_with_the_exact_tangent() {
    let n = 6;
    let mut rod = SpatialRod::new(problem(tumbling_section(), n, SpatialRoot::Free, 0.02)).unwrap();
    rod.set_state(&tumbling_state(n, 1.2, 0.8, Vector3::new(1.5, 0.4, 2.5)))
        .unwrap();
    let mut checked = 0;
    for _ in 0..5 {
        let info = rod.step().unwrap();
        let r = &info.residual_history[..info.newton_iterations as usize];
        println!("residuals {r:?}");
        for w in r.windows(2) {
            if w[0] < 1e-2 && w[1] > 1e-13 {
                assert!(w[1] <= 100.0 * w[0] * w[0], "{r:?}");
                checked += 1;
            }
        }
    }
    assert!(checked >= 3, "too few iterations in the quadratic range");
}

/// The least-squares estimate of `cos(omega h)` from a sampled sinusoid:
/// `x_{k+1} + x_{k-1} = 2 cos(omega h) x_k` holds exactly for every sample
/// of `A cos(omega k h + phi)`.
fn sampled_frequency(x: &[f64], h: f64) -> f64 {
    let (mut num, mut den) = (0.0, 0.0);
    for k in 1..x.len() - 1 {
        num += x[k] * (x[k + 1] + x[k - 1]);
        den += 2.0 * x[k] * x[k];
    }
    (num / den).acos() / h
}

fn torsion_section() -> SpatialSection {
    SpatialSection {
        axial: 1e3,
        shear_y: 1e3,
        shear_z: 1e3,
        torsion: 1.0,
        bending_y: 1.0,
        bending_z: 1.0,
    }
}

/// The clamped-free rod (`GJ = rho J = L = 1`) started in the shape of
/// its torsional mode `k`, angular velocity `1e-5 sin((2k-1) pi s / 2)`
/// (the chain's exact discrete mode, sampled).
fn torsion_rod(n: usize, k: usize, h: f64, damping_time: f64) -> SpatialRod {
    let mut p = problem(torsion_section(), n, SpatialRoot::Clamped, h);
    p.rotary_inertia_per_length = [1.0, 0.5, 0.5];
    p.damping_time = damping_time;
    let mut rod = SpatialRod::new(p).unwrap();
    let alpha = (2 * k - 1) as f64 * std::f64::consts::PI / 2.0;
    let state: Vec<_> = (0..=n)
        .map(|i| {
            let s = i as f64 / n as f64;
            let mut st = node(Vector3::new(s, 0.0, 0.0), UnitQuaternion::identity());
            st.angular_velocity = [1e-5 * (alpha * s).sin(), 0.0, 0.0];
            st
        })
        .collect();
    rod.set_state(&state).unwrap();
    rod
}

/// The measured torsional frequency of mode `k` of the clamped-free rod.
fn torsion_frequency(n: usize, k: usize, h: f64) -> f64 {
    let mut rod = torsion_rod(n, k, h, 0.0);
    let omega = (2 * k - 1) as f64 * std::f64::consts::PI / 2.0;
    let steps = (6.0 * 2.0 * std::f64::consts::PI / omega / h) as usize;
    let mut tip = Vec::with_capacity(steps);
    for _ in 0..steps {
        rod.step().unwrap();
        let q = rod.node(n).rotation;
        tip.push(2.0 * q[1].atan2(q[0]));
    }
    sampled_frequency(&tip, h)
}

#[test]
fn torsional_frequencies_match_the_closed_form_and_the_midpoint_rule_of_the_discrete_rod() {
    let n = 40;
    for k in [1usize, 2] {
        // GJ = rho J = L = 1.
        let exact = (2 * k - 1) as f64 * std::f64::consts::PI / 2.0;
        let chain =
            2.0 * n as f64 * ((2 * k - 1) as f64 * std::f64::consts::PI / (4.0 * n as f64)).sin();
        let mut errors = Vec::new();
        for h in [0.2 / k as f64, 0.1 / k as f64, 0.05 / k as f64] {
            let measured = torsion_frequency(n, k, h);
            let midpoint = 2.0 / h * (chain * h / 2.0).atan();
            println!(
                "torsion mode {k}, h = {h}: {measured:.9} (discrete rod through the midpoint \
                 rule {midpoint:.9}, closed form {exact:.9})"
            );
            // The amplitude (1e-5 rad/s) leaves nonlinear terms of 1e-10.
            assert!(
                (measured / midpoint - 1.0).abs() < 1e-7,
                "{measured} {midpoint}"
            );
            errors.push(measured / chain - 1.0);
            // Against the closed form: the chain's error ((2k-1) pi/4n)^2/6
            // and the time error (omega h)^2/12, within 10 %.
            let bound = 1.1
                * (((2 * k - 1) as f64 * std::f64::consts::PI / (4.0 * n as f64)).powi(2) / 6.0
                    + (exact * h).powi(2) / 12.0);
            assert!(
                (measured / exact - 1.0).abs() < bound,
                "{measured} {exact} {bound}"
            );
        }
        for w in errors.windows(2) {
            let ratio = w[0] / w[1];
            assert!((ratio - 4.0).abs() < 0.2, "second order: {errors:?}");
        }
    }
}

/// `x_{k+1} = a x_k + b x_{k-1}` fitted by least squares: for samples of
/// `A r^k cos(theta k + phi)`, exactly `a = 2 r cos(theta)`, `b = -r^2`;
/// returns `r`.
fn sampled_decay(x: &[f64]) -> f64 {
    let (mut s11, mut s12, mut s22, mut t1, mut t2) = (0.0, 0.0, 0.0, 0.0, 0.0);
    for k in 1..x.len() - 1 {
        let (p, q, y) = (x[k], x[k - 1], x[k + 1]);
        s11 += p * p;
        s12 += p * q;
        s22 += q * q;
        t1 += p * y;
        t2 += q * y;
    }
    let b = (s11 * t2 - s12 * t1) / (s11 * s22 - s12 * s12);
    (-b).sqrt()
}

/// Kelvin-Voigt damping of time `eta` damps mode k at `zeta = eta omega_k
/// / 2`; the step applies it with the trapezoidal rule, so the discrete
/// rod's mode decays per step by `|lambda|`, `lambda = (1 + h s/2) / (1 -
/// h s/2)`, `s = omega (-zeta + i sqrt(1 - zeta^2))` with the chain's
/// `omega`. Measured on the first torsional mode (amplitude 1e-5 rad/s).
#[test]
fn kelvin_voigt_damping_decays_a_torsional_mode_as_the_trapezoidal_rule_does() {
    let (n, h, eta) = (40, 0.05, 0.02);
    let mut rod = torsion_rod(n, 1, h, eta);
    let alpha = std::f64::consts::PI / 2.0;
    let e0 = rod.energies().total();
    let steps = (4.0 * 2.0 * std::f64::consts::PI / alpha / h) as usize;
    let mut tip = Vec::with_capacity(steps);
    let mut balance = 0.0f64;
    for _ in 0..steps {
        rod.step().unwrap();
        let q = rod.node(n).rotation;
        tip.push(2.0 * q[1].atan2(q[0]));
        balance = balance.max((rod.energies().total() + rod.dissipated_energy() - e0).abs());
    }
    let r = sampled_decay(&tip);
    let omega = 2.0 * n as f64 * (std::f64::consts::PI / (4.0 * n as f64)).sin();
    let zeta = eta * omega / 2.0;
    let (re, im) = (
        -zeta * omega * h / 2.0,
        omega * (1.0 - zeta * zeta).sqrt() * h / 2.0,
    );
    let lambda = (((1.0 + re).powi(2) + im * im) / ((1.0 - re).powi(2) + im * im)).sqrt();
    // The continuous rod: zeta = eta omega_1 / 2 with the closed form omega_1.
    let zeta_measured = -r.ln() / (h * alpha);
    println!(
        "damped torsion: decay per step {r:.9} against the trapezoidal rule's {lambda:.9}; \
         zeta {zeta_measured:.5} against eta omega_1 / 2 = {:.5}; energy balance {balance:.2e} J of {e0:.2e} J",
        eta * alpha / 2.0
    );
    assert!((r / lambda - 1.0).abs() < 1e-7, "{r} {lambda}");
    assert!(
        (zeta_measured / (eta * alpha / 2.0) - 1.0).abs() < 0.01,
        "{zeta_measured}"
    );
    assert!(balance < 1e-9 * e0, "{balance} {e0}");
}

fn bending_section() -> SpatialSection {
    // EI_y = 1 (out of the plane), EI_z = 4: the wrong axis would double
    // the frequency. Nearly inextensible and shear-rigid.
    SpatialSection {
        axial: 1e6,
        shear_y: 1e6,
        shear_z: 1e6,
        torsion: 1.0,
        bending_y: 1.0,
        bending_z: 4.0,
    }
}

/// Clamped-free mode shape.
fn cantilever_mode(beta: f64, x: f64) -> f64 {
    let sigma = (beta.cosh() + beta.cos()) / (beta.sinh() + beta.sin());
    let b = beta * x;
    b.cosh() - b.cos() - sigma * (b.sinh() - b.sin())
}

const BETA1: f64 = 1.875_104_068_711_961;

fn bending_frequency(n: usize, h: f64) -> f64 {
    let mut p = problem(bending_section(), n, SpatialRoot::Clamped, h);
    p.rotary_inertia_per_length = [1e-6, 1e-6, 1e-6];
    let mut rod = SpatialRod::new(p).unwrap();
    let state: Vec<_> = (0..=n)
        .map(|i| {
            let s = i as f64 / n as f64;
            let mut st = node(Vector3::new(s, 0.0, 0.0), UnitQuaternion::identity());
            if i > 0 {
                st.velocity = [0.0, 0.0, 1e-5 * cantilever_mode(BETA1, s)];
            }
            st
        })
        .collect();
    rod.set_state(&state).unwrap();
    let omega = BETA1 * BETA1;
    let steps = (6.0 * 2.0 * std::f64::consts::PI / omega / h) as usize;
    let l = 1.0 / n as f64;
    let mut modal = Vec::with_capacity(steps);
    for _ in 0..steps {
        rod.step().unwrap();
        let m: f64 = (0..=n)
            .map(|i| {
                let w = if i == 0 || i == n { 0.5 * l } else { l };
                let s = rod.node(i);
                assert_eq!(s.position[1], 0.0, "out-of-plane motion left its plane");
                w * cantilever_mode(BETA1, i as f64 * l) * s.position[2]
            })
            .sum();
        modal.push(m);
    }
    sampled_frequency(&modal, h)
}

#[test]
fn out_of_plane_bending_frequency_matches_euler_bernoulli_with_ei_y_at_second_order_in_time() {
    let n = 24;
    let exact = BETA1 * BETA1; // EI_y = rhoA = L = 1
    let mut semi = Vec::new();
    let mut measured = Vec::new();
    for h in [0.1, 0.05, 0.025] {
        let w = bending_frequency(n, h);
        // The frequency of the semi-discrete rod that the midpoint rule
        // turns into w: the same at every step if the step is the
        // midpoint rule to the measurement's precision.
        let s = 2.0 / h * (w * h / 2.0).tan();
        println!(
            "bending about y, h = {h}: {w:.9} (semi-discrete {s:.9}, Euler-Bernoulli {exact:.9})"
        );
        semi.push(s);
        measured.push(w);
    }
    for s in &semi {
        assert!((s / semi[2] - 1.0).abs() < 1e-6, "{semi:?}");
        // Space: 24 one-point Timoshenko elements, consistent mass.
        assert!((s / exact - 1.0).abs() < 2e-3, "{s} vs {exact}");
    }
    let e: Vec<f64> = measured.iter().map(|w| w / semi[2] - 1.0).collect();
    for w in e.windows(2) {
        assert!((w[0] / w[1] - 4.0).abs() < 0.2, "second order: {e:?}");
    }
}

/// A clamped rod under gravity, started bent out of its plane and
/// twisting, swinging with large amplitude: `steps` steps.
fn clamped_hold(steps: u64) -> (f64, f64, u64) {
    let n = 8;
    let mut p = problem(tumbling_section(), n, SpatialRoot::Clamped, 5e-3);
    p.gravity = [0.0, -9.81, 0.0];
    let (mass, inertia) = (p.mass_per_length, p.rotary_inertia_per_length);
    let mut rod = SpatialRod::new(p).unwrap();
    let state: Vec<_> = (0..=n)
        .map(|i| {
            let s = i as f64 / n as f64;
            let mut st = node(Vector3::new(s, 0.0, 0.0), UnitQuaternion::identity());
            if i > 0 {
                st.velocity = [0.0, 0.5 * s * s, 3.0 * s * s];
                st.angular_velocity = [4.0 * s, -6.0 * s, 1.0 * s];
            }
            st
        })
        .collect();
    rod.set_state(&state).unwrap();
    let e0 = rod.energies().total();
    let (mut de, mut scale) = (0.0f64, 0.0f64);
    let mut max_tip_z = 0.0f64;
    for _ in 0..steps {
        rod.step().unwrap();
        de = de.max((rod.energies().total() - e0).abs());
        scale = scale.max(term_scales(&rod, mass, inertia).0);
        max_tip_z = max_tip_z.max(rod.node(n).position[2].abs());
    }
    assert!(
        max_tip_z > 0.2,
        "the motion is large: tip z up to {max_tip_z}"
    );
    let bound = steps as f64 * 6.0 * (n + 1) as f64 * EPS * scale;
    (de, bound, steps)
}

#[test]
fn a_clamped_rod_swinging_out_of_its_plane_keeps_its_energy_to_round_off() {
    let (de, bound, steps) = clamped_hold(4_000);
    println!("clamped hold, {steps} steps: |dE| = {de:.2e} J (bound {bound:.2e})");
    assert!(de <= bound, "{de:e} > {bound:e}");
}

/// The long version: 10 minutes simulated, 120,000 steps (2 to 13 minutes
/// at the test profile's opt-level on the shared build machine, with its
/// load; `cargo test --no-default-features --test spatial_dynamics --
/// --ignored`). Measured: 2.9e-13 J against the bound 1.2e-8 J.
#[test]
#[ignore = "long: 120,000 steps; run with --ignored"]
fn a_clamped_rod_held_for_ten_minutes_keeps_its_energy_to_round_off() {
    let (de, bound, steps) = clamped_hold(120_000);
    println!("clamped hold, {steps} steps: |dE| = {de:.2e} J (bound {bound:.2e})");
    assert!(de <= bound, "{de:e} > {bound:e}");
}

/// In-plane: the unit slender cantilever of the planar tests dropped from
/// straight under gravity along -y, 16 elements, 1 s.
fn planar_and_spatial_tips(h: f64, rotary_inertia: f64) -> (f64, f64, f64) {
    let n = 16;
    let mut beam = common::unit_slender_beam();
    // The axial and shear modes resolved by the steps (omega h < 1 at h =
    // 0.005), so that both schemes are in their asymptotic range.
    beam.axial_stiffness = 1e4;
    beam.shear_stiffness = 1e4;
    beam.rotary_inertia_per_length = rotary_inertia;
    let mut params = common::held_unit_beam(
        beam,
        common::tight_solver(n, h, TransportModel::RelativeToGrid),
    );
    params.environment.gravity = [0.0, -1.0];
    params.solver.newton_tolerance = 1e-12;
    let beam = params.beam.clone();
    let mut planar = Simulation::new(params).unwrap();
    let section = SpatialSection {
        axial: beam.axial_stiffness,
        shear_y: beam.shear_stiffness,
        shear_z: beam.shear_stiffness,
        torsion: beam.bending_stiffness,
        bending_y: beam.bending_stiffness,
        bending_z: beam.bending_stiffness,
    };
    let mut p = problem(section, n, SpatialRoot::Clamped, h);
    p.rotary_inertia_per_length = [beam.rotary_inertia_per_length; 3];
    p.mass_per_length = beam.mass_per_length;
    p.gravity = [0.0, -1.0, 0.0];
    let mut rod = SpatialRod::new(p).unwrap();
    let steps = (1.0 / h).round() as usize;
    let mut worst = 0.0f64;
    let mut amplitude = 0.0f64;
    for _ in 0..steps {
        planar.step().unwrap();
        rod.step().unwrap();
        for i in 0..=n {
            let s = rod.node(i);
            assert_eq!(s.position[2], 0.0, "node {i} left the plane");
            assert_eq!(
                (s.rotation[1], s.rotation[2]),
                (0.0, 0.0),
                "node {i} turned out of the plane"
            );
            let q = planar.configuration().unwrap();
            let d = ((s.position[0] - q[3 * i]).powi(2) + (s.position[1] - q[3 * i + 1]).powi(2))
                .sqrt();
            worst = worst.max(d);
            amplitude = amplitude.max(s.position[1].abs());
        }
    }
    let tip_difference = rod.node(n).position[1] - planar.configuration().unwrap()[3 * n + 1];
    (worst, amplitude, tip_difference)
}

/// The difference of the two schemes has two parts: `O(h^2)` from their
/// different (both second-order) time discretizations, and an
/// `h`-independent one from the rotary inertia (lumped here, consistent in
/// the planar core), of the relative order `rhoI / (rhoA L^2)` of the
/// rotary terms. With `rhoI = 1e-8` the first dominates and the largest
/// node distance falls by 4 per halving of the step; with the planar
/// tests' `rhoI = 1e-6` the second shows as a floor of a few 1e-8 m, below
/// `rhoI / (rhoA L^2)` times the drop.
#[test]
fn in_plane_motion_stays_in_the_plane_exactly_and_matches_the_planar_core_at_second_order() {
    let runs: Vec<_> = [0.02, 0.01, 0.005]
        .iter()
        .map(|&h| planar_and_spatial_tips(h, 1e-8))
        .collect();
    let d: Vec<f64> = runs.iter().map(|r| r.0).collect();
    let drop = runs[0].1;
    let lumping = planar_and_spatial_tips(0.005, 1e-6).0;
    println!(
        "planar vs spatial, tip drop {drop:.4} m, rhoI = 1e-8: largest node distance {d:?} m \
         at h = 0.02 / 0.01 / 0.005 (ratios {:.3}, {:.3}); rhoI = 1e-6 at h = 0.005: {lumping:.3e} m",
        d[0] / d[1],
        d[1] / d[2]
    );
    assert!(drop > 0.05, "the cantilever falls: {drop}");
    assert!(d[0] < 1e-5 * drop, "{d:?}");
    for w in d.windows(2) {
        assert!((w[0] / w[1] - 4.0).abs() < 0.6, "second order: {d:?}");
    }
    assert!(lumping < 1e-6 * drop, "{lumping}");
}

#[test]
fn bad_input_and_failed_steps_are_refused_by_name() {
    let mut p = problem(torsion_section(), 4, SpatialRoot::Clamped, 0.01);
    p.section.torsion = -1.0;
    let e = SpatialRod::new(p).unwrap_err();
    assert!(e.to_string().contains("section.torsion"), "{e}");
    let mut rod =
        SpatialRod::new(problem(torsion_section(), 4, SpatialRoot::Clamped, 0.01)).unwrap();
    let mut state: Vec<_> = (0..=4)
        .map(|i| {
            node(
                Vector3::new(i as f64 / 4.0, 0.0, 0.0),
                UnitQuaternion::identity(),
            )
        })
        .collect();
    state[0].velocity = [1.0, 0.0, 0.0];
    let e = rod.set_state(&state).unwrap_err();
    assert!(e.to_string().contains("clamped root"), "{e}");
    let e = rod.set_state(&state[..3]).unwrap_err();
    assert!(e.to_string().contains("number of node states"), "{e}");
    // One Newton iteration cannot meet the tolerance at any sub-step: a
    // typed failure after the last cut (to `time_step / 1024`) and the
    // state left as it was.
    let mut p = problem(tumbling_section(), 4, SpatialRoot::Free, 0.05);
    p.max_newton_iterations = 1;
    let mut rod = SpatialRod::new(p).unwrap();
    rod.set_state(&tumbling_state(4, 1.0, 0.5, Vector3::new(1.0, 0.0, 2.0)))
        .unwrap();
    let before: Vec<_> = (0..=4).map(|i| rod.node(i)).collect();
    let min_step = rod.min_time_step();
    assert_eq!(min_step, 0.05 / 1024.0);
    match rod.step() {
        Err(SpatialDynamicsError::NewtonFailure {
            iterations: 1,
            sub_step,
            min_step: named,
            ..
        }) => assert_eq!((sub_step, named), (min_step, min_step)),
        other => panic!("{other:?}"),
    }
    let after: Vec<_> = (0..=4).map(|i| rod.node(i)).collect();
    assert_eq!(after, before);
    assert_eq!((rod.time(), rod.steps(), rod.cuts()), (0.0, 0, 0));
    // An audit that admits nothing: the step's round-off residual (not
    // exactly zero within a few steps of a large motion) is refused by
    // type, and the state stays at the last accepted step.
    let mut p = problem(tumbling_section(), 4, SpatialRoot::Free, 0.01);
    p.energy_tolerance = 1e-300;
    let mut rod = SpatialRod::new(p).unwrap();
    rod.set_state(&tumbling_state(4, 1.0, 0.5, Vector3::new(1.0, 0.0, 2.0)))
        .unwrap();
    let refused = (0..20).find_map(|_| {
        let before = (rod.node(4), rod.steps());
        match rod.step() {
            Ok(_) => None,
            Err(e) => Some((e, before)),
        }
    });
    match refused {
        Some((
            SpatialDynamicsError::EnergyBalance {
                residual, allowed, ..
            },
            before,
        )) => {
            assert!(residual.abs() > allowed);
            assert_eq!((rod.node(4), rod.steps()), before);
        }
        other => panic!("{other:?}"),
    }
}

/// Regression (issue 21): the tumbling rod at h = 0.05 s, ten times the
/// step of the flight above, made Newton diverge and the step was refused.
/// The step control cuts such a step into 2 or 4 sub-steps (about half the
/// steps here); every sub-step conserves exactly, so the drift bound is the
/// one of the uncut flight with `N` the number of sub-steps taken.
#[test]
fn a_tumbling_step_of_h_0_05_that_newton_cannot_take_whole_is_cut_and_conserves_to_round_off() {
    let d = tumble(60.0, 0.05, 0.0, 25);
    let cut = d.cuts.iter().filter(|c| **c > 0).count();
    println!(
        "h = 0.05 s, {} steps, {} cut ({} twice), {} sub-steps: |dE| = {:.2e} J (bound {:.2e}); \
         |dP| = {:.2e} (bound {:.2e}); |dL| = {:.2e} (bound {:.2e})",
        d.cuts.len(),
        cut,
        d.cuts.iter().filter(|c| **c > 1).count(),
        d.steps,
        d.energy,
        d.bounds.0,
        d.momentum,
        d.bounds.1,
        d.angular,
        d.bounds.2
    );
    assert!(
        cut > 0,
        "no step was cut: the case no longer exercises the control"
    );
    assert!(d.energy <= d.bounds.0, "energy drift {:e}", d.energy);
    assert!(d.momentum <= d.bounds.1, "momentum drift {:e}", d.momentum);
    assert!(
        d.angular <= d.bounds.2,
        "angular momentum drift {:e}",
        d.angular
    );
}

/// A step cut `k` times is `2^k` steps of `h / 2^k` from its start.
///
/// * Bit for bit: the first step from the tumbling state at h = 0.2, 0.4,
///   0.8 and 1.6 s (cut 3 to 7 times; at 0.1 s it is not cut) against `2^k` steps of a rod whose time step is the
///   sub-step, from the same state: the same computation, so the same
///   bits.
/// * Each cut step of the h = 0.05 s flight, replayed by such a rod from
///   its start state read back through `node`/`set_state` (which round
///   the rotation and the body angular velocity by an ulp or so): the two
///   solve the same equations from starts a few `eps` apart, and each
///   Newton solve stops within its tolerance `tol` of the root (the
///   increments to `tol` of the length scale `L_s`, the positions' largest
///   coordinate), so per sub-step of `h_s` the ends may differ by `tol
///   L_s` in position and `2 tol L_s / h_s` in velocity (`v_2 = 2 dx/h -
///   v_1`; the rotations' increments, to `tol`, give `2 tol / h_s` in
///   angular velocity), accumulated over the `2^k` sub-steps.
#[test]
fn a_cut_step_is_the_same_computation_as_steps_of_the_sub_step() {
    let n = 6;
    let start_state = tumbling_state(n, 1.2, 0.8, Vector3::new(1.5, 0.4, 2.5));
    for h in [0.2, 0.4, 0.8, 1.6] {
        let mut rod =
            SpatialRod::new(problem(tumbling_section(), n, SpatialRoot::Free, h)).unwrap();
        rod.set_state(&start_state).unwrap();
        let info = rod.step().unwrap();
        assert!(info.cuts > 0, "h = {h}: {info:?}");
        let sub = h / f64::from(info.sub_steps);
        let mut fine =
            SpatialRod::new(problem(tumbling_section(), n, SpatialRoot::Free, sub)).unwrap();
        fine.set_state(&start_state).unwrap();
        for _ in 0..info.sub_steps {
            assert_eq!(fine.step().unwrap().cuts, 0);
        }
        println!(
            "h = {h}: cut {} times, bit-identical to {} steps of {sub}",
            info.cuts, info.sub_steps
        );
        for i in 0..=n {
            assert_eq!(rod.node(i), fine.node(i), "h = {h}, node {i}");
        }
        assert_eq!(rod.energies(), fine.energies());
    }
    let h = 0.05;
    let tol = problem(tumbling_section(), n, SpatialRoot::Free, h).newton_tolerance;
    let mut rod = SpatialRod::new(problem(tumbling_section(), n, SpatialRoot::Free, h)).unwrap();
    rod.set_state(&start_state).unwrap();
    let mut replayed = 0;
    let mut worst = [0.0f64; 3];
    let mut ratio = 0.0f64;
    for _ in 0..40 {
        let start: Vec<_> = (0..=n).map(|i| rod.node(i)).collect();
        let info = rod.step().unwrap();
        if info.cuts == 0 {
            continue;
        }
        let sub = h / f64::from(info.sub_steps);
        let mut replay =
            SpatialRod::new(problem(tumbling_section(), n, SpatialRoot::Free, sub)).unwrap();
        replay.set_state(&start).unwrap();
        for _ in 0..info.sub_steps {
            assert_eq!(replay.step().unwrap().cuts, 0);
        }
        let reach = (0..=n).fold(1.0f64, |a, i| {
            a.max(
                rod.node(i)
                    .position
                    .iter()
                    .fold(0.0f64, |b, x| b.max(x.abs())),
            )
        });
        let k = f64::from(info.sub_steps);
        let bound = [
            k * tol * reach,
            k * 2.0 * tol * reach / sub,
            k * 2.0 * tol / sub,
        ];
        for i in 0..=n {
            let (a, b) = (rod.node(i), replay.node(i));
            let d = [
                diff(a.position, b.position),
                diff(a.velocity, b.velocity),
                diff(a.angular_velocity, b.angular_velocity),
            ];
            for c in 0..3 {
                worst[c] = worst[c].max(d[c]);
                ratio = ratio.max(d[c] / bound[c]);
            }
        }
        replayed += 1;
    }
    println!(
        "{replayed} cut steps replayed: largest differences {worst:?} (position, velocity, \
         angular velocity), at most {ratio:.2e} of their bounds"
    );
    assert!(replayed > 5);
    assert!(ratio <= 1.0, "{ratio}");
}

/// A step that cannot succeed at any sub-step (an absurd time step of
/// 1e4 s) is refused after `MAX_STEP_CUTS` cuts, naming the smallest
/// sub-step, with the state, time and step count unchanged.
#[test]
fn an_absurd_step_is_refused_after_the_cut_limit_with_the_state_unchanged() {
    let n = 6;
    let mut rod = SpatialRod::new(problem(tumbling_section(), n, SpatialRoot::Free, 1e4)).unwrap();
    rod.set_state(&tumbling_state(n, 1.2, 0.8, Vector3::new(1.5, 0.4, 2.5)))
        .unwrap();
    let before: Vec<_> = (0..=n).map(|i| rod.node(i)).collect();
    let e0 = rod.energies();
    let e = rod.step().unwrap_err();
    println!("{e}");
    let min_step = 1e4 / 1024.0;
    match e {
        SpatialDynamicsError::NewtonFailure {
            sub_step,
            min_step: named,
            ..
        }
        | SpatialDynamicsError::EnergyBalance {
            sub_step,
            min_step: named,
            ..
        }
        | SpatialDynamicsError::SingularTangent {
            sub_step,
            min_step: named,
            ..
        } => assert_eq!((sub_step, named), (min_step, min_step)),
        other => panic!("{other:?}"),
    }
    assert!(e.to_string().contains("minimum 9.766e0 s"), "{e}");
    let after: Vec<_> = (0..=n).map(|i| rod.node(i)).collect();
    assert_eq!(after, before);
    assert_eq!(rod.energies(), e0);
    assert_eq!((rod.time(), rod.steps(), rod.cuts()), (0.0, 0, 0));
}
