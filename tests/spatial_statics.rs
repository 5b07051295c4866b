//! Static equilibria of the spatial rod (`boomsim::core::spatial`) against
//! oracles from outside its code:
//!
//! * tip moments: a dead moment `2 pi EI / L` about z (or y) rolls the rod
//!   into a closed ring in the x-y (or x-z) plane, and a moment about x
//!   twists it uniformly by `M L / GJ` with its axis straight. With one-point
//!   integration the discrete ring is the regular polygon of chords `l`
//!   inscribed in the circle of radius `l / (2 sin(pi/n))` and the discrete
//!   twist is uniform, both exactly, so the tolerance is the Newton
//!   tolerance, not a discretization error;
//! * a large out-of-plane deflection under a tip force against a shooting
//!   solution of the spatial rod equations written here (RK4 on `r' =
//!   R (e1 + C^-1 R^T n)`, `R' = R [D^-1 R^T m]x`, `m' = -r' x n`), with the
//!   error falling as the square of the element size;
//! * in-plane loads: the spatial solve stays in the plane exactly (`z`,
//!   `qx`, `qy` are exact zeros) and agrees with the planar `solve_static`
//!   on the same mesh to round-off (the planar element is the spatial one's
//!   special case, `core::spatial` docs);
//! * stability: a self-weight column standing up reports negative
//!   eigenvalues beyond Greenhill's length (`q L^3 / EI = 7.837`), one per
//!   plane in which it is that slender; a strip on edge under a tip force in
//!   its stiff plane reports one beyond Prandtl's lateral-torsional buckling
//!   load `4.0126 sqrt(EI_y GJ) / L^2`;
//! * the command line: `boomsim static --json` in the spatial model against
//!   the planar model (in-plane gravity) and the library (out of the plane);
//! * the shipped spatial examples (`config/spatial-*.toml`): the tip of each
//!   boom under its own weight against the small-deflection cantilever
//!   `w L^4 / (8 EI) + w L^2 / (2 GA)`, and the section data's verdict on
//!   torsion (closed tube: GJ / EI = 1 / (1 + nu); open STEM: below 1 / 50).

use boomsim::core::spatial::{
    solve_spatial_static, SpatialLoad, SpatialNodePose, SpatialSection, SpatialStaticProblem,
    SpatialStaticSolution,
};
use boomsim::core::{solve_static, BeamParams, StaticLoad, StaticProblem};
use nalgebra::{Matrix3, Rotation3, Vector3};

fn section() -> SpatialSection {
    SpatialSection {
        axial: 1e4,
        shear_y: 2e3,
        shear_z: 3e3,
        torsion: 0.8,
        bending_y: 2.0,
        bending_z: 1.0,
    }
}

fn problem(elements: usize, load: SpatialLoad) -> SpatialStaticProblem {
    SpatialStaticProblem {
        section: section(),
        mass_per_length: 0.0,
        length: 1.0,
        elements,
        load,
        tolerance: 1e-12,
        max_iterations: 30,
    }
}

fn tip_load(force: [f64; 3], moment: [f64; 3]) -> SpatialLoad {
    SpatialLoad {
        gravity: [0.0; 3],
        tip_force: force,
        tip_moment: moment,
    }
}

fn solve(p: &SpatialStaticProblem) -> SpatialStaticSolution {
    solve_spatial_static(p).unwrap_or_else(|e| panic!("{e}"))
}

fn position(node: &SpatialNodePose) -> Vector3<f64> {
    Vector3::from(node.position)
}

/// The largest entry of `R_node - R_expected`.
fn rotation_error(node: &SpatialNodePose, expected: &Matrix3<f64>) -> f64 {
    (node.rotation_matrix() - expected).amax()
}

/// `2 pi EI_z / L` about z: the regular polygon in the x-y plane, centre
/// `(0, rho, 0)`, node `i` turned by `2 pi i / n` about z, the tip back at
/// the root with the root's orientation.
#[test]
fn tip_moment_about_z_closes_the_rod_into_a_ring_in_its_plane() {
    let n = 24;
    let s = section();
    let p = problem(
        n,
        tip_load(
            [0.0; 3],
            [0.0, 0.0, 2.0 * std::f64::consts::PI * s.bending_z],
        ),
    );
    let sol = solve(&p);
    let l = 1.0 / n as f64;
    let rho = l / (2.0 * (std::f64::consts::PI / n as f64).sin());
    let centre = Vector3::new(0.0, rho, 0.0);
    for (i, node) in sol.nodes.iter().enumerate() {
        let angle = 2.0 * std::f64::consts::PI * i as f64 / n as f64;
        assert!(
            ((position(node) - centre).norm() - rho).abs() < 1e-10,
            "node {i}"
        );
        assert_eq!(node.position[2], 0.0);
        let expected = Rotation3::from_axis_angle(&Vector3::z_axis(), angle).into_inner();
        assert!(rotation_error(node, &expected) < 1e-10, "node {i}");
    }
    assert!(position(&sol.tip()).norm() < 1e-10, "{:?}", sol.tip());
    assert!(rotation_error(&sol.tip(), &Matrix3::identity()) < 1e-10);
    // The ring carries the moment alone: no force, the bending moment M.
    for e in &sol.elements {
        assert!(e.force.iter().all(|f| f.abs() < 1e-8), "{e:?}");
        assert!((e.moment[2] - 2.0 * std::f64::consts::PI * s.bending_z).abs() < 1e-9);
    }
    // The inertia: the planar solve of the same ring (its in-plane part,
    // the spatial tangent being block-diagonal in and out of the plane here)
    // has no negative eigenvalue; what the spatial count adds is out of the
    // plane, where a dead moment has no potential (see core::spatial::statics).
    let planar = solve_static(&StaticProblem {
        beam: BeamParams {
            axial_stiffness: s.axial,
            shear_stiffness: s.shear_y,
            bending_stiffness: s.bending_z,
            mass_per_length: 1.0,
            rotary_inertia_per_length: 1e-6,
            damping_time: 0.0,
        },
        length: 1.0,
        elements: n,
        load: StaticLoad {
            gravity: [0.0; 2],
            tip_force: [0.0; 2],
            tip_moment: 2.0 * std::f64::consts::PI * s.bending_z,
        },
        tolerance: 1e-12,
        max_iterations: 30,
    })
    .unwrap();
    assert_eq!(planar.negative_eigenvalues, 0);
    println!(
        "ring about z: {} load steps, {} Newton iterations, {} negative eigenvalues (planar: 0)",
        sol.load_steps, sol.newton_iterations, sol.negative_eigenvalues
    );
}

/// `2 pi EI_y / L` about y: the same ring in the x-z plane (a positive
/// rotation about y turns x towards -z: centre `(0, 0, -rho)`).
#[test]
fn tip_moment_about_y_closes_the_rod_into_a_ring_out_of_its_plane() {
    let n = 24;
    let s = section();
    let p = problem(
        n,
        tip_load(
            [0.0; 3],
            [0.0, 2.0 * std::f64::consts::PI * s.bending_y, 0.0],
        ),
    );
    let sol = solve(&p);
    let l = 1.0 / n as f64;
    let rho = l / (2.0 * (std::f64::consts::PI / n as f64).sin());
    let centre = Vector3::new(0.0, 0.0, -rho);
    for (i, node) in sol.nodes.iter().enumerate() {
        let angle = 2.0 * std::f64::consts::PI * i as f64 / n as f64;
        assert!(
            ((position(node) - centre).norm() - rho).abs() < 1e-10,
            "node {i}"
        );
        assert_eq!(node.position[1], 0.0);
        let expected = Rotation3::from_axis_angle(&Vector3::y_axis(), angle).into_inner();
        assert!(rotation_error(node, &expected) < 1e-10, "node {i}");
    }
    assert!(position(&sol.tip()).norm() < 1e-10, "{:?}", sol.tip());
}

/// A torque `M` about x: the axis stays straight and unstretched, node `i`
/// twisted by `M s_i / GJ` about x; here 4 rad at the tip, beyond pi.
#[test]
fn tip_moment_about_x_twists_the_rod_uniformly_by_ml_over_gj() {
    let n = 16;
    let s = section();
    let twist = 4.0;
    let p = problem(n, tip_load([0.0; 3], [twist * s.torsion, 0.0, 0.0]));
    let sol = solve(&p);
    for (i, node) in sol.nodes.iter().enumerate() {
        let x = i as f64 / n as f64;
        assert!(
            (position(node) - Vector3::new(x, 0.0, 0.0)).amax() < 1e-12,
            "node {i}"
        );
        let expected = Rotation3::from_axis_angle(&Vector3::x_axis(), twist * x).into_inner();
        assert!(rotation_error(node, &expected) < 1e-10, "node {i}");
    }
    assert!(sol.is_stable());
}

/// The spatial rod equations of a cantilever under a dead tip force `F`
/// (and no other load: the section force is `F` everywhere), integrated
/// from the clamped root with RK4; the root moment `m(0)` is found by
/// Newton (finite-difference Jacobian) so that `m(L) = 0`.
struct Shooting {
    section: SpatialSection,
    force: Vector3<f64>,
    length: f64,
    steps: usize,
}

/// `(r, R, m)` along the rod.
type RodState = (Vector3<f64>, Matrix3<f64>, Vector3<f64>);

impl Shooting {
    fn derivative(&self, (_, rot, m): &RodState) -> RodState {
        let s = &self.section;
        let local_force = rot.transpose() * self.force;
        let gamma = Vector3::new(
            local_force[0] / s.axial,
            local_force[1] / s.shear_y,
            local_force[2] / s.shear_z,
        );
        let local_moment = rot.transpose() * m;
        let kappa = Vector3::new(
            local_moment[0] / s.torsion,
            local_moment[1] / s.bending_y,
            local_moment[2] / s.bending_z,
        );
        let dr = rot * (Vector3::x() + gamma);
        (dr, rot * kappa.cross_matrix(), -dr.cross(&self.force))
    }

    fn integrate(&self, m0: Vector3<f64>) -> RodState {
        let h = self.length / self.steps as f64;
        let mut y: RodState = (Vector3::zeros(), Matrix3::identity(), m0);
        let add =
            |y: &RodState, k: &RodState, c: f64| (y.0 + k.0 * c, y.1 + k.1 * c, y.2 + k.2 * c);
        for _ in 0..self.steps {
            let k1 = self.derivative(&y);
            let k2 = self.derivative(&add(&y, &k1, h / 2.0));
            let k3 = self.derivative(&add(&y, &k2, h / 2.0));
            let k4 = self.derivative(&add(&y, &k3, h));
            y = (
                y.0 + (k1.0 + k2.0 * 2.0 + k3.0 * 2.0 + k4.0) * (h / 6.0),
                y.1 + (k1.1 + k2.1 * 2.0 + k3.1 * 2.0 + k4.1) * (h / 6.0),
                y.2 + (k1.2 + k2.2 * 2.0 + k3.2 * 2.0 + k4.2) * (h / 6.0),
            );
        }
        y
    }

    /// The tip position, by continuation in the load and Newton on `m(0)`.
    fn tip(&self) -> Vector3<f64> {
        let full = self.force;
        let mut m0 = Vector3::zeros();
        let mut shooting = Shooting {
            force: full,
            ..*self
        };
        for k in 1..=20 {
            shooting.force = full * (k as f64 / 20.0);
            for _ in 0..50 {
                let residual = shooting.integrate(m0).2;
                if residual.norm() < 1e-13 {
                    break;
                }
                let mut jac = Matrix3::zeros();
                for j in 0..3 {
                    let mut dm = Vector3::zeros();
                    dm[j] = 1e-7;
                    let col =
                        (shooting.integrate(m0 + dm).2 - shooting.integrate(m0 - dm).2) / 2e-7;
                    jac.set_column(j, &col);
                }
                m0 -= jac.lu().solve(&residual).expect("shooting Jacobian");
            }
            assert!(
                shooting.integrate(m0).2.norm() < 1e-11,
                "shooting did not converge"
            );
        }
        shooting.integrate(m0).0
    }
}

/// A tip force with components across both section axes bends the rod by
/// more than a third of its length out of the x-y plane and twists it
/// (`EI_y != EI_z`); the element converges to the shooting solution at
/// second order: the error ratio of successive halvings of `l` is 4 within
/// 10 % and the error at 64 elements is below 1e-4 L.
#[test]
fn out_of_plane_tip_force_matches_shooting_at_second_order() {
    let force = Vector3::new(0.0, -1.5, 3.0);
    let oracle = Shooting {
        section: section(),
        force,
        length: 1.0,
        steps: 4000,
    }
    .tip();
    assert!(
        oracle[2] > 0.35 && oracle[1] < -0.1,
        "not large and spatial: {oracle}"
    );
    let errors: Vec<f64> = [8, 16, 32, 64]
        .iter()
        .map(|&n| {
            let sol = solve(&problem(n, tip_load(force.into(), [0.0; 3])));
            let e = (position(&sol.tip()) - oracle).norm();
            println!("n = {n}: tip {:?}, error {e:.3e}", sol.tip().position);
            e
        })
        .collect();
    for w in errors.windows(2) {
        let ratio = w[0] / w[1];
        assert!((ratio - 4.0).abs() < 0.4, "ratio {ratio}: {errors:?}");
    }
    assert!(errors[3] < 1e-4, "{errors:?}");
    println!("shooting tip {oracle}");
}

/// Gravity with an x and a y component, a tip force and a tip moment in
/// the plane: the spatial solve keeps `z`, `qx`, `qy` exactly zero at every
/// node and matches the planar solve on the same mesh to 1e-10 (both
/// converged to a relative tolerance of 1e-12).
#[test]
fn in_plane_loads_keep_the_spatial_rod_in_the_plane_and_match_the_planar_solve() {
    let beam = BeamParams {
        axial_stiffness: 2e5,
        shear_stiffness: 5e4,
        bending_stiffness: 2.0,
        mass_per_length: 0.3,
        rotary_inertia_per_length: 1e-6,
        damping_time: 0.0,
    };
    let (length, elements) = (2.0, 16);
    let (gravity, tip_force, tip_moment) = ([-3.0, -9.81], [1.0, -2.0], 0.5);
    let planar = solve_static(&StaticProblem {
        beam: beam.clone(),
        length,
        elements,
        load: StaticLoad {
            gravity,
            tip_force,
            tip_moment,
        },
        tolerance: 1e-12,
        max_iterations: 30,
    })
    .unwrap();
    let spatial = solve(&SpatialStaticProblem {
        section: SpatialSection {
            axial: beam.axial_stiffness,
            shear_y: beam.shear_stiffness,
            shear_z: 3e4,
            torsion: 0.5,
            bending_y: 7.0,
            bending_z: beam.bending_stiffness,
        },
        mass_per_length: beam.mass_per_length,
        length,
        elements,
        load: SpatialLoad {
            gravity: [gravity[0], gravity[1], 0.0],
            tip_force: [tip_force[0], tip_force[1], 0.0],
            tip_moment: [0.0, 0.0, tip_moment],
        },
        tolerance: 1e-12,
        max_iterations: 30,
    });
    assert!(
        planar.tip().y < -0.5,
        "not a large deflection: {:?}",
        planar.tip()
    );
    let mut worst: f64 = 0.0;
    for (a, b) in planar.nodes.iter().zip(&spatial.nodes) {
        let [w, qx, qy, qz] = b.rotation;
        assert_eq!((b.position[2], qx, qy), (0.0, 0.0, 0.0));
        let theta = 2.0 * qz.atan2(w);
        worst = worst
            .max((a.x - b.position[0]).abs())
            .max((a.y - b.position[1]).abs())
            .max((a.theta - theta).abs());
    }
    println!("planar vs spatial: largest difference {worst:.2e}");
    assert!(worst < 1e-10, "{worst:e}");
    for (a, b) in planar.elements.iter().zip(&spatial.elements) {
        assert!((a.axial_force - b.force[0]).abs() < 1e-7 * a.axial_force.abs().max(1.0));
        assert!((a.bending_moment - b.moment[2]).abs() < 1e-8);
        assert_eq!((b.force[2], b.moment[0], b.moment[1]), (0.0, 0.0, 0.0));
    }
    assert_eq!(planar.negative_eigenvalues, 0);
    assert!(spatial.is_stable());
}

/// A column standing up under its own weight (gravity along -x) has a
/// straight equilibrium at any weight; it is stable below Greenhill's load
/// `q L^3 / EI = 7.837` (Greenhill 1881; Timoshenko & Gere, Theory of
/// Elastic Stability, sec. 2.10) and unstable beyond it, in each plane
/// whose bending stiffness is that low: 0, 1 (only the weak plane past it)
/// and 2 negative eigenvalues at 40 elements (the discrete critical load,
/// found by bisection on this count, is 0.12 % below the continuum's: 5 %
/// away from it is far outside the discretization error). The load
/// stepping follows the straight branch; beyond the critical load the
/// solve leaves it along its unstable mode for a stable, bent
/// equilibrium, and says which one it left: its count is the oracle's.
/// The weak plane is x-z (`EI_y = 1 < EI_z = 2`): with one negative
/// eigenvalue the column bends out of the plane only.
#[test]
fn self_weight_column_is_unstable_beyond_greenhills_length_in_each_slender_plane() {
    let greenhill = 7.837;
    let cases = [
        (0.95, 0, 2.0),
        (1.05, 1, 2.0),
        (1.05, 2, 1.0),
        (1.5, 1, 2.0),
    ];
    for (factor, expected, bending_z) in cases {
        let q = factor * greenhill * 1.0; // EI_y = 1, L = 1: q = m g
        let p = SpatialStaticProblem {
            section: SpatialSection {
                bending_y: 1.0,
                bending_z,
                ..section()
            },
            mass_per_length: q / 9.81,
            length: 1.0,
            elements: 40,
            load: SpatialLoad {
                gravity: [-9.81, 0.0, 0.0],
                tip_force: [0.0; 3],
                tip_moment: [0.0; 3],
            },
            tolerance: 1e-12,
            max_iterations: 30,
        };
        let sol = solve(&p);
        let what = format!("q L^3/EI_y = {:.3}, EI_z = {bending_z}", factor * greenhill);
        assert!(sol.is_stable(), "{what}: {}", sol.negative_eigenvalues);
        let tip = sol.tip().position;
        println!(
            "{what}: left {:?}, tip at {tip:?}",
            sol.left_unstable.map(|u| u.negative_eigenvalues)
        );
        if expected == 0 {
            assert!(sol.left_unstable.is_none(), "{what}");
            assert!(sol
                .nodes
                .iter()
                .all(|n| n.position[1] == 0.0 && n.position[2] == 0.0));
            continue;
        }
        let left = sol.left_unstable.expect("left the straight column");
        assert_eq!(left.negative_eigenvalues, expected, "{what}");
        assert_eq!(
            left.tip.position[1..],
            [0.0, 0.0],
            "{what}: it was straight"
        );
        // Bent: the tip off the axis (the buckled shape's amplitude grows
        // as sqrt(q / q_cr - 1): about 0.2 L at 5 % beyond), and lower.
        let lateral = tip[1].hypot(tip[2]);
        assert!(lateral > 0.05, "{what}: {tip:?}");
        assert!(
            tip[0] < left.tip.position[0],
            "{what}: the tip sank: {tip:?}"
        );
        if expected == 1 {
            assert!(
                tip[1].abs() < 1e-6 * tip[2].abs(),
                "{what}: in the weak plane only"
            );
        }
    }
}

/// `boomsim static --json` with the given `--set` overrides.
fn static_json(sets: &[&str]) -> serde_json::Value {
    static_json_of(None, sets)
}

/// `boomsim static --json`, of `config` (the embedded default when `None`)
/// with the given `--set` overrides.
fn static_json_of(config: Option<&std::path::Path>, sets: &[&str]) -> serde_json::Value {
    let mut args = vec!["static", "--json"];
    if let Some(path) = config {
        args.extend(["--config", path.to_str().expect("UTF-8 path")]);
    }
    for s in sets {
        args.extend(["--set", s]);
    }
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_boomsim"))
        .args(&args)
        .output()
        .expect("run boomsim");
    assert!(
        out.status.success(),
        "boomsim {args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).expect("JSON")
}

const SPATIAL_KEYS: [&str; 6] = [
    "solver.model=spatial",
    "beam.lateral_bending_stiffness=4.0",
    "beam.lateral_shear_stiffness=3.2e6",
    "beam.torsional_stiffness=0.05",
    "beam.lateral_rotary_inertia_per_length=1.0e-7",
    "beam.polar_inertia_per_length=2.0e-7",
];

/// The default strip under in-plane gravity through the command line: the
/// spatial model's JSON (`z`, `qw..qz` per node) keeps z, qx, qy exactly
/// zero and gives the planar model's x, y, theta to 1e-12 m (both at
/// the configuration's Newton tolerance; their differences are round-off,
/// as in the library test above).
#[test]
fn static_json_of_the_spatial_model_matches_the_planar_one_for_in_plane_gravity() {
    let planar = static_json(&[]);
    let mut sets = SPATIAL_KEYS.to_vec();
    sets.push("environment.gravity=[0.0, -9.80665, 0.0]");
    let spatial = static_json(&sets);
    let (pn, sn) = (
        planar["nodes"].as_array().unwrap(),
        spatial["nodes"].as_array().unwrap(),
    );
    assert_eq!(pn.len(), sn.len());
    for (p, s) in pn.iter().zip(sn).chain([(&planar["tip"], &spatial["tip"])]) {
        for key in ["z", "qx", "qy"] {
            assert_eq!(s[key].as_f64(), Some(0.0), "{key} of {s}");
        }
        let (qw, qz) = (s["qw"].as_f64().unwrap(), s["qz"].as_f64().unwrap());
        assert!((qw * qw + qz * qz - 1.0).abs() < 1e-15);
        for key in ["x", "y", "z", "qw", "qx", "qy", "qz", "theta"] {
            let (a, b) = (p[key].as_f64().unwrap(), s[key].as_f64().unwrap());
            assert!((a - b).abs() < 1e-12, "{key}: planar {a}, spatial {b}");
        }
        let theta = 2.0 * qz.atan2(qw);
        assert!((theta - p["theta"].as_f64().unwrap()).abs() < 1e-12);
    }
    assert_eq!(spatial["stable"], serde_json::Value::Bool(true));
    assert_eq!(spatial["negative_eigenvalues"], 0);
}

/// `boomsim static --json` in the spatial model beyond Greenhill's load:
/// the column of the library test above (`EI_y = 1` out of the plane,
/// `EI_z = 2`, L = 1 m) stood upright under gravity along -x at 1.5 times
/// `q L^3 / EI_y = 7.837`, with an imperfection of 1e-4 g along -z. The
/// command says it left an unstable equilibrium (one negative eigenvalue:
/// only the weak plane is past its critical load) and gives the stable
/// buckled shape, bent with the imperfection in the weak plane.
#[test]
fn static_json_of_an_upright_spatial_column_beyond_greenhills_load_is_the_stable_buckled_shape() {
    let q = 1.5 * 7.837;
    let mass = format!("beam.mass_per_length={}", q / 9.81);
    let sets = [
        "solver.model=spatial",
        "solver.elements=40",
        "beam.axial_stiffness=1e4",
        "beam.shear_stiffness=2e3",
        "beam.lateral_shear_stiffness=3e3",
        "beam.torsional_stiffness=0.8",
        "beam.bending_stiffness=2.0",
        "beam.lateral_bending_stiffness=1.0",
        "beam.lateral_rotary_inertia_per_length=1.0e-7",
        "beam.polar_inertia_per_length=2.0e-7",
        &mass,
        "deployment.initial_length=0.5",
        "deployment.min_length=0.1",
        "deployment.max_length=1.0",
        "environment.gravity=[-9.81, 0.0, -9.81e-4]",
    ];
    let mut args = vec!["static", "--json"];
    for s in &sets {
        args.extend(["--set", s]);
    }
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_boomsim"))
        .args(&args)
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stderr}");
    let json: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(json["stable"], serde_json::json!(true), "{json}");
    assert_eq!(json["negative_eigenvalues"], serde_json::json!(0), "{json}");
    assert_eq!(
        json["left_unstable"]["negative_eigenvalues"].as_u64(),
        Some(1),
        "{json}"
    );
    let tip = &json["tip"];
    let [x, y, z] = ["x", "y", "z"].map(|k| tip[k].as_f64().unwrap());
    println!("tip ({x}, {y}, {z}); {stderr}");
    assert!(
        z < -0.5 && x < 0.5,
        "bent over with the imperfection: tip ({x}, {y}, {z})"
    );
    assert!(
        y.abs() < 1e-6 * z.abs(),
        "in the weak plane: tip ({x}, {y}, {z})"
    );
    assert!(stderr.contains("was unstable"), "{stderr}");
}

/// Gravity with a z component bends the strip out of the plane, against
/// the side of gravity, and the JSON is the library's solution of the same
/// problem (the command line only carries the keys through).
#[test]
fn static_json_of_the_spatial_model_carries_gravity_out_of_the_plane() {
    let mut sets = SPATIAL_KEYS.to_vec();
    sets.push("environment.gravity=[0.0, -9.80665, -3.0]");
    let spatial = static_json(&sets);
    let tip = &spatial["tip"];
    let z = tip["z"].as_f64().unwrap();
    assert!(z < -0.05, "{tip}");
    let defaults = boomsim::config::load(None, &[]).unwrap().params;
    let lib = solve(&default_spatial_strip(
        defaults.deployment.max_length,
        [0.0, -9.80665, -3.0],
    ));
    assert_eq!(z, lib.tip().position[2]);
    assert_eq!(tip["qw"].as_f64().unwrap(), lib.tip().rotation[0]);
}

/// Lateral-torsional buckling: a strip on edge (`EI_z / EI_y = 1e5`)
/// loaded at its tip, at the centroid, by a dead force in its stiff plane
/// bends in that plane and stays there exactly below `P_cr = 4.0126
/// sqrt(EI_y GJ) / L^2` (Timoshenko & Gere, Theory of Elastic Stability,
/// 2nd ed., sec. 6.5; Prandtl 1899); there its in-plane equilibrium loses
/// stability, the tangent gaining one negative eigenvalue (a dead force
/// has a potential, so the count is the stability verdict). At 40
/// elements the discrete critical load, bisected on this count, is 0.05 %
/// above it (0.14 % at `EI_z / EI_y = 1e3`, the pre-buckling bending's
/// share; the mesh error falls at second order: 0.29, 0.14, 0.10 % at 20,
/// 40, 80 elements), so half a percent on either side decides. Beyond it
/// the solve leaves the in-plane equilibrium (reported, with its count)
/// for a stable one out of the plane: the strip bent sideways and twisted,
/// a stationary point of lower potential.
#[test]
fn strip_on_edge_buckles_laterally_at_prandtls_tip_load() {
    let (bending_y, torsion): (f64, f64) = (1.0, 0.5);
    let critical = 4.0126 * (bending_y * torsion).sqrt();
    for (factor, expected) in [(0.995, 0), (1.005, 1), (1.3, 1)] {
        let p = SpatialStaticProblem {
            section: SpatialSection {
                axial: 1e7,
                shear_y: 1e7,
                shear_z: 1e7,
                torsion,
                bending_y,
                bending_z: 1e5,
            },
            mass_per_length: 0.0,
            length: 1.0,
            elements: 40,
            load: tip_load([0.0, -factor * critical, 0.0], [0.0; 3]),
            tolerance: 1e-12,
            max_iterations: 30,
        };
        let sol = solve(&p);
        let tip = sol.tip();
        println!(
            "P / P_cr = {factor}: left {:?}, tip at {:?}, rotation {:?}",
            sol.left_unstable.map(|u| u.negative_eigenvalues),
            tip.position,
            tip.rotation
        );
        assert!(sol.is_stable(), "P / P_cr = {factor}");
        assert!(tip.position[1] < 0.0);
        if expected == 0 {
            assert!(sol.left_unstable.is_none());
            assert!(sol
                .nodes
                .iter()
                .all(|n| n.position[2] == 0.0 && n.rotation[1] == 0.0 && n.rotation[2] == 0.0));
            continue;
        }
        let left = sol.left_unstable.expect("left the in-plane equilibrium");
        assert_eq!(left.negative_eigenvalues, expected, "P / P_cr = {factor}");
        assert_eq!(left.tip.position[2], 0.0, "it was in the plane");
        // Out of the plane and twisted: the tip moved sideways and the
        // section turned about the rod's axis (the rotation's x component).
        assert!(tip.position[2].abs() > 1e-3, "P / P_cr = {factor}: {tip:?}");
        assert!(tip.rotation[1].abs() > 1e-3, "P / P_cr = {factor}: {tip:?}");
    }
}

/// A shipped configuration of the spatial model: its path and what it loads
/// to.
fn shipped_spatial(
    name: &str,
) -> (
    std::path::PathBuf,
    boomsim::core::Params,
    boomsim::core::spatial::SpatialParams,
) {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("config")
        .join(name);
    let (loaded, model) =
        boomsim::config::load_model(Some(&path), &[]).unwrap_or_else(|e| panic!("{e}"));
    let boomsim::config::Model::Spatial(spatial) = model else {
        panic!("{}: not the spatial model", path.display())
    };
    (path, loaded.params, spatial)
}

/// The tip deflection of a cantilever of length `length` under its weight
/// `weight_per_length` [N/m] across it, small-deflection theory with
/// Timoshenko's shear term: `w L^4 / (8 EI) + w L^2 / (2 GA)`.
fn linear_self_weight_deflection(
    weight_per_length: f64,
    length: f64,
    bending: f64,
    shear: f64,
) -> f64 {
    weight_per_length * length.powi(4) / (8.0 * bending)
        + weight_per_length * length.powi(2) / (2.0 * shear)
}

/// Checks the tip of `boomsim static --json` on `path` (gravity `g` along
/// -y, or along -z with `out_of_plane`) against the linear cantilever.
///
/// The tolerance: the inextensible elastica under a dead uniform load
/// droops less than the linear formula by the fraction `q^2 / 80` to
/// leading order, `q = w L^3 / EI` (the perturbation series of the elastica
/// integral equation `EI theta'(s) = w int_s^L (L - t) cos theta(t) dt`,
/// solved by fixed-point iteration outside this code: 4.73e-6 at q = 0.019,
/// 1.118e-5 at q = 0.0299, 1.2497e-4 at q = 0.1, i.e. q^2 / 80 to three
/// digits); the files' q (0.019 and 0.030) make that 5e-6 and 1.1e-5. The
/// rest is far smaller: the stretch (the axial force of a horizontal
/// cantilever under a vertical load is of second order in the droop) and
/// the mesh error of 24 elements (the solve of each file falls short of
/// the linear formula by the elastica's departure to 1e-8 of the droop:
/// 4.7335e-6 against 4.7322e-6, 1.0885e-5 against 1.0883e-5). So the tip
/// must be within `q^2 / 40` (twice the elastica's departure) of the linear
/// formula, and below it.
fn assert_tip_droops_as_the_linear_cantilever(
    path: &std::path::Path,
    params: &boomsim::core::Params,
    bending: f64,
    shear: f64,
    out_of_plane: bool,
) {
    let g = -params.environment.gravity[1];
    let gravity = if out_of_plane {
        format!("environment.gravity=[0.0, 0.0, {}]", -g)
    } else {
        format!("environment.gravity=[0.0, {}, 0.0]", -g)
    };
    let out = static_json_of(Some(path), &[&gravity]);
    let tip = &out["tip"];
    let (across, other) = if out_of_plane { ("z", "y") } else { ("y", "z") };
    let droop = -tip[across].as_f64().unwrap();
    assert_eq!(tip[other].as_f64(), Some(0.0), "{tip}");
    let w = params.beam.mass_per_length * g;
    let length = params.deployment.max_length;
    let linear = linear_self_weight_deflection(w, length, bending, shear);
    let q = w * length.powi(3) / bending;
    // Small: the linear formula is the oracle only where q << 1.
    assert!(q < 0.05, "{}: q = {q}", path.display());
    let shortfall = (linear - droop) / linear;
    assert!(
        (0.0..q * q / 40.0).contains(&shortfall),
        "{} along {across}: tip droop {droop} m, linear {linear} m, q = {q}",
        path.display()
    );
    assert_eq!(out["stable"], serde_json::Value::Bool(true));
}

/// The CFRP tube of `config/spatial-cfrp-tube.toml` horizontal under 1 g:
/// the tip droops as the linear cantilever in the x-y plane (EI_z, GA_y)
/// and, with gravity turned along -z, out of it (EI_y, GA_z). A closed
/// thin tube of an in-plane-isotropic wall has GJ / EI = 2 G / E =
/// 1 / (1 + nu), between 1/2 and 1: torsion and bending of the same order.
#[test]
fn cfrp_tube_example_droops_as_the_linear_cantilever_and_twists_as_a_closed_tube() {
    let (path, params, spatial) = shipped_spatial("spatial-cfrp-tube.toml");
    let b = &params.beam;
    assert_tip_droops_as_the_linear_cantilever(
        &path,
        &params,
        b.bending_stiffness,
        b.shear_stiffness,
        false,
    );
    assert_tip_droops_as_the_linear_cantilever(
        &path,
        &params,
        spatial.beam.lateral_bending_stiffness,
        spatial.beam.lateral_shear_stiffness,
        true,
    );
    let ratio = spatial.beam.torsional_stiffness / b.bending_stiffness;
    assert!((0.5..1.0).contains(&ratio), "GJ / EI = {ratio}");
}

/// The STEM boom of `config/spatial-stem-boom.toml` horizontal under 1 g
/// (the overlap at the bottom, so the load passes through the shear centre
/// on the symmetry axis): the tip droops as the linear cantilever in the
/// x-y plane. Its open section twists far more easily than it bends: GJ /
/// EI below 1/50 about either axis (St-Venant's open wall, `GJ / EI ~ (t /
/// r)^2`), which is what the section data in the file says.
#[test]
fn stem_boom_example_droops_as_the_linear_cantilever_and_twists_as_an_open_section() {
    let (path, params, spatial) = shipped_spatial("spatial-stem-boom.toml");
    let b = &params.beam;
    assert_tip_droops_as_the_linear_cantilever(
        &path,
        &params,
        b.bending_stiffness,
        b.shear_stiffness,
        false,
    );
    for bending in [b.bending_stiffness, spatial.beam.lateral_bending_stiffness] {
        let ratio = spatial.beam.torsional_stiffness / bending;
        assert!(ratio < 1.0 / 50.0, "GJ / EI = {ratio}");
    }
}

/// `boomsim static --json` of the default strip stood upright at `length`
/// [m] (gravity along -x) with an imperfection of 1e-4 g along -y (in the
/// plane), in the planar model and, with [`SPATIAL_KEYS`], in the spatial
/// one.
fn upright_default_strip(length: f64, spatial: bool) -> serde_json::Value {
    let max_length = format!("deployment.max_length={length}");
    let mut sets = vec![max_length.as_str()];
    if spatial {
        sets.extend(SPATIAL_KEYS);
        sets.push("environment.gravity=[-9.80665, -9.80665e-4, 0.0]");
    } else {
        sets.push("environment.gravity=[-9.80665, -9.80665e-4]");
    }
    static_json(&sets)
}

/// Greenhill's length of the default strip in its plane: `q L^3 / EI_z =
/// 7.837` with `q = rhoA g` (`beam.bending_stiffness = 3.3333`,
/// `beam.mass_per_length = 0.3925` of `config/default.toml`), 1.893 m;
/// out of the plane (`EI_y = 4.0` of [`SPATIAL_KEYS`]) 2.012 m.
fn default_strip_greenhill_length(bending_stiffness: f64) -> f64 {
    (7.837 * bending_stiffness / (0.3925 * 9.80665)).cbrt()
}

/// Issue 21's own example in the spatial model: the default strip stood
/// upright at 2.5 m, beyond Greenhill's length in both planes (the
/// straight solution has two negative eigenvalues), with the imperfection
/// in the plane. The spatial solve used to return the straight strip
/// UNSTABLE with a warning (its descent was cut at 2,000 steps; it needed
/// about 2,600 on each side then, `core::spatial::statics` docs); now it
/// leaves it for the stable buckled shape, and that shape is the planar
/// model's stable buckled shape of the same strip, the oracle: node by
/// node to 1e-12 (the spatial element in the plane is the planar one,
/// both at their Newton tolerance, as in the in-plane test above), out of
/// the plane exactly nothing but round-off.
#[test]
fn upright_default_strip_in_the_spatial_model_is_the_planar_stable_buckled_shape() {
    assert!(default_strip_greenhill_length(3.3333) < 2.5);
    assert!(default_strip_greenhill_length(4.0) < 2.5);
    let planar = upright_default_strip(2.5, false);
    let spatial = upright_default_strip(2.5, true);
    for json in [&planar, &spatial] {
        assert_eq!(json["stable"], serde_json::json!(true), "{json}");
        assert_eq!(json["negative_eigenvalues"], serde_json::json!(0));
    }
    assert_eq!(
        spatial["left_unstable"]["negative_eigenvalues"].as_u64(),
        Some(2),
        "unstable in both planes: {spatial}"
    );
    let (pn, sn) = (
        planar["nodes"].as_array().unwrap(),
        spatial["nodes"].as_array().unwrap(),
    );
    assert_eq!(pn.len(), sn.len());
    for (p, s) in pn.iter().zip(sn) {
        for key in ["x", "y", "theta", "z", "qx", "qy"] {
            let (a, b) = (p[key].as_f64().unwrap(), s[key].as_f64().unwrap());
            assert!((a - b).abs() < 1e-12, "{key}: planar {a}, spatial {b}");
        }
    }
    let tip = &spatial["tip"];
    let (x, y) = (tip["x"].as_f64().unwrap(), tip["y"].as_f64().unwrap());
    let distance_from_straight = (x - 2.5).hypot(y) / 2.5;
    assert!(
        (0.8..=1.6).contains(&distance_from_straight) && y < 0.0,
        "bent over with the imperfection: tip ({x}, {y})"
    );
}

/// Regression: the descent from the upright strip's straight saddle left
/// the plane by round-off. Loads and saddle are their own mirror image in
/// the x-y plane, so in exact arithmetic the descent and the stable shape
/// it ends on are too (the oracle: the symmetry, whatever the solver);
/// the eigenvector of a pivot block carried round-off out of the plane,
/// the out-of-plane unstable mode amplified it to 1e-4 to 1e-3 on the way
/// (about 2,650 descent steps a side instead of the planar 541 and 631)
/// and the stable shape kept 1e-25 of it in `z`. Now `z`, `qx` and `qy`
/// are exactly zero at every node, and so are they at the saddle left.
#[test]
fn descent_of_the_upright_strip_stays_exactly_in_its_plane_of_symmetry() {
    let spatial = upright_default_strip(2.5, true);
    assert_eq!(
        spatial["left_unstable"]["negative_eigenvalues"].as_u64(),
        Some(2),
        "{spatial}"
    );
    let saddle = &spatial["left_unstable"]["tip"];
    let nodes = spatial["nodes"].as_array().unwrap();
    for node in nodes.iter().chain([saddle]) {
        for key in ["z", "qx", "qy"] {
            assert_eq!(node[key].as_f64(), Some(0.0), "{key} of {node}");
        }
    }
}

/// The same strip below Greenhill's length in both planes (1.8 m: 0.95
/// of the in-plane one, `q L^3 / EI_z = 6.7`) stands: stable where the
/// load stepping ends, nothing left, the tip within 1 % of L of the
/// straight line (the imperfection's linear response, amplified by `1 /
/// (1 - 6.7 / 7.837)` of about 7, is 1e-3 m), as in the planar model.
#[test]
fn upright_default_strip_below_greenhills_length_stands_in_the_spatial_model() {
    let length = 1.8;
    assert!(length < default_strip_greenhill_length(3.3333));
    for spatial in [false, true] {
        let json = upright_default_strip(length, spatial);
        assert_eq!(json["stable"], serde_json::json!(true), "{json}");
        assert_eq!(json["left_unstable"], serde_json::Value::Null, "{json}");
        let tip = &json["tip"];
        let (x, y) = (tip["x"].as_f64().unwrap(), tip["y"].as_f64().unwrap());
        assert!(
            (x - length).hypot(y) < 0.01 * length && y < 0.0,
            "spatial {spatial}: tip ({x}, {y})"
        );
    }
}

/// The default strip of [`SPATIAL_KEYS`] at `length` [m] under `gravity`,
/// as the library sees `boomsim static` of it (the command line only
/// carries the keys through: the out-of-plane gravity test above).
fn default_spatial_strip(length: f64, gravity: [f64; 3]) -> SpatialStaticProblem {
    let defaults = boomsim::config::load(None, &[]).unwrap().params;
    SpatialStaticProblem {
        section: SpatialSection {
            axial: defaults.beam.axial_stiffness,
            shear_y: defaults.beam.shear_stiffness,
            shear_z: 3.2e6,
            torsion: 0.05,
            bending_y: 4.0,
            bending_z: defaults.beam.bending_stiffness,
        },
        mass_per_length: defaults.beam.mass_per_length,
        length,
        elements: defaults.solver.elements,
        load: SpatialLoad {
            gravity,
            tip_force: [0.0; 3],
            tip_moment: [0.0; 3],
        },
        tolerance: defaults.solver.newton_tolerance,
        max_iterations: defaults.solver.max_newton_iterations,
    }
}

/// The upright default strip (gravity along -x) with an imperfection of
/// 1e-4 g along -y and `out_of_plane` g along -z: no mirror plane leaves
/// these loads unchanged.
fn upright_strip_imperfect_in_both_planes(length: f64, out_of_plane: f64) -> SpatialStaticSolution {
    let g = 9.80665;
    solve(&default_spatial_strip(
        length,
        [-g, -1e-4 * g, -out_of_plane * g],
    ))
}

/// Regression: the descent from the upright strip's saddle where no mirror
/// symmetry holds (an imperfection out of the plane and in it) took about
/// 2,650 Levenberg-Marquardt steps a side at 2.5 m and 4,150 at 4 m, its
/// two sides 5,444 and 8,377 Newton iterations (`core::spatial::statics`
/// docs), with a step limit of 8,000. With the proximal steps it takes
/// under 300 and 460 steps a side, 2,766 and 4,492 iterations: the whole
/// solve, load stepping included, now stays under 4,000 and 6,000 Newton
/// iterations (a count, deterministic: no timing), and it still ends on a
/// stable equilibrium under the lowered step limit of 1,000 at 4 m, the
/// longest descent measured, having left the straight strip with its two
/// and four negative eigenvalues (the discrete count of Greenhill's
/// modes, 2.3 and 9.5 times the in-plane critical load: one and two per
/// plane).
#[test]
fn descent_without_a_mirror_symmetry_takes_hundreds_not_thousands_of_steps() {
    for (length, modes, bound) in [(2.5, 2, 4000), (4.0, 4, 6000)] {
        let sol = upright_strip_imperfect_in_both_planes(length, 1e-4);
        println!(
            "L = {length}: {} load steps, {} Newton iterations, tip {:?}",
            sol.load_steps,
            sol.newton_iterations,
            sol.tip().position
        );
        assert!(
            sol.is_stable(),
            "L = {length}: {}",
            sol.negative_eigenvalues
        );
        assert_eq!(
            sol.left_unstable.map(|u| u.negative_eigenvalues),
            Some(modes),
            "L = {length}"
        );
        assert!(
            sol.newton_iterations < bound,
            "L = {length}: {} Newton iterations",
            sol.newton_iterations
        );
    }
}

/// The stable shape of the upright strip imperfect in both planes at 2.5
/// m against the planar model's stable buckled shape (the imperfection in
/// the plane only): the out-of-plane imperfection `e` is a perturbation of
/// the planar shape, which is also the spatial one at `e = 0` (to 1e-12 at
/// every node, the test above). Its out-of-plane response is odd in `e`
/// (the mirror `z -> -z` maps the problem of `e` to that of `-e`), so `z`
/// is of first order and the in-plane change of second: halving `e`
/// halves the tip's `z` and quarters the largest in-plane difference from
/// the planar shape, each to the next order's relative size, of order
/// `(z / L)^2`, 1e-6 (10 % is far outside it, and far from a ratio of 1
/// or 2 that a first-order or no change would give). The planar model is
/// the oracle; the descent found the shape without a symmetry to keep it
/// near the plane.
#[test]
fn upright_strip_imperfect_out_of_its_plane_is_the_planar_buckled_shape_to_second_order() {
    let planar = upright_default_strip(2.5, false);
    let pn = planar["nodes"].as_array().unwrap();
    let response = |e: f64| {
        let sol = upright_strip_imperfect_in_both_planes(2.5, e);
        assert!(sol.is_stable());
        assert_eq!(sol.nodes.len(), pn.len());
        let in_plane = sol
            .nodes
            .iter()
            .zip(pn)
            .map(|(s, p)| {
                let dx = s.position[0] - p["x"].as_f64().unwrap();
                let dy = s.position[1] - p["y"].as_f64().unwrap();
                dx.abs().max(dy.abs())
            })
            .fold(0.0, f64::max);
        (sol.tip().position[2], in_plane)
    };
    let (z1, d1) = response(1e-4);
    let (z2, d2) = response(0.5e-4);
    println!("e = 1e-4: tip z {z1:.4e}, in-plane difference {d1:.3e}; e / 2: {z2:.4e}, {d2:.3e}");
    assert!(z1 < 0.0 && z2 < 0.0, "with the imperfection: {z1}, {z2}");
    assert!((z1 / z2 - 2.0).abs() < 0.1 * 2.0, "z ratio {}", z1 / z2);
    assert!(
        (d1 / d2 - 4.0).abs() < 0.1 * 4.0,
        "in-plane ratio {}",
        d1 / d2
    );
}
