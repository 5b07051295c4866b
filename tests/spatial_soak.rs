//! The spatial rod in the regimes a user's run lives in, out of the plane,
//! against conservation laws (oracles from outside the solver):
//!
//! * **jogging** (random speed commands within the limits, seeded, one
//!   every 0.05-0.5 s, holds among them) with gravity of three components
//!   and a tip body, the drive's acceleration limit high enough that every
//!   change of command is an abrupt stop or reversal within a step: the rod
//!   deploys to full length, reverses, retracts to the stub and holds, bent
//!   in both planes and twisted; every step's energy balance closes to the
//!   round-off of its terms, at a fine step and at a coarse one (ten times
//!   larger), and with the length held the energy is conserved;
//! * **a long hold with the root clamped**: 20 minutes of simulated time
//!   at a coarse step (two hours in the ignored long version) (a bent, twisted rod swinging under three-component
//!   gravity), the energy drift within round-off times the step count;
//! * **the tip body's momentum at release**: a rod with a tip body, bent
//!   and swinging out of the plane, released at full length: over the
//!   release step the linear momentum of rod and body changes by the
//!   weights' impulse plus the clamp's last impulse (the reported
//!   reaction), and afterwards, in the freely falling frame (`P - t M g`,
//!   and `L` less the weights' moment), both momenta are constant to
//!   round-off.
//!
//! Round-off bounds as in `tests/spatial_deploy.rs` and
//! `tests/spatial_dynamics.rs`: Newton stops at the relative tolerance
//! `1e-12` of each row's terms, so a step's balance closes to about that
//! fraction of the energies it moves (asserted: `1e-10` of the scale, the
//! largest of the state's energy magnitudes and the balance's terms); the
//! energy of a conserving step drifts by a few `eps` of each of its
//! `6 (n + 1)` nodal terms per step, `N 6 (n + 1) eps S` after `N` steps,
//! `S` the sum of the energy's term magnitudes. Each test keeps under about a
//! minute on one core at the test profile's opt-level 2; the simulated
//! time covered is in each test's doc.

#[path = "common/spatial_rod.rs"]
mod spatial_rod;
#[path = "common/xorshift.rs"]
mod xorshift;

use boomsim::core::spatial::{
    SpatialDeployment, SpatialDynamicsProblem, SpatialNodeState, SpatialRod, SpatialRoot,
    SpatialSection,
};
use boomsim::core::{AtFullLength, Params, TipParams};
use nalgebra::{UnitQuaternion, Vector3};
use spatial_rod::{spatial, Rod};
use xorshift::Xorshift64;

const EPS: f64 = f64::EPSILON;

/// The shared compared rod (`tests/common/spatial_rod.rs`: EA = GA = 1e4,
/// EI_z = 1, EI_y = 0.5, GJ = 0.3, rhoA = 1, travel 0.2-1.0 m at up to
/// 0.5 m/s) with rho I = 1e-6 and a drive limited to `acceleration`.
fn params(h: f64, acceleration: f64, at_full: AtFullLength) -> Params {
    spatial_rod::params(&Rod {
        elements: 12,
        time_step: h,
        rotary_inertia: 1e-6,
        max_acceleration: acceleration,
        at_full_length: at_full,
    })
}

/// The largest twist rate `|K_1|` over the elements [rad/m]: the relative
/// rotation's component along the section axis, per length.
fn largest_twist(rod: &SpatialDeployment) -> f64 {
    let n = rod.nodes() - 1;
    let l = rod.deployed_length() / n as f64;
    let quat = |i: usize| {
        let [w, x, y, z] = rod.node(i).rotation;
        UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(w, x, y, z))
    };
    (0..n)
        .map(|e| ((quat(e).inverse() * quat(e + 1)).scaled_axis()[0] / l).abs())
        .fold(0.0, f64::max)
}

/// What a jogging run measured.
#[derive(Debug)]
struct Jog {
    /// The largest step residual over its scale.
    worst: f64,
    /// The largest energy change of a step with the length held, over the
    /// same scale.
    held: f64,
    /// Steps with the length held.
    held_steps: usize,
    /// Changes of the sign of the applied speed (reversals, through a stop
    /// within a step).
    reversals: usize,
    shortest: f64,
    longest: f64,
    /// The largest |z| of a node [m] and twist rate [rad/m].
    z: f64,
    twist: f64,
    /// The most Newton iterations of a step, and the steps cut.
    iterations: u32,
    cuts: u64,
}

/// `seconds` of jogging at step `h`: out at full speed for the first
/// 1.5 s (to full length), in at full speed for the last 2 s (to the
/// stub), and between them a command every 0.05-0.5 s, uniform in the
/// speed limits, one in five a stop held until the next.
fn jog(h: f64, seconds: f64, seed: u64) -> Jog {
    let mut p = params(h, 1e4, AtFullLength::Hold);
    p.tip = Some(TipParams {
        mass: 0.1,
        inertia: [1e-4, 2e-4, 1e-4],
    });
    let gravity = [0.3, -1.0, 0.6];
    p.environment.gravity = [gravity[0], gravity[1]];
    let max_speed = p.deployment.max_speed;
    let mut rod = SpatialDeployment::new(spatial(&p, gravity[2])).unwrap();
    let mut random = Xorshift64::new(seed);
    let steps = (seconds / h).round() as usize;
    let mut next_command = 0.0;
    let mut jog = Jog {
        worst: 0.0,
        held: 0.0,
        held_steps: 0,
        reversals: 0,
        shortest: f64::INFINITY,
        longest: 0.0,
        z: 0.0,
        twist: 0.0,
        iterations: 0,
        cuts: 0,
    };
    let mut last_sign = 0.0;
    for k in 0..steps {
        let t = k as f64 * h;
        if t < 1.5 {
            rod.set_commanded_speed(max_speed).unwrap();
        } else if t >= seconds - 2.0 {
            rod.set_commanded_speed(-max_speed).unwrap();
        } else if t >= next_command {
            let v = if random.uniform() < 0.2 {
                0.0
            } else {
                max_speed * (2.0 * random.uniform() - 1.0)
            };
            rod.set_commanded_speed(v).unwrap();
            next_command = t + 0.05 + 0.45 * random.uniform();
        }
        let before = rod.energies();
        let (l1, v1) = (rod.deployed_length(), rod.applied_speed());
        let info = rod
            .step()
            .unwrap_or_else(|e| panic!("h = {h}, step {k} (t = {t:.3} s): {e}"));
        let after = rod.energies();
        let b = info.balance;
        let scale = spatial_rod::balance_scale(&b, &after);
        assert_eq!(b.change, after.total() - before.total(), "step {k}");
        jog.worst = jog.worst.max(b.residual.abs() / scale);
        if l1 == rod.deployed_length() && v1 == 0.0 && rod.applied_speed() == 0.0 {
            jog.held = jog.held.max((after.total() - before.total()).abs() / scale);
            jog.held_steps += 1;
        }
        let v = rod.applied_speed();
        if v != 0.0 {
            if v.signum() == -last_sign {
                jog.reversals += 1;
            }
            last_sign = v.signum();
        }
        jog.iterations = jog.iterations.max(info.newton_iterations);
        jog.shortest = jog.shortest.min(rod.deployed_length());
        jog.longest = jog.longest.max(rod.deployed_length());
        for i in 0..rod.nodes() {
            jog.z = jog.z.max(rod.node(i).position[2].abs());
        }
        if k % 10 == 0 {
            jog.twist = jog.twist.max(largest_twist(&rod));
        }
    }
    jog.cuts = rod.cuts();
    jog
}

fn assert_jog(h: f64, seconds: f64, jog: &Jog) {
    println!("h = {h} s, {seconds} s simulated: {jog:?}");
    // It went through the whole travel, reversing.
    assert!(
        jog.shortest == 0.2 && jog.longest == 1.0,
        "{} {}",
        jog.shortest,
        jog.longest
    );
    assert!(jog.reversals >= 10, "{}", jog.reversals);
    assert!(jog.held_steps > 0);
    // Out of the plane, bent and twisted.
    assert!(jog.z > 0.05, "{}", jog.z);
    assert!(jog.twist > 1e-4, "{}", jog.twist);
    assert!(jog.worst < 1e-10, "residual {:e} of the scale", jog.worst);
    assert!(jog.held < 1e-10, "held energy change {:e}", jog.held);
}

/// 20 s of jogging at h = 1 ms (20,000 steps).
#[test]
fn jogging_out_of_the_plane_closes_the_energy_balance_every_step() {
    let (h, seconds) = (1e-3, 20.0);
    let jog = jog(h, seconds, 0x2545_f491_4f6c_dd1d);
    assert_jog(h, seconds, &jog);
}

/// Coarse steps: 30 s of jogging at h = 10 ms (3,000 steps), ten times
/// the fine step.
#[test]
fn jogging_out_of_the_plane_at_a_coarse_step_closes_the_energy_balance_every_step() {
    let (h, seconds) = (1e-2, 30.0);
    let jog = jog(h, seconds, 0x9e37_79b9_7f4a_7c15);
    assert_jog(h, seconds, &jog);
}

/// The long coarse version: 200 s at h = 10 ms (20,000 steps). Measured
/// (with the commands drawn from the start, before the full-speed ends
/// were added): the balance closes every step (3.0e-13 of the scale), but
/// the step control cut 41,293 times in 20,000 steps and a step took up
/// to 539 Newton iterations, 523 s on the shared machine: the twist rate
/// reached 56 rad/m on the stub, a torsional mode (`GJ = 0.3`, `rho J =
/// 2e-6`: `omega h` in the hundreds on 17 mm elements) the step does not
/// resolve, pumped by the moving grid, as the issue says of the planar
/// axial mode; the dissipative scheme is not in the spatial model yet.
#[test]
#[ignore = "long: 20,000 coarse steps that the step control cuts 41,293 times (about 9 minutes); run with --ignored"]
fn jogging_out_of_the_plane_at_a_coarse_step_for_200_s_closes_the_energy_balance_every_step() {
    let (h, seconds) = (1e-2, 200.0);
    let jog = jog(h, seconds, 0x9e37_79b9_7f4a_7c15);
    assert_jog(h, seconds, &jog);
}

fn node(position: Vector3<f64>, rotation: UnitQuaternion<f64>) -> SpatialNodeState {
    SpatialNodeState {
        position: position.into(),
        rotation: [rotation.w, rotation.i, rotation.j, rotation.k],
        velocity: [0.0; 3],
        angular_velocity: [0.0; 3],
    }
}

/// A clamped rod (4 elements, h = 50 ms) of
/// the section of `tests/spatial_dynamics.rs`'s tumbling rod, started
/// bent in both planes and twisted (an arc of curvature 0.8 about z, a
/// turn of 0.6 rad/m about y and a twist of 1 rad/m) and thrown out of
/// its plane, swinging under gravity of three components. The step is
/// coarse: `omega h` of the first axial mode about 2.5, of the bending
/// modes up to 1. The energy is conserved by the scheme with the root
/// clamped and the length held, so its drift is round-off: at most `N 6
/// (n + 1) eps S` (module docs).
fn clamped_hold(steps: u64) {
    let (n, h) = (4usize, 5e-2);
    let section = SpatialSection {
        axial: 1e3,
        shear_y: 5e2,
        shear_z: 4e2,
        torsion: 1.0,
        bending_y: 2.0,
        bending_z: 1.5,
    };
    let problem = SpatialDynamicsProblem {
        section,
        mass_per_length: 1.0,
        rotary_inertia_per_length: [2e-3, 1e-3, 1e-3],
        length: 1.0,
        elements: n,
        root: SpatialRoot::Clamped,
        gravity: [1.0, -9.81, 2.0],
        damping_time: 0.0,
        time_step: h,
        newton_tolerance: 1e-12,
        max_newton_iterations: 25,
        energy_tolerance: 1e-9,
    };
    let mut rod = SpatialRod::new(problem).unwrap();
    // The bent, twisted shape: integrate the rotation field exactly per
    // element (a constant curvature vector), the centroid along it.
    let curvature = Vector3::new(1.0, 0.6, 0.8);
    let l = 1.0 / n as f64;
    let mut rotation = UnitQuaternion::identity();
    let mut position = Vector3::zeros();
    let mut state = vec![node(position, rotation)];
    for i in 1..=n {
        let half = rotation * UnitQuaternion::from_scaled_axis(curvature * (0.5 * l));
        position += half * Vector3::x() * l;
        rotation *= UnitQuaternion::from_scaled_axis(curvature * l);
        let mut st = node(position, rotation);
        let s = i as f64 * l;
        st.velocity = [0.0, 0.5 * s * s, 3.0 * s * s];
        st.angular_velocity = [4.0 * s, -6.0 * s, 1.0 * s];
        state.push(st);
    }
    rod.set_state(&state).unwrap();
    let e0 = rod.energies();
    let (mut drift, mut scale) = (0.0f64, 0.0f64);
    let (mut tip_z, mut iterations) = (0.0f64, 0u32);
    for _ in 0..steps {
        let info = rod.step().unwrap();
        iterations = iterations.max(info.newton_iterations);
        let e = rod.energies();
        drift = drift.max((e.total() - e0.total()).abs());
        scale = scale.max(e.kinetic + e.strain + e.gravity.abs());
        tip_z = tip_z.max(rod.node(n).position[2].abs());
    }
    let bound = steps as f64 * 6.0 * (n + 1) as f64 * EPS * scale;
    println!(
        "clamped hold, {steps} steps of {h} s ({:.1} h simulated): |dE| up to {drift:.2e} J \
         (bound {bound:.2e}, E0 = {:.4} J, scale {scale:.3} J), tip |z| up to {tip_z:.3} m, \
         at most {iterations} Newton iterations",
        steps as f64 * h / 3600.0,
        e0.total()
    );
    assert!(tip_z > 0.2, "the motion is large: {tip_z}");
    assert!(drift <= bound, "{drift:e} > {bound:e}");
}

/// 20 minutes simulated (24,000 steps; about a minute on the shared
/// machine). Measured at 30,000 steps: |dE| up to 9.2e-12 J against the
/// bound 2.4e-9 J (E = 3.42 J, at most 43 Newton iterations a step).
#[test]
fn a_clamped_bent_and_twisted_rod_held_for_20_minutes_keeps_its_energy_to_round_off() {
    clamped_hold(24_000);
}

/// The long version: two hours simulated (144,000 steps, about 5 minutes;
/// `cargo test --test spatial_soak -- --ignored`).
#[test]
#[ignore = "long: 144,000 steps; run with --ignored"]
fn a_clamped_bent_and_twisted_rod_held_for_two_hours_keeps_its_energy_to_round_off() {
    clamped_hold(144_000);
}

fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

/// A rod with a tip body (0.2 kg, `J = [1e-4, 2e-4, 3e-4]` kg m^2)
/// deployed from 0.5 m at 0.5 m/s under gravity out of the plane (`[0.2,
/// -1, 0.7]` m/s^2), bent and swinging, released on arriving at full
/// length (t = 1 s, 500 steps of 2 ms), then 1,000 steps (2 s) of free
/// flight. Newton's laws for rod and body together:
///
/// * over every clamped step and the release step, `P2 - P1 = h ((rhoA
///   L_h + m) g + R)`, `R` the clamp's reaction averaged over the step
///   (its impulse `h R` the clamp's last on the release step);
/// * in flight `P2 - P1 = h (rhoA L + m) g` and `L2 - L1 = h sum rbar_i x
///   W_i` (the weights `W_i` and their moment about the midpoint
///   positions), so `P - t M g` and `L` less the weights' angular impulse
///   are constant.
///
/// Bounds: each step's linear balance to `16 n eps` of its largest term
/// (as `tests/spatial_deploy.rs`); accumulated over the flight, `N 9 16
/// eps S` for `P`; for `L` also Newton's residual of the rotations,
/// relative `1e-12` of the moments per step, `N 1e-12 S_L`.
#[test]
fn the_tip_body_flies_off_with_the_momentum_of_the_bent_rod_and_the_clamps_last_impulse() {
    let h = 2e-3;
    let mut p = params(h, 1e4, AtFullLength::Release);
    p.deployment.speed = 0.5;
    let tip_mass = 0.2;
    p.tip = Some(TipParams {
        mass: tip_mass,
        inertia: [1e-4, 2e-4, 3e-4],
    });
    let g = [0.2, -1.0, 0.7];
    p.environment.gravity = [g[0], g[1]];
    let n = p.solver.elements;
    let mut rod = SpatialDeployment::new(spatial(&p, g[2])).unwrap();
    let mut worst_clamped = 0.0f64;
    let mut release = None;
    for k in 0..600 {
        let (p1, l1) = (rod.linear_momentum(), rod.deployed_length());
        let info = rod.step().unwrap();
        let (p2, l2) = (rod.linear_momentum(), rod.deployed_length());
        let mass = 0.5 * (l1 + l2) + tip_mass;
        for c in 0..3 {
            let expected = h * (mass * g[c] + info.reaction.force[c]);
            let scale = p1[c]
                .abs()
                .max(p2[c].abs())
                .max(expected.abs())
                .max(h * mass);
            let off = (p2[c] - p1[c] - expected).abs() / scale;
            worst_clamped = worst_clamped.max(off);
        }
        if info.released {
            release = Some((k, p1, p2, info.reaction));
            break;
        }
    }
    let (k, before, after, reaction) = release.expect("released at full length");
    println!(
        "released in step {k}: P before {before:?}, after {after:?} (the clamp's last impulse \
         h R = {:?}); worst clamped balance {worst_clamped:.2e} of its scale",
        reaction.force.map(|f| h * f)
    );
    assert!(worst_clamped <= 16.0 * n as f64 * EPS, "{worst_clamped:e}");
    // The rod carried a bend out of the plane into the flight.
    let tip = rod.node(n);
    assert!(tip.position[2].abs() > 1e-3, "{:?}", tip.position);
    assert!(largest_twist(&rod) > 0.0);

    let nodes = rod.nodes();
    let weights: Vec<[f64; 3]> = (0..nodes).map(|i| rod.nodal_weight(i)).collect();
    let total: [f64; 3] = std::array::from_fn(|c| weights.iter().map(|w| w[c]).sum());
    let (p0, l0) = (rod.linear_momentum(), rod.angular_momentum());
    let (mut impulse, mut angular_impulse) = ([0.0f64; 3], [0.0f64; 3]);
    let (mut p_scale, mut l_scale) = (0.0f64, 0.0f64);
    let steps = 1000;
    for _ in 0..steps {
        let r1: Vec<[f64; 3]> = (0..nodes).map(|i| rod.node(i).position).collect();
        let info = rod.step().unwrap();
        assert_eq!(info.reaction.force, [0.0; 3], "no clamp after release");
        for (i, w) in weights.iter().enumerate() {
            let r2 = rod.node(i).position;
            let rbar: [f64; 3] = std::array::from_fn(|c| 0.5 * (r1[i][c] + r2[c]));
            let m = cross(rbar, *w);
            for c in 0..3 {
                angular_impulse[c] += h * m[c];
            }
        }
        let (pn, ln) = (rod.linear_momentum(), rod.angular_momentum());
        for c in 0..3 {
            impulse[c] += h * total[c];
            p_scale = p_scale.max(pn[c].abs()).max((h * total[c]).abs());
            l_scale = l_scale
                .max(ln[c].abs())
                .max(angular_impulse[c].abs() / steps as f64);
        }
    }
    let (pn, ln) = (rod.linear_momentum(), rod.angular_momentum());
    let dp: [f64; 3] = std::array::from_fn(|c| pn[c] - impulse[c] - p0[c]);
    let dl: [f64; 3] = std::array::from_fn(|c| ln[c] - angular_impulse[c] - l0[c]);
    let p_bound = steps as f64 * 9.0 * 16.0 * EPS * p_scale;
    let l_bound = steps as f64 * 1e-12 * l_scale;
    println!(
        "{steps} steps of flight: P - t M g moved by {dp:?} (bound {p_bound:.1e}), L less the \
         weights' angular impulse by {dl:?} (bound {l_bound:.1e}); tip at {:?}",
        rod.node(n).position
    );
    for c in 0..3 {
        assert!(dp[c].abs() <= p_bound, "{dp:?} > {p_bound:e}");
        assert!(dl[c].abs() <= l_bound, "{dl:?} > {l_bound:e}");
    }
}
