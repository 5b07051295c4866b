//! The spatial rod on the moving grid (`core::spatial::deploy`) against
//! oracles from outside its code:
//!
//! * straight deployment without load (a varying speed, a tip body): the
//!   rod stays straight and unstrained, every node at `X_i = i L / n` on
//!   the x axis, and its kinetic energy is the closed form `(rhoA L + m)
//!   V^2 / 2` of the rigid translation; released at full length it flies
//!   off with the momentum `(rhoA L + m) V e1` of the material and the tip
//!   body, kept exactly;
//! * planar in spatial: in-plane loads keep `z`, `qx`, `qy` exact zeros
//!   through a deployment, an abrupt stop, a second deployment to full
//!   length and a retraction to the stub; the deployed length is the
//!   planar `Simulation`'s bit for bit (the same drive), and the shape
//!   matches the planar core (the independent, separately validated code)
//!   to their discretization difference (measured, falling with the step);
//! * the energy balance out of the plane (gravity with a z component):
//!   deployment, abrupt stop, retraction to the stub, at a fine and a
//!   coarse step; every step's residual at the round-off of its terms
//!   (bound below), and with the length held the energy is conserved;
//! * free flight after release, with a tip body and gravity out of the
//!   plane: the linear momentum changes by exactly `h M g` per step
//!   (Newton's second law for the whole body), the angular momentum by
//!   exactly the moment of the weights about the midpoint positions, to
//!   round-off times the step count;
//! * a step that cannot succeed is refused with a typed error and the
//!   state put back.
//!
//! Round-off bounds: a step's balance is a sum of `O(n)` terms each known
//! to a few `eps` of its magnitude, and Newton stops at the relative
//! tolerance `1e-12` of the residual's terms, so a step's residual may be
//! up to `tol` times the energy scale; the bounds say which.

#[path = "common/counting_alloc.rs"]
mod counting_alloc;
#[path = "common/spatial_rod.rs"]
mod spatial_rod;

use counting_alloc::allocations;

use boomsim::core::spatial::{SpatialDeployment, SpatialDynamicsError};
use boomsim::core::{AtFullLength, Params, Simulation, TipParams};
use spatial_rod::{spatial, Rod};

const EPS: f64 = f64::EPSILON;

/// The shared compared rod (`tests/common/spatial_rod.rs`: rho I = 1e-8,
/// an acceleration limit of 1e4 m/s^2) with `gravity` in the plane.
fn params(elements: usize, h: f64, gravity: [f64; 2], at_full: AtFullLength) -> Params {
    let mut p = spatial_rod::params(&Rod {
        elements,
        time_step: h,
        rotary_inertia: 1e-8,
        max_acceleration: 1e4,
        at_full_length: at_full,
    });
    p.environment.gravity = gravity;
    p
}

/// The commanded speed at time `t` of the deploy / stop / deploy /
/// retract schedule.
fn schedule(t: f64) -> f64 {
    if t < 0.5 {
        0.5
    } else if t < 0.7 {
        0.0
    } else if t < 1.6 {
        0.5
    } else {
        -0.5
    }
}

const SCHEDULE_END: f64 = 3.4;

/// Largest node distance between the planar and the spatial runs of the
/// schedule at step `h` and the drive's `acceleration` limit, in the three
/// phases (first deployment; stop, second deployment and hold at full
/// length; retraction to the stub and hold there), and the largest |y|.
fn planar_against_spatial(h: f64, acceleration: f64) -> ([f64; 3], f64, [f64; 2]) {
    let n = 12;
    let mut p = params(n, h, [0.0, -1.0], AtFullLength::Hold);
    p.deployment.max_acceleration = acceleration;
    let mut planar = Simulation::new(p.clone()).unwrap();
    let mut rod = SpatialDeployment::new(spatial(&p, 0.0)).unwrap();
    let steps = (SCHEDULE_END / h).round() as usize;
    let mut phases = [0.0f64; 3];
    let mut amplitude = 0.0f64;
    let mut reached = [false; 2];
    for k in 0..steps {
        let t = k as f64 * h;
        let v = schedule(t);
        planar.set_commanded_speed(v).unwrap();
        rod.set_commanded_speed(v).unwrap();
        planar.step().unwrap();
        rod.step().unwrap();
        // The same drive (the planar core's, called): the same lengths.
        assert_eq!(
            rod.deployed_length(),
            planar.deployed_length(),
            "step {k}: the drives differ"
        );
        reached[0] |= rod.deployed_length() == 1.0;
        reached[1] |= rod.deployed_length() == 0.2;
        let q = planar.configuration().unwrap();
        let phase = usize::from(t >= 0.5) + usize::from(t >= 1.6);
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
            phases[phase] = phases[phase].max(d);
            amplitude = amplitude.max(s.position[1].abs());
        }
    }
    assert_eq!(
        reached,
        [true, true],
        "full length and the stub both reached"
    );
    let e = planar.snapshot().energy;
    (phases, amplitude, [e.total(), rod.energies().total()])
}

/// The two schemes share the drive, the grid, the translational kinetic
/// terms and the elements' strains in the plane; they differ in their
/// (both second-order) discrete gradients, in the rotary inertia (lumped
/// here with its transport on the nodal curvature, consistent in the planar core:
/// `rhoI = 1e-8` makes that part negligible) and in Newton's start. So
/// the difference must fall at second order in the step while the motion
/// is resolved: by 16 from 4 ms to 1 ms, more than 6 asserted (first order
/// would give 4; the impulsive start at 1e4 m/s^2 gives 7.7). Measured (acc 1e4 / 20 m/s^2): first deployment 1.3e-6,
/// 4.9e-7, 1.7e-7 m / 9.5e-7, 2.5e-7, 7.0e-8 m; stop, deployment, hold
/// 1.4e-4, 4.9e-5, 9.7e-6 m / 1.4e-5, 5.8e-6, 1.4e-6 m. The retraction to
/// the 0.2 m stub (energy pumped into the unresolved axial and shear modes
/// of 17 mm elements, the spaghetti problem's growth) is not matched at
/// these steps: 5.8e-3, 5.5e-3, 8.6e-4 m / 8.9e-4, 1.5e-3, 5.9e-4 m
/// against a sag of 0.16-0.18 m; it is checked for exact planarity and the
/// same drive only. Why: the energy on the stub at the end is not
/// converged at these steps in either model alone (planar 3.7, 6.4, 2.5 J,
/// spatial 4.7, 7.3, 2.8 J at h = 4, 2, 1 ms / planar 0.94, 1.50, 1.37 J
/// at 20 m/s^2, from 0.08 J in the hold at full length): the retraction
/// pumps the modes the step does not resolve. The retraction converging
/// at second order once the step resolves it:
/// `tests/spatial_deploy_retraction.rs`.
#[test]
fn in_plane_deployment_stays_in_the_plane_exactly_and_matches_the_planar_core() {
    for acceleration in [1e4, 20.0] {
        let runs: Vec<_> = [4e-3, 2e-3, 1e-3]
            .iter()
            .map(|&h| planar_against_spatial(h, acceleration))
            .collect();
        println!(
            "max_acceleration {acceleration}: planar vs spatial, largest node distance per phase \
             (deploy, stop/deploy/hold, retract/stub) at h = 4, 2, 1 ms: {:?}; largest |y| {:.4} m",
            runs.iter().map(|r| r.0).collect::<Vec<_>>(),
            runs[0].1
        );
        println!(
            "  energies at the end on the stub (planar, spatial) [J]: {:?}",
            runs.iter().map(|r| r.2).collect::<Vec<_>>()
        );
        assert!(runs[0].1 > 0.1, "the boom sags: {}", runs[0].1);
        for phase in 0..2 {
            let (coarse, fine) = (runs[0].0[phase], runs[2].0[phase]);
            assert!(
                coarse > 6.0 * fine && coarse < 1e-3 * runs[0].1,
                "phase {phase}: {coarse:e} at 4 ms, {fine:e} at 1 ms"
            );
        }
    }
}

/// The deploy / stop / deploy / retract schedule with `max_acceleration =
/// 1e4` (abrupt stops within a step), gravity out of the plane, a tip
/// body, at step `h`: the largest step residual over its scale (the largest of the
/// state's energy magnitude and the balance terms' magnitudes), the
/// largest |z|, and the largest energy change in a step with the length
/// held over the same scale.
fn out_of_plane_balance(h: f64, damping_time: f64) -> (f64, f64, f64, f64) {
    let n = 12;
    let mut p = params(n, h, [0.0, -1.0], AtFullLength::Hold);
    p.beam.damping_time = damping_time;
    let tip_mass = 0.1;
    p.tip = Some(TipParams {
        mass: tip_mass,
        inertia: [1e-4, 2e-4, 1e-4],
    });
    let gravity = [0.0, -1.0, 0.5];
    let mut rod = SpatialDeployment::new(spatial(&p, gravity[2])).unwrap();
    let steps = (SCHEDULE_END / h).round() as usize;
    let (mut worst, mut z, mut held) = (0.0f64, 0.0f64, 0.0f64);
    let (mut reached_stub, mut momentum_checks) = (false, 0);
    for k in 0..steps {
        rod.set_commanded_speed(schedule(k as f64 * h)).unwrap();
        let before = rod.energies();
        let (l1, v1) = (rod.deployed_length(), rod.applied_speed());
        let p1 = rod.linear_momentum();
        let info = rod.step().unwrap();
        let after = rod.energies();
        let l2 = rod.deployed_length();
        let inside = |l: f64| l > 0.2 && l < 1.0;
        if info.sub_steps == 1 && inside(l1) && inside(l2) {
            // The momentum balance of the whole rod, tip body included:
            // `P2 - P1 = h ((rhoA L_h + m) g + R)` (the kinetic terms'
            // columns sum to zero, the internal forces balance), to
            // round-off of the nodes' momentum terms.
            let p2 = rod.linear_momentum();
            let mass = 0.5 * (l1 + l2) + tip_mass;
            for c in 0..3 {
                let expected = h * (mass * gravity[c] + info.reaction.force[c]);
                let scale = p1[c]
                    .abs()
                    .max(p2[c].abs())
                    .max(expected.abs())
                    .max(h * mass);
                let off = (p2[c] - p1[c] - expected).abs();
                assert!(off <= 16.0 * (n as f64) * EPS * scale, "step {k}: {off:e}");
            }
            momentum_checks += 1;
        }
        let b = info.balance;
        let scale = spatial_rod::balance_scale(&b, &after);
        // The balance adds up: `change` is the energy's change.
        assert_eq!(b.change, after.total() - before.total());
        worst = worst.max(b.residual.abs() / scale);
        if l1 == rod.deployed_length() && v1 == 0.0 && rod.applied_speed() == 0.0 {
            assert_eq!(
                (b.grid_kinetic, b.grid_strain, b.grid_gravity),
                (0.0, 0.0, 0.0),
                "step {k}: no grid work with the length held"
            );
            held = held.max((after.total() - before.total()).abs() / scale);
        }
        reached_stub |= rod.deployed_length() == 0.2;
        for i in 0..rod.nodes() {
            z = z.max(rod.node(i).position[2].abs());
        }
    }
    assert!(reached_stub, "h = {h}: retracted to the stub");
    assert!(momentum_checks > steps / 2, "{momentum_checks} of {steps}");
    (worst, z, held, rod.dissipated_energy())
}

/// Newton stops at the relative tolerance `1e-12` of each row's terms, so
/// a step's balance closes to about that fraction of the energies it
/// moves; asserted: `1e-10` of the scale (measured below). With
/// Kelvin-Voigt damping (`eta = 1e-3` s) the dissipation is booked and the
/// balance closes as well (its Newton converges linearly, module docs of
/// `core::spatial::dynamics`, to the same tolerance).
#[test]
fn energy_balance_closes_every_step_out_of_the_plane_through_stops_and_retraction() {
    for (h, eta) in [(1e-3, 0.0), (1e-2, 0.0), (1e-3, 1e-3)] {
        let (worst, z, held, dissipated) = out_of_plane_balance(h, eta);
        println!(
            "h = {h}, eta = {eta}: largest step residual {worst:.2e} of its scale, held steps' \
             energy change {held:.2e}, largest |z| {z:.3} m, dissipated {dissipated:.3e} J"
        );
        assert!(z > 0.05, "out of the plane: {z}");
        assert!(worst < 1e-10, "h = {h}: residual {worst:e} of the scale");
        if eta == 0.0 {
            assert_eq!(dissipated, 0.0);
            assert!(
                held < 1e-10,
                "h = {h}: held energy change {held:e} of the scale"
            );
        } else {
            assert!(dissipated > 1e-3, "damped: {dissipated}");
        }
    }
}

/// Straight deployment without load (the planar `straight_deployment`
/// tests' oracle in 3-D): at a constant speed, with a tip body, the
/// unstrained rod moving with the phantom is the exact discrete solution:
/// the nodes on the grid `X_i = i L / n` of the x axis, and the kinetic
/// energy that of the rigid translation, `(rhoA L + m) V^2 / 2`; released
/// at full length at full speed, it flies on with the momentum `(rhoA L +
/// m) V e1` of the material and the body, kept exactly; until then the
/// guide's reaction is the momentum flux `rhoA V^2` of the material pushed
/// out along the guide (the tip body, at constant speed, needs no force),
/// with no force across and no moment. At a varying speed
/// the guide's push strains the rod axially (`N = -m dV/dt (L - x)`), but
/// it stays straight on the x axis without turning, exactly. Tolerances:
/// Newton stops at `1e-12` of each row's terms, to which the discrete
/// solution is found (measured: 1e-12 relative in `T` after 180 steps), so
/// `1e-10` relative for the energy and the momentum and `1e-12` m for
/// positions of a metre; the strain energy at `1e-18` of the kinetic
/// (strains at that level, squared).
#[test]
fn straight_deployment_is_exact_and_the_tip_body_flies_off_with_its_momentum_at_release() {
    let n = 12;
    for varying in [false, true] {
        let tip_mass = 0.3;
        let mut p = params(n, 2e-3, [0.0, 0.0], AtFullLength::Release);
        p.deployment.max_acceleration = 2.0;
        p.deployment.speed = 0.5;
        p.tip = Some(TipParams {
            mass: tip_mass,
            inertia: [1e-4, 2e-4, 3e-4],
        });
        let mut rod = SpatialDeployment::new(spatial(&p, 0.0)).unwrap();
        let mut released_at = None;
        let mut axial_error = 0.0f64;
        for k in 0..800 {
            let t = k as f64 * 2e-3;
            let v = if varying && t > 0.2 && t < 0.5 {
                0.1
            } else {
                0.5
            };
            rod.set_commanded_speed(v).unwrap();
            let info = rod.step().unwrap();
            if info.released {
                released_at = Some(k);
            }
            for i in 0..=n {
                let s = rod.node(i);
                assert_eq!((s.position[1], s.position[2]), (0.0, 0.0));
                assert_eq!(s.rotation, [1.0, 0.0, 0.0, 0.0]);
            }
            if varying {
                continue;
            }
            if !rod.released() {
                // The guide pushes the material out: the momentum flux
                // `rhoA V^2` along the guide, nothing across, no moment.
                // (The nodes are on the grid to the 1e-12 m asserted below,
                // so the axial force is known to `EA 2e-12 / l`; measured:
                // 3.5e-10 N.)
                let r = info.reaction;
                let bound = 1e4 * 2e-12 * n as f64;
                axial_error = axial_error.max((r.force[0] - 0.25).abs());
                assert!((r.force[0] - 0.25).abs() <= bound, "step {k}: {r:?}");
                assert_eq!((r.force[1], r.force[2]), (0.0, 0.0), "step {k}");
                assert!(r.moment.iter().all(|m| m.abs() <= 1e-12), "step {k}: {r:?}");
            }
            let (length, speed) = (rod.deployed_length(), rod.applied_speed());
            let e = rod.energies();
            let speed = if rod.released() { 0.5 } else { speed };
            let closed = 0.5 * (length + tip_mass) * speed * speed;
            assert!(
                (e.kinetic - closed).abs() <= 1e-10 * closed,
                "step {k}: T = {} against {closed}",
                e.kinetic
            );
            assert!(e.strain <= 1e-18 * closed, "step {k}: strain {}", e.strain);
            let offset = rod.node(0).position[0];
            for i in 0..=n {
                let x = offset + length * i as f64 / n as f64;
                let got = rod.node(i).position[0];
                assert!(
                    (got - x).abs() <= 1e-12,
                    "step {k} node {i}: {got} against {x}"
                );
            }
            if rod.released() {
                let momentum = rod.linear_momentum();
                let closed = (length + tip_mass) * 0.5;
                assert!(
                    (momentum[0] - closed).abs() <= 1e-10 * closed,
                    "{momentum:?}"
                );
                assert_eq!((momentum[1], momentum[2]), (0.0, 0.0));
                let tip = rod.tip_velocity();
                assert!((tip[0] - 0.5).abs() <= 1e-10, "{tip:?}");
            }
        }
        assert!(released_at.is_some(), "released at full length");
        if !varying {
            println!("reaction's axial force off rhoA V^2 by at most {axial_error:.2e} N");
        }
    }
}

/// A rod with a tip body deployed at constant speed under gravity out of
/// the plane, released at full length, then 400 steps of free flight.
fn released_rod(h: f64, max_newton_iterations: u32) -> SpatialDeployment {
    let mut p = params(8, h, [0.0, -1.0], AtFullLength::Release);
    p.deployment.speed = 0.5;
    p.solver.max_newton_iterations = max_newton_iterations;
    p.tip = Some(TipParams {
        mass: 0.2,
        inertia: [1e-4, 2e-4, 3e-4],
    });
    SpatialDeployment::new(spatial(&p, 0.7)).unwrap()
}

/// Free flight after release (Newton's laws for the whole body, tip body
/// included): per step the linear momentum changes by exactly `h sum F_i`
/// (the nodal weights, `(rhoA L + m) g` in all) and the angular momentum by
/// exactly `h sum rbar_i x F_i` (the weights' moment about the midpoint
/// positions), to round-off: the internal forces balance to round-off by
/// construction, so each step's error is a few `eps` of the 9 nodes'
/// momentum terms (`p1`, `h b`), here bounded by `N * 9 * 16 eps * S`, `S`
/// the largest momentum term; for the angular momentum the moment
/// balance also carries Newton's residual of the rotations (relative
/// `1e-12` of the moments), bounded by `N * 1e-12 * S_L`.
#[test]
fn free_flight_after_release_keeps_both_momentum_balances_exactly() {
    let h = 2e-3;
    let mut rod = released_rod(h, 25);
    while !rod.released() {
        rod.set_commanded_speed(0.5).unwrap();
        rod.step().unwrap();
    }
    let nodes = rod.nodes();
    let weights: Vec<[f64; 3]> = (0..nodes).map(|i| rod.nodal_weight(i)).collect();
    let total: [f64; 3] = std::array::from_fn(|k| weights.iter().map(|w| w[k]).sum());
    let mass = rod.deployed_length() + 0.2;
    for (k, g) in [0.0, -1.0, 0.7].iter().enumerate() {
        assert!((total[k] - mass * g).abs() <= 1e-14, "{total:?}");
    }
    let (mut dp, mut dl) = ([0.0f64; 3], [0.0f64; 3]);
    let (mut p_scale, mut l_scale) = (0.0f64, 0.0f64);
    let steps = 400;
    for _ in 0..steps {
        let (p1, l1) = (rod.linear_momentum(), rod.angular_momentum());
        let r1: Vec<[f64; 3]> = (0..nodes).map(|i| rod.node(i).position).collect();
        rod.step().unwrap();
        let (p2, l2) = (rod.linear_momentum(), rod.angular_momentum());
        let mut torque = [0.0; 3];
        for (i, f) in weights.iter().enumerate() {
            let r2 = rod.node(i).position;
            let rbar: [f64; 3] = std::array::from_fn(|k| 0.5 * (r1[i][k] + r2[k]));
            let m = [
                rbar[1] * f[2] - rbar[2] * f[1],
                rbar[2] * f[0] - rbar[0] * f[2],
                rbar[0] * f[1] - rbar[1] * f[0],
            ];
            for k in 0..3 {
                torque[k] += m[k];
            }
        }
        for k in 0..3 {
            dp[k] += p2[k] - p1[k] - h * total[k];
            dl[k] += l2[k] - l1[k] - h * torque[k];
            p_scale = p_scale.max(p2[k].abs()).max((h * total[k]).abs());
            l_scale = l_scale.max(l2[k].abs()).max((h * torque[k]).abs());
        }
    }
    let p_bound = steps as f64 * 9.0 * 16.0 * EPS * p_scale;
    let l_bound = steps as f64 * 1e-12 * l_scale;
    println!(
        "free flight, {steps} steps: linear momentum balance off by {dp:?} (bound {p_bound:.1e}), \
         angular by {dl:?} (bound {l_bound:.1e}); tip at {:?}",
        rod.node(nodes - 1).position
    );
    for k in 0..3 {
        assert!(dp[k].abs() <= p_bound, "{dp:?} > {p_bound:e}");
        assert!(dl[k].abs() <= l_bound, "{dl:?} > {l_bound:e}");
    }
}

/// A step that cannot converge (one Newton iteration allowed) is cut down
/// to `min_time_step`, then refused with the typed Newton failure, and the
/// state, length, speed, time and energies are put back bit for bit.
#[test]
fn a_step_that_cannot_converge_is_refused_with_the_state_put_back() {
    let mut rod = released_rod(2e-3, 25);
    for _ in 0..20 {
        rod.step().unwrap();
    }
    let mut p = rod.problem().clone();
    p.max_newton_iterations = 1;
    p.min_time_step = p.time_step / 8.0;
    let mut stiff = SpatialDeployment::new(p).unwrap();
    for _ in 0..20 {
        // (One iteration converges nothing: every step is refused.)
        assert!(stiff.step().is_err());
    }
    let nodes: Vec<_> = (0..stiff.nodes()).map(|i| stiff.node(i)).collect();
    let before = (
        stiff.deployed_length(),
        stiff.applied_speed(),
        stiff.time(),
        stiff.energies(),
    );
    match stiff.step() {
        Err(SpatialDynamicsError::NewtonFailure {
            sub_step, min_step, ..
        }) => {
            assert!(
                sub_step >= min_step && sub_step < 2.0 * min_step,
                "{sub_step} {min_step}"
            );
        }
        other => panic!("expected a Newton failure, got {other:?}"),
    }
    let after = (
        stiff.deployed_length(),
        stiff.applied_speed(),
        stiff.time(),
        stiff.energies(),
    );
    assert_eq!(before, after);
    for (i, s) in nodes.iter().enumerate() {
        assert_eq!(*s, stiff.node(i), "node {i}");
    }
    assert_eq!(stiff.steps(), 0);
}

/// The deploying step allocates nothing (all storage is allocated in
/// `SpatialDeployment::new`): counted on this thread over steps of
/// deployment (also with Kelvin-Voigt damping), the release, free flight,
/// and a refused step.
#[test]
fn the_deploying_step_allocates_nothing() {
    let mut rod = released_rod(2e-3, 25);
    let mut refused = {
        let mut p = rod.problem().clone();
        p.max_newton_iterations = 1;
        p.min_time_step = p.time_step / 4.0;
        SpatialDeployment::new(p).unwrap()
    };
    let mut damped = {
        let mut p = rod.problem().clone();
        p.damping_time = 1e-3;
        SpatialDeployment::new(p).unwrap()
    };
    let start = allocations();
    for _ in 0..50 {
        damped.step().unwrap();
    }
    let mut released = false;
    for _ in 0..600 {
        rod.set_commanded_speed(0.5).unwrap();
        released |= rod.step().unwrap().released;
    }
    assert!(refused.step().is_err());
    let counted = allocations() - start;
    assert!(released && rod.released());
    assert_eq!(counted, 0, "allocations in the steps");
}

/// Regression (found while writing this file): the Kelvin-Voigt damping
/// took both states' strains on the midpoint grid, so it saw the grid's
/// stretch of an unstrained deploying rod as a strain rate and dissipated
/// `eta EA V^2 / L` (5 W here: about 1 J in the first 0.2 s). The material
/// strain rate is that of each state on its own grid: a straight rod
/// deploying at constant speed is not strained, so nothing may be damped
/// (bound: strains at the Newton level 1e-12, squared, times `eta EA L /
/// h` per step), and the balance still closes.
#[test]
fn damping_does_not_see_the_grid_stretch_of_a_straight_deploying_rod() {
    let h = 2e-3;
    let mut p = params(12, h, [0.0, 0.0], AtFullLength::Hold);
    p.deployment.speed = 0.5;
    p.beam.damping_time = 1e-3;
    p.tip = Some(TipParams {
        mass: 0.3,
        inertia: [1e-4, 2e-4, 3e-4],
    });
    let mut rod = SpatialDeployment::new(spatial(&p, 0.0)).unwrap();
    let mut worst = 0.0f64;
    for _ in 0..200 {
        rod.set_commanded_speed(0.5).unwrap();
        let info = rod.step().unwrap();
        worst = worst.max(info.balance.residual.abs());
    }
    let dissipated = rod.dissipated_energy();
    println!(
        "straight damped deployment: dissipated {dissipated:.2e} J, worst residual {worst:.2e} J"
    );
    assert!(rod.deployed_length() > 0.6);
    assert!(
        dissipated <= 200.0 * 1e-3 * 1e4 * 1.0 / h * 1e-24,
        "{dissipated:e} J"
    );
    assert!(worst <= 1e-12, "{worst:e} J");
}

/// The tangent is exact, the translations' transport terms included (the
/// rotary transport's are left out of it, module docs of
/// `core::spatial::deploy`, (R4)-(R6): a relative error of the order of
/// `rhoI`, 1e-8 here, below what this sees): while deploying and
/// retracting out of the plane, Newton's scaled residual falls faster
/// than linearly, `r_{k+1} <= max(r_k^1.5, tol)` (`tol = 1e-12`, about
/// where the round-off floor of the scaled residual lies, 2e-14 to 5e-14
/// measured) for every residual above `1e-11` (a tangent off by a relative
/// `delta` converges linearly at the rate `delta`: the kinetic tangent's
/// `M2^T` term with its sign flipped fails here at the third step).
#[test]
fn newton_converges_superlinearly_on_the_moving_grid() {
    let mut checked = 0;
    let h = 1e-3;
    let mut p = params(12, h, [0.0, -1.0], AtFullLength::Hold);
    p.deployment.max_acceleration = 20.0;
    let mut rod = SpatialDeployment::new(spatial(&p, 0.5)).unwrap();
    let steps = (1.4 / h) as usize;
    for k in 0..steps {
        let v = if k < steps / 2 { 0.5 } else { -0.5 };
        rod.set_commanded_speed(v).unwrap();
        let info = rod.step().unwrap();
        let r = info.residual_history;
        for w in r.windows(2) {
            if w[0] > 1e-11 && w[1] > 0.0 {
                assert!(w[1] <= w[0].powf(1.5).max(1e-12), "step {k}: {r:?}");
                checked += 1;
            }
        }
    }
    assert!(checked > 1400, "{checked}");
}
