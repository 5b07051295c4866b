//! `solver.high_frequency_dissipation = chi` in the spatial model
//! (`core::spatial::deploy`, "The high-frequency dissipation"): the
//! spectral radius per mode, the momenta in free flight, the held stub and
//! the random-command soak of issue 21, and the step's allocations.
//!
//! Oracles, from outside the solver:
//! * one clamped element held at its length, no gravity: its tip moving
//!   along the axis is exactly the linear oscillator `m u'' + k u = 0`, `m =
//!   rhoA l/3` (the free node's consistent mass), `k = EA/l`, on which the
//!   step is the theta method, `theta = (1 + chi)/2`; its tip twisting is
//!   the oscillator `J psi'' + k psi = 0`, `J = rho J l/2` (the lumped
//!   share), `k = GJ/l`, on which the step (the stress term and the nodal
//!   rigid body's velocity term, (X6)) is the theta method too. The
//!   amplification matrix of a step, measured from three consecutive
//!   states, has the spectral radius the closed form written here gives,
//!   at three `omega h` each (without the rotations' velocity term the
//!   torsional mode was the midpoint rule's with the stress term's damping,
//!   `|lambda| -> 1` for large `omega h`: 0.99875 at 80 at `chi = 1`);
//! * free flight of a bent, twisted, tumbling rod (no gravity): the linear
//!   and the angular momentum are conservation laws of the continuum that
//!   the projected velocity term keeps (the planar scheme's unprojected
//!   term drifts the angular momentum at first order in `h`,
//!   `tests/high_frequency_dissipation.rs`);
//! * the held stub: the energy the states lose equals the numerical
//!   dissipation booked (the balance closes at round-off of the energy
//!   scale), against issue 21's targets for Newton (at most 6 iterations a
//!   step, at most 1 % cut);
//! * the soak: issue 21's bound on the tip, `|r_tip| <= 1.0005 L`.

#[path = "common/counting_alloc.rs"]
mod counting_alloc;
#[path = "common/xorshift.rs"]
mod xorshift;

use boomsim::core::spatial::{
    SpatialBeamParams, SpatialDeployment, SpatialDeploymentProblem, SpatialNodeState, SpatialParams,
};
use boomsim::core::{AtFullLength, Params};
use xorshift::Xorshift64;

/// The default boom (`config/default.toml`: a steel strip 25 mm x 2 mm,
/// `EA = 1e7 N`, `EI = 3.3333 N m^2`, `rhoA = 0.3925 kg/m`) in the spatial
/// model, with `sets` applied to its planar keys. The spatial keys of the
/// same strip (E = 200 GPa, G = 77 GPa, rho = 7850 kg/m^3): `EI_y = E t b^3
/// / 12 = 520.8 N m^2`, the lateral shear as the in-plane one, `GJ = G b t^3
/// / 3 = 5.13 N m^2`, `rho I_y = rho t b^3 / 12 = 2.044e-5 kg m`, `rho J =
/// rho (I_y + I_z) = 2.057e-5 kg m`; gravity along -y.
fn default_boom(sets: &[String]) -> (Params, SpatialParams) {
    let p = boomsim::config::load(None, sets).unwrap().params;
    let spatial = SpatialParams {
        beam: SpatialBeamParams {
            lateral_bending_stiffness: 520.8,
            lateral_shear_stiffness: p.beam.shear_stiffness,
            torsional_stiffness: 5.13,
            lateral_rotary_inertia_per_length: 2.044e-5,
            polar_inertia_per_length: 2.057e-5,
        },
        gravity: [p.environment.gravity[0], p.environment.gravity[1], 0.0],
    };
    (p, spatial)
}

fn sets(list: &[&str]) -> Vec<String> {
    list.iter().map(|s| s.to_string()).collect()
}

fn problem(list: &[&str]) -> SpatialDeploymentProblem {
    let (p, s) = default_boom(&sets(list));
    SpatialDeploymentProblem::from_params(&p, &s)
}

/// The eigenvalues' largest modulus of a real 2x2 matrix.
fn spectral_radius(a: [[f64; 2]; 2]) -> f64 {
    let tr = a[0][0] + a[1][1];
    let det = a[0][0] * a[1][1] - a[0][1] * a[1][0];
    let disc = 0.25 * tr * tr - det;
    if disc >= 0.0 {
        (0.5 * tr).abs() + disc.sqrt()
    } else {
        det.sqrt()
    }
}

/// The step's 2x2 amplification matrix `A` from three consecutive states
/// `x_k`: `[x1 x2] = A [x0 x1]`.
fn amplification(x: [[f64; 2]; 3]) -> [[f64; 2]; 2] {
    let (a, b) = (x[0], x[1]);
    let det = a[0] * b[1] - b[0] * a[1];
    // The inverse of the columns [x0 x1].
    let inv = [[b[1] / det, -b[0] / det], [-a[1] / det, a[0] / det]];
    let (c, d) = (x[1], x[2]);
    let mut out = [[0.0; 2]; 2];
    for (r, row) in out.iter_mut().enumerate() {
        for (col, v) in row.iter_mut().enumerate() {
            *v = c[r] * inv[0][col] + d[r] * inv[1][col];
        }
    }
    out
}

/// The theta method's `|lambda|` on `x'' + omega^2 x = 0` at `W = omega
/// h`, `theta = (1 + chi)/2`: `|1 - i (1 - theta) W| / |1 + i theta W|`.
fn theta_method_radius(chi: f64, w: f64) -> f64 {
    let theta = 0.5 * (1.0 + chi);
    ((1.0 + (1.0 - theta).powi(2) * w * w) / (1.0 + theta * theta * w * w)).sqrt()
}

/// One clamped element of the default strip held at its 0.1 m stub, no
/// gravity, at step `h`, its tip given the velocity `v` and the angular
/// velocity `omega`; the next three states' tip axial `(u, u')` and twist
/// `(psi, psi')`.
fn one_element(chi: f64, h: f64, v: [f64; 3], omega: [f64; 3]) -> [[[f64; 2]; 3]; 2] {
    let chi_set = format!("solver.high_frequency_dissipation={chi}");
    let h_set = format!("solver.time_step={h}");
    let mut p = problem(&[
        "solver.elements=1",
        "deployment.speed=0",
        "beam.damping_time=0",
        "solver.newton_tolerance=1e-13",
        &chi_set,
        &h_set,
    ]);
    p.gravity = [0.0; 3];
    let l = p.deployment.initial_length;
    let mut rod = SpatialDeployment::new(p).unwrap();
    let rest = |x: f64| SpatialNodeState {
        position: [x, 0.0, 0.0],
        rotation: [1.0, 0.0, 0.0, 0.0],
        velocity: [0.0; 3],
        angular_velocity: [0.0; 3],
    };
    let tip = SpatialNodeState {
        velocity: v,
        angular_velocity: omega,
        ..rest(l)
    };
    rod.set_state(&[rest(0.0), tip]).unwrap();
    let (mut axial, mut twist) = ([[0.0; 2]; 3], [[0.0; 2]; 3]);
    for (k, (a, t)) in axial.iter_mut().zip(twist.iter_mut()).enumerate() {
        let s = rod.node(1);
        let psi = 2.0 * s.rotation[1].atan2(s.rotation[0]);
        *a = [s.position[0] - l, s.velocity[0]];
        *t = [psi, s.angular_velocity[0]];
        if k < 2 {
            let info = rod.step().unwrap();
            assert_eq!((info.sub_steps, info.cuts), (1, 0), "chi {chi}, h {h}");
        }
    }
    [axial, twist]
}

/// The axial and the torsional mode of one clamped element: the measured
/// spectral radius per step against the theta method's, at three `omega
/// h` each and `chi` = 0.3 and 1 (issue 21: the torsional mode's high
/// frequencies were left undamped by the rotations' conserving relation;
/// at `chi = 1`, `omega h = 30` the midpoint rule with the stress term's
/// damping gives 0.9911, the theta method 0.0333). The tolerance, `5e-11 / rho^2`:
/// the third state is `rho^2` of the first, and the states are known to
/// 5e-11 of the first: the twist read from a unit quaternion (its
/// components rounded to 1.1e-16 against the twist's half-angle 5e-6 rad:
/// 2.2e-11), the twist's Cayley update departing from the linear
/// oscillator by `psi^2/12` (8e-12 at `psi` = 1e-5 rad), the axial
/// positions (0.1 m, rounded to 1.4e-17 m) against the axial amplitude
/// 1.1e-5 m (1 m/s at omega = 8.7e4 rad/s), Newton's tolerance 1e-13.
#[test]
fn spectral_radius_per_mode_follows_the_schemes_analysis() {
    let p = problem(&[]);
    let l = 0.1;
    let omega_axial = (3.0 * p.section.axial / (p.mass_per_length * l * l)).sqrt();
    let polar = p.rotary_inertia_per_length[0];
    let omega_torsion = (2.0 * p.section.torsion / (polar * l * l)).sqrt();
    for chi in [0.3, 1.0] {
        for w in [0.5, 4.0, 40.0] {
            let h = w / omega_axial;
            let x = one_element(chi, h, [1.0, 0.0, 0.0], [0.0; 3]);
            let measured = spectral_radius(amplification(x[0]));
            let expected = theta_method_radius(chi, w);
            println!("axial, chi {chi}, W {w}: rho {measured:.12} against {expected:.12}");
            assert!(
                (measured - expected).abs() < 5e-11 / (expected * expected),
                "axial, chi {chi}, W {w}: {measured} against {expected}"
            );
        }
        for w in [0.5, 3.0, 30.0] {
            let h = w / omega_torsion;
            let amplitude = 1e-5 * omega_torsion;
            let x = one_element(chi, h, [0.0; 3], [amplitude, 0.0, 0.0]);
            let measured = spectral_radius(amplification(x[1]));
            let expected = theta_method_radius(chi, w);
            println!("torsional, chi {chi}, W {w}: rho {measured:.12} against {expected:.12}");
            assert!(
                (measured - expected).abs() < 5e-11 / (expected * expected),
                "torsional, chi {chi}, W {w}: {measured} against {expected}"
            );
        }
    }
}

/// A released rod of the default strip, 12 elements of 1 m, under
/// `gravity`, set bent (a circular arc of 1 rad in x-y), twisted, tumbling
/// about an oblique axis (so that it leaves the plane), vibrating, and
/// its centre of mass drifting.
fn tumbling_rod(chi: f64, h: f64, gravity: [f64; 3]) -> SpatialDeployment {
    let chi_set = format!("solver.high_frequency_dissipation={chi}");
    let h_set = format!("solver.time_step={h}");
    let mut p = problem(&[
        "solver.elements=12",
        "deployment.max_length=1.0",
        "deployment.initial_length=0.999",
        "deployment.speed=0.1",
        "deployment.at_full_length=release",
        "beam.damping_time=0",
        "solver.newton_tolerance=1e-12",
        &chi_set,
        &h_set,
    ]);
    p.gravity = gravity;
    assert_eq!(p.deployment.at_full_length, AtFullLength::Release);
    let mut rod = SpatialDeployment::new(p).unwrap();
    while !rod.released() {
        rod.step().unwrap();
    }
    let n = rod.nodes() - 1;
    let spin = [0.4, -0.3, 1.2];
    let state: Vec<SpatialNodeState> = (0..=n)
        .map(|i| {
            let s = i as f64 / n as f64;
            let (sin, cos) = s.sin_cos();
            let r = [sin, 1.0 - cos, 0.0];
            // About z by the arc's angle s (the section along the arc's
            // tangent), then a twist 0.3 s^2 about the section's x axis.
            let (sz, cz) = (0.5 * s).sin_cos();
            let (sx, cx) = (0.15 * s * s).sin_cos();
            let q = [cz * cx, cz * sx, sz * sx, sz * cx];
            let norm = q.iter().map(|x| x * x).sum::<f64>().sqrt();
            let cross = [
                spin[1] * r[2] - spin[2] * r[1],
                spin[2] * r[0] - spin[0] * r[2],
                spin[0] * r[1] - spin[1] * r[0],
            ];
            let wobble = 0.05 * (3.0 * s).sin();
            SpatialNodeState {
                position: r,
                rotation: q.map(|x| x / norm),
                velocity: [cross[0] + wobble, cross[1], cross[2] - wobble],
                angular_velocity: [spin[0] + 2.0 * wobble, spin[1], spin[2]],
            }
        })
        .collect();
    rod.set_state(&state).unwrap();
    rod
}

/// Free flight with the dissipation on (chi = 0.5 and 1): the linear and
/// the angular momentum stay where they were, to round-off times the step
/// count (`steps * 64 eps` of `sum |r| |p| + |pi|`, with Newton's
/// tolerance 1e-12 of the rows' scale on top, the same bound per step),
/// every step dissipating `>= 0` with the balance closed; the energy falls.
/// (The planar scheme's velocity term drifts the angular momentum here at
/// first order: 1.1e-3 of `L` in 2 s at chi = 1, h = 1e-4 s, in
/// `tests/high_frequency_dissipation.rs`.)
#[test]
fn free_flight_keeps_linear_and_angular_momentum_with_the_dissipation_on() {
    for chi in [0.5, 1.0] {
        let h = 1e-3;
        let mut rod = tumbling_rod(chi, h, [0.0; 3]);
        let (p0, l0) = (rod.linear_momentum(), rod.angular_momentum());
        let scale: f64 = (0..rod.nodes())
            .map(|i| {
                let s = rod.node(i);
                let r = s.position.iter().map(|x| x * x).sum::<f64>().sqrt();
                let v = s.velocity.iter().map(|x| x * x).sum::<f64>().sqrt();
                r * v * 0.3925
            })
            .sum::<f64>()
            + l0.iter().map(|x| x.abs()).sum::<f64>();
        let e0 = rod.energies().total();
        let steps = 2000;
        let (mut worst_p, mut worst_l, mut dissipated, mut worst_residual) =
            (0.0f64, 0.0f64, 0.0, 0.0f64);
        for _ in 0..steps {
            let info = rod.step().unwrap();
            let b = info.balance;
            assert!(b.numerical_dissipation >= 0.0, "{b:?}");
            dissipated += b.numerical_dissipation;
            worst_residual = worst_residual.max(b.residual.abs());
            let (p, l) = (rod.linear_momentum(), rod.angular_momentum());
            for k in 0..3 {
                worst_p = worst_p.max((p[k] - p0[k]).abs());
                worst_l = worst_l.max((l[k] - l0[k]).abs());
            }
        }
        let e = rod.energies().total();
        println!(
            "free flight, chi {chi}: {steps} steps, |dp| {worst_p:.2e}, |dL| {worst_l:.2e} \
             (scale {scale:.3e}), dissipated {dissipated:.4e} J of {e0:.4e} J, energy now \
             {e:.4e} J, |residual| at most {worst_residual:.2e} J"
        );
        let bound = steps as f64 * (64.0 * f64::EPSILON + 1e-12) * scale;
        assert!(worst_p < bound, "chi {chi}: {worst_p:e} against {bound:e}");
        assert!(worst_l < bound, "chi {chi}: {worst_l:e} against {bound:e}");
        assert!(dissipated > 0.0 && e < e0);
        assert!(
            worst_residual < 1e-9 * e0,
            "chi {chi}: {worst_residual:e} of {e0:e}"
        );
    }
}

/// The centre of mass of the released rod's state, `sum_i m_i r_i / M`
/// with `m_i = rhoA l_i` (the node's share of the element lengths): the
/// exact centre of mass of the rod whose positions are linear in each
/// element (`int rhoA r ds` element by element); and its mass `M`.
fn centre_of_mass(rod: &SpatialDeployment, mass_per_length: f64) -> ([f64; 3], f64) {
    let n = rod.nodes() - 1;
    let l = 1.0 / n as f64;
    let (mut c, mut total) = ([0.0; 3], 0.0);
    for i in 0..=n {
        let m = mass_per_length * if i == 0 || i == n { 0.5 * l } else { l };
        let r = rod.node(i).position;
        for k in 0..3 {
            c[k] += m * r[k];
        }
        total += m;
    }
    (c.map(|x| x / total), total)
}

fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

/// Free flight of the tumbling rod with the dissipation on (chi = 0.5 and
/// 1), without and with gravity (oblique: along -y and +z), against the
/// closed forms of a free body under a uniform field: the centre of mass
/// at `c0 + v0 t + g t^2/2` (`v0 = P0 / M`), the linear momentum at `P0 +
/// M g t`, the angular momentum about the origin at `L0 + M (c0 t + v0
/// t^2/2) x g` (gravity's torque `M c(t) x g` integrated; the trapezoidal
/// rule of the step is exact on it, `c x g` being linear in `t`) and about
/// the centre of mass, `L - c x P`, constant. Each to round-off times the
/// step count (`steps * (64 eps + Newton's tolerance)` of its scale: `L`
/// the scale of the momenta's test above, the centre of mass the rod's
/// length plus the distance flown). Before the projection took the rigid
/// translations off too (rotations only), `sum_i w_i` was `-beta x M dc`
/// and the centre of mass did not move with `P / M` ([`free_flight_keeps_linear_and_angular_momentum_with_the_dissipation_on`]
/// holds either way: measured with the old projection, the centre of mass
/// 2.5e-4 m off its closed form and `L_c` off by 6.0e-5 kg m^2/s at chi =
/// 0.5 without gravity); this test is the regression test of that drift.
#[test]
fn centre_of_mass_drift_of_the_rotations_only_projection_is_gone() {
    let h = 1e-3;
    let steps = 2000;
    let rho_a = problem(&[]).mass_per_length;
    for gravity in [[0.0; 3], [0.0, -9.81, 2.0]] {
        for chi in [0.5, 1.0] {
            let mut rod = tumbling_rod(chi, h, gravity);
            let (c0, m) = centre_of_mass(&rod, rho_a);
            let (p0, l0) = (rod.linear_momentum(), rod.angular_momentum());
            let v0 = p0.map(|p| p / m);
            let l_scale: f64 = (0..rod.nodes())
                .map(|i| {
                    let s = rod.node(i);
                    let r = s.position.iter().map(|x| x * x).sum::<f64>().sqrt();
                    let v = s.velocity.iter().map(|x| x * x).sum::<f64>().sqrt();
                    r * v * rho_a
                })
                .sum::<f64>()
                + l0.iter().map(|x| x.abs()).sum::<f64>();
            let (mut worst_c, mut worst_p, mut worst_l, mut worst_lc) =
                (0.0f64, 0.0f64, 0.0f64, 0.0f64);
            let (mut c_scale, mut p_scale) = (1.0f64, p0.iter().map(|x| x.abs()).sum::<f64>());
            let lc0 = {
                let a = cross(c0, p0);
                [0, 1, 2].map(|k| l0[k] - a[k])
            };
            for step in 1..=steps {
                rod.step().unwrap();
                let t = step as f64 * h;
                let (c, _) = centre_of_mass(&rod, rho_a);
                let (p, l) = (rod.linear_momentum(), rod.angular_momentum());
                let expected_c = [0, 1, 2].map(|k| c0[k] + v0[k] * t + 0.5 * gravity[k] * t * t);
                let arm = [0, 1, 2].map(|k| m * (c0[k] * t + 0.5 * v0[k] * t * t));
                let torque_impulse = cross(arm, gravity);
                let about_centre = cross(c, p);
                c_scale = c_scale.max(expected_c.iter().map(|x| x.abs()).sum::<f64>() + 1.0);
                p_scale = p_scale.max(p.iter().map(|x| x.abs()).sum::<f64>());
                for k in 0..3 {
                    worst_c = worst_c.max((c[k] - expected_c[k]).abs());
                    worst_p = worst_p.max((p[k] - p0[k] - m * gravity[k] * t).abs());
                    worst_l = worst_l.max((l[k] - l0[k] - torque_impulse[k]).abs());
                    worst_lc = worst_lc.max((l[k] - about_centre[k] - lc0[k]).abs());
                }
            }
            println!(
                "free flight, chi {chi}, g {gravity:?}: {steps} steps, |dc| {worst_c:.2e} m \
                 (scale {c_scale:.2}), |dP| {worst_p:.2e}, |dL| {worst_l:.2e}, |dL_c| \
                 {worst_lc:.2e} kg m^2/s (scale {l_scale:.3e})"
            );
            let per_step = steps as f64 * (64.0 * f64::EPSILON + 1e-12);
            let l_bound = per_step * (l_scale + c_scale * p_scale);
            assert!(
                worst_c < per_step * c_scale,
                "chi {chi}, g {gravity:?}: centre of mass {worst_c:e}"
            );
            assert!(
                worst_p < per_step * p_scale.max(1.0),
                "chi {chi}, g {gravity:?}: P {worst_p:e}"
            );
            assert!(
                worst_l < l_bound,
                "chi {chi}, g {gravity:?}: L {worst_l:e} against {l_bound:e}"
            );
            assert!(
                worst_lc < l_bound,
                "chi {chi}, g {gravity:?}: L_c {worst_lc:e} against {l_bound:e}"
            );
        }
    }
}

/// What the held stub did over `steps` steps after the retraction.
struct Held {
    iterations: f64,
    cuts: f64,
    /// The stub's energy when the hold began and at its end [J].
    start_energy: f64,
    end_energy: f64,
    /// Sum of the booked dissipation (numerical) and of the residuals [J].
    dissipated: f64,
    residuals: f64,
    worst_residual: f64,
}

/// The undamped default boom deployed at 0.5 m, retracted at 2 m/s and
/// stopped on its 0.1 m stub by an abrupt end of travel
/// (`max_acceleration` 1e3 m/s^2), with the conserving scheme; its state on
/// the stub plus an axial velocity `20 sin(pi X / 2L)` m/s (the first
/// axial mode's shape: `omega h` about 80 at 1 ms), a state of 4 J.
fn excited_stub() -> Vec<SpatialNodeState> {
    let mut rod = SpatialDeployment::new(problem(&[
        "beam.damping_time=0",
        "deployment.initial_length=0.5",
        "deployment.max_speed=2",
        "deployment.speed=-2",
        "deployment.max_acceleration=1000",
    ]))
    .unwrap();
    for _ in 0..500 {
        rod.step().unwrap();
    }
    assert!(
        (rod.deployed_length() - 0.1).abs() < 1e-12 && rod.applied_speed() == 0.0,
        "not on the stub: {} m at {} m/s",
        rod.deployed_length(),
        rod.applied_speed()
    );
    let n = rod.nodes() - 1;
    (0..=n)
        .map(|i| {
            let mut s = rod.node(i);
            if i > 0 {
                s.velocity[0] += 20.0 * (0.5 * std::f64::consts::PI * i as f64 / n as f64).sin();
            }
            s
        })
        .collect()
}

/// The excited stub (`excited_stub`) held for `steps` steps at h = 1 ms
/// with `chi`.
fn held_stub(chi: f64, start: &[SpatialNodeState], steps: usize) -> Held {
    let chi_set = format!("solver.high_frequency_dissipation={chi}");
    let mut rod = SpatialDeployment::new(problem(&[
        "beam.damping_time=0",
        "deployment.speed=0",
        &chi_set,
    ]))
    .unwrap();
    rod.set_state(start).unwrap();
    let start_energy = rod.energies().total();
    let mut held = Held {
        iterations: 0.0,
        cuts: 0.0,
        start_energy,
        end_energy: 0.0,
        dissipated: 0.0,
        residuals: 0.0,
        worst_residual: 0.0,
    };
    for _ in 0..steps {
        let info = rod.step().unwrap();
        held.iterations += f64::from(info.newton_iterations);
        held.cuts += f64::from(info.cuts);
        let b = info.balance;
        assert!(
            b.numerical_dissipation >= 0.0 && b.dissipation == 0.0,
            "{b:?}"
        );
        held.dissipated += b.numerical_dissipation;
        held.residuals += b.residual;
        held.worst_residual = held.worst_residual.max(b.residual.abs());
    }
    held.iterations /= steps as f64;
    held.cuts /= steps as f64;
    held.end_energy = rod.energies().total();
    held
}

/// Issue 21's stub case in the spatial model: with chi = 1 at most 6
/// Newton iterations a step and at most 1 % of the steps cut (chi = 0
/// measured beside it), and the energy the stub loses is the numerical
/// dissipation booked: `E_end - E_start = -sum D + sum residual` (the grid
/// at rest: no grid terms), each residual within `1e-9` of the energy
/// scale (the audit's `solver.energy_tolerance`).
#[test]
fn held_stub_converges_fast_and_books_what_it_dissipates() {
    let steps = 2000;
    let start = excited_stub();
    for chi in [0.0, 1.0] {
        let s = held_stub(chi, &start, steps);
        println!(
            "held stub, chi {chi}: {:.2} Newton iterations per step, {:.2} % cut, energy \
             {:.4e} -> {:.4e} J, dissipated {:.4e} J, sum of residuals {:.2e} J (at most {:.2e})",
            s.iterations,
            100.0 * s.cuts,
            s.start_energy,
            s.end_energy,
            s.dissipated,
            s.residuals,
            s.worst_residual
        );
        let lost = s.start_energy - s.end_energy;
        assert!(
            (lost - s.dissipated + s.residuals).abs() <= 1e-12 * s.start_energy.abs().max(1.0),
            "chi {chi}: lost {lost:e}, dissipated {:e}, residuals {:e}",
            s.dissipated,
            s.residuals
        );
        if chi > 0.0 {
            assert!(s.iterations <= 6.0, "{}", s.iterations);
            assert!(s.cuts <= 0.01, "{}", s.cuts);
            assert!(s.dissipated > 0.0);
        } else {
            assert_eq!(s.dissipated, 0.0);
        }
    }
}

/// Issue 21's random-command soak in the spatial model: the undamped
/// default boom, a speed uniform within the drive's limits held for a time
/// uniform in [0.05, 0.5] s, `seconds` of it at h = 1 ms with chi = 1;
/// returns the largest `|r_tip| / L`.
fn soak(seconds: f64, seed: u64) -> f64 {
    let p = problem(&["beam.damping_time=0", "solver.high_frequency_dissipation=1"]);
    let v_max = p.deployment.max_speed;
    let mut rod = SpatialDeployment::new(p).unwrap();
    let mut random = Xorshift64::new(seed);
    let mut uniform = || random.uniform();
    let steps = (seconds / 1e-3).round() as u64;
    let (mut next, mut reach, mut worst) = (0u64, 0.0f64, 0.0f64);
    for step in 0..steps {
        if step == next {
            rod.set_commanded_speed(v_max * (2.0 * uniform() - 1.0))
                .unwrap();
            next += (50.0 + 450.0 * uniform()).round() as u64;
        }
        let info = rod.step().unwrap_or_else(|e| panic!("step {step}: {e}"));
        worst = worst.max(info.balance.residual.abs());
        let tip = rod.node(rod.nodes() - 1).position;
        let r = tip.iter().map(|x| x * x).sum::<f64>().sqrt();
        reach = reach.max(r / rod.deployed_length());
    }
    println!(
        "soak of {seconds} s, chi = 1: tip within {reach:.6} L, |energy residual| at most \
         {worst:.2e} J"
    );
    reach
}

/// 60 s of the soak (runs by default).
#[test]
fn a_minute_of_random_commands_keeps_the_tip_within_its_length() {
    let reach = soak(60.0, 0x1234_5678_9abc_def1);
    assert!(reach <= 1.0005, "{reach}");
}

/// The whole 600 s soak of issue 21 (measured: the tip within 1.000000 L,
/// every step's energy residual within 8.2e-11 J). Long, 600,000 steps (17
/// minutes on the shared 2-core machine): run it in the optimized test
/// profile (opt-level 2), `cargo test --no-default-features --test
/// spatial_high_frequency_dissipation -- --ignored`.
#[test]
#[ignore]
fn ten_minutes_of_random_commands_keep_the_tip_within_its_length() {
    let reach = soak(600.0, 0x1234_5678_9abc_def1);
    assert!(reach <= 1.0005, "{reach}");
}

/// The dissipative step allocates nothing, clamped (deploying, retracting
/// and held), in free flight (the rank-6 solve) and on a prescribed
/// turning hub, counted by the
/// counting allocator on the test's thread.
#[test]
fn the_dissipative_step_allocates_nothing() {
    let mut rod = SpatialDeployment::new(problem(&[
        "solver.high_frequency_dissipation=0.5",
        "solver.elements=8",
    ]))
    .unwrap();
    rod.step().unwrap();
    let before = counting_alloc::allocations();
    for k in 0..200 {
        if k == 100 {
            rod.set_commanded_speed(-0.2).unwrap();
        }
        rod.step().unwrap();
    }
    assert_eq!(counting_alloc::allocations() - before, 0, "clamped");
    let mut free = tumbling_rod(0.5, 1e-3, [0.0; 3]);
    free.step().unwrap();
    let before = counting_alloc::allocations();
    for _ in 0..50 {
        free.step().unwrap();
    }
    assert_eq!(counting_alloc::allocations() - before, 0, "free flight");
    let mut turning = problem(&["solver.high_frequency_dissipation=0.5", "solver.elements=8"]);
    turning.base.mode = boomsim::core::BaseMode::Prescribed;
    turning.base.initial_rate = 1.0;
    let mut hub = SpatialDeployment::new(turning).unwrap();
    hub.step().unwrap();
    let before = counting_alloc::allocations();
    for _ in 0..100 {
        hub.step().unwrap();
    }
    assert_eq!(counting_alloc::allocations() - before, 0, "turning hub");
}

/// `chi` outside [0, 1], and `chi > 0` on a free hub (which the planar
/// model now accepts, its (P6), and the spatial model does not yet), are
/// refused with the setting named; no panic.
#[test]
fn out_of_range_values_and_a_free_hub_are_refused_by_name() {
    for chi in [-0.1, 1.5, f64::NAN] {
        let mut p = problem(&[]);
        p.high_frequency_dissipation = chi;
        let e = SpatialDeployment::new(p).unwrap_err().to_string();
        assert!(
            e.contains("high_frequency_dissipation") && e.contains("[0, 1]"),
            "{e}"
        );
    }
    let mut p = problem(&[]);
    p.high_frequency_dissipation = 0.2;
    p.base.mode = boomsim::core::BaseMode::Free;
    p.base.hub_inertia = 1.0;
    let e = SpatialDeployment::new(p).unwrap_err().to_string();
    assert!(
        e.contains("high_frequency_dissipation")
            && e.contains("base.mode")
            && e.contains("spatial model"),
        "{e}"
    );
}
