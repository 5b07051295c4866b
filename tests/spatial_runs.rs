//! The spatial model (`solver.model = "spatial"`) run through the outputs
//! of the real binary, against oracles from outside the code under test:
//!
//! * **planar in spatial**: a spatial configuration whose loads are all in
//!   the plane, recorded by `simulate --out`, keeps `z`, `qx`, `qy` and
//!   every lateral and torsional resultant exact zeros in every recorded
//!   `BoomState`, deploys to the same lengths bit for bit (the planar drive,
//!   shared), and its recorded tip path agrees with the planar model's
//!   recording of the same boom to the difference of the two
//!   discretizations, which falls at second order as the step halves (the
//!   independent, separately validated planar core is the oracle; the
//!   measured differences are in the test's doc);
//! * **out of the plane** (gravity with a z component): the energy balance
//!   of every recorded step closes against the energies of the recorded
//!   states themselves (the conservation law: the change of `T + W + G`
//!   between two consecutive recorded states equals the grid's work minus
//!   the dissipation, the residual within `solver.energy_tolerance` of the
//!   run's energy scale; with the length held the energy falls by exactly
//!   the dissipation), the tip at the end of a slow, damped deployment rests
//!   where `boomsim static` (the static solver, an independent path)
//!   puts it, `replay --check` re-simulates the recording bit for bit and
//!   the CSV's `tip_z` is the recording's;
//! * a length goal drives the spatial `Simulation` exactly as the planar
//!   one (the same drive, called);
//! * every setting the spatial model does not take yet is refused by the
//!   command with the key named and what is accepted, and the planar-only
//!   requests (a hub rate, the planar nodal vectors) are refused with
//!   typed errors.

mod common;

use std::path::{Path, PathBuf};

use boomsim::core::LengthGoalError;
use boomsim::record::{topic_names, Recording};
use boomsim::wire::{BoomState, PoseStamped};
use common::{boomsim, stderr, stdout, tmp_in};

fn tmp(name: &str) -> PathBuf {
    tmp_in("spatial_runs", name)
}

/// A boom's configuration in either model. The section of
/// `tests/spatial_deploy.rs`' planar-in-spatial case (EA = GA = 1e4 N, EI =
/// 1 N m^2, rhoA = 1 kg/m: a sag of a seventh of the length under g = 1) or a
/// stiffer, damped one for the static comparison.
struct Boom {
    spatial: bool,
    /// EA = GA = GA_z [N].
    axial: f64,
    /// EI_z, EI_y, GJ [N m^2].
    bending: [f64; 3],
    damping_time: f64,
    gravity: [f64; 3],
    initial_length: f64,
    speed: f64,
    max_acceleration: f64,
    elements: usize,
    time_step: f64,
    duration: f64,
    newton_tolerance: f64,
    /// A tip body: mass [kg], `[Jx, Jy, Jz]` [kg m^2].
    tip: Option<(f64, [f64; 3])>,
}

impl Boom {
    fn in_plane(spatial: bool, time_step: f64) -> Boom {
        Boom {
            spatial,
            axial: 1e4,
            bending: [1.0, 0.5, 0.3],
            damping_time: 0.0,
            gravity: [0.0, -1.0, 0.0],
            initial_length: 0.5,
            speed: 0.5,
            max_acceleration: 20.0,
            elements: 12,
            time_step,
            duration: 1.3,
            newton_tolerance: 1e-12,
            tip: None,
        }
    }

    fn toml(&self) -> String {
        let [ei_z, ei_y, gj] = self.bending;
        let ea = self.axial;
        let mut text = format!(
            "[beam]\naxial_stiffness = {ea:e}\nshear_stiffness = {ea:e}\n\
             bending_stiffness = {ei_z:e}\nmass_per_length = 1.0\n\
             rotary_inertia_per_length = 1e-8\ndamping_time = {:e}\n",
            self.damping_time
        );
        if self.spatial {
            text += &format!(
                "lateral_bending_stiffness = {ei_y:e}\nlateral_shear_stiffness = {ea:e}\n\
                 torsional_stiffness = {gj:e}\nlateral_rotary_inertia_per_length = 1e-8\n\
                 polar_inertia_per_length = 2e-8\n"
            );
        }
        text += &format!(
            "[deployment]\ninitial_length = {:e}\nmin_length = 0.2\nmax_length = 1.0\n\
             speed = {:e}\nmax_speed = 0.5\nmax_acceleration = {:e}\n\
             at_full_length = \"hold\"\n",
            self.initial_length, self.speed, self.max_acceleration
        );
        let [gx, gy, gz] = self.gravity;
        text += &if self.spatial {
            format!("[environment]\ngravity = [{gx:e}, {gy:e}, {gz:e}]\n")
        } else {
            format!("[environment]\ngravity = [{gx:e}, {gy:e}]\n")
        };
        text += &format!(
            "[solver]\nelements = {}\ntime_step = {:e}\nduration = {:e}\n\
             newton_tolerance = {:e}\nmax_newton_iterations = 25\nenergy_tolerance = 1e-7\n",
            self.elements, self.time_step, self.duration, self.newton_tolerance
        );
        if self.spatial {
            text += "model = \"spatial\"\n";
        }
        if let Some((mass, [jx, jy, jz])) = self.tip {
            text += &format!("[tip]\nmass = {mass:e}\ninertia = [{jx:e}, {jy:e}, {jz:e}]\n");
        }
        text
    }

    /// Writes the configuration as `name.toml`.
    fn write(&self, name: &str) -> PathBuf {
        let path = tmp(&format!("{name}.toml"));
        std::fs::write(&path, self.toml()).unwrap();
        path
    }
}

fn path_arg(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// `boomsim simulate --config CONFIG --out NAME.mcap [extra]`, asserted to
/// succeed; the recorded states.
fn simulate(config: &Path, name: &str, extra: &[&str]) -> (PathBuf, Vec<BoomState>) {
    let out = tmp(&format!("{name}.mcap"));
    let mut args = vec![
        "simulate",
        "--config",
        path_arg(config),
        "--out",
        path_arg(&out),
    ];
    args.extend_from_slice(extra);
    let o = boomsim(&args);
    assert!(o.status.success(), "{args:?}: {}", stderr(&o));
    let states = Recording::open(&out)
        .unwrap()
        .decode::<BoomState>(topic_names::STATE)
        .unwrap()
        .into_iter()
        .map(|(_, s)| s)
        .collect();
    (out, states)
}

/// The largest tip distance between the planar and the spatial recording
/// of the in-plane boom at step `h` (every recorded state, the same
/// times), the largest tip sag, and the largest differences of the root
/// element's bending moment and of the guide's reaction moment, each over
/// its largest value (the in-plane resultants the two models share).
fn planar_against_spatial_recordings(h: f64) -> (f64, f64, [f64; 2]) {
    let name = |model: &str| format!("in-plane-{model}-{}us", (h * 1e6).round());
    let planar_config = Boom::in_plane(false, h).write(&name("planar"));
    let spatial_config = Boom::in_plane(true, h).write(&name("spatial"));
    let (_, planar) = simulate(&planar_config, &name("planar"), &[]);
    let (_, spatial) = simulate(&spatial_config, &name("spatial"), &[]);
    assert_eq!(planar.len(), spatial.len(), "h = {h}");
    assert!(planar.len() as f64 >= 1.3 / h, "every step recorded");
    let (mut distance, mut sag) = (0.0f64, 0.0f64);
    let (mut moment, mut reaction) = ([0.0f64; 2], [0.0f64; 2]);
    for (p, s) in planar.iter().zip(&spatial) {
        moment[0] = moment[0].max((s.bending_moment[0] - p.bending_moment[0]).abs());
        moment[1] = moment[1].max(p.bending_moment[0].abs());
        reaction[0] = reaction[0].max((s.reaction_moment - p.reaction_moment).abs());
        reaction[1] = reaction[1].max(p.reaction_moment.abs());
        assert_eq!(s.header.stamp, p.header.stamp);
        assert_eq!(
            s.deployed_length, p.deployed_length,
            "step {}: the drive is shared",
            s.step
        );
        for (what, values) in [
            ("z", &s.z),
            ("qx", &s.qx),
            ("qy", &s.qy),
            ("lateral_shear_force", &s.lateral_shear_force),
            ("torsional_moment", &s.torsional_moment),
            ("lateral_bending_moment", &s.lateral_bending_moment),
        ] {
            assert!(
                values.iter().all(|v| *v == 0.0),
                "step {}: {what} left the plane: {values:?}",
                s.step
            );
        }
        assert_eq!(s.z.len(), s.x.len());
        assert_eq!(
            [
                s.reaction_lateral_force,
                s.reaction_torsional_moment,
                s.reaction_lateral_moment
            ],
            [0.0; 3],
            "step {}",
            s.step
        );
        let n = s.x.len() - 1;
        let d = ((s.x[n] - p.x[n]).powi(2) + (s.y[n] - p.y[n]).powi(2)).sqrt();
        distance = distance.max(d);
        sag = sag.max(s.y[n].abs());
    }
    (
        distance,
        sag,
        [moment[0] / moment[1], reaction[0] / reaction[1]],
    )
}

/// Planar in spatial, through `simulate --out`: the deployment from 0.5 m
/// to 1 m at 0.5 m/s (the drive accelerating at 20 m/s^2), braked onto full
/// length and held, 1.3 s, the tip sagging by 0.16 m under g = 1. The two
/// models differ by their (both second-order) discrete gradients and the
/// rotary inertia (lumped and without its transport term in the spatial
/// model, negligible at rhoI = 1e-8: `tests/spatial_deploy.rs`), so the
/// tip paths' largest distance must fall at second order in the step: by
/// 16 from 4 ms to 1 ms; more than 6 asserted (first order gives 4).
/// Measured: 1.33e-6, 3.46e-7, 8.91e-8 m at h = 4, 2, 1 ms (ratios 3.83
/// and 3.88 per halving: second order), against a sag of 0.143 m; the root
/// element's bending moment 1.0e-4, 2.8e-5, 7.4e-6 and the guide's
/// reaction moment 1.7e-4, 8.0e-5, 2.4e-5 of their largest values (1e-3
/// asserted: the snapshot's resultants carry the planar signs and axes).
#[test]
fn an_in_plane_spatial_recording_stays_in_the_plane_and_converges_to_the_planar_one() {
    let runs: Vec<(f64, f64, [f64; 2])> = [4e-3, 2e-3, 1e-3]
        .iter()
        .map(|&h| planar_against_spatial_recordings(h))
        .collect();
    println!(
        "planar vs spatial recordings: largest tip distance and sag at h = 4, 2, 1 ms: {runs:?}"
    );
    let sag = runs[0].1;
    assert!(sag > 0.1, "the boom sags: {sag}");
    let (coarse, middle, fine) = (runs[0].0, runs[1].0, runs[2].0);
    assert!(
        coarse > 6.0 * fine && coarse > middle && middle > fine,
        "not converging at second order: {coarse:e}, {middle:e}, {fine:e}"
    );
    assert!(coarse < 1e-3 * sag, "{coarse:e} against a sag of {sag}");
    // The snapshot's in-plane resultants mean what the planar ones mean
    // (signs, axes): the root moment and the guide's reaction moment agree
    // to the same discretization difference.
    for (_, _, [moment, reaction]) in &runs {
        assert!(
            *moment < 1e-3 && *reaction < 1e-3,
            "{moment:e} {reaction:e}"
        );
    }
}

/// The stiffer boom of the out-of-plane runs: EI_z = 100, EI_y = 60, GJ =
/// 40 N m^2, EA = GA = 1e6 N, Kelvin-Voigt damping time 10 ms (the first
/// bending modes, 35 and 27 rad/s, damped at 18 % and 14 %), deployed from
/// 0.5 m to 1 m at 0.2 m/s and held 1 s, under gravity (0, -3, -8) m/s^2.
///
/// Held longer, the step at rest runs into trouble (measured with this
/// boom: no cut up to 1 s of hold, 111 cuts by 1.5 s, 829 by 2 s, 14,521
/// and 85 Newton iterations a step by 3 s, each refusal Newton's with its
/// residual at round-off): the spatial rod's Newton test on a state at
/// rest, reported, not worked around here.
fn out_of_plane_boom(time_step: f64) -> Boom {
    Boom {
        spatial: true,
        axial: 1e6,
        bending: [100.0, 60.0, 40.0],
        damping_time: 0.01,
        gravity: [0.0, -3.0, -8.0],
        initial_length: 0.5,
        speed: 0.2,
        max_acceleration: 1.0,
        elements: 12,
        time_step,
        duration: 3.5,
        newton_tolerance: 1e-10,
        tip: None,
    }
}

fn total_energy(s: &BoomState) -> f64 {
    s.kinetic_energy + s.strain_energy + s.gravitational_energy
}

/// The energy balance of every recorded step against the recorded states'
/// own energies; returns the largest residual over the energy scale and
/// the number of held steps checked.
fn check_energy_balance(states: &[BoomState]) -> (f64, usize) {
    let scale = states
        .iter()
        .map(|s| s.kinetic_energy + s.strain_energy + s.gravitational_energy.abs())
        .fold(0.0, f64::max);
    let (mut worst, mut held) = (0.0f64, 0);
    for pair in states.windows(2) {
        let (a, b) = (&pair[0], &pair[1]);
        assert_eq!(b.step, a.step + 1, "every step recorded");
        let change = total_energy(b) - total_energy(a);
        assert!(
            (change - b.energy_change).abs() <= 1e-12 * scale,
            "step {}: the booked change {:e} is not the states' {change:e}",
            b.step,
            b.energy_change
        );
        let explained = b.grid_kinetic_work + b.grid_strain_work + b.grid_gravity_work + b.hub_work
            - b.dissipated_energy
            - b.numerical_dissipation;
        let residual = change - explained;
        assert!(
            residual.abs() <= 1e-7 * scale,
            "step {}: the balance does not close: {residual:e} J of {scale:e} J",
            b.step
        );
        assert!(b.dissipated_energy >= 0.0, "step {}", b.step);
        worst = worst.max(residual.abs() / scale);
        if a.deployed_length == b.deployed_length
            && a.applied_speed == 0.0
            && b.applied_speed == 0.0
        {
            // The length held: no grid work; the energy falls by the
            // dissipation (within the step's residual).
            assert_eq!(
                [b.grid_kinetic_work, b.grid_strain_work, b.grid_gravity_work],
                [0.0; 3],
                "step {}",
                b.step
            );
            assert!(
                (change + b.dissipated_energy).abs() <= 1e-7 * scale,
                "step {}",
                b.step
            );
            held += 1;
        }
    }
    (worst, held)
}

/// The `tip` of `boomsim static --json` on `config`: `[x, y, z]`.
fn static_tip(config: &Path) -> [f64; 3] {
    let o = boomsim(&["static", "--json", "--config", path_arg(config)]);
    assert!(o.status.success(), "{}", stderr(&o));
    let json: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
    let tip = &json["tip"];
    ["x", "y", "z"].map(|k| tip[k].as_f64().unwrap_or_else(|| panic!("{k}: {json}")))
}

/// Out of the plane, through every output of `simulate`: the energy
/// balance of every recorded step closes (module docs); the tip at the
/// end, 1 s after the boom stopped at full length, rests where `boomsim
/// static` puts it (the same discrete rod solved by the static Newton
/// solver: what is left is the vibration the stop excited, decayed by
/// e^-3.7 at the 14 % damping of the lateral mode; measured 1.5e-6 m
/// against a deflection of 17.1 mm, 8.6e-5 of it, 2e-4 asserted; held 3 s
/// it was 8.5e-10 m); `replay
/// --check` is bit-identical; the CSV's `tip_z` is the recording's, bit for
/// bit (the CSV writes the shortest text that reads back exactly); the
/// tip pose carries the tip's z and section quaternion.
#[test]
fn out_of_the_plane_the_balance_closes_and_the_boom_comes_to_rest_on_the_static_solution() {
    let config = out_of_plane_boom(2e-3).write("out-of-plane");
    let csv = tmp("out-of-plane.csv");
    let (mcap, states) = simulate(&config, "out-of-plane", &["--csv", path_arg(&csv)]);
    let last = states.last().unwrap();
    assert_eq!(last.deployed_length, 1.0);
    let (worst, held) = check_energy_balance(&states);
    assert!(held > 400, "{held} held steps");
    let n = last.x.len() - 1;
    let tip = [last.x[n], last.y[n], last.z[n]];
    let reference = static_tip(&config);
    let deflection = (reference[1].powi(2) + reference[2].powi(2)).sqrt();
    let distance = (0..3)
        .map(|k| (tip[k] - reference[k]).powi(2))
        .sum::<f64>()
        .sqrt();
    println!(
        "out of the plane: worst step residual {worst:e} of the energy scale over {} steps \
         ({held} held); tip {tip:?} against the static {reference:?}: {distance:e} m of a \
         {deflection:e} m deflection",
        states.len()
    );
    assert!(
        reference[2] < -0.01,
        "the load bends it out of the plane: {reference:?}"
    );
    assert!(
        distance < 2e-4 * deflection,
        "{distance:e} m from the static tip"
    );
    // The section turned out of the plane too: qx or qy nonzero.
    assert!(last.qy[n].abs() > 1e-3, "{}", last.qy[n]);

    let o = boomsim(&["replay", "--check", path_arg(&mcap)]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stdout(&o).contains("bit-identical"), "{}", stdout(&o));

    let text = std::fs::read_to_string(&csv).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = |name: &str| header.iter().position(|h| *h == name).unwrap();
    let (t, tip_z, tip_qy) = (col("t"), col("tip_z"), col("tip_qy"));
    let rows: Vec<Vec<f64>> = lines
        .map(|l| l.split(',').map(|v| v.parse().unwrap()).collect())
        .collect();
    assert_eq!(rows.len(), states.len());
    for (row, s) in rows.iter().zip(&states) {
        let stamp = f64::from(s.header.stamp.sec) + 1e-9 * f64::from(s.header.stamp.nanosec);
        assert!((row[t] - stamp).abs() < 1e-9, "{} {stamp}", row[t]);
        assert_eq!(row[tip_z], s.z[n], "t = {}", row[t]);
        assert_eq!(row[tip_qy], s.qy[n], "t = {}", row[t]);
    }
    let poses = Recording::open(&mcap)
        .unwrap()
        .decode::<PoseStamped>(topic_names::TIP_POSE)
        .unwrap();
    let (_, pose) = poses.last().unwrap();
    assert_eq!(pose.pose.position.z, last.z[n]);
    assert_eq!(
        [pose.pose.orientation.w, pose.pose.orientation.y],
        [last.qw[n], last.qy[n]]
    );
}

/// `simulate` of a spatial configuration with `--set KEY=VALUE` (one
/// `--set` per space-separated word of `set`): refused,
/// no panic, stderr naming `key` and saying what is accepted.
fn assert_simulate_refuses(config: &Path, set: &str, key: &str, accepted: &str) {
    let mut args = vec!["simulate", "--config", path_arg(config)];
    for s in set.split(' ') {
        args.extend(["--set", s]);
    }
    let o = boomsim(&args);
    let err = stderr(&o);
    assert!(!o.status.success(), "--set {set} accepted");
    assert!(
        err.contains(key) && err.contains(accepted) && err.contains("spatial"),
        "--set {set}: {err}"
    );
    assert!(!err.contains("panicked"), "{err}");
}

/// What the spatial model does not take yet: the paper's literal
/// transport (refused by
/// the command, the key named); a hub rate command to its fixed base, the
/// planar nodal vectors (refused by the simulation with a typed error;
/// the hub rate counted as a refused command, as a fixed base's).
#[test]
fn what_the_spatial_model_does_not_take_yet_is_refused_by_name() {
    let config = Boom::in_plane(true, 1e-3).write("refusals");
    assert_simulate_refuses(
        &config,
        "solver.transport=paper_literal",
        "solver.transport",
        "\"relative_to_grid\"",
    );
    let loaded = boomsim::config::load(Some(&config), &[]).unwrap();
    let mut sim = loaded.simulation().unwrap();
    assert!(sim.is_spatial());
    let e = sim.set_commanded_hub_rate(0.5).unwrap_err();
    assert!(e.to_string().contains("base.mode"), "{e}");
    assert_eq!(sim.rejected_commands(), 1);
    let e = sim.configuration().unwrap_err();
    assert!(e.to_string().contains("`configuration`"), "{e}");
    assert!(sim.momenta().is_err());
    assert!(sim.set_state(&[0.0; 39], &[0.0; 39]).is_err());
}

/// A length goal through `Simulation` in the spatial model: the drive is
/// the planar model's (called, not copied), so the spatial run's lengths,
/// applied and commanded speeds and the step of arrival are the planar
/// run's of the same configuration bit for bit (the planar core, the
/// oracle); a goal it cannot take is refused as the planar model refuses
/// it, with the same error.
#[test]
fn a_length_goal_drives_the_spatial_simulation_as_the_planar_one() {
    let load = |spatial: bool| {
        let name = if spatial {
            "goal-spatial"
        } else {
            "goal-planar"
        };
        let config = Boom::in_plane(spatial, 2e-3).write(name);
        boomsim::config::load(Some(&config), &["deployment.speed=0.0".into()])
            .unwrap()
            .simulation()
            .unwrap()
    };
    let (mut planar, mut spatial) = (load(false), load(true));
    assert!(spatial.is_spatial() && !planar.is_spatial());
    for sim in [&mut planar, &mut spatial] {
        let e = sim.set_length_goal(2.0, None).unwrap_err();
        assert!(matches!(e, LengthGoalError::OutsideTravel { .. }), "{e}");
    }
    let goals = [
        planar.set_length_goal(0.8, Some(0.3)).unwrap(),
        spatial.set_length_goal(0.8, Some(0.3)).unwrap(),
    ];
    assert_eq!(goals[0], goals[1]);
    let mut arrived = None;
    for step in 0..2000 {
        let (a, b) = (planar.step().unwrap(), spatial.step().unwrap());
        assert_eq!(a.reached_target, b.reached_target, "step {step}");
        assert_eq!(
            [
                planar.deployed_length(),
                planar.applied_speed(),
                planar.commanded_speed()
            ],
            [
                spatial.deployed_length(),
                spatial.applied_speed(),
                spatial.commanded_speed()
            ],
            "step {step}"
        );
        assert_eq!(planar.length_goal(), spatial.length_goal(), "step {step}");
        if b.reached_target {
            arrived = Some(step);
            break;
        }
    }
    assert!(arrived.is_some(), "the goal was not reached");
    assert_eq!(spatial.deployed_length(), 0.8);
    assert_eq!(spatial.length_goal(), None);
}

/// A tip body (0.2 kg, `J = (1e-4, 2e-4, 3e-4)` kg m^2) on the
/// out-of-plane boom: every recorded step's balance closes as without it,
/// and the boom comes to rest where `boomsim static` puts it with the
/// body's weight as a dead tip force (the static solver knows nothing of
/// the body's dynamics). The body lowers the first lateral mode to about
/// 20 rad/s, so the damping time is doubled to 20 ms (20 % of critical)
/// for the stop's vibration to decay within the 1 s of hold as without the
/// body (at 10 ms, 1.1e-3 of the deflection was left); measured 5.6e-5 of
/// the deflection, 3e-4 asserted. The body's weight raises the droop as
/// the linear cantilever says, by `1 + 8 m / (3 rhoA L) = 1.533` (a tip
/// force's `F L^3 / 3 EI` over the weight's `w L^4 / 8 EI`): measured
/// 1.532, 0.01 asserted.
#[test]
fn a_tip_body_out_of_the_plane_comes_to_rest_on_the_static_solution_with_its_weight() {
    let mut boom = out_of_plane_boom(2e-3);
    boom.tip = Some((0.2, [1e-4, 2e-4, 3e-4]));
    boom.damping_time = 0.02;
    let config = boom.write("tip-body");
    let (_, states) = simulate(&config, "tip-body", &[]);
    let (worst, held) = check_energy_balance(&states);
    assert!(held > 400, "{held} held steps");
    let last = states.last().unwrap();
    let n = last.x.len() - 1;
    let tip = [last.x[n], last.y[n], last.z[n]];
    let reference = static_tip(&config);
    let without = static_tip(&out_of_plane_boom(2e-3).write("tip-body-without"));
    let deflection = (reference[1].powi(2) + reference[2].powi(2)).sqrt();
    let distance = (0..3)
        .map(|k| (tip[k] - reference[k]).powi(2))
        .sum::<f64>()
        .sqrt();
    println!(
        "tip body: worst step residual {worst:e}; tip {tip:?} against the static {reference:?} \
         ({without:?} without the body): {:e} of the deflection",
        distance / deflection
    );
    let ratio = reference[2] / without[2];
    assert!(
        (ratio - (1.0 + 8.0 * 0.2 / 3.0)).abs() < 0.01,
        "the droop grew by {ratio}"
    );
    assert!(
        distance < 3e-4 * deflection,
        "{distance:e} m of {deflection:e} m"
    );
}
